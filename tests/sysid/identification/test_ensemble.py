"""Deep ensembles: the spread grows away from the data (synthetic 1-D case), member seeds
are independent, the uncertainty scores are right on known cases, save/load is exact."""

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("keras")

from sysid.identification.base import clone  # noqa: E402
from sysid.identification.ensemble import (  # noqa: E402
    EnsembleRegressor,
    member_seeds,
    uncertainty_scores,
)
from sysid.identification.features import custom  # noqa: E402
from sysid.identification.networks import ModelError  # noqa: E402
from sysid.identification.regressor import CoefficientRegressor  # noqa: E402
from sysid.identification.structured import StructuredRegressor  # noqa: E402

FS = custom("one_d", ("alpha",))


def _truth(x):
    return np.sin(2 * x) + 0.3 * x


def _frame(x, n_manoeuvres):
    return pd.DataFrame({"alpha_rad": x, "y": _truth(x),
                         "test_point": [f"m{k}" for k in np.arange(x.size) % n_manoeuvres]})


TRAIN = _frame(np.random.default_rng(0).uniform(-1, 1, 3000), 6)
INSIDE = _frame(np.linspace(-0.9, 0.9, 200), 1)
OUTSIDE = _frame(np.linspace(2.5, 3.5, 200), 1)


@pytest.fixture(scope="module")
def ensemble():
    member = CoefficientRegressor(FS, "y", hidden_layers=2, units=32, activation="tanh",
                                  epochs=40, patience=10, batch_size=128,
                                  learning_rate=5e-3)
    return EnsembleRegressor(member, n_members=5, seed=0).fit(TRAIN)


def test_spread_grows_away_from_the_data(ensemble):
    inside, outside = ensemble.predict_std(INSIDE), ensemble.predict_std(OUTSIDE)
    # The members agree where they were trained and disagree beyond it.
    assert np.median(outside) > 5 * np.median(inside), (np.median(inside),
                                                         np.median(outside))
    # The spread grows with the distance from the data.
    far = ensemble.predict_std(_frame(np.array([1.5, 2.5, 3.5]), 1))
    assert far[0] < far[2]
    # Inside, the mean is accurate.
    assert np.sqrt(np.mean((ensemble.predict(INSIDE) - INSIDE["y"]) ** 2)) < 0.02


def test_members_differ_and_the_mean_is_their_mean(ensemble):
    p = ensemble.predict_members(INSIDE)
    assert p.shape == (5, len(INSIDE))
    assert len(set(ensemble.member_seeds_)) == 5
    assert_allclose(ensemble.predict(INSIDE), p.mean(axis=0), rtol=0, atol=0)
    assert_allclose(ensemble.predict_std(INSIDE), p.std(axis=0, ddof=1), rtol=0, atol=0)
    scores = ensemble.evaluate(INSIDE)
    assert {"mse", "r2", "coverage", "spearman", "mean_std"} <= set(scores)
    assert ensemble.n_params_ == 5 * ensemble.members_[0].n_params_


def test_numpy_export_and_save_load_predict_as_the_ensemble(ensemble, tmp_path):
    net = ensemble.to_numpy()
    assert_allclose(net.predict(OUTSIDE), ensemble.predict(OUTSIDE), rtol=0, atol=1e-5)
    assert_allclose(net.predict_std(OUTSIDE), ensemble.predict_std(OUTSIDE), rtol=0,
                    atol=1e-5)
    loaded = EnsembleRegressor.load(ensemble.save(tmp_path / "ens"))
    assert np.array_equal(loaded.predict_members(OUTSIDE), ensemble.predict_members(OUTSIDE))
    assert loaded.get_params() == ensemble.get_params()
    assert loaded.member_seeds_ == ensemble.member_seeds_


def test_member_seeds_are_independent_across_ensemble_seeds():
    seeds = [member_seeds(s, 5) for s in (0, 1, 2)]
    flat = [x for s in seeds for x in s]
    assert len(set(flat)) == 15
    assert seeds[0] == member_seeds(0, 5)                       # reproducible
    assert all(0 <= x < 2 ** 31 for x in flat)


def test_params_round_trip_and_clone_with_structured_members():
    member = StructuredRegressor(custom("t", ("elevator",)), "y", schedule=("alpha",),
                                 units=8)
    ens = EnsembleRegressor(member, n_members=3, seed=4)
    params = ens.get_params()
    assert params["estimator"]["class"] == "StructuredRegressor"
    again = EnsembleRegressor.from_params(params)
    assert again.get_params() == params
    assert clone(ens).get_params() == params
    assert ens.features is member.features and ens.target == "y"


def test_bad_ensembles_are_named():
    member = CoefficientRegressor(FS, "y", hidden_layers=1, units=4, epochs=1)
    with pytest.raises(ModelError, match="at least 2 members"):
        EnsembleRegressor(member, n_members=1).fit(TRAIN)
    with pytest.raises(ModelError, match="unknown ensemble member class 'OLS'"):
        EnsembleRegressor.from_params({"estimator": {"class": "OLS", "params": {}},
                                       "n_members": 2, "seed": 0})
    with pytest.raises(ModelError, match="not fitted yet"):
        EnsembleRegressor(member).predict(TRAIN)


def test_uncertainty_scores_on_known_cases():
    y = np.zeros(4)
    mean = np.array([0.1, -0.2, 0.5, 1.0])
    std = np.array([0.1, 0.1, 0.1, 1.0])
    s = uncertainty_scores(y, mean, std)
    # |err| <= 2 sigma: 0.1 <= 0.2 yes, 0.2 <= 0.2 yes, 0.5 <= 0.2 no, 1.0 <= 2 yes.
    assert s["coverage"] == 0.75 and s["n"] == 4
    assert_allclose(s["rmse"], np.sqrt(np.mean(mean ** 2)), rtol=1e-15)
    # sigma ranks (1.5, 1.5, 1.5, 4) against |err| ranks (1, 2, 3, 4).
    assert_allclose(s["spearman"], np.corrcoef([2, 2, 2, 4], [1, 2, 3, 4])[0, 1],
                    rtol=1e-12)
    assert np.isnan(uncertainty_scores(y, mean, np.full(4, 0.3))["spearman"])
    with pytest.raises(ModelError, match="negative standard deviation"):
        uncertainty_scores(y, mean, -std)
    with pytest.raises(ModelError, match="one length"):
        uncertainty_scores(y, mean[:3], std)
