"""The derivatives check: a model that is the plant has no derivative error; one that
ignores an input has the plant's whole derivative as its error."""

import numpy as np
import pytest

from sysid.coefficients.preprocess import preprocess_logs
from sysid.compare import RunConfig
from sysid.compare.derivatives import VARIABLES, derivative_errors
from sysid.compare.specs import model_specs
from sysid.flighttest.campaign import preset as campaign_preset
from sysid.identification.datasets import COEFFICIENTS
from sysid.identification.derivatives import plant_coefficient


class _Plant:
    def __init__(self, target, frozen=None):
        self.target, self.frozen = target, frozen

    def predict(self, data):
        cols = dict(data)
        if self.frozen:                          # ignore this input: hold it at zero
            cols[self.frozen] = np.zeros(len(np.asarray(cols["alpha_rad"])))
        return plant_coefficient(self.target, cols)


def test_the_plant_itself_has_no_derivative_error(ideal_logs):
    data = preprocess_logs(ideal_logs)
    cfg = RunConfig.from_preset("quick")
    specs = model_specs(campaign_preset("quick"), ("features",), {"d": 1},
                        dict(cfg.training, seed=0), ("fs1", "fs2"))
    models = {s.key: (_Plant(COEFFICIENTS[s.coefficient][0]) if s.feature_set.endswith("1")
                      else _Plant(COEFFICIENTS[s.coefficient][0], frozen="qhat"
                                  if COEFFICIENTS[s.coefficient][2] == "longitudinal"
                                  else "rhat"))
              for s in specs}
    errors, curves = derivative_errors(specs, models, data)
    assert set(errors) == set(COEFFICIENTS)
    for coef, by in errors.items():
        group = COEFFICIENTS[coef][2]
        exact = by["long_fs1" if group == "longitudinal" else "lat_fs1"]
        assert set(exact) == set(VARIABLES[group])
        for v, e in exact.items():
            assert e["rmse"] <= 1e-9 * max(e["truth_rms"], 1e-12), (coef, v, e)
        frozen = by["long_fs2" if group == "longitudinal" else "lat_fs2"]
        rate = "qhat" if group == "longitudinal" else "rhat"
        # A model blind to the rate misses the plant's whole rate derivative.
        assert frozen[rate]["rmse"] == pytest.approx(frozen[rate]["truth_rms"], rel=1e-9)
        assert curves[coef]["alpha_deg"].shape == curves[coef]["truth"][rate].shape
