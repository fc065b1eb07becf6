"""Does a per-epoch learning-rate decay lower a coefficient's grouped-CV loss?

On the thesis campaign's ideal-sensor data of ``--out`` (the folder of ``python -m
sysid.compare all --preset thesis``; first seed), the 3-fold grouped CV curve over the
training manoeuvres of one coefficient and feature set is computed for each decay
factor given (``lr_decay``: epoch k trains at 1e-3 * decay**k), for a fixed number of
epochs. Prints the best epoch, its CV MSE and every fourth point of each curve. The
validation manoeuvres are not read. Run:
``python benchmarks/bench_lr_decay.py [--coefficient CL] [--feature-set long_phys]
[--epochs 40] [--decays 1.0 0.93 0.88] [--out reports/thesis]``
"""

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--coefficient", default="CL")
    ap.add_argument("--feature-set", default="long_phys")
    ap.add_argument("--epochs", type=int, default=40)
    ap.add_argument("--decays", type=float, nargs="+", default=[1.0, 0.93, 0.88])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="reports/thesis")
    args = ap.parse_args(argv)

    from sysid.compare.config import PRESETS
    from sysid.compare.stages import modelling_data
    from sysid.flighttest.campaign import preset as campaign_preset
    from sysid.identification.crossval import cv_epochs
    from sysid.identification.datasets import coefficient_data
    from sysid.identification.features import FEATURE_SETS
    from sysid.identification.regressor import CoefficientRegressor

    cfg_p = PRESETS["thesis"]
    md = modelling_data(campaign_preset(cfg_p["campaign"]), Path(args.out) / "cache",
                        args.seed, "hifi", cfg_p["sensors"], False, False)
    cd = coefficient_data(md.data, args.coefficient)
    for decay in args.decays:
        t0 = time.perf_counter()
        est = CoefficientRegressor(FEATURE_SETS[args.feature_set], cd.target,
                                   epochs=args.epochs, seed=args.seed, lr_decay=decay,
                                   validation_fraction=0.0)
        r = cv_epochs([est], [cd.train], 3, args.seed, patience=args.epochs)[0]
        print(f"{args.coefficient} {args.feature_set} lr_decay {decay}: best epoch "
              f"{r['epochs']}, CV MSE {r['cv_mse']:.3g}; curve "
              + " ".join(f"{x:.2g}" for x in r["curve"][::4])
              + f" ({time.perf_counter() - t0:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
