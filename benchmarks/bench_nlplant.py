"""nlplant evaluations per second, hi-fi and lo-fi, at batch sizes 1, 100 and 10,000.

Baseline measured in the same run: a naive port that interpolates every table with
its own scipy ``RegularGridInterpolator`` (one search and gather per table), through
the same equations of motion. The original C model's figures (13.8 us per hi-fi call,
0.33 us per lo-fi call on one core, quoted in the issue) are printed for reference.

Run: ``python benchmarks/bench_nlplant.py``
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _timing import best_time_s  # noqa: E402

import f16_model.dynamics as plant_mod  # noqa: E402
from f16_model import nlplant  # noqa: E402
from tests.f16_model.reference_impl import hifi_reference  # noqa: E402

C_HIFI_PER_S = 1 / 13.8e-6
C_LOFI_PER_S = 1 / 0.33e-6


def random_xu(n, flag, seed=0):
    rng = np.random.default_rng(seed)
    xu = np.zeros((n, 18))
    xu[:, 2] = rng.uniform(0, 40000, n)
    xu[:, 3:6] = rng.uniform(-0.5, 0.5, (n, 3))
    xu[:, 6] = rng.uniform(300, 900, n)
    xu[:, 7] = np.radians(rng.uniform(-10, 40, n))
    xu[:, 8] = np.radians(rng.uniform(-20, 20, n))
    xu[:, 9:12] = rng.uniform(-1, 1, (n, 3))
    xu[:, 12] = rng.uniform(1000, 19000, n)
    xu[:, 13] = rng.uniform(-25, 25, n)
    xu[:, 14] = rng.uniform(-21.5, 21.5, n)
    xu[:, 15] = rng.uniform(-30, 30, n)
    xu[:, 16] = rng.uniform(0, 25, n)
    xu[:, 17] = flag
    return xu


def naive_nlplant(xu):
    """Same plant, but each table interpolated separately (the naive port)."""
    orig = plant_mod.hifi_coefficients
    plant_mod.hifi_coefficients = lambda a, b, dh, ail, rud, lef, ph, qh, rh, *_: \
        hifi_reference(a, b, dh, ail, rud, lef, ph, qh, rh)
    try:
        return nlplant(xu)
    finally:
        plant_mod.hifi_coefficients = orig


def main():
    print(f"{'fidelity':8s} {'batch':>7s} {'evals/s':>12s} {'us/eval':>9s} {'x C':>7s}"
          f" {'naive evals/s':>14s} {'x naive':>8s}")
    results = {}
    for name, flag, c_rate in (("hi-fi", 1.0, C_HIFI_PER_S), ("lo-fi", 0.0, C_LOFI_PER_S)):
        for n in (1, 100, 10_000):
            xu = random_xu(n, flag)
            number = max(1, 20_000 // n) if n < 10_000 else 10
            t = best_time_s(lambda: nlplant(xu), repeat=5, number=number)
            rate = n / t
            naive = ""
            ratio = ""
            if flag == 1.0:
                assert np.allclose(naive_nlplant(xu), nlplant(xu), rtol=1e-10, atol=1e-12)
                tn = best_time_s(lambda: naive_nlplant(xu), repeat=3,
                                 number=max(1, number // 10))
                naive = f"{n / tn:14.0f}"
                ratio = f"{tn / t:8.1f}"
            results[(name, n)] = rate
            print(f"{name:8s} {n:7d} {rate:12.0f} {1e6 * t / n:9.3f} {rate / c_rate:7.2f}"
                  f" {naive:>14s} {ratio:>8s}")
    print()
    print(f"targets: hi-fi batch 10,000 > 700,000 evals/s (10x C): "
          f"{results[('hi-fi', 10_000)]:.0f}")
    print(f"         lo-fi batch 10,000 >= 3,000,000 evals/s (1x C): "
          f"{results[('lo-fi', 10_000)]:.0f}")
    print(f"         one hi-fi evaluation < 300 us: {1e6 / results[('hi-fi', 1)]:.0f} us")


if __name__ == "__main__":
    main()
