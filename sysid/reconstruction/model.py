"""The kinematic model of flight-path reconstruction: inputs, integration, outputs.

The measured rates and specific forces, less their biases and moved to the c.g.
(:func:`sysid.kinematics.accel_to_cg`), drive the flat-earth kinematic equations of a
rigid body (each record's gravity: the log's, else the plant's ``G_DYNAMICS_FPS2``; over a
rotating Earth, :class:`RotatingEarth`, with the Earth's and the transport rate taken out
of the gyros' inertial rates and the Coriolis term), integrated by RK4 on the sample
grid with the inputs linear between samples; the outputs are the observed channels
(:data:`sysid.reconstruction.parameters.OBSERVED`) with the vanes' bias and scale, a
constant wind and an air-data delay. Every function works on a batch of ``B`` trajectories,
time-major: arrays (T, channels, B).
"""

import numpy as np

from f16_model.units import DEG2RAD, G_DYNAMICS_FPS2

from ..earth import body_from_ned, earth_rate_ned_rps, radii_of_curvature_ft
from ..kinematics import accel_to_cg

__all__ = ["RotatingEarth", "earth_group", "earth_of", "inputs", "integrate", "outputs",
           "residual"]


def inputs(rec, bias, gyro=None, accel=None, omega_dot=None):
    """Time-major inputs (T, 6, B) for trajectories with input biases ``bias`` (B, 6):
    rates (rad/s) and specific forces at the c.g. (ft/s^2); ``gyro``, ``accel``,
    ``omega_dot`` (T, B, 3) replace the record's measurements."""
    gyro = rec.gyro[:, None, :] if gyro is None else gyro
    accel = rec.accel[:, None, :] if accel is None else accel
    omega_dot = rec.omega_dot[:, None, :] if omega_dot is None else omega_dot
    omega = gyro - bias[None, :, :3]                                      # (T, B, 3)
    a = accel - bias[None, :, 3:]
    # The equations of motion hold at the c.g.; the accelerometer sits at rec.r_acc.
    a_cg = accel_to_cg(a, omega, omega_dot, rec.r_acc)
    return np.concatenate([omega, a_cg], axis=-1).transpose(0, 2, 1).copy()  # (T, 6, B)


def _rhs(x, u, out, g=G_DYNAMICS_FPS2, earth=None):
    """The kinematic equations: state derivatives of ``x`` (7, B) under inputs ``u``
    (6, B), written into ``out`` (7, B); ``g``: gravity (ft/s^2), a number or (B,);
    ``earth``: the :class:`RotatingEarth` of each trajectory, or None (flat and at
    rest)."""
    uu, vv, ww, phi, th = x[0], x[1], x[2], x[3], x[4]
    p, q, r = u[0], u[1], u[2]
    # The velocity equation turns with the gyros' inertial rate, the attitude with the
    # flat-Earth one: the same rates unless the Earth turns.
    pv, qv, rv = p, q, r
    if earth is not None:
        c = body_from_ned(phi, th, x[5])                              # (B, 3, 3)
        vb = np.stack([uu, vv, ww], axis=-1)
        vn = np.einsum("bji,bj->bi", c, vb)                           # NED velocity
        h = x[6]
        w_en = np.stack([vn[:, 1] / (earth.r_n_ft + h), -vn[:, 0] / (earth.r_m_ft + h),
                         -vn[:, 1] * earth.tan_lat / (earth.r_n_ft + h)], axis=-1)
        w_ie = np.einsum("bij,bj->bi", c, earth.w_ie_ned)             # body axes
        w_in = w_ie + np.einsum("bij,bj->bi", c, w_en)
        # v' = f + g - (w_ib + w_ie) x v (Coriolis); Euler rates from w_ib - w_in.
        pv, qv, rv = p + w_ie[:, 0], q + w_ie[:, 1], r + w_ie[:, 2]
        p, q, r = p - w_in[:, 0], q - w_in[:, 1], r - w_in[:, 2]
    sph, cph, sth, cth = np.sin(phi), np.cos(phi), np.sin(th), np.cos(th)
    out[0] = rv * vv - qv * ww - g * sth + u[3]
    out[1] = pv * ww - rv * uu + g * cth * sph + u[4]
    out[2] = qv * uu - pv * vv + g * cth * cph + u[5]
    qr = q * sph + r * cph
    out[3] = p + sth / cth * qr
    out[4] = q * cph - r * sph
    out[5] = qr / cth
    out[6] = uu * sth - vv * sph * cth - ww * cph * cth
    return out


class RotatingEarth:
    """The rotating Earth under ``B`` trajectories, each at its latitude (deg): the Earth's
    rate in NED axes (B, 3) and the radii of curvature (ft) of the transport rate.
    The latitude is held over a record (a 30 s record at 800 ft/s moves 0.07 deg)."""

    def __init__(self, latitude_deg):
        lat = np.asarray(latitude_deg, float)
        self.w_ie_ned = earth_rate_ned_rps(lat)
        self.r_m_ft, self.r_n_ft = radii_of_curvature_ft(lat)
        self.tan_lat = np.tan(lat * DEG2RAD)


def earth_of(recs, counts):
    """``(g (B,), earth)`` of trajectories ``counts[i]`` per record ``recs[i]``: each
    record's gravity, and a :class:`RotatingEarth` when they turn (all or none of them:
    :func:`earth_group` keeps them apart), else None."""
    g = np.concatenate([np.full(c, rec.g_fps2) for rec, c in zip(recs, counts)])
    lats = [rec.rotating_latitude_deg for rec in recs]
    if all(lat is None for lat in lats):
        return g, None
    return g, RotatingEarth(np.concatenate([np.full(c, lat) for lat, c in zip(lats, counts)]))


def earth_group(rec):
    """The part of a record's integration-group key its Earth decides."""
    return rec.rotating_latitude_deg is not None


def integrate(x0, u, dt, g=G_DYNAMICS_FPS2, earth=None):
    """RK4 on the sample grid; ``x0`` (7, B), ``u`` (T, 6, B) -> states (T, 7, B).
    ``g``: gravity (ft/s^2), a number or one per trajectory (B,); ``earth``: a
    :class:`RotatingEarth` of the B trajectories, or None (flat, at rest)."""
    n = u.shape[0]
    xs = np.empty((n,) + x0.shape)
    xs[0] = x = x0
    um = 0.5 * (u[1:] + u[:-1])
    k1, k2, k3, k4 = (np.empty_like(x0) for _ in range(4))
    h = dt
    for k in range(n - 1):
        _rhs(x, u[k], k1, g, earth)
        _rhs(x + 0.5 * h * k1, um[k], k2, g, earth)
        _rhs(x + 0.5 * h * k2, um[k], k3, g, earth)
        _rhs(x + h * k3, u[k + 1], k4, g, earth)
        x = x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        xs[k + 1] = x
    return xs


def _shift(v, delay, dt):
    """``v(t - delay)`` (T, B) by linear interpolation, the first value held."""
    s = np.clip(np.asarray(delay, float) / dt, 0.0, v.shape[0] - 1)
    i0 = np.floor(s).astype(int)
    f = s - i0
    idx = np.arange(v.shape[0])[:, None] - i0[None, :]
    a = np.take_along_axis(v, np.clip(idx, 0, None), axis=0)
    b = np.take_along_axis(v, np.clip(idx - 1, 0, None), axis=0)
    return (1.0 - f) * a + f * b


def outputs(xs, out_p, dt):
    """Observed channels (T, 7, B) of trajectories ``xs`` (T, 7, B) with output
    parameters ``out_p`` (B, 8): alpha bias, alpha scale, beta bias, beta scale, wind
    north/east/down, delay."""
    u, v, w = xs[:, 0], xs[:, 1], xs[:, 2]
    phi, th, psi = xs[:, 3], xs[:, 4], xs[:, 5]
    wind = out_p[:, 4:7]
    if np.any(wind):
        sph, cph, sth, cth = np.sin(phi), np.cos(phi), np.sin(th), np.cos(th)
        sps, cps = np.sin(psi), np.cos(psi)
        wn, we, wd = wind[:, 0], wind[:, 1], wind[:, 2]
        u = u - (cth * cps * wn + cth * sps * we - sth * wd)
        v = v - ((sph * sth * cps - cph * sps) * wn + (sph * sth * sps + cph * cps) * we
                 + sph * cth * wd)
        w = w - ((cph * sth * cps + sph * sps) * wn + (cph * sth * sps - sph * cps) * we
                 + cph * cth * wd)
    vt = np.sqrt(u * u + v * v + w * w)
    alpha = np.arctan2(w, u)
    beta = np.arcsin(np.clip(v / vt, -1.0, 1.0))
    h = xs[:, 6]
    if np.any(out_p[:, 7]):
        vt, alpha, beta, h = (_shift(c, out_p[:, 7], dt) for c in (vt, alpha, beta, h))
    y = np.empty(xs.shape)
    y[:, 0] = vt
    y[:, 1] = (1.0 + out_p[:, 1]) * alpha + out_p[:, 0]
    y[:, 2] = (1.0 + out_p[:, 3]) * beta + out_p[:, 2]
    y[:, 3], y[:, 4], y[:, 5], y[:, 6] = phi, th, psi, h
    return y


def residual(y_meas, y_model):
    """Measured minus modelled (T, 7, B); heading wrapped to [-pi, pi)."""
    e = y_meas[:, :, None] - y_model if y_meas.ndim == 2 else y_meas - y_model
    e[:, 5] = (e[:, 5] + np.pi) % (2 * np.pi) - np.pi
    return e
