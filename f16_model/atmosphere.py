"""The reference model's standard atmosphere (README section 5)."""

from dataclasses import dataclass

import numpy as np

__all__ = ["Atmosphere", "atmosphere", "atmos", "speed_of_sound_fps", "TROPOPAUSE_FT"]

#: Altitude above which the temperature is frozen at 390 deg R (density is not).
TROPOPAUSE_FT = 35000.0


@dataclass(frozen=True, eq=False)
class Atmosphere:
    """Air data for given altitude and airspeed (arrays broadcast together).

    Attributes
    ----------
    mach : ndarray
    qbar_psf : ndarray
        Dynamic pressure (lbf/ft^2).
    ps_psf : ndarray
        Static pressure (lbf/ft^2).
    rho_slugft3 : ndarray
        Density (slug/ft^3).
    temp_degr : ndarray
        Temperature (deg Rankine).
    """

    mach: np.ndarray
    qbar_psf: np.ndarray
    ps_psf: np.ndarray
    rho_slugft3: np.ndarray
    temp_degr: np.ndarray


def atmos(alt_ft, vt_fps):
    """The reference model's ``atmos``: air data as a plain tuple, for the kernels.

    :func:`atmosphere` without the conversion of the inputs and the container (the
    plant, trim and simulation call it on flat arrays every step).

    Parameters
    ----------
    alt_ft, vt_fps : ndarray or float
        Altitude (ft) and true airspeed (ft/s), broadcast together.

    Returns
    -------
    mach, qbar_psf, ps_psf, rho_slugft3, temp_degr : ndarray
    """
    tfac = 1.0 - 0.703e-5 * alt_ft
    temp = np.where(alt_ft >= TROPOPAUSE_FT, 390.0, 519.0 * tfac)
    rho = 2.377e-3 * tfac ** 4.14
    mach = vt_fps / np.sqrt(1.4 * 1716.3 * temp)
    qbar = 0.5 * rho * vt_fps * vt_fps
    ps = 1715.0 * rho * temp
    ps = np.where(ps == 0.0, 1715.0, ps)
    return mach, qbar, ps, rho, temp


def atmosphere(alt_ft, vt_fps):
    """Mach, dynamic and static pressure, density and temperature.

    Parameters
    ----------
    alt_ft : array_like
        Altitude (ft). The law is undefined (NaN) above about 142,000 ft.
    vt_fps : array_like
        True airspeed (ft/s).

    Returns
    -------
    Atmosphere
    """
    alt_ft = np.asarray(alt_ft, dtype=float)
    vt_fps = np.asarray(vt_fps, dtype=float)
    return Atmosphere(*atmos(alt_ft, vt_fps))


def speed_of_sound_fps(alt_ft):
    """Speed of sound (ft/s) of the reference atmosphere."""
    alt_ft = np.asarray(alt_ft, dtype=float)
    temp = np.where(alt_ft >= TROPOPAUSE_FT, 390.0, 519.0 * (1.0 - 0.703e-5 * alt_ft))
    return np.sqrt(1.4 * 1716.3 * temp)


# The former private name, kept so that existing callers go on working; modules of the
# package import atmos.
_atmos = atmos
