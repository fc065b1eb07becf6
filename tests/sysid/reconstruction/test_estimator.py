"""The data compatibility check (sysid.reconstruction): recovery of known sensor errors,
standard errors, identifiability flags, batching and bad input."""

import dataclasses

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from sysid.coefficients.preprocess import preprocess_logs
from sysid.reconstruction import (
    INPUT_BIASES,
    correct_logs,
    correction_error_deg,
    group_by_flight,
    reconstruct,
    reconstruct_flights,
    remove_true_errors,
    sensor_error_table,
)
from sysid.errors import CompatError, FlightLogError
from sysid.flighttest.flight import fly_points
from sysid.flighttest.flightlog import TRUTH_PREFIX, FlightLog, validate_log
from sysid.flighttest.sensors import SENSOR_PRESETS, apply_sensors

DEG = np.pi / 180.0
#: Known errors (measured = (1 + k) true + b), in the columns' units.
KNOWN = {"alpha_rad": 0.4 * DEG, "beta_rad": -0.3 * DEG, "p_rps": 0.05 * DEG,
         "q_rps": -0.04 * DEG, "r_rps": 0.03 * DEG, "ax_fps2": 0.05, "ay_fps2": -0.04,
         "az_fps2": 0.06}
KNOWN_SCALE = {"alpha_rad": 0.1, "beta_rad": 0.06}
_CHANNELS = ("alpha_rad", "beta_rad", "vt_fps", "mach", "alt_ft", "qbar_psf", "phi_rad",
             "theta_rad", "psi_rad", "p_rps", "q_rps", "r_rps", "ax_fps2", "ay_fps2", "az_fps2")


def _with_errors(log, bias=None, scale=None, noise=None, seed=0, name=None):
    """A copy of an ideal log with exact biases and scale factors, and the noise of a
    preset (no random biases), the errors recorded in meta as the sensor model does."""
    bias, scale = bias or {}, scale or {}
    d = log.data.copy()
    t = d["t_s"].to_numpy()
    if noise:
        truth = {c: d[TRUTH_PREFIX + c].to_numpy() for c in _CHANNELS}
        meas = apply_sensors(truth, noise, np.random.default_rng(seed), t)
        for c, v in meas.items():
            d[c] = v
    for c in _CHANNELS:
        v = d[c].to_numpy()
        d[c] = (1.0 + scale.get(c, 0.0)) * v + bias.get(c, 0.0)
    meta = dict(log.meta, sensor_errors={"bias": dict(bias), "scale": dict(scale),
                                         "delay_s": {}})
    if name:
        meta["test_point"] = name
    return FlightLog(d, meta)


@pytest.fixture(scope="module")
def lateral(ideal_logs):
    return [lg for lg in ideal_logs if lg.meta["manoeuvre"] != "short_period"]


def test_exact_errors_recovered_without_noise(ideal_logs):
    # A flight of mixed manoeuvres (one altitude of the quick campaign), ideal sensors
    # plus known errors: recovered to the integration accuracy.
    flight = [_with_errors(lg, KNOWN, KNOWN_SCALE) for lg in ideal_logs
              if lg.meta["alt_ft"] == ideal_logs[0].meta["alt_ft"]]
    res = reconstruct(flight, n_draws=0)
    assert res.unidentifiable == ()
    for c, b in KNOWN.items():
        tol = 2e-4 * DEG if c in ("alpha_rad", "beta_rad", "p_rps", "q_rps", "r_rps") else 2e-4
        assert_allclose(res.biases[c], b, atol=tol, err_msg=c)
    for c, k in KNOWN_SCALE.items():
        assert_allclose(res.scale_factors[c], k, atol=1e-4, err_msg=c)
    # The corrected logs are the ideal ones again (alpha within 1e-4 deg).
    for fixed, lg in zip(res.logs, [lg for lg in ideal_logs
                                    if lg.meta["alt_ft"] == ideal_logs[0].meta["alt_ft"]]):
        validate_log(fixed)
        assert_allclose(fixed.data["alpha_rad"], lg.data["alpha_rad"], atol=1e-4 * DEG)
        assert_allclose(fixed.data["q_rps"], lg.data["q_rps"], atol=2e-4 * DEG)
    assert (res.residuals["rms"] < 1e-2).all()


def test_noisy_errors_within_three_standard_errors(lateral):
    logs = [_with_errors(lg, KNOWN, KNOWN_SCALE, noise="flight_test_noise", seed=i)
            for i, lg in enumerate(lateral)]
    results = reconstruct_flights([[lg] for lg in logs])
    for res, lg in zip(results, logs):
        tab = sensor_error_table(res, lg)
        ok = tab[tab.identified]
        assert (ok.error_in_std < 3.0).all(), tab
        # The systematic error left in the vanes is within what the standard errors
        # of the bias and the scale allow at the record's largest angle.
        corr = correction_error_deg(res, lg, res.logs[0])
        for c in ("alpha_rad", "beta_rad"):
            bound = 3 * (res.std[c] + res.std[c.replace("_rad", "_scale")]
                         * np.abs(lg.data[TRUTH_PREFIX + c]).max()) / DEG
            assert corr[c] < bound, (c, corr[c], bound)
        # Measured noise levels come back (flight_test: 0.5 ft/s, 0.05 deg).
        assert_allclose(res.noise_std["vt_fps"], 0.5, rtol=0.15)
        assert_allclose(res.noise_std["alpha_rad"], 0.05 * DEG, rtol=0.15)


def test_zero_errors_give_estimates_consistent_with_zero(lateral):
    logs = [_with_errors(lg, noise="flight_test_noise", seed=10 + i, name=f"zero_{i}")
            for i, lg in enumerate(lateral[:2])]
    for res in reconstruct_flights([[lg] for lg in logs]):
        for name, sd in res.std.items():
            est = res.biases.get(name, res.scale_factors.get(name.replace("_scale", "_rad")))
            assert abs(est) < 3.0 * sd, (name, est, sd)


def test_batched_equals_one_by_one(lateral):
    logs = [_with_errors(lg, KNOWN, noise="flight_test_noise", seed=i)
            for i, lg in enumerate(lateral[:2])]
    batched = reconstruct_flights([[lg] for lg in logs])
    for lg, b in zip(logs, batched):
        alone = reconstruct(lg)
        for c in b.biases:
            assert_allclose(b.biases[c], alone.biases[c], rtol=0, atol=1e-12, err_msg=c)
            assert_allclose(b.std[c], alone.std[c], rtol=1e-9, err_msg=c)
        assert_allclose(b.logs[0].data["alpha_rad"], alone.logs[0].data["alpha_rad"],
                        rtol=0, atol=1e-14)


def test_standard_errors_match_the_spread_over_noise_draws(lateral):
    # The stated standard errors (measurement noise + the gyro/accelerometer noise's
    # share) against the spread of the estimates over 12 noise draws of one record.
    logs = [_with_errors(lateral[0], noise="flight_test_noise", seed=100 + k,
                         name=f"draw_{k}") for k in range(12)]
    res = reconstruct_flights([[lg] for lg in logs])
    for name in ("q_rps", "r_rps", "alpha_rad", "beta_rad", "ax_fps2"):
        est = np.array([r.biases[name] for r in res])
        sd = np.median([r.std[name] for r in res])
        # 12 draws: the sample s.d. is within a factor 2 of the truth with >99 % odds.
        assert 0.4 < est.std() / sd < 2.0, (name, est.std(), sd)
    # Without the input noise's share the gyro bounds are several times too small.
    assert np.median([r.std_white["q_rps"] for r in res]) < 0.3 * np.std(
        [r.biases["q_rps"] for r in res])


def test_unexcited_record_flags_unidentifiable_parameters(ideal_logs):
    # The hold before the input: steady, wings-level flight at one alpha.
    lg = ideal_logs[0]
    hold = lg.data[lg.data["t_s"] <= 2.5].reset_index(drop=True)
    log = _with_errors(FlightLog(hold, lg.meta), noise="flight_test_noise", seed=3)
    res = reconstruct(log)
    assert {"alpha_scale", "beta_scale"} <= set(res.unidentifiable)
    assert np.isinf(res.std["alpha_scale"])
    assert res.scale_factors["alpha_rad"] == 0.0
    validate_log(res.logs[0])


@pytest.fixture(scope="module")
def uncalibrated(quick):
    """One flight of another simulator's kind: 50 Hz logs with the accelerometer
    elsewhere (docs/flight-log.md allows both), the per-flight errors of the
    uncalibrated preset."""
    camp = dataclasses.replace(quick, log_rate_hz=50.0, record_s=12.0)
    pts = [p for p in quick.points if p.alt_ft == quick.points[0].alt_ft]
    return fly_points(pts, camp, sensors="flight_test_uncalibrated", seed=4,
                      accel_pos_ft=(12.0, -1.5, 2.0))


def test_other_simulator_rate_and_accelerometer_position(uncalibrated):
    logs = uncalibrated
    assert logs[0].meta["dt_s"] == pytest.approx(0.02)
    res = reconstruct(logs)
    tab = sensor_error_table(res, logs[0])
    assert tab.identified.all()
    assert (tab.error_in_std < 3.0).all(), tab
    for lg, fixed in zip(logs, res.logs):
        c = correction_error_deg(res, lg, fixed)
        assert c["alpha_rad"] < 0.02 and c["beta_rad"] < 0.02, c


def test_per_flight_presets_share_errors_within_a_flight(uncalibrated, noisy_logs):
    errs = [lg.meta["sensor_errors"] for lg in uncalibrated]
    assert len({lg.meta["flight"] for lg in uncalibrated}) == 1
    assert all(e == errs[0] for e in errs)
    assert 0.05 <= errs[0]["scale"]["alpha_rad"] <= 0.15
    assert 0.0 <= errs[0]["scale"]["beta_rad"] <= 0.1
    # flight_test: one flight per altitude of the quick campaign, biases only.
    flights = group_by_flight(noisy_logs)
    assert len(flights) == len({lg.meta["alt_ft"] for lg in noisy_logs}) == 2
    for flight in flights:
        e0 = flight[0].meta["sensor_errors"]
        assert e0["scale"] == {} and len(e0["bias"]) == 8
        assert all(lg.meta["sensor_errors"] == e0 for lg in flight)
    assert flights[0][0].meta["sensor_errors"] != flights[1][0].meta["sensor_errors"]
    # Logs without a flight (real data, per-record presets) are flights of their own.
    alone = [FlightLog(lg.data, {k: v for k, v in lg.meta.items() if k != "flight"})
             for lg in noisy_logs]
    assert len(group_by_flight(alone)) == len(alone)


def test_corrected_logs_give_coefficients_closer_to_the_truth(uncalibrated):
    logs = uncalibrated
    raw = preprocess_logs(logs)
    fixed = preprocess_logs(logs, compat=True)
    corrected, results = correct_logs(logs)
    assert len(results) == 1 and len(corrected) == len(logs)
    assert_allclose(fixed["clift"], preprocess_logs(corrected)["clift"], rtol=0, atol=0)
    ref = preprocess_logs([remove_true_errors(lg) for lg in logs])
    rms = lambda a, b: np.sqrt(np.mean((a - b) ** 2))  # noqa: E731
    for c in ("cd", "clift", "cy", "cm_ref", "cl_ref", "cn_ref"):
        # Systematic error (against the logs corrected with the true errors, so that
        # the noise cancels) at most a fifth of the uncorrected one...
        assert rms(fixed[c], ref[c]) < 0.2 * rms(raw[c], ref[c]), c
        # ...and the error against the truth (noise and differentiator included) not
        # larger: the moments' is the differentiator's, which a bias leaves alone.
        truth = raw[TRUTH_PREFIX + c]
        assert rms(fixed[c], truth) < 1.001 * rms(raw[c], truth), c


def test_wind_and_delay_options(lateral):
    lg = _with_errors(lateral[0], noise="flight_test_noise", seed=5)
    res = reconstruct(lg, wind=True, delay=True)
    assert res.delay_s is not None and res.wind_fps is not None
    table = res.parameters()
    assert {"wind_north_fps", "delay_s"} <= set(table.parameter)
    # Still air, no delay: each identified estimate is consistent with zero.
    for name in ("wind_north_fps", "wind_east_fps", "wind_down_fps", "delay_s"):
        if name not in res.unidentifiable:
            est = res.parameters().set_index("parameter").loc[name, "estimate"]
            assert abs(est) < 3 * res.std[name], name


def test_bad_input_raises_clear_errors(ideal_logs):
    lg = ideal_logs[0]
    with pytest.raises(CompatError, match="too short"):
        reconstruct(FlightLog(lg.data.iloc[:60].reset_index(drop=True), lg.meta))
    bad = lg.data.copy()
    bad.loc[10, "q_rps"] = np.nan
    with pytest.raises(FlightLogError, match="q_rps"):
        reconstruct(FlightLog(bad, lg.meta))
    with pytest.raises(FlightLogError, match="az_fps2"):
        reconstruct(FlightLog(lg.data.drop(columns=["az_fps2"]), lg.meta))
    flipped = lg.data.iloc[:400].reset_index(drop=True)
    flipped["az_fps2"] = -flipped["az_fps2"]          # wrong sign convention
    with pytest.raises(CompatError, match="does not fit|diverged|converge"):
        reconstruct(FlightLog(flipped, lg.meta), n_draws=0)
    with pytest.raises(CompatError, match="unknown parameter"):
        reconstruct(lg, fixed=("theta_bias",))
    with pytest.raises(CompatError, match="n_draws"):
        reconstruct(lg, n_draws=-1)


def test_result_tables(lateral):
    res = reconstruct(_with_errors(lateral[0], KNOWN, noise="flight_test_noise", seed=8))
    assert set(res.biases) == {"alpha_rad", "beta_rad", *INPUT_BIASES}
    assert set(res.residuals.channel) == {"vt_fps", "alpha_rad", "beta_rad", "phi_rad",
                                          "theta_rad", "psi_rad", "alt_ft"}
    assert isinstance(res.correlation, pd.DataFrame)
    assert_allclose(np.diag(res.correlation.to_numpy()), 1.0, atol=1e-9)
    assert res.logs[0].meta["compat"]["biases"]["alpha_rad"] == res.biases["alpha_rad"]
    assert list(res.initial_states.columns)[:2] == ["record", "u_fps"]
    assert "flight_test_uncalibrated" in SENSOR_PRESETS
