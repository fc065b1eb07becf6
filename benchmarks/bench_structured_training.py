"""Do the structured network's training settings limit its loss on an aircraft's campaign?

On a campaign's modelling data (default: the Cessna's, ``campaigns/jsbsim_c172p.toml``,
ideal sensors, first seed, from the report's cache), the structured network of each
coefficient (the headline's family, ``struct`` on every training manoeuvre) is trained
with each named setting below. Per setting it prints:

* the grouped-CV loss over the training manoeuvres (3 folds, up to ``--max-epochs``,
  the preset's patience) and its best epoch -- the only figure a choice may read;
* after a refit on every training manoeuvre for that epoch count, the loss on the
  validation manoeuvres (the coefficient's types, as the report scores them), the
  reconstruction floor on the same rows (reconstructed against true coefficient) and
  their ratio, the figure of issue 23's floor goal -- for judging, not for choosing.

Settings (``--settings``), the structured choices of the comparison
(:data:`sysid.compare.specs.STRUCTURED_VARIANTS`), among which the headline's grouped CV
chooses:

* ``struct``: 3 x 64 tanh, batch 1024, constant learning rate (named ``run`` before the
  CV chose among them);
* ``struct_decay``: the same network, batch 256, learning rate 1e-3 * 0.95**epoch
  (``batch256_decay``);
* ``struct_relu``: the same with ReLU, piecewise linear like the aircraft's tables
  (``relu_batch256_decay``).

Run: ``python benchmarks/bench_structured_training.py [--coefficients CL Cm]
[--settings struct struct_decay struct_relu] [--max-epochs 100]
[--campaign campaigns/jsbsim_c172p.toml] [--cache reports/jsbsim_c172p/cache]``
(flies the campaign into the cache if it is not there); ``--campaign thesis --cache
reports/thesis_headline/cache`` runs it on the F-16's thesis campaign.
"""

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv=None):
    from sysid.compare.specs import STRUCTURED_CHOICES

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--campaign", default="campaigns/jsbsim_c172p.toml",
                    help="a campaign file, or a built-in campaign's name (e.g. thesis)")
    ap.add_argument("--cache", default="reports/jsbsim_c172p/cache",
                    help="the folder the campaign is flown into (or read from)")
    ap.add_argument("--coefficients", nargs="+", default=["CL", "Cm"])
    ap.add_argument("--settings", nargs="+", default=list(STRUCTURED_CHOICES),
                    choices=STRUCTURED_CHOICES)
    ap.add_argument("--max-epochs", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    import numpy as np

    from sysid.compare.config import PRESETS
    from sysid.compare.specs import absent_of, effects_of, feature_sets_of, training_of
    from sysid.compare.stages import modelling_data
    from sysid.flighttest.campaign import load_campaign
    from sysid.flighttest.campaign import preset as campaign_preset
    from sysid.identification.crossval import cv_epochs
    from sysid.identification.datasets import coefficient_data
    from sysid.identification.families import make as make_estimator

    cfg_p = PRESETS["thesis"]
    campaign = (load_campaign(args.campaign) if args.campaign.endswith(".toml")
                else campaign_preset(args.campaign))
    md = modelling_data(campaign, Path(args.cache), args.seed, "hifi",
                        cfg_p["sensors"], False, False)
    absent, effects = absent_of(md.data_key), effects_of(md.data_key)
    base = {"epochs": args.max_epochs, "batch_size": cfg_p["batch_size"],
            "validation_fraction": 0.0, "seed": args.seed}
    print(f"{args.campaign}, seed {args.seed}: structured networks on every training "
          f"manoeuvre; grouped CV {cfg_p['cv']['folds']} folds, up to {args.max_epochs} "
          f"epochs, patience {cfg_p['cv']['patience']}")
    print(f"{'coef':5s} {'setting':13s} {'epochs':>6s} {'CV MSE':>9s} {'val MSE':>9s} "
          f"{'floor':>9s} {'x floor':>8s} {'time':>6s}")
    for coef in args.coefficients:
        cd = coefficient_data(md.data, coef, training_data="global")
        val = cd.validation
        truth = val["true_" + cd.target].to_numpy()
        floor = float(np.mean((val[cd.target].to_numpy() - truth) ** 2))
        for name in args.settings:
            t0 = time.perf_counter()
            fs = dict(feature_sets_of(coef, (name,), {}, absent, effects))[name]
            train = training_of(name, base)
            est = make_estimator(fs, cd.target, train)
            rec = cv_epochs([est], [cd.train], int(cfg_p["cv"]["folds"]), args.seed,
                            patience=int(cfg_p["cv"]["patience"]))[0]
            model = make_estimator(fs, cd.target, dict(train, epochs=int(rec["epochs"])))
            model.fit(cd.train)
            mse = float(np.mean((val[cd.target].to_numpy() - model.predict(val)) ** 2))
            print(f"{coef:5s} {name:13s} {rec['epochs']:6d} {rec['cv_mse']:9.3g} {mse:9.3g} "
                  f"{floor:9.3g} {mse / floor:8.1f} {time.perf_counter() - t0:5.0f}s",
                  flush=True)


if __name__ == "__main__":
    main()
