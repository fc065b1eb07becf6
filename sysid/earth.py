"""The Earth a log was flown over: normal gravity of a reference ellipsoid and the
Earth's rotation, in the project's units (ft, s, rad).

The F-16 plant, like the original model, flies a flat, non-rotating Earth with a
constant gravity (``f16_model.units.G_DYNAMICS_FPS2``). Real logs, and JSBSim's, come
from a round, rotating one: gravity depends on latitude and altitude, and the gyros
read the body's rate against inertial space, which adds the Earth's rate
(:data:`WGS84` ``omega_rps``, 7.292115e-5 rad/s) and the transport rate of the local
north-east-down frame (``V / R``, about 4e-5 rad/s at 800 ft/s).

Normal gravity is Somigliana's closed formula on the ellipsoid with the second-order
free-air term of NIMA TR8350.2 (eq. 4-3); it is the gravity a plumb line shows, so it
includes the centrifugal term of the Earth's rotation (``omega**2 * a``, 0.111 ft/s^2 at
the equator). Axes: north-east-down (NED), body x forward, y right, z down; Euler angles
in the 3-2-1 order.
"""

from dataclasses import dataclass

import numpy as np

from f16_model.units import DEG2RAD, FT2M, M2FT

__all__ = ["Ellipsoid", "WGS84", "GRS80", "normal_gravity_fps2", "earth_rate_ned_rps",
           "radii_of_curvature_ft", "body_from_ned"]


@dataclass(frozen=True)
class Ellipsoid:
    """A reference ellipsoid with its normal gravity field (SI units, as published).

    Attributes
    ----------
    name : str
    a_m : float
        Semi-major axis (m).
    f : float
        Flattening.
    omega_rps : float
        Rotation rate (rad/s).
    gm_m3ps2 : float
        Geocentric gravitational constant (m^3/s^2).
    gamma_e_mps2, gamma_p_mps2 : float
        Normal gravity at the equator and at the poles (m/s^2).
    """

    name: str
    a_m: float
    f: float
    omega_rps: float
    gm_m3ps2: float
    gamma_e_mps2: float
    gamma_p_mps2: float

    @property
    def b_m(self):
        """Semi-minor axis (m)."""
        return self.a_m * (1.0 - self.f)

    @property
    def e2(self):
        """First eccentricity squared."""
        return self.f * (2.0 - self.f)

    @property
    def k(self):
        """Somigliana's constant ``b gamma_p / (a gamma_e) - 1``."""
        return self.b_m * self.gamma_p_mps2 / (self.a_m * self.gamma_e_mps2) - 1.0

    @property
    def m(self):
        """``omega^2 a^2 b / GM``, the ratio of centrifugal to gravitational force."""
        return self.omega_rps ** 2 * self.a_m ** 2 * self.b_m / self.gm_m3ps2


#: WGS-84 (NIMA TR8350.2, 3rd ed., tables 3.1 and 3.4): the ellipsoid of GPS and JSBSim.
WGS84 = Ellipsoid("WGS-84", 6378137.0, 1.0 / 298.257223563, 7.292115e-5, 3.986004418e14,
                  9.7803253359, 9.8321849378)
#: GRS 80 (Moritz, The Geodesist's Handbook 2000), whose published normal gravity at 45
#: degrees checks the formula (``tests/sysid/test_earth.py``).
GRS80 = Ellipsoid("GRS 80", 6378137.0, 1.0 / 298.257222101, 7.292115e-5, 3.986005e14,
                  9.7803267715, 9.8321863685)


def normal_gravity_fps2(latitude_deg, alt_ft=0.0, ellipsoid=WGS84):
    """Normal gravity (ft/s^2) at geodetic ``latitude_deg`` and height ``alt_ft`` above
    the ellipsoid; arrays broadcast.

    Somigliana's formula ``gamma_e (1 + k sin^2 phi) / sqrt(1 - e^2 sin^2 phi)`` times the
    free-air factor ``1 - 2 h (1 + f + m - 2 f sin^2 phi) / a + 3 h^2 / a^2``. It includes
    the centrifugal term of the Earth's rotation. Near the surface it falls by
    about 3.1e-6 ft/s^2 per ft of height.
    """
    e = ellipsoid
    s2 = np.sin(np.asarray(latitude_deg, float) * DEG2RAD) ** 2
    h = np.asarray(alt_ft, float) * FT2M
    gamma = e.gamma_e_mps2 * (1.0 + e.k * s2) / np.sqrt(1.0 - e.e2 * s2)
    free_air = (1.0 - 2.0 * h / e.a_m * (1.0 + e.f + e.m - 2.0 * e.f * s2)
                + 3.0 * h ** 2 / e.a_m ** 2)
    return gamma * free_air * M2FT


def earth_rate_ned_rps(latitude_deg, ellipsoid=WGS84):
    """The Earth's rotation in the local NED axes (rad/s), shape ``(..., 3)``:
    ``omega (cos phi, 0, -sin phi)``."""
    lat = np.asarray(latitude_deg, float) * DEG2RAD
    w = ellipsoid.omega_rps
    return np.stack([w * np.cos(lat), np.zeros_like(lat), -w * np.sin(lat)], axis=-1)


def radii_of_curvature_ft(latitude_deg, ellipsoid=WGS84):
    """``(R_M, R_N)`` (ft): the meridian and prime-vertical radii of curvature, which turn
    a north and an east speed into the transport rate of the NED frame."""
    e = ellipsoid
    s2 = np.sin(np.asarray(latitude_deg, float) * DEG2RAD) ** 2
    w = np.sqrt(1.0 - e.e2 * s2)
    return e.a_m * (1.0 - e.e2) / w ** 3 * M2FT, e.a_m / w * M2FT


def body_from_ned(phi_rad, theta_rad, psi_rad):
    """Direction-cosine matrix from NED to body axes (3-2-1 Euler angles), shape
    ``(..., 3, 3)``: ``v_body = C @ v_ned``."""
    sph, cph = np.sin(phi_rad), np.cos(phi_rad)
    sth, cth = np.sin(theta_rad), np.cos(theta_rad)
    sps, cps = np.sin(psi_rad), np.cos(psi_rad)
    c = np.empty(np.shape(sph) + (3, 3))
    c[..., 0, 0], c[..., 0, 1], c[..., 0, 2] = cth * cps, cth * sps, -sth
    c[..., 1, 0] = sph * sth * cps - cph * sps
    c[..., 1, 1] = sph * sth * sps + cph * cps
    c[..., 1, 2] = sph * cth
    c[..., 2, 0] = cph * sth * cps + sph * sps
    c[..., 2, 1] = cph * sth * sps - sph * cps
    c[..., 2, 2] = cph * cth
    return c
