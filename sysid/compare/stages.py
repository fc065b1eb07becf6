"""The stages of a comparison run, each with a typed result.

campaign (:func:`campaign_of`) -> modelling data (:func:`modelling_data`) -> selection
(:func:`select_features`) -> epochs (:func:`choose_epochs`) -> training
(:func:`train_models`) -> evaluation (:func:`sysid.compare.scores.evaluate`) -> checks
(:func:`check_models`) -> report (:func:`sysid.compare.report.write_report`).
:func:`sysid.compare.pipeline.run` calls them in that order. Every stage is cached under
the run's ``cache/`` folder, so a re-run does only what is missing.
"""

import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ..coefficients.preprocess import preprocess_logs
from ..differentiate import DEFAULT_METHOD
from ..errors import CompareError
from ..flighttest.campaign import campaign_to_toml
from ..flighttest.campaign import preset as campaign_preset
from ..flighttest.flight import fly_campaign
from ..flighttest.sensors import sensor_settings
from ..identification.datasets import COEFFICIENTS, coefficient_data
from ..identification.features import absent_surfaces
from ..io import write_json, write_parquet
from ..progress import say
from ..provenance import code_fingerprint, computed_by
from .epochs import EpochChoice, cv_epochs, envelope_epochs
from .specs import absent_of, config_hash, effects_of, model_specs, unique_specs

__all__ = ["ModellingData", "Trained", "campaign_of", "modelling_data", "select_features",
           "choose_epochs", "run_specs", "flown_by_the_f16", "declared_effects", "training_data_path",
           "train_models", "check_models", "load_beside", "SEL_FOLDS", "SEL_MIN_MANOEUVRES"]

#: Folds of the stepwise selection's CV (fewer when a coefficient has fewer training
#: manoeuvres), and the fewest manoeuvres it runs on.
SEL_FOLDS, SEL_MIN_MANOEUVRES = 5, 3


@dataclass(frozen=True)
class ModellingData:
    """One seed's flown and preprocessed campaign.

    Attributes
    ----------
    logs : list of FlightLog
        The flight logs (corrected when the compatibility check ran).
    data : pandas.DataFrame
        The modelling data set (states, controls, coefficients, truth; one row a sample).
    data_key : dict
        What the data depend on; part of every model's cache key.
    data_path : pathlib.Path
        The cached Parquet file of ``data``.
    compat : dict or None
        The compatibility check's results (``--compat``).
    """

    logs: list
    data: pd.DataFrame
    data_key: dict
    data_path: Path
    compat: dict | None = None


@dataclass(frozen=True)
class Trained:
    """The training stage's result: ``models`` (cache key -> fitted regressor), how many
    came ``from_cache``, the unique specs trained (``specs``) and, for the cached ones,
    the runs that trained them (``computed_by``, :func:`sysid.provenance.computed_by`)."""

    models: dict
    from_cache: int
    specs: list
    computed_by: list = field(default_factory=list)


def campaign_of(config):
    """``(Campaign, source file or None)``: the preset's campaign, or the run's file."""
    campaign = config.campaign
    if campaign is None:
        return campaign_preset(config.preset_settings["campaign"]), None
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


def modelling_data(campaign, cache, seed=0, fidelity="hifi", sensors="flight_test",
                   compat=False, show=True, timer=None):
    """Fly ``campaign`` and preprocess it, cached in the folder ``cache``.

    Returns a :class:`ModellingData`. ``timer``, a :class:`~sysid.progress.StageTimer`,
    receives the stages' wall times (``campaign``, ``compat``, ``preprocessing``).
    """
    from ..progress import StageTimer

    timer = StageTimer() if timer is None else timer
    cache = Path(cache)
    cache.mkdir(parents=True, exist_ok=True)
    with timer.stage("campaign", f"campaign {campaign.name}: {len(campaign.points)} "
                                 f"manoeuvres ({fidelity}, {sensors})", show):
        # The folder name carries the sensor model's definition and the code that flies:
        # a changed preset or plant flies anew.
        sensor_tag = config_hash({"sensors": sensor_settings(sensors),
                                  "code": code_fingerprint("data")}, 8)
        logs = fly_campaign(campaign,
                            cache / f"campaign_{fidelity}_{sensors}_{seed}_{sensor_tag}",
                            fidelity=fidelity, sensors=sensors, seed=seed, progress=show)
    compat_found = None
    if compat:
        from ..reconstruction import COMPAT_VERSION, correct_logs
        from .reconstruction import compat_results

        with timer.stage("compat", "data compatibility: estimating the sensor errors of "
                                   "each flight", show):
            corrected, compat_res = correct_logs(logs)
            compat_found = compat_results(logs, compat_res, preprocess_logs(logs),
                                          preprocess_logs(corrected))
            logs = corrected
    with timer.stage("preprocessing", "preprocessing into total coefficients", show):
        data = preprocess_logs(logs)
        # The sensor model's definition is part of the key: a changed preset must not
        # reuse data or models of the old one.
        data_key = {"campaign": hashlib.sha256(campaign_to_toml(campaign).encode()).hexdigest(),
                    "fidelity": fidelity, "sensors": sensors, "seed": int(seed),
                    "sensor_model": sensor_settings(sensors),
                    "differentiator": DEFAULT_METHOD}
        if compat:
            data_key["compat"] = COMPAT_VERSION
        # Only an aircraft without a surface carries the entry: the F-16's keys stay.
        absent = absent_surfaces(data)
        if absent:
            data_key["absent"] = list(absent)
        effects = declared_effects(logs)
        if effects:
            data_key["effects"] = list(effects)
        file_key = config_hash(dict(data_key, code=code_fingerprint("data")), 12)
        data_path = cache / f"data_{file_key}.parquet"
        if not data_path.exists():
            write_parquet(data_path, data)
    return ModellingData(logs, data, data_key, data_path, compat_found)


def select_features(config, data, seed):
    """Stepwise selection per coefficient on one seed's training manoeuvres:
    ``{coefficient: SelectionResult}`` (empty without ``sel`` or the features run)."""
    if "sel" not in config.feature_sets or "features" not in config.comparisons:
        return {}
    from ..identification.selection import stepwise_select

    say(f"stepwise feature selection (seed {seed}): grouped CV over the training "
        "manoeuvres", config.show)
    out = {}
    for coef in config.coefficients or COEFFICIENTS:
        cd = coefficient_data(data, coef, training_data=config.training_data)
        n_man = cd.train["test_point"].nunique()
        if n_man < SEL_MIN_MANOEUVRES:
            say(f"  {coef}: {n_man} training manoeuvre(s), fewer than the "
                f"{SEL_MIN_MANOEUVRES} a grouped CV needs: no selected set", config.show)
            continue
        out[coef] = stepwise_select(data, coef, n_folds=min(SEL_FOLDS, n_man), seed=seed,
                                    training_data=config.training_data)
    return out


def choose_epochs(config, campaign, md, cache, timer, borrowed=None, run=None,
                  selected=None):
    """The epoch count of each model (:class:`~sysid.compare.epochs.EpochChoice`): by
    grouped CV on the first seed's data (thesis preset), ``borrowed`` from another run
    (:func:`~sysid.compare.epochs.epochs_from` of ``config.epochs_from``), or none (every
    model trains the preset's fixed count). With ``config.headline`` the same CV draws
    the headline candidates' curves (``selected``: the first seed's selected sets)."""
    from .headline import candidate_jobs

    chosen = EpochChoice(borrowed or {})
    if config.cross_validates:
        cands = (candidate_jobs(config.coefficients or COEFFICIENTS,
                                config.headline_choices, selected or {},
                                absent=absent_of(md.data_key),
                                effects=effects_of(md.data_key))
                 if config.headline else ())
        with timer.stage("epoch choice (CV)"):
            chosen = cv_epochs(campaign, config.comparisons, md.data, md.data_key,
                               dict(config.training, seed=config.seeds[0]),
                               config.preset_settings["cv"], Path(cache) / "cv",
                               config.show, config.coefficients, run,
                               feature_sets=config.feature_sets,
                               training_data=config.training_data, candidates=cands)
    if "envelope" in config.comparisons and (config.cross_validates or borrowed is not None):
        chosen.update(envelope_epochs(campaign, md.data, chosen,
                                      config.training["batch_size"]))
    for label, rec in chosen.records.items():
        rec["epochs_used"] = chosen.get(tuple(label.split(" ", 1)), rec["epochs"])
    return chosen


def run_specs(config, campaign, mds, selections, chosen, headlines=None):
    """``{seed: [ModelSpec]}``: every seed's models, labelled with their seed (and the
    headline models of ``headlines``, :func:`sysid.compare.headline.choose`'s result)."""
    from .headline import headline_specs, member_specs

    out = {}
    for sd in config.seeds:
        selected = {c: r.feature_set for c, r in selections[sd].items()}
        specs = model_specs(campaign, config.comparisons, mds[sd].data_key,
                            dict(config.training, seed=sd), config.feature_sets,
                            selected, chosen, config.coefficients, seed=sd,
                            training_data=config.training_data)
        if headlines:
            heads = headline_specs(headlines, mds[sd].data_key,
                                   dict(config.training, seed=sd), selected, seed=sd)
            specs += heads
            if config.ensemble:
                specs += member_specs(heads, config.ensemble)
        out[sd] = specs
    return out


def training_data_path(mds, seeds, cache):
    """The Parquet file the training reads: the seed's data, or all seeds' data in one
    file (``seed`` column), so that stacks span seeds."""
    if len(seeds) == 1:
        return mds[seeds[0]].data_path
    file_key = config_hash({"data": [mds[x].data_key for x in seeds],
                            "code": code_fingerprint("data")}, 12)
    path = Path(cache) / f"data_seeds_{file_key}.parquet"
    if not path.exists():
        write_parquet(path, pd.concat([mds[x].data.assign(seed=x) for x in seeds],
                                      ignore_index=True))
    return path


def _load(spec, cache_dir):
    from ..identification.families import load
    from ..identification.regressor import ModelError

    folder = Path(cache_dir) / spec.key
    try:
        return load(spec.train, folder)
    except ModelError as err:
        raise CompareError(f"corrupt cache entry {folder}: {err}") from None


def _stack_label(k, n, stack):
    """``'  [3/7] stack of 4: features CD (long_fs1, long_fs2 s0, ...), envelope Cm ...'``:
    one short line, each coefficient named once."""
    if len(stack) == 1:
        return f"  [{k}/{n}] {stack[0].label}"
    groups = {}
    for s in stack:
        seed = f" s{s.seed}" if s.seed is not None else ""
        groups.setdefault(f"{s.kind} {s.coefficient}", []).append(s.name + seed)
    text = "; ".join(f"{g} ({', '.join(names)})" for g, names in groups.items())
    if len(text) > 100:
        text = "; ".join(f"{g} ({len(names)})" for g, names in groups.items())
    return f"  [{k}/{n}] stack of {len(stack)}: {text}"


def train_models(specs, data_path, cache_dir, train_cfg, engine, show=True, run=None):
    """Train what the cache lacks, in stacks (:func:`~sysid.identification.stacked.
    stack_groups`) on ``engine``; returns :class:`Trained` for the unique ``specs``.

    ``run``: the run's :func:`~sysid.provenance.run_stamp`. Each model trained now gets
    ``provenance.json`` in its folder (the stamp, with this run's training wall time
    ``training_s``); a cached model's stamp names the run that trained it."""
    from ..identification.stacked import stack_groups
    from .engine import estimators_for

    specs = unique_specs(specs)
    cache_dir = Path(cache_dir)
    todo = []
    for s in specs:
        if (cache_dir / s.key / "model.json").exists():
            _load(s, cache_dir)              # a corrupt entry stops the run here
        else:
            todo.append(s)
    cached = len(specs) - len(todo)
    if cached:
        say(f"  {cached} model(s) from the cache", show)
    stacks = []
    if todo:
        ests, frames = estimators_for(todo, pd.read_parquet(data_path), train_cfg)
        stacks = [[todo[i] for i in g] for g in stack_groups(ests, frames)]
    n = len(stacks)
    t0 = time.perf_counter()
    engine.train(stacks, data_path, cache_dir, train_cfg,
                 lambda k, stack: _stack_label(k, n, stack), show)
    took = time.perf_counter() - t0
    if todo and run is not None:
        for s in todo:
            write_json(cache_dir / s.key / "provenance.json",
                       dict(run, training_s=round(took, 1), models_trained=len(todo)),
                       indent=1)
    fresh = {s.key for s in todo}
    stamps = [_stamp(cache_dir / s.key) for s in specs if s.key not in fresh]
    return Trained({s.key: _load(s, cache_dir) for s in specs}, cached, specs,
                   computed_by(stamps))


def _stamp(folder):
    """The ``provenance.json`` of a cache entry, or None (cached before it existed)."""
    try:
        return json.loads((Path(folder) / "provenance.json").read_text())
    except (OSError, ValueError):
        return None


def declared_effects(logs):
    """The aerodynamic effects the logs declare (``meta['aero_effects']``, written from
    a campaign's ``aero_effects``; none for the F-16's), sorted.

    Raises
    ------
    CompareError
        The logs do not all declare the same effects (one aircraft per run).
    """
    found = {tuple(sorted(log.meta.get("aero_effects") or ())) for log in logs}
    if len(found) > 1:
        raise CompareError(f"the logs declare different aerodynamic effects {sorted(found)}; "
                           "a run identifies one aircraft.")
    return found.pop() if found else ()


def flown_by_the_f16(logs):
    """True when every log was flown by the built-in F-16 (``meta['plant']`` absent or
    ``'f16'``). The diagnosis flies each network with the simulator's tables for the
    other coefficients, which only that plant's logs have: another aircraft's run has no
    diagnosis."""
    return all(log.meta.get("plant", "f16") == "f16" for log in logs)


def check_models(config, mds, specs_of, models, cache):
    """The baselines and the proof of match (:mod:`~sysid.compare.checks`):
    ``(results, traces)``.

    Without headline models: the first seed's feature-set-2 networks, on its data. With
    them (``config.headline``): each seed's headline models on its own data, the tables,
    figures, decoupled flights and diagnosis of the first seed, and over the seeds
    ``checks_over_seeds`` (baselines and verdicts with their spread) and
    ``proof_of_match``. ``results['checks_models']`` says which. The baselines of a
    coefficient train on its network's training data: with headline models, each
    headline's chosen ``training_data``, else ``config.training_data``."""
    from .checks import SIMULATION_FEATURE_SETS, over_seeds, proof_of_match, run_checks

    def nets_of(specs):
        if config.headline:
            return {s.coefficient: s.key for s in specs if s.kind == "headline"}
        return {s.coefficient: s.key for s in specs if s.kind == "features"
                and s.feature_set == SIMULATION_FEATURE_SETS[
                    COEFFICIENTS[s.coefficient][2]].name}

    def baseline_rows(specs):
        # Each baseline trains on its network's rows: a headline model's are its own choice.
        if config.headline:
            return {s.coefficient: s.training_data for s in specs if s.kind == "headline"}
        return config.training_data

    p = config.preset_settings
    seeds = config.seeds if config.headline else config.seeds[:1]
    per_seed = {}
    for i, sd in enumerate(seeds):
        md, net_keys = mds[sd], nets_of(specs_of[sd])
        td = baseline_rows(specs_of[sd])
        key_doc = {"data": md.data_key, "networks": net_keys,
                   "code": code_fingerprint("checks")}
        if td != "per_type":
            key_doc["training_data"] = td
        per_seed[sd] = run_checks(
            md.data, md.logs, {c: models[k] for c, k in net_keys.items()},
            Path(cache) / "checks", key_doc, config.show,
            diagnose=p.get("diagnose", False) and i == 0 and flown_by_the_f16(md.logs),
            decoupled=p.get("decoupled", True) and i == 0,
            training_data=td, effects=effects_of(md.data_key))
    results, traces = per_seed[seeds[0]]
    results = dict(results, checks_models="headline" if config.headline else "fs2")
    if config.ensemble:
        from .checks import fly_members

        first = seeds[0]
        members = {}
        for s in specs_of[first]:
            if s.kind == "member":
                members.setdefault(s.coefficient, []).append(models[s.key])
        say(f"simulation: flying the {config.ensemble} ensemble members of the first "
            "seed's headline models, free", config.show)
        val_logs = [log for log in mds[first].logs if log.meta.get("role") == "validation"]
        results["simulation_members"], more = fly_members(members, val_logs, config.show)
        traces = pd.concat([traces, *more], ignore_index=True)
    if config.headline:
        found = {sd: r for sd, (r, _) in per_seed.items()}
        results["checks_over_seeds"] = over_seeds(found)
        results["proof_of_match"] = proof_of_match(found)
    return results, traces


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
