"""The thesis' 17 models over several seeds: wall time with stacked training.

This times the thesis preset as it was before it chose its epochs by grouped CV (the
thesis' two feature sets, early stopping on held-out training manoeuvres, flight-test
sensors by default); ``python -m sysid.compare all --preset thesis --seeds 0 1 2`` times
today's preset (its report states the wall times). For each seed (``--seeds``, default 0 1 2) the thesis campaign is flown with that seed's
sensor noise and preprocessed (``modelling_data``, cached in ``--out``/cache), and the
thesis preset's models (features: 6 coefficients x 2 feature sets; envelope: the six
Cm cases, one of which is the long_fs2 model) are trained with that seed. All models of
all seeds are sorted into stacks (``stack_groups``: same settings and number of training
rows; each tower has its own seed's data) and each stack is trained as one computation.
The models are saved in ``OUT/cache/models`` under compare's cache keys for these
settings.

Prints the wall time per stage and in total against the goal of 30 minutes, the stacks,
and each model's validation loss. With ``--baseline`` the same models are trained again
one at a time (not saved) and that time is printed beside.

Run: ``python benchmarks/bench_thesis_seeds.py [--seeds 0 1 2] [--out DIR] [--baseline]``
"""

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


#: The training protocol this benchmark times: the thesis preset's before issue 10 (up
#: to 200 epochs, early stopping on 20 % of the training manoeuvres, patience 15). The
#: preset now trains every training manoeuvre for CV-chosen epochs (sysid.compare).
_PROTOCOL = {"epochs": 200, "patience": 15, "batch_size": 1024, "validation_fraction": 0.2}


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--out", default="/tmp/bench_thesis_seeds")
    ap.add_argument("--sensors", default="flight_test")
    ap.add_argument("--baseline", action="store_true")
    args = ap.parse_args(argv)

    from sysid.compare.engine import estimators_for, save_model
    from sysid.compare.config import PRESETS
    from sysid.compare.specs import model_specs, unique_specs
    from sysid.compare.stages import modelling_data
    from sysid.flighttest.campaign import preset as campaign_preset
    from sysid.identification.datasets import coefficient_data
    from sysid.identification.stacked import fit_stacked, stack_groups

    t_all = time.perf_counter()
    cfg_p = PRESETS["thesis"]
    camp = campaign_preset(cfg_p["campaign"])
    cache = Path(args.out) / "cache"
    jobs, timings = [], {}
    for seed in args.seeds:
        t0 = time.perf_counter()
        md = modelling_data(camp, cache, seed, "hifi", args.sensors, False, False)
        timings[f"campaign + preprocessing, seed {seed}"] = time.perf_counter() - t0
        train_cfg = dict(_PROTOCOL, seed=seed)
        specs = unique_specs(model_specs(camp, ("features", "envelope"), md.data_key,
                                         train_cfg))
        ests, frames = estimators_for(specs, md.data, train_cfg)
        jobs += [(seed, s, e, f, md.data) for s, e, f in zip(specs, ests, frames)]

    t0 = time.perf_counter()
    groups = stack_groups([j[2] for j in jobs], [j[3] for j in jobs])
    for g in groups:
        t1 = time.perf_counter()
        fit_stacked([jobs[i][2] for i in g], [jobs[i][3] for i in g])
        for i in g:
            save_model(jobs[i][2], cache / "models" / jobs[i][1].key)
        print(f"stack of {len(g):2d}: {time.perf_counter() - t1:6.1f} s  "
              + ", ".join(f"s{jobs[i][0]} {jobs[i][1].label}" for i in g), flush=True)
    timings["training (stacked)"] = time.perf_counter() - t0
    total = time.perf_counter() - t_all

    print(f"\n{len(jobs)} models ({len(args.seeds)} seeds) in {len(groups)} stacks")
    for k, v in timings.items():
        print(f"{k:40s} {v:7.1f} s")
    print(f"{'total':40s} {total:7.1f} s = {total / 60:.1f} min (goal: under 30 min)")
    print("\nvalidation loss (MSE) per model:")
    for seed, spec, est, _, data in jobs:
        cd = coefficient_data(data, spec.coefficient, spec.train_points)
        print(f"  seed {seed} {spec.label:32s} {est.evaluate(cd.validation)['mse']:.3e} "
              f"({est.epochs_run_} epochs)")
    if args.baseline:
        t0 = time.perf_counter()
        for seed, spec, _, frame, data in jobs:
            cd = coefficient_data(data, spec.coefficient, spec.train_points)
            cfg = dict(_PROTOCOL, seed=seed)
            estimators_for([spec], data, cfg)[0][0].fit(cd.train)
        base = time.perf_counter() - t0
        print(f"\nbaseline, the same models one at a time: {base:.1f} s "
              f"({base / timings['training (stacked)']:.2f}x the stacked training)")


if __name__ == "__main__":
    main()
