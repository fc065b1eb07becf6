"""Batched fixed-step RK4 simulation of the full model with actuators and flap dynamics.

Shapes: ``B`` flights, ``T`` logged samples. Logged arrays are ``(B, T, channels)``
(batch leading, time, channels last); scalar time histories are ``(B, T)``.
"""

import sys
from dataclasses import dataclass

import numpy as np

from .actuators import DEFAULT_ACTUATORS, DEFAULT_LEF, lef_dynamics, lef_static_deg
from .aero import fidelity_mask
from .atmosphere import atmos
from .dynamics import plant_flat
from .errors import AeroModelError, InputError, OutOfTableRangeError
from .params import DEFAULT_PARAMS
from .state import (
    CONTROL_NAMES,
    N_CONTROLS,
    N_SIM_ROWS,
    N_STATES,
    SIM_LEF,
    SIM_LEF_FILTER,
    SIM_PLANT,
    SIM_SURFACES,
    STATE_NAMES,
    SURFACES,
    Coefficients,
    ControlIndex,
    State,
    StateIndex,
)
from .units import RAD2DEG

__all__ = ["SimResult", "simulate", "COMMAND_NAMES", "OUTPUT_CHANNELS"]

#: Commanded inputs, in order: thrust and the three surfaces (the first four controls).
COMMAND_NAMES = CONTROL_NAMES[:SURFACES.stop]
#: Scalar outputs logged per sample, beside states, controls and coefficients.
OUTPUT_CHANNELS = ("nx_g", "ny_g", "nz_g", "mach", "qbar_psf", "ps_psf",
                   "udot_fps2", "vdot_fps2", "wdot_fps2", "ax_fps2", "ay_fps2", "az_fps2")

# Rows of the states the flap laws read, in the augmented state (the plant's first), and
# of a command sample (thrust, the surfaces, the flap with lef='commanded'); plain ints,
# since the right-hand side indexes with them at every RK4 stage.
_ALT, _VT, _ALPHA = int(StateIndex.alt_ft), int(StateIndex.vt_fps), int(StateIndex.alpha_rad)
_THRUST, _LEF_CMD = int(ControlIndex.thrust_lbf), int(ControlIndex.lef_deg)


@dataclass(frozen=True, eq=False)
class SimResult:
    """Time histories of a batch of flights.

    Attributes
    ----------
    t_s : ndarray, shape (T,)
        Log times (s).
    x : ndarray, shape (B, T, 12)
        States, :data:`~f16_model.dynamics.STATE_NAMES` order.
    u_cmd : ndarray, shape (B, T, 5)
        Commanded controls (:data:`~f16_model.dynamics.CONTROL_NAMES` order; the flap
        column is the flap law's command).
    u : ndarray, shape (B, T, 5)
        Actual control positions seen by the plant (after actuators).
    xdot : ndarray, shape (B, T, 12)
        State derivatives; ``xdot[..., 9:12]`` are the angular accelerations at the c.g.
    outputs : dict of str -> ndarray (B, T)
        :data:`OUTPUT_CHANNELS`: load factors, air data, body-velocity derivatives and
        the specific force at the c.g.
    coefficients : Coefficients
        True total coefficients, arrays (B, T).
    fidelity : ndarray of bool, shape (B,)
        True where the flight is hi-fi.
    """

    t_s: np.ndarray
    x: np.ndarray
    u_cmd: np.ndarray
    u: np.ndarray
    xdot: np.ndarray
    outputs: dict
    coefficients: Coefficients
    fidelity: np.ndarray

    def state(self, name):
        """One state's history (B, T) by name, e.g. ``'alpha_rad'``."""
        return self.x[..., STATE_NAMES.index(name)]

    def control(self, name, commanded=False):
        """One control's history (B, T) by name, e.g. ``'elevator_deg'``."""
        arr = self.u_cmd if commanded else self.u
        return arr[..., CONTROL_NAMES.index(name)]

    def frame(self, flight=0):
        """One flight as a :class:`pandas.DataFrame` (columns carry units)."""
        import pandas as pd

        cols = {"t_s": self.t_s}
        for i, n in enumerate(STATE_NAMES):
            cols[n] = self.x[flight, :, i]
        for i, n in enumerate(CONTROL_NAMES):
            cols[n] = self.u[flight, :, i]
            cols[n.replace("_", "_cmd_", 1) if n != "thrust_lbf" else "thrust_cmd_lbf"] = \
                self.u_cmd[flight, :, i]
        for i, n in enumerate(STATE_NAMES):
            cols[f"d_{n}_per_s"] = self.xdot[flight, :, i]
        for k, v in self.outputs.items():
            cols[k] = v[flight]
        for n in Coefficients.names():
            cols[n] = getattr(self.coefficients, n)[flight]
        return pd.DataFrame(cols)


class _Progress:
    """``progress=True``: a bar on a terminal, plain lines every 25 % elsewhere (no ``\\r``
    in log files); a callable is called as ``progress(k, total)`` after each log step."""

    def __init__(self, enabled, total, label="simulate"):
        self.total, self.label, self.last = total, label, -1
        self.call = enabled if callable(enabled) else None
        self.enabled = bool(enabled)
        try:
            self.tty = self.enabled and self.call is None and sys.stderr.isatty()
        except (AttributeError, ValueError):
            self.tty = False
        self.last = -1 if self.tty else 0          # plain lines start at 25 %

    def update(self, k):
        if self.call is not None:
            self.call(k, self.total)
            return
        if not self.enabled:
            return
        pct = int(100 * k / self.total)
        step = 5 if self.tty else 25
        if pct // step != self.last // step or k == self.total:
            self.last = pct
            if self.tty:
                bar = "#" * (pct // 5)
                sys.stderr.write(f"\r{self.label}: [{bar:<20}] {pct:3d}%")
                if k == self.total:
                    sys.stderr.write("\n")
            else:
                sys.stderr.write(f"{self.label}: {pct:3d}% ({k}/{self.total} steps)\n")
            sys.stderr.flush()


def simulate(x0, commands, dt_s=0.01, substeps=2, params=None, fidelity="hifi",
             actuators=DEFAULT_ACTUATORS, lef="dynamic", lef_spec=DEFAULT_LEF,
             out_of_range="raise", progress=False, aero_model=None, hold="zero",
             prescribed=None, external=None, inertia_products=None):
    """Fly a batch of flights with fixed-step RK4.

    Parameters
    ----------
    x0 : State or array_like, shape (B, 12)
        Initial states (e.g. ``trim_result.state``).
    commands : array_like, shape (B, T, 4) or (T, 4); (B, T, 5) or (T, 5) with ``lef='commanded'``
        Commanded thrust (lbf), elevator, aileron, rudder (deg) at the log times
        ``t = k*dt_s`` (and the flap deflection, deg, as a fifth column with
        ``lef='commanded'``), held or interpolated over each log interval as ``hold``
        says. The first sample sets the initial actuator positions (a trimmed start).
    dt_s : float
        Log interval (s); default 0.01 (100 Hz).
    substeps : int
        RK4 steps per log interval (default 2).
    params : AircraftParams, optional
        Per-flight array fields of shape (B,) are allowed.
    fidelity : {'hifi', 'lofi'} or array (B,) of flags
    actuators : ActuatorSet or None
        First-order lags with position and rate limits; ``None`` feeds the commands
        straight to the plant.
    lef : {'dynamic', 'static', 'commanded'} or float
        Hi-fi flap: the dynamic law (lead-lag, lag, rate limit), the static schedule
        evaluated on the current state, the fifth column of ``commands`` (deg, fed
        straight to the plant: e.g. a recorded flap), or a fixed deflection (deg).
        Lo-fi ignores it.
    out_of_range : {'raise', 'clamp'}
        A flight leaving the hi-fi tables raises :class:`OutOfTableRangeError` naming
        the flight and time, unless ``'clamp'``.
    progress : bool or callable
        True: progress on stderr (a bar on a terminal, a line every 25 % otherwise). A
        callable is called as ``progress(k, total)`` after each of the ``total`` log steps.
    aero_model : callable, optional
        Aerodynamic model used instead of the tables, as in
        :func:`~f16_model.dynamics.plant` (it sees flat arrays of the ``B`` flights, or of
        ``B*T`` flight-major samples in the final logging pass). A NaN or inf output
        raises :class:`~f16_model.errors.AeroModelError` naming the flight and time.
    hold : {'zero', 'linear'}
        How the commands act between log samples: ``'zero'`` (default) holds sample k
        over ``[t_k, t_k+1)``; ``'linear'`` interpolates linearly between samples k and
        k+1 at each RK4 stage time (first-order hold: for re-flying *recorded* surface
        positions with ``actuators=None``, which are continuous, not stepped).
    prescribed : dict of str -> array_like (B, T) or (T,), optional
        States (names of :data:`~f16_model.dynamics.STATE_NAMES`) that follow the given
        time histories instead of being integrated: at every RK4 stage the plant sees
        them (interpolated as ``hold`` says) and they are logged as given. This is the
        "measured states as pseudo-inputs" of decoupled model validation (e.g. the
        lateral-directional equations flown with the recorded alpha, airspeed and pitch).
    external : array_like, shape (B, T, 6) or (T, 6), optional
        Other known forces (body axes, lbf) and moments about the c.g. (ft lbf) at the log
        times, acting beside the aerodynamics and the thrust and interpolated as ``hold``
        says: e.g. another aircraft's propeller, logged (thrust then 0). ``None``: the
        F-16's own forces only.
    inertia_products : array_like, shape (B, 2) or (2,), optional
        ``(Ixy, Iyz)`` (slug ft^2) of an aircraft not symmetric about its x-z plane: the
        moment equations are solved with the whole inertia tensor
        ``[[Ix, -Ixy, -Ixz], [-Ixy, Iy, -Iyz], [-Ixz, -Iyz, Iz]]``. ``None``: the F-16's
        (``Ixz`` only, its own formulas).

    Returns
    -------
    SimResult
    """
    x0 = x0.to_array() if isinstance(x0, State) else np.asarray(x0, float)
    x0 = np.atleast_2d(x0)
    if x0.shape[-1] != N_STATES or x0.ndim != 2:
        raise InputError(f"x0 must have shape (B, {N_STATES}), got {x0.shape}.")
    nb = x0.shape[0]
    cmd = np.asarray(commands, float)
    if cmd.ndim == 2:
        cmd = np.broadcast_to(cmd, (nb,) + cmd.shape)
    commanded_lef = isinstance(lef, str) and lef == "commanded"
    ncol = N_CONTROLS if commanded_lef else len(COMMAND_NAMES)
    if cmd.ndim != 3 or cmd.shape[0] != nb or cmd.shape[2] != ncol:
        what = " (lef='commanded': thrust, three surfaces, flap)" if commanded_lef else ""
        raise InputError(f"commands must have shape (B, T, {ncol}) with B = {nb}{what}, "
                         f"got {cmd.shape}.")
    if hold not in ("zero", "linear"):
        raise InputError(f"hold must be 'zero' or 'linear', got {hold!r}.")
    if not np.isfinite(cmd).all() or not np.isfinite(x0).all():
        raise InputError("x0 and commands must be finite (no NaN or inf).")
    if dt_s <= 0 or int(substeps) != substeps or substeps < 1:
        raise InputError("dt_s must be positive and substeps a positive integer.")
    nt = cmd.shape[1]
    pres_idx = []
    if prescribed:
        rows = []
        for name, values in prescribed.items():
            if name not in STATE_NAMES:
                raise InputError(f"prescribed state {name!r} is not a state; valid: "
                                 f"{', '.join(STATE_NAMES)}.")
            v = np.asarray(values, float)
            try:
                v = np.broadcast_to(v, (nb, nt))
            except ValueError:
                raise InputError(f"prescribed {name!r} has shape {v.shape}; it must be "
                                 f"(B, T) = ({nb}, {nt}) or (T,).") from None
            if not np.isfinite(v).all():
                raise InputError(f"prescribed {name!r} must be finite (no NaN or inf).")
            pres_idx.append(STATE_NAMES.index(name))
            rows.append(v)
        cmd = np.concatenate([cmd, np.stack(rows, axis=-1)], axis=-1)
    ext_row = None
    if external is not None:
        v = np.asarray(external, float)
        try:
            v = np.broadcast_to(v, (nb, nt, 6))
        except ValueError:
            raise InputError(f"external has shape {v.shape}; it must be (B, T, 6) = "
                             f"({nb}, {nt}, 6) or (T, 6).") from None
        if not np.isfinite(v).all():
            raise InputError("external must be finite (no NaN or inf).")
        ext_row = cmd.shape[-1]
        cmd = np.concatenate([cmd, v], axis=-1)
    params = DEFAULT_PARAMS if params is None else params
    p = params.broadcast_flat((nb,))
    if inertia_products is not None:
        v = np.asarray(inertia_products, float)
        try:
            v = np.broadcast_to(v, (nb, 2))
        except ValueError:
            raise InputError(f"inertia_products has shape {v.shape}; it must be (B, 2) = "
                             f"({nb}, 2) or (2,).") from None
        if not np.isfinite(v).all():
            raise InputError("inertia_products must be finite (no NaN or inf).")
        p = dict(p, products=(v[:, 0].copy(), v[:, 1].copy()))
    hifi = fidelity_mask(fidelity, (nb,))
    hifi_rows = np.broadcast_to(np.asarray(hifi), (nb,))
    h = dt_s / substeps
    cmd_t = np.ascontiguousarray(np.moveaxis(cmd, 2, 0))   # (ncol + prescribed, B, T)

    if actuators is not None:
        gain, plim, rlim = (a[:, None] for a in actuators.as_arrays())
    dynamic_lef = isinstance(lef, str) and lef == "dynamic"
    if isinstance(lef, str) and lef not in ("dynamic", "static", "commanded"):
        raise InputError(f"lef must be 'dynamic', 'static', 'commanded' or a number, got "
                         f"{lef!r}.")
    lef_mask = hifi_rows.astype(float)

    def static_lef(alt, vt, alpha, mask):
        _, qbar, ps, _, _ = atmos(alt, np.maximum(vt, 0.01))
        return lef_static_deg(alpha * RAD2DEG, qbar, ps) * mask

    def held_flap(y, c, mask):
        """The flap the plant sees when no flap law is integrated (rows as in ``y``)."""
        if commanded_lef:
            return c[_LEF_CMD] * mask
        if lef == "static":
            return static_lef(y[_ALT], y[_VT], y[_ALPHA], mask)
        return y[SIM_LEF]

    # Augmented state: the plant's 12, the surface actuators, the flap and its lead-lag
    # filter state (rows named in f16_model.state: SIM_PLANT ... SIM_LEF_FILTER).
    y = np.zeros((N_SIM_ROWS, nb))
    y[SIM_PLANT] = x0.T
    if pres_idx:
        y[pres_idx] = cmd_t[ncol:ncol + len(pres_idx), :, 0]
    y[SIM_SURFACES] = np.clip(cmd_t[SURFACES, :, 0], -plim, plim) if actuators is not None \
        else cmd_t[SURFACES, :, 0]
    if commanded_lef:
        y[SIM_LEF] = cmd_t[_LEF_CMD, :, 0] * lef_mask
    elif isinstance(lef, str):
        y[SIM_LEF] = static_lef(y[_ALT], y[_VT], y[_ALPHA], lef_mask)
    else:
        y[SIM_LEF] = float(lef) * lef_mask
    y[SIM_LEF_FILTER] = y[_ALPHA] * RAD2DEG

    def rhs(y, c):
        if pres_idx:
            y = y.copy()
            y[pres_idx] = c[ncol:ncol + len(pres_idx)]
        pc = p if ext_row is None else dict(p, external=c[ext_row:ext_row + 6])
        dy = np.empty_like(y)
        if actuators is not None:
            surf = y[SIM_SURFACES]
            dy[SIM_SURFACES] = np.clip(gain * (np.clip(c[SURFACES], -plim, plim) - surf),
                                       -rlim, rlim)
        else:
            surf = c[SURFACES]
            dy[SIM_SURFACES] = 0.0
        if dynamic_lef:
            _, qbar, ps, _, _ = atmos(y[_ALT], np.maximum(y[_VT], 0.01))
            lef_dot, z_dot, _ = lef_dynamics(y[SIM_LEF], y[SIM_LEF_FILTER],
                                             y[_ALPHA] * RAD2DEG, qbar, ps, lef_spec)
            dy[SIM_LEF] = lef_dot * lef_mask
            dy[SIM_LEF_FILTER] = z_dot
            flap = y[SIM_LEF]
        else:
            dy[SIM_LEF] = dy[SIM_LEF_FILTER] = 0.0
            flap = held_flap(y, c, lef_mask)
        out = plant_flat(tuple(y[SIM_PLANT]), (c[_THRUST], *surf, flap), hifi, pc,
                         out_of_range, None, full=False, aero_model=aero_model)
        dy[SIM_PLANT] = out["xdot"]
        return dy

    linear = hold == "linear"
    hist = np.empty((nt, N_SIM_ROWS, nb))
    hist[0] = y
    bar = _Progress(progress, nt - 1)
    k = 0
    try:
        for k in range(nt - 1):
            c = cmd_t[:, :, k]
            if linear:
                slope = cmd_t[:, :, k + 1] - c          # per log interval
            for j in range(substeps):
                if linear:
                    c0, c_mid, c1 = (c + (f / substeps) * slope
                                     for f in (j, j + 0.5, j + 1.0))
                else:
                    c0 = c_mid = c1 = c
                k1 = rhs(y, c0)
                k2 = rhs(y + (0.5 * h) * k1, c_mid)
                k3 = rhs(y + (0.5 * h) * k2, c_mid)
                k4 = rhs(y + h * k3, c1)
                y = y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
            if pres_idx:
                y[pres_idx] = cmd_t[ncol:ncol + len(pres_idx), :, k + 1]
            hist[k + 1] = y
            bar.update(k + 1)
    except OutOfTableRangeError as err:
        flight = err.index[0] if err.index else -1
        raise err.with_context(f"flight {flight} left the tables between t = {k * dt_s:.3f} "
                               f"and {(k + 1) * dt_s:.3f} s", (flight,)) from None
    except AeroModelError as err:
        when = f"between t = {k * dt_s:.3f} and {(k + 1) * dt_s:.3f} s"
        if err.index:
            raise err.with_context(f"flight {err.index[0]} {when}", err.index[:1]) from None
        raise err.with_context(when) from None

    # Outputs of every logged sample in one vectorised evaluation.
    hist = np.moveaxis(hist, 0, -1)                       # (N_SIM_ROWS, B, T)
    flat = hist.reshape(N_SIM_ROWS, -1)
    c_flat = cmd_t[:ncol].reshape(ncol, -1)
    if actuators is not None:
        surf = flat[SIM_SURFACES]
    else:
        surf = c_flat[SURFACES]
    mask_flat = np.repeat(lef_mask, nt)
    flap = flat[SIM_LEF] if dynamic_lef else held_flap(flat, c_flat, mask_flat)
    # Flap command of the dynamic law, logged as the commanded flap.
    if dynamic_lef:
        _, qbar, ps, _, _ = atmos(flat[_ALT], np.maximum(flat[_VT], 0.01))
        flap_cmd = lef_dynamics(flat[SIM_LEF], flat[SIM_LEF_FILTER], flat[_ALPHA] * RAD2DEG,
                                qbar, ps, lef_spec)[2] * mask_flat
    else:
        flap_cmd = flap
    hifi_flat = hifi if isinstance(hifi, bool) else np.repeat(hifi, nt)
    p_flat = {k: (np.repeat(v, nt) if np.ndim(v) else v) for k, v in p.items()
              if k != "products"}
    if "products" in p:
        p_flat["products"] = tuple(np.repeat(v, nt) for v in p["products"])
    if ext_row is not None:
        p_flat["external"] = cmd_t[ext_row:ext_row + 6].reshape(6, -1)
    try:
        out = plant_flat(tuple(flat[SIM_PLANT]), (c_flat[_THRUST], *surf, flap),
                         hifi_flat, p_flat, "clamp", None, full=True, aero_model=aero_model)
    except AeroModelError as err:
        if not err.index:
            raise
        flight, sample = divmod(err.index[0], nt)
        raise err.with_context(f"flight {flight} at t = {sample * dt_s:.3f} s, logging pass",
                               (flight,)) from None
    shape = (nb, nt)
    u = np.stack([c_flat[_THRUST], *surf, flap], axis=-1).reshape(shape + (N_CONTROLS,))
    u_cmd = np.stack([c_flat[_THRUST], *c_flat[SURFACES], flap_cmd],
                     axis=-1).reshape(shape + (N_CONTROLS,))
    return SimResult(
        t_s=np.arange(nt) * dt_s,
        x=np.moveaxis(hist[SIM_PLANT], 0, -1).copy(),
        u_cmd=u_cmd,
        u=u,
        xdot=np.stack(out["xdot"], axis=-1).reshape(shape + (N_STATES,)),
        outputs={k: out[k].reshape(shape) for k in OUTPUT_CHANNELS},
        coefficients=Coefficients(*[c.reshape(shape) for c in out["coefficients"]]),
        fidelity=hifi_rows.copy(),
    )
