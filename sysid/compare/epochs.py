"""How long each model trains: grouped cross-validation over the training manoeuvres
(cached), the envelope cases' gradient-step rule, and epoch counts borrowed from
another run."""

import json
import time
from pathlib import Path

from ..errors import CompareError
from ..identification.datasets import COEFFICIENTS, coefficient_data
from ..io import write_json
from ..progress import Progress, say
from ..provenance import code_fingerprint, computed_by
from .specs import (
    CV_FEATURE_SET,
    ENVELOPE_FEATURE_SET,
    STRUCTURED_CHOICES,
    absent_of,
    choice_of_curve,
    curve_label,
    effects_of,
    config_hash,
    envelope_cases,
    feature_sets_of,
    training_of,
)

__all__ = ["CANDIDATES_SCORED_ON", "EpochChoice", "cv_jobs", "cv_config_key", "cv_cache_key",
           "cv_epochs", "envelope_epochs", "epochs_from"]

#: The training data whose held-out manoeuvres score every headline candidate's curve:
#: every training manoeuvre, since the headline model flies all of them. A per-type
#: candidate scored on its own types only would be compared with a global one on other
#: rows, and its CV could not see that it fails on the types it never trained on.
CANDIDATES_SCORED_ON = "global"


class EpochChoice(dict):
    """``{("features", coef) | ("envelope", case): epochs}`` with ``records``: the CV
    record of each curve, by label (``'features CD'``); ``candidates``: the records of
    the headline candidates' curves (``'candidate CD phys per_type'``,
    :mod:`sysid.compare.headline`), kept apart; ``from_cache``: how many curves came
    from the cache, and ``computed_by`` the runs that drew them
    (:func:`sysid.provenance.computed_by`)."""

    def __init__(self, chosen=(), records=None, from_cache=0, computed_by=(),
                 candidates=None):
        super().__init__(chosen)
        self.records = dict(records or {})
        self.candidates = dict(candidates or {})
        self.from_cache = int(from_cache)
        self.computed_by = list(computed_by)


def cv_jobs(campaign, comparisons, coefficients=None, feature_sets=(), absent=(),
            effects=()):
    """The curves a run's grouped CV draws: ``[(label, coefficient, FeatureSet,
    train_points)]``.

    One curve per coefficient (its ``phys`` set, the one set every run has that is not
    chosen itself), one per coefficient for each structured choice among
    ``feature_sets`` (label ``(curve_label(choice), coef)``, ``("structured", coef)``
    for ``struct``: their own epoch count), and one per envelope case of fewer than every training manoeuvre.
    ``absent``: the surfaces the aircraft lacks (:func:`~sysid.compare.specs.absent_of`);
    the sets drop the features that read them. ``effects``: its declared aerodynamic
    effects (:func:`~sysid.compare.specs.effects_of`), whose terms the sets gain.
    """
    jobs = []
    if "features" in comparisons:
        for coef in coefficients or COEFFICIENTS:
            fs = dict(feature_sets_of(coef, (CV_FEATURE_SET,), {}, absent,
                                      effects))[CV_FEATURE_SET]
            jobs.append((("features", coef), coef, fs, None))
        for choice in (c for c in feature_sets if c in STRUCTURED_CHOICES):
            for coef in coefficients or COEFFICIENTS:
                fs = dict(feature_sets_of(coef, (choice,), {}, absent, effects))[choice]
                jobs.append(((curve_label(choice), coef), coef, fs, None))
    if "envelope" in comparisons:
        for case, points in envelope_cases(campaign).items():
            if points is not None:
                jobs.append((("envelope", case), "Cm",
                             ENVELOPE_FEATURE_SET.for_aircraft("longitudinal", absent, effects),
                             points))
            elif ("features", "Cm") not in [j[0] for j in jobs]:
                # the every-manoeuvre case is the features run's Cm model: same count
                fs = dict(feature_sets_of("Cm", (CV_FEATURE_SET,), {}, absent,
                                          effects))[CV_FEATURE_SET]
                jobs.insert(0, (("features", "Cm"), "Cm", fs, None))
    return jobs


def cv_config_key(data_key, coefficient, features, train_points, train_cfg, cv_cfg,
                  training_data="per_type", scored_on=None):
    """The settings key (16 hex digits) of one CV curve: what it is told, without the
    code. ``scored_on``: the training data whose held-out manoeuvres score the curve
    when they are not its own (``'global'`` for a per-type headline candidate)."""
    doc = {"data": data_key, "coefficient": coefficient, "features": features.to_dict(),
           "train_points": None if train_points is None else list(train_points),
           "training": train_cfg, "cv": cv_cfg}
    if training_data != "per_type":              # the thesis' keys stay what they were
        doc["training_data"] = training_data
    if scored_on is not None and scored_on != training_data:
        doc["scored_on"] = scored_on
    return config_hash(doc, 16)


def cv_cache_key(data_key, coefficient, features, train_points, train_cfg, cv_cfg,
                 code=None, training_data="per_type", scored_on=None):
    """The cache key (16 hex digits) of one CV curve: :func:`cv_config_key` and the code
    fingerprint (``code``, default :func:`~sysid.provenance.code_fingerprint` of scope
    ``model``), so that changed code computes the curve anew."""
    return config_hash({"config": cv_config_key(data_key, coefficient, features,
                                                train_points, train_cfg, cv_cfg,
                                                training_data, scored_on),
                        "code": code or code_fingerprint("model")}, 16)


def cv_epochs(campaign, comparisons, data, data_key, train_cfg, cv_cfg, cache_dir,
              show=True, coefficients=None, run=None, feature_sets=(),
              training_data="per_type", candidates=()):
    """Epoch counts by grouped CV over training manoeuvres, cached in ``cache_dir``.

    A coefficient's models train its best epoch; an envelope case's curve is reported,
    not used (:func:`envelope_epochs`). Returns an :class:`EpochChoice`. ``run``: the
    run's :func:`~sysid.provenance.run_stamp`, kept beside each curve drawn now
    (``<key>.provenance.json``, with the CV's wall time ``training_s``).
    ``feature_sets``: the run's choices (a structured choice adds its curves);
    ``training_data``: what the feature-set models train on (the envelope cases' curves
    keep their manoeuvres). ``candidates``: further curves, ``(label, coefficient,
    FeatureSet, choice, training_data)`` (:func:`sysid.compare.headline.candidate_jobs`);
    their records are in ``records`` under their label, their epochs in the choice.
    Every candidate is scored on the held-out manoeuvres of every type
    (:data:`CANDIDATES_SCORED_ON`), whatever it trains on: the candidates of a
    coefficient are compared on the same rows, those of the flight the headline model
    will fly. A curve two jobs share (the same cache key) is drawn once.
    """
    from ..identification.crossval import cv_epochs as curves
    from ..identification.families import make

    base = dict(train_cfg, epochs=int(cv_cfg["max_epochs"]))
    # Every job as (label, coefficient, features, train points, choice, training data).
    # Every job as (label, coefficient, features, train points, choice, training data,
    # the training data whose held-out rows score it, or None: its own).
    jobs = [(label, coef, fs, points,
             choice_of_curve(label[0]),
             "per_type" if label[0] == "envelope" else training_data, None)
            for label, coef, fs, points in cv_jobs(campaign, comparisons, coefficients,
                                                   feature_sets, absent_of(data_key),
                                                   effects_of(data_key))]
    jobs += [(label, coef, fs, None, choice, td,
              None if td == CANDIDATES_SCORED_ON else CANDIDATES_SCORED_ON)
             for label, coef, fs, choice, td in candidates]
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    found, todo, stamps, path_of = {}, {}, [], {}
    for job in jobs:
        label, coef, fs, points, choice, td, scored = job
        key = cv_cache_key(data_key, coef, fs, points, training_of(choice, base), cv_cfg,
                           training_data=td, scored_on=scored)
        path = path_of[label] = cache_dir / f"{key}.json"
        if path in todo or path in found:
            continue
        if path.exists():
            found[path] = json.loads(path.read_text())
            try:
                stamps.append(json.loads(path.with_suffix(".provenance.json").read_text()))
            except (OSError, ValueError):
                stamps.append(None)           # drawn before provenance was recorded
        else:
            todo[path] = job
    t0 = time.perf_counter()
    if todo:
        say(f"grouped CV over the training manoeuvres ({cv_cfg['folds']} folds): "
            f"{len(todo)} curve(s) of up to {cv_cfg['max_epochs']} epochs (patience "
            f"{cv_cfg['patience']})", show)
        ests, frames, scores = [], [], []
        for label, coef, fs, points, choice, td, scored in todo.values():
            cd = coefficient_data(data, coef, points, td)
            ests.append(make(fs, cd.target, training_of(choice, base)))
            frames.append(cd.train)
            scores.append(None if scored is None else
                          coefficient_data(data, coef, points, scored).train)
        with Progress(int(cv_cfg["max_epochs"]), "  grouped CV", unit="epoch",
                      enabled=show) as bar:
            recs = curves(ests, frames, int(cv_cfg["folds"]), int(train_cfg["seed"]),
                          int(cv_cfg["patience"]), progress=bar, score_data=scores)
        for (path, (label, coef, fs, points, choice, td, scored)), rec in zip(todo.items(),
                                                                             recs):
            rec = dict(rec, coefficient=coef, feature_set=fs.name,
                       train_points=None if points is None else list(points),
                       training_data=td, scored_on=scored or td)
            write_json(path, rec, default=float)
            if run is not None:
                write_json(path.with_suffix(".provenance.json"),
                           dict(run, training_s=round(time.perf_counter() - t0, 1)))
            found[path] = rec
    records = {job[0]: found[path_of[job[0]]] for job in jobs}
    own = {label: rec for label, rec in records.items() if label[0] != "candidate"}
    return EpochChoice({label: int(rec["epochs"]) for label, rec in own.items()},
                       {" ".join(label): dict(rec) for label, rec in own.items()},
                       len(stamps), computed_by(stamps),
                       {" ".join(label): dict(rec) for label, rec in records.items()
                        if label[0] == "candidate"})


def envelope_epochs(campaign, data, epochs_of, batch_size):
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
            for case, points in envelope_cases(campaign).items() if points is not None}


def epochs_from(path):
    """``{("features" | "structured" | structured variant, coef) | ("envelope", case):
    epochs}`` another run chose (its report folder or ``summary.json``,
    ``config.epochs_chosen``)."""
    path = Path(path)
    file = path / "summary.json" if path.is_dir() else path
    try:
        chosen = json.loads(file.read_text())["config"]["epochs_chosen"]
        out = {tuple(k.split(" ", 1)): int(v) for k, v in chosen.items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as err:
        raise CompareError(f"--epochs-from {path}: not the summary.json of a run that "
                           f"chose its epochs ({type(err).__name__}: {err}).") from None
    if not out or any((k[0] not in ("features", "envelope") and choice_of_curve(k[0]) is None)
                      or v < 1
                      for k, v in out.items()):
        raise CompareError(f"--epochs-from {path}: no epoch counts to use ({chosen!r}).")
    return out
