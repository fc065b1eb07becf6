"""Proof of match to flight-simulator qualification tolerances (FAA 14 CFR Part 60).

Simulator engineers accept a flight model when it reproduces flight-test responses
within the objective-test tolerances of 14 CFR Part 60, Appendix A (full flight
simulators), Table A1A. The tests this module implements, for the manoeuvres the
campaigns fly:

=====================  ========================================================
test (Table A1A)       tolerance
=====================  ========================================================
2.c.10 short period    pitch angle within 1.5 deg **or** pitch rate within
                       2 deg/s; normal acceleration within 0.10 g
2.d.2 roll response    roll rate within 10 % **or** 2 deg/s
2.d.7 Dutch roll       period within 10 %; damping ratio within 0.02
=====================  ========================================================

Interpretation, stated here once:

* a time-history tolerance holds when the largest excursion ``max |flown - logged|``
  over the record is within it;
* of two tolerances joined by "or", the less restrictive applies (either may be met);
* a percentage is of the logged response's peak magnitude over the record (for roll
  rate: ``0.10 * max |p_logged|``);
* the Dutch roll's period and damping ratio are estimated from the free response after
  the input ends, from the flown and from the logged record alike
  (:func:`damped_oscillation`: a decaying sinusoid plus a linear drift, fitted by
  variable projection -- linear least squares inside a search over decay rate and
  frequency). Part 60 also accepts the time to half or double amplitude for the
  damping; only the damping ratio is checked.

Pure kernels: arrays in, small dataclasses out; no I/O.
"""

from dataclasses import asdict, dataclass

import numpy as np

from f16_model.units import RAD2DEG

from ..errors import SysidError

__all__ = ["QualificationError", "Part60Tolerances", "ToleranceItem", "ToleranceCheck",
           "DampedOscillation", "damped_oscillation", "free_response_start",
           "short_period_check", "roll_response_check", "dutch_roll_check",
           "part60_check", "TESTS"]


class QualificationError(SysidError, ValueError):
    """A qualification check cannot be made as asked (missing channel, too short...)."""


@dataclass(frozen=True)
class Part60Tolerances:
    """The Part 60 Appendix A tolerances used (defaults: Table A1A).

    Attributes
    ----------
    pitch_angle_deg, pitch_rate_dps, normal_accel_g : float
        Short period (2.c.10).
    roll_rate_fraction, roll_rate_dps : float
        Roll response (2.d.2): fraction of the logged peak, or deg/s.
    dutch_roll_period_fraction, dutch_roll_damping : float
        Dutch roll (2.d.7): fraction of the logged period; damping ratio.
    """

    pitch_angle_deg: float = 1.5
    pitch_rate_dps: float = 2.0
    normal_accel_g: float = 0.10
    roll_rate_fraction: float = 0.10
    roll_rate_dps: float = 2.0
    dutch_roll_period_fraction: float = 0.10
    dutch_roll_damping: float = 0.02


@dataclass(frozen=True)
class ToleranceItem:
    """One compared quantity: its worst difference against its tolerance (one unit)."""

    quantity: str
    worst: float
    tolerance: float
    unit: str

    @property
    def met(self):
        return bool(np.isfinite(self.worst) and abs(self.worst) <= self.tolerance)

    def to_dict(self):
        return dict(asdict(self), met=self.met)


@dataclass(frozen=True)
class ToleranceCheck:
    """One Part 60 test of one record.

    Attributes
    ----------
    test : str
        ``'short_period'``, ``'roll_response'`` or ``'dutch_roll'``.
    groups : tuple of tuple of ToleranceItem
        The test is met when, in every group, at least one item is met (a group is a
        list of tolerances joined by "or").
    details : dict
        Extra figures (e.g. the estimated periods and damping ratios).
    """

    test: str
    groups: tuple
    details: dict

    @property
    def met(self):
        return all(any(item.met for item in group) for group in self.groups)

    def to_dict(self):
        return {"test": self.test, "met": self.met,
                "groups": [[item.to_dict() for item in g] for g in self.groups],
                "details": self.details}


def _channel(frame, name, owner):
    try:
        v = np.asarray(frame[name], float)
    except (KeyError, IndexError):
        raise QualificationError(f"the {owner} record has no {name!r} channel, which "
                                 "this check needs.") from None
    if v.ndim != 1:
        raise QualificationError(f"channel {name!r} of the {owner} record is not 1-D.")
    return v


def _pair(logged, flown, name):
    a, b = _channel(logged, name, "logged"), _channel(flown, name, "flown")
    if a.shape != b.shape:
        raise QualificationError(f"channel {name!r}: logged and flown differ in length "
                                 f"({a.size} against {b.size}).")
    return a, b


def _worst(a, b, scale=1.0):
    d = (b - a) * scale
    return float(np.max(np.abs(d))) if np.isfinite(d).all() else float("inf")


def short_period_check(logged, flown, tol=Part60Tolerances()):
    """Part 60 test 2.c.10: pitch angle or pitch rate, and normal acceleration.

    Parameters
    ----------
    logged, flown : pandas.DataFrame or mapping of str -> (T,)
        ``theta_rad``, ``q_rps`` and ``nz_g`` on the same time base.
    tol : Part60Tolerances

    Returns
    -------
    ToleranceCheck
    """
    th = _pair(logged, flown, "theta_rad")
    q = _pair(logged, flown, "q_rps")
    nz = _pair(logged, flown, "nz_g")
    pitch = (ToleranceItem("pitch angle", _worst(*th, RAD2DEG), tol.pitch_angle_deg, "deg"),
             ToleranceItem("pitch rate", _worst(*q, RAD2DEG), tol.pitch_rate_dps, "deg/s"))
    accel = (ToleranceItem("normal acceleration", _worst(*nz), tol.normal_accel_g, "g"),)
    return ToleranceCheck("short_period", (pitch, accel), {})


def roll_response_check(logged, flown, tol=Part60Tolerances()):
    """Part 60 test 2.d.2: roll rate within a fraction of the logged peak or deg/s.

    Parameters
    ----------
    logged, flown : pandas.DataFrame or mapping of str -> (T,)
        ``p_rps`` on the same time base.

    Returns
    -------
    ToleranceCheck
        One group of two items (the fraction, as deg/s of the logged peak, and the
        absolute tolerance); ``details['peak_roll_rate_dps']``.
    """
    p = _pair(logged, flown, "p_rps")
    worst = _worst(*p, RAD2DEG)
    peak = float(np.max(np.abs(p[0]))) * RAD2DEG
    group = (ToleranceItem("roll rate (share of the logged peak)", worst,
                           tol.roll_rate_fraction * peak, "deg/s"),
             ToleranceItem("roll rate", worst, tol.roll_rate_dps, "deg/s"))
    return ToleranceCheck("roll_response", (group,), {"peak_roll_rate_dps": peak})


@dataclass(frozen=True)
class DampedOscillation:
    """``y(t) = c + d t + exp(-sigma t) (a cos(w t) + b sin(w t))``, fitted.

    Attributes
    ----------
    period_s : float
        Damped period ``2 pi / w``.
    damping_ratio : float
        ``sigma / sqrt(sigma^2 + w^2)`` (negative: a growing oscillation).
    natural_frequency_rps : float
        ``sqrt(sigma^2 + w^2)``.
    r2 : float
        Share of the signal's variance the fit explains.
    """

    period_s: float
    damping_ratio: float
    natural_frequency_rps: float
    r2: float


def _vp_residual(t, y, sigma, w):
    """Variable projection: the residual of the best linear fit for (sigma, w)."""
    e = np.exp(-sigma * t)
    basis = np.column_stack([np.ones_like(t), t, e * np.cos(w * t), e * np.sin(w * t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return y - basis @ coef


def damped_oscillation(t_s, y, min_period_s=None, max_period_s=None):
    """Period and damping ratio of a decaying (or growing) oscillation.

    Parameters
    ----------
    t_s : array_like, shape (T,)
        Times (s), increasing.
    y : array_like, shape (T,)
        The free response (any unit).
    min_period_s, max_period_s : float, optional
        Search range of the period; default four samples to the record's length.

    Returns
    -------
    DampedOscillation

    Raises
    ------
    QualificationError
        Fewer than 16 samples, non-finite values, or no oscillation (a flat signal).

    Notes
    -----
    A grid over ``(sigma, w)`` (the linear coefficients solved by least squares at
    each point) finds the basin, ``scipy.optimize.least_squares`` refines it. The
    linear drift absorbs a slow mode (spiral, phugoid) under the oscillation.
    """
    from scipy.optimize import least_squares

    t = np.asarray(t_s, float)
    y = np.asarray(y, float)
    if t.shape != y.shape or t.ndim != 1 or t.size < 16:
        raise QualificationError(f"damped_oscillation needs two 1-D arrays of one length "
                                 f">= 16; got shapes {t.shape} and {y.shape}.")
    if not (np.isfinite(t).all() and np.isfinite(y).all()):
        raise QualificationError("damped_oscillation got NaN/inf values.")
    t = t - t[0]
    span = float(t[-1])
    dt = float(np.median(np.diff(t)))
    ss = float(np.sum((y - y.mean()) ** 2))
    if span <= 0 or ss <= 0:
        raise QualificationError("damped_oscillation got a flat signal: no oscillation "
                                 "to measure.")
    lo = min_period_s or 4 * dt
    hi = max_period_s or span
    ws = 2 * np.pi / np.geomspace(hi, lo, 60)
    zetas = np.linspace(-0.3, 0.9, 25)
    best = (np.inf, None)
    for w in ws:
        for z in zetas:
            sigma = z * w / np.sqrt(1 - z ** 2)
            if sigma * span < -5:                       # growing beyond e^5: not physical
                continue
            r = _vp_residual(t, y, sigma, w)
            cost = float(r @ r)
            if cost < best[0]:
                best = (cost, (sigma, w))
    sol = least_squares(lambda p: _vp_residual(t, y, p[0], p[1]), best[1],
                        bounds=([-5 / span, 2 * np.pi / hi / 2], [np.inf, 2 * np.pi / lo]))
    sigma, w = (float(v) for v in sol.x)
    r = _vp_residual(t, y, sigma, w)
    wn = float(np.hypot(sigma, w))
    return DampedOscillation(period_s=2 * np.pi / w, damping_ratio=sigma / wn,
                             natural_frequency_rps=wn, r2=1 - float(r @ r) / ss)


def free_response_start(t_s, u, threshold=0.1):
    """Time the input ends: the first sample after its last excursion from its initial
    value beyond ``threshold`` times its largest excursion.

    Parameters
    ----------
    t_s, u : array_like, shape (T,)
        Times (s) and the input (e.g. rudder, deg).
    threshold : float
        Share of the largest excursion that counts as input (0.1: well above the noise
        of a logged surface).

    Returns
    -------
    float
        Seconds; ``t_s[0]`` for an input that never moves.
    """
    t = np.asarray(t_s, float)
    d = np.abs(np.asarray(u, float) - float(np.asarray(u, float)[0]))
    peak = float(d.max()) if d.size else 0.0
    if peak <= 0:
        return float(t[0])
    last = int(np.flatnonzero(d > threshold * peak)[-1])
    return float(t[min(last + 1, t.size - 1)])


def dutch_roll_check(t_s, logged, flown, free_from_s, channel="r_rps",
                     tol=Part60Tolerances()):
    """Part 60 test 2.d.7: Dutch roll period and damping ratio, flown against logged.

    Parameters
    ----------
    t_s : array_like, shape (T,)
    logged, flown : pandas.DataFrame or mapping of str -> (T,)
        Holding ``channel`` (default yaw rate, rad/s).
    free_from_s : float
        Start of the free response (e.g. :func:`free_response_start` of the rudder).
    channel : str
        The response whose oscillation is measured.

    Returns
    -------
    ToleranceCheck
        ``details``: each record's :class:`DampedOscillation` as a dict.

    Raises
    ------
    QualificationError
        A missing channel, or fewer than 16 samples of free response.
    """
    t = np.asarray(t_s, float)
    a, b = _pair(logged, flown, channel)
    keep = t >= free_from_s
    if keep.sum() < 16:
        raise QualificationError(f"the Dutch roll record has {int(keep.sum())} samples "
                                 f"after its input ends at {free_from_s:.2f} s; 16 or more "
                                 "are needed.")
    ref = damped_oscillation(t[keep], a[keep])
    if not np.isfinite(b[keep]).all():
        got = DampedOscillation(np.nan, np.nan, np.nan, np.nan)
    else:
        got = damped_oscillation(t[keep], b[keep])
    period = ToleranceItem("period", got.period_s - ref.period_s,
                           tol.dutch_roll_period_fraction * ref.period_s, "s")
    damping = ToleranceItem("damping ratio", got.damping_ratio - ref.damping_ratio,
                            tol.dutch_roll_damping, "-")
    return ToleranceCheck("dutch_roll", ((period,), (damping,)),
                          {"channel": channel, "free_from_s": float(free_from_s),
                           "logged": asdict(ref), "flown": asdict(got)})


#: The Part 60 tests applied per manoeuvre type.
TESTS = {"short_period": ("short_period",), "bank_to_bank": ("roll_response",),
         "dutch_roll": ("dutch_roll",)}


def part60_check(manoeuvre, t_s, logged, flown, tol=Part60Tolerances(),
                 input_channel="rudder_deg"):
    """The Part 60 tests of one record for its manoeuvre type (:data:`TESTS`).

    Parameters
    ----------
    manoeuvre : str
        ``'short_period'``, ``'bank_to_bank'`` or ``'dutch_roll'``.
    t_s : array_like, shape (T,)
    logged, flown : pandas.DataFrame or mapping
        The channels the tests need (``theta_rad, q_rps, nz_g``; ``p_rps``; ``r_rps``),
        and for the Dutch roll the logged ``input_channel`` (its end starts the free
        response).

    Returns
    -------
    list of ToleranceCheck

    Raises
    ------
    QualificationError
        An unknown manoeuvre type (the valid ones named) or a missing channel.
    """
    if manoeuvre not in TESTS:
        raise QualificationError(f"no Part 60 test for manoeuvre {manoeuvre!r}; valid: "
                                 f"{', '.join(TESTS)}.")
    out = []
    for test in TESTS[manoeuvre]:
        if test == "short_period":
            out.append(short_period_check(logged, flown, tol))
        elif test == "roll_response":
            out.append(roll_response_check(logged, flown, tol))
        else:
            start = free_response_start(t_s, _channel(logged, input_channel, "logged"))
            out.append(dutch_roll_check(t_s, logged, flown, start, tol=tol))
    return out
