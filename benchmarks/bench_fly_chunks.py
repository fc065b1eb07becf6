"""Wall time to fly the `thesis` campaign into a folder in chunks of several sizes.

``fly_campaign`` resumes per chunk: an interruption loses at most one chunk, and smaller
chunks cost speed (each is trimmed, sized and flown as its own vectorised batch). This
flies the 128 manoeuvres of the `thesis` preset (hi-fi, `flight_test` sensors, seed 0)
into a fresh temporary folder per chunk size, and prints the wall time (trim, size,
fly, save and read back) and its ratio to the single batch flown first in the same run,
which is flown again at the end to show how much the machine drifted meanwhile. Each
chunked run's logs are compared with the single batch's, bit for bit. The recommended
default is the smallest chunk within ``--tolerance`` (10 %) of the single batch.

Run: ``python benchmarks/bench_fly_chunks.py [--sizes all,64,32,16,8] [--fidelity lofi]``
(about 5 minutes on 2 cores, hi-fi).
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sysid.flighttest.campaign import preset  # noqa: E402
from sysid.flighttest.flight import DEFAULT_BATCH_SIZE, fly_campaign  # noqa: E402


def _fly(camp, size, fidelity):
    """Wall time (s) and logs of one run into a fresh folder."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        logs = fly_campaign(camp, Path(tmp) / "run", fidelity=fidelity, sensors="flight_test",
                            seed=0, batch_size=size)
        return time.perf_counter() - t0, logs


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="all,64,32,16,8",
                    help="chunk sizes to fly, 'all' first (default: all,64,32,16,8)")
    ap.add_argument("--fidelity", default="hifi", choices=("hifi", "lofi"),
                    help="model fidelity (default: hifi)")
    ap.add_argument("--tolerance", type=float, default=0.10,
                    help="slow-down accepted for the recommended chunk (default: 0.10)")
    args = ap.parse_args(argv)
    sizes = ["all"] + [int(s) for s in args.sizes.split(",") if s.strip() != "all"]
    camp = preset("thesis")
    n = len(camp.points)
    print(f"thesis campaign: {n} manoeuvres, {args.fidelity}, flown into a fresh folder "
          f"per chunk size (default batch_size: {DEFAULT_BATCH_SIZE})")
    print(f"{'chunk':>7s} {'chunks':>6s} {'wall [s]':>9s} {'ratio':>6s}  identical")
    base_s, base_logs = _fly(camp, "all", args.fidelity)
    print(f"{'all':>7s} {1:6d} {base_s:9.1f} {1.0:6.2f}  (baseline)", flush=True)
    rows = []
    for size in sizes[1:]:
        wall, logs = _fly(camp, size, args.fidelity)
        same = len(logs) == n and all(a.equals(b) for a, b in zip(base_logs, logs))
        rows.append((size, wall))
        print(f"{size:7d} {-(-n // size):6d} {wall:9.1f} {wall / base_s:6.2f}  "
              f"{'yes' if same else 'NO'}", flush=True)
        del logs
    again_s, _ = _fly(camp, "all", args.fidelity)
    print(f"{'all':>7s} {1:6d} {again_s:9.1f} {again_s / base_s:6.2f}  (baseline again: "
          f"drift {100 * (again_s / base_s - 1):+.0f} %)")
    ref = min(base_s, again_s)
    counts = [1, 1] + [-(-n // s) for s, _ in rows]
    walls = [base_s, again_s] + [w for _, w in rows]
    per_chunk, rest = np.polyfit(counts, walls, 1)
    print(f"fit: wall = {per_chunk:.1f} s per chunk + {rest:.1f} s (every chunk pays the "
          "trim, the sizing runs and the simulation's time loop)")
    ok = [s for s, w in rows if w <= (1 + args.tolerance) * ref]
    if ok:
        print(f"smallest chunk within {100 * args.tolerance:.0f} % of the faster single "
              f"batch ({ref:.1f} s): {min(ok)}")
    else:
        print(f"no chunk is within {100 * args.tolerance:.0f} % of the single batch")


if __name__ == "__main__":
    main()
