"""Standard errors of the in-flight weight-and-balance estimates against repeated flights
and against the actual error (docs/weight-balance.md, "Standard errors").

One simulation of the climb, cruise and descent records (``fly_wb_phases`` at 25,300 lbf
and 0.31 cbar), logged through the ``flight_test_noise`` sensors with sensor seeds
0 .. N-1, each estimated with the networks of ``python -m sysid.wb_estimate --train``
(paper training set plus the 10-deg climb setting, LM, seed 0; trained into ``--models``
when that folder holds none, about 90 s on a quiet machine). Prints per segment the
actual error (mean over the seeds), the spread of the estimates over the seeds, the
standard error (``weight_se_lbf``, ``xcg_se``: overlapping batch means over 1-s blocks)
and the white-noise formula std/sqrt(n); then per seed the scatter across the segments
(``segment_scatter``) against the RMS and maximum actual error.

Run: ``python benchmarks/bench_wb_se.py [--models DIR] [--seeds N]``
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sysid.weight_balance.inflight import (  # noqa: E402
    block_se,
    estimate_weight_balance,
    fly_wb_phases,
    segment_scatter,
    wb_flight_logs,
)

WEIGHT_LBF, XCG = 25300.0, 0.31


def _networks(folder):
    from sysid.weight_balance.data import training_spec, wb_trims
    from sysid.weight_balance.models import fit_wb, load_wb_models, save_wb_models

    folder = Path(folder)
    if (folder / "wb_models.json").is_file():
        return load_wb_models(folder)
    t0 = time.perf_counter()
    models = fit_wb(wb_trims(training_spec(climb_gamma_deg=(10.0,)), seed=0, chunk=2000),
                    method="lm", seed=0)
    folder.mkdir(parents=True, exist_ok=True)
    save_wb_models(models, folder)
    print(f"networks trained in {time.perf_counter() - t0:.0f} s, saved into {folder}")
    return models


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default=None,
                    help="folder of saved networks (trained there if it holds none; "
                         "default: a temporary folder)")
    ap.add_argument("--seeds", type=int, default=20, help="sensor seeds (default: 20)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        models = _networks(args.models or Path(tmp) / "nets")
    sim, params = fly_wb_phases(WEIGHT_LBF, XCG)
    rows, flights = [], []
    for seed in range(args.seeds):
        segs = []
        for log in wb_flight_logs(sim, params, sensors="flight_test_noise", seed=seed):
            est = estimate_weight_balance(log, models)
            for k, r in enumerate(est.segments.itertuples(index=False)):
                smp = est.samples[est.samples.segment == k]
                rows.append({"seed": seed, "phase": log.name, "segment": k,
                             "n": r.n_samples, "weight_lbf": r.weight_lbf,
                             "weight_se_lbf": r.weight_se_lbf, "xcg": r.xcg,
                             "xcg_se": r.xcg_se,
                             "weight_naive": block_se(smp.weight_lbf.to_numpy(), 1),
                             "xcg_naive": block_se(smp.xcg.to_numpy(), 1)})
            segs.append(est.segments)
        seg = pd.concat(segs, ignore_index=True)
        sc = segment_scatter(seg)
        ew, ex = seg.weight_lbf - WEIGHT_LBF, seg.xcg - XCG
        flights.append({"seed": seed, "segments": sc["n_segments"],
                        "weight_scatter_lbf": sc["weight_scatter_lbf"],
                        "weight_rms_error_lbf": np.sqrt(np.mean(ew ** 2)),
                        "weight_max_error_lbf": np.abs(ew).max(),
                        "xcg_scatter": sc["xcg_scatter"],
                        "xcg_rms_error": np.sqrt(np.mean(ex ** 2)),
                        "xcg_max_error": np.abs(ex).max()})
    df = pd.DataFrame(rows)
    g = df.groupby(["phase", "segment"], sort=False)
    table = pd.DataFrame({
        "n": g["n"].median().round().astype(int),
        "weight error [lbf]": g["weight_lbf"].mean() - WEIGHT_LBF,
        "spread [lbf]": g["weight_lbf"].std(ddof=1),
        "SE [lbf]": g["weight_se_lbf"].mean(),
        "std/sqrt(n) [lbf]": g["weight_naive"].mean(),
        "c.g. error [cbar]": g["xcg"].mean() - XCG,
        "spread [cbar]": g["xcg"].std(ddof=1),
        "SE [cbar]": g["xcg_se"].mean(),
        "std/sqrt(n) [cbar]": g["xcg_naive"].mean()})
    pd.set_option("display.width", 200)
    print(f"per segment, {args.seeds} sensor seeds (error: mean over the seeds; spread: "
          "standard deviation over the seeds; SE: mean over the seeds)")
    print(table.to_string(float_format=lambda v: f"{v:.3g}"))
    ratio_w = table["SE [lbf]"] / table["spread [lbf]"]
    ratio_x = table["SE [cbar]"] / table["spread [cbar]"]
    print(f"SE / spread: weight {ratio_w.min():.2f}-{ratio_w.max():.2f}, "
          f"c.g. {ratio_x.min():.2f}-{ratio_x.max():.2f}")
    naive_w = table["std/sqrt(n) [lbf]"] / table["spread [lbf]"]
    naive_x = table["std/sqrt(n) [cbar]"] / table["spread [cbar]"]
    print(f"std/sqrt(n) / spread: weight {naive_w.min():.2f}-{naive_w.max():.2f}, "
          f"c.g. {naive_x.min():.2f}-{naive_x.max():.2f}")
    big = df.assign(w=(df.weight_lbf - WEIGHT_LBF).abs() / df.weight_se_lbf,
                    x=(df.xcg - XCG).abs() / df.xcg_se)
    print(f"|actual error| / SE: weight median {big.w.median():.1f} (max {big.w.max():.1f}), "
          f"c.g. median {big.x.median():.0f} ({big.x.min():.0f}-{big.x.max():.0f})")
    fl = pd.DataFrame(flights)
    print("scatter across the segments of each flight against its actual errors "
          "(min-max over the seeds):")
    for col in fl.columns[2:]:
        print(f"  {col:>22}: {fl[col].min():.3g} - {fl[col].max():.3g}")


if __name__ == "__main__":
    main()
