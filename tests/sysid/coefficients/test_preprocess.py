"""Preprocessing to total coefficients: against truth, differentiator choice, bad input."""

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from sysid.coefficients.preprocess import (
    COEFFICIENT_COLUMNS,
    preprocess,
    preprocess_logs,
)
from sysid.differentiate import DEFAULT_METHOD, differentiate
from sysid.errors import FlightLogError, PreprocessingError
from sysid.flighttest.flightlog import FlightLog

TRUE_RATES = ["true_pdot_rps2", "true_qdot_rps2", "true_rdot_rps2"]


def test_exact_with_true_angular_accelerations(ideal_logs):
    """Given the true angular accelerations, only rounding is left (1e-12 relative)."""
    for log in ideal_logs:
        d = preprocess(log, angular_accel_rps2=log.data[TRUE_RATES].to_numpy())
        for k in COEFFICIENT_COLUMNS:
            scale = max(np.abs(d["true_" + k]).max(), 1e-3)
            assert_allclose(d[k], d["true_" + k], rtol=0, atol=1e-12 * scale, err_msg=k)


@pytest.mark.parametrize("method,bound", [("central", 1e-4), (DEFAULT_METHOD, 4e-4)])
def test_ideal_sensors_match_truth_over_whole_manoeuvres(ideal_logs, method, bound):
    """Measured RMS errors over the quick campaign (all manoeuvre types): central
    <= 4.3e-5, filtered (8 Hz) <= 1.6e-4; bounds 1e-4 and 4e-4."""
    d = preprocess_logs(ideal_logs, method=method)
    for man in ("short_period", "bank_to_bank", "dutch_roll"):
        s = d[d.manoeuvre == man]
        for k in COEFFICIENT_COLUMNS:
            rms = np.sqrt(np.mean((s[k] - s["true_" + k]) ** 2))
            assert rms < bound, (man, k, rms)


def test_default_differentiator_is_near_the_best(noisy_logs):
    cands = [("central", {}), ("savgol", {}), ("savgol", {"window_s": 0.21}),
             ("filtered", {"cutoff_hz": 4.0}), ("filtered", {"cutoff_hz": 6.0}),
             ("filtered", {"cutoff_hz": 10.0}), (DEFAULT_METHOD, {})]
    errs = []
    for method, opts in cands:
        sq = 0.0
        for log in noisy_logs:
            om = log.data[["p_rps", "q_rps", "r_rps"]].to_numpy()
            d = differentiate(om, 0.01, method, **opts).derivative
            sq += ((d - log.data[TRUE_RATES].to_numpy()) ** 2).sum()
        errs.append(sq)
    assert errs[-1] <= 1.1 * min(errs)


def test_batch_equals_single(ideal_logs):
    batch = preprocess_logs(ideal_logs)
    single = pd.concat([preprocess(lg) for lg in ideal_logs], ignore_index=True)
    assert_allclose(batch[single.columns].to_numpy(), single.to_numpy(), rtol=1e-14,
                    atol=1e-14)
    assert set(batch["role"].cat.categories) == {"train", "validation"}
    # every manoeuvre sits entirely on one side of the split
    assert (batch.groupby("test_point", observed=True)["role"].nunique() == 1).all()


def test_log_without_truth_and_with_gear_columns(ideal_logs):
    log = ideal_logs[0]
    measured = FlightLog(log.measured.copy(), log.meta)
    d = preprocess(measured)
    assert not any(c.startswith("true_") for c in d.columns)
    df = log.measured.copy()
    df["lg_fz_lbf"] = 1000.0                       # a gear force changes CZ by F/(qbar S)
    d2 = preprocess(FlightLog(df, log.meta))
    assert_allclose(d["cz"] - d2["cz"], 1000.0 / (df["qbar_psf"] * log.meta["s_ft2"]),
                    rtol=1e-12)


def _broken(log, **changes):
    df = log.measured.copy()
    for col, fn in changes.items():
        df[col] = fn(df[col].to_numpy().copy())
    return FlightLog(df, log.meta)


def _nan_at_10(v):
    v[10] = np.nan
    return v


def _repeat_time(v):
    v[5] = v[4]
    return v


@pytest.mark.parametrize("change,message", [
    ({"q_rps": _nan_at_10}, r"'q_rps' has 1 NaN.*row 10"),
    ({"t_s": _repeat_time}, "not strictly increasing at row 5"),
    ({"qbar_psf": lambda v: v * 0.0}, "qbar_psf = 0 <= 0"),
    ({"alpha_rad": np.degrees}, "looks like degrees"),
    ({"mass_slug": lambda v: -v}, "mass_slug must be positive"),
])
def test_bad_input_raises_named_errors(ideal_logs, change, message):
    with pytest.raises(FlightLogError, match=message):
        preprocess(_broken(ideal_logs[0], **change))


def test_missing_column_and_meta(ideal_logs):
    log = ideal_logs[0]
    with pytest.raises(FlightLogError, match=r"lacks the column\(s\) \['r_rps'\]"):
        preprocess(FlightLog(log.data.drop(columns="r_rps"), log.meta))
    meta = dict(log.meta)
    del meta["accel_pos_ft"]
    with pytest.raises(FlightLogError, match="accel_pos_ft"):
        preprocess(FlightLog(log.data, meta))


def test_record_shorter_than_the_window(ideal_logs):
    short = FlightLog(ideal_logs[0].data.iloc[:10].reset_index(drop=True), ideal_logs[0].meta)
    with pytest.raises(PreprocessingError, match="samples"):
        preprocess(short)
    with pytest.raises(PreprocessingError, match="method"):
        preprocess(ideal_logs[0], method="spline")


def test_nondimensional_rates_are_formed_from_the_measured_rates(ideal_logs):
    """phat = p b/(2V), qhat = q cbar/(2V), rhat = r b/(2V), with the log's geometry."""
    for log in ideal_logs[:2]:
        d = preprocess(log)
        b, c = log.meta["b_ft"], log.meta["cbar_ft"]
        v = log.data["vt_fps"].to_numpy()
        assert_allclose(d["phat"], log.data["p_rps"] * b / (2 * v), rtol=1e-14, atol=0)
        assert_allclose(d["qhat"], log.data["q_rps"] * c / (2 * v), rtol=1e-14, atol=0)
        assert_allclose(d["rhat"], log.data["r_rps"] * b / (2 * v), rtol=1e-14, atol=0)


def test_alphadot_hat_is_the_differentiated_angle_of_attack(ideal_logs):
    """``alphadot_hat = alpha_dot cbar/(2V)`` with alpha differentiated by the run's
    differentiator: on a known signal, alpha = 0.05 + 0.02 sin(pi t), within 0.2 % of
    the analytic derivative's amplitude away from the record's ends (1 s each); and
    exactly the differentiator's derivative (1e-14 relative) with any method."""
    log = ideal_logs[0]
    t = log.data["t_s"].to_numpy()
    data = log.data.copy()
    data["alpha_rad"] = 0.05 + 0.02 * np.sin(np.pi * t)
    sine = FlightLog(data, log.meta)
    c = log.meta["cbar_ft"]
    v = log.data["vt_fps"].to_numpy()
    d = preprocess(sine)
    exact = 0.02 * np.pi * np.cos(np.pi * t) * c / (2 * v)
    inner = (t > t[0] + 1.0) & (t < t[-1] - 1.0)
    assert_allclose(d["alphadot_hat"][inner], exact[inner], rtol=0,
                    atol=2e-3 * np.abs(exact).max())
    for method in ("central", DEFAULT_METHOD):
        d = preprocess(sine, method=method)
        da = differentiate(data["alpha_rad"].to_numpy(), 0.01, method).derivative
        assert_allclose(d["alphadot_hat"], da * c / (2 * v), rtol=1e-14, atol=1e-18)
