"""State and control containers, equations of motion and the reference-compatible kernel.

Shape convention (used throughout the package): samples or time first, channels last,
batches as leading axes. A container's fields are arrays of one common batch shape
(scalars broadcast); its :meth:`to_array` stacks them on a last axis.
"""

from dataclasses import dataclass, fields

import numpy as np

from .aero import hifi_coefficients, lofi_coefficients
from .aero_model import evaluate_aero_model
from .atmosphere import _atmos
from .errors import AeroModelError, InputError, OutOfTableRangeError
from .params import DEFAULT_PARAMS
from .units import G_DYNAMICS_FPS2, G_LOAD_FACTOR_FPS2, RAD2DEG

__all__ = [
    "State", "Controls", "Coefficients", "PlantOutput", "STATE_NAMES", "CONTROL_NAMES",
    "OUTPUT_NAMES", "plant", "aero_coefficients", "nlplant", "fidelity_mask",
]


class _Vector:
    """Mixin: a frozen dataclass of equally shaped arrays, stackable on a last axis."""

    @classmethod
    def names(cls):
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_array(cls, arr):
        """Build from an array whose last axis holds the fields in order."""
        arr = np.asarray(arr, dtype=float)
        n = len(fields(cls))
        if arr.shape[-1:] != (n,):
            raise InputError(f"{cls.__name__}.from_array needs a last axis of {n}, got "
                             f"shape {arr.shape}.")
        return cls(*np.moveaxis(arr, -1, 0))

    def to_array(self):
        """Stack the fields on a new last axis: shape ``batch + (n_fields,)``."""
        vals = np.broadcast_arrays(*[np.asarray(getattr(self, n), float) for n in self.names()])
        return np.stack(vals, axis=-1)

    @property
    def shape(self):
        return np.broadcast_shapes(*[np.shape(getattr(self, n)) for n in self.names()])

    def __getitem__(self, key):
        arr = self.to_array()
        return type(self).from_array(arr[key])

    def replace(self, **changes):
        from dataclasses import replace
        return replace(self, **changes)


@dataclass(frozen=True, eq=False)
class State(_Vector):
    """The 12 states of the plant (order of the reference state vector)."""

    npos_ft: np.ndarray = 0.0
    epos_ft: np.ndarray = 0.0
    alt_ft: np.ndarray = 0.0
    phi_rad: np.ndarray = 0.0
    theta_rad: np.ndarray = 0.0
    psi_rad: np.ndarray = 0.0
    vt_fps: np.ndarray = 500.0
    alpha_rad: np.ndarray = 0.0
    beta_rad: np.ndarray = 0.0
    p_rps: np.ndarray = 0.0
    q_rps: np.ndarray = 0.0
    r_rps: np.ndarray = 0.0


@dataclass(frozen=True, eq=False)
class Controls(_Vector):
    """Control inputs of the plant: thrust and surface deflections (lef is an input)."""

    thrust_lbf: np.ndarray = 0.0
    elevator_deg: np.ndarray = 0.0
    aileron_deg: np.ndarray = 0.0
    rudder_deg: np.ndarray = 0.0
    lef_deg: np.ndarray = 0.0


@dataclass(frozen=True, eq=False)
class Coefficients(_Vector):
    """Total aerodynamic coefficients; ``cm`` and ``cn`` about the c.g.

    ``cm_ref`` and ``cn_ref`` are the same moments about the reference point
    ``xcg_ref``: ``cm = cm_ref + cz*(xcg_ref - xcg)`` and
    ``cn = cn_ref - cy*(xcg_ref - xcg)*cbar/b``.
    """

    cx: np.ndarray
    cy: np.ndarray
    cz: np.ndarray
    cl: np.ndarray
    cm: np.ndarray
    cn: np.ndarray
    cm_ref: np.ndarray
    cn_ref: np.ndarray


STATE_NAMES = State.names()
CONTROL_NAMES = Controls.names()
OUTPUT_NAMES = ("nx_g", "ny_g", "nz_g", "mach", "qbar_psf", "ps_psf")


@dataclass(frozen=True, eq=False)
class PlantOutput:
    """Everything one plant evaluation yields (all arrays of the batch shape).

    Attributes
    ----------
    xdot : ndarray, shape batch + (12,)
        State derivatives, in :data:`STATE_NAMES` order, per second.
    nx_g, ny_g, nz_g : ndarray
        Load factors (g) as the reference defines them (``grav = 32.174``).
    mach, qbar_psf, ps_psf : ndarray
    udot_fps2, vdot_fps2, wdot_fps2 : ndarray
        Time derivatives of the body velocity components (ft/s^2).
    ax_fps2, ay_fps2, az_fps2 : ndarray
        Specific force at the c.g. (aerodynamic plus thrust force over mass, ft/s^2):
        what an ideal accelerometer at the c.g. measures.
    coefficients : Coefficients
    """

    xdot: np.ndarray
    nx_g: np.ndarray
    ny_g: np.ndarray
    nz_g: np.ndarray
    mach: np.ndarray
    qbar_psf: np.ndarray
    ps_psf: np.ndarray
    udot_fps2: np.ndarray
    vdot_fps2: np.ndarray
    wdot_fps2: np.ndarray
    ax_fps2: np.ndarray
    ay_fps2: np.ndarray
    az_fps2: np.ndarray
    coefficients: Coefficients


def fidelity_mask(fidelity, shape):
    """Normalise a fidelity argument to a boolean array (True = hi-fi) or a bool.

    ``'hifi'``/``'lofi'`` give a Python bool; an array of booleans or of 1/0 flags
    is broadcast to ``shape``.
    """
    if isinstance(fidelity, str):
        if fidelity not in ("hifi", "lofi"):
            raise InputError(f"fidelity must be 'hifi', 'lofi' or an array of flags, got {fidelity!r}.")
        return fidelity == "hifi"
    if isinstance(fidelity, (bool, np.bool_)):
        return bool(fidelity)
    flags = np.asarray(fidelity)
    if flags.dtype != bool:
        flags = np.trunc(flags.astype(float))
        if not np.isin(flags, (0.0, 1.0)).all():
            raise InputError("fi_flag must be 1 (hi-fi) or 0 (lo-fi); the reference "
                             "model is undefined for any other value.")
        flags = flags == 1.0
    try:
        return np.broadcast_to(flags, shape).ravel()
    except ValueError:
        raise InputError(f"fidelity flags of shape {flags.shape} do not broadcast to the "
                         f"batch shape {shape}.") from None


def _coefficients_flat(alpha_deg, beta_deg, el, ail, rud, lef, phat, qhat, rhat, hifi,
                       out_of_range, data_dir):
    """Reference-point coefficients for flat arrays; hifi is a bool or a bool mask."""
    if hifi is True:
        return hifi_coefficients(alpha_deg, beta_deg, el, ail, rud, lef, phat, qhat, rhat,
                                 out_of_range, data_dir)
    if hifi is False:
        return lofi_coefficients(alpha_deg, beta_deg, el, ail, rud, phat, qhat, rhat,
                                 out_of_range, data_dir)
    out = np.empty((6, alpha_deg.shape[0]))
    for mask, is_hifi in ((hifi, True), (~hifi, False)):
        rows = np.flatnonzero(mask)
        if rows.size == 0:
            continue
        args = [v[rows] for v in (alpha_deg, beta_deg, el, ail, rud)]
        rates = [v[rows] for v in (phat, qhat, rhat)]
        try:
            if is_hifi:
                out[:, rows] = hifi_coefficients(*args, lef[rows], *rates,
                                                 out_of_range, data_dir)
            else:
                out[:, rows] = lofi_coefficients(*args, *rates, out_of_range, data_dir)
        except OutOfTableRangeError as err:
            raise err.with_context(err.context, (rows[err.index[0]],)) from None
    return tuple(out)


def _evaluate(x, u, hifi, p, out_of_range="raise", data_dir=None, full=True,
              aero_model=None):
    """The plant on flat arrays.

    x : 12 arrays (n,), u : 5 arrays (n,), hifi : bool or (n,) mask,
    p : dict from :meth:`AircraftParams.broadcast_flat`; aero_model : None (tables) or
    a callable (see :mod:`f16_model.aero_model`).
    Returns a dict of flat arrays (derivatives as ``xdot``, shape (12, n)).
    """
    _, _, alt, phi, theta, psi, vt_raw, alpha, beta, pr, qr, rr = x
    thrust, el, ail, rud, lef = u
    vt = np.maximum(vt_raw, 0.01)
    mach, qbar, ps, _, _ = _atmos(alt, vt)

    b_ft, cbar = p["b_ft"], p["cbar_ft"]
    if aero_model is None:
        half_v = 0.5 / vt
        cx, cy, cz, cl, cm_ref, cn_ref = _coefficients_flat(
            alpha * RAD2DEG, beta * RAD2DEG, el, ail, rud, lef,
            pr * (b_ft * half_v), qr * (cbar * half_v), rr * (b_ft * half_v),
            hifi, out_of_range, data_dir)
    else:
        cx, cy, cz, cl, cm_ref, cn_ref = evaluate_aero_model(
            aero_model, x, u, hifi, p, out_of_range, data_dir, mach, qbar)
    dx = p["xcg_ref"] - p["xcg"]
    cm = cm_ref + cz * dx
    cn = cn_ref - cy * dx * (cbar / b_ft)

    g = G_DYNAMICS_FPS2
    m = p["mass_slug"]
    sa, ca = np.sin(alpha), np.cos(alpha)
    sb, cb = np.sin(beta), np.cos(beta)
    sphi, cphi = np.sin(phi), np.cos(phi)
    sth, cth = np.sin(theta), np.cos(theta)
    spsi, cpsi = np.sin(psi), np.cos(psi)
    ub = vt * ca * cb
    vb = vt * sb
    wb = vt * sa * cb

    npos_dot = (ub * cth * cpsi + vb * (sphi * cpsi * sth - cphi * spsi)
                + wb * (cphi * sth * cpsi + sphi * spsi))
    epos_dot = (ub * cth * spsi + vb * (sphi * spsi * sth + cphi * cpsi)
                + wb * (cphi * sth * spsi - sphi * cpsi))
    alt_dot = ub * sth - vb * sphi * cth - wb * cphi * cth
    qs_r = qr * sphi + rr * cphi
    phi_dot = pr + (sth / cth) * qs_r
    theta_dot = qr * cphi - rr * sphi
    psi_dot = qs_r / cth

    qS = qbar * p["s_ft2"]
    qS_m = qS / m
    ax = qS_m * cx + thrust / m
    ay = qS_m * cy
    az = qS_m * cz
    gcth = g * cth
    udot = rr * vb - qr * wb - g * sth + ax
    vdot = pr * wb - rr * ub + gcth * sphi + ay
    wdot = qr * ub - pr * vb + gcth * cphi + az
    vt_dot = (ub * udot + vb * vdot + wb * wdot) / vt
    alpha_dot = (ub * wdot - wb * udot) / (ub * ub + wb * wb)
    beta_dot = (vdot * vt - vb * vt_dot) / (vt * vt * cb)

    jx, jy, jz, jxz = p["jx_slugft2"], p["jy_slugft2"], p["jz_slugft2"], p["jxz_slugft2"]
    heng = p["heng_slugft2ps"]
    roll = cl * qS * b_ft
    pitch = cm * qS * cbar
    yaw = cn * qS * b_ft
    den = jx * jz - jxz * jxz
    pq, qr_, pr_ = pr * qr, qr * rr, pr * rr
    p_dot = (jz * roll + jxz * yaw - (jz * (jz - jy) + jxz * jxz) * qr_
             + jxz * (jx - jy + jz) * pq + jxz * qr * heng) / den
    q_dot = (pitch + (jz - jx) * pr_ - jxz * (pr * pr - rr * rr) - rr * heng) / jy
    r_dot = (jx * yaw + jxz * roll + (jx * (jx - jy) + jxz * jxz) * pq
             - jxz * (jx - jy + jz) * qr_ + jx * qr * heng) / den

    xdot = (npos_dot, epos_dot, alt_dot, phi_dot, theta_dot, psi_dot,
            vt_dot, alpha_dot, beta_dot, p_dot, q_dot, r_dot)
    out = {"xdot": xdot}
    if not full:
        return out
    # Load factors: body accelerations rebuilt from the wind-axis rates with the raw V.
    udot_r = vt_dot * ca * cb - vt_raw * sa * cb * alpha_dot - vt_raw * ca * sb * beta_dot
    vdot_r = vt_dot * sb + vt_raw * cb * beta_dot
    wdot_r = vt_dot * sa * cb + vt_raw * ca * cb * alpha_dot - vt_raw * sa * sb * beta_dot
    grav = G_LOAD_FACTOR_FPS2
    out.update(
        nx_g=(udot_r + qr * wb - rr * vb) / grav + sth,
        ny_g=(vdot_r + rr * ub - pr * wb) / grav - cth * sphi,
        nz_g=-(wdot_r + pr * vb - qr * ub) / grav + cth * cphi,
        mach=mach, qbar_psf=qbar, ps_psf=ps,
        udot_fps2=udot, vdot_fps2=vdot, wdot_fps2=wdot,
        ax_fps2=ax, ay_fps2=ay, az_fps2=az,
        coefficients=(cx, cy, cz, cl, cm, cn, cm_ref, cn_ref),
    )
    return out


def _flatten(state, controls, params, fidelity):
    shape = np.broadcast_shapes(state.shape, controls.shape)
    x = [np.broadcast_to(np.asarray(getattr(state, n), float), shape).ravel()
         for n in STATE_NAMES]
    u = [np.broadcast_to(np.asarray(getattr(controls, n), float), shape).ravel()
         for n in CONTROL_NAMES]
    params = DEFAULT_PARAMS if params is None else params
    return shape, x, u, fidelity_mask(fidelity, shape), params.broadcast_flat(shape)


def _reraise(err, shape):
    """Map a flat batch index in an error back to the caller's batch shape."""
    if isinstance(err, (OutOfTableRangeError, AeroModelError)) and err.index and shape:
        idx = np.unravel_index(err.index[0], shape)
        return err.with_context(err.context, idx)
    return err


def plant(state, controls, params=None, fidelity="hifi", out_of_range="raise",
          data_dir=None, aero_model=None):
    """Evaluate the nonlinear F-16: derivatives, load factors, air data, coefficients.

    Parameters
    ----------
    state : State
        Arrays of one batch shape (scalars broadcast).
    controls : Controls
    params : AircraftParams, optional
        Defaults to the reference model's; fields may be per-row arrays.
    fidelity : {'hifi', 'lofi'} or array of bool / 0-1 flags
        Mixed batches are allowed.
    out_of_range : {'raise', 'clamp'}
        Hi-fi queries outside the tables raise :class:`OutOfTableRangeError` unless
        ``'clamp'`` is given.
    data_dir : path, optional
        Aerodynamic data folder (see :mod:`f16_model.data`).
    aero_model : callable, optional
        ``aero_model(state, controls, ctx) -> (n, 6)`` body-axis coefficients
        ``(cx, cy, cz, cl, cm_ref, cn_ref)`` about ``xcg_ref``, used instead of the
        tables (see :mod:`f16_model.aero_model` and ``docs/aero-model.md``). None: the
        tables. A bad output raises :class:`~f16_model.errors.AeroModelError`.

    Returns
    -------
    PlantOutput
    """
    shape, x, u, hifi, p = _flatten(state, controls, params, fidelity)
    try:
        o = _evaluate(x, u, hifi, p, out_of_range, data_dir, aero_model=aero_model)
    except (OutOfTableRangeError, AeroModelError) as err:
        raise _reraise(err, shape) from None
    rs = lambda a: np.reshape(a, shape)  # noqa: E731
    return PlantOutput(
        xdot=np.stack(o["xdot"], axis=-1).reshape(shape + (12,)),
        coefficients=Coefficients(*[rs(c) for c in o["coefficients"]]),
        **{k: rs(o[k]) for k in ("nx_g", "ny_g", "nz_g", "mach", "qbar_psf", "ps_psf",
                                 "udot_fps2", "vdot_fps2", "wdot_fps2",
                                 "ax_fps2", "ay_fps2", "az_fps2")},
    )


def aero_coefficients(state, controls, params=None, fidelity="hifi", out_of_range="raise",
                      data_dir=None, aero_model=None):
    """The total coefficients (Cx, Cy, Cz, Cl, Cm, Cn) the plant uses, as truth for scoring.

    Same arguments as :func:`plant`; returns :class:`Coefficients` of the batch shape.
    Moments ``cm``, ``cn`` are about the c.g. ``params.xcg``.
    """
    return plant(state, controls, params, fidelity, out_of_range, data_dir,
                 aero_model).coefficients


def nlplant(xu, params=None, out_of_range="raise", data_dir=None, aero_model=None):
    """Reference-compatible kernel: ``(..., 18)`` inputs to ``(..., 18)`` outputs.

    Parameters
    ----------
    xu : array_like, shape (..., 18)
        12 states (npos, epos, alt ft; phi, theta, psi rad; V ft/s; alpha, beta rad;
        p, q, r rad/s), then thrust (lbf), elevator, aileron, rudder, lef (deg) and
        fi_flag (1 hi-fi, 0 lo-fi; truncated to an integer; mixed values allowed).
    aero_model : callable, optional
        Used instead of the tables, as in :func:`plant` (it sees the fi_flag as
        ``ctx.hifi``).

    Returns
    -------
    ndarray, shape (..., 18)
        The 12 state derivatives, then Nx, Ny, Nz (g), Mach, qbar, ps (lbf/ft^2).
    """
    xu = np.asarray(xu, dtype=float)
    if xu.shape[-1:] != (18,):
        raise InputError(f"nlplant needs an array whose last axis has 18 entries, got "
                         f"shape {xu.shape}.")
    shape = xu.shape[:-1]
    # One transposing copy makes every column contiguous for the kernel.
    # One transposing copy makes every column contiguous: faster than strided columns.
    cols = np.ascontiguousarray(xu.reshape(-1, 18).T)
    flags = cols[17]
    if np.all(flags == 1.0):
        hifi = True
    elif np.all(flags == 0.0):
        hifi = False
    else:
        hifi = fidelity_mask(flags, flags.shape)
    p = (DEFAULT_PARAMS if params is None else params).broadcast_flat(shape)
    try:
        o = _evaluate(tuple(cols[:12]), tuple(cols[12:17]), hifi, p, out_of_range, data_dir,
                      aero_model=aero_model)
    except (OutOfTableRangeError, AeroModelError) as err:
        raise _reraise(err, shape) from None
    res = np.empty((18, cols.shape[1]))
    res[:12] = o["xdot"]
    for i, k in enumerate(("nx_g", "ny_g", "nz_g", "mach", "qbar_psf", "ps_psf")):
        res[12 + i] = o[k]
    return res.T.reshape(shape + (18,))
