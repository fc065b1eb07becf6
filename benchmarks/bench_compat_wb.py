"""In-flight weight and balance with biased sensors, before and after the data
compatibility check, over several sensor seeds.

    python benchmarks/bench_compat_wb.py [--seeds 0 1 2 3 4] [--models DIR]

Trains (or loads from ``--models``) the in-flight networks of ``python -m sysid.wb_estimate
--train`` (paper training set plus the 10-deg climb setting, LM, seed 0), flies the
climb/cruise/descent records of the weight-and-balance report (25,300 lbf, c.g. 0.31)
through each sensor preset and seed, corrects them as one flight with
:func:`sysid.reconstruction.reconstruct`, and prints per preset and seed the largest segment
errors of weight (lbf) and c.g. (% cbar), uncorrected and corrected (goals: 180 lbf and
1 % cbar), and the compatibility check's wall time.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sysid.reconstruction import reconstruct  # noqa: E402
from sysid.weight_balance.data import training_spec, wb_trims  # noqa: E402
from sysid.weight_balance.inflight import (
    estimate_weight_balance,  # noqa: E402
    simulate_wb_flights,  # noqa: E402
)
from sysid.weight_balance.models import fit_wb, load_wb_models, save_wb_models  # noqa: E402

WEIGHT_LBF, XCG = 25300.0, 0.31


def _worst(logs, models):
    ew, ex = [], []
    for log in logs:
        seg = estimate_weight_balance(log, models).segments
        ew += list(np.abs(seg.weight_lbf - WEIGHT_LBF))
        ex += list(np.abs(seg.xcg - XCG) * 100)
    return max(ew), max(ex), len(ew)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--sensors", nargs="+", default=["flight_test", "flight_test_uncalibrated"])
    ap.add_argument("--models", default=None, help="folder of saved networks (trained into "
                                                   "it when empty)")
    args = ap.parse_args(argv)
    folder = Path(args.models) if args.models else None
    if folder is not None and (folder / "wb_models.json").is_file():
        models = load_wb_models(folder)
    else:
        t0 = time.perf_counter()
        models = fit_wb(wb_trims(training_spec(climb_gamma_deg=(10.0,)), seed=0), method="lm",
                        seed=0)
        print(f"networks trained in {time.perf_counter() - t0:.0f} s")
        if folder is not None:
            save_wb_models(models, folder)
    print("preset, seed: segments, max |weight error| uncorrected -> corrected [lbf], "
          "max |c.g. error| uncorrected -> corrected [% cbar], compat wall time")
    for sens in args.sensors:
        worst = []
        for seed in args.seeds:
            logs = simulate_wb_flights(WEIGHT_LBF, XCG, sensors=sens, seed=seed)
            t0 = time.perf_counter()
            res = reconstruct(logs, seed=seed)
            tc = time.perf_counter() - t0
            rw, rx, n = _worst(logs, models)
            cw, cx, _ = _worst(res.logs, models)
            worst.append((rw, cw, rx, cx))
            print(f"{sens}, {seed}: {n} segments, {rw:.0f} -> {cw:.0f} lbf, {rx:.2f} -> "
                  f"{cx:.2f} % cbar ({tc:.1f} s)")
        w = np.array(worst)
        print(f"{sens}, all seeds: max {w[:, 0].max():.0f} -> {w[:, 1].max():.0f} lbf, "
              f"{w[:, 2].max():.2f} -> {w[:, 3].max():.2f} % cbar")


if __name__ == "__main__":
    main()
