"""Plant: atmosphere, equations of motion, nlplant contract, batching invariants."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from f16_model import (
    AircraftParams,
    Controls,
    State,
    aero_coefficients,
    atmosphere,
    nlplant,
    plant,
)
from f16_model.errors import InputError, OutOfTableRangeError
from f16_model.units import DEG2RAD


def _random_xu(rng, n, flag=None):
    xu = np.zeros((n, 18))
    xu[:, 0:2] = rng.uniform(-1e4, 1e4, (n, 2))
    xu[:, 2] = rng.uniform(0, 45000, n)
    xu[:, 3] = rng.uniform(-1.0, 1.0, n)
    xu[:, 4] = rng.uniform(-0.5, 0.5, n)
    xu[:, 5] = rng.uniform(-3, 3, n)
    xu[:, 6] = rng.uniform(200, 900, n)
    xu[:, 7] = rng.uniform(-10, 40, n) * DEG2RAD
    xu[:, 8] = rng.uniform(-20, 20, n) * DEG2RAD
    xu[:, 9:12] = rng.uniform(-1, 1, (n, 3))
    xu[:, 12] = rng.uniform(1000, 19000, n)
    xu[:, 13] = rng.uniform(-25, 25, n)
    xu[:, 14] = rng.uniform(-21.5, 21.5, n)
    xu[:, 15] = rng.uniform(-30, 30, n)
    xu[:, 16] = rng.uniform(0, 25, n)
    xu[:, 17] = rng.integers(0, 2, n) if flag is None else flag
    return xu


def test_atmosphere_reference_law():
    h = np.array([0.0, 10000.0, 34999.0, 35000.0, 40000.0])
    atm = atmosphere(h, 500.0)
    tfac = 1 - 0.703e-5 * h
    temp = np.where(h >= 35000, 390.0, 519 * tfac)
    rho = 2.377e-3 * tfac ** 4.14
    assert_allclose(atm.temp_degr, temp, rtol=1e-15)
    assert_allclose(atm.rho_slugft3, rho, rtol=1e-15)
    assert_allclose(atm.mach, 500 / np.sqrt(1.4 * 1716.3 * temp), rtol=1e-15)
    assert_allclose(atm.qbar_psf, 0.5 * rho * 500 ** 2, rtol=1e-15)
    assert_allclose(atm.ps_psf, 1715 * rho * temp, rtol=1e-15)
    assert atm.temp_degr[3] == 390.0 and atm.temp_degr[2] > 390.0   # freeze at 35,000 ft
    assert atm.rho_slugft3[4] < atm.rho_slugft3[3]                    # density keeps falling


@pytest.mark.parametrize("flag", [1.0, 0.0, None])
def test_batch_equals_rows_one_at_a_time(rng, flag):
    xu = _random_xu(rng, 50, flag)
    batch = nlplant(xu)
    rows = np.array([nlplant(row) for row in xu])
    assert_allclose(batch, rows, rtol=1e-14, atol=1e-300)


def test_leading_batch_shapes(rng):
    xu = _random_xu(rng, 24).reshape(2, 3, 4, 18)
    out = nlplant(xu)
    assert out.shape == (2, 3, 4, 18)
    assert_allclose(out.reshape(-1, 18), nlplant(xu.reshape(-1, 18)), rtol=1e-15)


def test_nlplant_is_built_on_the_api(rng):
    xu = _random_xu(rng, 10, 1.0)
    out = plant(State.from_array(xu[:, :12]), Controls.from_array(xu[:, 12:17]))
    ref = nlplant(xu)
    assert_allclose(out.xdot, ref[:, :12], rtol=1e-15)
    assert_allclose(np.stack([out.nx_g, out.ny_g, out.nz_g, out.mach, out.qbar_psf,
                              out.ps_psf], -1), ref[:, 12:], rtol=1e-15)


def test_kinematics_and_load_factor_definitions(rng):
    xu = _random_xu(rng, 30, 1.0)
    s = State.from_array(xu[:, :12])
    o = plant(s, Controls.from_array(xu[:, 12:17]))
    V, a, b = s.vt_fps, s.alpha_rad, s.beta_rad
    u, v, w = V * np.cos(a) * np.cos(b), V * np.sin(b), V * np.cos(b) * np.sin(a)
    # speed along the path: |d(position)/dt| equals V
    assert_allclose(np.linalg.norm(o.xdot[:, :3], axis=1), V, rtol=1e-12)
    th, ph = s.theta_rad, s.phi_rad
    p, q, r = s.p_rps, s.q_rps, s.r_rps
    # Nz from the reference formula, using the specific force (two gravity constants)
    assert_allclose(o.nz_g, -(o.wdot_fps2 + p * v - q * u) / 32.174 + np.cos(th) * np.cos(ph),
                    rtol=1e-9, atol=1e-12)
    assert_allclose(o.nx_g, (o.udot_fps2 + q * w - r * v) / 32.174 + np.sin(th),
                    rtol=1e-9, atol=1e-12)
    # u_dot = specific force + gravity + rotation terms, with g = 32.17
    assert_allclose(o.udot_fps2, r * v - q * w - 32.17 * np.sin(th) + o.ax_fps2, rtol=1e-12)


def test_coefficients_and_cg_transfer(rng):
    xu = _random_xu(rng, 20, 1.0)
    s, c = State.from_array(xu[:, :12]), Controls.from_array(xu[:, 12:17])
    co = aero_coefficients(s, c)
    assert_allclose(co.cm, co.cm_ref + co.cz * 0.05, rtol=1e-13, atol=1e-15)
    assert_allclose(co.cn, co.cn_ref - co.cy * 0.05 * 11.32 / 30, rtol=1e-13, atol=1e-15)
    # the reference point is independent of the c.g. and of the mass
    co2 = aero_coefficients(s, c, AircraftParams(xcg=0.25, mass_slug=700.0))
    assert_allclose(co2.cm_ref, co.cm_ref, rtol=1e-15)
    assert_allclose(co2.cm, co.cm_ref + co.cz * 0.10, rtol=1e-13, atol=1e-15)


def test_per_row_weight_and_cg(rng):
    xu = _random_xu(rng, 6, 1.0)
    s, c = State.from_array(xu[:, :12]), Controls.from_array(xu[:, 12:17])
    w = np.linspace(18000, 30000, 6)
    x = np.linspace(0.2, 0.4, 6)
    batched = plant(s, c, AircraftParams().with_weight(w, x)).xdot
    for i in range(6):
        one = plant(s[i], c[i], AircraftParams().with_weight(w[i], x[i])).xdot
        assert_allclose(batched[i], one, rtol=1e-14)
    assert AircraftParams().weight_lbf == pytest.approx(636.94 * 32.17)


def test_engine_momentum_default_zero(rng):
    xu = _random_xu(rng, 5, 1.0)
    s, c = State.from_array(xu[:, :12]), Controls.from_array(xu[:, 12:17])
    base = plant(s, c).xdot
    heng = plant(s, c, AircraftParams(heng_slugft2ps=160.0)).xdot
    assert_allclose(heng[:, :9], base[:, :9], rtol=1e-15)
    jy = 55814.0
    assert_allclose(heng[:, 10] - base[:, 10], -s.r_rps * 160 / jy, rtol=1e-9)


def test_errors(rng):
    with pytest.raises(InputError, match="18"):
        nlplant(np.zeros((3, 17)))
    xu = _random_xu(rng, 4, 1.0)
    xu[2, 17] = 0.5 + 1.0   # truncates to 1: fine
    nlplant(xu)
    xu[2, 17] = 2.0
    with pytest.raises(InputError, match="fi_flag"):
        nlplant(xu)
    xu[2, 17] = 1.0
    xu[3, 7] = 50 * DEG2RAD
    with pytest.raises(OutOfTableRangeError, match=r"alpha_deg = 50.*\[-20, 45\].*\(3,\)"):
        nlplant(xu)
    xu2 = xu.reshape(2, 2, 18)
    with pytest.raises(OutOfTableRangeError) as ei:
        nlplant(xu2)
    assert ei.value.index == (1, 1)
    # lo-fi rows of a mixed batch extrapolate instead
    xu[3, 17] = 0.0
    assert np.isfinite(nlplant(xu)).all()
    with pytest.raises(InputError, match="mass_slug"):
        AircraftParams(mass_slug=-1.0)
