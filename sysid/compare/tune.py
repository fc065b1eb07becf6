"""``python -m sysid.tune``: architecture and optimiser search on Ray Tune, with ASHA.

The thesis chose its 10 x 128 ReLU network "by trial and error". This command measures
the choice instead: trials drawn from a search space (layers, units, activation, learning
rate, batch size, feature set) are each scored by grouped cross-validation over the
*training* manoeuvres of one coefficient (:func:`sysid.identification.crossval.iter_cv`:
one model per fold, whole manoeuvres per fold, all folds trained at once as a stack), and
Ray Tune's asynchronous successive halving (ASHA) stops the trials whose cross-validation
loss trails after ``grace`` epochs. The validation manoeuvres are never read. The thesis'
configuration is always the first trial, so the table ranks it among the others.

Writes into ``--out``:

- ``results.csv``: one row per trial (configuration, best cross-validation MSE and the
  epoch it was reached, epochs run, whether ASHA stopped it), best first;
- ``best.json``: the best trial's ``network`` settings (``python -m sysid.compare
  --network best.json`` trains with them), its feature set and family, best epoch and
  score;

A trial on a structured network's term set (``long_struct``, ``lat_struct`` in the
space's ``feature_set`` list) trains a structured network
(:class:`~sysid.identification.structured.StructuredRegressor`, scheduled on alpha and
beta) of the trial's size; ``results.csv`` names each trial's ``family``.
- ``report.md``: the table and the thesis configuration's rank;
- ``ray_results/``: Ray Tune's own trial folders (not in ``~/ray_results``).

The modelling data come from the same cached campaign as ``python -m sysid.compare``
(``--preset``, ``--seed``, ``--sensors``, ``--fidelity``), in ``OUT/cache``.
"""

import argparse
import os
import shlex
import sys
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd

from f16_model.errors import F16Error

from ..errors import CompareError
from ..flighttest.campaign import preset as campaign_preset
from ..flighttest.sensors import SENSOR_PRESETS
from ..identification.datasets import COEFFICIENTS, coefficient_data
from ..identification.features import FEATURE_SETS
from ..identification.structured import SCHEDULE
from ..io import write_json, write_text
from ..progress import StageTimer, say
from ..provenance import RunClock, code_fingerprint, provenance_line
from .config import PRESETS
from .specs import FS_BY_GROUP, STRUCTURED_CHOICE
from .stages import modelling_data

__all__ = ["SPACES", "THESIS_CONFIG", "STRUCTURED_SETS", "family_of_set", "run_tune",
           "main"]

#: The structured networks' term sets: a trial on one trains a structured network.
STRUCTURED_SETS = tuple(g[STRUCTURED_CHOICE] for g in FS_BY_GROUP.values())

#: The thesis' network and optimiser (section 4.2); always evaluated as the first trial.
THESIS_CONFIG = {"hidden_layers": 10, "units": 128, "activation": "relu",
                 "learning_rate": 1e-3, "batch_size": 1024}

#: Named search spaces: lists are choices; ``{"loguniform": [lo, hi]}`` a log-uniform
#: range. ``feature_set`` defaults to the coefficient's sets of the thesis.
SPACES = {
    "default": {"hidden_layers": [2, 4, 6, 8, 10], "units": [32, 64, 128, 256],
                "activation": ["relu", "tanh", "elu"],
                "learning_rate": {"loguniform": [1e-4, 3e-3]},
                "batch_size": [256, 512, 1024, 2048]},
    "tiny": {"hidden_layers": [1, 2], "units": [8, 16], "activation": ["relu", "tanh"],
             "learning_rate": {"loguniform": [1e-3, 1e-2]}, "batch_size": [256, 512]},
}
_KEYS = ("hidden_layers", "units", "activation", "learning_rate", "batch_size",
         "feature_set")


def _load_space(space, coefficient):
    """A search space (name, TOML file or dict) checked and given its feature sets."""
    if isinstance(space, dict):
        doc = dict(space)
    elif str(space) in SPACES:
        doc = dict(SPACES[str(space)])
    else:
        try:
            doc = tomllib.loads(Path(space).read_text())
        except (OSError, tomllib.TOMLDecodeError) as err:
            raise CompareError(f"search space {space!r} is neither a named space "
                               f"({', '.join(SPACES)}) nor a readable TOML file: {err}.") \
                from None
    unknown = set(doc) - set(_KEYS)
    if unknown:
        raise CompareError(f"unknown search-space keys {sorted(unknown)}; valid: "
                           f"{', '.join(_KEYS)}.")
    group = COEFFICIENTS[coefficient][2]
    doc.setdefault("feature_set", [FS_BY_GROUP[group][k] for k in ("fs1", "fs2")])
    for k in _KEYS:
        v = doc.get(k, [THESIS_CONFIG[k]] if k in THESIS_CONFIG else None)
        if isinstance(v, dict):
            if set(v) != {"loguniform"} or len(v["loguniform"]) != 2 \
                    or not 0 < v["loguniform"][0] < v["loguniform"][1]:
                raise CompareError(f"search-space key {k}: a range is "
                                   "{loguniform = [lo, hi]} with 0 < lo < hi.")
        elif not isinstance(v, list) or not v:
            raise CompareError(f"search-space key {k} must be a non-empty list of choices "
                               "or {loguniform = [lo, hi]}.")
        doc[k] = v
    bad = [f for f in doc["feature_set"] if f not in FEATURE_SETS]
    if bad:
        raise CompareError(f"unknown feature sets {bad}; valid: {', '.join(FEATURE_SETS)}.")
    return doc


def family_of_set(name):
    """``'structured'`` for a structured network's term set (``long_struct``,
    ``lat_struct``: a trial on it trains a structured network of the trial's size), else
    ``'network'``."""
    return "structured" if name in STRUCTURED_SETS else "network"


def _param_space(doc):
    from ray import tune

    return {k: (tune.loguniform(*v["loguniform"]) if isinstance(v, dict) else tune.choice(v))
            for k, v in doc.items()}


def _trial(config, data, coefficient, n_folds, epochs, seed):
    """Ray Tune trainable: report the cross-validation MSE after every epoch."""
    from ray import tune

    from ..identification.crossval import iter_cv

    cd_target = COEFFICIENTS[coefficient][0]
    params = {k: config[k] for k in THESIS_CONFIG}
    family = family_of_set(config["feature_set"])
    if family == "structured":
        params["schedule"] = list(SCHEDULE)
    for r in iter_cv(FEATURE_SETS[config["feature_set"]], cd_target, data, n_folds, seed,
                     epochs=epochs, family=family, **params):
        tune.report({"cv_mse": r["cv_mse"], "epoch": r["epoch"]})


def _summarise(grid, epochs):
    rows = []
    for res in grid:
        if res.error is not None:
            raise CompareError(f"a tune trial failed: {res.error}")
        hist = res.metrics_dataframe
        i = int(np.argmin(hist["cv_mse"].to_numpy()))
        row = {k: res.config[k] for k in _KEYS}
        row["family"] = family_of_set(row["feature_set"])
        row.update({"cv_mse": float(hist["cv_mse"].iloc[i]), "best_epoch": int(hist["epoch"].iloc[i]),
                    "epochs_run": int(hist["epoch"].max()),
                    "stopped_by_asha": bool(int(hist["epoch"].max()) < epochs),
                    "thesis_config": all(res.config[k] == v for k, v in THESIS_CONFIG.items())})
        rows.append(row)
    table = pd.DataFrame(rows).sort_values("cv_mse", kind="stable").reset_index(drop=True)
    table.insert(0, "rank", np.arange(1, len(table) + 1))
    return table


def run_tune(coefficient="Cm", preset="quick", out="reports/tune_quick", space="default",
             samples=20, folds=3, epochs=None, grace=None, seed=0, fidelity="hifi",
             sensors=None, jobs=2, address=None, quiet=False, command=None):
    """Run the search; returns ``(results table, best dict)``. See the module docstring.

    Parameters
    ----------
    coefficient : {'CD', 'CL', 'Cm', 'CY', 'Cl', 'Cn'}
    preset : {'quick', 'thesis'}
        The campaign, sensors (unless ``sensors``) and epoch limit of ``compare``.
    space : str, path-like or dict
        A named space (:data:`SPACES`) or a TOML file of the same keys.
    samples : int
        Trials (the thesis configuration is the first of them).
    folds : int
        Grouped cross-validation folds over the training manoeuvres.
    epochs : int, optional
        Epochs per trial (ASHA's ``max_t``); default: the preset's limit.
    grace : int, optional
        ASHA's grace period: epochs before a trial may be stopped (default: epochs // 8,
        at least 1).
    jobs : int
        CPUs of the Ray instance started here (without ``address``); one trial per CPU.
    address : str, optional
        A running Ray cluster instead.
    """
    from .engine import RayEngine, _ray

    if coefficient not in COEFFICIENTS:
        raise CompareError(f"unknown coefficient {coefficient!r}; valid: "
                           f"{', '.join(COEFFICIENTS)}.")
    if preset not in PRESETS:
        raise CompareError(f"unknown preset {preset!r}; valid: {', '.join(PRESETS)}.")
    for name, v in (("samples", samples), ("folds", folds), ("jobs", jobs)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise CompareError(f"{name} must be a positive integer, got {v!r}.")
    doc = _load_space(space, coefficient)
    cfg_p = PRESETS[preset]
    # The thesis preset chooses its epochs by CV; its longest curve is the tune's limit.
    epochs = int(epochs or (cfg_p["cv"]["max_epochs"] if cfg_p["epochs"] == "cv"
                            else cfg_p["epochs"]))
    grace = int(grace or max(1, epochs // 8))
    sensors = sensors or cfg_p.get("sensors", "flight_test")
    show = not quiet
    clock = RunClock()
    out_arg = out
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    timer = StageTimer()
    with timer.stage("data"):
        md = modelling_data(campaign_preset(cfg_p["campaign"]), out / "cache", seed, fidelity,
                            sensors, False, show)
        train = coefficient_data(md.data, coefficient).train     # never the validation ones
    with timer.stage("search"):
        # Ray Tune's boxed console output; its trial folders keep everything.
        os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")
        ray = _ray()
        from ray import tune
        from ray.tune.schedulers import ASHAScheduler
        from ray.tune.search.basic_variant import BasicVariantGenerator

        engine = RayEngine(address, jobs)
        engine._init()
        try:
            thesis = dict(THESIS_CONFIG, feature_set=doc["feature_set"][-1])
            say(f"tuning {coefficient}: {samples} trials, {folds}-fold grouped CV over "
                f"{train['test_point'].nunique()} training manoeuvres, up to {epochs} epochs "
                f"(ASHA grace {grace}) on Ray", show)
            trainable = tune.with_resources(
                tune.with_parameters(_trial, data=train, coefficient=coefficient,
                                     n_folds=folds, epochs=epochs, seed=seed), {"cpu": 1})
            tuner = tune.Tuner(
                trainable, param_space=_param_space(doc),
                tune_config=tune.TuneConfig(
                    num_samples=samples,
                    scheduler=ASHAScheduler(metric="cv_mse", mode="min", max_t=epochs,
                                            grace_period=grace, reduction_factor=3),
                    search_alg=BasicVariantGenerator(points_to_evaluate=[thesis],
                                                     random_state=seed)),
                run_config=tune.RunConfig(name="tune", storage_path=str(out / "ray_results"),
                                          verbose=0))
            grid = tuner.fit()
            table = _summarise(grid, epochs)
        finally:
            engine.close()
            del ray
    wall = sum(timer.times.values())
    best_row = table.iloc[0]
    best = {"coefficient": coefficient,
            "network": {k: (best_row[k].item() if hasattr(best_row[k], "item")
                            else best_row[k]) for k in THESIS_CONFIG},
            "feature_set": str(best_row["feature_set"]), "family": str(best_row["family"]),
            "best_epoch": int(best_row["best_epoch"]),
            "cv_mse": float(best_row["cv_mse"]), "folds": folds, "epochs": epochs,
            "grace": grace, "samples": samples, "preset": preset, "seed": seed,
            "sensors": sensors, "fidelity": fidelity, "wall_time_s": wall,
            "wall_times_s": timer.times,
            # Every setting spelled out: a preset's defaults may change, this may not.
            "command": shlex.join([
                "python", "-m", "sysid.tune", "--coefficient", coefficient, "--preset",
                preset, "--sensors", sensors, "--fidelity", fidelity, "--seed", str(seed),
                "--samples", str(samples), "--folds", str(folds), "--epochs", str(epochs),
                "--grace", str(grace),
                *([] if isinstance(space, dict) else ["--space", str(space)]),
                "--jobs", str(jobs), "--out", str(out_arg)])}
    best["provenance"] = clock.provenance(command or best["command"],
                                          code=code_fingerprint("tune"))
    _write(out, table, best)
    say(f"best: {best['network']} with {best['feature_set']}, CV MSE {best['cv_mse']:.3e}; "
        f"{out / 'best.json'}", show)
    return table, best


def _write(out, table, best):
    write_text(out / "results.csv", table.to_csv(index=False))
    write_json(out / "best.json", best, indent=1)
    th = table[table["thesis_config"]]
    lines = [f"# Architecture and optimiser search: {best['coefficient']}", "",
             f"{best['samples']} trials on Ray Tune (ASHA: grace {best['grace']} epochs, "
             f"reduction factor 3, at most {best['epochs']} epochs), each scored by "
             f"{best['folds']}-fold grouped cross-validation over the training manoeuvres "
             f"of the {best['preset']} preset (seed {best['seed']}, {best['sensors']} "
             f"sensors). The validation manoeuvres were not read. Wall time "
             f"{best['wall_time_s']:.0f} s. Regenerate with: `{best['command']}`", "",
             provenance_line(best.get("provenance")), ""]
    if len(th):
        r = th.iloc[0]
        lines += [f"The thesis' configuration (10 x 128 ReLU, Adam 1e-3, batch 1024, "
                  f"{r['feature_set']}) ranks {int(r['rank'])} of {len(table)}: CV MSE "
                  f"{r['cv_mse']:.3e} against the best {best['cv_mse']:.3e} "
                  f"({r['cv_mse'] / best['cv_mse']:.2f}x), after {int(r['epochs_run'])} "
                  "epochs.", ""]
    cols = ["rank", "hidden_layers", "units", "activation", "learning_rate", "batch_size",
            "feature_set", "cv_mse", "best_epoch", "epochs_run", "stopped_by_asha"]
    lines.append("| " + " | ".join(cols) + " |")
    lines.append("|" + "---|" * len(cols))
    for _, r in table.iterrows():
        cells = [f"{r[c]:.3e}" if c == "cv_mse" else f"{r[c]:.2e}" if c == "learning_rate"
                 else str(r[c]) for c in cols]
        lines.append("| " + " | ".join(cells) + " |")
    write_text(out / "report.md", "\n".join(lines) + "\n")


def _parser():
    ap = argparse.ArgumentParser(
        prog="python -m sysid.tune",
        description="Search network and optimiser settings on Ray Tune (ASHA), each trial "
                    "scored by grouped cross-validation over the training manoeuvres; "
                    "writes results.csv, best.json (for python -m sysid.compare --network) "
                    "and report.md.")
    ap.add_argument("--coefficient", default="Cm", choices=list(COEFFICIENTS),
                    help="the aerodynamic coefficient whose network is tuned: "
                         f"{', '.join(COEFFICIENTS)} (default: Cm)")
    ap.add_argument("--preset", default="quick", choices=sorted(PRESETS),
                    help="the python -m sysid.compare preset whose campaign, sensors "
                         "(unless --sensors) and epoch limit are used: "
                         f"{', '.join(sorted(PRESETS))} (default: quick)")
    ap.add_argument("--out", default=None, help="output folder (default: "
                                                "reports/tune_<preset>_<coefficient>)")
    ap.add_argument("--space", default="default",
                    help=f"search space: {', '.join(SPACES)}, or a TOML file with the keys "
                         f"{', '.join(_KEYS)} (default: default)")
    ap.add_argument("--samples", type=int, default=20, help="trials (default: 20)")
    ap.add_argument("--folds", type=int, default=3, help="grouped CV folds (default: 3)")
    ap.add_argument("--epochs", type=int, default=None,
                    help="epochs per trial (default: the preset's limit)")
    ap.add_argument("--grace", type=int, default=None,
                    help="ASHA grace period in epochs (default: epochs // 8)")
    ap.add_argument("--seed", type=int, default=0,
                    help="seed of the campaign's sensor noise, of the cross-validation "
                         "folds and the networks' initial weights, and of the search's "
                         "random draws (default: 0)")
    ap.add_argument("--fidelity", default="hifi", choices=("hifi", "lofi"),
                    help="aerodynamic model the campaign is flown with: hifi (NASA "
                         "TP-1538 tables) or lofi (Stevens & Lewis tables) (default: hifi)")
    ap.add_argument("--sensors", default=None, choices=sorted(SENSOR_PRESETS),
                    help="sensor preset (default: the preset's)")
    ap.add_argument("--jobs", type=int, default=2,
                    help="CPUs of the Ray instance started here (default: 2)")
    ap.add_argument("--address", default=None,
                    help="a running Ray cluster (e.g. 10.0.0.5:6379, or auto) instead of "
                         "a Ray instance started here")
    ap.add_argument("--quiet", action="store_true",
                    help="write no stage lines or progress to stderr (Ray Tune runs "
                         "with verbose=0 either way)")
    return ap


def main(argv=None):
    """``python -m sysid.tune``; returns the exit status (0, or 2 on an error)."""
    ap = _parser()
    args = ap.parse_args(argv)
    command = shlex.join(["python", "-m", "sysid.tune",
                          *(argv if argv is not None else sys.argv[1:])])
    try:
        run_tune(args.coefficient, args.preset,
                 args.out or f"reports/tune_{args.preset}_{args.coefficient}", args.space,
                 args.samples, args.folds, args.epochs, args.grace, args.seed, args.fidelity,
                 args.sensors, args.jobs, args.address, args.quiet, command)
    except (F16Error, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0
