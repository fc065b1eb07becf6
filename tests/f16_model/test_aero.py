"""Aerodynamic build-up against an independent re-implementation of the README."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from f16_model.aero import (
    HIFI_RANGE_DEG,
    hifi_coefficients,
    interp_hifi_table,
    lofi_coefficients,
)
from f16_model.data import load_hifi_tables
from f16_model.errors import InputError, OutOfTableRangeError

from .reference_impl import hifi_reference, lofi_reference


def _random_inputs(rng, n, hifi=True):
    a = rng.uniform(-20, 45, n) if hifi else rng.uniform(-15, 55, n)
    b = rng.uniform(-30, 30, n) if hifi else rng.uniform(-29.9, 29.9, n)
    dh = rng.uniform(-25, 25, n) if hifi else rng.uniform(-30, 30, n)
    ail = rng.uniform(-21.5, 21.5, n)
    rud = rng.uniform(-30, 30, n)
    lef = rng.uniform(0, 25, n)
    rates = rng.uniform(-0.05, 0.05, (3, n))
    return a, b, dh, ail, rud, lef, rates


def test_hifi_matches_independent_build_up(rng):
    a, b, dh, ail, rud, lef, (ph, qh, rh) = _random_inputs(rng, 400)
    # include exact breakpoints and the range edges
    a[:5] = [-20, 45, 0, 10, 42.5]
    b[:5] = [-30, 30, 0, -10, 2]
    dh[:5] = [-25, 25, 0, 10, -10]
    got = hifi_coefficients(a, b, dh, ail, rud, lef, ph, qh, rh)
    want = hifi_reference(a, b, dh, ail, rud, lef, ph, qh, rh)
    for g, w in zip(got, want):
        assert_allclose(g, w, rtol=1e-12, atol=1e-14)


def test_lofi_matches_independent_build_up_with_extrapolation(rng):
    a, b, dh, ail, rud, _, (ph, qh, rh) = _random_inputs(rng, 400, hifi=False)
    b[:3] = [0.0, 5.0, -25.0]
    got = lofi_coefficients(a, b, dh, ail, rud, ph, qh, rh)
    want = lofi_reference(a, b, dh, ail, rud, ph, qh, rh)
    for g, w in zip(got, want):
        assert_allclose(g, w, rtol=1e-12, atol=1e-14)


def test_interpolation_exact_at_grid_points_and_linear_between():
    raw = load_hifi_tables()
    A, B = np.meshgrid(raw.axes["a2"], raw.axes["b"], indexing="ij")
    v = interp_hifi_table(A.ravel(), B.ravel())
    # channel 0..4 are Cx at the five DH1 slices
    assert np.array_equal(v[:, :5].reshape(14, 19, 5), raw.tables["cx"][:14])
    # midpoints in alpha: the mean of the neighbours (linear between)
    am = 0.5 * (raw.axes["a2"][:-1] + raw.axes["a2"][1:])
    mid = interp_hifi_table(am, np.zeros_like(am))[:, 2]
    j0 = list(raw.axes["b"]).index(0.0)
    want = 0.5 * (raw.tables["cx"][:13, j0, 2] + raw.tables["cx"][1:14, j0, 2])
    assert_allclose(mid, want, rtol=0, atol=1e-15)


@pytest.mark.parametrize("name,idx,value", [("alpha_deg", 0, 45.5), ("alpha_deg", 0, -20.01),
                                            ("beta_deg", 1, 31.0), ("elevator_deg", 2, -26.0)])
def test_hifi_out_of_range_raises_with_range(name, idx, value):
    args = [np.array([5.0, 5.0]), np.array([0.0, 0.0]), np.array([0.0, 0.0])]
    args[idx] = np.array([1.0, value])
    z = np.zeros(2)
    with pytest.raises(OutOfTableRangeError) as ei:
        hifi_coefficients(*args, z, z, z, z, z, z)
    err = ei.value
    lo, hi = HIFI_RANGE_DEG[name]
    assert err.variable == name and err.value == value and err.index == (1,)
    assert err.valid_range == (lo, hi)
    assert f"[{lo:g}, {hi:g}]" in str(err) and "clamp" in str(err)


def test_hifi_clamp_mode_equals_edge_value():
    z = np.zeros(1)
    over = hifi_coefficients(np.array([60.0]), np.array([40.0]), np.array([-30.0]),
                             z, z, z, z, z, z, out_of_range="clamp")
    edge = hifi_coefficients(np.array([45.0]), np.array([30.0]), np.array([-25.0]),
                             z, z, z, z, z, z)
    assert_allclose(np.array(over), np.array(edge), rtol=0, atol=0)


def test_nan_raises_input_error():
    z = np.zeros(1)
    with pytest.raises(InputError, match="NaN"):
        hifi_coefficients(np.array([np.nan]), z, z, z, z, z, z, z, z)
    with pytest.raises(InputError, match="NaN"):
        lofi_coefficients(np.array([np.nan]), z, z, z, z, z, z, z)


def test_lofi_beta_limit_and_alpha_extrapolation():
    z = np.zeros(1)
    with pytest.raises(OutOfTableRangeError, match=r"\|beta\| < 30"):
        lofi_coefficients(np.array([5.0]), np.array([30.0]), z, z, z, z, z, z)
    # linear extrapolation beyond 45 deg continues the last segment
    c = [lofi_coefficients(np.array([a]), z, z, z, z, z, z, z)[2][0] for a in (40, 45, 55)]
    assert_allclose(c[2] - c[1], 2 * (c[1] - c[0]), rtol=1e-12)


def test_lofi_sign_beta_relabelling():
    """Cl, Cn flip with sign(beta) (0 at beta = 0); control derivatives do not."""
    a = np.full(3, 10.0)
    b = np.array([-7.0, 0.0, 7.0])
    z = np.zeros(3)
    _, _, _, cl, _, cn = lofi_coefficients(a, b, z, z, z, z, z, z)
    assert cl[1] == 0.0 and cn[1] == 0.0
    assert_allclose(cl[0], -cl[2], rtol=1e-15)
    ail = np.full(3, 10.0)
    _, _, _, cl_a, _, _ = lofi_coefficients(a, b, z, ail, z, z, z, z)
    assert_allclose(cl_a[0] - cl[0], cl_a[2] - cl[2], rtol=1e-13)
