"""Actuators and leading-edge flap laws."""

import numpy as np
from numpy.testing import assert_allclose

from f16_model.actuators import DEFAULT_ACTUATORS, lef_dynamics, lef_static_deg
from f16_model.simulate import simulate
from f16_model.trim import trim
from f16_model.units import RAD2DEG


def test_static_lef_law_and_clip():
    assert_allclose(lef_static_deg(10.0, 300.0, 2000.0), 1.38 * 10 - 9.05 * 0.15 + 1.45)
    assert lef_static_deg(-10.0, 300.0, 2000.0) == 0.0
    assert lef_static_deg(40.0, 10.0, 2000.0) == 25.0


def test_lead_lag_is_unity_at_steady_state_and_doubles_instantly():
    # steady: z = alpha -> filtered alpha = alpha, z' = 0
    lef_dot, z_dot, cmd = lef_dynamics(5.0, 8.0, 8.0, 300.0, 2000.0)
    assert z_dot == 0.0
    assert_allclose(cmd, lef_static_deg(8.0, 300.0, 2000.0))
    # a sudden alpha step is seen doubled (high-frequency gain 2)
    _, _, cmd_step = lef_dynamics(5.0, 8.0, 9.0, 300.0, 2000.0)
    assert_allclose(cmd_step - cmd, 1.38 * 2.0)


def _elevator_step(step_deg, t_end=1.0, dt=0.005):
    tr = trim(500.0, 10000.0)
    n = int(round(t_end / dt)) + 1
    cmd = np.repeat(tr.controls.to_array()[None, :4], n, axis=0)
    cmd[1:, 1] += step_deg
    sim = simulate(tr.state.to_array()[None], cmd, dt_s=dt, substeps=4)
    return sim, float(tr.controls.elevator_deg)


def test_first_order_lag_small_step():
    sim, el0 = _elevator_step(0.5)
    t = sim.t_s[1:] - sim.t_s[1]
    want = el0 + 0.5 * (1 - np.exp(-20.2 * t))
    assert_allclose(sim.u[0, 1:, 1], want, atol=1e-8)
    assert_allclose(sim.u_cmd[0, 1:, 1], el0 + 0.5)


def test_rate_and_position_limits():
    sim, el0 = _elevator_step(-40.0)
    el = sim.u[0, :, 1]
    rate = np.diff(el) / np.diff(sim.t_s)
    assert rate.min() >= -60.0 - 1e-9
    assert_allclose(rate[1:20], -60.0, rtol=1e-12)       # rate limited at first
    assert el.min() >= -25.0 - 1e-9                        # position limit
    assert_allclose(el[-1], -25.0, atol=1e-3)


def test_actuator_table():
    g, pos, rate = DEFAULT_ACTUATORS.as_arrays()
    assert_allclose(g, 20.2)
    assert pos.tolist() == [25.0, 21.5, 30.0] and rate.tolist() == [60.0, 80.0, 120.0]
    assert_allclose(DEFAULT_ACTUATORS.elevator.time_constant_s, 0.0495, atol=1e-4)


def test_dynamic_flap_follows_schedule_in_trim():
    tr = trim(500.0, 10000.0)
    cmd = np.repeat(tr.controls.to_array()[None, :4], 101, axis=0)
    sim = simulate(tr.state.to_array()[None], cmd)
    assert_allclose(sim.u[0, :, 4], float(tr.controls.lef_deg), atol=1e-10)
    assert_allclose(sim.u_cmd[0, :, 4], float(tr.controls.lef_deg), atol=1e-10)
    assert_allclose(float(tr.controls.lef_deg),
                    lef_static_deg(float(tr.state.alpha_rad) * RAD2DEG, float(tr.qbar_psf),
                                   float(np.asarray(sim.outputs["ps_psf"])[0, 0])), rtol=1e-12)
