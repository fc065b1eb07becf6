"""Tests of :mod:`sysid.differentiate` (smoothing numerical differentiation).

Error bounds are relative to the derivative amplitude ``A*w`` of the test sine; each
bound states the figure measured when the test was written (worst over 73 phases of a
0.5 Hz sine, 10 s at 100 Hz) and leaves a margin of about 1.3-2x.
"""

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import signal

from f16_model.errors import F16Error
from sysid.differentiate import (
    DEFAULT_METHOD,
    METHODS,
    Derivative,
    central_difference,
    differentiate,
    filtered_difference,
    frequency_response,
    savitzky_golay,
)
from sysid.errors import PreprocessingError

DT = 0.01                     # s, 100 Hz
EDGE = 20                     # samples = 0.2 s: the "near the ends" zone


def _time(duration_s=10.0, dt=DT):
    return np.arange(round(duration_s / dt) + 1) * dt


def _sine(f_hz=0.5, phase=0.0, duration_s=10.0, amp=1.0):
    t = _time(duration_s)
    w = 2.0 * np.pi * f_hz
    return t, amp * np.sin(w * t + phase), amp * w * np.cos(w * t + phase), amp * w


def _split_errors(derivative, exact, scale, edge=EDGE):
    """(max relative error in the interior, max relative error within ``edge`` of an end)."""
    err = np.abs(derivative - exact) / scale
    return err[edge:-edge].max(), max(err[:edge].max(), err[-edge:].max())


# Phases covering a zero crossing, the worst case (extremum at the ends) and between.
PHASES = [0.0, 0.7, np.pi / 2, 2.5]


# ------------------------------------------------------------------ analytic signals

@pytest.mark.parametrize("phase", PHASES)
def test_central_on_sine(phase):
    t, x, dx, scale = _sine(phase=phase)
    res = central_difference(x, DT)
    interior, ends = _split_errors(res.derivative, dx, scale)
    # Interior: 1 - sin(w dt)/(w dt) = 1.64e-4 measured; bound 2e-4.
    assert interior < 2e-4
    # Ends (3-point one-sided formulas): 3.3e-4 measured at worst; bound 5e-4.
    assert ends < 5e-4
    assert_allclose(res.smoothed, x, rtol=0, atol=0)          # no smoothing: x itself


@pytest.mark.parametrize("phase", PHASES)
def test_savgol_on_sine(phase):
    t, x, dx, scale = _sine(phase=phase)
    res = savitzky_golay(x, DT)
    interior, ends = _split_errors(res.derivative, dx, scale)
    # Interior (11-sample cubic fit): 1.5e-6 measured; bound 3e-6.
    assert interior < 3e-6
    # Ends (polynomial fitted to the first/last window): 3.2e-4 measured; bound 5e-4.
    assert ends < 5e-4
    # Smoothed signal: 2.9e-6 of the amplitude measured; atol 1e-5.
    assert_allclose(res.smoothed, x, rtol=0, atol=1e-5)


@pytest.mark.parametrize("phase", PHASES)
def test_filtered_on_sine(phase):
    t, x, dx, scale = _sine(phase=phase)
    res = filtered_difference(x, DT)
    interior, ends = _split_errors(res.derivative, dx, scale)
    # Ends, within 0.2 s: the odd reflection flips the curvature; 8.1e-2 measured at
    # worst (extremum of the sine at the end), 3.3e-4 at a zero crossing; bound 0.1.
    assert ends < 0.1
    # 0.2 s to the middle: 7.7e-3 measured (at 0.2-0.3 s from an end); bound 1e-2.
    assert interior < 1e-2
    # Beyond 1 s from the ends the end effect is gone: the interior response
    # 1 - |H|^2 sin(w dt)/(w dt) = 1.6e-4 measured; bound 2e-4.
    deep = np.abs(res.derivative - dx)[100:-100].max() / scale
    assert deep < 2e-4
    # Smoothed signal, beyond 1 s from the ends: |H(0.5 Hz)|^2 ~ 1 - 6e-8; atol 1e-6.
    assert_allclose(res.smoothed[100:-100], x[100:-100], rtol=0, atol=1e-6)


def test_central_exact_for_quadratic_and_known_error_for_cubic():
    t = _time()
    quad = 1.0 + 2.0 * t - 0.3 * t**2
    # Exact up to rounding (|x| <= 30, divided by 2 dt): atol 1e-9.
    assert_allclose(central_difference(quad, DT).derivative, 2.0 - 0.6 * t, rtol=0, atol=1e-9)

    c3 = 0.1                                                   # x''' = 6*c3
    cubic = quad + c3 * t**3
    exact = 2.0 - 0.6 * t + 3.0 * c3 * t**2
    d = central_difference(cubic, DT).derivative
    # Truncation errors are exact for a cubic: +dt^2/6 x''' inside, -dt^2/3 x''' at the
    # ends; rounding only (|x| <= 100): atol 1e-8.
    expected = exact + DT**2 / 6.0 * 6.0 * c3
    expected[[0, -1]] = exact[[0, -1]] - DT**2 / 3.0 * 6.0 * c3
    assert_allclose(d, expected, rtol=0, atol=1e-8)


def test_savgol_exact_for_cubic_including_ends():
    t = _time()
    cubic = 1.0 + 2.0 * t - 0.3 * t**2 + 0.1 * t**3
    exact = 2.0 - 0.6 * t + 0.3 * t**2
    res = savitzky_golay(cubic, DT)
    # Cubic fit of a cubic: exact everywhere (mode='interp' at the ends), up to
    # rounding in the least-squares coefficients (|x| <= 100): atol 1e-8 / 1e-10.
    assert_allclose(res.derivative, exact, rtol=0, atol=1e-8)
    assert_allclose(res.smoothed, cubic, rtol=0, atol=1e-10)


def test_filtered_passes_constants_and_straight_lines():
    t = _time()
    ramp = 0.3 + 0.2 * t
    res = filtered_difference(ramp, DT)
    # Odd padding continues a straight line and the padding outlasts the filter
    # transient: 2e-7 measured (rad/s^2 for a 0.2 rad/s^2 slope); atol 1e-6.
    assert_allclose(res.derivative, 0.2, rtol=0, atol=1e-6)
    assert_allclose(res.smoothed, ramp, rtol=0, atol=1e-6)
    const = filtered_difference(np.full(200, 1.5), DT)
    # Steady-state initial conditions: exact up to rounding.
    assert_allclose(const.derivative, 0.0, rtol=0, atol=1e-10)


# ------------------------------------------------------------------------- noise

@pytest.mark.parametrize("seed", [0, 1])
def test_noise_rejection(seed):
    t, x, dx, scale = _sine(phase=0.0)
    sigma = 0.01                                              # 1 % of the amplitude
    noisy = x + sigma * np.random.default_rng(seed).standard_normal(x.shape)
    opts = {"filtered": {"cutoff_hz": 4.0}}
    rms = {m: np.sqrt(np.mean((differentiate(noisy, DT, m, **opts.get(m, {})).derivative
                               - dx) ** 2))
           for m in METHODS}
    # Central differences: white noise gives sigma/(sqrt(2) dt) = 0.707 rad/s^2;
    # 0.696 / 0.707 measured for seeds 0 / 1; rtol 0.1.
    assert_allclose(rms["central"], sigma / (np.sqrt(2.0) * DT), rtol=0.1)
    # Savitzky-Golay (11 samples, cubic): ratio 0.347 / 0.341 measured; bound 0.45.
    assert rms["savgol"] / rms["central"] < 0.45
    # Filtered (4 Hz, order 4): ratio 0.058 / 0.047 measured; bound 0.1.
    assert rms["filtered"] / rms["central"] < 0.1


# ------------------------------------------------------------------------ shapes

@pytest.mark.parametrize("method", METHODS)
def test_columns_and_axes(method):
    t = _time(3.0)
    x = np.column_stack([np.sin(2 * np.pi * 0.5 * t), np.cos(2 * np.pi * 1.3 * t),
                         0.2 * t**2])                        # (T, 3), e.g. p, q, r
    res = differentiate(x, DT, method)
    assert isinstance(res, Derivative)
    assert res.derivative.shape == x.shape and res.smoothed.shape == x.shape
    assert res.derivative.dtype == np.float64
    for j in range(3):
        col = differentiate(x[:, j], DT, method)
        # Same arithmetic per column; rounding only: rtol 1e-12, atol 1e-12.
        assert_allclose(res.derivative[:, j], col.derivative, rtol=1e-12, atol=1e-12)
        assert_allclose(res.smoothed[:, j], col.smoothed, rtol=1e-12, atol=1e-12)
    by_row = differentiate(x.T, DT, method, axis=1)
    assert_allclose(by_row.derivative, res.derivative.T, rtol=1e-12, atol=1e-12)
    by_neg = differentiate(x.T, DT, method, axis=-1)
    assert_allclose(by_neg.derivative, res.derivative.T, rtol=1e-12, atol=1e-12)
    # 3-D batch, time in the middle.
    batch = np.stack([x, 2.0 * x])                            # (2, T, 3)
    res3 = differentiate(batch, DT, method, axis=1)
    assert_allclose(res3.derivative[1], 2.0 * res.derivative, rtol=1e-12, atol=1e-12)


def test_integer_input_and_default_method():
    x = np.arange(300) ** 2                                   # int array
    res = differentiate(x, DT)
    assert res.derivative.dtype == np.float64
    assert DEFAULT_METHOD in METHODS
    same = differentiate(x.astype(float), DT, DEFAULT_METHOD)
    assert_allclose(res.derivative, same.derivative, rtol=0, atol=0)


def test_derivative_is_frozen():
    res = central_difference(np.arange(5.0), DT)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.derivative = None


@pytest.mark.parametrize("window_s, expected", [(0.11, 11), (0.09, 9), (0.10, 11),
                                                (0.104, 11), (0.001, 5)])
def test_savgol_window_rule(window_s, expected):
    # Odd number of samples closest to window_s/dt (tie -> longer), at least 5 for cubic.
    x = np.sin(np.linspace(0.0, 3.0, 50)) + np.linspace(0.0, 1.0, 50) ** 4
    res = savitzky_golay(x, DT, window_s=window_s)
    ref = signal.savgol_filter(x, expected, 3, deriv=1, delta=DT, mode="interp")
    assert_allclose(res.derivative, ref, rtol=0, atol=1e-12)


# --------------------------------------------------------------- frequency response

def _measured_ratio(method, f_hz, duration_s=40.0, skip_s=3.0):
    """In-phase and quadrature gain of the derivative of a long sine, inside the record."""
    t = _time(duration_s)
    w = 2.0 * np.pi * f_hz
    x = np.sin(w * t + 0.3)
    d = differentiate(x, DT, method).derivative
    s = slice(round(skip_s / DT), -round(skip_s / DT))
    basis = np.column_stack([w * np.cos(w * t[s] + 0.3), w * np.sin(w * t[s] + 0.3)])
    return np.linalg.lstsq(basis, d[s], rcond=None)[0]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("f_hz", [0.5, 2.0, 5.0])
def test_frequency_response_matches_measurement(method, f_hz):
    in_phase, quadrature = _measured_ratio(method, f_hz)
    analytic = frequency_response(method, DT, f_hz)
    # Agreement measured to ~3e-15; atol 1e-6.  Zero phase: quadrature ~1e-14; atol 1e-6.
    assert_allclose(in_phase, analytic, rtol=0, atol=1e-6)
    assert abs(quadrature) < 1e-6


def test_frequency_response_formulas():
    f = np.array([0.0, 0.5, 1.0, 2.0, 5.0, 10.0, 50.0])
    w = 2.0 * np.pi * f
    central = frequency_response("central", DT, f)
    with np.errstate(invalid="ignore", divide="ignore"):
        ref = np.where(f > 0, np.sin(w * DT) / (w * DT), 1.0)
    assert_allclose(central, ref, rtol=0, atol=1e-14)         # same formula: rounding

    # Savitzky-Golay: direct complex DTFT of the convolution coefficients / (j w).
    h = signal.savgol_coeffs(11, 3, deriv=1, delta=DT)
    u = np.arange(11) - 5
    dtft = np.exp(-1j * np.outer(w[1:], u) * DT) @ h
    ratio = dtft / (1j * w[1:])
    assert_allclose(ratio.imag, 0.0, rtol=0, atol=1e-12)    # antisymmetric: real
    sg = frequency_response("savgol", DT, f)
    assert_allclose(sg[1:], ratio.real, rtol=0, atol=1e-12)
    assert_allclose(sg[0], 1.0, rtol=0, atol=1e-12)          # limit at f = 0

    # Filtered: scipy's own Butterworth response, squared, times the central response.
    sos = signal.butter(4, 4.0, output="sos", fs=1.0 / DT)
    _, hb = signal.sosfreqz(sos, worN=f, fs=1.0 / DT)
    filt = frequency_response("filtered", DT, f, cutoff_hz=4.0)
    assert_allclose(filt, np.abs(hb) ** 2 * central, rtol=0, atol=1e-12)
    # -6 dB at the cutoff after the forward-backward pass (before the central factor).
    at_fc = (frequency_response("filtered", DT, 4.0, cutoff_hz=4.0)
             / frequency_response("central", DT, 4.0))
    assert_allclose(at_fc, 0.5, rtol=1e-9)

    assert frequency_response("savgol", DT, np.ones((2, 3))).shape == (2, 3)
    opts = frequency_response("filtered", DT, 2.0, cutoff_hz=2.0, order=2)
    assert_allclose(opts / frequency_response("central", DT, 2.0), 0.5, rtol=1e-9)


# ------------------------------------------------------------------------ errors

def _raises(match, func, *args, **kwargs):
    with pytest.raises(PreprocessingError, match=match) as info:
        func(*args, **kwargs)
    return str(info.value)


def test_error_class():
    assert issubclass(PreprocessingError, ValueError)
    assert issubclass(PreprocessingError, F16Error)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_input(method, bad):
    x = np.zeros((100, 3))
    x[42, 1] = bad
    msg = _raises("non-finite", differentiate, x, DT, method)
    assert "NaN" in msg and "(42, 1)" in msg


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("dt", [0.0, -0.01, np.nan, np.inf])
def test_bad_dt(method, dt):
    _raises("dt_s", differentiate, np.zeros(100), dt, method)


def test_too_short_records():
    msg = _raises("too short", central_difference, np.zeros(2), DT)
    assert "at least 3" in msg
    msg = _raises("too short", savitzky_golay, np.zeros(10), DT)
    assert "at least 11" in msg and "window" in msg
    savitzky_golay(np.zeros(11), DT)                          # the minimum works
    # order 4: 2 sections, ntaps 5, padding 15 -> more than 15 samples.
    msg = _raises("too short", filtered_difference, np.zeros((15, 3)), DT)
    assert "at least 16" in msg and "15" in msg
    filtered_difference(np.zeros((16, 3)), DT)                # the minimum works
    # order 3: a first-order section, ntaps 4, padding 12 -> at least 13.
    _raises("at least 13", filtered_difference, np.zeros(12), DT, order=3)
    filtered_difference(np.zeros(13), DT, order=3)
    # Along axis 1.
    _raises("axis 1", savitzky_golay, np.zeros((50, 4)), DT, axis=1)


def test_unknown_method_and_option():
    msg = _raises("unknown differentiation method", differentiate, np.zeros(100), DT, "spline")
    for m in METHODS:
        assert repr(m) in msg
    _raises("unknown differentiation method", frequency_response, "spline", DT, 1.0)
    msg = _raises("unknown option", differentiate, np.zeros(100), DT, "savgol", cutoff_hz=3.0)
    assert "window_s" in msg and "polyorder" in msg


@pytest.mark.parametrize("cutoff", [50.0, 60.0, 0.0, -1.0, np.nan])
def test_cutoff_outside_valid_range(cutoff):
    msg = _raises("cutoff_hz", filtered_difference, np.zeros(100), DT, cutoff_hz=cutoff)
    assert "Nyquist" in msg and "50 Hz" in msg
    _raises("cutoff_hz", frequency_response, "filtered", DT, 1.0, cutoff_hz=cutoff)


def test_other_bad_settings():
    _raises("polyorder", savitzky_golay, np.zeros(100), DT, polyorder=0)
    _raises("polyorder", savitzky_golay, np.zeros(100), DT, polyorder=2.5)
    _raises("window_s", savitzky_golay, np.zeros(100), DT, window_s=-0.1)
    _raises("order", filtered_difference, np.zeros(100), DT, order=0)
    _raises("axis", central_difference, np.zeros((10, 3)), DT, axis=2)
    _raises("at least one dimension", central_difference, 1.0, DT)
    _raises("real", central_difference, np.zeros(10, dtype=complex), DT)
    _raises("freqs_hz", frequency_response, "central", DT, [1.0, 60.0])
    _raises("freqs_hz", frequency_response, "central", DT, -1.0)
