"""One record (the log of one manoeuvre) as the estimator's arrays, checked.

The measured observations (:data:`sysid.reconstruction.parameters.OBSERVED`), rates
and specific forces, and the rates' derivative (:func:`sysid.differentiate.differentiate`,
the default method), which moves the accelerometer's reading to the c.g.
"""

from dataclasses import dataclass

import numpy as np

from ..differentiate import DEFAULT_METHOD, differentiate
from ..errors import CompatError, plain
from ..flighttest.flightlog import FlightLog, checked_columns
from .parameters import ESTIMATOR_COLUMNS, INPUT_BIASES, OBSERVED

__all__ = ["Record", "read_record"]

# The shortest record accepted (s); it also needs 5 samples per parameter, 50 at least.
_MIN_DURATION_S = 2.0


@dataclass
class Record:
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


def read_record(log, min_params):
    """The :class:`Record` of ``log``; ``min_params`` (int), the number of parameters it
    shares in, sets the fewest samples accepted.

    Raises
    ------
    CompatError
        Too short, a bad accelerometer position, or a non-positive airspeed.
    FlightLogError
        A missing column or metadata entry, NaN, a bad time base.
    """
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
    return Record(log, t, dt, y, gyro, accel, omega_dot, r_acc)
