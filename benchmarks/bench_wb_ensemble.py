"""Spread of the weight-and-balance ensemble over run seeds and ensemble sizes (paper
protocol), for information: the report's ensemble size was fixed beforehand.

For each run seed ``s`` the paper training set is drawn with ``seed=s`` (label noise) and
``--members`` WNN+XNN pairs are trained by LM with the seeds ``s + 1000 k``
(:func:`sysid.weight_balance.models.ensemble_seeds`), exactly as
``python -m sysid.compare weight-balance --preset paper --seed s`` trains its ensemble's
members. Printed, on the evaluation set: every member's p99 and maximum weight and c.g.
errors; the ensemble of the first K members for K = 1 .. members (K = 5 is the report's);
the members ``5 .. 9`` as a second, independent ensemble of 5 (with ``--members 10``); and
the member with the lowest WNN training cost of each group of 5 (LM restarts chosen by
training cost, which uses no evaluation data).

Run: ``python benchmarks/bench_wb_ensemble.py [--seeds 0 1 2] [--members 10]
[--preset paper|quick]`` (paper, 3 seeds x 10 members: 27 min on the 2-core machine
while it ran other work too; the seed-1 and seed-2 members mostly run to ``max_iter``).
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sysid.weight_balance.data import evaluation_spec, training_spec, wb_trims  # noqa: E402
from sysid.weight_balance.models import WBEnsemble, ensemble_seeds, fit_wb  # noqa: E402
from sysid.weight_balance.report import WB_PRESETS, _stats  # noqa: E402


def _line(label, st):
    return (f"{label:>34}: weight p99 {st['weight_p99_lbf']:6.1f} max {st['weight_max_lbf']:6.1f}"
            f" lbf   c.g. p99 {st['xcg_p99'] * 100:5.3f} max {st['xcg_max'] * 100:5.3f} % cbar")


def _score(models, ev):
    w, x = models.predict(ev)
    return _stats(w - ev["weight_lbf"].to_numpy(), x - ev["xcg"].to_numpy())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--members", type=int, default=10)
    ap.add_argument("--preset", default="paper", choices=("quick", "paper"))
    args = ap.parse_args(argv)
    cfg = WB_PRESETS[args.preset]
    train_spec, eval_spec = ((training_spec(), evaluation_spec()) if args.preset == "paper"
                             else cfg["specs"]())
    t0 = time.perf_counter()
    ev = wb_trims(eval_spec, seed=0)              # noise-free: the same for every run seed
    print(f"evaluation set: {len(ev)} trims ({time.perf_counter() - t0:.1f} s)")
    for seed in args.seeds:
        train = wb_trims(train_spec, seed=seed)
        seeds = ensemble_seeds(seed, args.members)
        members, cost = [], []
        t1 = time.perf_counter()
        print(f"run seed {seed}: members {seeds}")
        for s in seeds:
            m = fit_wb(train, method="lm", seed=s, max_iter=cfg["lm_iter"])
            members.append(m)
            cost.append(m.results["wnn"]["rmse_lbf"])
            r = m.results
            print(_line(f"member seed {s}", _score(m, ev))
                  + f"   (WNN {r['wnn']['iterations']} it. {r['wnn']['reason']}, RMSE "
                  f"{r['wnn']['rmse_lbf']:.2f} lbf; XNN {r['xnn']['iterations']} it.)")
        print(f"  trained in {time.perf_counter() - t1:.0f} s")
        for k in range(1, len(members) + 1):
            print(_line(f"ensemble of members 0..{k - 1}",
                        _score(WBEnsemble(members[:k], seeds[:k]), ev)))
        if len(members) >= 10:
            print(_line("ensemble of members 5..9", _score(WBEnsemble(members[5:10]), ev)))
        for lo in range(0, len(members) - 4, 5):
            k = lo + int(np.argmin(cost[lo:lo + 5]))
            print(_line(f"lowest training cost of {lo}..{lo + 4}: {k}", _score(members[k], ev)))
    print(f"total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
