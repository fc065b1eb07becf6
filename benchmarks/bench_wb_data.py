"""Wall time of the weight-and-balance data sets: the training grid (~5,000 trims) and the
evaluation grid (~350,000 trims; target under 2 minutes), hi-fi, wings level.

Run: ``python benchmarks/bench_wb_data.py``
"""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sysid.wb_data import evaluation_spec, training_spec, wb_trims  # noqa: E402


def main():
    for name, spec in (("training", training_spec()), ("evaluation", evaluation_spec())):
        t0 = time.perf_counter()
        d = wb_trims(spec, seed=0)
        dt = time.perf_counter() - t0
        a = d.attrs
        print(f"{name}: {a['conditions']} Mach/altitude conditions, {a['requested']} trims "
              f"requested, {len(d)} trimmed ({a['failed']} without a trim or steeper than "
              f"the gamma limit) in {dt:.1f} s = {a['requested'] / dt:,.0f} trims/s")


if __name__ == "__main__":
    main()
