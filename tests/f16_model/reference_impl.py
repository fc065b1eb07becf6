"""An independent, slow re-implementation of the README's coefficient build-up.

Written straight from ../shared/f16_aero/README.md sections 4 and 4a with
scipy's RegularGridInterpolator, one table at a time, so that the packed, vectorised
kernel of :mod:`f16_model.aero` can be checked against it.
"""

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from f16_model.data import HIFI_FILES, load_hifi_tables, load_lofi_tables

_AX = {"a1": "a1", "a2": "a2", "b": "b", "d1": "d1", "d2": "d2"}


def hifi_lookup(name, *coords):
    raw = load_hifi_tables()
    axes = [raw.axes[a] for a in HIFI_FILES[name][1]]
    f = RegularGridInterpolator(axes, raw.tables[name], method="linear", bounds_error=True)
    return f(np.stack(coords[:len(axes)], axis=-1))


def hifi_reference(a, b, dh, ail, rud, lef, phat, qhat, rhat):
    T = hifi_lookup
    z = np.zeros_like(a)
    cx, cz, cm = T("cx", a, b, dh), T("cz", a, b, dh), T("cm", a, b, dh)
    cy = T("cy", a, b)
    cn, cl = T("cn", a, b, dh), T("cl", a, b, dh)
    cx0, cz0, cm0 = T("cx", a, b, z), T("cz", a, b, z), T("cm", a, b, z)
    cn0, cl0 = T("cn", a, b, z), T("cl", a, b, z)
    d = 1 - lef / 25
    da, dr = ail / 21.5, rud / 30
    dcx_lef = T("cx_lef", a, b) - cx0
    dcz_lef = T("cz_lef", a, b) - cz0
    dcm_lef = T("cm_lef", a, b) - cm0
    dcy_lef = T("cy_lef", a, b) - cy
    dcn_lef = T("cn_lef", a, b) - cn0
    dcl_lef = T("cl_lef", a, b) - cl0
    dcy_r30, dcn_r30, dcl_r30 = T("cy_r30", a, b) - cy, T("cn_r30", a, b) - cn0, T("cl_r30", a, b) - cl0
    dcy_a20, dcn_a20, dcl_a20 = T("cy_a20", a, b) - cy, T("cn_a20", a, b) - cn0, T("cl_a20", a, b) - cl0
    dcy_a20_lef = T("cy_a20_lef", a, b) - T("cy_lef", a, b) - dcy_a20
    dcn_a20_lef = T("cn_a20_lef", a, b) - T("cn_lef", a, b) - dcn_a20
    dcl_a20_lef = T("cl_a20_lef", a, b) - T("cl_lef", a, b) - dcl_a20
    cx_t = cx + dcx_lef * d + qhat * (T("cxq", a) + T("dcxq_lef", a) * d)
    cz_t = cz + dcz_lef * d + qhat * (T("czq", a) + dcz_lef * d)   # quirk Q1
    cm_r = (cm * T("eta_el", dh) + dcm_lef * d + qhat * (T("cmq", a) + T("dcmq_lef", a) * d)
            + T("dcm", a))
    cy_t = (cy + dcy_lef * d + (dcy_a20 + dcy_a20_lef * d) * da + dcy_r30 * dr
            + rhat * (T("cyr", a) + T("dcyr_lef", a) * d) + phat * (T("cyp", a) + T("dcyp_lef", a) * d))
    cn_r = (cn + dcn_lef * d + (dcn_a20 + dcn_a20_lef * d) * da + dcn_r30 * dr
            + rhat * (T("cnr", a) + T("dcnr_lef", a) * d) + phat * (T("cnp", a) + T("dcnp_lef", a) * d)
            + T("dcnbeta", a) * b)
    cl_t = (cl + dcl_lef * d + (dcl_a20 + dcl_a20_lef * d) * da + dcl_r30 * dr
            + rhat * (T("clr", a) + T("dclr_lef", a) * d) + phat * (T("clp", a) + T("dclp_lef", a) * d)
            + T("dclbeta", a) * b)
    return cx_t, cy_t, cz_t, cl_t, cm_r, cn_r


def _lofi_interp(table_rows_by_alpha, rows_axis, a, r):
    """Bilinear with linear extrapolation on (alpha, rows)."""
    raw = load_lofi_tables()
    f = RegularGridInterpolator((raw.alpha_deg, rows_axis), table_rows_by_alpha.T,
                                method="linear", bounds_error=False, fill_value=None)
    return f(np.stack([a, r], axis=-1))


def lofi_reference(a, b, el, ail, rud, phat, qhat, rhat):
    raw = load_lofi_tables()
    t = raw.tables
    ab = np.abs(b)
    def one_d(v):
        # linear extrapolation from the end segments
        f = RegularGridInterpolator((raw.alpha_deg,), v, bounds_error=False, fill_value=None)
        return f(a[:, None])

    cxq, cyr, cyp, czq, clr, clp, cmq, cnr, cnp = (one_d(v) for v in t["damping"])
    cx = _lofi_interp(t["cx"], raw.elevator_deg, a, el)
    cm = _lofi_interp(t["cm"], raw.elevator_deg, a, el)
    cl = np.sign(b) * _lofi_interp(t["cl"], raw.abs_beta_deg, a, ab)
    cn = np.sign(b) * _lofi_interp(t["cn"], raw.abs_beta_deg, a, ab)
    dlda = _lofi_interp(t["dlda"], raw.abs_beta_deg, a, ab)
    dldr = _lofi_interp(t["dldr"], raw.abs_beta_deg, a, ab)
    dnda = _lofi_interp(t["dnda"], raw.abs_beta_deg, a, ab)
    dndr = _lofi_interp(t["dndr"], raw.abs_beta_deg, a, ab)
    da, dr = ail / 21.5, rud / 30
    cz = one_d(t["cz0"]) * (1 - (b / 57.3) ** 2) - 0.19 * el / 25
    return (cx + qhat * cxq,
            -0.02 * b + 0.021 * da + 0.086 * dr + rhat * cyr + phat * cyp,
            cz + qhat * czq,
            cl + dlda * da + dldr * dr + rhat * clr + phat * clp,
            cm + qhat * cmq,
            cn + dnda * da + dndr * dr + rhat * cnr + phat * cnp)
