"""One record (the log of one manoeuvre) as the estimator's arrays, checked.

The measured observations (:data:`sysid.reconstruction.parameters.OBSERVED`), rates
and specific forces, and the rates' derivative (:func:`sysid.differentiate.differentiate`,
the default method), which moves the accelerometer's reading to the c.g.

The Earth it was flown over comes from the log's metadata (:func:`local_gravity`):
``gravity_fps2``, the local gravity; else ``latitude_deg``, with the WGS-84 normal
gravity at the record's mean altitude (:func:`sysid.earth.normal_gravity_fps2`); else
the F-16 plant's flat Earth, ``G_DYNAMICS_FPS2``. With ``latitude_deg`` the Earth also
turns under the record (``earth_rotation``), unless told otherwise.
"""

from dataclasses import dataclass

import numpy as np

from f16_model.units import G_DYNAMICS_FPS2

from ..differentiate import DEFAULT_METHOD, differentiate
from ..earth import normal_gravity_fps2
from ..errors import CompatError, plain
from ..flighttest.flightlog import FlightLog, checked_columns
from .parameters import ESTIMATOR_COLUMNS, INPUT_BIASES, OBSERVED

__all__ = ["Record", "read_record", "local_gravity", "latitude_of", "GRAVITY_RANGE_FPS2"]

# The shortest record accepted (s); it also needs 5 samples per parameter, 50 at least.
_MIN_DURATION_S = 2.0
#: Gravity a log may state (ft/s^2): the Earth's, from the poles at sea level to 100 km
#: up; a value in m/s^2 (9.8) falls outside.
GRAVITY_RANGE_FPS2 = (31.0, 32.3)


def local_gravity(log, alt_ft=None):
    """``(g_fps2, source)``: the gravity of ``log``'s Earth and where it came from.

    ``meta['gravity_fps2']`` (the log's local gravity), else the WGS-84 normal gravity at
    ``meta['latitude_deg']`` and the record's mean ``alt_ft`` (``alt_ft`` given, or the
    log's column), else the F-16 plant's flat-Earth ``G_DYNAMICS_FPS2``. ``source`` is
    ``'log'``, ``'latitude'`` or ``'flat'``.

    Raises
    ------
    CompatError
        A gravity outside :data:`GRAVITY_RANGE_FPS2` (e.g. in m/s^2), or a latitude that is
        not a number in [-90, 90].
    """
    meta = log.meta
    if meta.get("gravity_fps2") is not None:
        g = _number(log, "gravity_fps2")
        lo, hi = GRAVITY_RANGE_FPS2
        if not lo <= g <= hi:
            raise CompatError(f"log {log.name!r}: meta 'gravity_fps2' is {g:g}; the Earth's "
                              f"gravity is {lo:g} to {hi:g} ft/s^2 (a value in m/s^2 "
                              "must be converted).")
        return g, "log"
    lat = latitude_of(log)
    if lat is None:
        return G_DYNAMICS_FPS2, "flat"
    alt = np.asarray(log.data["alt_ft"] if alt_ft is None else alt_ft, float)
    return float(normal_gravity_fps2(lat, float(np.mean(alt)))), "latitude"


def latitude_of(log):
    """``meta['latitude_deg']`` of ``log`` (geodetic, deg), or None; checked."""
    if log.meta.get("latitude_deg") is None:
        return None
    lat = _number(log, "latitude_deg")
    if not -90.0 <= lat <= 90.0:
        raise CompatError(f"log {log.name!r}: meta 'latitude_deg' is {lat:g}; a latitude "
                          "is in [-90, 90] deg.")
    return lat


def _number(log, key):
    v = log.meta[key]
    try:
        v = float(v)
    except (TypeError, ValueError):
        v = np.nan
    if not np.isfinite(v) or isinstance(log.meta[key], bool):
        raise CompatError(f"log {log.name!r}: meta {key!r} must be a finite number, got "
                          f"{plain(log.meta[key])}.")
    return v


@dataclass
class Record:
    """One record's arrays: measured observations (T, 7), inputs (T, 6) with the
    accelerometer moved to the c.g. done per trajectory, rate derivatives (T, 3); its
    gravity (ft/s^2) and its source (:func:`local_gravity`), and the latitude (deg) of a
    rotating Earth under it, or None (flat, at rest)."""

    log: FlightLog
    t: np.ndarray
    dt: float
    y: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    omega_dot: np.ndarray
    r_acc: np.ndarray
    g_fps2: float = G_DYNAMICS_FPS2
    gravity_source: str = "flat"
    rotating_latitude_deg: float = None


def read_record(log, min_params, earth_rotation=None):
    """The :class:`Record` of ``log``; ``min_params`` (int), the number of parameters it
    shares in, sets the fewest samples accepted. ``earth_rotation``: model the Earth's
    rotation (True: the log must give ``latitude_deg``), not (False), or when the log
    gives its latitude (None).

    Raises
    ------
    CompatError
        Too short, a bad accelerometer position, a non-positive airspeed, a bad gravity
        or latitude, or ``earth_rotation`` without a latitude.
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
    g, source = local_gravity(log, col["alt_ft"])
    lat = latitude_of(log)
    if earth_rotation and lat is None:
        raise CompatError(f"log {log.name!r}: the Earth's rotation needs meta "
                          "'latitude_deg' (geodetic, deg); the log has none.")
    rotating = lat if (earth_rotation or earth_rotation is None) else None
    return Record(log, t, dt, y, gyro, accel, omega_dot, r_acc, g, source, rotating)
