"""The sysid package's own exceptions."""

import numpy as np

from f16_model.errors import F16Error

__all__ = ["plain", "SysidError", "PreprocessingError", "FlightLogError", "CampaignError",
           "CompareError", "CompatError"]


class SysidError(F16Error):
    """Base class of every error raised by :mod:`sysid`."""


class FlightLogError(SysidError, ValueError):
    """A flight log breaks the schema (missing column, NaN, units, time base...)."""


class PreprocessingError(SysidError, ValueError):
    """Preprocessing cannot proceed with the given data or settings."""


class CampaignError(SysidError, ValueError):
    """A campaign definition is invalid or cannot be flown."""


class CompareError(SysidError, ValueError):
    """A comparison or report cannot run as configured (unknown preset, bad option)."""


class CompatError(SysidError, ValueError):
    """The data compatibility check cannot estimate the sensor errors of a flight."""


def plain(value):
    """A value for an error message: numbers as plain numbers (``0.5``, not
    ``np.float64(0.5)``), sequences element by element, anything else as ``repr``."""
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(plain(v) for v in value) + "]"
    return repr(value)
