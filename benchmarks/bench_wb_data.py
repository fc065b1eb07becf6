"""Wall time of the weight-and-balance data sets: the training grid (~5,000 trims) and the
evaluation grid (~350,000 trims; target under 2 minutes), hi-fi, wings level.

Baseline in the same run: the stall-limit search (the lowest Mach at which every weight
and c.g. trims) by trimming the whole weight x c.g. grid at every Mach, against
:func:`sysid.weight_balance.data.mach_range`, which screens on the heaviest weight first; on three
altitudes of the evaluation grid.

Run: ``python benchmarks/bench_wb_data.py``
"""

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from f16_model import AircraftParams  # noqa: E402
from f16_model.trim import trim  # noqa: E402
from sysid.weight_balance.data import (  # noqa: E402
    ALPHA_MAX_DEG,
    evaluation_spec,
    mach_range,
    training_spec,
    wb_trims,
)


def full_grid_stall_mach(alts, weights, xcgs):
    machs = np.arange(0.10, 0.8001, 0.005)
    w, x = np.meshgrid(weights, xcgs, indexing="ij")
    p = AircraftParams().with_weight(w.ravel()[None, None, :], x.ravel()[None, None, :])
    tr = trim(mach=machs[None, :, None], alt_ft=np.asarray(alts)[:, None, None], params=p,
              balance="sideslip", alpha_max_deg=ALPHA_MAX_DEG, errors="ignore")
    return machs[np.argmax(tr.success.all(axis=-1), axis=1)]


def main():
    ev = evaluation_spec()
    alts = (0.0, 20000.0, 40000.0)
    t0 = time.perf_counter()
    ref = full_grid_stall_mach(alts, ev.weights_lbf, ev.xcgs)
    t_ref = time.perf_counter() - t0
    t0 = time.perf_counter()
    got = np.array([lo for lo, _ in mach_range(alts, ev.weights_lbf, ev.xcgs)])
    t_new = time.perf_counter() - t0
    print(f"stall-limit search, 3 altitudes x 13 x 13 weights/c.g.: whole grid {t_ref:.1f} s, "
          f"screened {t_new:.2f} s ({t_ref / t_new:.0f}x), same answer: "
          f"{bool(np.array_equal(ref, got))}")
    for name, spec in (("training", training_spec()), ("evaluation", ev)):
        t0 = time.perf_counter()
        d = wb_trims(spec, seed=0)
        dt = time.perf_counter() - t0
        a = d.attrs
        print(f"{name}: {a['conditions']} Mach/altitude conditions, {a['requested']} trims "
              f"requested, {len(d)} trimmed ({a['failed']} without a trim or steeper than "
              f"the gamma limit) in {dt:.1f} s = {a['requested'] / dt:,.0f} trims/s")


if __name__ == "__main__":
    main()
