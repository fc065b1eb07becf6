"""nlplant evaluations per second, hi-fi and lo-fi, at batch sizes 1, 100 and 10,000.

Baselines measured in the same run: a naive port that interpolates every table with
its own scipy ``RegularGridInterpolator`` (one search and gather per table; the test
suite's independent build-ups, ``tests/f16_model/reference_impl.py``), through the
same equations of motion and the batched numpy kernel. The original C model's figures
(13.8 us per hi-fi call, 0.33 us per lo-fi call on one core, quoted in the issue) are
the reference of the targets.

Targets: lo-fi at batch 10,000 at least as fast as the C model (``x C >= 1``); one
hi-fi call (batch 1) under 0.3 ms; hi-fi at batch 10,000 above 10x the C model.

Timings are the best of many repeats (the machine may be shared); the two target
figures sample for about 1.5 s each.

Run: ``python benchmarks/bench_nlplant.py`` (``--json``: one JSON line instead of
the table).
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _timing import best_time_s  # noqa: E402

import f16_model.aero as aero_mod  # noqa: E402
import f16_model.dynamics as plant_mod  # noqa: E402
from f16_model import nlplant  # noqa: E402
from tests.f16_model.reference_impl import hifi_reference, lofi_reference  # noqa: E402

C_HIFI_PER_S = 1 / 13.8e-6
C_LOFI_PER_S = 1 / 0.33e-6
BATCHES = (1, 100, 10_000)
TARGET_LOFI_X_C = 1.0
TARGET_HIFI_CALL_MS = 0.3
TARGET_HIFI_X_C_10000 = 10.0
#: The target measurements and how long each samples (s).
TARGET_CASES = (("lo-fi", 10_000), ("hi-fi", 1))
TARGET_SECONDS = 1.5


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
    """Same plant, but each table interpolated separately (the naive port).

    Runs the batched kernel (``_nlplant_batch``) for every batch size, with its table
    build-ups replaced by the reference ones.
    """
    # The hi-fi build-up is called through f16_model.aero.coefficients_flat, the lo-fi
    # kernel directly by the plant: patch each where it is looked up.
    orig_hifi, orig_lofi = aero_mod.hifi_coefficients, plant_mod.lofi_kernel
    aero_mod.hifi_coefficients = lambda a, b, dh, ail, rud, lef, ph, qh, rh, *_: \
        hifi_reference(a, b, dh, ail, rud, lef, ph, qh, rh)
    plant_mod.lofi_kernel = lambda a, b, el, ail, rud, ph, qh, rh, *_: \
        lofi_reference(a, b, el, ail, rud, ph, qh, rh)
    try:
        return plant_mod._nlplant_batch(np.asarray(xu, float))
    finally:
        aero_mod.hifi_coefficients, plant_mod.lofi_kernel = orig_hifi, orig_lofi


def _timing_plan(n):
    """(repeat, number) for a batch of n: about 0.1-0.3 s per measurement, many repeats."""
    if n >= 10_000:
        return 60, 2
    if n == 1:
        return 15, 1_000
    return 15, max(1, 20_000 // n)


def best_over(fn, number, seconds):
    """Best time per call of ``number`` calls, repeated for about ``seconds``.

    The target figures take many more samples than the table: on a shared machine a
    slow stretch of a few tenths of a second would otherwise decide them.
    """
    best = best_time_s(fn, repeat=3, number=number)
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        best = min(best, best_time_s(fn, repeat=5, number=number))
    return best


def measure():
    """Evaluations per second of nlplant and of the naive port; results checked equal."""
    rows = []
    for name, flag, c_rate in (("hi-fi", 1.0, C_HIFI_PER_S), ("lo-fi", 0.0, C_LOFI_PER_S)):
        for n in BATCHES:
            xu = random_xu(n, flag)
            out = nlplant(xu)
            ref = naive_nlplant(xu)
            assert np.allclose(ref, out, rtol=1e-10, atol=1e-12), (name, n)
            repeat, number = _timing_plan(n)
            t = best_time_s(lambda: nlplant(xu), repeat=repeat, number=number)
            tn = best_time_s(lambda: naive_nlplant(xu), repeat=3,
                             number=max(1, number // 50))
            if (name, n) in TARGET_CASES:
                t = min(t, best_over(lambda: nlplant(xu), number, TARGET_SECONDS))
            rows.append({"fidelity": name, "batch": n, "evals_per_s": n / t,
                         "us_per_eval": 1e6 * t / n, "ms_per_call": 1e3 * t,
                         "x_c": n / t / c_rate, "naive_evals_per_s": n / tn,
                         "x_naive": tn / t})
    return rows


def summary(rows):
    """The target figures and the baseline figures as one flat dict."""
    by = {(r["fidelity"], r["batch"]): r for r in rows}
    lofi, hifi1, hifi = by[("lo-fi", 10_000)], by[("hi-fi", 1)], by[("hi-fi", 10_000)]
    out = {
        "lofi_x_c": round(lofi["x_c"], 3),
        "hifi_call_ms": round(hifi1["ms_per_call"], 4),
        "hifi_x_c_10000": round(hifi["x_c"], 2),
        "lofi_evals_per_s_10000": round(lofi["evals_per_s"]),
        "hifi_evals_per_s_10000": round(hifi["evals_per_s"]),
        "lofi_call_ms": round(by[("lo-fi", 1)]["ms_per_call"], 4),
        "targets": {"lofi_x_c": TARGET_LOFI_X_C, "hifi_call_ms": TARGET_HIFI_CALL_MS,
                    "hifi_x_c_10000": TARGET_HIFI_X_C_10000},
        "met": {"lofi_x_c": lofi["x_c"] >= TARGET_LOFI_X_C,
                "hifi_call_ms": hifi1["ms_per_call"] < TARGET_HIFI_CALL_MS,
                "hifi_x_c_10000": hifi["x_c"] > TARGET_HIFI_X_C_10000},
        # Baselines: the C model (quoted) and the naive port (measured in this run).
        "c_lofi_us_per_eval": 0.33,
        "c_hifi_us_per_eval": 13.8,
    }
    for r in rows:
        key = f"{r['fidelity'].replace('-', '')}_{r['batch']}"
        out[f"evals_per_s_{key}"] = round(r["evals_per_s"])
        out[f"naive_evals_per_s_{key}"] = round(r["naive_evals_per_s"])
        out[f"x_naive_{key}"] = round(r["x_naive"], 2)
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true",
                        help="print one JSON line (target and baseline figures) only")
    args = parser.parse_args(argv)
    rows = measure()
    s = summary(rows)
    if args.json:
        print(json.dumps(s))
        return
    print(f"{'fidelity':8s} {'batch':>7s} {'evals/s':>12s} {'us/eval':>9s} {'x C':>7s}"
          f" {'naive evals/s':>14s} {'x naive':>8s}")
    for r in rows:
        print(f"{r['fidelity']:8s} {r['batch']:7d} {r['evals_per_s']:12.0f}"
              f" {r['us_per_eval']:9.3f} {r['x_c']:7.2f}"
              f" {r['naive_evals_per_s']:14.0f} {r['x_naive']:8.1f}")
    print()
    ok = {True: "met", False: "NOT met"}
    print(f"lo-fi batch 10000: {s['lofi_x_c']:.2f} x C (target >= {TARGET_LOFI_X_C:g}x)"
          f"  [{ok[s['met']['lofi_x_c']]}]")
    print(f"hi-fi batch 1: {s['hifi_call_ms']:.3f} ms per call (target < "
          f"{TARGET_HIFI_CALL_MS:g} ms)  [{ok[s['met']['hifi_call_ms']]}]")
    print(f"hi-fi batch 10000: {s['hifi_x_c_10000']:.1f} x C (target > "
          f"{TARGET_HIFI_X_C_10000:g}x)  [{ok[s['met']['hifi_x_c_10000']]}]")
    print(f"(C model: {s['c_hifi_us_per_eval']} us per hi-fi, {s['c_lofi_us_per_eval']} us "
          f"per lo-fi evaluation on one core; naive port measured above)")


if __name__ == "__main__":
    main()
