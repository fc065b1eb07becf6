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
The lo-fi kernel gathers channel-major instead (one row per corner and table, one
column per point), so that the corner blend runs over long contiguous rows; its
alpha-only tables are gathered once per alpha cell and blended with the same four
weights (the same arithmetic, hence the same bits, as the packed layout).

:func:`hifi_point` and :func:`lofi_point` evaluate one point in Python floats with the
same operations in the same order (bit-identical); :func:`f16_model.dynamics.nlplant`
uses them for a single evaluation. :func:`coefficients_flat` dispatches the rows of a
mixed-fidelity batch (:func:`fidelity_mask`) to the two build-ups.
"""

import bisect
import functools
import math
import os

import numpy as np

from .data import ENV_VAR, load_hifi_tables, load_lofi_tables, resolve_data_dir
from .errors import InputError, OutOfTableRangeError

__all__ = [
    "HIFI_RANGE_DEG", "LOFI_ABS_BETA_MAX_DEG", "hifi_coefficients", "lofi_coefficients",
    "check_range", "interp_hifi_table", "fidelity_mask", "coefficients_flat",
    "packed_hifi_tables", "packed_lofi_tables", "LOFI_WORK_ROWS", "lofi_kernel",
    "lofi_point", "hifi_point",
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
        # One-point evaluation (hifi_point): breakpoints as lists, corners as (4, nchan).
        self.alpha_list = self.alpha.tolist()
        self.beta_list = self.beta.tolist()
        self.dh1_list = self.dh1.tolist()
        self.dh2_list = self.dh2.tolist()
        self.quad4 = self.quad.reshape(-1, 4, self.nchan)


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
        self.quad_e4 = self.quad_e.reshape(-1, 4, 2)
        self.quad_b4 = self.quad_b.reshape(-1, 4, 16)
        # Channel-major tables for the batched kernel: row k*c + j holds corner k of
        # channel j, one column per cell (gathered with take(..., axis=1)).
        q = self.quad_b4
        self.cm_e = _frozen_rows(self.quad_e4.transpose(1, 2, 0).reshape(8, -1))
        self.cm_b2 = _frozen_rows(q[:, :, list(_LOFI_B2)].transpose(1, 2, 0).reshape(24, -1))
        # Alpha-only channels: value at the cell's lower (row 0..9) and upper (10..19)
        # alpha breakpoint, one column per alpha cell (the beta corners repeat them).
        first = np.arange(self.na - 1) * (self.nb - 1)
        one_d = q[first][:, :, list(_LOFI_B1)]                      # (alpha cells, 4, 10)
        if not (np.array_equal(one_d[:, 0], one_d[:, 1])
                and np.array_equal(one_d[:, 2], one_d[:, 3])):
            raise InputError("lo-fi alpha-only tables must not vary with beta.")
        self.cm_a = _frozen_rows(one_d[:, ::2].transpose(1, 2, 0).reshape(20, -1))


# Packed lo-fi channel order (quad_b):
#   0 cl, 1 cn, 2 dlda, 3 dldr, 4 dnda, 5 dndr, 6 cz0, 7 cxq, 8 cyr, 9 cyp, 10 czq,
#   11 clr, 12 clp, 13 cmq, 14 cnr, 15 cnp.
# Channel-major rows of the batched kernel, in pairs (cn, cl) where the build-up is
# the same for both moments:
_LOFI_B2 = (1, 0, 4, 2, 5, 3)                       # cn cl | dnda dlda | dndr dldr
_LOFI_B1 = (14, 11, 15, 12, 7, 13, 6, 10, 8, 9)     # cnr clr | cnp clp | cxq cmq | cz0 czq cyr cyp


def _frozen_rows(a):
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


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


def packed_hifi_tables(data_dir=None):
    """The hi-fi tables of ``data_dir`` packed for the kernels (cached per folder).

    The argument the point kernel :func:`hifi_point` takes as ``pk``; ``data_dir`` is
    resolved as in :func:`~f16_model.data.resolve_data_dir`.
    """
    return _packed_hifi(_folder_key(data_dir))


def packed_lofi_tables(data_dir=None):
    """The lo-fi tables of ``data_dir`` packed for the kernels (cached per folder).

    The argument the point kernel :func:`lofi_point` takes as ``pk``.
    """
    return _packed_lofi(_folder_key(data_dir))


def _cell_weights(idx, n_cells):
    """Fractional grid index -> (cell index, fraction); extrapolates past the ends."""
    i = np.floor(idx)
    # Same as np.clip(i, 0, n_cells - 1), without its Python-level overhead.
    np.maximum(i, 0.0, out=i)
    np.minimum(i, n_cells - 1, out=i)
    f = idx - i
    return i.astype(np.intp), f


def _corner_weights(fa, fb, out=None):
    """The four bilinear corner weights, one row each -> (4, n)."""
    w = np.empty((4,) + np.shape(fa)) if out is None else out
    return _corner_weights_into(fa, 1.0 - fa, fb, 1.0 - fb, w)


def _corner_weights_into(fa, ga, fb, gb, w):
    """Corner weights ``(ga*gb, ga*fb, fa*gb, fa*fb)`` into the rows of ``w``."""
    np.multiply(ga, gb, out=w[0])
    np.multiply(ga, fb, out=w[1])
    np.multiply(fa, gb, out=w[2])
    np.multiply(fa, fb, out=w[3])
    return w


def _cell_weights_into(x, x0, dx, n_cells, f, i_f, i):
    """``_cell_weights((x - x0) / dx, n_cells)`` into rows: fraction ``f``, cell ``i``.

    ``i_f`` is a float scratch row, ``i`` an intp row; returns ``i``.
    """
    np.subtract(x, x0, out=f)
    f /= dx
    np.floor(f, out=i_f)
    np.maximum(i_f, 0.0, out=i_f)
    np.minimum(i_f, n_cells - 1, out=i_f)
    f -= i_f
    np.copyto(i, i_f, casting="unsafe")
    return i


def _bilinear(quad, cell, fa, fb, nchan):
    """Gather each point's cell row and blend its four corners -> (n, nchan)."""
    g = quad.take(cell, axis=0).reshape(-1, 4, nchan)
    w = _corner_weights(fa, fb, np.empty((fa.shape[0], 4)).T).T
    # Sums the corners in order 0..3 (as every kernel here does).
    return np.einsum("nk,nkc->nc", w, g)


def _corner_sum(g, w, out):
    """``(((0 + w0*g0) + w1*g1) + w2*g2) + w3*g3`` row by row, with plain ufuncs.

    The sum starts from +0, as einsum's does (the sign of a zero result agrees too).
    """
    out = np.multiply(g[0], w[0], out=out)
    out += 0.0
    for k in (1, 2, 3):
        out += g[k] * w[k]
    return out


def _blend_rows(table, cell, w, nchan, g=None, out=None):
    """Channel-major bilinear blend: ``table`` (4*nchan, cells) -> (nchan, n).

    ``g``: optional (4*nchan, n) scratch for the gathered corners; ``out`` (nchan, n).
    The corners are summed in order 0..3, as :func:`_bilinear` does.
    """
    n = np.shape(cell)[0]
    # The cells are in range (clipped by _cell_weights_into), so the mode changes
    # nothing; "wrap" is the fastest of those that write straight into ``g``.
    g = table.take(cell, axis=1, mode="wrap", out=g).reshape(4, nchan, n)
    if n < 2:
        # A length-1 point axis lets einsum iterate differently (another summation
        # order); one point is cheap either way.
        return _corner_sum(g, w, out)
    # The point axis is the contiguous one of every operand, hence the inner loop; the
    # corner axis k is summed in its own order (0..3) for every output element.
    return np.einsum("kn,kcn->cn", w, g, out=out)


def _blend_alpha_rows(table, ia, w, nchan, g=None, out=None):
    """Blend of alpha-only channels (``table`` (2*nchan, alpha cells)) -> (nchan, n).

    The four corner weights multiply the lower, lower, upper and upper alpha values:
    the same products and sums as the packed layout, where beta repeats them.
    ``g``: optional (2*nchan, n) scratch; ``out`` (nchan, n).
    """
    n = np.shape(ia)[0]
    v = table.take(ia, axis=1, mode="wrap", out=g).reshape(2, 1, nchan, n)
    g = np.broadcast_to(v, (2, 2, nchan, n))
    if n < 2:
        return _corner_sum(g.reshape(4, nchan, n), w, out)
    # Corner k = 2*i + j. The iterator orders axes by the weights' strides (the
    # gathered values repeat along j: stride 0): i outer, j inner, points innermost,
    # so every output element sums corners 0, 1, 2, 3 in order.
    return np.einsum("ijn,ijcn->cn", w.reshape(2, 2, n), g, out=out)


def _interp_index(x, xp):
    """``np.interp(x, xp, arange(len(xp)))`` for one float, bit for bit (xp a list)."""
    j = bisect.bisect_right(xp, x) - 1
    if j < 0:
        return 0.0
    last = len(xp) - 1
    if j >= last:
        return float(last)
    if xp[j] == x:
        return float(j)
    slope = (float(j + 1) - float(j)) / (xp[j + 1] - xp[j])
    return slope * (x - xp[j]) + float(j)


def _cell_point(idx, n_cells):
    """:func:`_cell_weights` for one float."""
    i = min(max(math.floor(idx), 0), n_cells - 1)
    return i, idx - i


def _blend_point(quad4, cell, fa, fb):
    """:func:`_bilinear` for one point -> list of nchan floats."""
    g = quad4[cell]
    ga = 1.0 - fa
    gb = 1.0 - fb
    # Summed from +0 in corner order, as einsum sums (see _corner_sum).
    return ((((0.0 + g[0] * (ga * gb)) + g[1] * (ga * fb)) + g[2] * (fa * gb))
            + g[3] * (fa * fb)).tolist()


def interp_hifi_table(alpha_deg, beta_deg, out_of_range="raise", data_dir=None):
    """Interpolate every stacked hi-fi (alpha, beta) channel; mainly for tests.

    Returns an array ``(n, nchan)`` in the packed channel order.
    """
    pk = packed_hifi_tables(data_dir)
    a = check_range("alpha_deg", np.asarray(alpha_deg, float).ravel(),
                    *HIFI_RANGE_DEG["alpha_deg"], out_of_range)
    b = check_range("beta_deg", np.asarray(beta_deg, float).ravel(),
                    *HIFI_RANGE_DEG["beta_deg"], out_of_range)
    ia, fa = _cell_weights(np.interp(a, pk.alpha, pk.ar_alpha), pk.na_cells)
    ib, fb = _cell_weights(np.interp(b, pk.beta, pk.ar_beta), pk.nb_cells)
    return _bilinear(pk.quad, ia * pk.nb_cells + ib, fa, fb, pk.nchan)


def _hifi_totals(rest, b, aileron_deg, rudder_deg, lef_deg, phat, qhat, rhat,
                 cx, cz, cm, cn, cl, eta, cx0, cz0, cm0, cn0, cl0):
    """The hi-fi build-up of the totals from the interpolated tables.

    Shared by :func:`hifi_coefficients` (arrays) and :func:`hifi_point` (floats): the
    same expressions in the same order. ``rest``: the channels after the elevator
    tables, in the packed order.
    """
    (cy, cy_r30, cn_r30, cl_r30, cy_a20, cn_a20, cl_a20,
     cx_lef, cz_lef, cm_lef, cy_lef, cn_lef, cl_lef,
     cy_a20_lef, cn_a20_lef, cl_a20_lef,
     cxq, czq, cmq, cyp, cyr, cnp, cnr, clp, clr, dcnbeta, dclbeta, dcm,
     dcxq_lef, dcmq_lef, dcyp_lef, dcyr_lef, dcnp_lef, dcnr_lef,
     dclp_lef, dclr_lef) = rest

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
    pk = packed_hifi_tables(data_dir)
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
    return _hifi_totals(v[:, pk.i2:].T, b, aileron_deg, rudder_deg, lef_deg, phat, qhat, rhat,
                        cx, cz, cm, cn, cl, eta, cx0, cz0, cm0, cn0, cl0)


def lofi_coefficients(alpha_deg, beta_deg, elevator_deg, aileron_deg, rudder_deg,
                      phat, qhat, rhat, out_of_range="raise", data_dir=None):
    """Lo-fi (Stevens & Lewis, reference variant) total coefficients about the reference point.

    Alpha and elevator extrapolate linearly beyond the tables, as the original.
    ``|beta|`` must stay below 30 deg (``out_of_range='clamp'`` clamps it to 30).
    Arguments and returns as :func:`hifi_coefficients` (no flap input: lo-fi ignores it).
    """
    return lofi_kernel(alpha_deg, beta_deg, elevator_deg, aileron_deg, rudder_deg,
                       phat, qhat, rhat, out_of_range, data_dir)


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


def coefficients_flat(alpha_deg, beta_deg, el, ail, rud, lef, phat, qhat, rhat, hifi,
                      out_of_range, data_dir):
    """Reference-point coefficients of flat arrays, hi-fi and lo-fi rows mixed.

    Parameters
    ----------
    alpha_deg, beta_deg, el, ail, rud, lef, phat, qhat, rhat : ndarray, shape (n,)
        As :func:`hifi_coefficients` takes them (lo-fi rows ignore ``lef``).
    hifi : bool or ndarray of bool, shape (n,)
        :func:`fidelity_mask`'s result: one build-up for all rows, or a mask.
    out_of_range : {'raise', 'clamp'}
    data_dir : path or None

    Returns
    -------
    cx, cy, cz, cl, cm_ref, cn_ref : ndarray, shape (n,)
        An :class:`OutOfTableRangeError` names the row of the whole batch.
    """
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


#: Scratch rows :func:`lofi_kernel` uses (``work``).
LOFI_WORK_ROWS = 64


def lofi_kernel(alpha_deg, beta_deg, elevator_deg, aileron_deg, rudder_deg,
                phat, qhat, rhat, out_of_range, data_dir, out=None, work=None):
    """:func:`lofi_coefficients` writing into ``out`` (6, n) with scratch ``work``.

    ``work``: None or an array of at least ``(LOFI_WORK_ROWS, n)``, C-contiguous rows;
    its contents are overwritten. Returns the six rows of ``out`` in the order of
    :func:`lofi_coefficients`.
    """
    pk = packed_lofi_tables(data_dir)
    if np.isnan(alpha_deg.max() + elevator_deg.max()):
        raise InputError("alpha_deg or elevator_deg is NaN in a lo-fi evaluation.")
    n = alpha_deg.shape[0]
    if out is None:
        out = np.empty((6, n))
    if work is None:
        work = np.empty((LOFI_WORK_ROWS, n))
    b = beta_deg
    absb = np.abs(b, out=work[0])
    bmax = absb.max()
    if not bmax < LOFI_ABS_BETA_MAX_DEG:
        if out_of_range == "clamp" and not np.isnan(bmax):
            b = np.clip(b, -LOFI_ABS_BETA_MAX_DEG, LOFI_ABS_BETA_MAX_DEG)
            np.abs(b, out=absb)
        else:
            bad = ~(absb < LOFI_ABS_BETA_MAX_DEG)
            i = int(np.flatnonzero(bad)[0])
            if np.isnan(b[i]):
                raise InputError(f"beta_deg is NaN at batch index {i}.")
            raise OutOfTableRangeError("beta_deg (lo-fi, |beta| < 30)", b[i],
                                       (-LOFI_ABS_BETA_MAX_DEG, LOFI_ABS_BETA_MAX_DEG), (i,))
    # Rows of work: 0 |beta|, 1-3 fractions, 4-6 floors, 7-11 integer indices and cells,
    # 12-19 corner weights, 20-21 1 - fraction, 22-39 blends, 40-63 gathered corners,
    # then (once blended) 40-44 build-up temporaries.
    fa, fe, fb = work[1], work[2], work[3]
    ints = work[7:12].view(np.intp)
    ia = _cell_weights_into(alpha_deg, pk.a0, pk.da, pk.na - 1, fa, work[4], ints[0])
    ie = _cell_weights_into(elevator_deg, pk.e0, pk.de, pk.ne - 1, fe, work[5], ints[1])
    ib = _cell_weights_into(absb, pk.b0, pk.db, pk.nb - 1, fb, work[6], ints[2])
    we, wb = work[12:16], work[16:20]
    ga = np.subtract(1.0, fa, out=work[20])
    _corner_weights_into(fa, ga, fe, np.subtract(1.0, fe, out=work[21]), we)
    _corner_weights_into(fa, ga, fb, np.subtract(1.0, fb, out=work[21]), wb)
    cell_e = np.multiply(ia, pk.ne - 1, out=ints[3])
    cell_e += ie
    cell_b = np.multiply(ia, pk.nb - 1, out=ints[4])
    cell_b += ib
    e = _blend_rows(pk.cm_e, cell_e, we, 2, work[40:48], work[22:24])      # cx, cm
    t2 = _blend_rows(pk.cm_b2, cell_b, wb, 6, work[40:64], work[24:30])    # see _LOFI_B2
    t1 = _blend_alpha_rows(pk.cm_a, ia, wb, 10, work[40:60], work[30:40])  # see _LOFI_B1
    sgn = np.sign(b, out=work[40])
    da_n = np.divide(aileron_deg, 21.5, out=work[41])
    dr_n = np.divide(rudder_deg, 30.0, out=work[42])
    tmp = work[43:45]
    t = tmp[0]
    # Rows of out: cx, cm_ref, cn_ref, cl, cz, cy.
    # cn_ref, cl = sgn*(cn, cl) + (dnda, dlda)*da_n + (dndr, dldr)*dr_n
    #              + rhat*(cnr, clr) + phat*(cnp, clp), summed left to right.
    nl = np.multiply(t2[0:2], sgn, out=out[2:4])
    np.multiply(t2[2:4], da_n, out=tmp)
    nl += tmp
    np.multiply(t2[4:6], dr_n, out=tmp)
    nl += tmp
    np.multiply(t1[0:2], rhat, out=tmp)
    nl += tmp
    np.multiply(t1[2:4], phat, out=tmp)
    nl += tmp
    # cx, cm_ref = (cx, cm) + qhat*(cxq, cmq)
    xm = np.multiply(t1[4:6], qhat, out=out[0:2])
    xm += e
    # cz = cz0*(1 - (b/57.3)**2) - 0.19*el/25 + qhat*czq
    cz_t = np.divide(b, 57.3, out=out[4])
    np.multiply(cz_t, cz_t, out=cz_t)
    np.subtract(1.0, cz_t, out=cz_t)
    cz_t *= t1[6]
    np.multiply(elevator_deg, 0.19, out=t)
    t /= 25.0
    cz_t -= t
    np.multiply(t1[7], qhat, out=t)
    cz_t += t
    # cy = -0.02*b + 0.021*da_n + 0.086*dr_n + rhat*cyr + phat*cyp
    cy_t = np.multiply(b, -0.02, out=out[5])
    np.multiply(da_n, 0.021, out=t)
    cy_t += t
    np.multiply(dr_n, 0.086, out=t)
    cy_t += t
    np.multiply(t1[8], rhat, out=t)
    cy_t += t
    np.multiply(t1[9], phat, out=t)
    cy_t += t
    return out[0], out[5], out[4], out[3], out[1], out[2]


def lofi_point(alpha_deg, beta_deg, elevator_deg, aileron_deg, rudder_deg,
               phat, qhat, rhat, pk):
    """:func:`lofi_coefficients` for one point of Python floats, bit for bit.

    ``pk`` is :func:`packed_lofi_tables`. Returns None where the batched kernel must
    decide (``|beta| >= 30``).
    """
    b = beta_deg
    absb = abs(b)
    if not absb < LOFI_ABS_BETA_MAX_DEG:
        return None
    ia, fa = _cell_point((alpha_deg - pk.a0) / pk.da, pk.na - 1)
    ie, fe = _cell_point((elevator_deg - pk.e0) / pk.de, pk.ne - 1)
    ib, fb = _cell_point((absb - pk.b0) / pk.db, pk.nb - 1)
    cx, cm = _blend_point(pk.quad_e4, ia * (pk.ne - 1) + ie, fa, fe)
    (cl, cn, dlda, dldr, dnda, dndr, cz0,
     cxq, cyr, cyp, czq, clr, clp, cmq, cnr, cnp) = _blend_point(
        pk.quad_b4, ia * (pk.nb - 1) + ib, fa, fb)
    sgn = 1.0 if b > 0.0 else (-1.0 if b < 0.0 else 0.0)
    da_n = aileron_deg / 21.5
    dr_n = rudder_deg / 30.0
    cx_t = cx + qhat * cxq
    cz_t = cz0 * (1.0 - (b / 57.3) * (b / 57.3)) - 0.19 * elevator_deg / 25.0 + qhat * czq
    cm_ref = cm + qhat * cmq
    cy_t = -0.02 * b + 0.021 * da_n + 0.086 * dr_n + rhat * cyr + phat * cyp
    cn_ref = sgn * cn + dnda * da_n + dndr * dr_n + rhat * cnr + phat * cnp
    cl_t = sgn * cl + dlda * da_n + dldr * dr_n + rhat * clr + phat * clp
    return cx_t, cy_t, cz_t, cl_t, cm_ref, cn_ref


def hifi_point(alpha_deg, beta_deg, elevator_deg, aileron_deg, rudder_deg, lef_deg,
               phat, qhat, rhat, pk):
    """:func:`hifi_coefficients` for one point of Python floats, bit for bit.

    ``pk`` is :func:`packed_hifi_tables`. Returns None where the batched kernel must
    decide (outside the tables).
    """
    a, b, dh = alpha_deg, beta_deg, elevator_deg
    for x, (low, high) in ((a, HIFI_RANGE_DEG["alpha_deg"]), (b, HIFI_RANGE_DEG["beta_deg"]),
                           (dh, HIFI_RANGE_DEG["elevator_deg"])):
        if not low <= x <= high:
            return None
    ia, fa = _cell_point(_interp_index(a, pk.alpha_list), pk.na_cells)
    ib, fb = _cell_point(_interp_index(b, pk.beta_list), pk.nb_cells)
    v = _blend_point(pk.quad4, ia * pk.nb_cells + ib, fa, fb)

    # Elevator axes: of the hat weights only those at j and j+1 can be non-zero.
    n1, n2 = pk.n1, pk.n2
    x1 = _interp_index(dh, pk.dh1_list)
    x2 = _interp_index(dh, pk.dh2_list)
    j1 = min(int(x1), n1 - 2)
    j2 = min(int(x2), n2 - 2)
    u1 = max(0.0, 1.0 - abs(x1 - j1))
    v1 = max(0.0, 1.0 - abs(x1 - (j1 + 1)))
    u2 = max(0.0, 1.0 - abs(x2 - j2))
    v2 = max(0.0, 1.0 - abs(x2 - (j2 + 1)))
    k1, k2 = pk.k0_1, pk.k0_2
    cx = u1 * v[j1] + v1 * v[j1 + 1]
    cz = u1 * v[n1 + j1] + v1 * v[n1 + j1 + 1]
    cm = u1 * v[2 * n1 + j1] + v1 * v[2 * n1 + j1 + 1]
    i1 = pk.i1
    cn = u2 * v[i1 + j2] + v2 * v[i1 + j2 + 1]
    cl = u2 * v[i1 + n2 + j2] + v2 * v[i1 + n2 + j2 + 1]
    # The batched kernel's matrix product on the same weights: one row makes it a BLAS
    # dot, as hifi_coefficients of one row does (which may round the last bit of
    # eta otherwise than the product over a batch does).
    eta = float(np.maximum(0.0, 1.0 - np.abs(x1 - pk.ar1)) @ pk.eta)
    cx0, cz0, cm0 = v[k1], v[n1 + k1], v[2 * n1 + k1]
    cn0, cl0 = v[i1 + k2], v[i1 + n2 + k2]
    return _hifi_totals(v[pk.i2:], b, aileron_deg, rudder_deg, lef_deg, phat, qhat, rhat,
                        cx, cz, cm, cn, cl, eta, cx0, cz0, cm0, cn0, cl0)


# The former private names, kept so that existing callers (tests, benchmarks, notebooks)
# go on working; modules of the package import the public names above.
_get_hifi = packed_hifi_tables
_get_lofi = packed_lofi_tables
_lofi_kernel = lofi_kernel
_lofi_point = lofi_point
_hifi_point = hifi_point
