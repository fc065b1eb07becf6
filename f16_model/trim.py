"""Vectorised trim of steady, wings-level flight.

Two formulations:

``method='exact'`` (default)
    Square Newton/Levenberg–Marquardt solve driving the six force and moment
    derivatives ``(V_dot, alpha_dot, beta_dot, p_dot, q_dot, r_dot)`` to zero (machine
    precision). Hi-fi unknowns: thrust (or flight-path angle when thrust is given),
    elevator, alpha, aileron, rudder and the **bank angle** phi, with zero sideslip.
    The hi-fi tables are asymmetric in beta: at beta = 0 they leave a small side force,
    which a bank of a fraction of a degree balances (0.70 deg at 500 ft/s, sea level).
    Lo-fi is symmetric: only thrust/gamma, elevator and alpha are solved and the
    lateral variables stay 0.

``method='reference'``
    The original model's trim: minimise ``sum(w_i * xdot_i**2)`` with the weights
    ``(0, 0, 5, 10, 10, 10, 2, 10, 10, 10, 10, 10)`` over thrust, elevator, alpha,
    aileron and rudder, with ``beta = phi = 0``. This reproduces the published digits.

In both, ``beta = 0``, ``p = q = r = 0``, theta is set so that ``h_dot = V sin(gamma)``
(:func:`theta_for_gamma`), and the hi-fi flap sits on its static schedule (lo-fi: 0).
"""

from dataclasses import dataclass

import numpy as np

from .actuators import lef_static_deg
from .aero import HIFI_RANGE_DEG, coefficients_flat, fidelity_mask
from .atmosphere import atmos, speed_of_sound_fps
from .dynamics import plant_flat
from .errors import InputError, TrimError
from .params import DEFAULT_PARAMS
from .state import N_STATES, ControlIndex, Controls, State, StateIndex
from .units import DEG2RAD, G_DYNAMICS_FPS2, RAD2DEG

__all__ = ["TrimResult", "trim", "theta_for_gamma", "REFERENCE_TRIM_WEIGHTS"]

#: Weights of the reference trim cost on the 12 state derivatives.
REFERENCE_TRIM_WEIGHTS = np.array([0, 0, 5, 10, 10, 10, 2, 10, 10, 10, 10, 10], float)
# Short names of the layouts (f16_model.state) for the row lists below and the checks.
_S, _C = StateIndex, ControlIndex
# Rows of xdot a trim drives to zero: all six force and moment derivatives (V_dot ...
# r_dot), or, where no row is hi-fi (symmetric lo-fi trims), the longitudinal three.
_FORCE_MOMENT = [_S.vt_fps, _S.alpha_rad, _S.beta_rad, _S.p_rps, _S.q_rps, _S.r_rps]
_LONGITUDINAL = [_S.vt_fps, _S.alpha_rad, _S.q_rps]
# The reference cost's rows: from alt_dot on, or its longitudinal part.
_REFERENCE_ROWS = slice(int(_S.alt_ft), N_STATES)
_REFERENCE_LONGITUDINAL = [_S.alt_ft, _S.theta_rad, _S.vt_fps, _S.alpha_rad, _S.q_rps]
_AILERON_LIMIT_DEG = 21.5
_RUDDER_LIMIT_DEG = 30.0


@dataclass(frozen=True, eq=False)
class TrimResult:
    """Operating points of a batch of trims (every array has the batch shape).

    Attributes
    ----------
    state : State
    controls : Controls
        Thrust, surfaces and the (static-schedule) flap.
    residual : ndarray, batch + (12,)
        State derivatives at the operating point. ``residual[..., StateIndex.alt_ft]``
        (row 2) is the climb rate ``V sin(gamma)``, not an error.
    cost : ndarray
        The reference trim's weighted cost at the point (``alt_dot`` excluded when
        gamma is not zero, since a climb is intended).
    gamma_rad, mach, qbar_psf : ndarray
    hifi : ndarray of bool
        True where the trim used the hi-fi tables.
    success : ndarray of bool
    reason : ndarray of str
        Empty where the trim succeeded, otherwise why not.
    iterations : int
    """

    state: State
    controls: Controls
    residual: np.ndarray
    cost: np.ndarray
    gamma_rad: np.ndarray
    mach: np.ndarray
    qbar_psf: np.ndarray
    hifi: np.ndarray
    success: np.ndarray
    reason: np.ndarray
    iterations: int

    @property
    def max_residual(self):
        """Largest force/moment derivative magnitude per point (V_dot ... r_dot)."""
        return np.abs(self.residual[..., _FORCE_MOMENT]).max(axis=-1)

    def as_xu(self):
        """The operating points as reference input vectors, shape batch + (18,)."""
        return np.concatenate([self.state.to_array(), self.controls.to_array(),
                               self.hifi[..., None].astype(float)], axis=-1)


class _Problem:
    """Flat, fixed data of a batch of trims and the residual of a candidate."""

    def __init__(self, vt, alt, gamma, thrust, hifi, p, method, lateral, balance="bank"):
        self.balance = balance
        self.vt, self.alt, self.gamma, self.thrust = vt, alt, gamma, thrust
        self.hifi, self.p = hifi, p
        self.n = vt.shape[0]
        self.method = method
        self.free_gamma = thrust is not None
        self.lateral = lateral
        mach, qbar, ps, _, _ = atmos(alt, vt)
        self.mach, self.qbar, self.ps = mach, qbar, ps
        # Unknown vector: [thrust lbf | gamma deg, elevator, alpha, (aileron, rudder, phi) deg]
        if method == "reference":
            self.k = 5 if lateral else 3
        else:
            self.k = 6 if lateral else 3

    def subset(self, rows):
        """The same problem restricted to some rows."""
        sub = object.__new__(_Problem)
        sub.__dict__.update(self.__dict__)
        for name in ("vt", "alt", "gamma", "mach", "qbar", "ps"):
            setattr(sub, name, getattr(self, name)[rows])
        if self.thrust is not None:
            sub.thrust = self.thrust[rows]
        if not isinstance(self.hifi, bool):
            sub.hifi = self.hifi[rows]
        sub.p = {k: (v[rows] if np.ndim(v) else v) for k, v in self.p.items()}
        sub.n = rows.size
        return sub

    def unpack(self, z):
        """z (m, k) with m a multiple of n -> full operating point columns."""
        reps = z.shape[0] // self.n
        tile = (lambda a: np.tile(a, reps)) if reps > 1 else (lambda a: a)
        vt, alt = tile(self.vt), tile(self.alt)
        zero = np.zeros(z.shape[0])
        if self.free_gamma:
            thrust, gamma = tile(self.thrust), z[:, 0] * DEG2RAD
        else:
            thrust, gamma = z[:, 0], tile(self.gamma)
        el, alpha = z[:, 1], z[:, 2] * DEG2RAD
        if self.k >= 5:
            ail, rud = z[:, 3], z[:, 4]
        else:
            ail = rud = zero
        # Exact hi-fi trims balance the tables' asymmetric side force either with a bank
        # of a fraction of a degree (beta = 0) or with a small sideslip (phi = 0).
        beta = phi = zero
        if self.k == 6:
            if self.balance == "bank":
                phi = z[:, 5] * DEG2RAD
            else:
                beta = z[:, 5] * DEG2RAD
        theta = theta_for_gamma(alpha, beta, phi, gamma)
        hifi = self.hifi
        if not isinstance(hifi, bool):
            hifi = tile(hifi)
        lef = np.where(hifi, lef_static_deg(z[:, 2], tile(self.qbar), tile(self.ps)), 0.0)
        x = (zero, zero, alt, phi, theta, zero, vt, alpha, beta, zero, zero, zero)
        u = (thrust, el, ail, rud, lef)
        return x, u, hifi, gamma

    def tiled_params(self, reps):
        if reps == 1:
            return self.p
        return {k: (np.tile(v, reps) if np.ndim(v) else v) for k, v in self.p.items()}

    def residual(self, z):
        """Residual vector (m, r) the solver drives down, and the raw xdot (12, m).

        Tables are clamped while iterating; the final point is checked against them.
        """
        x, u, hifi, _ = self.unpack(z)
        xdot = np.array(plant_flat(x, u, hifi, self.tiled_params(z.shape[0] // self.n),
                                   "clamp", None, full=False)["xdot"])
        if self.method == "reference":
            w = np.sqrt(REFERENCE_TRIM_WEIGHTS)
            r = w[:, None] * xdot
            # A climb is intended, not a residual.
            r[_S.alt_ft] = np.where(np.tile(self.gamma_zero(), z.shape[0] // self.n),
                                    r[_S.alt_ft], 0.0)
            r = r[_REFERENCE_ROWS] if self.lateral else r[_REFERENCE_LONGITUDINAL]
        else:
            r = xdot[_FORCE_MOMENT] if self.lateral else xdot[_LONGITUDINAL]
        return r.T, xdot

    def gamma_zero(self):
        if self.free_gamma:
            return np.zeros(self.n, bool)
        return self.gamma == 0.0


def _initial_guess(prob):
    """Lift and drag balance on a coarse alpha scan gives alpha, thrust or gamma."""
    n = prob.n
    alphas = np.arange(-5.0, 40.1, 2.5)
    na = alphas.size
    z = np.zeros((n * na, prob.k))
    z[:, 2] = np.repeat(alphas, n)
    z[:, 0] = 0.0 if prob.free_gamma else 5000.0
    _, u, hifi, _ = prob.unpack(z)
    zero = np.zeros(n * na)
    cx, _, cz, _, _, _ = coefficients_flat(z[:, 2], zero, zero, zero, zero, u[_C.lef_deg],
                                           zero, zero, zero, hifi, "clamp", None)
    qs = np.tile(prob.qbar * prob.p["s_ft2"], na)
    weight = np.broadcast_to(prob.tiled_params(na)["mass_slug"] * G_DYNAMICS_FPS2, (n * na,))
    gamma = np.zeros(n * na) if prob.free_gamma else np.tile(prob.gamma, na)
    lift_margin = (-cz * qs - weight * np.cos(gamma)).reshape(na, n)
    ok = lift_margin >= 0
    first = np.where(ok.any(axis=0), ok.argmax(axis=0), na - 1)
    # Interpolate alpha between the bracketing scan points.
    i1 = np.maximum(first, 1)
    m0 = lift_margin[i1 - 1, np.arange(n)]
    m1 = lift_margin[i1, np.arange(n)]
    frac = np.clip(np.where(m1 != m0, -m0 / np.where(m1 != m0, m1 - m0, 1.0), 1.0), 0.0, 1.0)
    alpha0 = alphas[i1 - 1] + frac * (alphas[i1] - alphas[i1 - 1])
    drag = (-cx * qs).reshape(na, n)[first, np.arange(n)]
    w0 = weight[:n]
    z0 = np.zeros((n, prob.k))
    z0[:, 2] = alpha0
    if prob.free_gamma:
        z0[:, 0] = np.degrees(np.arcsin(np.clip((prob.thrust - drag) / w0, -0.5, 0.5)))
    else:
        z0[:, 0] = np.clip(drag + w0 * np.sin(prob.gamma), 1000.0, 19000.0)
    return z0


def _solve(prob, z, max_iter, tol):
    """Vectorised (Gauss-)Newton with forward-difference Jacobians and backtracking.

    Square systems (exact method) take Newton steps, least-squares ones (reference
    method) Gauss-Newton steps; a step that does not lower the sum of squares is halved
    (up to 10 times), which also carries the iteration across the tables' kinks. Only
    the rows still iterating are evaluated.
    """
    n, k = z.shape
    steps = np.array([1e-2, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6])[:k]
    if prob.free_gamma:
        steps[0] = 1e-6
    # Keep steps physical: at most 10 deg in an angle, 5000 lbf in thrust.
    lim = np.array([5.0 if prob.free_gamma else 5000.0, 10, 10, 10, 10, 5])[:k]
    eye = np.eye(k)
    r, _ = prob.residual(z)
    cost = (r * r).sum(axis=1)
    exact = prob.method == "exact"
    active = np.abs(r).max(axis=1) >= tol if exact else np.ones(n, bool)
    # Difference direction per row: a row sitting on a table breakpoint whose
    # forward-difference step finds no descent retries with backward differences.
    side = np.ones(n)
    it = 0
    for it in range(1, max_iter + 1):
        rows = np.flatnonzero(active)
        if rows.size == 0:
            break
        sub = prob.subset(rows)
        za, ra = z[rows], r[rows]
        m = rows.size
        h = side[rows, None] * steps                                  # (m, k)
        zp = np.concatenate([za + h[:, j:j + 1] * eye[j] for j in range(k)], axis=0)
        rp, _ = sub.residual(zp)
        jac = np.moveaxis((rp.reshape(k, m, -1) - ra[None]) / h.T[:, :, None], 0, -1)
        # Explicit products and sums (not einsum/BLAS, whose paths depend on the batch
        # size) keep every row's result independent of what else is in the batch.
        jtj = (jac[:, :, :, None] * jac[:, :, None, :]).sum(axis=1)
        jtr = (jac * ra[:, :, None]).sum(axis=1)
        # A whisper of damping keeps singular rows (e.g. beyond the tables) solvable.
        jtj += 1e-12 * np.einsum("nkk->nk", jtj)[:, :, None] * eye + 1e-30 * eye
        dz = np.clip(-np.linalg.solve(jtj, jtr[..., None])[..., 0], -lim, lim)
        old = cost[rows]
        accepted = np.zeros(m, bool)
        pending = np.arange(m)
        scale = 1.0
        for _ in range(11):
            zn = za[pending] + scale * dz[pending]
            rn, _ = sub.subset(pending).residual(zn)
            cn = (rn * rn).sum(axis=1)
            ok = cn < old[pending] if not exact else cn <= old[pending]
            acc = pending[ok]
            z[rows[acc]] = zn[ok]
            r[rows[acc]] = rn[ok]
            cost[rows[acc]] = cn[ok]
            accepted[acc] = True
            pending = pending[~ok]
            if pending.size == 0:
                break
            scale *= 0.5
        if exact:
            done = np.abs(r[rows]).max(axis=1) < tol
        else:
            done = old - cost[rows] <= 1e-13 * old + 1e-300
        stuck = ~accepted & (side[rows] < 0)   # no descent either way: a minimum, or stuck
        side[rows[~accepted]] *= -1.0
        active[rows[done | stuck]] = False
    return z, it


def trim(vt_fps=None, alt_ft=0.0, *, mach=None, gamma_deg=0.0, thrust_lbf=None,
         params=None, fidelity="hifi", method="exact", balance="bank", alpha_max_deg=None,
         errors="raise",
         max_iter=60, tol=1e-10):
    """Trim the aircraft in steady, wings-level flight, for a whole batch at once.

    Parameters
    ----------
    vt_fps : array_like, optional
        True airspeed (ft/s). Give either this or ``mach``.
    alt_ft : array_like
        Altitude (ft).
    mach : array_like, optional
        Mach number, converted with the reference atmosphere.
    gamma_deg : array_like
        Flight-path angle (deg, climb positive). Ignored when ``thrust_lbf`` is given.
    thrust_lbf : array_like, optional
        Fixed thrust (lbf); the flight-path angle is then solved for (e.g. idle
        ``params.thrust_idle_lbf`` or maximum ``params.thrust_max_lbf``).
    params : AircraftParams, optional
        Per-row weights and c.g. positions are allowed (array fields).
    fidelity : {'hifi', 'lofi'} or array of flags
    method : {'exact', 'reference'}
        See the module docstring.
    balance : {'bank', 'sideslip'}
        Exact hi-fi trims only: what balances the tables' asymmetric side force, a small
        bank angle with zero sideslip (default) or a small sideslip with the wings exactly
        level (phi = 0, so that ``W cos(theta) = -qbar S Cz`` holds exactly).
    alpha_max_deg : float, optional
        Highest admissible alpha (deg), e.g. a stall limit. Defaults to the table limit
        (45 deg hi-fi, none lo-fi).
    errors : {'raise', 'ignore'}
        ``'raise'``: a :class:`TrimError` naming the failed conditions. ``'ignore'``:
        return them with ``success = False`` and a ``reason``.
    max_iter : int
        Iteration limit of the solver.
    tol : float
        Convergence limit on the largest force/moment derivative (exact method).

    Returns
    -------
    TrimResult
        Arrays of the broadcast shape of all inputs (including per-row params).
    """
    if balance not in ("bank", "sideslip"):
        raise InputError(f"balance must be 'bank' or 'sideslip', got {balance!r}.")
    if method not in ("exact", "reference"):
        raise InputError(f"method must be 'exact' or 'reference', got {method!r}.")
    if errors not in ("raise", "ignore"):
        raise InputError(f"errors must be 'raise' or 'ignore', got {errors!r}.")
    if (vt_fps is None) == (mach is None):
        raise InputError("Give exactly one of vt_fps (ft/s) and mach.")
    params = DEFAULT_PARAMS if params is None else params
    alt = np.asarray(alt_ft, float)
    speed = np.asarray(vt_fps if vt_fps is not None else mach, float)
    gam = np.asarray(gamma_deg, float)
    thr = None if thrust_lbf is None else np.asarray(thrust_lbf, float)
    pshapes = [np.shape(getattr(params, f)) for f in params.batched_fields]
    fid_shape = () if isinstance(fidelity, (str, bool)) else np.shape(fidelity)
    shape = np.broadcast_shapes(alt.shape, speed.shape, gam.shape,
                                () if thr is None else thr.shape, fid_shape, *pshapes)
    flat = lambda a: np.broadcast_to(a, shape).ravel().astype(float)  # noqa: E731
    alt, speed, gam = flat(alt), flat(speed), flat(gam)
    for name, arr in (("alt_ft", alt), ("speed", speed), ("gamma_deg", gam)):
        if np.isnan(arr).any():
            raise InputError(f"trim input {name} contains NaN.")
    vt = speed if vt_fps is not None else speed * speed_of_sound_fps(alt)
    if np.any(vt <= 0):
        raise InputError("trim needs a positive airspeed (vt_fps > 0 or mach > 0).")
    if np.any(np.abs(gam) >= 90):
        raise InputError("gamma_deg must lie in (-90, 90).")
    if thr is not None:
        thr = flat(thr)
        if np.isnan(thr).any():
            raise InputError("trim input thrust_lbf contains NaN.")
    hifi = fidelity_mask(fidelity, shape)
    p = params.broadcast_flat(shape)
    hifi_rows = np.broadcast_to(np.asarray(hifi), alt.shape)
    lateral = bool(np.any(hifi_rows))
    prob = _Problem(vt, alt, gam * DEG2RAD, thr, hifi, p, method, lateral, balance)

    z0 = _initial_guess(prob)
    z, iters = _solve(prob, z0, max_iter, tol)

    # Final evaluation, without clamping, and the verdicts.
    x, u, hifi_f, gamma = prob.unpack(z)
    out = plant_flat(x, u, hifi_f, p, "clamp", None, full=False)
    xdot = np.array(out["xdot"])
    reasons = np.full(prob.n, "", dtype=object)
    fm = np.abs(xdot[_FORCE_MOMENT if lateral else _LONGITUDINAL]).max(axis=0)
    thrust = u[_C.thrust_lbf]
    el, ail, rud = u[_C.elevator_deg], u[_C.aileron_deg], u[_C.rudder_deg]
    phi, beta = x[_S.phi_rad], x[_S.beta_rad]
    alpha_deg = z[:, 2]
    amax = np.where(hifi_rows, HIFI_RANGE_DEG["alpha_deg"][1], np.inf)
    if alpha_max_deg is not None:
        amax = np.minimum(amax, alpha_max_deg)
    amin = np.where(hifi_rows, HIFI_RANGE_DEG["alpha_deg"][0], -np.inf)
    checks = [
        (alpha_deg > amax, lambda i: f"alpha {alpha_deg[i]:.2f} deg above the admissible "
                                     f"{amax[i]:g} deg (below stall speed?)"),
        (alpha_deg < amin, lambda i: f"alpha {alpha_deg[i]:.2f} deg below the table "
                                     f"limit {amin[i]:g} deg"),
        ((thrust < p_val(p, "thrust_idle_lbf", prob.n)) | (thrust > p_val(p, "thrust_max_lbf", prob.n)),
         lambda i: f"thrust {thrust[i]:.0f} lbf outside "
                   f"[{p_val(p, 'thrust_idle_lbf', prob.n)[i]:g}, "
                   f"{p_val(p, 'thrust_max_lbf', prob.n)[i]:g}] lbf"),
        (np.abs(el) > 25.0, lambda i: f"elevator {el[i]:.2f} deg outside [-25, 25] deg"),
        (np.abs(ail) > _AILERON_LIMIT_DEG,
         lambda i: f"aileron {ail[i]:.2f} deg outside [-21.5, 21.5] deg"),
        (np.abs(rud) > _RUDDER_LIMIT_DEG,
         lambda i: f"rudder {rud[i]:.2f} deg outside [-30, 30] deg"),
        (np.abs(phi) * RAD2DEG > 5.0, lambda i: f"bank angle {phi[i] * RAD2DEG:.2f} deg needed to "
                                              "balance the side force exceeds 5 deg"),
        (np.abs(beta) * RAD2DEG > 5.0, lambda i: f"sideslip {beta[i] * RAD2DEG:.2f} deg needed to "
                                               "balance the side force exceeds 5 deg"),
    ]
    if method == "exact":
        checks.append((~(fm < max(tol * 1e3, 1e-7)),
                          lambda i: f"no trim found (largest force/moment derivative "
                                    f"{fm[i]:.3g} after {iters} iterations): the condition "
                                    "is below stall speed or outside the envelope"))
    for bad, msg in checks:
        for i in np.flatnonzero(bad & (reasons == "")):
            reasons[i] = msg(i)
    success = reasons == ""
    w = REFERENCE_TRIM_WEIGHTS.copy()
    wx = w[:, None] * xdot ** 2
    wx[_S.alt_ft] = np.where(prob.gamma_zero(), wx[_S.alt_ft], 0.0)
    result = TrimResult(
        state=State(*[np.reshape(c, shape) for c in x]),
        controls=Controls(*[np.reshape(c, shape) for c in u]),
        residual=xdot.T.reshape(shape + (N_STATES,)),
        cost=wx.sum(axis=0).reshape(shape),
        gamma_rad=gamma.reshape(shape),
        mach=prob.mach.reshape(shape),
        qbar_psf=prob.qbar.reshape(shape),
        hifi=hifi_rows.reshape(shape).copy(),
        success=success.reshape(shape),
        reason=reasons.reshape(shape),
        iterations=iters,
    )
    if errors == "raise" and not success.all():
        failed = np.flatnonzero(~success)
        lines = []
        for i in failed[:5]:
            cond = (f"V = {vt[i]:.1f} ft/s (Mach {prob.mach[i]:.3f}), h = {alt[i]:.0f} ft, "
                    + (f"thrust = {thr[i]:.0f} lbf" if thr is not None
                       else f"gamma = {gam[i]:g} deg")
                    + f", weight = {np.broadcast_to(p['mass_slug'], (prob.n,))[i] * G_DYNAMICS_FPS2:.0f} lbf"
                    + f", xcg = {np.broadcast_to(p['xcg'], (prob.n,))[i]:.3f}")
            idx = np.unravel_index(i, shape) if shape else ()
            lines.append(f"  condition {tuple(int(j) for j in idx)}: {cond}: {reasons[i]}")
        more = f"\n  ... and {failed.size - 5} more" if failed.size > 5 else ""
        raise TrimError(
            f"{failed.size} of {prob.n} trim condition(s) have no trim:\n" + "\n".join(lines)
            + more + "\nPass errors='ignore' to get the others with a success mask.",
            failed, reasons[failed], result)
    return result


def theta_for_gamma(alpha, beta, phi, gamma):
    """Pitch angle giving the flight-path angle gamma (rad) with p = q = r = 0.

    From ``h_dot/V = A sin(theta) - B cos(theta)`` with ``A = cos(beta) cos(alpha)`` and
    ``B = cos(beta) sin(alpha) cos(phi) + sin(beta) sin(phi)``.
    """
    cb = np.cos(beta)
    a = cb * np.cos(alpha)
    b = cb * np.sin(alpha) * np.cos(phi) + np.sin(beta) * np.sin(phi)
    rr = np.hypot(a, b)
    return np.arctan2(b, a) + np.arcsin(np.clip(np.sin(gamma) / rr, -1.0, 1.0))


def p_val(p, name, n):
    """A parameter as an (n,) array."""
    return np.broadcast_to(p[name], (n,))
