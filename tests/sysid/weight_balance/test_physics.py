"""Weight-and-balance physics: the fixed-layer identities on trimmed points."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from f16_model import AircraftParams, aero_coefficients
from f16_model.trim import trim
from sysid.weight_balance.physics import G_DYNAMICS_FPS2, weight_from_cz, xcg_from_cm


@pytest.mark.parametrize("fidelity", ["hifi", "lofi"])
@pytest.mark.parametrize("thrust", [None, "idle", "max"])
def test_identities_give_the_exact_weight_and_cg_of_trims(fidelity, thrust):
    w = np.array([18000.0, 22000.0, 26000.0, 30000.0])[:, None]
    xcg = np.array([0.20, 0.2667, 0.3333, 0.40])[None, :]
    p = AircraftParams().with_weight(w, xcg)
    kw = {} if thrust is None else {"thrust_lbf": p.thrust_idle_lbf if thrust == "idle"
                                    else p.thrust_max_lbf}
    tr = trim(mach=0.6, alt_ft=15000.0, params=p, fidelity=fidelity, balance="sideslip", **kw)
    assert tr.success.all() and (tr.state.phi_rad == 0).all()
    co = aero_coefficients(tr.state, tr.controls, p, fidelity)
    weight = weight_from_cz(co.cz, tr.qbar_psf, tr.state.theta_rad)
    assert_allclose(weight, np.broadcast_to(w, weight.shape), rtol=1e-10)
    assert_allclose(xcg_from_cm(co.cm_ref, co.cz), np.broadcast_to(xcg, weight.shape),
                    rtol=0, atol=1e-10)
    assert_allclose(p.weight_lbf, p.mass_slug * G_DYNAMICS_FPS2)


def test_a_banked_trim_breaks_the_wings_level_identity():
    """The default hi-fi trim banks ~0.7 deg: cos(phi) then enters the weight."""
    tr = trim(500.0, 0.0)
    co = aero_coefficients(tr.state, tr.controls)
    w = weight_from_cz(co.cz, tr.qbar_psf, tr.state.theta_rad)
    assert_allclose(w / np.cos(tr.state.phi_rad), AircraftParams().weight_lbf, rtol=1e-10)
    assert abs(w - AircraftParams().weight_lbf) > 0.5


def test_wb_data_small_grid():
    from sysid.weight_balance.data import (
        ALPHA_MAX_DEG,
        GAMMA_MAX_DEG,
        WBSpec,
        mach_range,
        wb_trims,
    )
    from sysid.weight_balance.physics import weight_from_cz, xcg_from_cm

    spec = WBSpec(altitudes_ft=(0.0, 20000.0), mach_step=0.0, n_mach=3,
                  weights_lbf=(18000.0, 30000.0), xcgs=(0.2, 0.4), noise_weight_lbf=200.0,
                  noise_xcg=0.015)
    d = wb_trims(spec, seed=4)
    again = wb_trims(spec, seed=4)
    assert d.equals(again)                                   # same seed, same labels
    assert d.attrs["requested"] == 2 * 3 * 2 * 2 * 3
    assert len(d) + d.attrs["failed"] == d.attrs["requested"]
    assert d["alpha_deg"].max() <= ALPHA_MAX_DEG + 1e-9
    assert np.degrees(np.abs(d["gamma_rad"])).max() <= GAMMA_MAX_DEG + 1e-9
    assert_allclose(weight_from_cz(d["cz"], d["qbar_psf"], d["theta_rad"]), d["weight_lbf"],
                    rtol=1e-10)
    assert_allclose(xcg_from_cm(d["cm_ref"], d["cz"]), d["xcg"], atol=1e-10)
    noise = d["weight_label_lbf"] - d["weight_lbf"]
    assert 100 < noise.std() < 300 and (noise != 0).all()
    lo, hi = mach_range([0.0], [18000.0, 30000.0], [0.2, 0.4])[0]
    sea = d[d.alt_ft == 0]
    assert sea["mach"].min() == pytest.approx(lo) and sea["mach"].max() == pytest.approx(hi)
    # at sea level the 900 lbf/ft^2 limit comes before Mach 0.8
    assert_allclose(0.5 * 2.377e-3 * (hi * np.sqrt(1.4 * 1716.3 * 519.0)) ** 2, 900.0,
                    rtol=1e-9)


def test_stall_limit_equals_the_whole_grid_search():
    """mach_range screens on the heaviest rows first; the answer must be the lowest Mach
    (0.005 grid) at which every weight and c.g. trims, found by trimming them all."""
    from sysid.weight_balance.data import ALPHA_MAX_DEG, mach_range

    weights, xcgs = (18000.0, 24000.0, 30000.0), (0.2, 0.3, 0.4)
    alts = np.array([0.0, 25000.0, 40000.0])
    machs = np.arange(0.10, 0.8001, 0.005)
    w, x = np.meshgrid(weights, xcgs, indexing="ij")
    p = AircraftParams().with_weight(w.ravel()[None, None, :], x.ravel()[None, None, :])
    tr = trim(mach=machs[None, :, None], alt_ft=alts[:, None, None], params=p,
              balance="sideslip", alpha_max_deg=ALPHA_MAX_DEG, errors="ignore")
    first = machs[np.argmax(tr.success.all(axis=-1), axis=1)]
    got = [lo for lo, _ in mach_range(alts, weights, xcgs)]
    assert_allclose(got, first, rtol=0, atol=1e-12)


@pytest.mark.parametrize("fidelity", ["hifi", "lofi"])
def test_thrust_has_no_pitching_moment_and_no_z_force(fidelity):
    """The paper's eq. (17) gamma term is the neutral point's distance from the thrust
    axis (eq. A18); in this plant thrust acts along body x through the c.g., so thrust
    (hence gamma at fixed Mach, alpha, elevator) changes neither q_dot nor the body z
    specific force, and the term vanishes."""
    from f16_model import Controls, State, plant

    rng = np.random.default_rng(0)
    n = 50
    st = State(alt_ft=rng.uniform(0, 40000, n), vt_fps=rng.uniform(300, 800, n),
               alpha_rad=np.radians(rng.uniform(-2, 20, n)),
               beta_rad=np.radians(rng.uniform(-3, 3, n)),
               theta_rad=np.radians(rng.uniform(-20, 30, n)),
               p_rps=rng.uniform(-0.2, 0.2, n), q_rps=rng.uniform(-0.2, 0.2, n),
               r_rps=rng.uniform(-0.2, 0.2, n))
    ctl = dict(elevator_deg=rng.uniform(-10, 10, n), aileron_deg=rng.uniform(-5, 5, n),
               rudder_deg=rng.uniform(-5, 5, n), lef_deg=rng.uniform(0, 20, n))
    lo = plant(st, Controls(thrust_lbf=1000.0, **ctl), fidelity=fidelity)
    hi = plant(st, Controls(thrust_lbf=19000.0, **ctl), fidelity=fidelity)
    q = 10      # q_dot in the state-derivative order
    assert_allclose(hi.xdot[:, q], lo.xdot[:, q], rtol=0, atol=1e-12)
    assert_allclose(hi.az_fps2, lo.az_fps2, rtol=0, atol=1e-12)
    assert np.all(hi.ax_fps2 - lo.ax_fps2 > 10.0)      # thrust is along body x
