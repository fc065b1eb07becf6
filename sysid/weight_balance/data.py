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

from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from f16_model import AircraftParams, aero_coefficients
from f16_model.atmosphere import atmosphere, speed_of_sound_fps
from f16_model.trim import trim
from f16_model.units import RAD2DEG

from ..errors import SysidError, plain

__all__ = ["WBSpec", "WBEnvelope", "WBEnvelopeError", "QBAR_LIMIT_PSF", "ALPHA_MAX_DEG",
           "mach_range", "wb_trims", "training_spec", "evaluation_spec", "WBDataError",
           "GAMMA_MAX_DEG", "ALT_RANGE_FT"]

QBAR_LIMIT_PSF = 900.0
ALPHA_MAX_DEG = 20.0
#: Steeper idle/maximum-thrust trims are left out: the F-16's thrust exceeds its weight,
#: so maximum thrust at low speed trims in a near-vertical climb, where cos(theta) in
#: the weight relation tends to 0 (the paper's transport never gets there).
GAMMA_MAX_DEG = 30.0
#: The weight-and-balance envelope's altitude range (ft): sea level to 40,000 ft.
ALT_RANGE_FT = (0.0, 40000.0)
THRUST_SETTINGS = ("idle", "max", "level")


class WBDataError(SysidError, ValueError):
    """A weight-and-balance data set cannot be generated as asked."""


class WBEnvelopeError(WBDataError):
    """A flight condition lies outside the envelope the networks were trained on."""


@dataclass(frozen=True)
class WBEnvelope:
    """The flight envelope covered by a training set (where the networks may be used).

    Mach limits per training altitude (linearly interpolated between them), and the
    ranges of alpha and flight-path angle; built by :meth:`from_trims`.
    """

    alt_ft: tuple
    mach_lo: tuple
    mach_hi: tuple
    alpha_deg: tuple
    gamma_deg: tuple

    @classmethod
    def from_trims(cls, df):
        g = df.groupby("alt_ft")["mach"]
        lo, hi = g.min(), g.max()
        gam = np.degrees(df["gamma_rad"].to_numpy())
        alpha = np.degrees(df["alpha_rad"].to_numpy())
        return cls(tuple(map(float, lo.index)), tuple(map(float, lo.to_numpy(float))),
                   tuple(map(float, hi.to_numpy(float))), (float(alpha.min()), float(alpha.max())),
                   (float(gam.min()), float(gam.max())))

    def mach_limits(self, alt_ft):
        """(Mach_min, Mach_max) at ``alt_ft`` (NaN outside the altitude range)."""
        alt = np.asarray(alt_ft, float)
        out = alt < self.alt_ft[0] - 1e-9
        out |= alt > self.alt_ft[-1] + 1e-9
        lo = np.where(out, np.nan, np.interp(alt, self.alt_ft, self.mach_lo))
        hi = np.where(out, np.nan, np.interp(alt, self.alt_ft, self.mach_hi))
        return lo, hi

    def violations(self, mach, alt_ft, alpha_deg, gamma_deg):
        """For each point, '' when inside, else what is outside and the valid range."""
        mach, alt = np.atleast_1d(np.asarray(mach, float)), np.atleast_1d(np.asarray(alt_ft, float))
        alpha = np.atleast_1d(np.asarray(alpha_deg, float))
        gam = np.atleast_1d(np.asarray(gamma_deg, float))
        lo, hi = self.mach_limits(alt)
        msgs = []
        for m, h, a, gm, ml, mh in zip(mach, alt, alpha, gam, lo, hi):
            bad = []
            if np.isnan(ml):
                bad.append(f"altitude {h:.0f} ft outside {self.alt_ft[0]:.0f}-"
                           f"{self.alt_ft[-1]:.0f} ft")
            elif not ml - 1e-9 <= m <= mh + 1e-9:
                bad.append(f"Mach {m:.3f} outside {ml:.3f}-{mh:.3f} at {h:.0f} ft")
            if not self.alpha_deg[0] <= a <= self.alpha_deg[1]:
                bad.append(f"alpha {a:.2f} deg outside {self.alpha_deg[0]:.2f}-"
                           f"{self.alpha_deg[1]:.2f} deg")
            if not self.gamma_deg[0] <= gm <= self.gamma_deg[1]:
                bad.append(f"gamma {gm:.2f} deg outside {self.gamma_deg[0]:.2f}-"
                           f"{self.gamma_deg[1]:.2f} deg")
            msgs.append("; ".join(bad))
        return msgs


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

    def __post_init__(self):
        base = AircraftParams()
        for name in self.thrusts:
            _setting_kwargs(name, base)
        if not self.altitudes_ft or not self.weights_lbf or not self.xcgs:
            raise WBDataError("a WBSpec needs at least one altitude, weight and c.g.")
        bad = [h for h in self.altitudes_ft if not ALT_RANGE_FT[0] <= h <= ALT_RANGE_FT[1]]
        if bad:
            raise WBDataError(f"altitude(s) {plain(bad)} ft outside the weight-and-balance "
                              f"envelope {ALT_RANGE_FT[0]:.0f}-{ALT_RANGE_FT[1]:.0f} ft.")
        if min(self.weights_lbf) <= 0 or not all(np.isfinite(self.weights_lbf)):
            raise WBDataError(f"weights must be positive and finite (lbf), got "
                              f"{plain(self.weights_lbf)}.")
        if not all(0.0 <= x <= 1.0 for x in self.xcgs):
            raise WBDataError(f"c.g. positions are fractions of cbar in [0, 1], got "
                              f"{plain(self.xcgs)}.")
        if self.n_mach <= 0 and not self.mach_step > 0:
            raise WBDataError("give a positive mach_step or n_mach.")

    def with_climbs(self, gamma_deg):
        """This spec plus settings at fixed flight-path angles (thrust free), in deg."""
        return replace(self, thrusts=self.thrusts + tuple(f"gamma:{g:g}" for g in gamma_deg))


def _setting_kwargs(name, base):
    """Trim arguments of a thrust setting: 'idle', 'max', 'level' or 'gamma:<deg>'."""
    if name == "level":
        return {}
    if name in ("idle", "max"):
        return {"thrust_lbf": base.thrust_idle_lbf if name == "idle" else base.thrust_max_lbf}
    if name.startswith("gamma:"):
        try:
            return {"gamma_deg": float(name[6:])}
        except ValueError:
            pass
    raise WBDataError(f"unknown thrust setting {name!r}; valid: 'idle', 'max', 'level' and "
                      "'gamma:<deg>' (a fixed flight-path angle, thrust free).")


def training_spec(climb_gamma_deg=()):
    """About 120 Mach/altitude points x 4 weights x 4 c.g. x 3 thrusts, noisy labels.

    ``climb_gamma_deg``: extra settings at these fixed flight-path angles (thrust free),
    e.g. ``(10.0,)``. The paper's idle/maximum/level settings leave this aircraft
    (thrust above its weight) without trims between level flight and the ~30 deg
    maximum-thrust climbs, where the networks then extrapolate; see
    ``docs/weight-balance.md``.
    """
    return WBSpec(altitudes_ft=tuple(np.arange(0.0, 40001.0, 5000.0)), mach_step=0.0,
                  n_mach=13, weights_lbf=tuple(np.linspace(18000.0, 30000.0, 4)),
                  xcgs=tuple(np.linspace(0.20, 0.40, 4)), noise_weight_lbf=200.0,
                  noise_xcg=0.015).with_climbs(climb_gamma_deg)


def evaluation_spec():
    """Mach every 0.01 and altitude every 2,500 ft; 13 weights x 13 c.g. x 3 thrusts."""
    return WBSpec(altitudes_ft=tuple(np.arange(0.0, 40001.0, 2500.0)), mach_step=0.01,
                  weights_lbf=tuple(np.linspace(18000.0, 30000.0, 13)),
                  xcgs=tuple(np.linspace(0.20, 0.40, 13)))


def mach_range(alt_ft, weights_lbf, xcgs, alpha_max_deg=ALPHA_MAX_DEG,
               qbar_limit_psf=QBAR_LIMIT_PSF):
    """(Mach_min, Mach_max) per altitude: stall limit to min(0.8, qbar limit).

    The stall limit is the lowest Mach on a 0.005 grid at which every weight and c.g.
    trims level with alpha <= ``alpha_max_deg`` (a batch of trims of the heaviest rows
    over the Mach grid, then a batch confirming the candidates with every row).
    """
    alt = np.atleast_1d(np.asarray(alt_ft, float))
    machs = np.arange(0.10, 0.8001, 0.005)
    w, x = np.meshgrid(weights_lbf, xcgs, indexing="ij")
    w, x = w.ravel(), x.ravel()

    def all_trim(mach, alts, rows):
        """Whether every (weight, c.g.) row trims; rows broadcast along the last axis."""
        p = AircraftParams().with_weight(w[rows], x[rows])
        return trim(mach=mach, alt_ft=alts, params=p, balance="sideslip",
                    alpha_max_deg=alpha_max_deg, errors="ignore").success.all(axis=-1)

    # Where every row trims, the heaviest rows trim: screen the Mach grid on them alone,
    # then confirm with the whole grid from the first candidate up. The answer is the
    # whole-grid one by construction; the screen is cheap because the heaviest rows
    # (most lift, so most alpha and elevator) are the binding ones, so the first
    # candidate is almost always confirmed.
    heavy = np.flatnonzero(w == w.max())
    candidates = all_trim(machs[None, :, None], alt[:, None, None], heavy)   # (alt, mach)
    first = np.full(alt.size, -1)
    pending = np.flatnonzero(candidates.any(axis=1))
    while pending.size:                      # usually one pass: one batch of trims
        j = np.argmax(candidates[pending], axis=1)
        ok = all_trim(machs[j][:, None], alt[pending][:, None], slice(None))
        first[pending[ok]] = j[ok]
        candidates[pending[~ok], j[~ok]] = False
        pending = pending[~ok][candidates[pending[~ok]].any(axis=1)]
    # Mach at which qbar reaches the limit: qbar scales with Mach^2 at fixed altitude.
    qbar_mach1 = atmosphere(alt, speed_of_sound_fps(alt)).qbar_psf
    m_qbar = np.sqrt(qbar_limit_psf / qbar_mach1)
    out = []
    for i in range(alt.size):
        hi = min(0.8, float(m_qbar[i]))
        if first[i] < 0 or machs[first[i]] > hi + 1e-9:
            raise WBDataError(f"no Mach at {alt[i]:.0f} ft trims every weight and c.g. with "
                              f"alpha <= {alpha_max_deg} deg below Mach {hi:.3f}.")
        out.append((float(machs[first[i]]), hi))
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
        setting = np.asarray(spec.thrusts)[g[:, 4].astype(int)]
        rows = []
        for name in np.unique(setting):
            sel = np.flatnonzero(setting == name)
            psel = base.with_weight(g[sel, 2], g[sel, 3])
            kw = _setting_kwargs(name, base)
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
