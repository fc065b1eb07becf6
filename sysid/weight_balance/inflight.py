"""In-flight weight and balance: steady wings-level segments of a flight log, then W and xcg.

The structured networks of :mod:`sysid.weight_balance.models` hold only in steady, wings-level
flight, where ``W cos(theta) = -qbar S Cz`` and ``Cm = 0`` about the c.g. The
estimator therefore

1. finds the steady, wings-level segments of a log with :class:`SteadyDetector`, whose
   criteria are evaluated on a centred sliding window of ``window_s`` seconds:

   * wings level: window mean of ``|phi|`` at most ``max_bank_deg``;
   * no rotation: window means of ``p``, ``q`` and ``r`` each within ``max_rate_dps``;
   * steady angle of attack and elevator: window standard deviations of ``alpha`` and
     ``elevator`` at most ``max_alpha_std_deg`` and ``max_elevator_std_deg`` (the
     noise of a flight-test vane and potentiometer passes, a manoeuvre does not);
   * unaccelerated normal to the path: ``|mean(az)/g + mean(cos(theta) cos(phi))|`` at
     most ``max_nz_error`` (in steady flight the accelerometer reads
     ``az = -g cos(theta) cos(phi)``; this bounds the error of the weight relation);

   a segment is a run of samples meeting every criterion that lasts at least
   ``min_duration_s``;
2. evaluates the networks on every sample of every segment (gamma = theta - alpha,
   exact for wings-level flight without sideslip), checks each segment's mean
   condition against the training envelope, and averages per segment.

Standard errors
---------------
``weight_se_lbf`` and ``xcg_se`` are the standard errors of a segment's mean from its
own samples: what sensor noise and unsteadiness inside the segment leave in it, the
scatter of the segment mean over repeated flights of the same record. They are
computed by overlapping batch means (:func:`block_se`, blocks of
:data:`SE_BLOCK_S` seconds), which stays right when the per-sample estimates are
correlated in time, where ``std / sqrt(n)`` would be too small by the square root of
the correlation time in samples. They do **not** contain the networks' own error
(their approximation of Cz and Cm_ref at the segment's condition), which no sample of
a segment can show and which is usually much larger (``docs/weight-balance.md``: c.g.
standard errors of 1-5e-5 cbar against network errors of 1e-3). Where several
segments were flown at one weight and c.g., :func:`segment_scatter` gives the scatter
of their estimates across the conditions, a measure of that error.

:func:`simulate_wb_flights` flies climb, cruise and descent records at a given weight
and c.g., with an elevator and an aileron doublet in each (so that a log holds steady
and unsteady parts), through the project's sensor model.
"""

from dataclasses import dataclass

import numpy as np
import pandas as pd

from f16_model import AircraftParams
from f16_model.manoeuvres import doublet
from f16_model.simulate import COMMAND_NAMES, simulate
from f16_model.state import ControlIndex
from f16_model.trim import trim
from f16_model.units import G_DYNAMICS_FPS2, RAD2DEG

from ..errors import plain
from ..flighttest.flight import logs_from_simulation
from ..flighttest.flightlog import FlightLog, checked_columns
from ..flighttest.sensors import sensor_preset
from .data import WBDataError, WBEnvelopeError
from .models import S_FT2, XCG_REF, WBModelError

__all__ = ["SteadyDetector", "NoSteadySegmentError", "WBEstimate", "estimate_weight_balance",
           "WBFlightPhase", "DEFAULT_PHASES", "fly_wb_phases", "wb_flight_logs",
           "simulate_wb_flights", "ESTIMATOR_COLUMNS", "check_estimator_log", "SE_BLOCK_S",
           "block_se", "segment_scatter"]

#: The log channels the estimator reads.
ESTIMATOR_COLUMNS = ("t_s", "alpha_rad", "mach", "alt_ft", "qbar_psf", "phi_rad",
                     "theta_rad", "p_rps", "q_rps", "r_rps", "az_fps2", "elevator_deg")
#: Block length of the segment standard errors' overlapping batch means, s
#: (:func:`block_se`): correlation in time up to about this long is accounted for.
SE_BLOCK_S = 1.0


class NoSteadySegmentError(WBDataError):
    """A flight log has no steady, wings-level segment long enough to estimate from."""


@dataclass(frozen=True)
class SteadyDetector:
    """Steady, wings-level segment detector (criteria in the module docstring)."""

    window_s: float = 4.0
    min_duration_s: float = 5.0
    max_bank_deg: float = 2.0
    max_rate_dps: float = 0.3
    max_alpha_std_deg: float = 0.1
    max_elevator_std_deg: float = 0.1
    max_nz_error: float = 0.02

    def __post_init__(self):
        for name in ("window_s", "min_duration_s", "max_bank_deg", "max_rate_dps",
                     "max_alpha_std_deg", "max_elevator_std_deg", "max_nz_error"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise WBDataError(f"SteadyDetector.{name} must be a positive number, got "
                                  f"{float(v)}.")

    def criteria(self, col, dt_s):
        """Per-sample boolean mask of each criterion, from the log columns ``col``."""
        n = max(3, int(round(self.window_s / dt_s)) | 1)          # odd, centred
        mean = lambda v: _rolling_mean(v, n)                      # noqa: E731
        std = lambda v: np.sqrt(np.maximum(_rolling_mean(v * v, n) - mean(v) ** 2, 0.0))  # noqa: E731
        rate = np.radians(self.max_rate_dps)
        a_deg = col["alpha_rad"] * RAD2DEG
        with np.errstate(invalid="ignore"):
            return {
                f"|phi| <= {self.max_bank_deg} deg":
                    mean(np.abs(col["phi_rad"])) * RAD2DEG <= self.max_bank_deg,
                f"|p|, |q|, |r| <= {self.max_rate_dps} deg/s":
                    (np.abs(mean(col["p_rps"])) <= rate) & (np.abs(mean(col["q_rps"])) <= rate)
                    & (np.abs(mean(col["r_rps"])) <= rate),
                f"std(alpha) <= {self.max_alpha_std_deg} deg":
                    std(a_deg - a_deg.mean()) <= self.max_alpha_std_deg,
                f"std(elevator) <= {self.max_elevator_std_deg} deg":
                    std(col["elevator_deg"] - col["elevator_deg"].mean())
                    <= self.max_elevator_std_deg,
                f"|nz error| <= {self.max_nz_error}":
                    np.abs(mean(col["az_fps2"]) / G_DYNAMICS_FPS2
                           + mean(np.cos(col["theta_rad"]) * np.cos(col["phi_rad"])))
                    <= self.max_nz_error,
            }

    def segments(self, col, dt_s):
        """``(segments, criteria)``: a DataFrame of runs (``i_start``, ``i_stop``
        exclusive, ``t_start_s``, ``t_end_s``) and the per-criterion masks."""
        crit = self.criteria(col, dt_s)
        ok = np.logical_and.reduce(list(crit.values()))
        edges = np.diff(np.concatenate([[0], ok.astype(np.int8), [0]]))
        starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        keep = (stops - starts) * dt_s >= self.min_duration_s
        t = col["t_s"]
        seg = pd.DataFrame({"i_start": starts[keep], "i_stop": stops[keep],
                            "t_start_s": t[starts[keep]], "t_end_s": t[stops[keep] - 1]})
        return seg, crit, (starts, stops)


def _rolling_mean(v, n):
    """Centred moving average over ``n`` (odd) samples; NaN where the window is short."""
    v = np.asarray(v, float)
    out = np.full(v.shape, np.nan)
    if v.size < n:
        return out
    c = np.concatenate([[0.0], np.cumsum(v)])
    h = n // 2
    out[h:v.size - h] = (c[n:] - c[:-n]) / n
    return out


def block_se(v, block):
    """Standard error of the mean of a time series whose errors may be correlated in time.

    Overlapping batch means (Meketon & Schmeiser 1984; Welch's bias factor): with the
    means ``m_j`` of all ``n - L + 1`` windows of ``L`` consecutive samples and the
    overall mean ``m``,

        se^2 = L / ((n - L + 1) (n - L)) * sum_j (m_j - m)^2,

    the moving-block bootstrap's variance of the mean in closed form (its limit for
    infinitely many resamples, so no random draws). Correlation over up to about ``L``
    samples is accounted for; for uncorrelated samples it estimates
    ``std / sqrt(n)``, and ``L = 1`` is exactly ``std(ddof=1) / sqrt(n)``.

    Parameters
    ----------
    v : array_like, shape (n,)
        The series, in its own units (per-sample weights in lbf, say).
    block : int
        Block length ``L`` in samples; at most ``n // 5`` is used (at least five
        blocks' worth of samples).

    Returns
    -------
    float
        The standard error of ``mean(v)``, in the units of ``v``; NaN for ``n < 2``.
    """
    v = np.asarray(v, float)
    n = v.size
    if n < 2:
        return float("nan")
    L = int(max(1, min(int(block), n // 5)))
    c = np.concatenate([[0.0], np.cumsum(v - v.mean())])
    dev = (c[L:] - c[:-L]) / L                        # window means less the mean
    return float(np.sqrt(L * np.dot(dev, dev) / ((n - L + 1) * (n - L))))


def segment_scatter(segments):
    """Scatter of segment estimates that share one weight and c.g., across conditions.

    The segment standard errors (:func:`block_se`) hold the noise inside each segment
    only; the networks' error depends on the flight condition and is common to all
    samples of a segment. Where the segments were flown at one weight and c.g. (one
    flight, fuel burn negligible between them), the standard deviation of their
    estimates over the conditions measures that error: on the simulated records of
    ``docs/weight-balance.md`` it is of the order of the segments' actual errors, and
    much larger than their standard errors. It does not show an error common to every
    condition.

    Parameters
    ----------
    segments : pandas.DataFrame
        Rows of :attr:`WBEstimate.segments` (of one log or several concatenated).

    Returns
    -------
    dict
        ``n_segments``; ``weight_lbf`` and ``xcg`` (mean of the segment estimates, lbf
        and fraction of cbar); ``weight_scatter_lbf`` and ``xcg_scatter`` (their
        standard deviation, ``ddof=1``; NaN for fewer than two segments).
    """
    n = len(segments)
    w = np.asarray(segments["weight_lbf"], float)
    x = np.asarray(segments["xcg"], float)
    spread = (lambda v: float(np.std(v, ddof=1))) if n >= 2 else (lambda v: float("nan"))
    return {"n_segments": n,
            "weight_lbf": float(w.mean()) if n else float("nan"),
            "weight_scatter_lbf": spread(w),
            "xcg": float(x.mean()) if n else float("nan"), "xcg_scatter": spread(x)}


@dataclass(frozen=True)
class WBEstimate:
    """Result of :func:`estimate_weight_balance`.

    Attributes
    ----------
    segments : pandas.DataFrame
        One row per steady segment used: ``t_start_s, t_end_s, t_mid_s, n_samples``,
        the mean condition ``mach, alt_ft, alpha_deg, gamma_deg``, and the estimates
        ``weight_lbf, xcg`` (segment means) with their standard errors
        ``weight_se_lbf, xcg_se`` (lbf, fraction of cbar): the noise of each mean from
        its own samples, by overlapping batch means (:func:`block_se`), correlation in
        time included. They leave out the networks' own error, which is usually
        larger (module docstring; :func:`segment_scatter`).
    samples : pandas.DataFrame
        Per-sample estimates inside the segments: ``t_s, segment, weight_lbf, xcg``.
    dropped : pandas.DataFrame
        Segments left out because they lie outside the training envelope (with
        ``outside='drop'``), with the reason.
    """

    segments: pd.DataFrame
    samples: pd.DataFrame
    dropped: pd.DataFrame


def _steady_input(log, detector):
    """The checked channels, the time base and the steady segments of a log (what the
    estimator needs before the networks); raise naming what is wrong."""
    col = checked_columns(log, required=ESTIMATOR_COLUMNS, required_meta=())
    for key, mine in (("s_ft2", S_FT2), ("xcg_ref_cbar", XCG_REF)):
        if key in log.meta and abs(float(log.meta[key]) - mine) > 1e-9:
            raise WBModelError(f"log {log.name!r} has {key} = {float(log.meta[key])}, but "
                               f"the networks' fixed layers use {float(mine)}.")
    t = col["t_s"]
    dt = float(t[1] - t[0])
    seg, crit, (starts, stops) = detector.segments(col, dt)
    if seg.empty:
        longest = float((stops - starts).max() * dt) if starts.size else 0.0
        fails = ", ".join(f"{name}: fails on {np.mean(~m) * 100:.0f} % of samples"
                          for name, m in crit.items())
        raise NoSteadySegmentError(
            f"log {log.name!r} ({t[-1] - t[0]:.1f} s) has no steady, wings-level segment of "
            f"at least {float(detector.min_duration_s)} s (longest run meeting every "
            f"criterion: {longest:.1f} s, {float(detector.window_s)} s window). Criteria: "
            f"{fails}. Loosen the SteadyDetector or give a log with steady flight.")
    return col, t, seg


def check_estimator_log(log, detector=None):
    """Check a log for :func:`estimate_weight_balance` without the networks.

    Everything the estimator checks before it evaluates the networks: the channels of
    :data:`ESTIMATOR_COLUMNS` (present, finite, uniform time base, angles in radians:
    :func:`~sysid.flighttest.flightlog.checked_columns`), the geometry metadata, and at
    least one steady, wings-level segment. Cheap: run it on every log before training.

    Parameters
    ----------
    log : FlightLog
    detector : SteadyDetector, optional

    Returns
    -------
    pandas.DataFrame
        The steady segments (``i_start, i_stop, t_start_s, t_end_s``).

    Raises
    ------
    FlightLogError
        A needed channel is missing or holds NaN/inf, or the time base is bad.
    WBModelError
        The log's reference area or reference point differ from the networks' fixed
        layers.
    NoSteadySegmentError
        No segment meets the detector.
    """
    detector = SteadyDetector() if detector is None else detector
    return _steady_input(log, detector)[2]


def estimate_weight_balance(log, models, detector=None, outside="raise",
                            load_factor="measured", se_block_s=SE_BLOCK_S):
    """Weight and c.g. estimates, with time stamps, from the steady segments of a log.

    Parameters
    ----------
    log : FlightLog
        Needs the channels :data:`ESTIMATOR_COLUMNS` (no mass columns: those are the
        unknowns).
    models : WBModels, WXNNModel or WBEnsemble
        Trained networks (:func:`sysid.weight_balance.models.fit_wb`,
        :func:`~sysid.weight_balance.models.fit_wxnn` or
        :func:`~sysid.weight_balance.models.fit_wb_ensemble`).
    detector : SteadyDetector, optional
    outside : {'raise', 'drop'}
        A segment outside the networks' training envelope raises
        :class:`~sysid.weight_balance.data.WBEnvelopeError` (default), or is dropped and listed.
    load_factor : {'measured', 'steady'}
        The weight relation's load factor. ``'steady'``: the paper's eq. (13),
        ``W = -qbar S Cz / cos(theta)``, exact only in steady flight. ``'measured'``
        (default): ``W = -qbar S Cz / n`` with the accelerometer's ``n = -az/g``, which
        equals ``cos(theta)`` in steady flight and stays exact through the slow
        normal accelerations of a phugoid or a climb at fixed thrust (the accelerometer
        offset from the c.g. is neglected: its effect scales with the pitch rate and
        acceleration, which the detector bounds).
    se_block_s : float
        Block length of the segments' standard errors, s (:func:`block_se`; default
        :data:`SE_BLOCK_S`): correlation of the per-sample estimates over up to
        about this long is accounted for.

    Returns
    -------
    WBEstimate

    Raises
    ------
    FlightLogError
        A needed channel is missing or holds NaN/inf (nothing is dropped silently).
    NoSteadySegmentError
        No segment meets the detector; the message says which criteria failed where.
    WBEnvelopeError
        A segment lies outside the training envelope (``outside='raise'``).
    """
    if outside not in ("raise", "drop"):
        raise WBModelError(f"outside must be 'raise' or 'drop', got {outside!r}.")
    if load_factor not in ("measured", "steady"):
        raise WBModelError(f"load_factor must be 'measured' or 'steady', got {load_factor!r}.")
    if not (isinstance(se_block_s, (int, float, np.number)) and np.isfinite(se_block_s)
            and se_block_s > 0):
        raise WBModelError(f"se_block_s must be a positive number of seconds, got "
                           f"{plain(se_block_s)}.")
    detector = SteadyDetector() if detector is None else detector
    col, t, seg = _steady_input(log, detector)
    block = max(1, int(round(float(se_block_s) / float(t[1] - t[0]))))
    alpha_deg = col["alpha_rad"] * RAD2DEG
    gamma_deg = (col["theta_rad"] - col["alpha_rad"]) * RAD2DEG
    env = getattr(models, "envelope", None)
    rows, samples, dropped = [], [], []
    for s in seg.itertuples(index=False):
        sl = slice(int(s.i_start), int(s.i_stop))
        cond = {"mach": col["mach"][sl].mean(), "alt_ft": col["alt_ft"][sl].mean(),
                "alpha_deg": alpha_deg[sl].mean(), "gamma_deg": gamma_deg[sl].mean()}
        why = env.violations(**cond)[0] if env is not None else ""
        if why:
            if outside == "raise":
                raise WBEnvelopeError(
                    f"log {log.name!r}: the steady segment {s.t_start_s:.2f}-{s.t_end_s:.2f} s "
                    f"lies outside the networks' training envelope ({why}); pass "
                    "outside='drop' to skip such segments.")
            dropped.append({"t_start_s": s.t_start_s, "t_end_s": s.t_end_s, "reason": why})
            continue
        df = pd.DataFrame({"mach": col["mach"][sl], "alpha_deg": alpha_deg[sl],
                           "elevator_deg": col["elevator_deg"][sl],
                           "gamma_deg": gamma_deg[sl], "qbar_psf": col["qbar_psf"][sl],
                           "theta_rad": col["theta_rad"][sl]})
        if load_factor == "measured":
            # the fixed layer with theta = 0 gives -qbar S Cz; divide by the measured n
            w, x = models.predict(df.assign(theta_rad=0.0))
            w = w / (-col["az_fps2"][sl] / G_DYNAMICS_FPS2)
        else:
            w, x = models.predict(df)
        n = w.size
        rows.append({"t_start_s": s.t_start_s, "t_end_s": s.t_end_s,
                     "t_mid_s": 0.5 * (s.t_start_s + s.t_end_s), "n_samples": n, **cond,
                     "weight_lbf": w.mean(), "weight_se_lbf": block_se(w, block),
                     "xcg": x.mean(), "xcg_se": block_se(x, block)})
        samples.append(pd.DataFrame({"t_s": t[sl], "segment": len(rows) - 1,
                                     "weight_lbf": w, "xcg": x}))
    seg_cols = ["t_start_s", "t_end_s", "t_mid_s", "n_samples", "mach", "alt_ft", "alpha_deg",
                "gamma_deg", "weight_lbf", "weight_se_lbf", "xcg", "xcg_se"]
    return WBEstimate(
        segments=pd.DataFrame(rows, columns=seg_cols),
        samples=(pd.concat(samples, ignore_index=True) if samples else
                 pd.DataFrame(columns=["t_s", "segment", "weight_lbf", "xcg"])),
        dropped=pd.DataFrame(dropped, columns=["t_start_s", "t_end_s", "reason"]))


@dataclass(frozen=True)
class WBFlightPhase:
    """One simulated record: a trimmed, wings-level start and a doublet in each axis."""

    name: str
    mach: float
    alt_ft: float
    gamma_deg: float = 0.0
    duration_s: float = 90.0
    elevator_doublet_s: float = 25.0        # start times; negative: none
    aileron_doublet_s: float = 55.0


#: Climb, cruise and descent inside the paper-preset training envelope.
DEFAULT_PHASES = (WBFlightPhase("climb", 0.60, 10000.0, 5.0),
                  WBFlightPhase("cruise", 0.75, 25000.0, 0.0),
                  WBFlightPhase("descent", 0.50, 15000.0, -3.0))


def fly_wb_phases(weight_lbf, xcg, phases=DEFAULT_PHASES, dt_s=0.01):
    """Fly ``phases`` (one batch) at a weight and c.g.; returns ``(sim, params)``.

    Each record starts trimmed (wings level, ``balance='sideslip'``, thrust and elevator
    then held) and carries a 1-deg elevator doublet and a 2-deg aileron doublet (1-s
    pulses) at the phase's times, so that the log has steady and unsteady parts. All
    records run for the longest phase's duration; :func:`wb_flight_logs` cuts them.
    """
    phases = tuple(phases)
    if not phases:
        raise WBDataError("give at least one WBFlightPhase.")
    params = AircraftParams().with_weight(float(weight_lbf), float(xcg))
    tr = trim(mach=np.array([p.mach for p in phases]), alt_ft=np.array([p.alt_ft for p in phases]),
              gamma_deg=np.array([p.gamma_deg for p in phases]), params=params,
              balance="sideslip")
    nt = int(round(max(p.duration_s for p in phases) / dt_s)) + 1
    t = np.arange(nt) * dt_s
    cmd = np.repeat(tr.controls.to_array()[:, None, :len(COMMAND_NAMES)], nt, axis=1)
    for i, p in enumerate(phases):
        if p.elevator_doublet_s >= 0:
            cmd[i, :, ControlIndex.elevator_deg] += doublet(t, 1.0, 1.0, start_s=p.elevator_doublet_s)
        if p.aileron_doublet_s >= 0:
            cmd[i, :, ControlIndex.aileron_deg] += doublet(t, 2.0, 1.0, start_s=p.aileron_doublet_s)
    return simulate(tr.state, cmd, dt_s=dt_s, params=params), params


def wb_flight_logs(sim, params, phases=DEFAULT_PHASES, sensors="flight_test", seed=0):
    """The logs of a :func:`fly_wb_phases` batch through a sensor model, one per phase.

    The truth travels in the ``true_*`` columns and ``meta['weight_lbf']``; one
    generator seeded with ``seed`` draws the sensor errors of the records in order.
    """
    phases = tuple(phases)
    dt_s = float(sim.t_s[1] - sim.t_s[0])
    weight = float(np.broadcast_to(params.weight_lbf, (len(phases),))[0])
    rng = np.random.default_rng(seed)
    per_flight = sensor_preset(sensors).per_flight
    metas = [{"test_point": p.name, "mach": p.mach, "alt_ft": p.alt_ft,
              "gamma_deg": p.gamma_deg, "weight_lbf": weight, "seed": int(seed)}
             | ({"flight": "wb_flight"} if per_flight else {}) for p in phases]
    # Per-flight errors (one instrumentation state for the three phases): a fresh
    # generator of the flight for each record.
    erngs = ([np.random.default_rng([int(seed), 1]) for _ in phases] if per_flight
             else None)
    logs = logs_from_simulation(sim, params, sensors, [rng] * len(phases), metas=metas,
                                error_rngs=erngs)
    out = []
    for log, p in zip(logs, phases):
        n = int(round(p.duration_s / dt_s)) + 1
        out.append(log if n >= len(log.data) else
                   FlightLog(log.data.iloc[:n].reset_index(drop=True), log.meta))
    return out


def simulate_wb_flights(weight_lbf, xcg, phases=DEFAULT_PHASES, sensors="flight_test",
                        seed=0, dt_s=0.01):
    """Fly ``phases`` at a weight and c.g. and log them: one :class:`FlightLog` each
    (:func:`fly_wb_phases`, then :func:`wb_flight_logs`)."""
    sim, params = fly_wb_phases(weight_lbf, xcg, phases, dt_s)
    return wb_flight_logs(sim, params, phases, sensors, seed)
