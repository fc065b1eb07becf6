"""Neutral point: from the plant's aerodynamics and from the trained W&B networks.

With thrust through the c.g. along body x (no thrust pitching moment, so the paper's
flight-path-angle term vanishes), the stick-fixed neutral point is the c.g. at which
``dCm/dalpha = 0`` at constant Mach and elevator::

    Cm(alpha) = Cm_ref(alpha) + Cz(alpha) (xcg_ref - xcg)
    x_n = xcg_ref + (dCm_ref/dalpha) / (dCz/dalpha)          (paper eq. 16/17)

The reference takes the derivatives of the plant's coefficients by central differences
in alpha, with the leading-edge flap on its static schedule; the estimate takes them
from the networks' implicit Cz and Cm_ref, by automatic differentiation or by central
differences.
"""

import numpy as np

from f16_model import Controls, State, aero_coefficients
from f16_model.actuators import lef_static_deg
from f16_model.atmosphere import atmosphere, speed_of_sound_fps
from f16_model.units import DEG2RAD

from ..backend import load_tensorflow
from .models import XCG_REF

__all__ = ["reference_neutral_point", "network_neutral_point", "network_gamma_term",
           "neutral_points", "SMALL_STEP_DEG"]

#: The "small step" of the reference central differences (deg).
SMALL_STEP_DEG = 0.01


def _plant_cz_cm(df, dalpha_deg):
    """The plant's Cz and Cm_ref at alpha + dalpha, Mach, altitude and elevator held."""
    alt = df["alt_ft"].to_numpy()
    vt = df["mach"].to_numpy() * speed_of_sound_fps(alt)
    alpha = df["alpha_rad"].to_numpy() + dalpha_deg * DEG2RAD
    atm = atmosphere(alt, vt)
    beta = df["beta_rad"].to_numpy() if "beta_rad" in df else 0.0
    st = State(alt_ft=alt, vt_fps=vt, alpha_rad=alpha, beta_rad=beta)
    co = Controls(elevator_deg=df["elevator_deg"].to_numpy(),
                  lef_deg=lef_static_deg(np.degrees(alpha), atm.qbar_psf, atm.ps_psf))
    c = aero_coefficients(st, co)
    return c.cz, c.cm_ref


def reference_neutral_point(df, step_deg=1.0):
    """x_n (fraction of cbar) of trimmed points from the plant, central differences."""
    czp, cmp_ = _plant_cz_cm(df, step_deg)
    czm, cmm = _plant_cz_cm(df, -step_deg)
    return XCG_REF + (cmp_ - cmm) / (czp - czm)


def _gradients(models, x):
    """d(Cz)/d(inputs) and d(Cm_ref)/d(inputs) of the networks, (n, 4) each (autodiff)."""
    tf = load_tensorflow()

    xt = tf.constant(x)
    with tf.GradientTape(persistent=True) as tape:
        tape.watch(xt)
        cz = models.cz_model(xt, training=False)
        cm = models.cm_model(xt, training=False)
    return cz.numpy()[:, 0], tape.gradient(cz, xt).numpy(), tape.gradient(cm, xt).numpy()


def network_gamma_term(models, df):
    """The paper's eq. (17) correction factor ``(1/Cz) (dCm_ref/dgamma)`` per rad.

    Eq. (A18): it equals the distance of the neutral point from the thrust axis in
    cbar, which is zero in this plant (thrust along body x through the c.g., c.g. on
    the reference line), so the true plant's coefficients do not depend on gamma at
    all. What the networks return is their spurious gamma dependence, learnt from the
    correlation of gamma with the other inputs in the training set.
    """
    from .models import _inputs

    x, _, _ = _inputs(df)
    cz, _, dcm = _gradients(models, x)
    return dcm[:, 3] * np.degrees(1.0) / cz          # the gamma input is in deg


def network_neutral_point(models, df, method="autodiff", step_deg=1.0):
    """x_n from the networks' implicit Cz and Cm_ref (``method`` 'autodiff' or 'fd').

    The derivatives are at constant Mach, elevator and gamma (the first term of the
    paper's eq. 17; the second vanishes in this plant, see :func:`network_gamma_term`).
    """
    from .models import WBModelError, _inputs

    x, _, _ = _inputs(df)
    if method == "fd":
        xp, xm = x.copy(), x.copy()
        xp[:, 1] += step_deg
        xm[:, 1] -= step_deg
        cz = lambda v: np.asarray(models.cz_model(v, training=False), float)[:, 0]  # noqa: E731
        cm = lambda v: np.asarray(models.cm_model(v, training=False), float)[:, 0]  # noqa: E731
        return XCG_REF + (cm(xp) - cm(xm)) / (cz(xp) - cz(xm))
    if method != "autodiff":
        raise WBModelError(f"method must be 'autodiff' or 'fd', got {method!r}.")
    _, dcz, dcm = _gradients(models, x)
    return XCG_REF + dcm[:, 1] / dcz[:, 1]


def neutral_points(models, df):
    """The reference and network neutral points of trimmed points, as a DataFrame.

    Columns (fractions of cbar): ``xn_ref_1deg`` and ``xn_ref_small`` (plant, central
    differences of 1 deg and :data:`SMALL_STEP_DEG`), ``xn_nn_fd_1deg`` and
    ``xn_nn_autodiff`` (networks), and ``gamma_term_per_rad``
    (:func:`network_gamma_term`).
    """
    import pandas as pd

    return pd.DataFrame({
        "xn_ref_1deg": reference_neutral_point(df, 1.0),
        "xn_ref_small": reference_neutral_point(df, SMALL_STEP_DEG),
        "xn_nn_fd_1deg": network_neutral_point(models, df, "fd", 1.0),
        "xn_nn_autodiff": network_neutral_point(models, df, "autodiff"),
        "gamma_term_per_rad": network_gamma_term(models, df)}, index=df.index)
