"""Rigid-body kinematics shared by the sensor model and the preprocessing.

Body axes x forward, y right, z down; positions relative to the c.g. in ft. Vectors
are arrays whose last axis has 3 components; leading axes broadcast.
"""

import numpy as np

__all__ = ["cross", "accelerometer_reading", "accel_to_cg"]


def cross(a, b):
    """``a x b`` over the last axis (broadcasting); faster than :func:`numpy.cross`."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(np.shape(a), np.shape(b)))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def accelerometer_reading(a_cg, omega, omega_dot, pos_ft):
    """Specific force at ``pos_ft`` from the c.g.: ``a_cg + w_dot x r + w x (w x r)``.

    Parameters
    ----------
    a_cg, omega, omega_dot : ndarray, shape (..., 3)
        Specific force at the c.g. (ft/s^2), body rates (rad/s), angular accelerations
        (rad/s^2).
    pos_ft : array_like, shape (3,) or broadcastable to (..., 3)
    """
    r = np.asarray(pos_ft, float)
    return a_cg + cross(omega_dot, r) + cross(omega, cross(omega, r))


def accel_to_cg(a_s, omega, omega_dot, pos_ft):
    """Specific force at the c.g. from an accelerometer at ``pos_ft`` (thesis eq. 3.1-3.3,
    corrected); the exact inverse of :func:`accelerometer_reading`."""
    r = np.asarray(pos_ft, float)
    return a_s - cross(omega_dot, r) - cross(omega, cross(omega, r))
