"""Local derivatives: the plant's finite differences are exact where its build-up is
linear or quadratic in the input (inside one table cell), and a model's finite
differences equal a structured model's identified functions."""

from types import SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from f16_model.units import DEG2RAD
from sysid.identification.derivatives import (
    TARGETS,
    DerivativeError,
    model_derivatives,
    plant_coefficient,
    plant_derivatives,
)
from sysid.identification.features import custom
from sysid.identification.networks import Normaliser
from sysid.identification.structured import NumpyStructured

N = 40
_RNG = np.random.default_rng(0)
STATES = {"alpha_rad": _RNG.uniform(-5, 30, N) * DEG2RAD,
          "beta_rad": _RNG.uniform(-10, 10, N) * DEG2RAD,
          "elevator_deg": np.full(N, 5.0),          # the middle of the 0..10 deg cell
          "aileron_deg": _RNG.uniform(-10, 10, N), "rudder_deg": _RNG.uniform(-10, 10, N),
          "lef_deg": _RNG.uniform(0, 25, N), "phat": _RNG.uniform(-0.05, 0.05, N),
          "qhat": _RNG.uniform(-0.02, 0.02, N), "rhat": _RNG.uniform(-0.05, 0.05, N)}


@pytest.mark.parametrize("target", TARGETS)
def test_elevator_slope_inside_one_cell_does_not_depend_on_the_step(target):
    # Each coefficient is at most quadratic in the elevator inside one breakpoint cell
    # (a linear table times the linear eta of Cm), where a central difference is exact.
    small = plant_derivatives(target, STATES, ["elevator_deg"])["elevator_deg"]
    large = plant_derivatives(target, STATES, ["elevator_deg"],
                              steps={"elevator_deg": 4.0})["elevator_deg"]
    assert np.isfinite(small).all()
    assert_allclose(small, large, rtol=1e-7, atol=1e-12)


@pytest.mark.parametrize("target", TARGETS)
def test_rate_derivatives_are_the_slope_of_a_linear_build_up(target):
    d = plant_derivatives(target, STATES, ["phat", "qhat", "rhat"])
    for v in ("phat", "qhat", "rhat"):
        zero = dict(STATES, **{v: np.zeros(N)})
        one = dict(STATES, **{v: np.full(N, 0.01)})
        secant = (plant_coefficient(target, one) - plant_coefficient(target, zero)) / 0.01
        assert_allclose(d[v], secant, rtol=1e-7, atol=1e-10)


def test_pitch_damping_is_negative_and_drag_grows_with_alpha():
    # Physical signs of the F-16 tables at moderate alpha (0-20 deg).
    states = dict(STATES, alpha_rad=np.linspace(0, 20, N) * DEG2RAD, beta_rad=np.zeros(N))
    d = plant_derivatives("cm_ref", states, ["qhat", "elevator_deg"])
    assert (d["qhat"] < 0).all() and (d["elevator_deg"] < 0).all()
    dd = plant_derivatives("cd", states, ["alpha_rad"])["alpha_rad"]
    assert (dd[states["alpha_rad"] > 5 * DEG2RAD] > 0).all()


def test_rows_at_the_table_edges_are_nan():
    edge = dict(STATES, alpha_rad=np.full(N, 45.0 * DEG2RAD))
    d = plant_derivatives("cm_ref", edge, ["alpha_rad", "qhat"])
    assert np.isnan(d["alpha_rad"]).all() and np.isnan(d["qhat"]).all()


def test_model_differences_equal_a_structured_models_functions():
    rng = np.random.default_rng(1)
    x_scaler, y_scaler = Normaliser().fit(rng.normal(size=(50, 3))), Normaliser()
    y_scaler.mean_, y_scaler.scale_ = np.array([0.01]), np.array([0.02])
    net = NumpyStructured(
        custom("t", ("elevator", "qhat")), ("alpha",),
        [rng.normal(size=(1, 8)), rng.normal(size=(8, 3))],
        [rng.normal(size=8), rng.normal(size=3)], "tanh", x_scaler, y_scaler)
    d = model_derivatives(net, STATES, ["elevator_deg", "qhat"])
    g = net.derivatives(STATES)
    assert_allclose(d["elevator_deg"], g["elevator"], rtol=1e-7)
    assert_allclose(d["qhat"], g["qhat"], rtol=1e-7)


def test_bad_requests_are_named():
    with pytest.raises(DerivativeError, match="unknown target 'cx'; valid: cd, clift"):
        plant_coefficient("cx", STATES)
    with pytest.raises(DerivativeError, match="no column 'lef_deg'"):
        plant_coefficient("cd", {k: v for k, v in STATES.items() if k != "lef_deg"})
    with pytest.raises(DerivativeError, match="no column 'mach' to differentiate by"):
        plant_derivatives("cd", STATES, ["mach"])
    with pytest.raises(DerivativeError, match="no finite-difference step for 'vt_fps'"):
        model_derivatives(SimpleNamespace(predict=lambda d: d["vt_fps"]),
                          dict(STATES, vt_fps=np.ones(N)), ["vt_fps"])


def test_a_model_reading_the_dimensional_rate_sees_the_nondimensional_step():
    # q_rps = qhat * 2 V / cbar with the F-16's cbar 11.32 ft; a model of q alone has the
    # derivative by qhat of the chain rule, as a model of qhat has.
    cbar, vt = 11.32, np.linspace(400, 900, N)
    states = dict(STATES, vt_fps=vt, q_rps=STATES["qhat"] * 2 * vt / cbar)
    by_q = SimpleNamespace(predict=lambda d: 3.0 * np.asarray(d["q_rps"], float))
    d = model_derivatives(by_q, states, ["qhat"])["qhat"]
    assert_allclose(d, 3.0 * 2 * vt / cbar, rtol=1e-9)
    by_hat = SimpleNamespace(predict=lambda d: 3.0 * np.asarray(d["qhat"], float))
    assert_allclose(model_derivatives(by_hat, states, ["qhat"])["qhat"], 3.0, rtol=1e-9)
