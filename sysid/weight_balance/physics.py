"""Weight and balance identification: the trimmed-flight physics of this plant.

In this F-16 the thrust acts along the body x axis through the c.g. (no pitching moment,
no z component) and the c.g. lies on the reference line. In steady, wings-level flight
(p = q = r = 0, phi = 0) the body z-force balance ``m g cos(theta) + qbar S Cz = 0``
gives the weight (the paper's eq. 13)::

    W = -qbar S Cz / cos(theta)

and the pitch balance about the c.g., ``Cm = Cm_ref + Cz (xcg_ref - xcg) = 0``, gives
the c.g. (the paper's eq. 14 in this plant's convention, xcg aft positive in fractions
of cbar)::

    xcg = xcg_ref + Cm_ref / Cz

Sideslip does not enter the z-force balance at rest (``w_dot = g cos(theta) cos(phi) +
qbar S Cz / m``), so hi-fi trims with ``balance='sideslip'`` (wings exactly level)
satisfy both identities to rounding; ``tests/sysid/weight_balance/test_physics.py`` checks
them on trims at several weights, c.g. positions and thrust settings. These are the
fixed, non-trainable output layers of the structured networks.
"""

import numpy as np

from f16_model.units import G_DYNAMICS_FPS2

__all__ = ["weight_from_cz", "xcg_from_cm", "G_DYNAMICS_FPS2"]


def weight_from_cz(cz, qbar_psf, theta_rad, s_ft2=300.0):
    """Weight (lbf) of a trimmed, wings-level aircraft: ``-qbar S Cz / cos(theta)``."""
    return -np.asarray(qbar_psf) * s_ft2 * np.asarray(cz) / np.cos(theta_rad)


def xcg_from_cm(cm_ref, cz, xcg_ref=0.35):
    """c.g. (fraction of cbar, aft positive) of a trimmed aircraft: ``xcg_ref + Cm_ref/Cz``."""
    return xcg_ref + np.asarray(cm_ref) / np.asarray(cz)
