"""Part 60 checks on synthetic responses: known periods and damping ratios recovered,
and responses just inside each tolerance pass while those just outside fail."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from f16_model.units import DEG2RAD
from sysid.identification.qualification import (
    Part60Tolerances,
    QualificationError,
    damped_oscillation,
    dutch_roll_check,
    free_response_start,
    part60_check,
    roll_response_check,
    short_period_check,
)

T = np.arange(0, 20, 0.02)


def _oscillation(period_s, zeta, t=T, amp=0.05, phase=0.4, drift=0.0):
    wd = 2 * np.pi / period_s
    wn = wd / np.sqrt(1 - zeta ** 2)
    return amp * np.exp(-zeta * wn * t) * np.cos(wd * t + phase) + drift * t


@pytest.mark.parametrize("period_s, zeta", [(3.0, 0.15), (2.2, 0.05), (4.5, 0.35),
                                            (2.8, -0.02)])
def test_known_period_and_damping_are_recovered(period_s, zeta):
    fit = damped_oscillation(T, _oscillation(period_s, zeta))
    assert_allclose(fit.period_s, period_s, rtol=1e-6)
    assert_allclose(fit.damping_ratio, zeta, atol=1e-6)
    assert fit.r2 > 1 - 1e-10


def test_recovery_with_noise_and_a_slow_drift():
    rng = np.random.default_rng(0)
    y = _oscillation(3.0, 0.12, drift=0.002) + 0.01 + rng.normal(0, 5e-4, T.size)
    fit = damped_oscillation(T, y)
    # 1 % of the amplitude as noise moves the estimates by less than 1 % and 0.005.
    assert_allclose(fit.period_s, 3.0, rtol=1e-2)
    assert_allclose(fit.damping_ratio, 0.12, atol=5e-3)


def _frames(**offsets):
    q = 0.1 * np.sin(2 * np.pi * 0.5 * T)
    logged = {"theta_rad": 0.05 + 0.03 * np.sin(2 * np.pi * 0.5 * T - 1), "q_rps": q,
              "nz_g": 1 + 0.5 * np.sin(2 * np.pi * 0.5 * T), "p_rps": 2 * q}
    flown = {k: v.copy() for k, v in logged.items()}
    for k, (i, d) in offsets.items():
        flown[k][i] += d                                  # one sample off by d
    return logged, flown


def test_short_period_tolerances_hold_just_inside_and_fail_just_outside():
    tol = Part60Tolerances()
    # Pitch: angle OR rate; either within its tolerance passes.
    for d_theta, d_q, met in [(1.49, 0.0, True), (1.51, 0.0, True), (0.0, 1.99, True),
                              (1.51, 2.01, False)]:
        logged, flown = _frames(theta_rad=(300, d_theta * DEG2RAD),
                                q_rps=(300, d_q * DEG2RAD))
        check = short_period_check(logged, flown, tol)
        assert check.met is met, (d_theta, d_q, check.to_dict())
    logged, flown = _frames(nz_g=(10, 0.099))
    assert short_period_check(logged, flown).met
    logged, flown = _frames(nz_g=(10, -0.101))
    check = short_period_check(logged, flown)
    assert not check.met
    assert_allclose(check.groups[1][0].worst, 0.101, rtol=1e-9)


def test_roll_rate_tolerance_is_the_larger_of_ten_percent_of_the_peak_and_2_dps():
    logged, _ = _frames()
    peak_dps = np.max(np.abs(logged["p_rps"])) / DEG2RAD          # 11.46 deg/s
    assert 0.1 * peak_dps < 2.0
    for d, met in [(1.99, True), (2.01, False)]:
        logged, flown = _frames(p_rps=(123, d * DEG2RAD))
        assert roll_response_check(logged, flown).met is met
    big = {"p_rps": 4 * logged["p_rps"]}                           # peak 45.8 deg/s
    for d, met in [(4.5, True), (4.7, False)]:
        flown = {"p_rps": big["p_rps"].copy()}
        flown["p_rps"][50] += d * DEG2RAD
        assert roll_response_check(big, flown).met is met


def test_dutch_roll_period_and_damping_tolerances():
    logged = {"r_rps": _oscillation(3.0, 0.10)}
    for period, zeta, met in [(3.29, 0.10, True), (3.31, 0.10, False),
                              (3.0, 0.119, True), (3.0, 0.121, False),
                              (2.71, 0.081, True), (2.69, 0.10, False)]:
        check = dutch_roll_check(T, logged, {"r_rps": _oscillation(period, zeta)}, 0.0)
        assert check.met is met, (period, zeta, check.to_dict())
    diverged = {"r_rps": np.full(T.size, np.nan)}
    assert not dutch_roll_check(T, logged, diverged, 0.0).met


def test_part60_check_finds_the_free_response_after_the_input():
    rudder = np.where(T < 2.0, 5 * np.sin(np.pi * T), 0.0)         # a doublet, then free
    assert_allclose(free_response_start(T, rudder), 2.0, atol=0.021)
    r = np.where(T < 2.0, 0.0, _oscillation(3.0, 0.1, t=T - 2.0))
    logged = {"r_rps": r, "rudder_deg": rudder}
    (check,) = part60_check("dutch_roll", T, logged, {"r_rps": r})
    assert check.met and check.test == "dutch_roll"
    assert_allclose(check.details["logged"]["period_s"], 3.0, rtol=1e-3)
    with pytest.raises(QualificationError, match="no Part 60 test for manoeuvre 'loop'; "
                                                 "valid: short_period, bank_to_bank"):
        part60_check("loop", T, logged, logged)
    with pytest.raises(QualificationError, match="no 'nz_g' channel"):
        part60_check("short_period", T, {"theta_rad": r, "q_rps": r}, {"theta_rad": r,
                                                                        "q_rps": r})


def test_bad_signals_are_named():
    with pytest.raises(QualificationError, match="flat signal"):
        damped_oscillation(T, np.zeros(T.size))
    with pytest.raises(QualificationError, match=">= 16"):
        damped_oscillation(T[:5], T[:5])
    with pytest.raises(QualificationError, match="16 or more"):
        dutch_roll_check(T, {"r_rps": T}, {"r_rps": T}, free_from_s=19.9)
