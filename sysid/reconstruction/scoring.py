"""Scoring the compatibility estimates of a simulated flight against the sensor errors
the simulator drew (``meta['sensor_errors']``)."""

import numpy as np
import pandas as pd

from f16_model.units import RAD2DEG

from ..errors import CompatError
from ..flighttest.flightlog import TRUTH_PREFIX
from .correction import corrected_log
from .parameters import INPUT_BIASES

__all__ = ["sensor_error_table", "remove_true_errors", "correction_error_deg"]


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
    return corrected_log(log, biases, scales, None, {"true_errors": True})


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
