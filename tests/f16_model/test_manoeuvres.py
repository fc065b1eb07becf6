"""Tests of the flight-test manoeuvre input generators."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from f16_model.errors import InputError
from f16_model.manoeuvres import (
    EDGE_TOLERANCE_S,
    ManoeuvreInput,
    bank_to_bank,
    doublet,
    manoeuvre_duration_s,
    multisine,
    one_two_one,
    pulse_train,
    schroeder_phases_rad,
    three_two_one_one,
)

FS_HZ = 100
T_S = np.arange(20 * FS_HZ) * 0.01          # 0 .. 19.99 s at 100 Hz
A = 1.5                                     # exact in binary
DT = 0.5                                    # 50 samples


def _runs(u):
    """Run-length encode a signal: list of (value, n_samples)."""
    change = np.flatnonzero(np.diff(u) != 0.0) + 1
    bounds = np.concatenate(([0], change, [u.size]))
    return [(float(u[i]), int(j - i)) for i, j in zip(bounds[:-1], bounds[1:])]


# ------------------------------------------------------------------------- shapes
def test_3211_shape():
    u = three_two_one_one(T_S, A, DT, start_s=5.0)
    assert u.shape == T_S.shape
    # 5 s of zeros, 150 +A, 100 -A, 50 +A, 50 -A, then zeros to the end (20 - 5 - 3.5 s).
    assert _runs(u) == [(0.0, 500), (A, 150), (-A, 100), (A, 50), (-A, 50), (0.0, 1150)]
    assert_allclose(np.sum(u) * 0.01, A * DT, rtol=1e-12, atol=0)


def test_121_shape_and_zero_mean():
    u = one_two_one(T_S, A, DT, start_s=5.0)
    assert _runs(u) == [(0.0, 500), (A, 50), (-A, 100), (A, 50), (0.0, 1300)]
    assert np.sum(u) == 0.0


def test_doublet_shape_and_zero_mean():
    u = doublet(T_S, A, DT, start_s=5.0)
    assert _runs(u) == [(0.0, 500), (A, 50), (-A, 50), (0.0, 1400)]
    assert np.sum(u) == 0.0


def test_bank_to_bank_shape_and_zero_mean():
    u = bank_to_bank(T_S, A, DT, hold_s=2.0, start_s=5.0)
    assert _runs(u) == [(0.0, 500), (A, 50), (0.0, 200), (-A, 100), (0.0, 200), (A, 50),
                        (0.0, 900)]
    assert np.sum(u) == 0.0


def test_bank_to_bank_without_hold():
    u = bank_to_bank(T_S, A, DT, hold_s=0.0, start_s=5.0)
    assert _runs(u) == [(0.0, 500), (A, 50), (-A, 100), (A, 50), (0.0, 1300)]


def test_pulse_train_generic_with_gap_and_empty_pulse():
    u = pulse_train(T_S, 2.0, 0.25, multiples=[2, 0, 1, 3], signs=[-1, 1, 0, 1], start_s=1.0)
    assert _runs(u) == [(0.0, 100), (-2.0, 50), (0.0, 25), (2.0, 75), (0.0, 1750)]


def test_edges_robust_to_arange_time_vector():
    # np.arange(0, 20, 0.01) accumulates floating-point error near the edges.
    t = np.arange(0, 20, 0.01)
    u = three_two_one_one(t, A, DT, start_s=5.0)
    assert _runs(u) == [(0.0, 500), (A, 150), (-A, 100), (A, 50), (-A, 50), (0.0, 1150)]


def test_half_open_edges():
    # A sample exactly on an edge (within the tolerance) belongs to the later pulse.
    t = np.array([4.999, 5.0 - 0.1 * EDGE_TOLERANCE_S, 5.5 - 0.1 * EDGE_TOLERANCE_S, 6.0, 6.5])
    assert_allclose(doublet(t, A, DT, start_s=5.0), [0.0, A, -A, 0.0, 0.0], rtol=0, atol=0)


def test_durations():
    for kind, n in [("3211", 7), ("121", 4), ("doublet", 2)]:
        assert_allclose(manoeuvre_duration_s(kind, DT), n * DT, rtol=1e-15)
    assert_allclose(manoeuvre_duration_s("bank_to_bank", DT, hold_s=1.5), 4 * DT + 3.0, rtol=1e-15)
    assert_allclose(manoeuvre_duration_s("3211", np.array([0.2, 0.5])), [1.4, 3.5], rtol=1e-15)


def test_zero_before_start_and_after_end():
    for fn in (three_two_one_one, one_two_one, doublet):
        u = fn(T_S, A, DT, start_s=2.0)
        assert np.all(u[T_S < 2.0 - 1e-6] == 0.0)
    u = three_two_one_one(T_S, A, DT, start_s=2.0)
    assert np.all(u[T_S >= 2.0 + 3.5 - 1e-6] == 0.0)
    assert np.all(u[(T_S >= 2.0 - 1e-6) & (T_S < 5.5 - 1e-6)] != 0.0)


# --------------------------------------------------------------------- broadcasting
@pytest.mark.parametrize("fn", [three_two_one_one, one_two_one, doublet, bank_to_bank])
def test_broadcast_amplitudes_and_widths(fn):
    amps = np.array([[1.0], [-2.0], [0.5]])          # (3, 1)
    widths = np.array([0.3, 0.5])                     # (2,)
    u = fn(T_S, amps, widths)
    assert u.shape == (3, 2, T_S.size)
    for i in range(3):
        for j in range(2):
            assert_allclose(u[i, j], fn(T_S, amps[i, 0], widths[j]), rtol=0, atol=0)


def test_multisine_broadcast_amplitudes():
    amps = np.array([1.0, 2.5, -3.0])
    f = [0.2, 0.4, 0.6]
    u = multisine(T_S, amps, f)
    assert u.shape == (3, T_S.size)
    for i, a in enumerate(amps):
        assert_allclose(u[i], multisine(T_S, a, f), rtol=1e-14, atol=1e-14)


# ------------------------------------------------------------------------ multisine
def test_multisine_peak_window_and_spectrum():
    f = np.array([0.2, 0.6, 1.0, 1.4, 2.2])
    amp = 2.0
    u = multisine(T_S, amp, f, start_s=5.0)          # default window: 1/0.2 = 5 s
    inside = (T_S >= 5.0 - 1e-6) & (T_S < 10.0 - 1e-6)
    assert inside.sum() == 500
    assert np.all(u[~inside] == 0.0)
    assert_allclose(np.max(np.abs(u)), amp, rtol=1e-12)
    # The window holds a whole number of periods of every sine: energy only at f.
    spec = np.abs(np.fft.rfft(u[inside])) ** 2
    freqs = np.fft.rfftfreq(500, d=0.01)
    at_f = np.isin(np.round(freqs, 9), np.round(f, 9))
    assert at_f.sum() == f.size
    assert np.all(spec[at_f] > 1e-3 * spec.sum())
    assert_allclose(spec[~at_f].sum() / spec.sum(), 0.0, rtol=0, atol=1e-20)
    # The components have equal amplitude.
    assert_allclose(spec[at_f], spec[at_f][0], rtol=1e-9)


def test_multisine_default_schroeder_phases():
    f = np.array([0.5, 1.0, 1.5])
    k = np.arange(1, 4)
    phi = -np.pi * k * (k - 1) / 3
    assert_allclose(schroeder_phases_rad(3), phi, rtol=0, atol=1e-15)
    u = multisine(T_S, 1.0, f, start_s=3.0, duration_s=4.0)
    inside = (T_S >= 3.0 - 1e-6) & (T_S < 7.0 - 1e-6)
    raw = np.sin(2 * np.pi * f[:, None] * (T_S[inside] - 3.0) + phi[:, None]).sum(axis=0)
    assert_allclose(u[inside], raw / np.max(np.abs(raw)), rtol=1e-12, atol=1e-12)
    assert np.all(u[~inside] == 0.0)


def test_multisine_custom_phases():
    u = multisine(T_S, 1.0, [1.0], start_s=0.0, duration_s=2.0, phases_rad=[np.pi / 2])
    inside = T_S < 2.0 - 1e-6
    assert_allclose(u[inside], np.cos(2 * np.pi * T_S[inside]), rtol=0, atol=1e-12)


# ------------------------------------------------------------------ ManoeuvreInput
def test_manoeuvre_input_dispatch():
    cases = [
        (ManoeuvreInput("3211", A, DT), three_two_one_one(T_S, A, DT), 8.5),
        (ManoeuvreInput("121", A, DT, start_s=2.0), one_two_one(T_S, A, DT, 2.0), 4.0),
        (ManoeuvreInput("doublet", A, DT), doublet(T_S, A, DT), 6.0),
        (ManoeuvreInput("bank_to_bank", A, DT, hold_s=1.0), bank_to_bank(T_S, A, DT, 1.0), 9.0),
        (ManoeuvreInput("multisine", A, 0.0, frequencies_hz=(0.25, 0.5)),
         multisine(T_S, A, [0.25, 0.5]), 9.0),
    ]
    for mi, expected, end_s in cases:
        assert_allclose(mi.signal(T_S), expected, rtol=0, atol=0)
        assert_allclose(mi.end_s, end_s, rtol=1e-15)


def test_manoeuvre_input_is_frozen_and_hashable():
    mi = ManoeuvreInput("multisine", 1.0, 0.0, frequencies_hz=[0.5, 1.0])
    assert mi.frequencies_hz == (0.5, 1.0)
    hash(mi)
    with pytest.raises(AttributeError):
        mi.amplitude = 2.0


def test_manoeuvre_input_unknown_kind_lists_valid_kinds():
    kinds = "valid kinds.*3211.*121.*doublet.*bank_to_bank.*multisine"
    with pytest.raises(InputError, match=kinds):
        ManoeuvreInput("sweep", 1.0, 0.5)
    with pytest.raises(InputError, match="frequenc"):
        ManoeuvreInput("multisine", 1.0, 0.5)


# ----------------------------------------------------------------------- bad input
@pytest.mark.parametrize("t, match", [
    (np.array([0.0, 0.1, 0.1, 0.2]), "strictly increasing"),
    (np.array([0.0, 0.2, 0.1]), "strictly increasing"),
    (np.array([0.0, np.nan, 0.2]), "NaN"),
    (np.zeros((2, 3)), "1-D"),
])
def test_bad_time_vector(t, match):
    with pytest.raises(InputError, match=match):
        doublet(t, 1.0, 0.5)
    with pytest.raises(InputError, match=match):
        multisine(t, 1.0, [1.0])


def test_bad_pulse_arguments():
    with pytest.raises(InputError, match=r"pulse_width_s = -0.5 s .* > 0"):
        three_two_one_one(T_S, 1.0, -0.5)
    with pytest.raises(InputError, match="pulse_width_s"):
        doublet(T_S, 1.0, np.array([0.5, 0.0]))
    with pytest.raises(InputError, match="amplitude.*NaN"):
        one_two_one(T_S, np.nan, 0.5)
    with pytest.raises(InputError, match="pulse_width_s.*NaN"):
        one_two_one(T_S, 1.0, np.nan)
    with pytest.raises(InputError, match="broadcast"):
        doublet(T_S, np.ones(3), np.full(2, 0.5))
    with pytest.raises(InputError, match="hold_s.*>= 0"):
        bank_to_bank(T_S, 1.0, 0.5, hold_s=-1.0)
    with pytest.raises(InputError, match="start_s"):
        doublet(T_S, 1.0, 0.5, start_s=np.inf)
    with pytest.raises(InputError, match="same shape"):
        pulse_train(T_S, 1.0, 0.5, [1, 2], [1])
    with pytest.raises(InputError, match=">= 0"):
        pulse_train(T_S, 1.0, 0.5, [1, -2], [1, -1])
    with pytest.raises(InputError, match="valid kinds"):
        manoeuvre_duration_s("multisine", 0.5)
    with pytest.raises(InputError, match="pulse_width_s"):
        manoeuvre_duration_s("3211", 0.0)


def test_bad_multisine_arguments():
    with pytest.raises(InputError, match="> 0 Hz"):
        multisine(T_S, 1.0, [0.5, -1.0])
    with pytest.raises(InputError, match="non-empty"):
        multisine(T_S, 1.0, [])
    with pytest.raises(InputError, match="duration_s.*> 0"):
        multisine(T_S, 1.0, [0.5], duration_s=0.0)
    with pytest.raises(InputError, match="phases_rad"):
        multisine(T_S, 1.0, [0.5, 1.0], phases_rad=[0.0])
    with pytest.raises(InputError, match="zero at every sample"):
        multisine(np.array([5.0, 30.0]), 1.0, [0.1])   # one sample in window, sin(0) = 0
