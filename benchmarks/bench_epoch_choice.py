"""Is the thesis preset's epoch choice sound? Early stopping on held-out training
manoeuvres against grouped CV over them followed by a refit on all of them.

For each coefficient given (default CD and Cm, the physics-informed long_phys set) and
each seed, two models are trained on the thesis campaign's ideal-sensor data (cached in
``--out``, the folder of ``python -m sysid.compare all --preset thesis --seeds ...``, so
its data and its CV curves are reused):

* ``early stopping``: the previous protocol, 20 % of the training manoeuvres held out,
  patience 15, up to the CV's longest curve;
* ``CV + refit``: every training manoeuvre, for the epoch count the preset's grouped CV
  chose (``cache/cv``).

The validation manoeuvres choose nothing here either: the script prints their loss
(mean ± s.d. over seeds, and the near-stall point's) only to compare the two
procedures. Run:
``python benchmarks/bench_epoch_choice.py [--coefficients CD Cm] [--seeds 0 1 2]
[--out reports/thesis]``
"""

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--coefficients", nargs="+", default=["CD", "Cm"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--out", default="reports/thesis")
    args = ap.parse_args(argv)

    from sysid.compare.config import PRESETS
    from sysid.compare.epochs import cv_cache_key
    from sysid.compare.stages import modelling_data
    from sysid.flighttest.campaign import preset as campaign_preset
    from sysid.identification.datasets import COEFFICIENTS, coefficient_data
    from sysid.identification.features import FEATURE_SETS
    from sysid.identification.regressor import CoefficientRegressor
    from sysid.identification.stacked import fit_stacked, stack_groups

    cfg_p = PRESETS["thesis"]
    camp = campaign_preset(cfg_p["campaign"])
    cache = Path(args.out) / "cache"
    mds = {s: modelling_data(camp, cache, s, "hifi", cfg_p["sensors"], False, False)
           for s in args.seeds}
    first = args.seeds[0]
    base = {"patience": cfg_p["patience"], "batch_size": cfg_p["batch_size"],
            "validation_fraction": cfg_p["validation_fraction"], "seed": first,
            "epochs": cfg_p["cv"]["max_epochs"]}
    chosen = {}
    for coef in args.coefficients:
        fs = FEATURE_SETS["long_phys" if COEFFICIENTS[coef][2] == "longitudinal"
                          else "lat_phys"]
        key = cv_cache_key(mds[first].data_key, coef, fs, None, base, cfg_p["cv"])
        path = cache / "cv" / f"{key}.json"
        if not path.exists():
            sys.exit(f"no CV curve for {coef} in {path.parent}: run python -m sysid.compare "
                     f"all --preset thesis --out {args.out} first.")
        chosen[coef] = (fs, json.loads(path.read_text())["epochs"])

    jobs = []
    for coef, (fs, epochs) in chosen.items():
        for s in args.seeds:
            cd = coefficient_data(mds[s].data, coef)
            common = dict(batch_size=cfg_p["batch_size"], seed=s)
            jobs.append(("early stopping", coef, s, cd, CoefficientRegressor(
                fs, cd.target, epochs=cfg_p["cv"]["max_epochs"], patience=15,
                validation_fraction=0.2, **common)))
            jobs.append(("CV + refit", coef, s, cd, CoefficientRegressor(
                fs, cd.target, epochs=epochs, validation_fraction=0.0, **common)))
    t0 = time.perf_counter()
    ests, frames = [j[4] for j in jobs], [j[3].train for j in jobs]
    for g in stack_groups(ests, frames):
        fit_stacked([ests[i] for i in g], [frames[i] for i in g])
    print(f"trained {len(jobs)} models in {time.perf_counter() - t0:.0f} s\n")
    print(f"{'coefficient':12s} {'procedure':16s} {'epochs':>10s} {'validation loss':>24s} "
          f"{'near stall (M0.35 30k)':>24s}")
    for coef in chosen:
        for proc in ("early stopping", "CV + refit"):
            rows = [j for j in jobs if j[0] == proc and j[1] == coef]
            loss, stall, ep = [], [], []
            for _, _, _, cd, est in rows:
                v = cd.validation
                err = (est.predict(v) - v[cd.target].to_numpy()) ** 2
                loss.append(err.mean())
                stall.append(err[v["test_point"].astype(str).str.startswith(
                    "sp_m0.350_h30k").to_numpy()].mean())
                ep.append(est.epochs_run_)
            print(f"{coef:12s} {proc:16s} {'/'.join(map(str, ep)):>10s} "
                  f"{np.mean(loss):11.3e} ± {np.std(loss, ddof=1):9.2e} "
                  f"{np.mean(stall):11.3e} ± {np.std(stall, ddof=1):9.2e}")


if __name__ == "__main__":
    main()
