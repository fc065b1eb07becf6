"""Smoothing numerical differentiation of uniformly sampled signals.

Used to derive angular accelerations ``p_dot, q_dot, r_dot`` (rad/s^2) from measured
body rates ``p, q, r`` (rad/s) logged at a uniform rate (typically 100 Hz, ``dt_s =
0.01``).  Three differentiators are offered:

``"central"``
    Second-order central differences, second-order one-sided (3-point) differences at
    both ends (:func:`numpy.gradient` with ``edge_order=2``).  No smoothing.
``"savgol"``
    Savitzky--Golay: local least-squares polynomial fit over a sliding window, with a
    polynomial fit to the first/last window at the record ends.
``"filtered"``
    Zero-phase Butterworth low-pass (forward and backward), then central differences
    of the smoothed signal -- in the spirit of Jategaonkar's ``ndiff_filter08``.

:func:`frequency_response` gives, for each method, the gain relative to the ideal
differentiator ``j*2*pi*f`` (1 = perfect).  See ``docs/differentiation.md``.

Every function works along one ``axis`` of an array of any shape (vectorised over the
other axes), in float64, and raises :class:`~sysid.errors.PreprocessingError` naming the
problem on bad input.  No I/O.
"""

import inspect
import operator
from dataclasses import dataclass

import numpy as np
from scipy import signal

from .errors import PreprocessingError, plain

__all__ = [
    "Derivative", "METHODS", "DEFAULT_METHOD", "differentiate", "central_difference",
    "savitzky_golay", "filtered_difference", "frequency_response",
]

#: Names accepted by :func:`differentiate` and :func:`frequency_response`.
METHODS = ("central", "savgol", "filtered")

# The default method is chosen by the measurement in the preprocessing benchmark/test
# (noise rejection and accuracy near the record ends of the three methods on the
# project's flight data); the project owner may change it there and here.
DEFAULT_METHOD = "filtered"

# Keyword options of each method (besides ``axis``), in signature order.
_OPTIONS = {
    "central": (),
    "savgol": ("window_s", "polyorder"),
    "filtered": ("cutoff_hz", "order"),
}


@dataclass(frozen=True)
class Derivative:
    """Result of a differentiation.

    Attributes
    ----------
    smoothed : numpy.ndarray
        The signal the derivative is the derivative of, same shape and units as the
        input ``x`` (equal to ``x`` for ``"central"``).
    derivative : numpy.ndarray
        Time derivative, same shape as ``x``, in units of ``x`` per second.
    """

    smoothed: np.ndarray
    derivative: np.ndarray


# --------------------------------------------------------------------------- checks

def _check_dt(dt_s):
    """``dt_s`` as a float, s; it must be a finite scalar > 0."""
    if np.ndim(dt_s) != 0:
        raise PreprocessingError(
            f"dt_s must be a scalar sampling interval in s, got an array of shape "
            f"{np.shape(dt_s)}")
    try:
        dt = float(dt_s)
    except (TypeError, ValueError):
        raise PreprocessingError(
            f"dt_s must be a real sampling interval in s, got {plain(dt_s)}") from None
    if not np.isfinite(dt) or dt <= 0.0:
        raise PreprocessingError(
            f"dt_s must be a finite sampling interval > 0 s, got {plain(dt_s)}")
    return dt


def _check_x(x, axis):
    """``(x as float64, normalised axis)``; x must be real, finite and at least 1-D."""
    arr = np.asarray(x)
    if np.iscomplexobj(arr) or arr.dtype.kind not in "biuf":
        raise PreprocessingError(
            f"x must be a real numeric array, got dtype {arr.dtype}")
    arr = arr.astype(np.float64, copy=False)
    if arr.ndim == 0:
        raise PreprocessingError("x must have at least one dimension (time), got a scalar")
    try:
        ax = operator.index(axis)
    except TypeError:
        raise PreprocessingError(f"axis must be an integer, got {axis!r}") from None
    if not -arr.ndim <= ax < arr.ndim:
        raise PreprocessingError(
            f"axis {axis} is out of range for x with {arr.ndim} dimension(s) "
            f"(valid: {-arr.ndim} to {arr.ndim - 1})")
    ax %= arr.ndim
    bad = ~np.isfinite(arr)
    if bad.any():
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        raise PreprocessingError(
            f"x contains {int(bad.sum())} non-finite value(s) (NaN or inf), first at "
            f"index {first}; clean or interpolate the record before differentiating")
    return arr, ax


def _check_length(n, need, ax, what):
    if n < need:
        raise PreprocessingError(
            f"record too short for {what}: x has {n} sample(s) along axis {ax}, at least "
            f"{need} are needed")


def _check_int(value, name, low):
    try:
        v = operator.index(value)
    except TypeError:
        raise PreprocessingError(
            f"{name} must be an integer >= {low}, got {plain(value)}") from None
    if isinstance(value, bool) or v < low:
        raise PreprocessingError(f"{name} must be an integer >= {low}, got {plain(value)}")
    return v


def _check_positive(value, name, unit):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise PreprocessingError(
            f"{name} must be a real number > 0 {unit}, got {plain(value)}") from None
    if not np.isfinite(v) or v <= 0.0:
        raise PreprocessingError(f"{name} must be a finite number > 0 {unit}, got {plain(value)}")
    return v


def _check_method(method, options):
    if not isinstance(method, str) or method not in METHODS:
        valid = ", ".join(repr(m) for m in METHODS)
        raise PreprocessingError(
            f"unknown differentiation method {method!r}; valid methods: {valid}")
    unknown = sorted(set(options) - set(_OPTIONS[method]))
    if unknown:
        valid = ", ".join(_OPTIONS[method]) or "none"
        raise PreprocessingError(
            f"unknown option(s) {unknown} for method {method!r}; valid options: {valid}")


# ------------------------------------------------------------------ method settings

def _savgol_window(dt_s, window_s, polyorder):
    """``(window length in samples, polyorder)`` of the Savitzky--Golay filter.

    The window is the odd number of samples closest to ``window_s/dt_s`` (a tie goes to
    the longer window), and at least the smallest odd number >= ``polyorder + 2``.
    """
    window_s = _check_positive(window_s, "window_s", "s")
    polyorder = _check_int(polyorder, "polyorder", 1)
    ratio = window_s / dt_s
    n = 2 * int(np.floor((ratio - 1.0) / 2.0 + 0.5)) + 1
    n_min = polyorder + 2 + (polyorder + 1) % 2      # smallest odd >= polyorder + 2
    return max(n, n_min), polyorder


# The padding of the forward-backward filter lasts until the slowest pole has decayed
# by this factor, so that the start-up transient of each pass stays out of the record.
_PAD_DECAY = 1e-6


def _butter_sos(dt_s, cutoff_hz, order):
    """``(sos, min_pad, settle_pad)`` of the Butterworth low-pass.

    ``min_pad`` is the padding :func:`scipy.signal.sosfiltfilt` uses by default,
    ``3*ntaps`` (the record must be longer than it); ``settle_pad`` the number of
    samples after which the slowest pole has decayed by :data:`_PAD_DECAY`.
    """
    order = _check_int(order, "order", 1)
    nyquist_hz = 0.5 / dt_s
    try:
        fc = float(cutoff_hz)
    except (TypeError, ValueError):
        fc = np.nan
    if not (np.isfinite(fc) and 0.0 < fc < nyquist_hz):
        raise PreprocessingError(
            f"cutoff_hz must lie strictly between 0 and the Nyquist frequency "
            f"{nyquist_hz:g} Hz (0.5/dt_s for dt_s={dt_s:g} s), got {plain(cutoff_hz)}")
    sos = signal.butter(order, fc, btype="low", output="sos", fs=1.0 / dt_s)
    # As in scipy.signal.sosfiltfilt: ntaps = 2*sections + 1, less one for a first-order
    # section (trailing zero coefficients).
    ntaps = 2 * sos.shape[0] + 1
    ntaps -= min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    pole = max(float(np.abs(np.roots(a)).max()) for a in sos[:, 3:])
    settle = int(np.ceil(np.log(_PAD_DECAY) / np.log(pole))) if pole > 0.0 else 0
    return sos, 3 * ntaps, settle


def _butter_gain2(sos, dt_s, freqs_hz):
    """``|H(exp(j*2*pi*f*dt))|**2`` of the digital filter ``sos`` at ``freqs_hz``."""
    z1 = np.exp(-2j * np.pi * freqs_hz * dt_s)        # z**-1
    h = np.ones_like(z1)
    for b0, b1, b2, a0, a1, a2 in sos:
        h = h * (b0 + z1 * (b1 + z1 * b2)) / (a0 + z1 * (a1 + z1 * a2))
    return np.abs(h) ** 2


# ------------------------------------------------------------------------ methods

def _gradient(x, dt_s, axis):
    return np.gradient(x, dt_s, axis=axis, edge_order=2)


def central_difference(x, dt_s, axis=0):
    """Second-order central differences, 3-point one-sided differences at the ends.

    ``d[i] = (x[i+1] - x[i-1]) / (2*dt)`` inside,
    ``d[0] = (-3*x[0] + 4*x[1] - x[2]) / (2*dt)`` and
    ``d[-1] = (3*x[-1] - 4*x[-2] + x[-3]) / (2*dt)`` at the ends
    (:func:`numpy.gradient` with ``edge_order=2``).  Exact for quadratics; for a cubic
    the error is ``+dt**2/6 * x'''`` inside and ``-dt**2/3 * x'''`` at the ends.

    Parameters
    ----------
    x : array_like, shape (..., T, ...)
        Uniformly sampled signal, any units; time runs along ``axis``.  Real, finite,
        at least 3 samples along ``axis``.
    dt_s : float
        Sampling interval, s (> 0).
    axis : int, optional
        Time axis of ``x``.

    Returns
    -------
    Derivative
        ``smoothed`` is ``x`` (float64, unchanged), ``derivative`` has the shape of
        ``x`` in units of ``x`` per second.

    Raises
    ------
    PreprocessingError
        On non-finite ``x``, ``dt_s <= 0`` or fewer than 3 samples.

    Notes
    -----
    Gain relative to the ideal differentiator: ``sin(2*pi*f*dt) / (2*pi*f*dt)``
    (inside the record); no smoothing, so white measurement noise of standard
    deviation ``sigma`` gives derivative noise of ``sigma / (sqrt(2) * dt)``.
    """
    dt = _check_dt(dt_s)
    x, ax = _check_x(x, axis)
    _check_length(x.shape[ax], 3, ax, "central differences (3-point end formulas)")
    return Derivative(smoothed=x, derivative=_gradient(x, dt, ax))


def savitzky_golay(x, dt_s, window_s=0.11, polyorder=3, axis=0):
    """Savitzky--Golay smoothing and differentiation.

    Least-squares fit of a polynomial of degree ``polyorder`` to each window of ``L``
    samples; the smoothed value and the derivative are those of the fitted polynomial
    at the window centre (:func:`scipy.signal.savgol_filter`, ``deriv=0`` and
    ``deriv=1`` with ``delta=dt_s``).  At the record ends (the first and last ``L//2``
    samples) the polynomial fitted to the first/last full window is evaluated
    (``mode='interp'``), so polynomials up to degree ``polyorder`` are differentiated
    exactly everywhere, ends included.

    Parameters
    ----------
    x : array_like, shape (..., T, ...)
        Uniformly sampled signal, any units; time along ``axis``.  Real and finite.
    dt_s : float
        Sampling interval, s (> 0).
    window_s : float, optional
        Window duration, s.  The window length ``L`` is the odd number of samples
        closest to ``window_s/dt_s`` (a tie goes to the longer one), at least the
        smallest odd number >= ``polyorder + 2``; the default 0.11 s gives 11 samples
        at 100 Hz.  ``T >= L`` is required.
    polyorder : int, optional
        Degree of the local polynomial (>= 1).
    axis : int, optional
        Time axis of ``x``.

    Returns
    -------
    Derivative
        ``smoothed`` (units of ``x``) and ``derivative`` (units of ``x`` per second),
        both of the shape of ``x``.

    Raises
    ------
    PreprocessingError
        On non-finite ``x``, ``dt_s <= 0``, bad ``window_s``/``polyorder`` or a record
        shorter than the window.

    Notes
    -----
    Gain relative to the ideal differentiator (inside the record), with ``h`` the
    convolution coefficients of :func:`scipy.signal.savgol_coeffs` (``deriv=1``,
    ``delta=dt_s``) and ``u = -(L//2) .. L//2``:
    ``-sum_u h[u] * sin(2*pi*f*dt*u) / (2*pi*f)``.
    """
    dt = _check_dt(dt_s)
    x, ax = _check_x(x, axis)
    n, polyorder = _savgol_window(dt, window_s, polyorder)
    _check_length(x.shape[ax], n, ax,
                  f"the Savitzky-Golay window ({n} samples = {n * dt:g} s)")
    smoothed = signal.savgol_filter(x, n, polyorder, deriv=0, axis=ax, mode="interp")
    derivative = signal.savgol_filter(x, n, polyorder, deriv=1, delta=dt, axis=ax,
                                      mode="interp")
    return Derivative(smoothed=smoothed, derivative=derivative)


def filtered_difference(x, dt_s, cutoff_hz=8.0, order=4, axis=0):
    """Zero-phase Butterworth low-pass, then central differences.

    In the spirit of Jategaonkar's ``ndiff_filter08``: the signal is low-pass filtered
    by a digital Butterworth filter of the given ``order`` and cutoff (bilinear
    transform, :func:`scipy.signal.butter`), applied forward and backward
    (:func:`scipy.signal.sosfiltfilt`), and the result is differentiated by
    :func:`central_difference`.

    Parameters
    ----------
    x : array_like, shape (..., T, ...)
        Uniformly sampled signal, any units; time along ``axis``.  Real and finite.
    dt_s : float
        Sampling interval, s (> 0).
    cutoff_hz : float, optional
        -3 dB frequency of the single-pass Butterworth filter, Hz; strictly between 0
        and the Nyquist frequency ``0.5/dt_s``.  After the forward-backward pass the
        gain at ``cutoff_hz`` is 1/2 (-6 dB).
    order : int, optional
        Butterworth order (>= 1); the forward-backward pass doubles the roll-off.
    axis : int, optional
        Time axis of ``x``.

    Returns
    -------
    Derivative
        ``smoothed`` (the zero-phase filtered ``x``, its units) and ``derivative``
        (units of ``x`` per second), both of the shape of ``x``.

    Raises
    ------
    PreprocessingError
        On non-finite ``x``, ``dt_s <= 0``, bad ``order``, a cutoff outside
        ``(0, 0.5/dt_s)`` Hz, or a record not longer than the default padding of
        sosfiltfilt, ``3*ntaps`` with ``ntaps = 2*ceil(order/2) + 1`` (one less for odd
        orders): at least 16 samples for the default ``order=4`` (13 for order 3).

    Notes
    -----
    Effective magnitude response relative to the ideal differentiator (inside the
    record): ``|H(f)|**2 * sin(2*pi*f*dt) / (2*pi*f*dt)``, where ``|H|**2`` is the
    squared Butterworth gain (the forward-backward pass squares it and cancels its
    phase) and ``sin(w*dt)/(w*dt)`` is the central-difference response.

    Ends: the record is extended at each end by its odd (point-symmetric) reflection,
    ``2*x[0] - x[k]`` (``padtype='odd'``), which continues the value and the slope, so
    constants and straight lines pass unchanged; the filter state starts at steady
    state for the first padded value.  The padding lasts ``padlen`` samples, the number
    after which the slowest filter pole has decayed by 1e-6 (145 samples = 1.45 s for
    the defaults at 100 Hz), at least sosfiltfilt's default ``3*ntaps`` and at most
    ``T - 1``; shorter records therefore carry some start-up transient.  The
    reflection flips the sign of the curvature, so the derivative within about
    ``1/cutoff_hz`` of each end is in error by roughly the end curvature times a
    filter time scale (see ``docs/differentiation.md`` for measured figures).
    """
    dt = _check_dt(dt_s)
    x, ax = _check_x(x, axis)
    sos, min_pad, settle_pad = _butter_sos(dt, cutoff_hz, order)
    n = x.shape[ax]
    _check_length(n, max(min_pad + 1, 3), ax,
                  f"the zero-phase Butterworth filter of order {order} (sosfiltfilt "
                  f"needs more samples than its {min_pad}-sample padding)")
    padlen = min(max(min_pad, settle_pad), n - 1)
    smoothed = signal.sosfiltfilt(sos, x, axis=ax, padtype="odd", padlen=padlen)
    return Derivative(smoothed=smoothed, derivative=_gradient(smoothed, dt, ax))


_FUNCTIONS = {
    "central": central_difference,
    "savgol": savitzky_golay,
    "filtered": filtered_difference,
}

# Default option values of each method, read from the signatures above.
_DEFAULTS = {
    m: {k: inspect.signature(fn).parameters[k].default for k in _OPTIONS[m]}
    for m, fn in _FUNCTIONS.items()
}


def differentiate(x, dt_s, method=DEFAULT_METHOD, axis=0, **options):
    """Differentiate a uniformly sampled signal with one of :data:`METHODS`.

    Parameters
    ----------
    x : array_like, shape (..., T, ...)
        Uniformly sampled signal (e.g. body rates p, q, r in rad/s, shape (T, 3));
        time along ``axis``.  Real and finite.
    dt_s : float
        Sampling interval, s (> 0); 0.01 for 100 Hz logs.
    method : {"central", "savgol", "filtered"}, optional
        :func:`central_difference`, :func:`savitzky_golay` or
        :func:`filtered_difference`; default :data:`DEFAULT_METHOD`.
    axis : int, optional
        Time axis of ``x``.
    **options
        The method's own options: none for ``"central"``; ``window_s``, ``polyorder``
        for ``"savgol"``; ``cutoff_hz``, ``order`` for ``"filtered"``.

    Returns
    -------
    Derivative
        ``smoothed`` (units of ``x``) and ``derivative`` (units of ``x`` per second,
        e.g. rad/s^2), both of the shape of ``x``.

    Raises
    ------
    PreprocessingError
        On an unknown method or option, and on anything the method rejects.
    """
    _check_method(method, options)
    return _FUNCTIONS[method](x, dt_s, axis=axis, **options)


def frequency_response(method, dt_s, freqs_hz, **options):
    """Gain of a differentiator relative to the ideal one, ``j*2*pi*f``.

    Evaluated analytically for an infinitely long record (i.e. inside the record, away
    from the end effects).  All three methods are zero-phase there, so the ratio is
    real: 1 is a perfect derivative, < 1 attenuation.

    Parameters
    ----------
    method : {"central", "savgol", "filtered"}
        The differentiator.
    dt_s : float
        Sampling interval, s (> 0).
    freqs_hz : array_like
        Frequencies, Hz, each in ``[0, 0.5/dt_s]``; any shape.
    **options
        The method's options, as for :func:`differentiate`.

    Returns
    -------
    numpy.ndarray
        float64 ratio, the shape of ``freqs_hz``:

        * ``"central"``: ``sin(w*dt) / (w*dt)``, ``w = 2*pi*f``;
        * ``"savgol"``: ``H(w) / (j*w)`` with ``H(w) = sum_u h[u] exp(-j*w*dt*u)`` the
          DTFT of the convolution coefficients ``h`` of
          :func:`scipy.signal.savgol_coeffs` (``deriv=1``, ``delta=dt_s``),
          ``u = -(L//2) .. L//2``; the coefficients are antisymmetric, so this is
          ``-sum_u h[u] * sin(w*dt*u) / w``;
        * ``"filtered"``: ``|H_butter(w)|**2 * sin(w*dt) / (w*dt)``.

        At ``f = 0`` the limit, 1, is returned.

    Raises
    ------
    PreprocessingError
        On an unknown method or option, bad settings, or frequencies outside
        ``[0, 0.5/dt_s]``.
    """
    _check_method(method, options)
    dt = _check_dt(dt_s)
    f = np.asarray(freqs_hz, dtype=np.float64)
    nyquist_hz = 0.5 / dt
    if not np.all(np.isfinite(f)) or np.any(f < 0.0) or np.any(f > nyquist_hz):
        raise PreprocessingError(
            f"freqs_hz must lie in [0, {nyquist_hz:g}] Hz (0 to the Nyquist frequency "
            f"0.5/dt_s for dt_s={dt:g} s)")
    opts = {**_DEFAULTS[method], **options}
    # sin(w*dt*u) / (w*dt*u) via numpy.sinc(x) = sin(pi*x)/(pi*x): finite at f = 0.
    central = np.sinc(2.0 * f * dt)
    if method == "central":
        return central
    if method == "savgol":
        n, polyorder = _savgol_window(dt, opts["window_s"], opts["polyorder"])
        h = signal.savgol_coeffs(n, polyorder, deriv=1, delta=dt)
        u = np.arange(n) - n // 2
        # -sum_u h[u] sin(w dt u) / w  =  -dt * sum_u h[u] u sinc(2 f dt u)
        return -dt * np.sum(h * u * np.sinc(2.0 * f[..., None] * dt * u), axis=-1)
    sos = _butter_sos(dt, opts["cutoff_hz"], opts["order"])[0]
    return _butter_gain2(sos, dt, f) * central
