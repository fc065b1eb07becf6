"""The sysid package's own exceptions."""

from f16_model.errors import F16Error

__all__ = ["SysidError", "PreprocessingError", "FlightLogError", "CampaignError",
           "CompareError"]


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
