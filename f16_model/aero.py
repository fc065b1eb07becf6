"""Aerodynamic coefficient build-up of the hi-fi and lo-fi models.

Kernels here take 1-D arrays of equal length (one entry per point) and return the
six total coefficients **about the aerodynamic reference point** ``xcg_ref``:
``(cx, cy, cz, cl, cm_ref, cn_ref)``. The transfer to the c.g. (the reference
model's ``Cz*(xcg_ref - xcg)`` and ``-Cy*(xcg_ref - xcg)*cbar/b`` terms) is applied
by :func:`f16_model.dynamics.aero_coefficients`.

Speed: all tables that share the (alpha, beta) grid are stacked into one array, and
for each grid cell the values at its four corners are stored side by side, so that a
single row gather per point serves every table; the elevator axes are then reduced
with hat-function weights. One-dimensional alpha tables are broadcast along beta.
"""

import functools
import os

import numpy as np

from .data import ENV_VAR, load_hifi_tables, load_lofi_tables, resolve_data_dir
from .errors import InputError, OutOfTableRangeError

__all__ = [
    "HIFI_RANGE_DEG", "LOFI_ABS_BETA_MAX_DEG", "hifi_coefficients", "lofi_coefficients",
    "check_range", "interp_hifi_table",
]

#: Usable hi-fi range (deg), set by the ALPHA2, BETA1 and DH1 grids.
HIFI_RANGE_DEG = {"alpha_deg": (-20.0, 45.0), "beta_deg": (-30.0, 30.0),
                  "elevator_deg": (-25.0, 25.0)}
#: Lo-fi is valid only for ``|beta| < 30`` deg (the reference reads past its arrays).
LOFI_ABS_BETA_MAX_DEG = 30.0

_GRID2D = ("cy", "cy_r30", "cn_r30", "cl_r30", "cy_a20", "cn_a20", "cl_a20",
           "cx_lef", "cz_lef", "cm_lef", "cy_lef", "cn_lef", "cl_lef",
           "cy_a20_lef", "cn_a20_lef", "cl_a20_lef")
_GRID1D = ("cxq", "czq", "cmq", "cyp", "cyr", "cnp", "cnr", "clp", "clr",
           "dcnbeta", "dclbeta", "dcm",
           "dcxq_lef", "dcmq_lef", "dcyp_lef", "dcyr_lef", "dcnp_lef", "dcnr_lef",
           "dclp_lef", "dclr_lef")
# dczq_lef (CZ1420) is read but, as in the reference (quirk Q1), never used.


def check_range(name, x, low, high, mode):
    """Check ``low <= x <= high``; raise, or clamp when ``mode == 'clamp'``.

    Returns ``x`` (clamped in clamp mode). NaN always raises :class:`InputError`.
    """
    xmin = x.min()
    xmax = x.max()
    if low <= xmin and xmax <= high:
        return x
    if np.isnan(xmin) or np.isnan(xmax):
        i = int(np.flatnonzero(np.isnan(x))[0])
        raise InputError(f"{name} is NaN at batch index {i}; valid range [{low:g}, {high:g}].")
    if mode == "clamp":
        return np.clip(x, low, high)
    if mode != "raise":
        raise InputError(f"out_of_range must be 'raise' or 'clamp', got {mode!r}.")
    i = int(np.flatnonzero((x < low) | (x > high))[0])
    raise OutOfTableRangeError(name, x[i], (low, high), (i,))


def _quad(table):
    """(na, nb, c) grid -> (na-1)*(nb-1) cells x (4*c): corner values side by side."""
    na, nb, c = table.shape
    q = np.concatenate([table[:-1, :-1], table[:-1, 1:], table[1:, :-1], table[1:, 1:]],
                       axis=-1)
    q = np.ascontiguousarray(q.reshape((na - 1) * (nb - 1), 4 * c))
    q.setflags(write=False)
    return q


class _PackedHifi:
    """Hi-fi tables stacked for one-gather evaluation (alpha limited to ALPHA2)."""

    def __init__(self, raw):
        ax, t = raw.axes, raw.tables
        self.alpha = ax["a2"]
        na = len(self.alpha)
        if not np.array_equal(ax["a1"][:na], self.alpha):
            raise InputError("ALPHA2 breakpoints must be the first entries of ALPHA1.")
        self.beta = ax["b"]
        self.dh1 = ax["d1"]
        self.dh2 = ax["d2"]
        nb = len(self.beta)
        chans = [t["cx"][:na], t["cz"][:na], t["cm"][:na], t["cn"][:na], t["cl"][:na]]
        chans += [t[k][:na, :, None] for k in _GRID2D]
        chans += [np.broadcast_to(t[k][:na, None, None], (na, nb, 1)) for k in _GRID1D]
        grid = np.concatenate(chans, axis=-1)
        self.nchan = grid.shape[-1]
        self.nb_cells = nb - 1
        self.na_cells = na - 1
        self.quad = _quad(grid)
        n1, n2 = len(self.dh1), len(self.dh2)
        self.i1 = n1 * 3          # end of cx, cz, cm slices
        self.i2 = self.i1 + 2 * n2
        self.k0_1 = int(np.flatnonzero(self.dh1 == 0.0)[0])
        self.k0_2 = int(np.flatnonzero(self.dh2 == 0.0)[0])
        self.n1, self.n2 = n1, n2
        self.eta = t["eta_el"]
        self.ar1 = np.arange(n1, dtype=float)
        self.ar2 = np.arange(n2, dtype=float)
        self.ar_alpha = np.arange(na, dtype=float)
        self.ar_beta = np.arange(nb, dtype=float)


class _PackedLofi:
    def __init__(self, raw):
        t = raw.tables
        self.a0, self.da, self.na = -10.0, 5.0, 12
        self.e0, self.de, self.ne = -24.0, 12.0, 5
        self.b0, self.db, self.nb = 0.0, 5.0, 7
        grid_e = np.stack([t["cx"].T, t["cm"].T], axis=-1)          # (alpha, el, 2)
        chans = [t[k].T for k in ("cl", "cn", "dlda", "dldr", "dnda", "dndr")]
        one_d = [t["cz0"]] + list(t["damping"])
        chans += [np.broadcast_to(v[:, None], (self.na, self.nb)) for v in one_d]
        grid_b = np.stack(chans, axis=-1)                           # (alpha, |beta|, 16)
        self.quad_e = _quad(grid_e)
        self.quad_b = _quad(grid_b)


@functools.lru_cache(maxsize=None)
def _packed_hifi(path):
    return _PackedHifi(load_hifi_tables(path))


@functools.lru_cache(maxsize=None)
def _packed_lofi(path):
    return _PackedLofi(load_lofi_tables(path))


def _folder_key(data_dir):
    # The environment variable is re-read on every call so that changing it takes effect;
    # the folder lookup itself is cached per (argument, variable) pair.
    return _resolve_key(None if data_dir is None else str(data_dir),
                        os.environ.get(ENV_VAR))


@functools.lru_cache(maxsize=16)
def _resolve_key(data_dir, _env_value):
    return str(resolve_data_dir(data_dir).resolve())


def _get_hifi(data_dir):
    return _packed_hifi(_folder_key(data_dir))


def _get_lofi(data_dir):
    return _packed_lofi(_folder_key(data_dir))


def _cell_weights(idx, n_cells):
    """Fractional grid index -> (cell index, fraction); extrapolates past the ends."""
    i = np.floor(idx)
    np.clip(i, 0, n_cells - 1, out=i)
    f = idx - i
    return i.astype(np.intp), f


def _bilinear(quad, cell, fa, fb, nchan):
    """Gather each point's cell row and blend its four corners -> (n, nchan)."""
    g = quad.take(cell, axis=0).reshape(-1, 4, nchan)
    ga = 1.0 - fa
    gb = 1.0 - fb
    w = np.stack([ga * gb, ga * fb, fa * gb, fa * fb], axis=-1)
    return np.einsum("nk,nkc->nc", w, g)


def interp_hifi_table(alpha_deg, beta_deg, out_of_range="raise", data_dir=None):
    """Interpolate every stacked hi-fi (alpha, beta) channel; mainly for tests.

    Returns an array ``(n, nchan)`` in the packed channel order.
    """
    pk = _get_hifi(data_dir)
    a = check_range("alpha_deg", np.asarray(alpha_deg, float).ravel(),
                    *HIFI_RANGE_DEG["alpha_deg"], out_of_range)
    b = check_range("beta_deg", np.asarray(beta_deg, float).ravel(),
                    *HIFI_RANGE_DEG["beta_deg"], out_of_range)
    ia, fa = _cell_weights(np.interp(a, pk.alpha, pk.ar_alpha), pk.na_cells)
    ib, fb = _cell_weights(np.interp(b, pk.beta, pk.ar_beta), pk.nb_cells)
    return _bilinear(pk.quad, ia * pk.nb_cells + ib, fa, fb, pk.nchan)


def hifi_coefficients(alpha_deg, beta_deg, elevator_deg, aileron_deg, rudder_deg, lef_deg,
                      phat, qhat, rhat, out_of_range="raise", data_dir=None):
    """Hi-fi (NASA TP-1538) total coefficients about the reference point.

    Parameters
    ----------
    alpha_deg, beta_deg, elevator_deg, aileron_deg, rudder_deg, lef_deg : ndarray, shape (n,)
        Angles in degrees.
    phat, qhat, rhat : ndarray, shape (n,)
        Non-dimensional rates ``p*b/(2V)``, ``q*cbar/(2V)``, ``r*b/(2V)``.
    out_of_range : {'raise', 'clamp'}
        What to do with alpha, beta or elevator outside the tables (see
        :data:`HIFI_RANGE_DEG`).

    Returns
    -------
    cx, cy, cz, cl, cm_ref, cn_ref : ndarray, shape (n,)
    """
    pk = _get_hifi(data_dir)
    a = check_range("alpha_deg", alpha_deg, *HIFI_RANGE_DEG["alpha_deg"], out_of_range)
    b = check_range("beta_deg", beta_deg, *HIFI_RANGE_DEG["beta_deg"], out_of_range)
    dh = check_range("elevator_deg", elevator_deg, *HIFI_RANGE_DEG["elevator_deg"],
                     out_of_range)
    ia, fa = _cell_weights(np.interp(a, pk.alpha, pk.ar_alpha), pk.na_cells)
    ib, fb = _cell_weights(np.interp(b, pk.beta, pk.ar_beta), pk.nb_cells)
    v = _bilinear(pk.quad, ia * pk.nb_cells + ib, fa, fb, pk.nchan)

    # Elevator axes: hat-function weights give exact values at breakpoints.
    w1 = np.maximum(0.0, 1.0 - np.abs(np.interp(dh, pk.dh1, pk.ar1)[:, None] - pk.ar1))
    w2 = np.maximum(0.0, 1.0 - np.abs(np.interp(dh, pk.dh2, pk.ar2)[:, None] - pk.ar2))
    n1, n2 = pk.n1, pk.n2
    s1 = v[:, :pk.i1].reshape(-1, 3, n1)
    s2 = v[:, pk.i1:pk.i2].reshape(-1, 2, n2)
    cx, cz, cm = np.einsum("nd,ntd->tn", w1, s1)
    cn, cl = np.einsum("nd,ntd->tn", w2, s2)
    eta = w1 @ pk.eta
    cx0, cz0, cm0 = s1[:, 0, pk.k0_1], s1[:, 1, pk.k0_1], s1[:, 2, pk.k0_1]
    cn0, cl0 = s2[:, 0, pk.k0_2], s2[:, 1, pk.k0_2]
    (cy, cy_r30, cn_r30, cl_r30, cy_a20, cn_a20, cl_a20,
     cx_lef, cz_lef, cm_lef, cy_lef, cn_lef, cl_lef,
     cy_a20_lef, cn_a20_lef, cl_a20_lef,
     cxq, czq, cmq, cyp, cyr, cnp, cnr, clp, clr, dcnbeta, dclbeta, dcm,
     dcxq_lef, dcmq_lef, dcyp_lef, dcyr_lef, dcnp_lef, dcnr_lef,
     dclp_lef, dclr_lef) = v[:, pk.i2:].T

    da_n = aileron_deg / 21.5
    dr_n = rudder_deg / 30.0
    d_lef = 1.0 - lef_deg / 25.0

    dcx_lef = cx_lef - cx0
    dcz_lef = cz_lef - cz0
    dcm_lef = cm_lef - cm0
    dcy_lef = cy_lef - cy
    dcn_lef = cn_lef - cn0
    dcl_lef = cl_lef - cl0
    dcy_a20 = cy_a20 - cy
    dcn_a20 = cn_a20 - cn0
    dcl_a20 = cl_a20 - cl0
    dcy_a20_lef = cy_a20_lef - cy_lef - dcy_a20
    dcn_a20_lef = cn_a20_lef - cn_lef - dcn_a20
    dcl_a20_lef = cl_a20_lef - cl_lef - dcl_a20

    cx_t = cx + dcx_lef * d_lef + qhat * (cxq + dcxq_lef * d_lef)
    # Quirk Q1: the q-term carries the static increment dCz_lef, not dCzq_lef.
    cz_t = cz + dcz_lef * d_lef + qhat * (czq + dcz_lef * d_lef)
    cm_ref = (cm * eta + dcm_lef * d_lef + qhat * (cmq + dcmq_lef * d_lef) + dcm)
    cy_t = (cy + dcy_lef * d_lef + (dcy_a20 + dcy_a20_lef * d_lef) * da_n
            + (cy_r30 - cy) * dr_n
            + rhat * (cyr + dcyr_lef * d_lef) + phat * (cyp + dcyp_lef * d_lef))
    cn_ref = (cn + dcn_lef * d_lef + (dcn_a20 + dcn_a20_lef * d_lef) * da_n
              + (cn_r30 - cn0) * dr_n
              + rhat * (cnr + dcnr_lef * d_lef) + phat * (cnp + dcnp_lef * d_lef)
              + dcnbeta * b)
    cl_t = (cl + dcl_lef * d_lef + (dcl_a20 + dcl_a20_lef * d_lef) * da_n
            + (cl_r30 - cl0) * dr_n
            + rhat * (clr + dclr_lef * d_lef) + phat * (clp + dclp_lef * d_lef)
            + dclbeta * b)
    return cx_t, cy_t, cz_t, cl_t, cm_ref, cn_ref


def lofi_coefficients(alpha_deg, beta_deg, elevator_deg, aileron_deg, rudder_deg,
                      phat, qhat, rhat, out_of_range="raise", data_dir=None):
    """Lo-fi (Stevens & Lewis, reference variant) total coefficients about the reference point.

    Alpha and elevator extrapolate linearly beyond the tables, as the original.
    ``|beta|`` must stay below 30 deg (``out_of_range='clamp'`` clamps it to 30).
    Arguments and returns as :func:`hifi_coefficients` (no flap input: lo-fi ignores it).
    """
    pk = _get_lofi(data_dir)
    if np.isnan(alpha_deg.max() + elevator_deg.max()):
        raise InputError("alpha_deg or elevator_deg is NaN in a lo-fi evaluation.")
    b = beta_deg
    absb = np.abs(b)
    bmax = absb.max()
    if not bmax < LOFI_ABS_BETA_MAX_DEG:
        if out_of_range == "clamp" and not np.isnan(bmax):
            b = np.clip(b, -LOFI_ABS_BETA_MAX_DEG, LOFI_ABS_BETA_MAX_DEG)
            absb = np.abs(b)
        else:
            bad = ~(absb < LOFI_ABS_BETA_MAX_DEG)
            i = int(np.flatnonzero(bad)[0])
            if np.isnan(b[i]):
                raise InputError(f"beta_deg is NaN at batch index {i}.")
            raise OutOfTableRangeError("beta_deg (lo-fi, |beta| < 30)", b[i],
                                       (-LOFI_ABS_BETA_MAX_DEG, LOFI_ABS_BETA_MAX_DEG), (i,))
    ia, fa = _cell_weights((alpha_deg - pk.a0) / pk.da, pk.na - 1)
    ie, fe = _cell_weights((elevator_deg - pk.e0) / pk.de, pk.ne - 1)
    ib, fb = _cell_weights((absb - pk.b0) / pk.db, pk.nb - 1)
    cx, cm = _bilinear(pk.quad_e, ia * (pk.ne - 1) + ie, fa, fe, 2).T
    (cl, cn, dlda, dldr, dnda, dndr, cz0,
     cxq, cyr, cyp, czq, clr, clp, cmq, cnr, cnp) = _bilinear(
        pk.quad_b, ia * (pk.nb - 1) + ib, fa, fb, 16).T
    sgn = np.sign(b)
    da_n = aileron_deg / 21.5
    dr_n = rudder_deg / 30.0
    cx_t = cx + qhat * cxq
    cz_t = cz0 * (1.0 - (b / 57.3) ** 2) - 0.19 * elevator_deg / 25.0 + qhat * czq
    cm_ref = cm + qhat * cmq
    cy_t = -0.02 * b + 0.021 * da_n + 0.086 * dr_n + rhat * cyr + phat * cyp
    cn_ref = sgn * cn + dnda * da_n + dndr * dr_n + rhat * cnr + phat * cnp
    cl_t = sgn * cl + dlda * da_n + dldr * dr_n + rhat * clr + phat * clp
    return cx_t, cy_t, cz_t, cl_t, cm_ref, cn_ref
