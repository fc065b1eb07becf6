"""Trim: published reference values, residuals, vectorisation, failures."""

import json
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from f16_model import AircraftParams, TrimError, nlplant
from f16_model.errors import InputError
from f16_model.trim import trim
from f16_model.units import RAD2DEG

PUBLISHED = json.loads((Path(__file__).parents[1] / "data" / "published_trim.json").read_text())
PV = PUBLISHED["values"]


def test_reference_cost_reproduces_published_digits():
    r = trim(500.0, 0.0, method="reference")
    assert bool(r.success)
    # half a unit in the last published digit
    assert abs(float(r.state.alpha_rad) * RAD2DEG - PV["alpha_deg"]) <= 5e-6
    assert abs(float(r.controls.thrust_lbf) - PV["thrust_lbf"]) <= 5e-3
    assert abs(float(r.controls.elevator_deg) - PV["elevator_deg"]) <= 5e-6
    assert abs(float(r.controls.aileron_deg) - PV["aileron_deg"]) <= 5e-6
    assert abs(float(r.controls.rudder_deg) - PV["rudder_deg"]) <= 5e-6
    assert float(r.state.beta_rad) == 0.0 and float(r.state.phi_rad) == 0.0


def test_exact_trim_agrees_with_published_and_has_zero_residual():
    r = trim(500.0, 0.0)
    assert abs(float(r.state.alpha_rad) * RAD2DEG - PV["alpha_deg"]) < 0.002
    assert abs(float(r.controls.elevator_deg) - PV["elevator_deg"]) < 0.002
    assert abs(float(r.controls.thrust_lbf) - PV["thrust_lbf"]) < 1.0
    assert float(r.max_residual) < 1e-12
    assert abs(float(r.state.phi_rad) * RAD2DEG) < 1.0      # small balancing bank
    # the operating point through the reference kernel: all 12 derivatives at rest
    xdot = nlplant(r.as_xu())[:12]
    assert_allclose(xdot[3:], 0.0, atol=1e-12)
    assert_allclose(xdot[2], 0.0, atol=1e-9)


def test_residuals_near_zero_across_a_grid():
    mach = np.linspace(0.35, 0.8, 6)[:, None, None, None]
    alt = np.array([0.0, 15000.0, 30000.0])[None, :, None, None]
    w = np.array([18000.0, 30000.0])[None, None, :, None]
    xcg = np.array([0.2, 0.4])[None, None, None, :]
    r = trim(mach=mach, alt_ft=alt, params=AircraftParams().with_weight(w, xcg))
    assert r.success.shape == (6, 3, 2, 2) and r.success.all()
    assert r.max_residual.max() < 1e-10
    assert_allclose(r.mach, np.broadcast_to(mach, r.mach.shape), rtol=1e-12)
    # lift balances weight: -Cz qbar S ~ W cos(alpha) in level flight (thrust adds a bit)
    assert (r.state.alpha_rad[..., 1, :] > r.state.alpha_rad[..., 0, :]).all()


def test_batch_equals_single_trims():
    v = np.array([350.0, 500.0, 700.0])
    h = np.array([0.0, 10000.0, 25000.0])
    batch = trim(v, h)
    for i in range(3):
        one = trim(v[i], h[i])
        assert_allclose(batch.controls.to_array()[i], one.controls.to_array(), rtol=1e-9,
                        atol=1e-9)
        assert_allclose(batch.state.to_array()[i], one.state.to_array(), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("gamma_deg", [-2.0, 3.0, 10.0])
def test_climb_and_descent(gamma_deg):
    r = trim(600.0, 10000.0, gamma_deg=gamma_deg)
    assert float(r.max_residual) < 1e-10
    hdot = r.residual[..., 2]
    assert_allclose(hdot, 600.0 * np.sin(np.radians(gamma_deg)), rtol=1e-10, atol=1e-9)
    assert_allclose(float(r.gamma_rad) * RAD2DEG, gamma_deg, rtol=1e-12)


def test_thrust_given_frees_the_flight_path_angle():
    p = AircraftParams()
    idle = trim(mach=0.5, alt_ft=10000.0, thrust_lbf=p.thrust_idle_lbf)
    level = trim(mach=0.5, alt_ft=10000.0)
    mx = trim(mach=0.5, alt_ft=10000.0, thrust_lbf=p.thrust_max_lbf)
    assert float(idle.gamma_rad) < 0 < float(mx.gamma_rad)
    assert float(idle.max_residual) < 1e-10 and float(mx.max_residual) < 1e-10
    # thrust at the level trim gives back gamma = 0
    back = trim(mach=0.5, alt_ft=10000.0, thrust_lbf=float(level.controls.thrust_lbf))
    assert abs(float(back.gamma_rad)) < 1e-9
    assert_allclose(float(back.state.alpha_rad), float(level.state.alpha_rad), atol=1e-10)


def test_lofi_trim_is_symmetric():
    r = trim(500.0, 0.0, fidelity="lofi")
    assert float(r.max_residual) < 1e-10
    assert float(r.controls.aileron_deg) == 0.0 and float(r.controls.rudder_deg) == 0.0
    assert float(r.controls.lef_deg) == 0.0 and float(r.state.phi_rad) == 0.0


def test_mixed_fidelity_batch():
    r = trim(np.array([500.0, 500.0]), 0.0, fidelity=np.array([1, 0]))
    hi, lo = trim(500.0, 0.0), trim(500.0, 0.0, fidelity="lofi")
    assert_allclose(r.controls.thrust_lbf, [float(hi.controls.thrust_lbf),
                                            float(lo.controls.thrust_lbf)], rtol=1e-8)


def test_stall_limit_names_the_condition():
    with pytest.raises(TrimError, match=r"V = 200.0 ft/s.*alpha .* above the admissible 20 deg") as ei:
        trim(np.array([500.0, 200.0]), 0.0, alpha_max_deg=20.0)
    assert list(ei.value.failed) == [1]
    assert ei.value.result.success.tolist() == [True, False]


def test_thrust_out_of_range():
    with pytest.raises(TrimError, match=r"thrust .* outside \[1000, 19000\] lbf"):
        trim(400.0, 0.0, gamma_deg=75.0)


def test_no_trim_at_very_low_speed_high_altitude():
    r = trim(mach=0.2, alt_ft=40000.0, errors="ignore")
    assert not bool(r.success) and r.reason.item() != ""


def test_ignore_mode_returns_mask():
    r = trim(np.array([120.0, 500.0]), 0.0, alpha_max_deg=20.0, errors="ignore")
    assert r.success.tolist() == [False, True]
    assert "alpha" in r.reason[0] and r.reason[1] == ""


def test_bad_input():
    with pytest.raises(InputError, match="exactly one"):
        trim(500.0, 0.0, mach=0.5)
    with pytest.raises(InputError, match="NaN"):
        trim(np.array([500.0, np.nan]), 0.0)
    with pytest.raises(InputError, match="positive"):
        trim(-10.0, 0.0)
    with pytest.raises(InputError, match="method"):
        trim(500.0, 0.0, method="fminsearch")


def test_sideslip_balance_keeps_the_wings_level():
    r = trim(500.0, 0.0, balance="sideslip")
    assert float(r.state.phi_rad) == 0.0 and abs(float(r.state.beta_rad)) > 0
    assert float(r.max_residual) < 1e-12
    # alpha and thrust stay close to the published (least-squares) trim
    assert abs(float(r.state.alpha_rad) * RAD2DEG - PV["alpha_deg"]) < 0.01
    assert abs(float(r.controls.thrust_lbf) - PV["thrust_lbf"]) < 3.0
    with pytest.raises(InputError, match="balance"):
        trim(500.0, 0.0, balance="roll")
