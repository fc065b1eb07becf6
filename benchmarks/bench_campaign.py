"""Fly and log the whole `thesis` campaign; choose the differentiator; preprocessing rate.

Prints: the wall time to trim, size, fly and log the 128 manoeuvres (target < 60 s);
the RMS error of each differentiator candidate's angular accelerations against the
simulator's truth under the `flight_test` sensor preset (the default's justification);
and the preprocessing throughput in samples per second (target > 1,000,000), against
a baseline measured in the same run: the bare differentiation of the same rates.

Run: ``python benchmarks/bench_campaign.py [--fidelity lofi]``
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sysid.coefficients.preprocess import preprocess_logs  # noqa: E402
from sysid.differentiate import DEFAULT_METHOD, differentiate  # noqa: E402
from sysid.flighttest.campaign import thesis_campaign  # noqa: E402
from sysid.flighttest.flight import fly_points  # noqa: E402

CANDIDATES = [("central", {}), ("savgol", {"window_s": 0.11}), ("savgol", {"window_s": 0.15}),
              ("savgol", {"window_s": 0.21}), ("savgol", {"window_s": 0.31}),
              ("filtered", {"cutoff_hz": 4.0}), ("filtered", {"cutoff_hz": 6.0}),
              ("filtered", {"cutoff_hz": 8.0}), ("filtered", {"cutoff_hz": 10.0}),
              ("filtered", {"cutoff_hz": 12.0})]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fidelity", default="hifi", choices=("hifi", "lofi"))
    args = ap.parse_args()
    camp = thesis_campaign()
    t0 = time.perf_counter()
    logs = fly_points(camp.points, camp, fidelity=args.fidelity, sensors="flight_test", seed=0)
    t_fly = time.perf_counter() - t0
    n_samples = sum(len(lg.data) for lg in logs)
    met = sum(lg.meta["requirement_met"] for lg in logs)
    print(f"campaign: {len(logs)} manoeuvres, {n_samples} samples, flown and logged in "
          f"{t_fly:.1f} s ({args.fidelity}); requirement met by {met}/{len(logs)}; "
          f"target < 60 s: {'met' if t_fly < 60 else 'missed'}")

    print("\nangular-acceleration RMS error against truth (deg/s^2), flight_test sensors:")
    print(f"  {'method':30s} {'p_dot':>8s} {'q_dot':>8s} {'r_dot':>8s} {'all':>8s}")
    rates = [lg.data[["p_rps", "q_rps", "r_rps"]].to_numpy() for lg in logs]
    truth = [lg.data[["true_pdot_rps2", "true_qdot_rps2", "true_rdot_rps2"]].to_numpy()
             for lg in logs]
    best = None
    for method, opts in CANDIDATES:
        sq = np.zeros(3)
        for om, tr in zip(rates, truth):
            sq += ((differentiate(om, 0.01, method, **opts).derivative - tr) ** 2).sum(axis=0)
        rms = np.degrees(np.sqrt(sq / n_samples))
        total = float(np.degrees(np.sqrt(sq.sum() / (3 * n_samples))))
        label = f"{method} {opts}" if opts else method
        print(f"  {label:30s} {rms[0]:8.3f} {rms[1]:8.3f} {rms[2]:8.3f} {total:8.3f}")
        if best is None or total < best[0]:
            best = (total, label)
    print(f"  lowest: {best[1]}; the default is {DEFAULT_METHOD!r} with its default options")

    t_pre = t_diff = float("inf")
    for _ in range(3):           # best of three: the first call also pays page faults
        t0 = time.perf_counter()
        ds = preprocess_logs(logs)
        t_pre = min(t_pre, time.perf_counter() - t0)
        t0 = time.perf_counter()
        differentiate(np.stack(rates, axis=1), 0.01)
        t_diff = min(t_diff, time.perf_counter() - t0)
    print(f"\npreprocessing: {n_samples} samples in {t_pre:.3f} s = {n_samples / t_pre:,.0f} "
          f"samples/s ({len(ds.columns)} columns out, best of 3); the batched differentiation "
          f"alone takes "
          f"{t_diff:.3f} s ({100 * t_diff / t_pre:.0f} % of it); target > 1,000,000 samples/s: "
          f"{'met' if n_samples / t_pre > 1e6 else 'missed'}")


if __name__ == "__main__":
    main()
