"""Wall time of the weight-and-balance ``paper`` preset end to end (data, the four trained
variants, evaluation, neutral points, in-flight estimates, report), per stage.

Run: ``python benchmarks/bench_wb_paper.py [--preset quick|paper]``
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sysid.weight_balance.report import run_wb  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper", choices=("quick", "paper"))
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        s = run_wb(args.preset, out=Path(tmp) / "wb")
        total = time.perf_counter() - t0
    for k, v in s["wall_times_s"].items():
        print(f"{k:>18}: {v:7.1f} s")
    print(f"{'total':>18}: {total:7.1f} s  ({args.preset} preset)")


if __name__ == "__main__":
    main()
