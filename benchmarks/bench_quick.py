"""Wall time of the README's main command, ``python -m sysid.compare all --preset quick``,
from an empty report folder (nothing cached), per stage, against the goal of 2 minutes.

The command runs in a fresh interpreter, as a user types it, so the figure includes
Python's and TensorFlow's start. ``--compare DIR`` also checks that every metric of the
run equals the ``summary.json`` of an earlier run in DIR (bit for bit: a refactor that
moves no numbers), and ``--jobs N`` is passed on to the command.

Run: ``python benchmarks/bench_quick.py [--jobs 2] [--compare reports/quick]``
"""

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOAL_S = 120.0


def _metrics(node, path=""):
    """``{path: value}`` of every number under ``results`` (the run's measurements)."""
    out = {}
    if isinstance(node, dict):
        for k, v in node.items():
            if k in ("fit_time_s", "wall_s"):
                continue                   # timings, not measurements
            out.update(_metrics(v, f"{path}/{k}"))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.update(_metrics(v, f"{path}[{i}]"))
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        out[path] = node
    elif isinstance(node, str):
        out[path] = node
    return out


def compare(a, b):
    """Paths where the ``results`` of two summaries differ (numbers bit for bit)."""
    ma, mb = _metrics(a["results"]), _metrics(b["results"])
    diff = sorted(set(ma) ^ set(mb))
    for k in set(ma) & set(mb):
        x, y = ma[k], mb[k]
        same = (x == y) or (isinstance(x, float) and isinstance(y, float)
                            and math.isnan(x) and math.isnan(y))
        if not same:
            diff.append(k)
    return sorted(diff), len(ma)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=1, help="--jobs of the command (1)")
    ap.add_argument("--compare", default=None, metavar="DIR",
                    help="a report folder whose summary.json this run must reproduce")
    ap.add_argument("--keep", default=None, metavar="DIR",
                    help="write the report here instead of a temporary folder")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.keep) if args.keep else Path(tmp) / "quick"
        cmd = [sys.executable, "-m", "sysid.compare", "all", "--preset", "quick",
               "--out", str(out), "--quiet", "--jobs", str(args.jobs)]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=ROOT)
        total = time.perf_counter() - t0
        summary = json.loads((out / "summary.json").read_text())
    for k, v in summary["wall_times_s"].items():
        print(f"{k:>20}: {v:7.1f} s")
    print(f"{'total (command)':>20}: {total:7.1f} s  = {total / GOAL_S:.2f} x the 2-minute "
          f"goal ({'met' if total <= GOAL_S else 'not met'}; --jobs {args.jobs})")
    if args.compare:
        ref = json.loads((Path(args.compare) / "summary.json").read_text())
        diff, n = compare(summary, ref)
        print(f"results against {args.compare}: {n} values, {len(diff)} differ"
              + (": " + ", ".join(diff[:10]) if diff else " (bit-identical)"))
        return 1 if diff else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
