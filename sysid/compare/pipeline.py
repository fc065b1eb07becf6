"""``python -m sysid.compare``: campaign, preprocessing, training, evaluation, report.

Two comparisons of the thesis:

``features`` (chapter 5)
    For each of CD, CL, Cm, CY, Cl, Cn a model per feature set (Tables 5.1 / 5.2),
    scored on the validation manoeuvres of the coefficient's manoeuvre types.
``envelope`` (chapter 6)
    Cm models trained on the campaign's cases (thesis: six envelope-coverage cases) with
    the complex longitudinal feature set, scored on the linear-region, nonlinear-region
    and all validation short-period manoeuvres.

Every stage is cached under the output folder: the campaign (a resumable campaign
folder), the modelling data set, and each trained model under a hash of its whole
configuration (data, feature set, target, training points, network and training
settings), so a re-run or a run after an interruption trains only what is missing.
"""

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

import pandas as pd

from f16_model.errors import F16Error

from ..coefficients.preprocess import preprocess_logs
from ..differentiate import DEFAULT_METHOD
from ..errors import CompareError
from ..flighttest.campaign import campaign_to_toml
from ..flighttest.campaign import preset as campaign_preset
from ..flighttest.flight import fly_campaign
from ..flighttest.sensors import SENSOR_PRESETS, sensor_settings
from ..identification.datasets import COEFFICIENTS, coefficient_data
from ..identification.features import FEATURE_SETS, LONGITUDINAL_FS2
from ..identification.metrics import score
from ..progress import say
from ..report import versions
from .engine import ENGINES, estimators_for, make_engine
from .report import plot_envelope, plot_features, plot_simulation, write_report
from .thesis_results import ENVELOPE_RESULTS, FEATURE_SET_RESULTS

__all__ = ["PRESETS", "NETWORK_KEYS", "CompareError", "run", "main", "modelling_data",
           "load_network", "network_label"]

#: Preset -> campaign, protocol and training settings (the network is the thesis'
#: 10 x 128 ReLU). ``quick`` follows a reduced protocol (campaign ``reduced``: 8 training
#: and 3 validation manoeuvres per type), so its report quotes no thesis figure; it trains
#: on all 8 training manoeuvres for a fixed 20 epochs, because holding 2 of 8 out for
#: early stopping removes a quarter of the envelope (docs/modelling.md gives the numbers).
#: Its proof of match flies free flight only; the thesis preset adds the decoupled flights
#: and the one-coefficient-at-a-time diagnosis (``sysid.compare.checks``).
PRESETS = {
    "quick": {"campaign": "reduced", "protocol": "reduced", "epochs": 20, "patience": 8,
              "batch_size": 1024, "validation_fraction": 0.0, "decoupled": False},
    "thesis": {"campaign": "thesis", "protocol": "thesis", "epochs": 200, "patience": 15,
               "batch_size": 1024, "diagnose": True},
}
#: Presets of ``python -m sysid.compare weight-balance`` (see sysid.weight_balance.report).
WB_PRESET_NAMES = ("quick", "paper")
_FS_BY_GROUP = {"longitudinal": ("long_fs1", "long_fs2"), "lateral": ("lat_fs1", "lat_fs2")}
_ENVELOPE_FS = LONGITUDINAL_FS2


#: Network and optimiser settings a ``--network`` file may set (``sysid.tune`` writes one).
NETWORK_KEYS = {"hidden_layers": int, "units": int, "activation": str,
                "learning_rate": float, "batch_size": int}


def load_network(network):
    """Network settings from a ``--network`` file (JSON with a ``network`` table) or dict.

    Returns ``(settings, source)``; raises :class:`CompareError` naming a bad key or value.
    """
    source = None
    if not isinstance(network, dict):
        source = str(network)
        try:
            doc = json.loads(Path(network).read_text())
        except (OSError, ValueError) as err:
            raise CompareError(f"cannot read the network file {network}: {err}. Give the "
                               "best.json that python -m sysid.tune writes.") from None
        network = doc.get("network", doc) if isinstance(doc, dict) else doc
    if not isinstance(network, dict):
        raise CompareError(f"the network settings must be a table of "
                           f"{', '.join(NETWORK_KEYS)}; got {type(network).__name__}.")
    unknown = set(network) - set(NETWORK_KEYS)
    if unknown:
        raise CompareError(f"unknown network settings {sorted(unknown)}; valid: "
                           f"{', '.join(NETWORK_KEYS)}.")
    out = {}
    for k, v in network.items():
        typ = NETWORK_KEYS[k]
        if typ is str:
            if v not in ("relu", "tanh", "sigmoid", "elu", "linear"):
                raise CompareError(f"network activation {v!r} is not one of relu, tanh, "
                                   "sigmoid, elu, linear.")
        elif isinstance(v, bool) or not isinstance(v, (int, float)) or v <= 0 or (
                typ is int and int(v) != v):
            raise CompareError(f"network setting {k} must be a positive "
                               f"{'integer' if typ is int else 'number'}, got {v!r}.")
        out[k] = typ(v)
    return out, source


def network_label(cfg):
    """``'10 x 128 ReLU'`` for training settings ``cfg`` (defaults: the thesis')."""
    act = cfg.get("activation", "relu")
    return (f"{cfg.get('hidden_layers', 10)} x {cfg.get('units', 128)} "
            f"{'ReLU' if act == 'relu' else act}")


def _config_hash(doc, n):
    """The first ``n`` hex digits of the SHA-256 of a JSON document (keys sorted)."""
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:n]


def _model_specs(campaign, comparisons, data_key, train_cfg):
    specs = []
    if "features" in comparisons:
        for coef, (_, _, group) in COEFFICIENTS.items():
            for i, fs in enumerate(_FS_BY_GROUP[group], start=1):
                specs.append({"kind": "features", "coefficient": coef, "feature_set": fs,
                              "fs_index": i, "train_points": None})
    if "envelope" in comparisons:
        if not campaign.cases:
            raise CompareError(f"campaign {campaign.name!r} defines no cases for the "
                               "envelope comparison; add [cases] to its definition.")
        every = {p.name for p in campaign.points
                 if p.role == "train" and p.manoeuvre in COEFFICIENTS["Cm"][1]}
        for case, members in campaign.cases.items():
            # A case of every training manoeuvre is the feature-set model itself: the
            # same key, so it is trained once.
            specs.append({"kind": "envelope", "coefficient": "Cm",
                          "feature_set": _ENVELOPE_FS.name, "case": case,
                          "train_points": None if set(members) == every
                          else sorted(members)})
    for s in specs:
        fs = FEATURE_SETS[s["feature_set"]]
        key_doc = {"data": data_key, "coefficient": s["coefficient"],
                   "target": COEFFICIENTS[s["coefficient"]][0], "features": fs.to_dict(),
                   "train_points": s["train_points"], "training": train_cfg}
        s["key"] = _config_hash(key_doc, 16)
    return specs


def _label(spec):
    return f"{spec['kind']} {spec['coefficient']} {spec.get('case', spec['feature_set'])}"


def _stacks(specs, data, train_cfg):
    """``specs`` sorted into stacks trained as one computation (lists of specs)."""
    from ..identification.stacked import stack_groups

    ests, frames = estimators_for(specs, data, train_cfg)
    return [[specs[i] for i in g] for g in stack_groups(ests, frames)]


def _load(spec, cache_dir):
    from ..identification.regressor import CoefficientRegressor, ModelError

    folder = Path(cache_dir) / spec["key"]
    try:
        return CoefficientRegressor.load(folder)
    except ModelError as err:
        raise CompareError(f"corrupt cache entry {folder}: {err}") from None


def _train_all(specs, data_path, cache_dir, train_cfg, engine, show):
    """Train what the cache lacks, in stacks; returns ``({key: model}, n_cached)``."""
    cache_dir = Path(cache_dir)
    todo = []
    for s in specs:
        if (cache_dir / s["key"] / "model.json").exists():
            _load(s, cache_dir)              # a corrupt entry stops the run here
        else:
            todo.append(s)
    cached = len(specs) - len(todo)
    if cached:
        say(f"  {cached} model(s) from the cache", show)
    stacks = _stacks(todo, pd.read_parquet(data_path), train_cfg) if todo else []
    n = len(stacks)

    def label(k, stack):
        return (f"  [{k}/{n}] " + (_label(stack[0]) if len(stack) == 1 else
                                   f"stack of {len(stack)}: "
                                   + ", ".join(_label(s) for s in stack)))

    engine.train(stacks, data_path, cache_dir, train_cfg, label, show)
    return {s["key"]: _load(s, cache_dir) for s in specs}, cached


def _metrics_table(frame, target, pred_col):
    return score(frame[target].to_numpy(), frame[pred_col].to_numpy())


def _evaluate(specs, models, data):
    results = {"features": {}, "envelope": {}}
    predictions = {}
    for s in specs:
        cd = coefficient_data(data, s["coefficient"], s["train_points"])
        val = cd.validation.copy()
        val["prediction"] = models[s["key"]].predict(val)
        predictions[s["key"]] = val
        per_point = {str(tp): score(g[cd.target].to_numpy(), g["prediction"].to_numpy())
                     for tp, g in val.groupby("test_point", observed=True)}
        per_region = {str(rg): score(g[cd.target].to_numpy(), g["prediction"].to_numpy())
                      for rg, g in val.groupby("region", observed=True)}
        entry = {"overall": _metrics_table(val, cd.target, "prediction"),
                 "per_region": per_region, "per_manoeuvre": per_point,
                 "n_train_samples": int(len(cd.train)), "n_validation_samples": int(len(val)),
                 "epochs_run": int(models[s["key"]].epochs_run_), "model_key": s["key"]}
        if s["kind"] == "features":
            results["features"].setdefault(s["coefficient"], {})[s["feature_set"]] = entry
        else:
            results["envelope"][s["case"]] = entry
    return results, predictions


def modelling_data(campaign, cache, seed=0, fidelity="hifi", sensors="flight_test",
                   compat=False, show=True, timings=None):
    """Fly ``campaign`` and preprocess it, cached in the folder ``cache``.

    Returns a dict: ``logs`` (corrected when ``compat``), ``data`` (the modelling data
    set), ``data_key`` (what the data depend on, part of every model's cache key),
    ``data_path`` (the cached parquet file) and ``compat`` (the compatibility results or
    None). ``timings``, a dict, receives the stages' wall times (s).
    """
    timings = {} if timings is None else timings
    cache = Path(cache)
    cache.mkdir(parents=True, exist_ok=True)

    t0 = time.perf_counter()
    say(f"campaign {campaign.name}: {len(campaign.points)} manoeuvres ({fidelity}, "
        f"{sensors})", show)
    # The folder name carries the sensor model's definition: a changed preset flies anew.
    sensor_tag = _config_hash(sensor_settings(sensors), 8)
    logs = fly_campaign(campaign, cache / f"campaign_{fidelity}_{sensors}_{seed}_{sensor_tag}",
                        fidelity=fidelity, sensors=sensors, seed=seed, progress=show)
    timings["campaign"] = time.perf_counter() - t0

    compat_found = None
    if compat:
        from ..compat import COMPAT_VERSION, correct_logs
        from .compat import compat_results

        t0 = time.perf_counter()
        say("data compatibility: estimating the sensor errors of each flight", show)
        corrected, compat_res = correct_logs(logs)
        compat_found = compat_results(logs, compat_res, preprocess_logs(logs),
                                      preprocess_logs(corrected))
        logs = corrected
        timings["compat"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    say("preprocessing into total coefficients", show)
    data = preprocess_logs(logs)
    # The sensor model's definition is part of the key: a changed preset must not reuse
    # data or models of the old one.
    data_key = {"campaign": hashlib.sha256(campaign_to_toml(campaign).encode()).hexdigest(),
                "fidelity": fidelity, "sensors": sensors, "seed": int(seed),
                "sensor_model": sensor_settings(sensors), "differentiator": DEFAULT_METHOD}
    if compat:
        data_key["compat"] = COMPAT_VERSION
    data_path = cache / f"data_{_config_hash(data_key, 12)}.parquet"
    if not data_path.exists():
        tmp = data_path.with_suffix(".tmp")
        data.to_parquet(tmp, index=False)
        tmp.replace(data_path)
    timings["preprocessing"] = time.perf_counter() - t0
    return {"logs": logs, "data": data, "data_key": data_key, "data_path": data_path,
            "compat": compat_found}


def run(comparison="all", preset="quick", out="reports/quick", seed=0, fidelity="hifi",
        sensors="flight_test", jobs=1, epochs=None, quiet=False, command=None, checks=True,
        compat=False, engine="local", address=None, network=None):
    """Run the pipeline and write the report folder; returns the summary dict.

    Parameters
    ----------
    comparison : {'features', 'envelope', 'all'}
    preset : {'quick', 'thesis'}
        ``quick``: the reduced protocol (about a minute); ``thesis``: the thesis'.
    out : str or path-like
        Report folder; its ``cache/`` keeps the campaign, data and models.
    seed : int
        Seeds the sensor noise and the training.
    fidelity : {'hifi', 'lofi'}
    sensors : str
        Sensor preset (:data:`sysid.flighttest.sensors.SENSOR_PRESETS`).
    jobs : int
        Parallel training processes (the local engine), or the CPUs of a Ray instance
        started here (``engine='ray'`` without ``address``).
    epochs : int, optional
        Overrides the preset's epoch limit.
    quiet : bool
        No progress output.
    command : str, optional
        The command line recorded in the report.
    checks : bool
        With the features comparison: the classical baselines and the proof-of-match
        simulation (:mod:`sysid.compare.checks`).
    compat : bool
        Correct the logs by the data compatibility check of their flights
        (:func:`sysid.compat.correct_logs`) before preprocessing; the report scores the
        estimates against the drawn sensor errors (:mod:`sysid.compare.compat`).
    engine : {'local', 'ray'}
        Where the training jobs run (:mod:`sysid.compare.engine`); the models are the
        same either way.
    address : str, optional
        The Ray cluster to use (``engine='ray'``); default: start Ray here.
    network : str, path-like or dict, optional
        Network and optimiser settings replacing the thesis' 10 x 128 ReLU, Adam 1e-3,
        batch 1024 (:data:`NETWORK_KEYS`), e.g. the ``best.json`` of ``python -m
        sysid.tune``. They enter every model's cache key.
    """
    if comparison not in ("features", "envelope", "all"):
        raise CompareError(f"comparison must be features, envelope or all, got {comparison!r}.")
    if preset not in PRESETS:
        hint = (" ('paper' is a preset of the weight-balance comparison: "
                "python -m sysid.compare weight-balance --preset paper)"
                if preset in WB_PRESET_NAMES else "")
        raise CompareError(f"unknown preset {preset!r} for the {comparison} comparison; "
                           f"valid: {', '.join(sorted(PRESETS))}{hint}.")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise CompareError(f"jobs must be a positive integer, got {jobs!r}.")
    runner = make_engine(engine, jobs, address)
    show = not quiet
    out = Path(out)
    cache = out / "cache"
    cache.mkdir(parents=True, exist_ok=True)
    cfg_p = PRESETS[preset]
    train_cfg = {"epochs": int(epochs or cfg_p["epochs"]), "patience": cfg_p["patience"],
                 "batch_size": cfg_p["batch_size"], "seed": int(seed)}
    if "validation_fraction" in cfg_p:
        train_cfg["validation_fraction"] = cfg_p["validation_fraction"]
    net_source = None
    if network is not None:
        net, net_source = load_network(network)
        train_cfg.update(net)
    campaign = campaign_preset(cfg_p["campaign"])
    comparisons = ("features", "envelope") if comparison == "all" else (comparison,)
    timings = {}
    md = modelling_data(campaign, cache, seed, fidelity, sensors, compat, show, timings)
    logs, data, data_key, data_path = md["logs"], md["data"], md["data_key"], md["data_path"]
    compat_found = md["compat"]

    t0 = time.perf_counter()
    specs = _model_specs(campaign, comparisons, data_key, train_cfg)
    unique = []
    for s in specs:                       # the first spec of each key, in order
        if all(u["key"] != s["key"] for u in unique):
            unique.append(s)
    shared = len(specs) - len(unique)
    where = (f"{jobs} job(s)" if engine == "local" else
             f"Ray at {address}" if address else f"Ray, {jobs} CPU(s)")
    say(f"training {len(unique)} models ({where})"
        + (f", {shared} shared by two comparisons" if shared else "")
        + f"; cache {cache / 'models'}", show)
    try:
        models, cached = _train_all(unique, data_path, cache / "models", train_cfg, runner,
                                    show)
    finally:
        runner.close()
    timings["training"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    say("evaluating on the validation manoeuvres and plotting", show)
    results, predictions = _evaluate(specs, models, data)
    if compat_found is not None:
        results["compat"] = compat_found
    figdir = out / "figures"
    figdir.mkdir(exist_ok=True)
    counts = campaign.counts()
    cfg = {"comparison": comparison, "preset": preset, "protocol": cfg_p["protocol"],
           "fidelity": fidelity, "sensors": sensors, "seed": int(seed), "jobs": jobs, "engine": engine,
           "training": train_cfg, "network": network_label(train_cfg),
           "network_file": net_source, "campaign": campaign.name,
           "campaign_counts": "; ".join(f"{m.replace('_', ' ')} {c['train']} training + "
                                        f"{c['validation']} validation"
                                        for m, c in counts.items()),
           "envelope_feature_set": _ENVELOPE_FS.name, "differentiator": DEFAULT_METHOD,
           "command": command or f"python -m sysid.compare {comparison} --preset {preset} "
                                 f"--out {out} --seed {seed} --fidelity {fidelity} "
                                 f"--sensors {sensors}" + (" --compat" if compat else ""),
           "compat": bool(compat)}
    figures = {"features": plot_features(specs, predictions, figdir),
               "envelope": plot_envelope(specs, results, predictions, figdir,
                                         with_thesis=cfg["protocol"] == "thesis")}
    timings["evaluation"] = time.perf_counter() - t0
    cfg["checks"] = bool(checks and "features" in comparisons)
    if cfg["checks"]:
        from .checks import SIMULATION_FEATURE_SETS, run_checks

        t0 = time.perf_counter()
        net_keys = {s["coefficient"]: s["key"] for s in specs if s["kind"] == "features"
                    and s["feature_set"] == SIMULATION_FEATURE_SETS[
                        COEFFICIENTS[s["coefficient"]][2]].name}
        found, traces = run_checks(
            data, logs, {c: models[k] for c, k in net_keys.items()}, cache / "checks",
            {"data": data_key, "networks": net_keys}, show,
            diagnose=cfg_p.get("diagnose", False), decoupled=cfg_p.get("decoupled", True))
        results.update(found)
        figures["simulation"] = plot_simulation(traces, results["simulation"], figdir)
        timings["checks"] = time.perf_counter() - t0
    report_path = write_report(out, cfg, results, figures, timings, unique, cached)
    summary = {"config": cfg, "versions": versions(), "wall_times_s": timings,
               "models": {"total": len(unique), "from_cache": cached,
                          "shared": shared},
               "results": results}
    if cfg["protocol"] == "thesis":
        summary["thesis"] = {"features": {k: {str(i): list(v) for i, v in d.items()}
                                          for k, d in FEATURE_SET_RESULTS.items()},
                             "envelope": ENVELOPE_RESULTS}
    tmp = out / ".summary.json.tmp"
    tmp.write_text(json.dumps(summary, indent=1, default=float))
    tmp.replace(out / "summary.json")
    say(f"report: {report_path}", show)
    return summary


def main(argv=None):
    """``python -m sysid.compare``; returns the exit status (0, or 2 on an error)."""
    ap = argparse.ArgumentParser(
        prog="python -m sysid.compare",
        description="Fly the campaign, preprocess it into total coefficients, train the "
                    "Keras models, evaluate them on the validation manoeuvres and write a "
                    "report folder (report.md, report.html, figures/, summary.json). "
                    "Every stage is cached in OUT/cache: re-running trains only what is "
                    "missing.")
    ap.add_argument("comparison", nargs="?", default="all",
                    choices=("features", "envelope", "all", "weight-balance"),
                    help="which comparison to run (default: all); weight-balance runs the "
                         "in-flight weight and balance identification instead")
    ap.add_argument("--preset", default="quick", choices=("quick", "thesis", "paper"),
                    help="features/envelope/all: quick (a reduced protocol, about a "
                         "minute) or thesis (the thesis' 128-manoeuvre protocol); "
                         "weight-balance: quick or paper (the paper's protocol) "
                         "(default: quick)")
    ap.add_argument("--out", default=None,
                    help="report folder (default: reports/<preset>, or "
                         "reports/weight_balance_<preset>)")
    ap.add_argument("--seed", type=int, default=0, help="seed of sensors and training (0)")
    ap.add_argument("--fidelity", default="hifi", choices=("hifi", "lofi"),
                    help="aerodynamic model flown: hifi (NASA TP-1538 tables) or lofi "
                         "(Stevens & Lewis tables) (default: hifi)")
    ap.add_argument("--sensors", default="flight_test", choices=sorted(SENSOR_PRESETS),
                    help="sensor preset (default: flight_test)")
    ap.add_argument("--jobs", type=int, default=1,
                    help="parallel training processes (default: 1; this machine has 2 cores)")
    ap.add_argument("--engine", default="local", choices=ENGINES,
                    help="where the training jobs run: local (this machine, --jobs "
                         "processes) or ray (a Ray cluster, see --address; docs/cluster.md)"
                         " (default: local)")
    ap.add_argument("--address", default=None,
                    help="with --engine ray: the cluster's address (ray start --head "
                         "prints it; 'auto' finds a local one); default: start Ray here "
                         "with --jobs CPUs")
    ap.add_argument("--network", default=None, metavar="FILE",
                    help="network and optimiser settings (JSON, e.g. the best.json of "
                         "python -m sysid.tune) instead of the thesis' 10 x 128 ReLU")
    ap.add_argument("--epochs", type=int, default=None,
                    help="override the preset's epoch limit (e.g. for a smoke test)")
    ap.add_argument("--no-checks", action="store_true",
                    help="skip the classical baselines and the proof-of-match simulation "
                         "of the features comparison")
    ap.add_argument("--compat", action="store_true",
                    help="correct the logs by the data compatibility check (sensor biases "
                         "and vane scale factors per flight) before preprocessing")
    ap.add_argument("--quiet", action="store_true", help="no progress output")
    args = ap.parse_args(argv)
    command = "python -m sysid.compare " + " ".join(argv if argv is not None else sys.argv[1:])
    try:
        if args.comparison == "weight-balance":
            if args.compat:
                raise CompareError("--compat belongs to the features/envelope/all "
                                   "comparisons: the weight-balance report always shows the "
                                   "in-flight estimates from corrected logs beside the "
                                   "uncorrected ones.")
            if args.preset not in WB_PRESET_NAMES:
                raise CompareError(
                    f"preset {args.preset!r} belongs to the features/envelope/all "
                    f"comparisons; weight-balance takes {' or '.join(WB_PRESET_NAMES)}.")
            from ..weight_balance.report import run_wb
            run_wb(args.preset, args.out or f"reports/weight_balance_{args.preset}", args.seed,
                   args.quiet, command=command)
            return 0
        out = args.out or f"reports/{args.preset}"
        run(args.comparison, args.preset, out, args.seed, args.fidelity, args.sensors,
            args.jobs, args.epochs, args.quiet, command=command, checks=not args.no_checks,
            compat=args.compat, engine=args.engine, address=args.address,
            network=args.network)
    except (F16Error, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0
