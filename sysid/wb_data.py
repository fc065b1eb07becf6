"""Training and evaluation data for weight-and-balance identification (trimmed flight).

Following the paper's "Training and Evaluation Data Sets", applied to this F-16:

* the envelope: altitude 0-40,000 ft; at each altitude Mach from the stall limit
  (the lowest Mach at which every weight and c.g. of the grid trims in level flight
  with alpha <= 20 deg) to the lower of Mach 0.8 and the dynamic-pressure limit
  (:data:`QBAR_LIMIT_PSF` = 900 lbf/ft^2, about Mach 0.8 at 5,000 ft; the F-16's
  structural limits are not part of this plant);
* weights 18,000-30,000 lbf, c.g. 0.20-0.40 cbar, three thrust settings: idle and
  maximum (flight-path angle free) and level flight (thrust free);
* hi-fi trims with the wings exactly level (``balance='sideslip'``), so that the
  fixed-layer identities of :mod:`sysid.weight_balance` hold;
* label noise on the training set only: white Gaussian, 200 lbf on weight and 1.5 %
  cbar on the c.g. (the paper's levels scaled to this aircraft), from a seeded
  ``numpy.random.Generator``.

Trims that do not exist (alpha above 20 deg, thrust or surfaces out of range) and
idle/maximum-thrust trims steeper than :data:`GAMMA_MAX_DEG` are left out and counted.
"""

from dataclasses import dataclass

import numpy as np
import pandas as pd

from f16_model import AircraftParams, aero_coefficients
from f16_model.atmosphere import speed_of_sound_fps
from f16_model.trim import trim
from f16_model.units import RAD2DEG

from .errors import SysidError

__all__ = ["WBSpec", "QBAR_LIMIT_PSF", "ALPHA_MAX_DEG", "mach_range", "wb_trims",
           "training_spec", "evaluation_spec", "WBDataError", "GAMMA_MAX_DEG"]

QBAR_LIMIT_PSF = 900.0
ALPHA_MAX_DEG = 20.0
#: Steeper idle/maximum-thrust trims are left out: the F-16's thrust exceeds its weight,
#: so maximum thrust at low speed trims in a near-vertical climb, where cos(theta) in
#: the weight relation tends to 0 (the paper's transport never gets there).
GAMMA_MAX_DEG = 30.0
THRUST_SETTINGS = ("idle", "max", "level")


class WBDataError(SysidError, ValueError):
    """A weight-and-balance data set cannot be generated as asked."""


@dataclass(frozen=True)
class WBSpec:
    """A weight-and-balance data set as data: the grid and the label noise."""

    altitudes_ft: tuple
    mach_step: float
    weights_lbf: tuple
    xcgs: tuple
    thrusts: tuple = THRUST_SETTINGS
    noise_weight_lbf: float = 0.0
    noise_xcg: float = 0.0
    n_mach: int = 0                  # > 0: this many regularly spaced Mach per altitude


def training_spec():
    """About 120 Mach/altitude points x 4 weights x 4 c.g. x 3 thrusts, noisy labels."""
    return WBSpec(altitudes_ft=tuple(np.arange(0.0, 40001.0, 5000.0)), mach_step=0.0,
                  n_mach=13, weights_lbf=tuple(np.linspace(18000.0, 30000.0, 4)),
                  xcgs=tuple(np.linspace(0.20, 0.40, 4)), noise_weight_lbf=200.0,
                  noise_xcg=0.015)


def evaluation_spec():
    """Mach every 0.01 and altitude every 2,500 ft; 13 weights x 13 c.g. x 3 thrusts."""
    return WBSpec(altitudes_ft=tuple(np.arange(0.0, 40001.0, 2500.0)), mach_step=0.01,
                  weights_lbf=tuple(np.linspace(18000.0, 30000.0, 13)),
                  xcgs=tuple(np.linspace(0.20, 0.40, 13)))


def mach_range(alt_ft, weights_lbf, xcgs, alpha_max_deg=ALPHA_MAX_DEG,
               qbar_limit_psf=QBAR_LIMIT_PSF):
    """(Mach_min, Mach_max) per altitude: stall limit to min(0.8, qbar limit).

    The stall limit is the lowest Mach on a 0.005 grid at which every weight and c.g.
    trims level with alpha <= ``alpha_max_deg`` (one vectorised batch of trims).
    """
    alt = np.atleast_1d(np.asarray(alt_ft, float))
    machs = np.arange(0.10, 0.8001, 0.005)
    w, x = np.meshgrid(weights_lbf, xcgs, indexing="ij")
    p = AircraftParams().with_weight(w.ravel()[None, None, :], x.ravel()[None, None, :])
    tr = trim(mach=machs[None, :, None], alt_ft=alt[:, None, None], params=p,
              balance="sideslip", alpha_max_deg=alpha_max_deg, errors="ignore")
    ok = tr.success.all(axis=-1)                          # (alt, mach)
    a = speed_of_sound_fps(alt)
    rho = 2.377e-3 * (1 - 0.703e-5 * alt) ** 4.14
    m_qbar = np.sqrt(2 * qbar_limit_psf / rho) / a
    out = []
    for i in range(alt.size):
        hi = min(0.8, float(m_qbar[i]))
        good = np.flatnonzero(ok[i] & (machs <= hi + 1e-9))
        if good.size == 0:
            raise WBDataError(f"no Mach at {alt[i]:.0f} ft trims every weight and c.g. with "
                              f"alpha <= {alpha_max_deg} deg below Mach {hi:.3f}.")
        out.append((float(machs[good[0]]), hi))
    return out


def wb_trims(spec, seed=0, chunk=20000, progress=None):
    """Trim the whole grid of ``spec``; returns a DataFrame of the trimmed points.

    Columns: ``mach, alt_ft, qbar_psf, alpha_rad, theta_rad, gamma_rad, elevator_deg,
    thrust_lbf, thrust_setting, weight_lbf, xcg`` (true), ``cz, cm_ref`` (the plant's
    truth), and the labels ``weight_label_lbf, xcg_label`` (true plus the spec's noise).
    ``attrs`` holds the counts of requested and failed trims.
    """
    rng = np.random.default_rng(seed)
    ranges = mach_range(spec.altitudes_ft, spec.weights_lbf, spec.xcgs)
    conds = []
    for h, (lo, hi) in zip(spec.altitudes_ft, ranges):
        if spec.n_mach:
            ms = np.linspace(lo, hi, spec.n_mach)
        else:
            ms = np.arange(np.ceil(lo / spec.mach_step - 1e-9) * spec.mach_step,
                           hi + 1e-9, spec.mach_step)
        conds += [(m, h) for m in ms]
    conds = np.array(conds)
    w, x, s = np.meshgrid(spec.weights_lbf, spec.xcgs, np.arange(len(spec.thrusts)),
                          indexing="ij")
    combos = np.stack([w.ravel(), x.ravel(), s.ravel()], axis=-1)
    grid = np.concatenate([np.repeat(conds, len(combos), axis=0),
                           np.tile(combos, (len(conds), 1))], axis=1)    # M, h, W, x, s
    frames, failed = [], 0
    base = AircraftParams()
    for start in range(0, len(grid), chunk):
        g = grid[start:start + chunk]
        p = base.with_weight(g[:, 2], g[:, 3])
        setting = np.asarray(spec.thrusts)[g[:, 4].astype(int)]
        rows = []
        for name in np.unique(setting):
            sel = np.flatnonzero(setting == name)
            psel = base.with_weight(g[sel, 2], g[sel, 3])
            kw = {} if name == "level" else {
                "thrust_lbf": base.thrust_idle_lbf if name == "idle" else base.thrust_max_lbf}
            tr = trim(mach=g[sel, 0], alt_ft=g[sel, 1], params=psel, balance="sideslip",
                      alpha_max_deg=ALPHA_MAX_DEG, errors="ignore", **kw)
            ok = tr.success & (np.abs(tr.gamma_rad) <= np.radians(GAMMA_MAX_DEG))
            failed += int((~ok).sum())
            co = aero_coefficients(tr.state, tr.controls, psel)
            rows.append(pd.DataFrame({
                "mach": tr.mach[ok], "alt_ft": g[sel, 1][ok], "qbar_psf": tr.qbar_psf[ok],
                "alpha_rad": tr.state.alpha_rad[ok], "theta_rad": tr.state.theta_rad[ok],
                "gamma_rad": tr.gamma_rad[ok], "elevator_deg": tr.controls.elevator_deg[ok],
                "thrust_lbf": tr.controls.thrust_lbf[ok], "thrust_setting": name,
                "weight_lbf": g[sel, 2][ok], "xcg": g[sel, 3][ok],
                "cz": co.cz[ok], "cm_ref": co.cm_ref[ok]}))
        del p
        frames += rows
        if progress:
            progress(min(start + chunk, len(grid)), len(grid))
    data = pd.concat(frames, ignore_index=True)
    order = np.lexsort((data["xcg"], data["weight_lbf"], data["thrust_setting"],
                        data["mach"], data["alt_ft"]))
    data = data.iloc[order].reset_index(drop=True)
    n = len(data)
    data["weight_label_lbf"] = data["weight_lbf"] + spec.noise_weight_lbf * rng.standard_normal(n)
    data["xcg_label"] = data["xcg"] + spec.noise_xcg * rng.standard_normal(n)
    data["alpha_deg"] = data["alpha_rad"] * RAD2DEG
    data.attrs = {"requested": int(len(grid)), "failed": failed, "conditions": int(len(conds))}
    return data
