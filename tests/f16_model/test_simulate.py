"""Batched RK4 simulation."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from f16_model import AircraftParams, Controls, State, aero_coefficients
from f16_model.errors import InputError, OutOfTableRangeError
from f16_model.manoeuvres import doublet, three_two_one_one
from f16_model.simulate import simulate
from f16_model.trim import trim


def _trim_and_hold(v, h, fidelity="hifi", n=2001):
    r = trim(v, h, fidelity=fidelity)
    cmd = np.repeat(r.controls.to_array()[..., None, :4], n, axis=-2)
    return r, cmd


@pytest.mark.parametrize("fidelity", ["hifi", "lofi"])
def test_trimmed_aircraft_stays_trimmed(fidelity):
    """20 s with no input: drift bounds |dV| < 1e-6 ft/s, angles and rates < 1e-9."""
    r, cmd = _trim_and_hold(np.array([400.0, 600.0, 800.0]),
                            np.array([5000.0, 20000.0, 30000.0]), fidelity)
    s = simulate(r.state, cmd, fidelity=fidelity)
    d = s.x[:, -1] - s.x[:, 0]
    assert np.abs(d[:, 6]).max() < 1e-6
    assert np.abs(d[:, [3, 4, 7, 8]]).max() < 1e-9
    assert np.abs(s.x[:, :, 9:12]).max() < 1e-9
    assert np.abs(d[:, 2]).max() < 1e-6


def test_rk4_fourth_order_convergence():
    r = trim(500.0, 10000.0)
    dt = 0.04
    t = np.arange(int(3 / dt) + 1) * dt
    cmd = np.repeat(r.controls.to_array()[None, :4], t.size, axis=0)
    cmd[:, 1] += doublet(t, 0.5, 0.4, start_s=0.2)   # small: no rate limiting
    x0 = r.state.to_array()[None]
    ref = simulate(x0, cmd, dt_s=dt, substeps=32).x[0, :, 7]
    err = [np.abs(simulate(x0, cmd, dt_s=dt, substeps=k).x[0, :, 7] - ref).max()
           for k in (2, 4, 8)]
    orders = np.log2(np.array(err[:-1]) / np.array(err[1:]))
    assert ((orders > 3.6) & (orders < 4.6)).all(), orders


def test_batch_equals_single_flights():
    r, cmd = _trim_and_hold(np.array([450.0, 700.0]), np.array([10000.0, 20000.0]), n=301)
    t = np.arange(301) * 0.01
    cmd[:, :, 1] += three_two_one_one(t, np.array([1.0, -0.5])[:, None], 0.3, start_s=0.5)[:, 0]
    p = AircraftParams().with_weight(np.array([20000.0, 25000.0]), np.array([0.3, 0.33]))
    r = trim(np.array([450.0, 700.0]), np.array([10000.0, 20000.0]), params=p)
    cmd[:, :, 0] = r.controls.thrust_lbf[:, None]
    cmd[:, 0, 1:] = r.controls.to_array()[:, 1:4]
    batch = simulate(r.state, cmd, params=p)
    for i in range(2):
        one = simulate(r.state.to_array()[i:i + 1], cmd[i:i + 1],
                       params=AircraftParams().with_weight(p.weight_lbf[i], p.xcg[i]))
        assert_allclose(batch.x[i], one.x[0], rtol=1e-12, atol=1e-12)


def test_logged_truth_is_consistent():
    r, cmd = _trim_and_hold(500.0, 10000.0, n=201)
    t = np.arange(201) * 0.01
    cmd[:, 1] += doublet(t, 2.0, 0.3, start_s=0.2)
    s = simulate(r.state.to_array()[None], cmd)
    co = aero_coefficients(State.from_array(s.x), Controls.from_array(s.u))
    for n in ("cx", "cy", "cz", "cl", "cm", "cn"):
        assert_allclose(getattr(s.coefficients, n), getattr(co, n), rtol=1e-13, atol=1e-15)
    # logged derivatives agree with the trajectory (central differences, O(dt^2))
    dalpha = np.gradient(s.x[0, :, 7], s.t_s)
    assert_allclose(dalpha[2:-2], s.xdot[0, 2:-2, 7], atol=2e-3)
    df = s.frame(0)
    assert {"t_s", "alpha_rad", "elevator_deg", "elevator_cmd_deg", "nz_g", "cm"} <= set(df)


def test_leaving_the_tables_names_flight_and_time():
    r, cmd = _trim_and_hold(np.array([500.0, 300.0]), np.array([10000.0, 10000.0]), n=601)
    cmd[1, 50:, 1] = -25.0      # full nose-up elevator on the slow flight
    with pytest.raises(OutOfTableRangeError, match=r"flight 1 left the tables between t = "):
        simulate(r.state, cmd)
    s = simulate(r.state, cmd, out_of_range="clamp")
    assert np.isfinite(s.x).all()


def test_bad_input():
    r, cmd = _trim_and_hold(500.0, 0.0, n=11)
    with pytest.raises(InputError, match="commands"):
        simulate(r.state.to_array()[None], cmd[:, :3])
    cmd[3, 1] = np.nan
    with pytest.raises(InputError, match="finite"):
        simulate(r.state.to_array()[None], cmd)


def test_flap_modes_and_mixed_fidelity():
    r = trim(np.array([500.0, 500.0]), 10000.0, fidelity=np.array([1, 0]))
    n = 201
    t = np.arange(n) * 0.01
    cmd = np.repeat(r.controls.to_array()[:, None, :4], n, axis=1)
    cmd[:, :, 1] += doublet(t, 2.0, 0.3, start_s=0.2)
    flags = np.array([1, 0])
    dyn = simulate(r.state, cmd, fidelity=flags)
    static = simulate(r.state, cmd, fidelity=flags, lef="static")
    fixed = simulate(r.state, cmd, fidelity=flags, lef=5.0)
    assert (dyn.u[1, :, 4] == 0).all() and (static.u[1, :, 4] == 0).all()   # lo-fi: no flap
    assert_allclose(fixed.u[0, :, 4], 5.0)
    # the static schedule follows alpha at once, the dynamic flap lags behind it
    from f16_model.actuators import lef_static_deg
    want = lef_static_deg(np.degrees(static.x[0, :, 7]), static.outputs["qbar_psf"][0],
                          static.outputs["ps_psf"][0])
    assert_allclose(static.u[0, :, 4], want, rtol=1e-12)
    assert np.abs(dyn.u[0, :, 4] - dyn.u_cmd[0, :, 4]).max() > 0.01
    # lo-fi rows do not depend on the flap mode
    assert_allclose(dyn.x[1], fixed.x[1], rtol=0, atol=0)


def test_linear_hold_of_constant_commands_is_zero_hold():
    """A constant command interpolates to itself: bit-identical to the zero-order hold."""
    r, cmd = _trim_and_hold(np.array([500.0]), np.array([10000.0]), n=101)
    a = simulate(r.state, cmd)
    b = simulate(r.state, cmd, hold="linear")
    assert np.array_equal(a.x, b.x)


def test_reflying_recorded_surfaces_reproduces_the_flight():
    """Recorded surfaces and flap, fed straight (first-order hold, no actuators), give
    back the actuated flight over 6 s: alpha within 3e-5 rad, q within 1e-4 rad/s,
    p within 1e-3 rad/s (measured 1.2e-5, 4.9e-5, 2.7e-4: the hold's interpolation
    error between 100 Hz samples; the zero-order hold is 30x worse)."""
    r = trim(np.array([500.0, 700.0]), np.array([10000.0, 20000.0]))
    t = np.arange(601) * 0.01
    cmd = np.repeat(r.controls.to_array()[:, None, :4], t.size, axis=1)
    cmd[:, :, 1] += three_two_one_one(t, 1.0, 0.3, start_s=0.5)
    cmd[:, :, 2] += doublet(t, 2.0, 0.5, start_s=1.0)
    flown = simulate(r.state, cmd)
    recorded = flown.u                               # thrust, surfaces, flap as flown
    again = simulate(r.state, recorded, actuators=None, lef="commanded", hold="linear")
    assert_allclose(again.x[..., 7], flown.x[..., 7], rtol=0, atol=3e-5)
    assert_allclose(again.x[..., 10], flown.x[..., 10], rtol=0, atol=1e-4)
    assert_allclose(again.x[..., 9], flown.x[..., 9], rtol=0, atol=1e-3)
    assert_allclose(again.u, recorded, rtol=0, atol=1e-12)
    zoh = simulate(r.state, recorded, actuators=None, lef="commanded")
    assert np.abs(zoh.x[..., 7] - flown.x[..., 7]).max() > \
        5 * np.abs(again.x[..., 7] - flown.x[..., 7]).max()


def test_commanded_flap_and_hold_errors():
    r, cmd = _trim_and_hold(np.array([500.0]), np.array([10000.0]), n=51)
    fixed = simulate(r.state, cmd, lef=5.0)
    five = np.concatenate([cmd, np.full(cmd.shape[:-1] + (1,), 5.0)], axis=-1)
    fed = simulate(r.state, five, lef="commanded")
    assert_allclose(fed.x, fixed.x, rtol=0, atol=1e-12)
    with pytest.raises(InputError, match="shape \\(B, T, 5\\)"):
        simulate(r.state, cmd, lef="commanded")
    with pytest.raises(InputError, match="hold must be"):
        simulate(r.state, cmd, hold="cubic")


def test_prescribed_states_follow_their_histories():
    """States prescribed with the flight's own histories give the same flight back
    (q within 1e-5 rad/s, measured 1.0e-6: the prescribed histories are interpolated
    linearly between samples), are logged exactly as given, and a
    prescribed alpha changes the rest of the flight as an input would."""
    r = trim(np.array([500.0]), np.array([10000.0]))
    t = np.arange(401) * 0.01
    cmd = np.repeat(r.controls.to_array()[:, None, :4], t.size, axis=1)
    cmd[:, :, 1] += three_two_one_one(t, 1.0, 0.3, start_s=0.5)
    free = simulate(r.state, cmd, hold="linear")
    names = ("alpha_rad", "vt_fps", "theta_rad")
    fed = simulate(r.state, cmd, hold="linear",
                   prescribed={n: free.state(n) for n in names})
    for n in names:
        assert np.array_equal(fed.state(n), free.state(n))
    assert_allclose(fed.state("q_rps"), free.state("q_rps"), rtol=0, atol=1e-5)
    assert_allclose(fed.state("alt_ft"), free.state("alt_ft"), rtol=0, atol=1e-3)
    other = simulate(r.state, cmd, hold="linear",
                     prescribed={"alpha_rad": free.state("alpha_rad") + 0.01})
    assert np.abs(other.state("q_rps") - free.state("q_rps")).max() > 1e-3
    with pytest.raises(InputError, match="not a state"):
        simulate(r.state, cmd, prescribed={"alpha": free.state("alpha_rad")})
    with pytest.raises(InputError, match="shape"):
        simulate(r.state, cmd, prescribed={"alpha_rad": np.zeros(7)})


def test_external_forces_and_moments_act_as_thrust_and_aerodynamics_would():
    """``external`` (B, T, 6): a force along body x flies as the same thrust would, a
    pitching moment as the same moment added to the aerodynamics; none leaves the flight
    bit for bit as it was."""
    r = trim(500.0, 10000.0)
    t = np.arange(301) * 0.01
    cmd = np.repeat(r.controls.to_array()[None, :4], t.size, axis=0)
    cmd[:, 1] += three_two_one_one(t, 1.0, 0.3, start_s=0.2)
    x0 = r.state.to_array()[None]
    base = simulate(x0, cmd, actuators=None)
    assert np.array_equal(simulate(x0, cmd, actuators=None, external=None).x, base.x)
    ext = np.zeros((t.size, 6))
    ext[:, 0] = 500.0                               # lbf along x
    more = cmd.copy()
    more[:, 0] += 500.0
    assert_allclose(simulate(x0, cmd, actuators=None, external=ext).x,
                    simulate(x0, more, actuators=None).x, rtol=1e-10, atol=1e-9)
    # A pitching moment of 2,000 ft lbf against Cm + M / (qbar S cbar).
    from f16_model.aero_model import TableAeroModel

    moment = 2000.0
    ext = np.zeros((t.size, 6))
    ext[:, 4] = moment
    tables = TableAeroModel()

    def with_moment(state, controls, ctx):
        c = np.array(tables(state, controls, ctx), float)
        p = ctx.params
        c[:, 4] += moment / (ctx.qbar_psf * p["s_ft2"] * p["cbar_ft"])
        return c

    got = simulate(x0, cmd, actuators=None, external=ext)
    want = simulate(x0, cmd, actuators=None, aero_model=with_moment)
    assert_allclose(got.x, want.x, rtol=1e-10, atol=1e-9)
    assert np.abs(got.x[:, -1, 7] - base.x[:, -1, 7]).max() > 1e-3   # it does act
    with pytest.raises(InputError, match="external has shape"):
        simulate(x0, cmd, external=np.zeros((t.size, 5)))
    with pytest.raises(InputError, match="external must be finite"):
        simulate(x0, cmd, external=np.full((t.size, 6), np.nan))


def test_the_whole_inertia_tensor_with_zero_products_is_the_f16s():
    """``inertia_products`` (0, 0) solves the moment equations with the whole tensor:
    the F-16's own formulas to rounding; non-zero products couple the axes."""
    r = trim(500.0, 10000.0)
    t = np.arange(301) * 0.01
    cmd = np.repeat(r.controls.to_array()[None, :4], t.size, axis=0)
    cmd[:, 2] += three_two_one_one(t, 2.0, 0.3, start_s=0.2)          # aileron
    x0 = r.state.to_array()[None]
    base = simulate(x0, cmd, actuators=None)
    zero = simulate(x0, cmd, actuators=None, inertia_products=(0.0, 0.0))
    assert_allclose(zero.x, base.x, rtol=1e-9, atol=1e-10)
    assert_allclose(zero.xdot, base.xdot, rtol=1e-8, atol=1e-10)
    coupled = simulate(x0, cmd, actuators=None, inertia_products=(2000.0, 2000.0))
    assert np.abs(coupled.x[0, :, 10] - base.x[0, :, 10]).max() > 1e-4  # pitch rate
    with pytest.raises(InputError, match="inertia_products has shape"):
        simulate(x0, cmd, inertia_products=(1.0, 2.0, 3.0))
