"""Structured networks: known derivative functions recovered from synthetic data, the
structure's extrapolation in the terms, stacking with plain networks, NumPy export."""

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("keras")

from sysid.identification.features import custom  # noqa: E402
from sysid.identification.networks import ModelError  # noqa: E402
from sysid.identification.regressor import CoefficientRegressor  # noqa: E402
from sysid.identification.stacked import fit_stacked  # noqa: E402
from sysid.identification.structured import (  # noqa: E402
    CONSTANT,
    LATERAL_TERMS,
    LONGITUDINAL_TERMS,
    StructuredRegressor,
)

#: The truth: ``y = g0(alpha) + g_de(alpha) * elevator + g_q(alpha) * qhat`` (alpha in
#: rad, elevator in deg), the shape of a pitching-moment model.
TRUTH = {CONSTANT: lambda a: 0.02 - 0.5 * a + 2.0 * a ** 2,
         "elevator": lambda a: -0.01 - 0.02 * a,
         "qhat": lambda a: -5.0 + 10.0 * a}
TERMS = custom("synthetic_terms", ("elevator", "qhat"))
SETTINGS = dict(hidden_layers=3, units=64, activation="tanh", epochs=60, patience=20,
                batch_size=128, learning_rate=5e-3, lr_decay=0.97, seed=0)


def _data(seed, n_manoeuvres=6, n=400, elevator_amp_deg=3.0):
    """Whole manoeuvres with alpha in about -1..13 deg and the surfaces excited."""
    rng = np.random.default_rng(seed)
    frames = []
    for k in range(n_manoeuvres):
        t = np.arange(n) * 0.02
        alpha = np.radians(2 + 8 * rng.random() + 3 * np.sin(2 * np.pi * 0.3 * t + k))
        el = elevator_amp_deg * np.sin(2 * np.pi * 0.7 * t + 0.3 * k) + rng.normal(0, 0.5, n)
        qhat = 0.01 * np.sin(2 * np.pi * 1.1 * t + k) + rng.normal(0, 0.002, n)
        frames.append(pd.DataFrame({"alpha_rad": alpha, "elevator_deg": el, "qhat": qhat,
                                    "test_point": f"m{k}"}))
    d = pd.concat(frames, ignore_index=True)
    a = d["alpha_rad"]
    d["y"] = TRUTH[CONSTANT](a) + TRUTH["elevator"](a) * d["elevator_deg"] \
        + TRUTH["qhat"](a) * d["qhat"]
    return d


TRAIN, VALIDATION = _data(0), _data(1)
#: Elevator twice as large as in training: outside the data in the term, not in alpha.
BEYOND = _data(2, elevator_amp_deg=6.0)


@pytest.fixture(scope="module")
def pair():
    """A structured model and a plain network of the same size, trained in one stack."""
    structured = StructuredRegressor(TERMS, "y", schedule=("alpha",), **SETTINGS)
    plain = CoefficientRegressor(custom("plain", ("alpha", "elevator", "qhat")), "y",
                                 **SETTINGS)
    fit_stacked([structured, plain], TRAIN)
    return structured, plain


def _mse(model, data):
    return float(np.mean((model.predict(data) - data["y"]) ** 2))


def test_recovers_known_derivative_functions(pair):
    structured, _ = pair
    g = structured.derivatives(VALIDATION)
    assert list(g.columns) == [CONSTANT, "elevator", "qhat"]
    alpha = VALIDATION["alpha_rad"].to_numpy()
    for name, f in TRUTH.items():
        truth = f(alpha)
        rms = np.sqrt(np.mean((g[name].to_numpy() - truth) ** 2))
        # Within 5 % of each function's range over the data (measured 1.2-1.8 %).
        assert rms < 0.05 * np.ptp(truth), (name, rms, np.ptp(truth))


def test_matches_a_plain_network_where_the_structure_is_exact(pair):
    structured, plain = pair
    var = float(np.var(VALIDATION["y"]))
    # Inside the data both fit to R^2 > 0.999, the structured model within 5x the plain
    # network's loss (measured 4.4e-7 against 2.1e-7).
    assert _mse(plain, VALIDATION) < 1e-3 * var
    assert _mse(structured, VALIDATION) < min(1e-3 * var, 5 * _mse(plain, VALIDATION))
    # With twice the elevator of the training data, the structure extrapolates as a
    # derivative model does; the plain network does not (measured 9.9e-7 against 1.1e-5).
    assert _mse(structured, BEYOND) < _mse(plain, BEYOND) / 3


def test_numpy_export_predicts_what_keras_predicts(pair):
    structured, _ = pair
    net = structured.to_numpy()
    assert_allclose(net.predict(VALIDATION), structured.predict(VALIDATION), rtol=0,
                    atol=1e-6 * float(np.std(VALIDATION["y"])))
    cols = {c: VALIDATION[c].to_numpy() for c in ("alpha_rad", "elevator_deg", "qhat")}
    assert_allclose(net.predict(cols), net.predict(VALIDATION), rtol=0, atol=0)
    # g0 + sum g_k x_k is the prediction itself.
    g = net.derivatives(VALIDATION)
    assert_allclose(g[CONSTANT] + g["elevator"] * VALIDATION["elevator_deg"]
                    + g["qhat"] * VALIDATION["qhat"], net.predict(VALIDATION),
                    rtol=1e-12, atol=1e-15)
    n = SETTINGS["units"]
    assert net.n_params == structured.n_params_ == (1 * n + n) + 2 * (n * n + n) + (n * 3 + 3)


def test_a_structured_tower_trains_alone_as_in_a_mixed_stack():
    quick = dict(SETTINGS, epochs=4, hidden_layers=2, units=16)
    alone = StructuredRegressor(TERMS, "y", schedule=("alpha",), **quick).fit(TRAIN)
    stacked = [StructuredRegressor(TERMS, "y", schedule=("alpha",), **quick),
               CoefficientRegressor(custom("p", ("alpha", "elevator", "qhat")), "y",
                                    **dict(quick, seed=3)),
               StructuredRegressor(custom("one", ("elevator",)), "y",
                                   schedule=("alpha", "qhat"), **dict(quick, seed=5))]
    fit_stacked(stacked, TRAIN)
    s = stacked[0]
    assert s.stack_size_ == 3
    assert_allclose(s.history_["loss"], alone.history_["loss"], rtol=2e-4)
    assert_allclose(s.predict(VALIDATION), alone.predict(VALIDATION), rtol=0, atol=2e-5)
    # The others trained too, each in its own layout.
    assert stacked[1].model_.outputs[0].shape[-1] == 1
    assert stacked[2].model_.inputs[0].shape[-1] == 2
    assert stacked[2].model_.outputs[0].shape[-1] == 2
    assert _mse(stacked[2], VALIDATION) < np.var(VALIDATION["y"])


def test_terms_are_scaled_without_shift():
    est = StructuredRegressor(TERMS, "y", schedule=("alpha",))
    x, _ = est.validated_xy(TRAIN)
    scaler = est.fit_input_scaler(x)
    assert_allclose(scaler.mean_[1:], 0.0, atol=0)
    assert_allclose(scaler.scale_[1:], np.sqrt(np.mean(x[:, 1:] ** 2, axis=0)), rtol=1e-12)
    assert_allclose(scaler.mean_[0], x[:, 0].mean(), rtol=1e-12)


def test_bad_schedule_and_loaded_width_are_named(tmp_path):
    with pytest.raises(ModelError, match="schedule must be a non-empty sequence"):
        StructuredRegressor(TERMS, "y", schedule=()).fit(TRAIN)
    with pytest.raises(ModelError, match="schedule must be a non-empty sequence"):
        StructuredRegressor(TERMS, "y", schedule="alpha").fit(TRAIN)
    net = CoefficientRegressor(custom("p", ("alpha",)), "y", hidden_layers=1, units=4,
                               epochs=1).fit(TRAIN)
    with pytest.raises(ModelError, match=r"maps 1 inputs to 1 outputs; the structure "
                                         r"needs 1 scheduling variables to 1 \+ 2"):
        StructuredRegressor(TERMS, "y", schedule=("alpha",)).set_fitted_state(
            net.model_, net.x_scaler_, net.y_scaler_, net.history_, [])


def test_f16_term_sets_read_the_modelling_columns():
    assert LONGITUDINAL_TERMS.required_columns() == {"elevator_deg", "lef_deg", "qhat"}
    assert LATERAL_TERMS.required_columns() == {"aileron_deg", "rudder_deg", "lef_deg",
                                                "phat", "rhat"}


def test_grouped_cv_trains_structured_networks_too():
    from sysid.identification.crossval import iter_cv

    curve = list(iter_cv(TERMS, "y", TRAIN, n_folds=2, seed=0, family="structured",
                         schedule=("alpha",), epochs=3, hidden_layers=1, units=8,
                         batch_size=256))
    assert [r["epoch"] for r in curve] == [1, 2, 3]
    assert all(np.isfinite(r["cv_mse"]) and len(r["fold_mse"]) == 2 for r in curve)
    assert curve[-1]["cv_mse"] < curve[0]["cv_mse"]
