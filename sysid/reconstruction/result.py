"""The result of the compatibility check of one flight: :class:`CompatResult`, and its
assembly from a converged fit (residual statistics, the fit check, corrected logs)."""

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from f16_model.units import DEG2RAD

from ..errors import CompatError
from .correction import corrected_log
from .parameters import INPUT_BIASES, OBSERVED, STATES, WIND, flight_names
from .uncertainty import standard_errors

__all__ = ["CompatResult", "build_result"]

# A converged fit worse than this (rms residual) means the kinematic model does not
# hold: wrong units, sign conventions, accelerometer position or unmodelled wind.
_FIT_LIMIT = np.array([5.0, 0.5 * DEG2RAD, 0.5 * DEG2RAD, 0.5 * DEG2RAD, 0.5 * DEG2RAD,
                       1.0 * DEG2RAD, 50.0])
_UNITS = {"vt_fps": "ft/s", "alpha_rad": "rad", "beta_rad": "rad", "phi_rad": "rad",
          "theta_rad": "rad", "psi_rad": "rad", "alt_ft": "ft"}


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
    earth : pandas.DataFrame
        One row per record, the Earth it was reconstructed over: ``record``, ``g_fps2``,
        ``gravity_source`` (``log``, ``latitude`` or ``flat``:
        :func:`~sysid.reconstruction.records.local_gravity`) and ``rotating_latitude_deg``
        (NaN: flat and at rest).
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
    earth: pd.DataFrame = field(repr=False, default_factory=pd.DataFrame)

    def parameters(self):
        """A table of the flight parameters: ``parameter``, ``estimate``, ``std``,
        ``std_white``, ``identified``."""
        rows = []
        for name in flight_names(self.wind_fps is not None, self.delay_s is not None):
            rows.append({"parameter": name, "estimate": _value(self, name),
                         "std": self.std[name], "std_white": self.std_white[name],
                         "identified": name not in self.unidentifiable})
        return pd.DataFrame(rows)


def _value(res, name):
    if name in res.biases:
        return res.biases[name]
    if name in ("alpha_scale", "beta_scale"):
        return res.scale_factors[name.replace("_scale", "_rad")]
    if name in WIND:
        return res.wind_fps[WIND.index(name)]
    return res.delay_s


def build_result(problem, f, fit, stats, flagged, wind, delay):
    """The :class:`CompatResult` of flight ``f`` of ``problem`` from its converged ``fit``
    (``theta, parts, rinv, iterations``) and ``stats`` (``M^-1``, the covariance, the
    undetermined mask); ``flagged`` holds the parameters held at zero.

    Raises
    ------
    CompatError
        A residual beyond its fit limit: the kinematic model does not hold.
    """
    theta, parts, rinv, iters = fit
    m_inv, cov, undetermined = stats
    std_w, std_c = standard_errors(m_inv, undetermined), standard_errors(cov, undetermined)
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
    wind_v = tuple(float(full[n]) for n in WIND) if wind else None
    delay_v = float(full["delay_s"]) if delay else None
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov[:k, :k] / np.outer(std_c[:k], std_c[:k])
    estimates = {"biases": biases, "scale_factors": scales, "std": std,
                 "wind_fps": wind_v, "delay_s": delay_v,
                 "unidentifiable": sorted(flagged)}
    logs = [corrected_log(rec.log, biases, scales, delay_v, estimates) for rec in recs]
    states = pd.DataFrame(x0s, columns=STATES)
    states.insert(0, "record", [r.log.name for r in recs])
    return CompatResult(biases=biases, scale_factors=scales, std=std, std_white=std_white,
                        logs=logs, residuals=pd.DataFrame(rows), initial_states=states,
                        wind_fps=wind_v, delay_s=delay_v, unidentifiable=tuple(sorted(flagged)),
                        noise_std=noise, iterations=iters,
                        correlation=pd.DataFrame(corr, index=free, columns=free),
                        reconstructed=recon,
                        earth=pd.DataFrame({
                            "record": [r.log.name for r in recs],
                            "g_fps2": [r.g_fps2 for r in recs],
                            "gravity_source": [r.gravity_source for r in recs],
                            "rotating_latitude_deg": [np.nan if r.rotating_latitude_deg is None
                                                      else r.rotating_latitude_deg
                                                      for r in recs]}))
