"""Equations of motion, the plant on flat arrays and the reference-compatible kernel.

The containers (:class:`State`, :class:`Controls`, :class:`Coefficients`) and the
vector layouts live in :mod:`f16_model.state`; they are re-exported here, where they
have always been importable from. Shape convention: see :mod:`f16_model.state`.
"""

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from .aero import (
    LOFI_WORK_ROWS,
    coefficients_flat,
    fidelity_mask,
    hifi_point,
    lofi_kernel,
    lofi_point,
    packed_hifi_tables,
    packed_lofi_tables,
)
from .aero_model import evaluate_aero_model, solve_alpha_dot
from .atmosphere import TROPOPAUSE_FT
from .errors import AeroModelError, InputError, OutOfTableRangeError
from .params import DEFAULT_PARAMS
from .state import (
    CONTROL_NAMES,
    N_STATES,
    N_XU,
    OUTPUT_NAMES,
    STATE_NAMES,
    XU_CONTROLS,
    XU_FI_FLAG,
    XU_STATES,
    Coefficients,
    Controls,
    OutputIndex,
    State,
    StateIndex,
)
from .units import G_DYNAMICS_FPS2, G_LOAD_FACTOR_FPS2, RAD2DEG

__all__ = [
    "State", "Controls", "Coefficients", "PlantOutput", "STATE_NAMES", "CONTROL_NAMES",
    "OUTPUT_NAMES", "plant", "plant_flat", "aero_coefficients", "nlplant", "fidelity_mask",
]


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


def _air_data(alt, vt, mach, qbar, ps, work):
    """:func:`~f16_model.atmosphere.atmos` on flat arrays, into ``mach``, ``qbar``, ``ps``.

    The same operations in the same order (bit-identical); ``work``: 3 scratch rows.
    """
    tfac = np.multiply(alt, 0.703e-5, out=work[0])
    np.subtract(1.0, tfac, out=tfac)
    temp = np.multiply(tfac, 519.0, out=work[1])
    np.copyto(temp, 390.0, where=np.greater_equal(alt, TROPOPAUSE_FT))
    rho = np.power(tfac, 4.14, out=tfac)
    rho *= 2.377e-3
    s = np.multiply(temp, 1.4 * 1716.3, out=work[2])
    np.sqrt(s, out=s)
    np.divide(vt, s, out=mach)
    np.multiply(rho, 0.5, out=qbar)
    qbar *= vt
    qbar *= vt
    np.multiply(rho, 1715.0, out=ps)
    ps *= temp
    if not ps.all():
        np.copyto(ps, 1715.0, where=ps == 0.0)


# plant_flat's result rows by name (the states' derivatives, then OUTPUT_NAMES), as
# plain ints: an enum member lookup costs more than the row view it selects, and the
# kernel runs at every RK4 stage of a simulation.
_ROW = SimpleNamespace(**{i.name: int(i) for i in (*StateIndex, *OutputIndex)})

# Scratch rows of plant_flat: 0 V, then 1-5 the aerodynamic inputs and the lo-fi
# kernel's rows; once the coefficients are known, 1-31 the equations of motion.
_EVAL_ROWS_EOM = 32
_EVAL_ROWS_LOFI = max(6 + LOFI_WORK_ROWS, _EVAL_ROWS_EOM)


def _full_tensor_rates(res, moments, p, q, r, jx, jy, jz, jxz, heng, products):
    """Angular accelerations with the whole inertia tensor: ``J w_dot = M - w x (J w +
    h_eng)``, ``J = [[Ix, -Ixy, -Ixz], [-Ixy, Iy, -Iyz], [-Ixz, -Iyz, Iz]]``, written
    into the rate rows of ``res`` (an aircraft that is not symmetric about x-z)."""
    jxy, jyz = products
    n = moments.shape[0]
    j = np.empty((n, 3, 3))
    j[:, 0, 0], j[:, 1, 1], j[:, 2, 2] = jx, jy, jz
    j[:, 0, 1] = j[:, 1, 0] = -np.broadcast_to(jxy, (n,))
    j[:, 0, 2] = j[:, 2, 0] = -np.broadcast_to(jxz, (n,))
    j[:, 1, 2] = j[:, 2, 1] = -np.broadcast_to(jyz, (n,))
    w = np.stack([np.broadcast_to(p, (n,)), np.broadcast_to(q, (n,)),
                  np.broadcast_to(r, (n,))], axis=-1)
    h = np.einsum("nij,nj->ni", j, w)
    h[:, 0] += heng
    rhs = moments - np.cross(w, h)
    w_dot = np.linalg.solve(j, rhs[..., None])[..., 0]
    res[_ROW.p_rps], res[_ROW.q_rps], res[_ROW.r_rps] = w_dot.T


def _aero_at_alpha_dot(aero_model, x, u, hifi, p, out_of_range, data_dir, mach, qbar, vt):
    """The coefficients of a model that reads alpha-dot (``uses_alpha_dot``), evaluated
    at the alpha-dot they give (:func:`~f16_model.aero_model.solve_alpha_dot`).

    The alpha-dot of given coefficients is :func:`plant_flat`'s, from the body-axis x
    and z accelerations: ``(ub*wdot - wb*udot)/(ub^2 + wb^2)``, ``vt`` floored as there.
    """
    _, _, _, phi, theta, _, _, alpha, beta, pr, qr, rr = x
    thrust = u[0]
    cb = np.cos(beta)
    ub, vb, wb = vt * np.cos(alpha) * cb, vt * np.sin(beta), vt * np.sin(alpha) * cb
    m = p["mass_slug"]
    g = G_DYNAMICS_FPS2
    qs_m = qbar * p["s_ft2"] / m
    udot0 = rr * vb - qr * wb - np.sin(theta) * g + thrust / m
    wdot0 = qr * ub - pr * vb + np.cos(theta) * g * np.cos(phi)
    ext = p.get("external")
    if ext is not None:
        udot0 = udot0 + ext[0] / m
        wdot0 = wdot0 + ext[2] / m
    den = ub * ub + wb * wb

    def alpha_dot_of(c):
        return (ub * (wdot0 + qs_m * c[2]) - wb * (udot0 + qs_m * c[0])) / den

    def evaluate(a):
        return evaluate_aero_model(aero_model, x, u, hifi, p, out_of_range, data_dir, mach,
                                   qbar, alpha_dot=a)

    return solve_alpha_dot(evaluate, alpha_dot_of, np.shape(alpha)[0])[1]


def plant_flat(x, u, hifi, p, out_of_range="raise", data_dir=None, full=True,
               aero_model=None, res=None, extras=True):
    """The plant on flat arrays: the kernel behind :func:`plant`, ``nlplant``, trim and
    simulation.

    Parameters
    ----------
    x : sequence of 12 ndarray, shape (n,)
        The states, in :data:`STATE_NAMES` order.
    u : sequence of 5 ndarray, shape (n,)
        The controls, in :data:`CONTROL_NAMES` order.
    hifi : bool or ndarray of bool, shape (n,)
        :func:`fidelity_mask`'s result.
    p : dict
        :meth:`AircraftParams.broadcast_flat` of the batch; an ``'external'`` entry, an
        array (6, n), adds other known forces (body axes, lbf) and moments about the
        c.g. (ft lbf) to the aerodynamic and thrust ones (e.g. a propeller's whole
        forces and moments, :func:`~f16_model.simulate.simulate`'s ``external``); a
        ``'products'`` entry ``(Ixy, Iyz)`` (slug ft^2) solves the moment equations with
        the whole inertia tensor (another aircraft's; the F-16 has only ``Ixz``).
    out_of_range : {'raise', 'clamp'}
    data_dir : path, optional
    full : bool
        False: the derivatives only (``xdot``).
    aero_model : callable, optional
        None (tables) or a callable (see :mod:`f16_model.aero_model`). One with a true
        ``uses_alpha_dot`` attribute reads ``ctx.alpha_dot_rps`` and is evaluated at
        the alpha-dot its coefficients give (:func:`_aero_at_alpha_dot`).
    res : ndarray, shape (18, n), optional
        Where the results go, rows as :func:`nlplant`'s outputs
        (:class:`~f16_model.state.OutputIndex`).
    extras : bool
        False leaves the body accelerations, specific forces and coefficients out of a
        ``full`` result.

    Returns
    -------
    dict of str -> ndarray
        Flat arrays: ``xdot`` (12, n) (rows of ``res``) and, when ``full``, the
        :data:`OUTPUT_NAMES` and (``extras``) the :class:`PlantOutput` fields, with
        ``coefficients`` a tuple of the eight :class:`Coefficients` rows. Inputs are
        never written to.

    Notes
    -----
    The arithmetic is :func:`_evaluate_point`'s (the reference model's expressions),
    evaluated in place: every product and sum is the same, in the same order. The
    temporaries are rows of one scratch block (one allocation, reused rows: fewer
    cache misses, and no heap growth and trimming, hence no page faults, per call).
    """
    _, _, alt, phi, theta, psi, vt_raw, alpha, beta, pr, qr, rr = x
    thrust, el, ail, rud, lef = u
    mul, sub, div = np.multiply, np.subtract, np.divide
    shape = np.broadcast(alt, phi, theta, psi, vt_raw, alpha, beta, pr, qr, rr,
                         thrust).shape
    if res is None:
        res = np.empty((N_XU,) + shape)
    lofi = hifi is False and aero_model is None
    rows = _EVAL_ROWS_LOFI if lofi else _EVAL_ROWS_EOM
    # ext: body accelerations, specific forces, cm, cn and the six table coefficients;
    # a block of their own when returned (full and extras), else scratch rows.
    keep = full and extras
    work = np.empty((rows + (0 if keep else 14),) + shape)
    ext = np.empty((14,) + shape) if keep else work[rows:]
    # V = max(V_raw, 0.01); where no row needs the floor V is V_raw itself, and the
    # products V*sin(alpha), V*cos(alpha) double as V_raw*sin(alpha), V_raw*cos(alpha).
    floored = not vt_raw.min() >= 0.01
    vt = np.maximum(vt_raw, 0.01, out=work[0]) if floored else vt_raw
    mach, qbar, ps = res[_ROW.mach], res[_ROW.qbar_psf], res[_ROW.ps_psf]
    _air_data(alt, vt, mach, qbar, ps, work[1:4])

    b_ft, cbar = p["b_ft"], p["cbar_ft"]
    if aero_model is None:
        half_v = div(0.5, vt, out=work[1])
        hb = mul(half_v, b_ft, out=work[2])
        hc = mul(half_v, cbar, out=half_v)
        phat = mul(pr, hb, out=work[3])
        rhat = mul(rr, hb, out=hb)
        qhat = mul(qr, hc, out=hc)
        alpha_deg = mul(alpha, RAD2DEG, out=work[4])
        beta_deg = mul(beta, RAD2DEG, out=work[5])
        if lofi:
            cx, cy, cz, cl, cm_ref, cn_ref = lofi_kernel(
                alpha_deg, beta_deg, el, ail, rud, phat, qhat, rhat, out_of_range,
                data_dir, ext[8:14], work[6:_EVAL_ROWS_LOFI])
        else:
            cx, cy, cz, cl, cm_ref, cn_ref = coefficients_flat(
                alpha_deg, beta_deg, el, ail, rud, lef, phat, qhat, rhat,
                hifi, out_of_range, data_dir)
    elif getattr(aero_model, "uses_alpha_dot", False):
        cx, cy, cz, cl, cm_ref, cn_ref = _aero_at_alpha_dot(
            aero_model, x, u, hifi, p, out_of_range, data_dir, mach, qbar, vt)
    else:
        cx, cy, cz, cl, cm_ref, cn_ref = evaluate_aero_model(
            aero_model, x, u, hifi, p, out_of_range, data_dir, mach, qbar)
    (sa, ca, sb, cb, sphi, cphi, sth, cth, spsi, cpsi,
     ub, vb, wb, t, uc, sc, ss, cs, cc, ct,
     qS, qS_m, qu, pv, d, roll, pitch, pq, qr_, vc, vs) = work[1:_EVAL_ROWS_EOM]
    udot, vdot, wdot, ax, ay, az, cm, cn = ext[:8]
    dx = p["xcg_ref"] - p["xcg"]
    mul(cz, dx, out=cm)
    cm += cm_ref
    mul(cy, dx, out=cn)
    cn *= cbar / b_ft
    sub(cn_ref, cn, out=cn)

    g = G_DYNAMICS_FPS2
    m = p["mass_slug"]
    np.sin(alpha, out=sa)
    np.cos(alpha, out=ca)
    np.sin(beta, out=sb)
    np.cos(beta, out=cb)
    np.sin(phi, out=sphi)
    np.cos(phi, out=cphi)
    np.sin(theta, out=sth)
    np.cos(theta, out=cth)
    np.sin(psi, out=spsi)
    np.cos(psi, out=cpsi)
    mul(vt, ca, out=vc)
    mul(vc, cb, out=ub)                           # vt*ca*cb
    mul(vt, sb, out=vb)
    mul(vt, sa, out=vs)
    mul(vs, cb, out=wb)                           # vt*sa*cb

    # Navigation: shared products of the direction cosines.
    mul(ub, cth, out=uc)
    mul(sphi, cpsi, out=sc)
    mul(sphi, spsi, out=ss)
    mul(cphi, spsi, out=cs)
    mul(cphi, cpsi, out=cc)
    mul(cphi, sth, out=ct)
    npos_dot = mul(uc, cpsi, out=res[_ROW.npos_ft])  # ub*cth*cpsi
    mul(sc, sth, out=t)
    t -= cs
    t *= vb                                       # + vb*(sphi*cpsi*sth - cphi*spsi)
    npos_dot += t
    mul(ct, cpsi, out=t)
    t += ss
    t *= wb                                       # + wb*(cphi*sth*cpsi + sphi*spsi)
    npos_dot += t
    epos_dot = mul(uc, spsi, out=res[_ROW.epos_ft])  # ub*cth*spsi
    mul(ss, sth, out=t)
    t += cc
    t *= vb                                       # + vb*(sphi*spsi*sth + cphi*cpsi)
    epos_dot += t
    mul(ct, spsi, out=t)
    t -= sc
    t *= wb                                       # + wb*(cphi*sth*spsi - sphi*cpsi)
    epos_dot += t
    alt_dot = mul(ub, sth, out=res[_ROW.alt_ft])  # ub*sth - vb*sphi*cth - wb*cphi*cth
    mul(vb, sphi, out=t)
    t *= cth
    alt_dot -= t
    mul(wb, cphi, out=t)
    t *= cth
    alt_dot -= t
    qs_r = mul(qr, sphi, out=uc)                  # qr*sphi + rr*cphi
    mul(rr, cphi, out=t)
    qs_r += t
    phi_dot = div(sth, cth, out=res[_ROW.phi_rad])  # pr + (sth/cth)*qs_r
    phi_dot *= qs_r
    phi_dot += pr
    theta_dot = mul(qr, cphi, out=res[_ROW.theta_rad])  # qr*cphi - rr*sphi
    mul(rr, sphi, out=t)
    theta_dot -= t
    div(qs_r, cth, out=res[_ROW.psi_rad])         # psi_dot = qs_r/cth

    # Forces. Products shared with the load factors: qr*wb, rr*vb, pr*wb, rr*ub, ...
    mul(qbar, p["s_ft2"], out=qS)
    div(qS, m, out=qS_m)
    mul(qS_m, cx, out=ax)                         # qS_m*cx + thrust/m
    div(thrust, m, out=t)
    ax += t
    mul(qS_m, cy, out=ay)
    mul(qS_m, cz, out=az)
    ext = p.get("external")
    if ext is not None:
        # Other known forces (a propeller's, say), body axes, lbf: specific forces too.
        ax += ext[0] / m
        ay += ext[1] / m
        az += ext[2] / m
    gcth = mul(cth, g, out=sc)
    qw, rv = mul(qr, wb, out=ss), mul(rr, vb, out=cs)
    pw, ru = mul(pr, wb, out=cc), mul(rr, ub, out=ct)
    mul(qr, ub, out=qu)
    mul(pr, vb, out=pv)
    sub(rv, qw, out=udot)                         # rr*vb - qr*wb - g*sth + ax
    mul(sth, g, out=t)
    udot -= t
    udot += ax
    sub(pw, ru, out=vdot)                         # pr*wb - rr*ub + gcth*sphi + ay
    mul(gcth, sphi, out=t)
    vdot += t
    vdot += ay
    sub(qu, pv, out=wdot)                         # qr*ub - pr*vb + gcth*cphi + az
    mul(gcth, cphi, out=t)
    wdot += t
    wdot += az
    vt_dot = mul(ub, udot, out=res[_ROW.vt_fps])  # (ub*udot + vb*vdot + wb*wdot)/vt
    mul(vb, vdot, out=t)
    vt_dot += t
    mul(wb, wdot, out=t)
    vt_dot += t
    vt_dot /= vt
    alpha_dot = mul(ub, wdot, out=res[_ROW.alpha_rad])  # (ub*wdot - wb*udot)/(ub*ub + wb*wb)
    mul(wb, udot, out=t)
    alpha_dot -= t
    mul(ub, ub, out=d)
    mul(wb, wb, out=t)
    d += t
    alpha_dot /= d
    beta_dot = mul(vdot, vt, out=res[_ROW.beta_rad])  # (vdot*vt - vb*vt_dot)/(vt*vt*cb)
    mul(vb, vt_dot, out=t)
    beta_dot -= t
    mul(vt, vt, out=t)
    t *= cb
    beta_dot /= t

    # Moments.
    jx, jy, jz, jxz = p["jx_slugft2"], p["jy_slugft2"], p["jz_slugft2"], p["jxz_slugft2"]
    heng = p["heng_slugft2ps"]
    mul(cl, qS, out=roll)
    roll *= b_ft
    mul(cm, qS, out=pitch)
    pitch *= cbar
    yaw = mul(cn, qS, out=qS)
    yaw *= b_ft
    if ext is not None:
        # ... and their moments about the c.g. (ft lbf).
        roll += ext[3]
        pitch += ext[4]
        yaw += ext[5]
    products = p.get("products")
    if products is not None:
        moments = np.stack([roll, pitch, yaw], axis=-1)      # the buffers are reused below
    den = jx * jz - jxz * jxz
    k_qr = jz * (jz - jy) + jxz * jxz
    k_pq = jxz * (jx - jy + jz)
    k_pq_r = jx * (jx - jy) + jxz * jxz
    mul(pr, qr, out=pq)
    mul(qr, rr, out=qr_)
    pr_ = mul(pr, rr, out=d)
    # p_dot = (jz*roll + jxz*yaw - k_qr*qr_ + k_pq*pq + jxz*qr*heng)/den
    p_dot = mul(roll, jz, out=res[_ROW.p_rps])
    mul(yaw, jxz, out=t)
    p_dot += t
    mul(qr_, k_qr, out=t)
    p_dot -= t
    mul(pq, k_pq, out=t)
    p_dot += t
    mul(qr, jxz, out=t)
    t *= heng
    p_dot += t
    p_dot /= den
    # q_dot = (pitch + (jz - jx)*pr_ - jxz*(pr*pr - rr*rr) - rr*heng)/jy
    q_dot = mul(pr_, jz - jx, out=res[_ROW.q_rps])
    q_dot += pitch
    mul(pr, pr, out=t)
    t -= mul(rr, rr, out=pitch)
    t *= jxz
    q_dot -= t
    mul(rr, heng, out=t)
    q_dot -= t
    q_dot /= jy
    # r_dot = (jx*yaw + jxz*roll + k_pq_r*pq - k_pq*qr_ + jx*qr*heng)/den
    r_dot = mul(yaw, jx, out=res[_ROW.r_rps])
    mul(roll, jxz, out=t)
    r_dot += t
    mul(pq, k_pq_r, out=t)
    r_dot += t
    mul(qr_, k_pq, out=t)
    r_dot -= t
    mul(qr, jx, out=t)
    t *= heng
    r_dot += t
    r_dot /= den
    if products is not None:
        _full_tensor_rates(res, moments, pr, qr, rr, jx, jy, jz, jxz, heng, products)

    out = {"xdot": res[XU_STATES]}
    if not full:
        return out
    # Load factors: body accelerations rebuilt from the wind-axis rates with the raw V.
    if floored:
        mul(vt_raw, sa, out=vs)
        mul(vt_raw, ca, out=vc)
        vs_cb, vc_cb = mul(vs, cb, out=roll), mul(vc, cb, out=pq)
    else:
        vs_cb, vc_cb = wb, ub                     # vt_raw is vt: the same products
    # udot_r = vt_dot*ca*cb - vt_raw*sa*cb*alpha_dot - vt_raw*ca*sb*beta_dot
    udot_r = mul(vt_dot, ca, out=qr_)
    udot_r *= cb
    mul(vs_cb, alpha_dot, out=t)
    udot_r -= t
    mul(vc, sb, out=t)
    t *= beta_dot
    udot_r -= t
    # vdot_r = vt_dot*sb + vt_raw*cb*beta_dot
    vdot_r = mul(vt_dot, sb, out=yaw)
    mul(vt_raw, cb, out=t)
    t *= beta_dot
    vdot_r += t
    # wdot_r = vt_dot*sa*cb + vt_raw*ca*cb*alpha_dot - vt_raw*sa*sb*beta_dot
    wdot_r = mul(vt_dot, sa, out=pitch)
    wdot_r *= cb
    mul(vc_cb, alpha_dot, out=t)
    wdot_r += t
    mul(vs, sb, out=t)
    t *= beta_dot
    wdot_r -= t
    grav = G_LOAD_FACTOR_FPS2
    udot_r += qw                                  # nx = (udot_r + qr*wb - rr*vb)/grav + sth
    udot_r -= rv
    nx = div(udot_r, grav, out=res[_ROW.nx_g])
    nx += sth
    vdot_r += ru                                  # ny = (vdot_r + rr*ub - pr*wb)/grav - cth*sphi
    vdot_r -= pw
    ny = div(vdot_r, grav, out=res[_ROW.ny_g])
    ny -= mul(cth, sphi, out=t)
    wdot_r += pv                                  # nz = -(wdot_r + pr*vb - qr*ub)/grav + cth*cphi
    wdot_r -= qu
    np.negative(wdot_r, out=wdot_r)
    nz = div(wdot_r, grav, out=res[_ROW.nz_g])
    nz += mul(cth, cphi, out=t)
    out.update(nx_g=nx, ny_g=ny, nz_g=nz, mach=mach, qbar_psf=qbar, ps_psf=ps)
    if extras:
        out.update(udot_fps2=udot, vdot_fps2=vdot, wdot_fps2=wdot,
                   ax_fps2=ax, ay_fps2=ay, az_fps2=az,
                   coefficients=(cx, cy, cz, cl, cm, cn, cm_ref, cn_ref))
    return out


def _evaluate_point(v, p, hifi, data_dir):
    """One nlplant row in Python floats; None where the batched kernel must decide.

    ``v``: the 18 inputs as floats; ``p``: :meth:`AircraftParams._scalars`. The
    expressions are the reference model's, as :func:`plant_flat` evaluates them in
    place: the results are bit-identical (sin, cos, sqrt and + - * / are the same
    IEEE operations on floats; the power law of the atmosphere is numpy's own).
    """
    _, _, alt, phi, theta, psi, vt_raw, alpha, beta, pr, qr, rr = v[XU_STATES]
    thrust, el, ail, rud, lef = v[XU_CONTROLS]
    vt = max(vt_raw, 0.01)
    # Atmosphere (atmosphere.atmos).
    tfac = 1.0 - 0.703e-5 * alt
    temp = 390.0 if alt >= TROPOPAUSE_FT else 519.0 * tfac
    rho = 2.377e-3 * float(np.power(tfac, 4.14))
    mach = vt / math.sqrt(1.4 * 1716.3 * temp)
    qbar = 0.5 * rho * vt * vt
    ps = 1715.0 * rho * temp
    if ps == 0.0:
        ps = 1715.0

    b_ft, cbar = p["b_ft"], p["cbar_ft"]
    half_v = 0.5 / vt
    rates = (pr * (b_ft * half_v), qr * (cbar * half_v), rr * (b_ft * half_v))
    if hifi:
        coef = hifi_point(alpha * RAD2DEG, beta * RAD2DEG, el, ail, rud, lef, *rates,
                          packed_hifi_tables(data_dir))
    else:
        coef = lofi_point(alpha * RAD2DEG, beta * RAD2DEG, el, ail, rud, *rates,
                          packed_lofi_tables(data_dir))
    if coef is None:
        return None
    cx, cy, cz, cl, cm_ref, cn_ref = coef
    dx = p["xcg_ref"] - p["xcg"]
    cm = cm_ref + cz * dx
    cn = cn_ref - cy * dx * (cbar / b_ft)

    g = G_DYNAMICS_FPS2
    m = p["mass_slug"]
    sa, ca = math.sin(alpha), math.cos(alpha)
    sb, cb = math.sin(beta), math.cos(beta)
    sphi, cphi = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(theta), math.cos(theta)
    spsi, cpsi = math.sin(psi), math.cos(psi)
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

    udot_r = vt_dot * ca * cb - vt_raw * sa * cb * alpha_dot - vt_raw * ca * sb * beta_dot
    vdot_r = vt_dot * sb + vt_raw * cb * beta_dot
    wdot_r = vt_dot * sa * cb + vt_raw * ca * cb * alpha_dot - vt_raw * sa * sb * beta_dot
    grav = G_LOAD_FACTOR_FPS2
    return [npos_dot, epos_dot, alt_dot, phi_dot, theta_dot, psi_dot,
            vt_dot, alpha_dot, beta_dot, p_dot, q_dot, r_dot,
            (udot_r + qr * wb - rr * vb) / grav + sth,
            (vdot_r + rr * ub - pr * wb) / grav - cth * sphi,
            -(wdot_r + pr * vb - qr * ub) / grav + cth * cphi,
            mach, qbar, ps]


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
        o = plant_flat(x, u, hifi, p, out_of_range, data_dir, aero_model=aero_model)
    except (OutOfTableRangeError, AeroModelError) as err:
        raise _reraise(err, shape) from None
    rs = lambda a: np.reshape(a, shape)  # noqa: E731
    return PlantOutput(
        xdot=np.stack(o["xdot"], axis=-1).reshape(shape + (N_STATES,)),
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
    if xu.shape[-1:] != (N_XU,):
        raise InputError(f"nlplant needs an array whose last axis has 18 entries, got "
                         f"shape {xu.shape}.")
    shape = xu.shape[:-1]
    if xu.size == N_XU and aero_model is None:
        # One evaluation: in Python floats, bit-identical to the batched kernel (see
        # _evaluate_point) and free of numpy's per-call overhead.
        row = _nlplant_point(xu.ravel().tolist(), params, data_dir)
        if row is not None:
            return np.array(row).reshape(shape + (N_XU,))
    return _nlplant_batch(xu, params, out_of_range, data_dir, aero_model)


def _nlplant_point(v, params, data_dir):
    """One :func:`nlplant` row (list of 18 floats), or None for the batched kernel.

    The batched kernel takes every case this path does not reproduce exactly: flags
    other than exactly 0 or 1, non-finite inputs, per-row parameters, points outside
    the tables (errors and clamping) and floating-point exceptions.
    """
    flag = v[XU_FI_FLAG]
    if flag != 1.0 and flag != 0.0:
        return None
    total = sum(v)
    if total - total != 0.0:          # a NaN or an infinity somewhere
        return None
    scalars = getattr(DEFAULT_PARAMS if params is None else params, "_scalars", None)
    p = None if scalars is None else scalars()
    if p is None:
        return None
    try:
        return _evaluate_point(v, p, flag == 1.0, data_dir)
    except (ArithmeticError, ValueError):
        return None


def _nlplant_batch(xu, params=None, out_of_range="raise", data_dir=None, aero_model=None):
    """:func:`nlplant` for any batch, with numpy (``xu`` an array of shape (..., 18))."""
    shape = xu.shape[:-1]
    # One transposing copy makes every column contiguous: a strided read of one column
    # streams the whole input through the cache, the copy does so once.
    cols = np.ascontiguousarray(xu.reshape(-1, N_XU).T)
    flags = cols[XU_FI_FLAG]
    fmin, fmax = flags.min(), flags.max()
    if fmin == 1.0 and fmax == 1.0:
        hifi = True
    elif fmin == 0.0 and fmax == 0.0:
        hifi = False
    else:
        hifi = fidelity_mask(flags, flags.shape)
    p = (DEFAULT_PARAMS if params is None else params).broadcast_flat(shape)
    x, u = tuple(cols[XU_STATES]), tuple(cols[XU_CONTROLS])
    res = np.empty((N_XU, cols.shape[1]))
    try:
        plant_flat(x, u, hifi, p, out_of_range, data_dir,
                   aero_model=aero_model, res=res, extras=False)
    except (OutOfTableRangeError, AeroModelError) as err:
        raise _reraise(err, shape) from None
    return res.T.reshape(shape + (N_XU,))


# The former private name, kept so that existing callers (tests, benchmarks) go on
# working; modules of the package use plant_flat.
_evaluate = plant_flat
