"""Correcting a log by estimated (or known) sensor errors.

The inverse of the sensor model of :mod:`sysid.flighttest.sensors`: the rate gyros and
accelerometers unbiased, the vanes unbiased and unscaled, the air data advanced by the
delay; the estimates recorded in ``meta['compat']`` (JSON-safe: ``inf`` as ``None``).
"""

import numpy as np

from ..flighttest.flightlog import FlightLog
from .parameters import INPUT_BIASES

__all__ = ["corrected_log"]


def corrected_log(log, biases, scales, delay, estimates):
    """A copy of ``log`` with its sensor errors removed.

    Parameters
    ----------
    log : FlightLog
    biases : dict
        Column -> additive bias, in the column's unit (``alpha_rad``, ``beta_rad`` and
        :data:`sysid.reconstruction.parameters.INPUT_BIASES`).
    scales : dict
        ``alpha_rad``, ``beta_rad`` -> scale factor ``k`` (measured = (1 + k) true + bias).
    delay : float or None
        Air-data delay (s); ``None`` or 0: none.
    estimates : dict
        Stored as ``meta['compat']``.

    Returns
    -------
    FlightLog
        Same schema.
    """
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
