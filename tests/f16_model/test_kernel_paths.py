"""The fast paths of the kernel give the same bits as the general ones.

* ``nlplant`` of one row runs in Python floats (``_nlplant_point``); it must equal the
  numpy kernel (``_nlplant_batch``) on the same row exactly.
* The lo-fi coefficients gather channel-major and blend with einsum; they must equal
  the packed row-layout formulation (the previous kernel, kept here) exactly.
* The in-place equations of motion never write to their inputs.
"""

import numpy as np
import pytest

import f16_model.aero as aero
import f16_model.dynamics as dyn
from f16_model import DEFAULT_PARAMS, nlplant
from f16_model.units import DEG2RAD


def _rows(rng, n, flag):
    xu = np.zeros((n, 18))
    xu[:, 0:2] = rng.uniform(-1e4, 1e4, (n, 2))
    xu[:, 2] = rng.uniform(0, 45000, n)
    xu[:, 3] = rng.uniform(-1.0, 1.0, n)
    xu[:, 4] = rng.uniform(-0.5, 0.5, n)
    xu[:, 5] = rng.uniform(-3, 3, n)
    xu[:, 6] = rng.uniform(200, 900, n)
    if flag:
        xu[:, 7] = rng.uniform(-20, 45, n) * DEG2RAD
        xu[:, 8] = rng.uniform(-30, 30, n) * DEG2RAD
        xu[:, 13] = rng.uniform(-25, 25, n)
    else:   # lo-fi extrapolates in alpha and elevator
        xu[:, 7] = rng.uniform(-20, 60, n) * DEG2RAD
        xu[:, 8] = rng.uniform(-29.9, 29.9, n) * DEG2RAD
        xu[:, 13] = rng.uniform(-35, 35, n)
    xu[:, 9:12] = rng.uniform(-1, 1, (n, 3))
    xu[:, 12] = rng.uniform(1000, 19000, n)
    xu[:, 14] = rng.uniform(-21.5, 21.5, n)
    xu[:, 15] = rng.uniform(-30, 30, n)
    xu[:, 16] = rng.uniform(0, 25, n)
    xu[:, 17] = flag
    # breakpoints and zeros: exact table nodes, beta = 0 (sign 0), level wings
    xu[:4, 7] = np.array([0.0, 10.0, -10.0, 45.0 if flag else 55.0]) * DEG2RAD
    xu[:4, 8] = np.array([0.0, -10.0, 2.0, 0.0]) * DEG2RAD
    xu[:4, 13] = [0.0, -25.0, 10.0, 25.0] if flag else [0.0, -24.0, 12.0, 30.0]
    xu[:2, 3:6] = 0.0
    xu[:2, 9:12] = 0.0
    return xu


@pytest.mark.parametrize("flag", [1.0, 0.0])
def test_one_row_path_equals_the_batched_kernel_bit_for_bit(rng, flag):
    xu = _rows(rng, 200, flag)
    for row in xu:
        fast = nlplant(row)
        assert dyn._nlplant_point(row.tolist(), None, None) is not None
        assert np.array_equal(fast, dyn._nlplant_batch(row[None])[0])
        assert np.array_equal(nlplant(row[None]), fast[None])


@pytest.mark.parametrize("flag", [1.0, 0.0])
def test_one_row_path_with_other_scalar_parameters(rng, flag):
    p = DEFAULT_PARAMS.replace(heng_slugft2ps=160.0).with_weight(25000.0, 0.27)
    for row in _rows(rng, 30, flag):
        assert np.array_equal(nlplant(row, p), dyn._nlplant_batch(row[None], p)[0])


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")
@pytest.mark.parametrize("flag", [1.0, 0.0])
def test_one_row_path_declines_what_it_does_not_reproduce(rng, flag):
    row = _rows(rng, 8, flag)[5]
    cases = []
    for col, value in ((3, np.nan), (11, np.inf), (17, 0.5 + flag), (8, 40 * DEG2RAD)):
        bad = row.copy()
        bad[col] = value
        cases.append((bad, None))
    cases.append((row, DEFAULT_PARAMS.with_weight(np.array([22000.0]))))   # per-row params
    for bad, params in cases:
        assert dyn._nlplant_point(bad.tolist(), params, None) is None
        clamp = nlplant(bad[None], params, out_of_range="clamp")
        assert np.array_equal(clamp, dyn._nlplant_batch(bad[None], params, "clamp"),
                              equal_nan=True)


def test_floored_airspeed_batch_and_rows_agree(rng):
    xu = _rows(rng, 40, 0.0)
    xu[::3, 6] = np.linspace(-5.0, 0.02, len(xu[::3]))
    batch = nlplant(xu)
    assert np.array_equal(batch, np.array([nlplant(r) for r in xu]))


def test_lofi_rows_equal_the_batch_bit_for_bit(rng):
    # Lo-fi has no BLAS product (hi-fi's eta uses one, and a single row may round its
    # last bit differently there), so every row must match exactly.
    xu = _rows(rng, 64, 0.0)
    assert np.array_equal(nlplant(xu), np.array([nlplant(r) for r in xu]))


def _lofi_packed(a, b, el, ail, rud, ph, qh, rh):
    """The previous lo-fi kernel: one packed row gather per grid, einsum over corners."""
    pk = aero.packed_lofi_tables(None)
    ia, fa = aero._cell_weights((a - pk.a0) / pk.da, pk.na - 1)
    ie, fe = aero._cell_weights((el - pk.e0) / pk.de, pk.ne - 1)
    ib, fb = aero._cell_weights((np.abs(b) - pk.b0) / pk.db, pk.nb - 1)
    cx, cm = aero._bilinear(pk.quad_e, ia * (pk.ne - 1) + ie, fa, fe, 2).T
    (cl, cn, dlda, dldr, dnda, dndr, cz0,
     cxq, cyr, cyp, czq, clr, clp, cmq, cnr, cnp) = aero._bilinear(
        pk.quad_b, ia * (pk.nb - 1) + ib, fa, fb, 16).T
    sgn = np.sign(b)
    da_n = ail / 21.5
    dr_n = rud / 30.0
    return (cx + qh * cxq,
            -0.02 * b + 0.021 * da_n + 0.086 * dr_n + rh * cyr + ph * cyp,
            cz0 * (1.0 - (b / 57.3) ** 2) - 0.19 * el / 25.0 + qh * czq,
            sgn * cl + dlda * da_n + dldr * dr_n + rh * clr + ph * clp,
            cm + qh * cmq,
            sgn * cn + dnda * da_n + dndr * dr_n + rh * cnr + ph * cnp)


@pytest.mark.parametrize("n", [1, 2, 3, 17, 1000])
def test_lofi_kernel_equals_the_packed_formulation_bit_for_bit(rng, n):
    a = rng.uniform(-25, 70, n)
    b = rng.uniform(-29.9, 29.9, n)
    el = rng.uniform(-40, 40, n)
    ail, rud = rng.uniform(-21.5, 21.5, n), rng.uniform(-30, 30, n)
    ph, qh, rh = rng.uniform(-0.05, 0.05, (3, n))
    got = aero.lofi_coefficients(a, b, el, ail, rud, ph, qh, rh)
    want = _lofi_packed(a, b, el, ail, rud, ph, qh, rh)
    for g, w in zip(got, want):
        assert np.array_equal(g, w)
    # clamped beta goes through the same kernel
    b2 = b.copy()
    b2[::2] = 45.0
    got = aero.lofi_coefficients(a, b2, el, ail, rud, ph, qh, rh, out_of_range="clamp")
    want = _lofi_packed(a, np.clip(b2, -30, 30), el, ail, rud, ph, qh, rh)
    for g, w in zip(got, want):
        assert np.array_equal(g, w)


@pytest.mark.parametrize("n", [1, 2, 3, 7, 64, 1000])
def test_blends_sum_the_corners_in_order(rng, n):
    pk = aero.packed_lofi_tables(None)
    ia = rng.integers(0, pk.na - 1, n)
    cell = ia * (pk.nb - 1) + rng.integers(0, pk.nb - 1, n)
    w = aero._corner_weights(rng.uniform(-0.5, 1.5, n), rng.uniform(0, 1, n))
    g = pk.cm_b2.take(cell, axis=1).reshape(4, 6, n)
    want = (((0.0 + w[0] * g[0]) + w[1] * g[1]) + w[2] * g[2]) + w[3] * g[3]
    assert np.array_equal(aero._blend_rows(pk.cm_b2, cell, w, 6), want)
    v = pk.cm_a.take(ia, axis=1).reshape(2, 10, n)
    want = (((0.0 + w[0] * v[0]) + w[1] * v[0]) + w[2] * v[1]) + w[3] * v[1]
    assert np.array_equal(aero._blend_alpha_rows(pk.cm_a, ia, w, 10), want)


@pytest.mark.parametrize("fidelity", [True, False])
def test_plant_flat_does_not_write_to_aliased_inputs(rng, fidelity):
    n = 50
    xu = _rows(rng, n, float(fidelity))
    zero = np.zeros(n)
    # trim passes one zero array for several states, as here
    x = [zero, zero, xu[:, 2].copy(), zero, xu[:, 4].copy(), zero, xu[:, 6].copy(),
         xu[:, 7].copy(), zero, zero, zero, zero]
    u = [xu[:, 12].copy(), xu[:, 13].copy(), zero, zero, xu[:, 16].copy()]
    before = [v.copy() for v in x + u]
    p = DEFAULT_PARAMS.broadcast_flat((n,))
    out = dyn.plant_flat(x, u, fidelity, p)
    assert all(np.array_equal(v, w) for v, w in zip(x + u, before))
    fresh = dyn.plant_flat([v.copy() for v in x], [v.copy() for v in u], fidelity, p)
    for key in ("xdot", "nx_g", "nz_g", "udot_fps2", "az_fps2"):
        assert np.array_equal(out[key], fresh[key])


def test_scalar_parameters_are_cached_and_refused_for_arrays():
    p = DEFAULT_PARAMS.replace(xcg=0.31)
    s = p._scalars()
    assert s is p._scalars() and s["xcg"] == 0.31 and isinstance(s["mass_slug"], float)
    assert DEFAULT_PARAMS.with_weight(np.array([20000.0, 21000.0]))._scalars() is None
