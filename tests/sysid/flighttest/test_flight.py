"""Flying campaigns: input sizing, requirements, sensor model, determinism."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sysid.flighttest.flight import fly_points, requirement_met
from sysid.flighttest.flightlog import MEASURED_COLUMNS, validate_log
from sysid.flighttest.sensors import SENSOR_PRESETS, SensorPreset, apply_sensors
from sysid.kinematics import accel_to_cg, accelerometer_reading


def test_requirements_met_by_sizing(ideal_logs):
    for log in ideal_logs:
        m = log.meta
        assert m["requirement_met"] and m["amplitude_sized"] and not m["left_tables"]
        aim = 4.0 if m["manoeuvre"] == "short_period" else m["target_deg"]
        assert abs(m["peak_response_deg"] - aim) < 0.05 * aim
        validate_log(log)


def test_requirement_rule(quick):
    sp = quick.select("short_period")[0]
    btb = quick.select("bank_to_bank")[0]
    assert requirement_met(sp, 4.0) == (True, True)
    assert requirement_met(sp, 7.0) == (True, False)      # acceptable, not desired
    assert requirement_met(sp, 9.0) == (False, False)
    assert requirement_met(btb, 35.9) == (True, True) and requirement_met(btb, 36.1)[0] is False


def test_ideal_sensors_equal_truth(ideal_logs):
    df = ideal_logs[0].data
    for c in MEASURED_COLUMNS:
        if c != "t_s":
            assert np.array_equal(df[c].to_numpy(), df["true_" + c].to_numpy()), c
    # the accelerometer is away from the c.g.: its reading differs from the c.g. value
    assert not np.allclose(df["az_fps2"], df["true_az_cg_fps2"])


def test_sensor_position_transfer_exact_on_truth(ideal_logs):
    for log in ideal_logs:
        df = log.data
        om = df[["true_p_rps", "true_q_rps", "true_r_rps"]].to_numpy()
        omd = df[["true_pdot_rps2", "true_qdot_rps2", "true_rdot_rps2"]].to_numpy()
        a_s = df[["true_ax_fps2", "true_ay_fps2", "true_az_fps2"]].to_numpy()
        a_cg = df[["true_ax_cg_fps2", "true_ay_cg_fps2", "true_az_cg_fps2"]].to_numpy()
        assert_allclose(accel_to_cg(a_s, om, omd, log.meta["accel_pos_ft"]), a_cg,
                        rtol=0, atol=1e-12)


def test_kinematics_against_hand_case():
    # pure pitch acceleration q_dot = 2 rad/s^2, sensor 3 ft ahead: a_z = -q_dot * x
    a = accelerometer_reading(np.zeros(3), np.zeros(3), np.array([0.0, 2.0, 0.0]),
                              [3.0, 0.0, 0.0])
    assert_allclose(a, [0.0, 0.0, -6.0], atol=1e-15)
    # steady roll p = 1 rad/s, sensor 2 ft right: centripetal a_y = -p^2 * y
    a = accelerometer_reading(np.zeros(3), np.array([1.0, 0, 0]), np.zeros(3), [0, 2.0, 0])
    assert_allclose(a, [0.0, -2.0, 0.0], atol=1e-15)


@pytest.mark.slow          # 63 s
def test_same_seed_same_logs_and_subsets(quick, noisy_logs):
    again = fly_points(quick.points[1:3], quick, sensors="flight_test", seed=7)
    for a, b in zip(again, noisy_logs[1:3]):
        assert a.equals(b)          # a sub-batch flies exactly like the full batch
    other = fly_points(quick.points[:1], quick, sensors="flight_test", seed=8)[0]
    assert not np.array_equal(other.data["q_rps"], noisy_logs[0].data["q_rps"])
    assert np.array_equal(other.data["true_q_rps"], noisy_logs[0].data["true_q_rps"])


def test_flight_test_noise_statistics():
    rng = np.random.default_rng(0)
    t = np.arange(20000) * 0.01
    truth = {"q_rps": np.sin(t), "alpha_rad": np.zeros_like(t)}
    pre = SENSOR_PRESETS["flight_test"]
    out = apply_sensors(truth, pre, rng, t)
    err = out["q_rps"] - truth["q_rps"]
    assert_allclose(err.std(), pre.noise["q_rps"], rtol=0.03)
    # a constant bias: the mean error is a draw of N(0, sigma_b), far above the noise's
    # standard error sigma/sqrt(n) only if sigma_b >> that; just check it is finite
    assert np.isfinite(err.mean())
    delayed = apply_sensors({"x": t.copy()}, SensorPreset("d", delay_s={"x": 0.02}), rng, t)
    assert_allclose(delayed["x"][2:], t[:-2], atol=1e-12)     # 20 ms = 2 samples late


def test_noisy_logs_differ_from_truth_by_the_preset(noisy_logs):
    df = noisy_logs[0].data
    err = df["p_rps"] - df["true_p_rps"]
    sig = SENSOR_PRESETS["flight_test"].noise["p_rps"]
    assert 0.8 * sig < (err - err.mean()).std() < 1.2 * sig


@pytest.mark.slow
def test_thesis_campaign_meets_every_requirement():
    from sysid.flighttest.campaign import thesis_campaign
    camp = thesis_campaign()
    logs = fly_points(camp.points, camp)
    assert all(lg.meta["requirement_met"] for lg in logs)
    assert not any(lg.meta["left_tables"] for lg in logs)
