"""Data compatibility check: flight-path reconstruction by output error.

The measured specific forces and angular rates drive the flat-earth kinematic equations
of a rigid body (the same equations the plant integrates, with its gravity
``G_DYNAMICS_FPS2``); the integrated airspeed, angles of attack and sideslip, Euler
angles and altitude are fitted to the measured ones. The unknowns are

* per record, the initial states ``u, v, w`` (body-axis velocity, ft/s), ``phi, theta,
  psi`` (rad) and ``h`` (ft);
* per flight (records that share one instrumentation system), the additive biases of
  the rate gyros and accelerometers, the bias and scale factor of the alpha and beta
  vanes, optionally a constant wind (north, east, down; ft/s) and a time delay of the
  air-data channels (s).

Sensor model (the convention of :mod:`sysid.flighttest.sensors`)::

    measured = (1 + scale) * true + bias          (alpha_rad, beta_rad)
    measured = true + bias                        (p, q, r, ax, ay, az)

Kinematics, body axes, ``(u, v, w)`` the inertial velocity; the inputs are the
measured rates and specific forces less their biases, the specific force moved from
the accelerometer at ``meta['accel_pos_ft']`` to the c.g. with the derivative of the
measured rates::

    u' = r v - q w - g sin(theta) + ax        phi'   = p + tan(theta) (q sin(phi) + r cos(phi))
    v' = p w - r u + g cos(theta) sin(phi) + ay   theta' = q cos(phi) - r sin(phi)
    w' = q u - p v + g cos(theta) cos(phi) + az   psi'   = (q sin(phi) + r cos(phi)) / cos(theta)
    h' = u sin(theta) - v sin(phi) cos(theta) - w cos(phi) cos(theta)

and the air-relative velocity is ``(u, v, w)`` less the wind in body axes, from which
``V``, ``alpha = atan2(w_a, u_a)`` and ``beta = asin(v_a / V)``.

Estimation: maximum likelihood with unknown diagonal noise covariance, by the
relaxation strategy (Jategaonkar, *Flight Vehicle System Identification*, ch. 4 and
10): each iteration updates the covariance from the residuals, then takes a
Levenberg-Marquardt step on the weighted least-squares cost. The integration (RK4 on
the sample grid, inputs linear between samples) runs as one NumPy batch over every
record of every flight and every finite-difference perturbation; the small normal
equations are solved per flight. The standard errors are the Cramer-Rao bounds of the
measurement noise plus the share of the gyro and accelerometer noise: those drive the
integration, so their noise is process noise that output error partly absorbs into
the biases (its random walk looks like a bias); that share is computed by simulating
draws of the input noise (its level estimated from the measured signals) through the
linearised estimator. Without it, the gyro-bias bounds are about 10 times too small
(``docs/compatibility.md`` gives the measurement). The plain bounds are reported as
``std_white``.

A parameter the flight does not determine (standard error above
:data:`IDENTIFIABLE_STD`; for a vane, of its correction over the flight's angles), e.g.
the sideslip vane in a wings-level short period, is flagged, held at zero and the rest
re-estimated; it is listed in ``unidentifiable``. ``docs/compatibility.md`` states the
assumptions.
"""

import zlib
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from f16_model.units import DEG2RAD, G_DYNAMICS_FPS2, RAD2DEG

from ..differentiate import DEFAULT_METHOD, differentiate
from ..errors import CompatError, plain
from ..flighttest.flightlog import TRUTH_PREFIX, FlightLog, checked_columns

__all__ = ["reconstruct", "reconstruct_flights", "correct_logs", "CompatResult",
           "group_by_flight",
           "INPUT_BIASES", "OBSERVED", "IDENTIFIABLE_STD", "ESTIMATOR_COLUMNS",
           "sensor_error_table", "correction_error_deg", "remove_true_errors",
           "COMPAT_VERSION"]

#: Version of the estimator's results (part of the cache keys of corrected data).
COMPAT_VERSION = 1
#: Input channels with an estimated additive bias, in parameter order.
INPUT_BIASES = ("p_rps", "q_rps", "r_rps", "ax_fps2", "ay_fps2", "az_fps2")
#: Observed channels, in residual order.
OBSERVED = ("vt_fps", "alpha_rad", "beta_rad", "phi_rad", "theta_rad", "psi_rad", "alt_ft")
_AIR_DATA = (0, 1, 2, 6)        # observed channels the time delay applies to
_STATES = ("u_fps", "v_fps", "w_fps", "phi_rad", "theta_rad", "psi_rad", "alt_ft")
_OUTPUT_PARAMS = ("alpha_rad", "alpha_scale", "beta_rad", "beta_scale")
_WIND = ("wind_north_fps", "wind_east_fps", "wind_down_fps")
#: Columns the estimator reads (plus the accelerometer position in the meta).
ESTIMATOR_COLUMNS = ("t_s",) + OBSERVED + INPUT_BIASES
#: Largest standard error at which a flight parameter counts as identified (units of
#: the parameter). For the vanes it bounds the correction ``bias + scale * angle`` over
#: the flight's angles: below a calibrated vane's bias (0.05 deg), so that an applied
#: correction does not add more error than it removes. A scale factor is held only when
#: it is meaningless (standard error beyond 25 %): holding a true 10 % at zero would
#: bias everything else.
IDENTIFIABLE_STD = {
    "p_rps": 0.05 * DEG2RAD, "q_rps": 0.05 * DEG2RAD, "r_rps": 0.05 * DEG2RAD,
    "ax_fps2": 0.1, "ay_fps2": 0.1, "az_fps2": 0.1,
    "alpha_rad": 0.03 * DEG2RAD, "alpha_scale": 0.25,
    "beta_rad": 0.03 * DEG2RAD, "beta_scale": 0.25,
    "wind_north_fps": 5.0, "wind_east_fps": 5.0, "wind_down_fps": 5.0, "delay_s": 0.02,
}
# Finite-difference steps of the integrated parameters (initial states, input biases).
_STEP_STATE = np.array([1e-3, 1e-3, 1e-3, 1e-6, 1e-6, 1e-6, 1e-2])
_STEP_BIAS = np.array([1e-6, 1e-6, 1e-6, 1e-4, 1e-4, 1e-4])
_STEP_WIND, _STEP_DELAY = 1e-2, 1e-4
# Floors of the noise variance per observed channel (ideal sensors leave only the
# integration error, which must not become an infinite weight).
_R_FLOOR = np.array([1e-6, 1e-12, 1e-12, 1e-12, 1e-12, 1e-12, 1e-4]) ** 2
# A converged fit worse than this (rms residual) means the kinematic model does not
# hold: wrong units, sign conventions, accelerometer position or unmodelled wind.
_FIT_LIMIT = np.array([5.0, 0.5 * DEG2RAD, 0.5 * DEG2RAD, 0.5 * DEG2RAD, 0.5 * DEG2RAD,
                       1.0 * DEG2RAD, 50.0])
_UNITS = {"vt_fps": "ft/s", "alpha_rad": "rad", "beta_rad": "rad", "phi_rad": "rad",
          "theta_rad": "rad", "psi_rad": "rad", "alt_ft": "ft"}
_MIN_DURATION_S = 2.0


@dataclass(frozen=True, eq=False)
class CompatResult:
    """Estimated sensor errors of one flight, and its corrected logs.

    Attributes
    ----------
    biases : dict
        Measured column (``alpha_rad``, ``beta_rad``, ``p_rps``, ``q_rps``, ``r_rps``,
        ``ax_fps2``, ``ay_fps2``, ``az_fps2``) -> additive bias, in the column's unit.
    scale_factors : dict
        ``alpha_rad`` and ``beta_rad`` -> scale ``k`` (measured = (1 + k) true + bias).
    std : dict
        Parameter -> standard error (Cramer-Rao bound plus the input noise's share):
        the bias names above, ``alpha_scale``, ``beta_scale``, and ``wind_*_fps`` /
        ``delay_s`` when estimated. ``inf`` for an unidentifiable parameter.
    std_white : dict
        The plain Cramer-Rao bounds (inverse information matrix, measurement noise only).
    logs : list of FlightLog
        The records corrected: vane, gyro and accelerometer columns unbiased and
        unscaled, air data advanced by the delay; same schema, ``meta['compat']`` holds
        the estimates.
    residuals : pandas.DataFrame
        One row per record and observed channel: ``record``, ``channel``, ``unit``,
        ``mean``, ``std``, ``rms``, ``max_abs`` of measured minus reconstructed, and
        ``theil_u``.
    initial_states : pandas.DataFrame
        One row per record: ``u_fps``, ``v_fps``, ``w_fps``, ``phi_rad``,
        ``theta_rad``, ``psi_rad``, ``alt_ft`` at the first sample.
    wind_fps : tuple or None
        (north, east, down) when estimated.
    delay_s : float or None
        The air-data delay when estimated.
    unidentifiable : tuple of str
        Parameters flagged (standard error above :data:`IDENTIFIABLE_STD`) and held at
        zero.
    noise_std : dict
        Observed channel -> estimated measurement noise (rms residual at the optimum).
    iterations : int
    correlation : pandas.DataFrame
        Correlation matrix of the estimated flight parameters.
    reconstructed : list of pandas.DataFrame
        Per record, the reconstructed observed channels (``t_s`` and :data:`OBSERVED`).
    """

    biases: dict
    scale_factors: dict
    std: dict
    std_white: dict
    logs: list
    residuals: pd.DataFrame
    initial_states: pd.DataFrame
    wind_fps: tuple | None
    delay_s: float | None
    unidentifiable: tuple
    noise_std: dict
    iterations: int
    correlation: pd.DataFrame
    reconstructed: list = field(repr=False, default_factory=list)

    def parameters(self):
        """A table of the flight parameters: ``parameter``, ``estimate``, ``std``,
        ``std_white``, ``identified``."""
        rows = []
        for name in _flight_names(self.wind_fps is not None, self.delay_s is not None):
            rows.append({"parameter": name, "estimate": _value(self, name),
                         "std": self.std[name], "std_white": self.std_white[name],
                         "identified": name not in self.unidentifiable})
        return pd.DataFrame(rows)


def _value(res, name):
    if name in res.biases:
        return res.biases[name]
    if name in ("alpha_scale", "beta_scale"):
        return res.scale_factors[name.replace("_scale", "_rad")]
    if name in _WIND:
        return res.wind_fps[_WIND.index(name)]
    return res.delay_s


def _flight_names(wind, delay):
    return list(INPUT_BIASES) + list(_OUTPUT_PARAMS) + (list(_WIND) if wind else []) \
        + (["delay_s"] if delay else [])


# ----------------------------------------------------------------------------- data

@dataclass
class _Record:
    """One record's arrays: measured observations (T, 7), inputs (T, 6) with the
    accelerometer moved to the c.g. done per trajectory, rate derivatives (T, 3)."""

    log: FlightLog
    t: np.ndarray
    dt: float
    y: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    omega_dot: np.ndarray
    r_acc: np.ndarray


def _record(log, min_params):
    col = checked_columns(log, required=ESTIMATOR_COLUMNS, required_meta=("accel_pos_ft",))
    t = col["t_s"]
    n = t.size
    dt = float((t[-1] - t[0]) / (n - 1))
    if t[-1] - t[0] < _MIN_DURATION_S or n < max(50, 5 * min_params):
        raise CompatError(
            f"log {log.name!r} is too short for the compatibility check: {t[-1] - t[0]:.3g} s "
            f"and {n} samples; at least {_MIN_DURATION_S:g} s and {max(50, 5 * min_params)} "
            "samples are needed.")
    r_acc = np.asarray(log.meta["accel_pos_ft"], float)
    if r_acc.shape != (3,) or not np.isfinite(r_acc).all():
        raise CompatError(f"log {log.name!r}: meta 'accel_pos_ft' must be 3 finite numbers "
                          f"(ft), got {plain(log.meta['accel_pos_ft'])}.")
    y = np.stack([col[c] for c in OBSERVED], axis=-1)
    if (y[:, 0] <= 0).any():
        raise CompatError(f"log {log.name!r}: vt_fps must be positive.")
    gyro = np.stack([col[c] for c in INPUT_BIASES[:3]], axis=-1)
    accel = np.stack([col[c] for c in INPUT_BIASES[3:]], axis=-1)
    omega_dot = differentiate(gyro, dt, method=DEFAULT_METHOD, axis=0).derivative
    return _Record(log, t, dt, y, gyro, accel, omega_dot, r_acc)


def correct_logs(logs, **options):
    """Correct every log by the compatibility check of its flight.

    Parameters
    ----------
    logs : sequence of FlightLog
        Grouped into flights by :func:`group_by_flight`.
    **options
        Passed to :func:`reconstruct_flights`.

    Returns
    -------
    corrected : list of FlightLog
        In the order of ``logs``.
    results : list of CompatResult
        One per flight, in the order of first appearance.
    """
    logs = list(logs)
    flights = group_by_flight(logs)
    results = reconstruct_flights(flights, **options)
    by_id = {}
    for flight, res in zip(flights, results):
        for log, fixed in zip(flight, res.logs):
            by_id[id(log)] = fixed
    return [by_id[id(log)] for log in logs], results


def group_by_flight(logs, key="flight"):
    """Records grouped into flights by ``meta[key]``; a record without it is a flight of
    its own (simulated records draw their sensor errors each). Order is kept."""
    groups, order = {}, []
    for i, log in enumerate(logs):
        k = log.meta.get(key)
        k = ("record", i) if k is None else ("flight", str(k))
        if k not in groups:
            groups[k] = []
            order.append(k)
        groups[k].append(log)
    return [groups[k] for k in order]


# --------------------------------------------------------------------- the model

def _inputs(rec, bias, gyro=None, accel=None, omega_dot=None):
    """Time-major inputs (T, 6, B) for trajectories with input biases ``bias`` (B, 6);
    ``gyro``, ``accel``, ``omega_dot`` (T, B, 3) replace the record's measurements."""
    gyro = rec.gyro[:, None, :] if gyro is None else gyro
    accel = rec.accel[:, None, :] if accel is None else accel
    omega_dot = rec.omega_dot[:, None, :] if omega_dot is None else omega_dot
    omega = gyro - bias[None, :, :3]                                      # (T, B, 3)
    a = accel - bias[None, :, 3:]
    w, wd, r = omega, omega_dot, rec.r_acc
    wxr = np.cross(w, r)
    a_cg = a - np.cross(wd, r) - np.cross(w, wxr)
    return np.concatenate([omega, a_cg], axis=-1).transpose(0, 2, 1).copy()  # (T, 6, B)


def _rhs(x, u, out):
    uu, vv, ww, phi, th = x[0], x[1], x[2], x[3], x[4]
    p, q, r = u[0], u[1], u[2]
    sph, cph, sth, cth = np.sin(phi), np.cos(phi), np.sin(th), np.cos(th)
    g = G_DYNAMICS_FPS2
    out[0] = r * vv - q * ww - g * sth + u[3]
    out[1] = p * ww - r * uu + g * cth * sph + u[4]
    out[2] = q * uu - p * vv + g * cth * cph + u[5]
    qr = q * sph + r * cph
    out[3] = p + sth / cth * qr
    out[4] = q * cph - r * sph
    out[5] = qr / cth
    out[6] = uu * sth - vv * sph * cth - ww * cph * cth
    return out


def _integrate(x0, u, dt):
    """RK4 on the sample grid; ``x0`` (7, B), ``u`` (T, 6, B) -> states (T, 7, B)."""
    n = u.shape[0]
    xs = np.empty((n,) + x0.shape)
    xs[0] = x = x0
    um = 0.5 * (u[1:] + u[:-1])
    k1, k2, k3, k4 = (np.empty_like(x0) for _ in range(4))
    h = dt
    for k in range(n - 1):
        _rhs(x, u[k], k1)
        _rhs(x + 0.5 * h * k1, um[k], k2)
        _rhs(x + 0.5 * h * k2, um[k], k3)
        _rhs(x + h * k3, u[k + 1], k4)
        x = x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        xs[k + 1] = x
    return xs


def _shift(v, delay, dt):
    """``v(t - delay)`` (T, B) by linear interpolation, the first value held."""
    s = np.clip(np.asarray(delay, float) / dt, 0.0, v.shape[0] - 1)
    i0 = np.floor(s).astype(int)
    f = s - i0
    idx = np.arange(v.shape[0])[:, None] - i0[None, :]
    a = np.take_along_axis(v, np.clip(idx, 0, None), axis=0)
    b = np.take_along_axis(v, np.clip(idx - 1, 0, None), axis=0)
    return (1.0 - f) * a + f * b


def _outputs(xs, out_p, dt):
    """Observed channels (T, 7, B) of trajectories ``xs`` (T, 7, B) with output
    parameters ``out_p`` (B, 8): alpha bias, alpha scale, beta bias, beta scale, wind
    north/east/down, delay."""
    u, v, w = xs[:, 0], xs[:, 1], xs[:, 2]
    phi, th, psi = xs[:, 3], xs[:, 4], xs[:, 5]
    wind = out_p[:, 4:7]
    if np.any(wind):
        sph, cph, sth, cth = np.sin(phi), np.cos(phi), np.sin(th), np.cos(th)
        sps, cps = np.sin(psi), np.cos(psi)
        wn, we, wd = wind[:, 0], wind[:, 1], wind[:, 2]
        u = u - (cth * cps * wn + cth * sps * we - sth * wd)
        v = v - ((sph * sth * cps - cph * sps) * wn + (sph * sth * sps + cph * cps) * we
                 + sph * cth * wd)
        w = w - ((cph * sth * cps + sph * sps) * wn + (cph * sth * sps - sph * cps) * we
                 + cph * cth * wd)
    vt = np.sqrt(u * u + v * v + w * w)
    alpha = np.arctan2(w, u)
    beta = np.arcsin(np.clip(v / vt, -1.0, 1.0))
    h = xs[:, 6]
    if np.any(out_p[:, 7]):
        vt, alpha, beta, h = (_shift(c, out_p[:, 7], dt) for c in (vt, alpha, beta, h))
    y = np.empty(xs.shape)
    y[:, 0] = vt
    y[:, 1] = (1.0 + out_p[:, 1]) * alpha + out_p[:, 0]
    y[:, 2] = (1.0 + out_p[:, 3]) * beta + out_p[:, 2]
    y[:, 3], y[:, 4], y[:, 5], y[:, 6] = phi, th, psi, h
    return y


def _residual(y_meas, y_model):
    """Measured minus modelled (T, 7, B); heading wrapped to [-pi, pi)."""
    e = y_meas[:, :, None] - y_model if y_meas.ndim == 2 else y_meas - y_model
    e[:, 5] = (e[:, 5] + np.pi) % (2 * np.pi) - np.pi
    return e


# ------------------------------------------------------------------- the problem

class _Problem:
    """All flights of one estimation: parameter layout, batched residuals and Jacobian.

    Flight ``f``'s parameter vector is ``[free flight parameters, 7 initial states per
    record]``; fixed parameters are held at zero.
    """

    def __init__(self, flights, wind, delay, fixed):
        self.names = _flight_names(wind, delay)
        self.flights = flights                              # list of list of _Record
        self.fixed = [set(f) for f in fixed]
        self.free = [[n for n in self.names if n not in fx] for fx in self.fixed]

    def size(self, f):
        return len(self.free[f]) + 7 * len(self.flights[f])

    def unpack(self, f, theta):
        """(full flight parameter dict incl. fixed zeros, initial states (R, 7))."""
        k = len(self.free[f])
        full = dict.fromkeys(self.names, 0.0)
        full.update(zip(self.free[f], theta[:k]))
        return full, theta[k:].reshape(-1, 7)

    def initial(self, f):
        x0 = []
        for rec in self.flights[f]:
            vt, a, b = rec.y[0, 0], rec.y[0, 1], rec.y[0, 2]
            x0.append([vt * np.cos(a) * np.cos(b), vt * np.sin(b), vt * np.sin(a) * np.cos(b),
                       rec.y[0, 3], rec.y[0, 4], rec.y[0, 5], rec.y[0, 6]])
        return np.concatenate([np.zeros(len(self.free[f])), np.ravel(x0)])

    def evaluate(self, thetas, jacobian):
        """Residuals (and Jacobians of the model outputs) of flights ``thetas`` (a dict
        flight -> parameter vector). Returns dict flight -> list per record of
        ``(e (T, 7), S (T, 7, p) or None)``."""
        jobs = []               # (flight, record index, record, full params, x0)
        for f, theta in thetas.items():
            full, x0s = self.unpack(f, theta)
            for j, rec in enumerate(self.flights[f]):
                jobs.append((f, j, rec, full, x0s[j]))
        out = {f: [None] * len(self.flights[f]) for f in thetas}
        by_len = {}
        for job in jobs:
            by_len.setdefault((job[2].y.shape[0], job[2].dt), []).append(job)
        for (n, dt), group in by_len.items():
            self._evaluate_group(group, n, dt, jacobian, out)
        return out

    def _evaluate_group(self, group, n, dt, jacobian, out):
        x0s, biases, outp, owners = [], [], [], []
        for gi, (f, j, rec, full, x0) in enumerate(group):
            b = np.array([full[k] for k in INPUT_BIASES])
            o = np.array([full.get(k, 0.0) for k in _OUTPUT_PARAMS + _WIND + ("delay_s",)])
            pert_b = [k for k in INPUT_BIASES if k not in self.fixed[f]] if jacobian else []
            n_traj = 1 + (7 + len(pert_b) if jacobian else 0)
            xb = np.repeat(x0[None], n_traj, 0)
            bb = np.repeat(b[None], n_traj, 0)
            if jacobian:
                xb[1:8] += np.diag(_STEP_STATE)
                for i, k in enumerate(pert_b):
                    bb[8 + i, INPUT_BIASES.index(k)] += _STEP_BIAS[INPUT_BIASES.index(k)]
            x0s.append(xb)
            biases.append(bb)
            outp.append(np.repeat(o[None], n_traj, 0))
            owners.append((gi, n_traj, pert_b))
        x0s, biases, outp = (np.concatenate(a) for a in (x0s, biases, outp))
        recs = [g[2] for g in group]
        counts = [o[1] for o in owners]
        # Inputs per trajectory: each record's rows repeated for its trajectories.
        u = np.concatenate([_inputs(rec, bb) for rec, bb in
                            zip(recs, np.split(biases, np.cumsum(counts)[:-1]))], axis=2)
        xs = _integrate(x0s.T.copy(), u, dt)
        y = _outputs(xs, outp, dt)
        start = 0
        for (gi, n_traj, pert_b), (f, j, rec, full, x0) in zip(owners, group):
            yr = y[:, :, start:start + n_traj]
            e = _residual(rec.y, yr[:, :, :1])[:, :, 0]
            if not jacobian:
                out[f][j] = (e, None)
                start += n_traj
                continue
            cols = {}
            for i in range(7):
                cols[("x", i)] = (yr[:, :, 1 + i] - yr[:, :, 0]) / _STEP_STATE[i]
            for i, k in enumerate(pert_b):
                cols[k] = (yr[:, :, 8 + i] - yr[:, :, 0]) / _STEP_BIAS[INPUT_BIASES.index(k)]
            xs0 = xs[:, :, start:start + 1]
            o0 = outp[start:start + 1]
            y0 = yr[:, :, :1]
            for name in self.free[f]:
                if name in INPUT_BIASES:
                    continue
                if name in _OUTPUT_PARAMS:
                    s = np.zeros(y0.shape[:2])
                    if name in ("alpha_rad", "beta_rad"):
                        s[:, 1 if name == "alpha_rad" else 2] = 1.0
                    else:
                        ch = 1 if name == "alpha_scale" else 2
                        bias = o0[0, 0 if ch == 1 else 2]
                        s[:, ch] = (y0[:, ch, 0] - bias) / (1.0 + o0[0, ch])
                    cols[name] = s
                    continue
                step = _STEP_WIND if name in _WIND else _STEP_DELAY
                op = o0.copy()
                op[0, 4 + _WIND.index(name) if name in _WIND else 7] += step
                cols[name] = (_outputs(xs0, op, dt) - y0)[:, :, 0] / step
            # The record's columns only: free flight parameters, then its 7 states
            # (``self.columns`` maps them into the flight's vector).
            k = len(self.free[f])
            s = np.empty((n, 7, k + 7))
            for c, name in enumerate(self.free[f]):
                s[:, :, c] = cols[name]
            for i in range(7):
                s[:, :, k + i] = cols[("x", i)]
            out[f][j] = (e, s)
            start += n_traj

    def columns(self, f, j):
        """Indices of record ``j``'s Jacobian columns in flight ``f``'s vector."""
        k = len(self.free[f])
        return np.r_[np.arange(k), k + 7 * j + np.arange(7)]

    def input_noise_response(self, f, theta, sigma, n_draws, rng):
        """Output deviations (T, 7, n_draws) per record caused by white noise of standard
        deviation ``sigma`` (6,) on the gyros and accelerometers, by simulation (first
        order in the noise, which is small)."""
        full, x0s = self.unpack(f, theta)
        b = np.array([full[k] for k in INPUT_BIASES])
        o = np.array([full.get(k, 0.0) for k in _OUTPUT_PARAMS + _WIND + ("delay_s",)])
        recs = self.flights[f]
        prepared = []
        for j, rec in enumerate(recs):
            n = rec.y.shape[0]
            u = _inputs(rec, b[None])                                         # (T, 6, 1)
            # The noise enters the rates, the specific forces and, through the rates'
            # derivative, the accelerometer's lever-arm transfer (with the 4 ft of the
            # default position, the largest share in ay and az).
            ng = rng.standard_normal((n, n_draws, 3)) * sigma[:3]
            na = rng.standard_normal((n, n_draws, 3)) * sigma[3:]
            wd = rec.omega_dot[:, None, :] + differentiate(ng, rec.dt, method=DEFAULT_METHOD,
                                                           axis=0).derivative
            un = _inputs(rec, np.repeat(b[None], n_draws, 0), rec.gyro[:, None, :] + ng,
                         rec.accel[:, None, :] + na, wd)
            prepared.append(np.concatenate([u, un], axis=2))
        # Records of one length and rate integrate together, at most ~4096 trajectories
        # at a time (memory).
        out = [None] * len(recs)
        groups = {}
        for j, rec in enumerate(recs):
            groups.setdefault((rec.y.shape[0], rec.dt), []).append(j)
        per = max(1, 4096 // (n_draws + 1))
        for (n, dt), idx in groups.items():
            for c in range(0, len(idx), per):
                chunk = idx[c:c + per]
                ub = np.concatenate([prepared[j] for j in chunk], axis=2)
                x0 = np.concatenate([np.repeat(x0s[j][:, None], n_draws + 1, 1)
                                     for j in chunk], axis=1)
                xs = _integrate(x0, ub, dt)
                y = _outputs(xs, np.repeat(o[None], xs.shape[2], 0), dt)
                for k, j in enumerate(chunk):
                    yj = y[:, :, k * (n_draws + 1):(k + 1) * (n_draws + 1)]
                    d = yj[:, :, 1:] - yj[:, :, :1]
                    d[:, 5] = (d[:, 5] + np.pi) % (2 * np.pi) - np.pi
                    out[j] = d
        return out


# ---------------------------------------------------------------------- the solver

def _weighted(problem, f, parts, rinv):
    """Cost, gradient and information matrix of flight ``f`` from its record parts."""
    p = problem.size(f)
    cost, g, m = 0.0, np.zeros(p), np.zeros((p, p))
    for j, (e, s) in enumerate(parts):
        cost += float(np.sum(e * e * rinv))
        if s is not None:
            idx = problem.columns(f, j)
            sw = s * rinv[None, :, None]
            g[idx] += np.einsum("tcp,tc->p", sw, e)
            m[np.ix_(idx, idx)] += np.einsum("tcp,tcq->pq", sw, s)
    return cost, g, m


def _noise_cov(parts):
    sq = sum(np.sum(e * e, axis=0) for e, _ in parts)
    n = sum(e.shape[0] for e, _ in parts)
    return np.maximum(sq / n, _R_FLOOR)


def _solve(m, g, mu):
    d = np.diag(m).copy()
    d = np.maximum(d, 1e-12 * max(d.max(), 1e-300))
    return np.linalg.solve(m + mu * np.diag(d), g)


def _fit(problem, max_iter, tol):
    """Relaxation + Levenberg-Marquardt, all flights at once. Returns per flight
    ``(theta, parts, rinv, iterations)``.

    Each iteration fixes the noise covariance at the residuals' mean squares, then
    finds a step that lowers the weighted cost (raising the damping until one does);
    a flight stops when the step lowers its cost by less than ``tol`` (relative), or
    when no step lowers it.
    """
    nf = len(problem.flights)
    theta = {f: problem.initial(f) for f in range(nf)}
    mu = dict.fromkeys(range(nf), 1e-3)
    active = set(range(nf))
    iters = dict.fromkeys(range(nf), 0)
    parts = problem.evaluate(theta, jacobian=True)
    rinv = {}
    for f in range(nf):
        _check_finite(problem, f, parts[f])
        rinv[f] = 1.0 / _noise_cov(parts[f])
    for _ in range(max_iter):
        if not active:
            break
        steps = {f: _weighted(problem, f, parts[f], rinv[f]) for f in active}
        pending, accepted = set(active), {}
        for _try in range(14):
            if not pending:
                break
            trial = {f: theta[f] + _solve(steps[f][2], steps[f][1], mu[f]) for f in pending}
            res = problem.evaluate(trial, jacobian=False)
            for f in list(pending):
                c_new = sum(float(np.sum(e * e * rinv[f])) for e, _ in res[f])
                if np.isfinite(c_new) and c_new <= steps[f][0]:
                    theta[f] = trial[f]
                    mu[f] = max(mu[f] / 10.0, 1e-10)
                    pending.discard(f)
                    accepted[f] = c_new
                else:
                    mu[f] *= 10.0
        active -= pending            # no step lowers the cost: at the optimum
        new = problem.evaluate({f: theta[f] for f in accepted}, jacobian=True)
        for f, c_new in accepted.items():
            iters[f] += 1
            parts[f] = new[f]
            _check_finite(problem, f, parts[f])
            rinv[f] = 1.0 / _noise_cov(parts[f])
            if steps[f][0] - c_new <= tol * steps[f][0]:
                active.discard(f)
    if active:
        names = ", ".join(_flight_label(problem, f) for f in sorted(active))
        raise CompatError(f"the compatibility estimate did not converge in {max_iter} "
                          f"iterations ({names}); the records may not be kinematically "
                          "consistent (units, sign conventions, accelerometer position).")
    return {f: (theta[f], parts[f], rinv[f], iters[f]) for f in range(nf)}


def _flight_label(problem, f):
    return "flight of " + ", ".join(repr(r.log.name) for r in problem.flights[f])


def _check_finite(problem, f, parts):
    for (e, s), rec in zip(parts, problem.flights[f]):
        if not np.isfinite(e).all() or (s is not None and not np.isfinite(s).all()):
            raise CompatError(f"the kinematic reconstruction of log {rec.log.name!r} diverged "
                              "(non-finite states): check the units of the rates and "
                              "accelerations and the accelerometer position.")


def _covariance(m):
    """``(M^-1, undetermined)``: the inverse information matrix on the directions the
    data determine (eigenvalues of the scaled matrix above 1e-11 of the largest), and
    a mask of the parameters with a share in the others (their variance is infinite)."""
    d = np.diag(m)
    p = d.size
    ok = d > 1e-300
    ci = np.zeros((p, p))
    undetermined = ~ok
    if ok.any():
        sc = 1.0 / np.sqrt(d[ok])
        w, v = np.linalg.eigh(m[np.ix_(ok, ok)] * np.outer(sc, sc))
        good = w > 1e-11 * w.max()
        idx = np.flatnonzero(ok)
        ci[np.ix_(idx, idx)] = ((v[:, good] / w[good]) @ v[:, good].T) * np.outer(sc, sc)
        if not good.all():
            undetermined[idx[np.abs(v[:, ~good]).max(axis=1) > 0.1]] = True
    return ci, undetermined


def _unidentified(problem, f, cov, std, fixed):
    """Free flight parameters the data do not determine.

    A vane is judged by its correction ``bias + scale * angle`` over the flight's range
    of the measured angle, whose standard error must stay within
    :data:`IDENTIFIABLE_STD` of the bias: bias and scale are strongly correlated when
    the angle varies little, yet the correction they make is then still determined.
    When it is not, the scale is held first (the bias alone is then usually
    determined), the bias next. Every other parameter, the scale factors included, is
    judged by its own standard error.
    """
    free = problem.free[f]
    k = len(free)
    pos = {n: i for i, n in enumerate(free)}
    bad = {n for n, sd in zip(free, std[:k])
           if not sd <= IDENTIFIABLE_STD[n] and n not in ("alpha_rad", "beta_rad")}
    for vane, ch in (("alpha", 1), ("beta", 2)):
        b_name, k_name = f"{vane}_rad", f"{vane}_scale"
        if b_name not in pos:
            continue
        ib = pos[b_name]
        if not np.isfinite(std[ib]):
            var = np.array([np.inf])
        elif k_name in pos and k_name not in bad:
            ik = pos[k_name]
            angles = np.concatenate([r.y[:, ch] for r in problem.flights[f]])
            a = np.array([angles.min(), angles.max()])
            var = cov[ib, ib] + a * a * cov[ik, ik] + 2 * a * cov[ib, ik]
        else:
            var = np.array([cov[ib, ib]])
        if not np.sqrt(max(var.max(), 0.0)) <= IDENTIFIABLE_STD[b_name]:
            bad.add(k_name if k_name in pos and k_name not in fixed else b_name)
    return bad


def _std(cov, undetermined):
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    sd[undetermined] = np.inf
    return sd


def _input_noise_std(rec):
    """White-noise level (6,) of the gyros and accelerometers, from the second
    differences of the measured signals (``var = 6 sigma^2`` for white noise; the
    signals' own curvature is negligible at flight-test sample rates); a robust
    (median) estimate."""
    x = np.concatenate([rec.gyro, rec.accel], axis=1)
    d2 = x[2:] - 2.0 * x[1:-1] + x[:-2]
    return np.median(np.abs(d2), axis=0) / 0.6745 / np.sqrt(6.0)


def _input_noise_cov(problem, f, theta, parts, rinv, m_inv, n_draws, rng):
    """Covariance of the estimates caused by the noise of the inputs (gyros and
    accelerometers drive the integration, so their noise is process noise that an
    output-error fit partly absorbs into the biases): ``M^-1 S^T W d`` per simulated
    noise draw ``d``, the sample covariance over the draws."""
    if n_draws < 2:
        return np.zeros_like(m_inv)
    sigma = np.sqrt(np.mean([_input_noise_std(r) ** 2 for r in problem.flights[f]], axis=0))
    resp = problem.input_noise_response(f, theta, sigma, n_draws, rng)
    p = problem.size(f)
    g = np.zeros((p, n_draws))
    for j, ((e, s), d) in enumerate(zip(parts, resp)):
        idx = problem.columns(f, j)
        g[idx] += np.einsum("tcp,tcd->pd", s * rinv[None, :, None], d)
    dtheta = m_inv @ g
    return dtheta @ dtheta.T / n_draws


# --------------------------------------------------------------------------- API

def reconstruct(log_or_logs, *, wind=False, delay=False, fixed=(), max_iter=50, tol=1e-7,
                n_draws=64, seed=0):
    """Estimate the sensor errors of one flight and correct its logs.

    Parameters
    ----------
    log_or_logs : FlightLog or sequence of FlightLog
        One record, or several records of the same flight (one instrumentation
        system: they share the sensor errors, each has its own initial state). Any
        sample rate; the accelerometer position is read from each log's meta.
    wind : bool
        Estimate a constant wind (north, east, down). Off by default: the project's
        simulator flies in still air, and a wind needs heading changes to be told apart
        from the vane biases.
    delay : bool
        Estimate one time delay of the air-data channels (airspeed, alpha, beta,
        altitude) relative to the inertial ones.
    fixed : iterable of str
        Flight parameters held at zero (e.g. ``("alpha_scale", "beta_scale")``).
    max_iter : int
        Gauss-Newton iterations at most.
    tol : float
        Relative change of the cost at which the iterations stop.
    n_draws : int
        Simulated draws of the gyro and accelerometer noise (its level estimated from
        the measured signals) that give its share of the standard errors; 0 leaves it
        out (the Cramer-Rao bounds of output error then underestimate the gyro and
        accelerometer bias errors several times over).
    seed : int
        Seed of those draws (with the flight's first record name).

    Returns
    -------
    CompatResult

    Raises
    ------
    CompatError
        A record too short, a reconstruction that diverges or does not converge, or a
        fit whose residuals show the kinematic model does not hold.
    FlightLogError
        A missing column or metadata entry, NaN, a bad time base.
    """
    logs = [log_or_logs] if isinstance(log_or_logs, FlightLog) else list(log_or_logs)
    return reconstruct_flights([logs], wind=wind, delay=delay, fixed=fixed,
                               max_iter=max_iter, tol=tol, n_draws=n_draws, seed=seed)[0]


def reconstruct_flights(flights, *, wind=False, delay=False, fixed=(), max_iter=50, tol=1e-7,
                        n_draws=64, seed=0):
    """:func:`reconstruct` for several flights at once, as one batch.

    Parameters
    ----------
    flights : sequence of sequence of FlightLog
        Each inner sequence is one flight (records sharing their sensor errors); see
        :func:`group_by_flight`. The flights are independent estimates, computed
        together (one vectorised integration per iteration).
    wind, delay, fixed, max_iter, tol, n_draws, seed
        As :func:`reconstruct`, for every flight.

    Returns
    -------
    list of CompatResult
        One per flight, equal (to the solver's tolerance) to :func:`reconstruct` of
        that flight alone.
    """
    flights = [[f] if isinstance(f, FlightLog) else list(f) for f in flights]
    if not flights or any(not f for f in flights):
        raise CompatError("reconstruct needs at least one flight with at least one log.")
    names = _flight_names(wind, delay)
    fixed = set(fixed)
    unknown = fixed - set(names)
    if unknown:
        raise CompatError(f"unknown parameter(s) {sorted(unknown)} to fix; valid: {names}.")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise CompatError(f"max_iter must be a positive integer, got {max_iter!r}.")
    if isinstance(n_draws, bool) or not isinstance(n_draws, int) or n_draws < 0:
        raise CompatError(f"n_draws must be a non-negative integer, got {n_draws!r}.")
    if not (np.isfinite(tol) and tol > 0):
        raise CompatError(f"tol must be a positive number, got {tol!r}.")
    for f in flights:
        for log in f:
            if not isinstance(log, FlightLog):
                raise CompatError(f"expected FlightLog objects, got {type(log).__name__}.")
    recs = [[_record(log, len(names) + 7 * len(f)) for log in f] for f in flights]
    fixed_f = [set(fixed) for _ in flights]
    flagged = [set() for _ in flights]
    done = [None] * len(flights)
    todo = list(range(len(flights)))
    for _round in range(4):
        if not todo:
            break
        problem = _Problem([recs[i] for i in todo], wind, delay, [fixed_f[i] for i in todo])
        fits = _fit(problem, max_iter, tol)
        again = []
        for f, i in enumerate(todo):
            theta, parts, rinv, it = fits[f]
            m_inv, undetermined = _covariance(_weighted(problem, f, parts, rinv)[2])
            # The generator depends on the seed and the flight only, so that a flight
            # estimated alone or in a batch draws the same noise.
            rng = np.random.default_rng([int(seed), zlib.crc32(flights[i][0].name.encode())])
            cov = m_inv + _input_noise_cov(problem, f, theta, parts, rinv, m_inv, n_draws, rng)
            bad = _unidentified(problem, f, cov, _std(cov, undetermined), fixed_f[i])
            done[i] = (problem, f, fits[f], (m_inv, cov, undetermined))
            if bad and _round < 3:
                flagged[i] |= bad
                fixed_f[i] |= bad
                again.append(i)
        todo = again
    return [_result(*done[i], flagged[i], wind, delay) for i in range(len(flights))]


def _result(problem, f, fit, stats, flagged, wind, delay):
    theta, parts, rinv, iters = fit
    m_inv, cov, undetermined = stats
    std_w, std_c = _std(m_inv, undetermined), _std(cov, undetermined)
    full, x0s = problem.unpack(f, theta)
    free = problem.free[f]
    k = len(free)
    std = dict.fromkeys(problem.names, 0.0)
    std_white = dict.fromkeys(problem.names, 0.0)
    for n in flagged:
        std[n] = std_white[n] = np.inf
    for i, n in enumerate(free):
        std[n], std_white[n] = float(std_c[i]), float(std_w[i])
    recs = problem.flights[f]
    noise = {c: float(v) for c, v in zip(OBSERVED, np.sqrt(1.0 / rinv))}
    for c, v in noise.items():
        i = OBSERVED.index(c)
        if v > _FIT_LIMIT[i]:
            names = ", ".join(repr(r.log.name) for r in recs)
            raise CompatError(
                f"the kinematic model does not fit {c} of log(s) {names}: rms residual "
                f"{v:.4g} {_UNITS[c]} (at most {_FIT_LIMIT[i]:.4g} expected). Check the units "
                "and sign conventions (docs/flight-log.md), the accelerometer position, and "
                "whether the air moved (wind=True).")
    rows, recon = [], []
    for j, ((e, _), rec) in enumerate(zip(parts, recs)):
        ymod = rec.y.copy()
        ymod -= e
        recon.append(pd.DataFrame(np.column_stack([rec.t, ymod]), columns=("t_s",) + OBSERVED))
        for c, name in enumerate(OBSERVED):
            ec, ym = e[:, c], rec.y[:, c]
            rms = float(np.sqrt(np.mean(ec * ec)))
            den = np.sqrt(np.mean(ym * ym)) + np.sqrt(np.mean(ymod[:, c] ** 2))
            rows.append({"record": rec.log.name, "channel": name, "unit": _UNITS[name],
                         "mean": float(ec.mean()), "std": float(ec.std()), "rms": rms,
                         "max_abs": float(np.abs(ec).max()),
                         "theil_u": float(rms / den) if den > 0 else 0.0})
    biases = {k_: float(full[k_]) for k_ in ("alpha_rad", "beta_rad") + INPUT_BIASES}
    scales = {"alpha_rad": float(full["alpha_scale"]), "beta_rad": float(full["beta_scale"])}
    wind_v = tuple(float(full[n]) for n in _WIND) if wind else None
    delay_v = float(full["delay_s"]) if delay else None
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov[:k, :k] / np.outer(std_c[:k], std_c[:k])
    estimates = {"biases": biases, "scale_factors": scales, "std": std,
                 "wind_fps": wind_v, "delay_s": delay_v,
                 "unidentifiable": sorted(flagged)}
    logs = [_corrected(rec.log, biases, scales, delay_v, estimates) for rec in recs]
    states = pd.DataFrame(x0s, columns=_STATES)
    states.insert(0, "record", [r.log.name for r in recs])
    return CompatResult(biases=biases, scale_factors=scales, std=std, std_white=std_white,
                        logs=logs, residuals=pd.DataFrame(rows), initial_states=states,
                        wind_fps=wind_v, delay_s=delay_v, unidentifiable=tuple(sorted(flagged)),
                        noise_std=noise, iterations=iters,
                        correlation=pd.DataFrame(corr, index=free, columns=free),
                        reconstructed=recon)


def _corrected(log, biases, scales, delay, estimates):
    df = log.data.copy()
    for c in INPUT_BIASES:
        df[c] = df[c].to_numpy() - biases[c]
    for c in ("alpha_rad", "beta_rad"):
        df[c] = (df[c].to_numpy() - biases[c]) / (1.0 + scales[c])
    if delay:
        t = df["t_s"].to_numpy()
        for c in ("alpha_rad", "beta_rad", "vt_fps", "mach", "alt_ft", "qbar_psf"):
            df[c] = np.interp(t + delay, t, df[c].to_numpy())
    meta = dict(log.meta)
    meta["compat"] = _jsonable(estimates)
    return FlightLog(df, meta)


def _jsonable(d):
    if isinstance(d, dict):
        return {k: _jsonable(v) for k, v in d.items()}
    if isinstance(d, (list, tuple)):
        return [_jsonable(v) for v in d]
    if isinstance(d, float) and not np.isfinite(d):
        return None
    return d


# ------------------------------------------------------------------ scoring helpers

def sensor_error_table(result, log=None):
    """Estimated against true sensor errors, for a simulated flight.

    The true errors come from ``log.meta['sensor_errors']`` (default: the first record
    of the result; every record of the flight must share them). When a vane's scale
    factor is unidentifiable (held at zero), its bias estimate stands for
    ``bias + scale * mean(alpha)``: that is then the true value it is compared with
    (the mean of the true angle over the flight's samples, ``true_alpha_rad``).

    Returns
    -------
    pandas.DataFrame
        ``parameter``, ``unit``, ``true``, ``estimate``, ``std``, ``error``,
        ``error_in_std`` (``|error| / std``) and ``identified``; empty when the log has no
        recorded errors.
    """
    log = result.logs[0] if log is None else log
    drawn = log.meta.get("sensor_errors")
    if not drawn:
        return pd.DataFrame(columns=["parameter", "unit", "true", "estimate", "std", "error",
                                     "error_in_std", "identified"])
    rows = []
    for name in ("alpha_rad", "beta_rad") + INPUT_BIASES + ("alpha_scale", "beta_scale"):
        if name.endswith("_scale"):
            true = drawn.get("scale", {}).get(name.replace("_scale", "_rad"), 0.0)
            est = result.scale_factors[name.replace("_scale", "_rad")]
            unit = "-"
        else:
            true = drawn.get("bias", {}).get(name, 0.0)
            est = result.biases[name]
            unit = name.rsplit("_", 1)[1]
            scale_name = name.replace("_rad", "_scale")
            if name in ("alpha_rad", "beta_rad") and scale_name in result.unidentifiable:
                k = drawn.get("scale", {}).get(name, 0.0)
                angle = np.concatenate([lg.data[TRUTH_PREFIX + name].to_numpy()
                                        for lg in result.logs
                                        if TRUTH_PREFIX + name in lg.data])
                true = true + k * float(angle.mean()) if angle.size else true
        sd = result.std[name]
        err = est - true
        rows.append({"parameter": name, "unit": unit, "true": true, "estimate": est,
                     "std": sd, "error": err,
                     "error_in_std": abs(err) / sd if np.isfinite(sd) and sd > 0 else np.nan,
                     "identified": name not in result.unidentifiable})
    return pd.DataFrame(rows)


def remove_true_errors(log):
    """A simulated log corrected with its drawn sensor errors
    (``meta['sensor_errors']``: biases and scale factors; no delay): the reference
    against which a correction's systematic error is measured, the noise left in."""
    drawn = log.meta.get("sensor_errors")
    if drawn is None:
        raise CompatError(f"log {log.name!r} carries no meta 'sensor_errors' (only "
                          "simulated logs know their sensor errors).")
    biases = {c: float(drawn.get("bias", {}).get(c, 0.0))
              for c in ("alpha_rad", "beta_rad") + INPUT_BIASES}
    scales = {c: float(drawn.get("scale", {}).get(c, 0.0)) for c in ("alpha_rad", "beta_rad")}
    return _corrected(log, biases, scales, None, {"true_errors": True})


def correction_error_deg(result, log, corrected):
    """Systematic error left in the corrected vanes, deg: the largest over the record of
    ``|alpha_c - alpha_c,ideal|``, where ``alpha_c,ideal`` removes the true bias and
    scale from the same measurement (so the noise cancels). Returns ``{"alpha_rad":
    ..., "beta_rad": ...}``; needs ``meta['sensor_errors']`` and the measured log."""
    drawn = log.meta.get("sensor_errors") or {}
    out = {}
    for c in ("alpha_rad", "beta_rad"):
        m = log.data[c].to_numpy()
        b = drawn.get("bias", {}).get(c, 0.0)
        k = drawn.get("scale", {}).get(c, 0.0)
        ideal = (m - b) / (1.0 + k)
        out[c] = float(np.abs(corrected.data[c].to_numpy() - ideal).max() * RAD2DEG)
    return out
