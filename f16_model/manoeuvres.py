"""Flight-test manoeuvre input generators.

Each generator returns the control *increment* (to be added to the trim control) on
a time vector ``t_s`` of shape ``(T,)``. Amplitude and pulse width may be arrays that
broadcast together; the output has the batch dimensions leading and time last::

    out.shape == np.broadcast_shapes(np.shape(amplitude), np.shape(pulse_width_s)) + (T,)

The signal is zero before ``start_s`` and after the manoeuvre ends. A sample at time
``t`` belongs to the pulse ``[start_i, end_i)`` (half-open); membership is decided with
a tolerance of :data:`EDGE_TOLERANCE_S` so that a sample meant to fall on an edge
(e.g. ``t = 5.5`` computed as ``5.4999999999``) goes to the pulse that starts there.

Units: times in s, frequencies in Hz, phases in rad; the amplitude is in the unit of
the control it drives (deg for surfaces, fraction for the throttle).
"""

from dataclasses import dataclass

import numpy as np

from .errors import InputError

__all__ = [
    "EDGE_TOLERANCE_S", "MANOEUVRE_KINDS", "pulse_train", "three_two_one_one", "one_two_one",
    "doublet", "bank_to_bank", "multisine", "schroeder_phases_rad", "manoeuvre_duration_s",
    "ManoeuvreInput",
]

#: Tolerance (s) used when deciding which pulse a sample lies in.
EDGE_TOLERANCE_S = 1e-9

#: Kinds understood by :class:`ManoeuvreInput`.
MANOEUVRE_KINDS = ("3211", "121", "doublet", "bank_to_bank", "multisine")

# Pulse kinds: (multiples of the pulse width, sign of each pulse).
_PULSE_PATTERNS = {
    "3211": ((3.0, 2.0, 1.0, 1.0), (1.0, -1.0, 1.0, -1.0)),
    "121": ((1.0, 2.0, 1.0), (1.0, -1.0, 1.0)),
    "doublet": ((1.0, 1.0), (1.0, -1.0)),
}
_DURATION_KINDS = ("3211", "121", "doublet", "bank_to_bank")


# --------------------------------------------------------------------------- checks
def _check_time(t_s):
    t = np.asarray(t_s, dtype=float)
    if t.ndim != 1:
        raise InputError(f"t_s must be a 1-D time vector of shape (T,), got shape {t.shape}.")
    if not np.all(np.isfinite(t)):
        raise InputError("t_s contains NaN or inf; every time must be a finite number of seconds.")
    if t.size > 1 and np.any(np.diff(t) <= 0.0):
        i = int(np.flatnonzero(np.diff(t) <= 0.0)[0])
        raise InputError(
            f"t_s must be strictly increasing, but t_s[{i + 1}] = {t[i + 1]:.9g} s <= "
            f"t_s[{i}] = {t[i]:.9g} s."
        )
    return t


def _check_finite(name, value):
    a = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} contains NaN or inf; it must be finite.")
    return a


def _check_scalar(name, value, low=None, strict=False):
    a = np.asarray(value, dtype=float)
    if a.ndim != 0:
        raise InputError(f"{name} must be a scalar, got shape {a.shape}.")
    x = float(a)
    if not np.isfinite(x):
        raise InputError(f"{name} = {x} is not finite; it must be a finite number.")
    if low is not None and (x <= low if strict else x < low):
        rng = f"> {low:g}" if strict else f">= {low:g}"
        raise InputError(f"{name} = {x:g} is out of range; it must be {rng}.")
    return x


def _check_pulse_width(pulse_width_s):
    dt = _check_finite("pulse_width_s", pulse_width_s)
    if np.any(dt <= 0.0):
        bad = float(dt.flat[int(np.flatnonzero(dt.ravel() <= 0.0)[0])])
        raise InputError(
            f"pulse_width_s = {bad:g} s is out of range; every pulse width must be > 0 s."
        )
    return dt


def _batch_shape(amplitude, pulse_width_s):
    try:
        return np.broadcast_shapes(np.shape(amplitude), np.shape(pulse_width_s))
    except ValueError:
        raise InputError(
            f"amplitude (shape {np.shape(amplitude)}) and pulse_width_s (shape "
            f"{np.shape(pulse_width_s)}) do not broadcast together."
        ) from None


def _piecewise(t, amplitude, edges_s, levels):
    """Piecewise-constant signal.

    Parameters
    ----------
    t : ndarray, shape (T,)
    amplitude : ndarray, shape B
    edges_s : ndarray, shape (P + 1, *B)
        Non-decreasing pulse edges, s.
    levels : ndarray, shape (P,)
        Level of each pulse, in units of the amplitude.

    Returns
    -------
    ndarray, shape (*B, T)
    """
    tt = t + EDGE_TOLERANCE_S                                        # (T,)
    lo = edges_s[:-1, ..., None]                                     # (P, *B, 1)
    hi = edges_s[1:, ..., None]
    inside = (lo <= tt) & (tt < hi)                                  # (P, *B, T)
    lv = np.reshape(levels, (-1,) + (1,) * (edges_s.ndim - 1) + (1,))
    level = np.sum(np.where(inside, lv, 0.0), axis=0)                # (*B, T)
    return np.asarray(amplitude)[..., None] * level


# ------------------------------------------------------------------------ pulse inputs
def pulse_train(t_s, amplitude, pulse_width_s, multiples, signs, start_s=5.0):
    """Consecutive rectangular pulses.

    Pulse ``i`` lasts ``multiples[i] * pulse_width_s`` and has the value
    ``signs[i] * amplitude``; the first pulse starts at ``start_s``. A sample at time
    ``t`` belongs to pulse ``i`` when ``start_i <= t < end_i``.

    Parameters
    ----------
    t_s : array_like, shape (T,)
        Strictly increasing sample times, s.
    amplitude : float or array_like, shape A
        Pulse amplitude, in the unit of the control (e.g. deg).
    pulse_width_s : float or array_like, shape D
        Base pulse width, s, > 0. Broadcasts with ``amplitude`` to the batch shape B.
    multiples : array_like, shape (P,)
        Length of each pulse in pulse widths, >= 0 (0 gives an empty pulse).
    signs : array_like, shape (P,)
        Level of each pulse in amplitudes (usually +1 or -1; 0 gives a gap).
    start_s : float, optional
        Start time of the first pulse, s.

    Returns
    -------
    numpy.ndarray, shape (*B, T)
        The input increment; zero before ``start_s`` and from
        ``start_s + sum(multiples) * pulse_width_s`` on.

    Raises
    ------
    InputError
        For a bad time vector, non-finite or non-positive pulse width, negative or
        non-finite multiples, mismatched ``multiples``/``signs``, or shapes that do not
        broadcast.
    """
    t = _check_time(t_s)
    a = _check_finite("amplitude", amplitude)
    dt = _check_pulse_width(pulse_width_s)
    t0 = _check_scalar("start_s", start_s)
    m = _check_finite("multiples", multiples)
    s = _check_finite("signs", signs)
    if m.ndim != 1 or m.size == 0:
        raise InputError(
            f"multiples must be a non-empty 1-D array of shape (P,), got shape {m.shape}."
        )
    if s.shape != m.shape:
        raise InputError(
            f"signs must have the same shape as multiples {m.shape}, got shape {s.shape}."
        )
    if np.any(m < 0.0):
        raise InputError(
            f"multiples = {m.tolist()} has a negative entry; every multiple must be >= 0."
        )
    batch = _batch_shape(a, dt)
    cum = np.concatenate(([0.0], np.cumsum(m)))                       # (P + 1,)
    edges = t0 + cum.reshape((-1,) + (1,) * len(batch)) * np.broadcast_to(dt, batch)
    return _piecewise(t, np.broadcast_to(a, batch), edges, s)


def three_two_one_one(t_s, amplitude, pulse_width_s, start_s=5.0):
    """3-2-1-1 input: +A for 3 dt, -A for 2 dt, +A for dt, -A for dt (7 dt in all).

    Its integral is ``A * dt``. Parameters, return value and errors as in
    :func:`pulse_train`; the output has shape ``(*B, T)``.
    """
    m, s = _PULSE_PATTERNS["3211"]
    return pulse_train(t_s, amplitude, pulse_width_s, m, s, start_s)


def one_two_one(t_s, amplitude, pulse_width_s, start_s=5.0):
    """1-2-1 input: +A for dt, -A for 2 dt, +A for dt (zero mean, 4 dt in all).

    Parameters, return value and errors as in :func:`pulse_train`; the output has
    shape ``(*B, T)``.
    """
    m, s = _PULSE_PATTERNS["121"]
    return pulse_train(t_s, amplitude, pulse_width_s, m, s, start_s)


def doublet(t_s, amplitude, pulse_width_s, start_s=5.0):
    """Doublet: +A for dt, -A for dt (zero mean, 2 dt in all).

    Parameters, return value and errors as in :func:`pulse_train`; the output has
    shape ``(*B, T)``.
    """
    m, s = _PULSE_PATTERNS["doublet"]
    return pulse_train(t_s, amplitude, pulse_width_s, m, s, start_s)


def bank_to_bank(t_s, amplitude, pulse_width_s, hold_s=2.0, start_s=5.0):
    """Bank-to-bank aileron sequence (zero mean).

    Rolls from wings level into one bank, across to the opposite bank and back:
    +A for dt, 0 for ``hold_s``, -A for 2 dt, 0 for ``hold_s``, +A for dt
    (``4 dt + 2 hold_s`` in all).

    Parameters
    ----------
    t_s : array_like, shape (T,)
        Strictly increasing sample times, s.
    amplitude : float or array_like, shape A
        Aileron increment, deg.
    pulse_width_s : float or array_like, shape D
        Roll-in pulse width dt, s, > 0. Broadcasts with ``amplitude`` to the batch B.
    hold_s : float, optional
        Time held at each bank angle, s, >= 0 (scalar).
    start_s : float, optional
        Start time, s.

    Returns
    -------
    numpy.ndarray, shape (*B, T)
        The aileron increment.

    Raises
    ------
    InputError
        As :func:`pulse_train`, and for a negative or non-scalar ``hold_s``.
    """
    t = _check_time(t_s)
    a = _check_finite("amplitude", amplitude)
    dt = _check_pulse_width(pulse_width_s)
    hold = _check_scalar("hold_s", hold_s, low=0.0)
    t0 = _check_scalar("start_s", start_s)
    batch = _batch_shape(a, dt)
    dt = np.broadcast_to(dt, batch)
    hold_b = np.full(batch, hold)
    durations = np.stack([dt, hold_b, 2.0 * dt, hold_b, dt])         # (5, *B)
    edges = t0 + np.concatenate([np.zeros((1,) + batch), np.cumsum(durations, axis=0)])
    levels = np.array([1.0, 0.0, -1.0, 0.0, 1.0])
    return _piecewise(t, np.broadcast_to(a, batch), edges, levels)


# -------------------------------------------------------------------------- multisine
def schroeder_phases_rad(n_frequencies):
    """Schroeder phases ``phi_k = -pi k (k - 1) / K`` for ``k = 1..K``, rad, shape (K,)."""
    k_total = int(n_frequencies)
    if k_total < 1:
        raise InputError(f"n_frequencies = {n_frequencies} is out of range; it must be >= 1.")
    k = np.arange(1, k_total + 1, dtype=float)
    return -np.pi * k * (k - 1.0) / k_total


def multisine(t_s, amplitude, frequencies_hz, start_s=5.0, duration_s=None, phases_rad=None):
    """Sum of sines, scaled to a given peak, on the window ``[start_s, start_s + duration_s)``.

    ``u(t) = sum_k sin(2 pi f_k (t - start_s) + phi_k)``, scaled so that the largest
    ``|u|`` over the samples of ``t_s`` inside the window equals ``|amplitude|``.

    Parameters
    ----------
    t_s : array_like, shape (T,)
        Strictly increasing sample times, s.
    amplitude : float or array_like, shape B
        Peak of the signal, in the unit of the control (e.g. deg).
    frequencies_hz : array_like, shape (K,)
        Frequencies of the sines, Hz, each > 0.
    start_s : float, optional
        Start of the window, s.
    duration_s : float, optional
        Length of the window, s, > 0. Default: the longest period ``1 / min(f)``.
    phases_rad : array_like, shape (K,), optional
        Phase of each sine, rad. Default: Schroeder phases
        (:func:`schroeder_phases_rad`), which keep the crest factor low.

    Returns
    -------
    numpy.ndarray, shape (*B, T)
        The input increment; zero outside the window (all zero when no sample lies in
        the window).

    Raises
    ------
    InputError
        For a bad time vector, non-positive or non-finite frequencies, a phase vector
        of the wrong shape, a non-positive duration, or a sum that is zero at every
        sample in the window (so it cannot be scaled).

    Notes
    -----
    The peak is taken over the samples actually in ``t_s``, so evaluating on a time
    vector that covers only part of the window scales the signal differently.
    """
    t = _check_time(t_s)
    a = _check_finite("amplitude", amplitude)
    f = _check_finite("frequencies_hz", frequencies_hz)
    if f.ndim != 1 or f.size == 0:
        raise InputError(
            f"frequencies_hz must be a non-empty 1-D array of shape (K,), got shape {f.shape}."
        )
    if np.any(f <= 0.0):
        raise InputError(
            f"frequencies_hz = {f.tolist()} has an entry <= 0; every frequency must be > 0 Hz."
        )
    t0 = _check_scalar("start_s", start_s)
    dur = 1.0 / float(np.min(f)) if duration_s is None else _check_scalar(
        "duration_s", duration_s, low=0.0, strict=True)
    if phases_rad is None:
        phi = schroeder_phases_rad(f.size)
    else:
        phi = _check_finite("phases_rad", phases_rad)
        if phi.shape != f.shape:
            raise InputError(
                f"phases_rad must have the same shape as frequencies_hz {f.shape}, "
                f"got shape {phi.shape}."
            )
    tt = t + EDGE_TOLERANCE_S
    window = (tt >= t0) & (tt < t0 + dur)                             # (T,)
    out_shape = np.shape(a) + t.shape
    if not np.any(window):
        return np.zeros(out_shape)
    tau = t[window] - t0
    u = np.sum(np.sin(2.0 * np.pi * f[:, None] * tau[None, :] + phi[:, None]), axis=0)
    peak = float(np.max(np.abs(u)))
    if peak <= 1e-12 * f.size:
        raise InputError(
            "the multisine is zero at every sample in its window, so it cannot be scaled "
            "to the amplitude; use a longer window or a finer time vector."
        )
    shape = np.zeros(t.shape)
    shape[window] = u / peak
    return a[..., None] * shape


# ------------------------------------------------------------------------- durations
def manoeuvre_duration_s(kind, pulse_width_s, hold_s=2.0):
    """Total length of a pulse manoeuvre, s.

    Parameters
    ----------
    kind : {'3211', '121', 'doublet', 'bank_to_bank'}
        The manoeuvre: 7 dt, 4 dt, 2 dt, and ``4 dt + 2 hold_s`` long.
    pulse_width_s : float or array_like
        Pulse width dt, s, > 0.
    hold_s : float, optional
        Hold at each bank angle of the bank-to-bank, s, >= 0.

    Returns
    -------
    float or numpy.ndarray
        Duration, s, with the shape of ``pulse_width_s``.

    Raises
    ------
    InputError
        For an unknown kind (the message lists the valid ones) or a bad pulse width
        or hold.
    """
    if kind not in _DURATION_KINDS:
        raise InputError(
            f"unknown manoeuvre kind {kind!r}; valid kinds are {list(_DURATION_KINDS)}."
        )
    dt = _check_pulse_width(pulse_width_s)
    if kind == "bank_to_bank":
        out = 4.0 * dt + 2.0 * _check_scalar("hold_s", hold_s, low=0.0)
    else:
        out = float(sum(_PULSE_PATTERNS[kind][0])) * dt
    return float(out) if out.ndim == 0 else out


# ------------------------------------------------------------------------- as data
@dataclass(frozen=True)
class ManoeuvreInput:
    """A manoeuvre input described as data.

    Attributes
    ----------
    kind : {'3211', '121', 'doublet', 'bank_to_bank', 'multisine'}
        Which generator to use.
    amplitude : float
        Amplitude (peak, for the multisine), in the unit of the control.
    pulse_width_s : float
        Pulse width dt, s, > 0 (not used by the multisine).
    start_s : float
        Start time, s.
    hold_s : float
        Hold at each bank angle (bank-to-bank only), s, >= 0.
    frequencies_hz : tuple of float
        Multisine frequencies, Hz (multisine only; must then be non-empty).
    duration_s : float or None
        Multisine window length, s; ``None`` gives the longest period ``1/min(f)``.
    """

    kind: str
    amplitude: float
    pulse_width_s: float
    start_s: float = 5.0
    hold_s: float = 2.0
    frequencies_hz: tuple = ()
    duration_s: float | None = None

    def __post_init__(self):
        if self.kind not in MANOEUVRE_KINDS:
            raise InputError(
                f"unknown manoeuvre kind {self.kind!r}; valid kinds are {list(MANOEUVRE_KINDS)}."
            )
        object.__setattr__(self, "frequencies_hz",
                           tuple(float(x) for x in np.ravel(self.frequencies_hz)))
        if self.kind == "multisine" and not self.frequencies_hz:
            raise InputError(
                "a 'multisine' ManoeuvreInput needs at least one frequency in frequencies_hz."
            )

    @property
    def end_s(self):
        """Time the manoeuvre ends, s."""
        if self.kind == "multisine":
            dur = (1.0 / min(self.frequencies_hz) if self.duration_s is None
                   else float(self.duration_s))
            return float(self.start_s) + dur
        return float(self.start_s) + manoeuvre_duration_s(
            self.kind, self.pulse_width_s, self.hold_s)

    def signal(self, t_s):
        """The input increment on ``t_s`` (shape (T,)), shape (T,) for scalar fields."""
        if self.kind == "multisine":
            return multisine(t_s, self.amplitude, np.array(self.frequencies_hz), self.start_s,
                             self.duration_s)
        if self.kind == "bank_to_bank":
            return bank_to_bank(t_s, self.amplitude, self.pulse_width_s, self.hold_s, self.start_s)
        m, s = _PULSE_PATTERNS[self.kind]
        return pulse_train(t_s, self.amplitude, self.pulse_width_s, m, s, self.start_s)
