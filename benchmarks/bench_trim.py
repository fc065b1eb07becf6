"""Trims per second for a batch of 10,000 conditions (target: the batch in under 10 s).

Conditions: Mach 0.3-0.8, altitude 0-40,000 ft, weight 18,000-30,000 lbf, c.g.
0.20-0.40 cbar, level flight, drawn with a fixed seed. Baseline measured in the same
run: the same trims done one at a time (on a subset, extrapolated per trim).

Run: ``python benchmarks/bench_trim.py``
"""

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from f16_model import AircraftParams  # noqa: E402
from f16_model.trim import trim  # noqa: E402


def main(n=10_000, n_single=50):
    rng = np.random.default_rng(0)
    mach = rng.uniform(0.3, 0.8, n)
    alt = rng.uniform(0, 40000, n)
    w = rng.uniform(18000, 30000, n)
    xcg = rng.uniform(0.2, 0.4, n)
    for fid in ("hifi", "lofi"):
        p = AircraftParams().with_weight(w, xcg)
        t0 = time.perf_counter()
        r = trim(mach=mach, alt_ft=alt, params=p, fidelity=fid, errors="ignore")
        tb = time.perf_counter() - t0
        t0 = time.perf_counter()
        for i in range(n_single):
            trim(mach=mach[i], alt_ft=alt[i], params=AircraftParams().with_weight(w[i], xcg[i]),
                 fidelity=fid, errors="ignore")
        ts = (time.perf_counter() - t0) / n_single
        ok = r.success
        print(f"{fid}: {n} trims in {tb:.2f} s = {n / tb:.0f} trims/s "
              f"({ok.mean() * 100:.1f} % trimmed, largest residual of those "
              f"{r.max_residual[ok].max():.1e}); one at a time {1 / ts:.0f} trims/s "
              f"-> batch {ts * n / tb:.0f}x faster; target < 10 s: "
              f"{'met' if tb < 10 else 'missed'}")


if __name__ == "__main__":
    main()
