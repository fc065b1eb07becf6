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

import numpy as np
import pandas as pd

from f16_model.errors import F16Error

from ..coefficients.preprocess import preprocess_logs
from ..differentiate import DEFAULT_METHOD
from ..errors import CompareError
from ..flighttest.campaign import campaign_to_toml
from ..flighttest.campaign import preset as campaign_preset
from ..flighttest.flight import fly_campaign
from ..flighttest.flightlog import TRUTH_PREFIX
from ..flighttest.sensors import SENSOR_PRESETS, sensor_settings
from ..identification.datasets import COEFFICIENTS, coefficient_data
from ..identification.features import FEATURE_SETS, LONGITUDINAL_FS2, FeatureSet
from ..identification.metrics import score
from ..progress import Progress, say
from ..report import versions
from .diagnosis import (
    DiagnosisError,
    coverage_distances,
    explain_point,
    label_inputs,
    plot_coverage,
)
from .engine import ENGINES, estimators_for, make_engine
from .report import (
    plot_cv_curves,
    plot_envelope,
    plot_features,
    plot_simulation,
    write_report,
)
from .thesis_results import ENVELOPE_RESULTS, FEATURE_SET_RESULTS

__all__ = ["PRESETS", "NETWORK_KEYS", "CompareError", "run", "main", "modelling_data",
           "load_network", "network_label", "aggregate_seeds", "load_beside",
           "FEATURE_CHOICES"]

#: Preset -> campaign, protocol and training settings (the network is the thesis'
#: 10 x 128 ReLU). Both presets train on every training manoeuvre (``validation_fraction``
#: 0, no early stopping), so that model selection takes no coverage away from training.
#:
#: ``quick`` follows a reduced protocol (campaign ``reduced``: 8 training and 3 validation
#: manoeuvres per type), so its report quotes no thesis figure; it trains a fixed 20
#: epochs, and its proof of match flies free flight only.
#:
#: ``thesis`` follows the thesis: its campaign, ideal sensors (the thesis models none),
#: and the epoch count of each coefficient (and envelope case) chosen by grouped
#: cross-validation over its training manoeuvres (``cv``: folds, the longest curve,
#: patience), then a refit on all of them. It adds the decoupled flights and the
#: one-coefficient-at-a-time diagnosis (``sysid.compare.checks``).
#:
#: ``feature_sets`` lists the sets per coefficient: the thesis' two, the physics-informed
#: one and ``sel`` (the stepwise selection, :mod:`sysid.identification.selection`).
PRESETS = {
    "quick": {"campaign": "reduced", "protocol": "reduced", "sensors": "flight_test",
              "epochs": 20, "patience": 8, "batch_size": 1024, "validation_fraction": 0.0,
              "decoupled": False, "feature_sets": ("fs1", "fs2", "phys", "sel")},
    "thesis": {"campaign": "thesis", "protocol": "thesis", "sensors": "ideal",
               "epochs": "cv", "cv": {"folds": 3, "max_epochs": 100, "patience": 8},
               "patience": 15, "batch_size": 1024, "validation_fraction": 0.0,
               "diagnose": True, "feature_sets": ("fs1", "fs2", "phys", "sel")},
}
#: Presets of ``python -m sysid.compare weight-balance`` (see sysid.weight_balance.report).
WB_PRESET_NAMES = ("quick", "paper")
_FS_BY_GROUP = {"longitudinal": {"fs1": "long_fs1", "fs2": "long_fs2", "phys": "long_phys"},
                "lateral": {"fs1": "lat_fs1", "fs2": "lat_fs2", "phys": "lat_phys"}}
#: Feature-set choices per coefficient: the thesis' two, the physics-informed set and
#: the stepwise selection.
FEATURE_CHOICES = ("fs1", "fs2", "phys", "sel")
#: Folds of the stepwise selection's CV (fewer when a coefficient has fewer training
#: manoeuvres), and the fewest manoeuvres it runs on.
_SEL_FOLDS, _SEL_MIN_MANOEUVRES = 5, 3
#: The feature set whose cross-validation curve sets a coefficient's epoch count.
_CV_FS = "phys"
_ENVELOPE_FS = LONGITUDINAL_FS2


#: Network and optimiser settings a ``--network`` file may set (``sysid.tune`` writes one).
NETWORK_KEYS = {"hidden_layers": int, "units": int, "activation": str,
                "learning_rate": float, "batch_size": int, "lr_decay": float}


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
        if k == "lr_decay" and v > 1:
            raise CompareError(f"network setting lr_decay (the step size's factor per "
                               f"epoch) must be in (0, 1], got {v!r}.")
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


def _feature_sets(coef, choices, selected):
    """``(choice, FeatureSet)`` of coefficient ``coef`` for the preset's ``choices``."""
    group = COEFFICIENTS[coef][2]
    out = []
    for c in choices:
        if c == "sel":
            if coef in selected:
                out.append((c, selected[coef]))
        else:
            out.append((c, FEATURE_SETS[_FS_BY_GROUP[group][c]]))
    return out


def _envelope_cases(campaign):
    """``{case: training points or None (every training manoeuvre)}`` of the campaign."""
    if not campaign.cases:
        raise CompareError(f"campaign {campaign.name!r} defines no cases for the "
                           "envelope comparison; add [cases] to its definition.")
    every = {p.name for p in campaign.points
             if p.role == "train" and p.manoeuvre in COEFFICIENTS["Cm"][1]}
    # A case of every training manoeuvre is the feature-set model itself: the same key,
    # so it is trained once.
    return {case: None if set(members) == every else sorted(members)
            for case, members in campaign.cases.items()}


def _model_specs(campaign, comparisons, data_key, train_cfg, choices=("fs1", "fs2"),
                 selected=None, epochs_of=None, coefficients=None):
    """The models of one seed's run: dicts with the model's settings and cache ``key``.

    ``epochs_of`` maps ``("features", coefficient)`` / ``("envelope", case)`` to the
    epoch count chosen for it (default: ``train_cfg['epochs']``).
    """
    selected = selected or {}
    epochs_of = epochs_of or {}
    specs = []
    if "features" in comparisons:
        for coef in coefficients or COEFFICIENTS:
            for choice, fs in _feature_sets(coef, choices, selected):
                specs.append({"kind": "features", "coefficient": coef,
                              "feature_set": fs.name, "choice": choice, "features": fs,
                              "train_points": None,
                              "epochs": epochs_of.get(("features", coef))})
    if "envelope" in comparisons:
        for case, points in _envelope_cases(campaign).items():
            specs.append({"kind": "envelope", "coefficient": "Cm",
                          "feature_set": _ENVELOPE_FS.name, "choice": "fs2",
                          "features": _ENVELOPE_FS, "case": case, "train_points": points,
                          "epochs": (epochs_of.get(("envelope", case)) if points else
                                     epochs_of.get(("features", "Cm")))})
    for s in specs:
        cfg = dict(train_cfg)
        chosen = s.pop("epochs")
        if chosen is not None:
            cfg["epochs"] = int(chosen)
        fs = s["features"]
        s["features"] = fs.to_dict()              # plain data: specs travel to workers
        s["train"] = cfg
        key_doc = {"data": data_key, "coefficient": s["coefficient"],
                   "target": COEFFICIENTS[s["coefficient"]][0], "features": s["features"],
                   "train_points": s["train_points"], "training": cfg}
        s["key"] = _config_hash(key_doc, 16)
    return specs


def _label(spec):
    seed = f" s{spec['seed']}" if "seed" in spec else ""
    return f"{spec['kind']} {spec['coefficient']} {spec.get('case', spec['feature_set'])}{seed}"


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


def _scores(frame, target, pred):
    """``(vs reconstructed, vs truth or None)`` metrics of predictions on ``frame``."""
    truth = TRUTH_PREFIX + target
    got = score(frame[target].to_numpy(), pred)
    return got, (score(frame[truth].to_numpy(), pred) if truth in frame.columns else None)


def _evaluate(specs, models, data):
    """One seed's results: each model scored on its validation manoeuvres.

    Every metric is computed against the reconstructed coefficient (``overall``...) and,
    when the data carry the simulator's truth, against the true coefficient
    (``vs_truth``...); ``target_vs_truth`` scores the reconstructed coefficient itself
    against the truth: the loss of a model that learnt the truth exactly.
    """
    results = {"features": {}, "envelope": {}}
    predictions = {}
    for s in specs:
        cd = coefficient_data(data, s["coefficient"], s["train_points"])
        val = cd.validation.copy()
        val["prediction"] = models[s["key"]].predict(val)
        predictions[s["key"]] = val
        overall, vs_truth = _scores(val, cd.target, val["prediction"].to_numpy())
        entry = {"overall": overall}
        for name, col in (("per_region", "region"), ("per_manoeuvre", "test_point")):
            entry[name], by_truth = {}, {}
            for k, g in val.groupby(col, observed=True):
                entry[name][str(k)], by_truth[str(k)] = _scores(g, cd.target,
                                                                g["prediction"].to_numpy())
            if vs_truth is not None:
                entry[name + "_vs_truth"] = by_truth
        if vs_truth is not None:
            entry["vs_truth"] = vs_truth
            entry["target_vs_truth"] = _scores(val, cd.target, val[cd.target].to_numpy())[1]
            entry["target_vs_truth_per_manoeuvre"] = {
                str(k): _scores(g, cd.target, g[cd.target].to_numpy())[1]
                for k, g in val.groupby("test_point", observed=True)}
        entry.update({"n_train_samples": int(len(cd.train)),
                      "n_validation_samples": int(len(val)),
                      "epochs_run": int(models[s["key"]].epochs_run_), "model_key": s["key"],
                      "features": list(s["features"]["expressions"])})
        if s["kind"] == "features":
            results["features"].setdefault(s["coefficient"], {})[s["feature_set"]] = entry
        else:
            results["envelope"][s["case"]] = entry
    return results, predictions


def _mean_sd(tables):
    """Metric dicts of several seeds -> ``(mean dict, s.d. dict)`` (s.d. with ddof=1; 0
    for one seed)."""
    keys = tables[0].keys()
    arr = {k: np.array([t[k] for t in tables], float) for k in keys}
    mean = {k: float(v.mean()) for k, v in arr.items()}
    sd = {k: float(v.std(ddof=1)) if v.size > 1 else 0.0 for k, v in arr.items()}
    return mean, sd


def aggregate_seeds(per_seed, seeds):
    """Results of several seeds (as :func:`_evaluate` gives them) -> one results dict.

    Each entry's metric tables become the mean over seeds (``overall``, ``vs_truth``,
    ``per_region``..., ``target_vs_truth``), with the sample standard deviation beside
    (``overall_sd``, ``vs_truth_sd``, ``per_manoeuvre_sd``...); ``per_seed`` keeps each
    seed's ``overall`` and ``vs_truth``, ``seeds`` the seeds, ``epochs_run`` the first
    seed's value and ``epochs_run_per_seed`` all of them. Raises :class:`CompareError`
    when the seeds' results do not hold the same models.
    """
    seeds = [int(x) for x in seeds]
    if len(per_seed) != len(seeds) or not per_seed:
        raise CompareError(f"aggregate_seeds: {len(per_seed)} result sets for "
                           f"{len(seeds)} seeds.")

    def merge(entries):
        first = entries[0]
        out = {}
        for k, v in first.items():
            if k in ("overall", "vs_truth", "target_vs_truth"):
                out[k], out[k + "_sd"] = _mean_sd([e[k] for e in entries])
            elif k.startswith(("per_region", "per_manoeuvre", "target_vs_truth_per")):
                out[k], out[k + "_sd"] = {}, {}
                for sub in v:
                    out[k][sub], out[k + "_sd"][sub] = _mean_sd([e[k][sub] for e in entries])
            else:
                out[k] = v
        out["epochs_run_per_seed"] = [int(e["epochs_run"]) for e in entries]
        out["model_keys"] = [e["model_key"] for e in entries]
        out["per_seed"] = [{"seed": sd, "overall": e["overall"],
                            **({"vs_truth": e["vs_truth"]} if "vs_truth" in e else {})}
                           for sd, e in zip(seeds, entries)]
        out["seeds"] = seeds
        return out

    out = {"features": {}, "envelope": {}}
    for kind in ("features", "envelope"):
        names = [sorted(r[kind]) for r in per_seed]
        if any(n != names[0] for n in names):
            raise CompareError(f"aggregate_seeds: the seeds' {kind} results differ in their "
                               f"models ({names}).")
        for name in names[0]:
            if kind == "features":
                subs = [sorted(r[kind][name]) for r in per_seed]
                if any(x != subs[0] for x in subs):
                    raise CompareError(f"aggregate_seeds: the seeds' {name} models differ "
                                       f"({subs}).")
                out[kind][name] = {fs: merge([r[kind][name][fs] for r in per_seed])
                                   for fs in per_seed[0][kind][name]}
            else:
                out[kind][name] = merge([r[kind][name] for r in per_seed])
    return out


def _cv_epochs(campaign, comparisons, data, data_key, train_cfg, cv_cfg, cache_dir, show,
               coefficients=None):
    """Epoch counts by grouped CV over training manoeuvres (cached); see :data:`PRESETS`.

    One curve per coefficient (its ``phys`` set, the one set every run has that is not
    chosen itself) and per envelope case of fewer than every training manoeuvre. A
    coefficient's models train its best epoch; an envelope case's curve is reported, not
    used (:func:`_envelope_epochs`). Returns ``({("features", coef) | ("envelope",
    case): best epoch}, {label: cv record})``.
    """
    from ..identification.crossval import cv_epochs
    from ..identification.regressor import CoefficientRegressor

    jobs = []
    if "features" in comparisons:
        for coef in coefficients or COEFFICIENTS:
            fs = dict(_feature_sets(coef, (_CV_FS,), {}))[_CV_FS]
            jobs.append((("features", coef), coef, fs, None))
    if "envelope" in comparisons:
        for case, points in _envelope_cases(campaign).items():
            if points is not None:
                jobs.append((("envelope", case), "Cm", _ENVELOPE_FS, points))
            elif ("features", "Cm") not in [j[0] for j in jobs]:
                # the every-manoeuvre case is the features run's Cm model: same count
                fs = dict(_feature_sets("Cm", (_CV_FS,), {}))[_CV_FS]
                jobs.insert(0, (("features", "Cm"), "Cm", fs, None))
    cfg = dict(train_cfg, epochs=int(cv_cfg["max_epochs"]))
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    found, todo = {}, []
    for job in jobs:
        key_doc = {"data": data_key, "coefficient": job[1], "features": job[2].to_dict(),
                   "train_points": job[3], "training": cfg, "cv": cv_cfg}
        path = cache_dir / f"{_config_hash(key_doc, 16)}.json"
        if path.exists():
            found[job[0]] = json.loads(path.read_text())
        else:
            todo.append((job, path))
    if todo:
        say(f"choosing the epoch counts: {cv_cfg['folds']}-fold grouped CV over the "
            f"training manoeuvres, {len(todo)} curve(s) of up to {cv_cfg['max_epochs']} "
            f"epochs (patience {cv_cfg['patience']})", show)
        ests, frames = [], []
        for (_, coef, fs, points), _ in todo:
            cd = coefficient_data(data, coef, points)
            ests.append(CoefficientRegressor(fs, cd.target, **cfg))
            frames.append(cd.train)
        with Progress(int(cv_cfg["max_epochs"]), "  grouped CV", unit="epoch",
                      enabled=show) as bar:
            recs = cv_epochs(ests, frames, int(cv_cfg["folds"]), int(train_cfg["seed"]),
                             int(cv_cfg["patience"]), progress=bar)
        for ((label, coef, fs, points), path), rec in zip(todo, recs):
            rec = dict(rec, coefficient=coef, feature_set=fs.name, train_points=points)
            tmp = path.with_suffix(".tmp")
            tmp.write_text(json.dumps(rec, default=float))
            tmp.replace(path)
            found[label] = rec
    chosen = {label: int(rec["epochs"]) for label, rec in found.items()}
    records = {" ".join(label): dict(found[label]) for label, *_ in jobs}
    return chosen, records


def _envelope_epochs(campaign, data, epochs_of, batch_size):
    """``{("envelope", case): epochs}``: each case trains as many gradient steps as the
    full-envelope Cm model (``epochs_of[("features", "Cm")]`` on every training
    manoeuvre). A case's own grouped-CV curve leaves one of a few corner manoeuvres out
    at a time: it measures extrapolation to a corner, not the interpolation the case is
    scored on, and chose 1-2 epochs for the thesis' sparse cases (docs/modelling.md)."""
    if ("features", "Cm") not in epochs_of:
        return {}

    def steps(points):
        return -(-len(coefficient_data(data, "Cm", points).train) // int(batch_size))

    full = steps(None)
    return {("envelope", case): max(1, round(epochs_of[("features", "Cm")] * full
                                             / steps(points)))
            for case, points in _envelope_cases(campaign).items() if points is not None}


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


def _diagnose(data, results, specs):
    """Per coefficient: the coverage distances of the validation points in each feature
    set's space, and the worst validation point explained (``sysid.compare.diagnosis``)."""
    out = {}
    for coef, by_fs in results["features"].items():
        sets = {s["feature_set"]: FeatureSet.from_dict(s["features"]) for s in specs
                if s["kind"] == "features" and s["coefficient"] == coef}
        try:
            dist = coverage_distances(data, coef, list(sets.values()))
        except DiagnosisError as err:          # e.g. one training manoeuvre: no reference
            out[coef] = {"skipped": str(err)}
            continue
        errors = {fs: {tp: m["mse"] for tp, m in e["per_manoeuvre"].items()}
                  for fs, e in by_fs.items()}
        best = min(by_fs, key=lambda fs: by_fs[fs]["overall"]["mse"])
        worst = max(errors[best], key=errors[best].get)
        labels = {fs: label_inputs(data, coef, f) for fs, f in sets.items()}
        lines = explain_point(dist, errors, worst)
        for fs, lab in labels.items():
            if not lab:
                continue
            share = sum(v for k, v in dist[fs][worst]["shares"].items() if k in lab)
            lines.append(
                f"{fs}: {', '.join(f'{k} ({v:.2g})' for k, v in lab.items())} "
                f"{'is' if len(lab) == 1 else 'are'} nearly constant within every training "
                "manoeuvre (within/between-manoeuvre s.d. in brackets), so "
                f"{'it labels' if len(lab) == 1 else 'they label'} the manoeuvre's trim "
                f"condition rather than describing the motion; {share:.0%} of {worst}'s "
                "distance to the training data comes from "
                f"{'it' if len(lab) == 1 else 'them'}.")
        out[coef] = {"distances": dist, "best_feature_set": best, "worst_point": worst,
                     "labels": labels, "explanation": lines}
    return out


def load_beside(path):
    """The feature-set results of another run's report, to show beside this run's.

    ``path``: its folder or its ``summary.json``. Returns ``{"path", "config" (sensors,
    seeds, preset, campaign, command), "features": {coef: {set: {overall, overall_sd,
    vs_truth, vs_truth_sd}}}}``; raises :class:`CompareError` for a missing or foreign
    file.
    """
    path = Path(path)
    file = path / "summary.json" if path.is_dir() else path
    try:
        doc = json.loads(file.read_text())
        feats = doc["results"]["features"]
        conf = doc["config"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise CompareError(f"--beside {path}: not the summary.json of a python -m "
                           f"sysid.compare features run ({type(err).__name__}: {err}).") from None
    keep = ("overall", "overall_sd", "vs_truth", "vs_truth_sd")
    return {"path": str(path),
            "config": {k: conf.get(k) for k in ("preset", "sensors", "seeds", "campaign",
                                                "command")},
            "features": {c: {fs: {k: e[k] for k in keep if k in e} for fs, e in by.items()}
                         for c, by in feats.items()}}


def _epochs_from(path):
    """``{("features", coef) | ("envelope", case): epochs}`` another run chose."""
    path = Path(path)
    file = path / "summary.json" if path.is_dir() else path
    try:
        chosen = json.loads(file.read_text())["config"]["epochs_chosen"]
        out = {tuple(k.split(" ", 1)): int(v) for k, v in chosen.items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as err:
        raise CompareError(f"--epochs-from {path}: not the summary.json of a run that "
                           f"chose its epochs ({type(err).__name__}: {err}).") from None
    if not out or any(k[0] not in ("features", "envelope") or v < 1 for k, v in out.items()):
        raise CompareError(f"--epochs-from {path}: no epoch counts to use ({chosen!r}).")
    return out


def _seed_list(seeds, seed):
    seeds = [seed] if seeds is None else list(seeds)
    if not seeds or any(isinstance(x, bool) or not isinstance(x, (int, np.integer))
                        or x < 0 for x in seeds):
        raise CompareError(f"seeds must be non-negative integers, got {seeds!r}.")
    if len(set(seeds)) != len(seeds):
        raise CompareError(f"seeds must differ from each other, got {seeds!r}.")
    return [int(x) for x in seeds]


def _campaign_of(campaign, cfg_p):
    """``(Campaign, source file or None)``: the preset's campaign, or a TOML file's."""
    if campaign is None:
        return campaign_preset(cfg_p["campaign"]), None
    from ..flighttest.campaign import Campaign, load_campaign

    if isinstance(campaign, Campaign):
        return campaign, None
    path = Path(campaign)
    if not path.is_file():
        raise CompareError(f"--campaign: no campaign file {path} (give a TOML file as "
                           "written by sysid.flighttest.campaign.campaign_to_toml, e.g. "
                           "campaigns/thesis_near_stall.toml).")
    found = load_campaign(path)
    for need, what in (("train", "training"), ("validation", "validation")):
        if not any(p.role == need for p in found.points):
            raise CompareError(f"campaign file {path} has no {what} manoeuvres; give some "
                               f"[[points]] role = '{need}'.")
    return found, str(path)


def _selections(data, comparisons, choices, seed, show, coefficients=None):
    """Stepwise selection per coefficient on one seed's training manoeuvres."""
    if "sel" not in choices or "features" not in comparisons:
        return {}
    from ..identification.selection import stepwise_select

    say(f"stepwise feature selection (seed {seed}): grouped CV over the training "
        "manoeuvres", show)
    out = {}
    for coef in coefficients or COEFFICIENTS:
        cd = coefficient_data(data, coef)
        n_man = cd.train["test_point"].nunique()
        if n_man < _SEL_MIN_MANOEUVRES:
            say(f"  {coef}: {n_man} training manoeuvre(s), fewer than the "
                f"{_SEL_MIN_MANOEUVRES} a grouped CV needs: no selected set", show)
            continue
        out[coef] = stepwise_select(data, coef, n_folds=min(_SEL_FOLDS, n_man), seed=seed)
    return out


def run(comparison="all", preset="quick", out="reports/quick", seed=0, fidelity="hifi",
        sensors=None, jobs=1, epochs=None, quiet=False, command=None, checks=True,
        compat=False, engine="local", address=None, network=None, seeds=None,
        campaign=None, beside=None, epochs_from=None, coefficients=None,
        feature_sets=None):
    """Run the pipeline and write the report folder; returns the summary dict.

    Parameters
    ----------
    comparison : {'features', 'envelope', 'all'}
    preset : {'quick', 'thesis'}
        ``quick``: the reduced protocol (about a minute); ``thesis``: the thesis'
        (:data:`PRESETS`).
    out : str or path-like
        Report folder; its ``cache/`` keeps the campaigns, data, CV curves and models.
    seed : int
        Seeds the sensor noise and the training (when ``seeds`` is not given).
    fidelity : {'hifi', 'lofi'}
    sensors : str, optional
        Sensor preset (:data:`sysid.flighttest.sensors.SENSOR_PRESETS`); default: the
        preset's (``thesis``: ideal, as in the thesis; ``quick``: flight_test).
    jobs : int
        Parallel training processes (the local engine), or the CPUs of a Ray instance
        started here (``engine='ray'`` without ``address``).
    epochs : int, optional
        A fixed epoch count, overriding the preset's (and its cross-validated choice).
    quiet : bool
        No progress output.
    command : str, optional
        The command line recorded in the report.
    checks : bool
        With the features comparison: the classical baselines and the proof-of-match
        simulation (:mod:`sysid.compare.checks`), on the first seed.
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
    seeds : sequence of int, optional
        Run every seed (sensor noise and training) and report the mean and standard
        deviation over them (:func:`aggregate_seeds`); the checks, figures and the
        epoch-count and feature choices of the CV use the first seed's data.
    campaign : str or path-like, optional
        A campaign TOML file (:func:`sysid.flighttest.campaign.load_campaign`) flown
        instead of the preset's.
    beside : str or path-like, optional
        The report folder (or ``summary.json``) of a variant of this run, e.g. the same
        preset with flight-test sensors: its feature-set results are tabulated beside
        this run's (:func:`load_beside`).
    feature_sets : sequence of str, optional
        Which feature sets to train per coefficient, of :data:`FEATURE_CHOICES`
        (default: the preset's, all four).
    coefficients : sequence of str, optional
        Only these coefficients' feature-set models (default: all six); the checks fly
        all six, so they need ``checks=False``.
    epochs_from : str or path-like, optional
        Train each model for the epoch count another run chose (its report folder or
        ``summary.json``, ``config.epochs_chosen``) instead of choosing anew: a variant
        that changes only the sensors then trains exactly as the run it varies.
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
    seeds = _seed_list(seeds, seed)
    if coefficients is not None:
        coefficients = list(dict.fromkeys(coefficients))
        bad = [c for c in coefficients if c not in COEFFICIENTS]
        if bad or not coefficients:
            raise CompareError(f"unknown coefficients {bad or coefficients!r}; valid: "
                               f"{', '.join(COEFFICIENTS)}.")
        if checks and comparison != "envelope" and len(coefficients) < len(COEFFICIENTS):
            raise CompareError("the checks fly the models of all six coefficients; give "
                               "--no-checks with --coefficients.")
    cfg_p = PRESETS[preset]
    sensors = sensors or cfg_p["sensors"]
    if sensors not in SENSOR_PRESETS:
        raise CompareError(f"unknown sensor preset {sensors!r}; valid: "
                           f"{', '.join(sorted(SENSOR_PRESETS))}.")
    camp, camp_source = _campaign_of(campaign, cfg_p)
    variant = load_beside(beside) if beside is not None else None
    runner = make_engine(engine, jobs, address)
    show = not quiet
    out = Path(out)
    cache = out / "cache"
    cache.mkdir(parents=True, exist_ok=True)
    borrowed = _epochs_from(epochs_from) if epochs_from is not None else None
    if borrowed is not None and epochs is not None:
        raise CompareError("give --epochs or --epochs-from, not both.")
    use_cv = cfg_p["epochs"] == "cv" and epochs is None and borrowed is None
    base_cfg = {"epochs": int(epochs or (cfg_p["cv"]["max_epochs"] if cfg_p["epochs"] == "cv"
                                         else cfg_p["epochs"])),
                "patience": cfg_p["patience"], "batch_size": cfg_p["batch_size"],
                "validation_fraction": cfg_p["validation_fraction"]}
    net_source = None
    if network is not None:
        net, net_source = load_network(network)
        base_cfg.update(net)
    choices = tuple(feature_sets or cfg_p["feature_sets"])
    bad = [c for c in choices if c not in FEATURE_CHOICES]
    if bad or len(set(choices)) != len(choices):
        raise CompareError(f"feature sets must be distinct names of "
                           f"{', '.join(FEATURE_CHOICES)}; got {list(choices)}.")
    comparisons = ("features", "envelope") if comparison == "all" else (comparison,)
    timings = {}
    mds = {}
    for sd in seeds:
        t = {}
        mds[sd] = modelling_data(camp, cache, sd, fidelity, sensors, compat, show, t)
        for k, v in t.items():
            timings[k] = timings.get(k, 0.0) + v
    first = seeds[0]
    md0 = mds[first]

    t0 = time.perf_counter()
    selections = {sd: _selections(mds[sd]["data"], comparisons, choices, sd, show,
                                  coefficients) for sd in seeds}
    timings["selection"] = time.perf_counter() - t0
    epochs_of, cv_records = dict(borrowed or {}), {}
    if use_cv:
        t0 = time.perf_counter()
        epochs_of, cv_records = _cv_epochs(camp, comparisons, md0["data"], md0["data_key"],
                                           dict(base_cfg, seed=first), cfg_p["cv"],
                                           cache / "cv", show, coefficients)
        timings["epoch choice (CV)"] = time.perf_counter() - t0

    if "envelope" in comparisons and (use_cv or borrowed is not None):
        epochs_of.update(_envelope_epochs(camp, md0["data"], epochs_of,
                                          base_cfg["batch_size"]))
    for label, rec in cv_records.items():
        rec["epochs_used"] = epochs_of.get(tuple(label.split(" ", 1)), rec["epochs"])

    t0 = time.perf_counter()
    specs_of = {}
    for sd in seeds:
        specs_of[sd] = _model_specs(camp, comparisons, mds[sd]["data_key"],
                                    dict(base_cfg, seed=sd), choices,
                                    {c: r.feature_set for c, r in selections[sd].items()},
                                    epochs_of, coefficients)
        for sp in specs_of[sd]:
            sp["seed"] = sd
    specs = [sp for sd in seeds for sp in specs_of[sd]]
    unique = []
    for s in specs:                       # the first spec of each key, in order
        if all(u["key"] != s["key"] for u in unique):
            unique.append(s)
    shared = len(specs) - len(unique)
    if len(seeds) == 1:
        data_path = md0["data_path"]
    else:
        # All seeds' data in one file (``seed`` column), so that stacks span seeds.
        data_path = cache / f"data_seeds_{_config_hash([mds[x]['data_key'] for x in seeds], 12)}.parquet"
        if not data_path.exists():
            tmp = data_path.with_suffix(".tmp")
            pd.concat([mds[x]["data"].assign(seed=x) for x in seeds],
                      ignore_index=True).to_parquet(tmp, index=False)
            tmp.replace(data_path)
    where = (f"{jobs} job(s)" if engine == "local" else
             f"Ray at {address}" if address else f"Ray, {jobs} CPU(s)")
    say(f"training {len(unique)} models ({len(seeds)} seed(s), {where})"
        + (f", {shared} shared by two comparisons" if shared else "")
        + f"; cache {cache / 'models'}", show)
    try:
        models, cached = _train_all(unique, data_path, cache / "models", base_cfg, runner,
                                    show)
    finally:
        runner.close()
    timings["training"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    say("evaluating on the validation manoeuvres and plotting", show)
    per_seed, predictions = [], {}
    for sd in seeds:
        res_s, pred_s = _evaluate(specs_of[sd], models, mds[sd]["data"])
        per_seed.append(res_s)
        predictions.update(pred_s)
    results = aggregate_seeds(per_seed, seeds)
    if selections[first]:
        results["selection"] = {c: {"per_seed": {str(sd): selections[sd][c].to_dict()
                                                 for sd in seeds}}
                                for c in selections[first]}
    if cv_records:
        results["epoch_choice"] = cv_records
    if md0["compat"] is not None:
        results["compat"] = md0["compat"]
    if variant is not None:
        results["beside"] = variant
    figdir = out / "figures"
    figdir.mkdir(exist_ok=True)
    counts = camp.counts()
    seed_opt = (f"--seeds {' '.join(map(str, seeds))}" if len(seeds) > 1 else f"--seed {first}")
    cfg = {"comparison": comparison, "preset": preset, "protocol": cfg_p["protocol"]
           if camp_source is None else "campaign file",
           "fidelity": fidelity, "sensors": sensors, "seed": first, "seeds": seeds,
           "jobs": jobs, "engine": engine,
           "training": base_cfg, "epoch_choice": (f"{cfg_p['cv']['folds']}-fold grouped CV"
                                                  if use_cv else f"from {epochs_from}"
                                                  if borrowed is not None else "fixed"),
           "cv": cfg_p["cv"] if use_cv else None,
           "epochs_chosen": {" ".join(k): v for k, v in epochs_of.items()},
           "feature_sets": list(choices),
           "coefficients": list(coefficients or COEFFICIENTS),
           "network": network_label(base_cfg), "network_file": net_source,
           "campaign": camp.name, "campaign_file": camp_source,
           "campaign_counts": "; ".join(f"{m.replace('_', ' ')} {c['train']} training + "
                                        f"{c['validation']} validation"
                                        for m, c in counts.items()),
           "envelope_feature_set": _ENVELOPE_FS.name, "differentiator": DEFAULT_METHOD,
           "command": command or f"python -m sysid.compare {comparison} --preset {preset} "
                                 f"--out {out} {seed_opt} --fidelity {fidelity} "
                                 f"--sensors {sensors}" + (" --compat" if compat else "")
                                 + (f" --campaign {camp_source}" if camp_source else ""),
           "compat": bool(compat)}
    specs0 = specs_of[first]
    figures = {"features": plot_features(specs0, predictions, figdir),
               "envelope": plot_envelope(specs0, results, predictions, figdir,
                                         with_thesis=cfg["protocol"] == "thesis"),
               "coverage": plot_coverage(md0["data"], figdir)}
    if cv_records:
        figures["epoch_choice"] = plot_cv_curves(cv_records, figdir)
    results["diagnosis"] = _diagnose(md0["data"], results, specs0)
    timings["evaluation"] = time.perf_counter() - t0
    cfg["checks"] = bool(checks and "features" in comparisons)
    if cfg["checks"]:
        from .checks import SIMULATION_FEATURE_SETS, run_checks

        t0 = time.perf_counter()
        net_keys = {s["coefficient"]: s["key"] for s in specs0 if s["kind"] == "features"
                    and s["feature_set"] == SIMULATION_FEATURE_SETS[
                        COEFFICIENTS[s["coefficient"]][2]].name}
        found, traces = run_checks(
            md0["data"], md0["logs"], {c: models[k] for c, k in net_keys.items()},
            cache / "checks", {"data": md0["data_key"], "networks": net_keys}, show,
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
    ap.add_argument("--seeds", type=int, nargs="+", default=None, metavar="SEED",
                    help="several seeds (e.g. --seeds 0 1 2): the tables show the mean and "
                         "standard deviation over them; overrides --seed")
    ap.add_argument("--campaign", default=None, metavar="FILE.toml",
                    help="fly this campaign file instead of the preset's campaign (the "
                         "layout of sysid.flighttest.campaign.campaign_to_toml; "
                         "campaigns/ has examples)")
    ap.add_argument("--fidelity", default="hifi", choices=("hifi", "lofi"),
                    help="aerodynamic model flown: hifi (NASA TP-1538 tables) or lofi "
                         "(Stevens & Lewis tables) (default: hifi)")
    ap.add_argument("--sensors", default=None, choices=sorted(SENSOR_PRESETS),
                    help="sensor preset (default: the preset's: ideal for thesis, as the "
                         "thesis models no sensors; flight_test for quick)")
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
    ap.add_argument("--beside", default=None, metavar="DIR",
                    help="a variant's report folder (e.g. the thesis preset with "
                         "--sensors flight_test) whose feature-set results this report "
                         "tabulates beside its own")
    ap.add_argument("--epochs-from", default=None, metavar="DIR",
                    help="train for the epoch counts another run's grouped CV chose (its "
                         "report folder), e.g. a sensor variant of the thesis preset")
    ap.add_argument("--feature-sets", nargs="+", default=None, choices=FEATURE_CHOICES,
                    help="feature sets per coefficient (default: all four: the thesis' "
                         "fs1 and fs2, phys, and the stepwise-selected sel)")
    ap.add_argument("--coefficients", nargs="+", default=None, metavar="COEF",
                    help="only these coefficients' feature-set models (e.g. CD CL Cm; "
                         "needs --no-checks)")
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
            if args.seeds is not None or args.campaign is not None:
                raise CompareError("--seeds and --campaign belong to the features/envelope/"
                                   "all comparisons; weight-balance takes --seed and its "
                                   "preset's campaign.")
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
            network=args.network, seeds=args.seeds, campaign=args.campaign,
            beside=args.beside, epochs_from=args.epochs_from,
            coefficients=args.coefficients, feature_sets=args.feature_sets)
    except (F16Error, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0
