"""The Earth of real logs (sysid.earth): normal gravity against published values, the
Earth's rate, the radii of curvature and the NED-to-body rotation."""

import numpy as np
from numpy.testing import assert_allclose

from f16_model.units import FT2M, M2FT
from sysid.earth import (GRS80, WGS84, body_from_ned, earth_rate_ned_rps,
                         normal_gravity_fps2, radii_of_curvature_ft)


def test_normal_gravity_at_sea_level_matches_the_published_values():
    # WGS-84, NIMA TR8350.2 table 3.4: equator 9.7803253359, poles 9.8321849378 m/s^2.
    assert_allclose(normal_gravity_fps2([0.0, 90.0, -90.0]) * FT2M,
                    [9.7803253359, 9.8321849378, 9.8321849378], rtol=0, atol=1e-10)
    # GRS 80 (Moritz, The Geodesist's Handbook 2000): 9.806199203 m/s^2 at 45 deg, the
    # closed formula away from its two defining values.
    assert_allclose(normal_gravity_fps2(45.0, ellipsoid=GRS80) * FT2M, 9.806199203,
                    rtol=0, atol=1e-9)
    # WGS-84 at 45 deg lies 1.4e-6 m/s^2 below GRS 80 (their gamma_e differ by 1.4e-6).
    assert 0 < (normal_gravity_fps2(45.0, ellipsoid=GRS80)
                - normal_gravity_fps2(45.0)) * FT2M < 3e-6


def test_free_air_gradient_and_centrifugal_term():
    # The free-air gradient is 0.3086 mGal/m (3.086e-6 s^-2) at mid latitudes.
    h = np.array([-100.0, 100.0])
    grad = np.diff(normal_gravity_fps2(45.0, h))[0] / np.diff(h)[0]
    assert_allclose(-grad, 3.086e-6, rtol=2e-3)
    # The centrifugal term at the equator, omega^2 a: 0.111 ft/s^2 (the 0.11).
    assert_allclose(WGS84.omega_rps ** 2 * WGS84.a_m * M2FT, 0.1113, atol=1e-4)
    # m (TR8350.2 table 3.4: 0.00344978650684) and k (0.00193185265241).
    assert_allclose(WGS84.m, 0.00344978650684, rtol=1e-9)
    assert_allclose(WGS84.k, 0.00193185265241, rtol=1e-8)   # from the rounded gammas


def test_earth_rate_and_radii():
    w = earth_rate_ned_rps([0.0, 90.0, 30.0])
    assert_allclose(np.linalg.norm(w, axis=-1), WGS84.omega_rps, rtol=1e-15)
    assert_allclose(w[0], [WGS84.omega_rps, 0, 0], atol=1e-20)     # north at the equator
    assert_allclose(w[1], [0, 0, -WGS84.omega_rps], atol=1e-20)    # up at the pole
    r_m, r_n = radii_of_curvature_ft(np.array([0.0, 90.0]))
    # Equator: R_N = a, R_M = a (1 - e^2); pole: both a^2 / b.
    assert_allclose(r_n[0] * FT2M, WGS84.a_m, rtol=1e-15)
    assert_allclose(r_m[0] * FT2M, WGS84.a_m * (1 - WGS84.e2), rtol=1e-15)
    assert_allclose([r_m[1] * FT2M, r_n[1] * FT2M], WGS84.a_m ** 2 / WGS84.b_m, rtol=1e-12)


def test_body_from_ned_is_the_3_2_1_rotation():
    rng = np.random.default_rng(0)
    phi, th, psi = rng.uniform(-1, 1, (3, 5))
    c = body_from_ned(phi, th, psi)
    assert_allclose(c @ np.swapaxes(c, -1, -2), np.broadcast_to(np.eye(3), c.shape),
                    atol=1e-15)

    def rx(a):
        return np.array([[1, 0, 0], [0, np.cos(a), np.sin(a)], [0, -np.sin(a), np.cos(a)]])

    def ry(a):
        return np.array([[np.cos(a), 0, -np.sin(a)], [0, 1, 0], [np.sin(a), 0, np.cos(a)]])

    def rz(a):
        return np.array([[np.cos(a), np.sin(a), 0], [-np.sin(a), np.cos(a), 0], [0, 0, 1]])

    for k in range(5):
        assert_allclose(c[k], rx(phi[k]) @ ry(th[k]) @ rz(psi[k]), atol=1e-15)
    # Gravity (down) in body axes: g (-sin theta, sin phi cos theta, cos phi cos theta).
    assert_allclose(c[:, :, 2], np.stack([-np.sin(th), np.sin(phi) * np.cos(th),
                                          np.cos(phi) * np.cos(th)], -1), atol=1e-15)
