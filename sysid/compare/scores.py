"""Scores of a run: each model on its validation manoeuvres (:class:`ModelScores`), one
seed's models (:class:`RunScores`), the mean and spread over seeds
(:func:`aggregate_seeds`), and the run's ``summary.json`` (:class:`Summary`), written in
one place.

Every metric is computed against the reconstructed coefficient (``overall``...) and,
when the data carry the simulator's truth, against the true coefficient
(``vs_truth``...); ``target_vs_truth`` scores the reconstructed coefficient itself
against the truth: the loss of a model that learnt the truth exactly. The metric tables
are :func:`sysid.identification.metrics.score`'s (mse, mae, rmse, r2, theil_u, nrmse).
The JSON schema is documented in ``docs/modelling.md`` ("``summary.json``").
"""

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import CompareError
from ..flighttest.flightlog import TRUTH_PREFIX
from ..identification.metrics import score
from ..io import write_json

__all__ = ["ModelScores", "RunScores", "Summary", "evaluate", "aggregate_seeds",
           "mean_sd", "beyond_spread"]


@dataclass(frozen=True)
class ModelScores:
    """One model scored on its validation manoeuvres (one seed).

    Metric tables are dicts of :func:`~sysid.identification.metrics.score`; ``per_*``
    map a region or a manoeuvre to such a table. The ``*_vs_truth`` fields are None when
    the data carry no true coefficient.
    """

    overall: dict
    per_region: dict
    per_manoeuvre: dict
    n_train_samples: int
    n_validation_samples: int
    epochs_run: int
    model_key: str
    features: tuple
    vs_truth: dict | None = None
    per_region_vs_truth: dict | None = None
    per_manoeuvre_vs_truth: dict | None = None
    target_vs_truth: dict | None = None
    target_vs_truth_per_manoeuvre: dict | None = None
    model_config_key: str | None = None
    family: str = "network"
    feature_set: str | None = None
    training_data: str = "per_type"
    uncertainty: dict | None = None

    def to_dict(self):
        """The ``summary.json`` entry (keys in the schema's order)."""
        out = {"overall": self.overall}
        for name in ("per_region", "per_manoeuvre"):
            out[name] = getattr(self, name)
            if self.vs_truth is not None:
                out[name + "_vs_truth"] = getattr(self, name + "_vs_truth")
        if self.vs_truth is not None:
            out["vs_truth"] = self.vs_truth
            out["target_vs_truth"] = self.target_vs_truth
            out["target_vs_truth_per_manoeuvre"] = self.target_vs_truth_per_manoeuvre
        out.update({"n_train_samples": self.n_train_samples,
                    "n_validation_samples": self.n_validation_samples,
                    "epochs_run": self.epochs_run, "model_key": self.model_key,
                    "model_config_key": self.model_config_key,
                    "family": self.family, "feature_set": self.feature_set,
                    "training_data": self.training_data, "features": list(self.features)})
        if self.uncertainty is not None:
            out["uncertainty"] = self.uncertainty
        return out


@dataclass(frozen=True)
class RunScores:
    """One seed's scores: ``features[coef][feature_set]``, ``envelope[case]`` and
    ``headline[coef]`` (the model chosen per coefficient by grouped CV, when the run
    chooses one)."""

    features: dict = field(default_factory=dict)
    envelope: dict = field(default_factory=dict)
    headline: dict = field(default_factory=dict)
    ensemble: dict = field(default_factory=dict)

    def to_dict(self):
        out = {"features": {c: {fs: e.to_dict() for fs, e in by.items()}
                            for c, by in self.features.items()},
               "envelope": {c: e.to_dict() for c, e in self.envelope.items()}}
        for kind in ("headline", "ensemble"):
            if getattr(self, kind):
                out[kind] = {c: e.to_dict() for c, e in getattr(self, kind).items()}
        return out


def _scores(frame, target, pred):
    """``(vs reconstructed, vs truth or None)`` metrics of predictions on ``frame``."""
    truth = TRUTH_PREFIX + target
    got = score(frame[target].to_numpy(), pred)
    return got, (score(frame[truth].to_numpy(), pred) if truth in frame.columns else None)


def _score_model(spec, model, data):
    cd = spec.data(data)
    val = cd.validation.copy()
    val["prediction"] = model.predict(val)
    overall, vs_truth = _scores(val, cd.target, val["prediction"].to_numpy())
    parts = {}
    for name, col in (("per_region", "region"), ("per_manoeuvre", "test_point")):
        parts[name], parts[name + "_vs_truth"] = {}, {}
        for k, g in val.groupby(col, observed=True):
            parts[name][str(k)], parts[name + "_vs_truth"][str(k)] = _scores(
                g, cd.target, g["prediction"].to_numpy())
    truth = {}
    if vs_truth is not None:
        truth = {"vs_truth": vs_truth,
                 "per_region_vs_truth": parts["per_region_vs_truth"],
                 "per_manoeuvre_vs_truth": parts["per_manoeuvre_vs_truth"],
                 "target_vs_truth": _scores(val, cd.target, val[cd.target].to_numpy())[1],
                 "target_vs_truth_per_manoeuvre": {
                     str(k): _scores(g, cd.target, g[cd.target].to_numpy())[1]
                     for k, g in val.groupby("test_point", observed=True)}}
    entry = ModelScores(overall, parts["per_region"],
                        parts["per_manoeuvre"], int(len(cd.train)), int(len(val)),
                        int(model.epochs_run_), spec.key,
                        tuple(spec.features["expressions"]), **truth,
                        model_config_key=spec.config_key, family=spec.family,
                        feature_set=spec.feature_set, training_data=spec.training_data)
    return entry, val


def evaluate(specs, models, data):
    """One seed's scores: each model of ``specs`` on its validation manoeuvres.

    Parameters
    ----------
    specs : list of ModelSpec
    models : dict
        Cache key -> fitted model (``predict(frame)``, ``epochs_run_``).
    data : pandas.DataFrame
        The seed's modelling data.

    Returns
    -------
    (RunScores, dict)
        The scores, and per key the validation rows with a ``prediction`` column.
    """
    features, envelope, headline, members, predictions = {}, {}, {}, {}, {}
    for s in specs:
        if s.kind == "member":
            members.setdefault(s.coefficient, []).append(s)
            continue
        entry, val = _score_model(s, models[s.key], data)
        predictions[s.key] = val
        if s.kind == "features":
            features.setdefault(s.coefficient, {})[s.feature_set] = entry
        elif s.kind == "headline":
            headline[s.coefficient] = entry
        else:
            envelope[s.case] = entry
    ensemble = {coef: _score_ensemble(ms, models, data) for coef, ms in members.items()}
    return RunScores(features, envelope, headline, ensemble), predictions


class _Mean:
    """The members' mean as one model (for :func:`_score_model`), and their spread."""

    def __init__(self, members):
        self.members = members
        self.epochs_run_ = int(members[0].epochs_run_)

    def predict_members(self, data):
        return np.stack([m.predict(data) for m in self.members])

    def predict(self, data):
        return self.predict_members(data).mean(axis=0)


def _score_ensemble(specs, models, data):
    """A deep ensemble's entry: its mean scored as any model, and ``uncertainty``: the
    members' spread against the error of the mean (against the true coefficient where
    the data carry it), overall and per validation manoeuvre
    (:func:`~sysid.identification.ensemble.uncertainty_scores`)."""
    from ..identification.ensemble import uncertainty_scores

    mean = _Mean([models[s.key] for s in specs])
    entry, val = _score_model(specs[0], mean, data)
    p = mean.predict_members(val)
    m, sd = p.mean(axis=0), p.std(axis=0, ddof=1)
    target = specs[0].target
    ref_col = TRUTH_PREFIX + target if TRUTH_PREFIX + target in val.columns else target
    ref = val[ref_col].to_numpy(float)
    points = val["test_point"].astype(str).to_numpy()
    unc = {"against": ref_col, "n_members": len(specs),
           "member_keys": [s.key for s in specs],
           "overall": uncertainty_scores(ref, m, sd),
           "per_manoeuvre": {tp: uncertainty_scores(ref[points == tp], m[points == tp],
                                                    sd[points == tp])
                             for tp in dict.fromkeys(points)}}
    return replace(entry, uncertainty=unc)


def beyond_spread(a, b):
    """The project's one rule for calling a difference over seeds: true when two ``(mean, sd)`` differ beyond their spread: the intervals
    mean ± sd do not overlap (and both s.d. are known, i.e. two seeds or more)."""
    (ma, sa), (mb, sb) = a, b
    return sa > 0 and sb > 0 and abs(ma - mb) > sa + sb


def mean_sd(tables):
    """Metric dicts of several seeds -> ``(mean dict, s.d. dict)`` (s.d. with ddof=1; 0
    for one seed)."""
    keys = tables[0].keys()
    arr = {k: np.array([t[k] for t in tables], float) for k in keys}
    mean = {k: float(v.mean()) for k, v in arr.items()}
    sd = {k: float(v.std(ddof=1)) if v.size > 1 else 0.0 for k, v in arr.items()}
    return mean, sd


def _merge(entries, seeds):
    first = entries[0]
    out = {}
    for k, v in first.items():
        if k in ("overall", "vs_truth", "target_vs_truth"):
            out[k], out[k + "_sd"] = mean_sd([e[k] for e in entries])
        elif k == "uncertainty":
            out[k] = v
            out["uncertainty_per_seed"] = [e[k] for e in entries]
        elif k.startswith(("per_region", "per_manoeuvre", "target_vs_truth_per")):
            out[k], out[k + "_sd"] = {}, {}
            for sub in v:
                out[k][sub], out[k + "_sd"][sub] = mean_sd([e[k][sub] for e in entries])
        else:
            out[k] = v
    out["epochs_run_per_seed"] = [int(e["epochs_run"]) for e in entries]
    out["model_keys"] = [e["model_key"] for e in entries]
    out["model_config_keys"] = [e.get("model_config_key") for e in entries]
    out["per_seed"] = [{"seed": sd, "overall": e["overall"],
                        **({"vs_truth": e["vs_truth"]} if "vs_truth" in e else {})}
                       for sd, e in zip(seeds, entries)]
    out["seeds"] = seeds
    return out


def aggregate_seeds(per_seed, seeds):
    """Scores of several seeds (:class:`RunScores` or their dicts) -> the results dict.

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
    per_seed = [r.to_dict() if isinstance(r, RunScores) else r for r in per_seed]
    out = {"features": {}, "envelope": {}}
    kinds = ("features", "envelope") + tuple(k for k in ("headline", "ensemble")
                                             if k in per_seed[0])
    for kind in kinds:
        out.setdefault(kind, {})
        names = [sorted(r.get(kind, {})) for r in per_seed]
        if any(n != names[0] for n in names):
            raise CompareError(f"aggregate_seeds: the seeds' {kind} results differ in their "
                               f"models ({names}).")
        for name in names[0]:
            if kind == "features":
                subs = [sorted(r[kind][name]) for r in per_seed]
                if any(x != subs[0] for x in subs):
                    raise CompareError(f"aggregate_seeds: the seeds' {name} models differ "
                                       f"({subs}).")
                out[kind][name] = {fs: _merge([r[kind][name][fs] for r in per_seed], seeds)
                                   for fs in per_seed[0][kind][name]}
            else:
                out[kind][name] = _merge([r[kind][name] for r in per_seed], seeds)
    return out


@dataclass
class Summary:
    """A run's ``summary.json``: ``config``, ``versions``, ``wall_times_s``, ``models``
    (total, from_cache, shared), ``results``, for the thesis protocol ``thesis`` (the
    thesis' printed figures), and ``provenance`` (:func:`sysid.provenance.provenance`:
    commit, versions, command, CPUs, start and end, the runs behind cached models)."""

    config: dict
    versions: dict
    wall_times_s: dict
    models: dict
    results: dict
    thesis: dict | None = None
    provenance: dict | None = None

    def to_dict(self):
        out = {"config": self.config}
        if self.provenance is not None:
            out["provenance"] = self.provenance
        out.update({"versions": self.versions,
               "wall_times_s": self.wall_times_s, "models": self.models,
               "results": self.results})
        if self.thesis is not None:
            out["thesis"] = self.thesis
        return out

    def write(self, folder):
        """Write ``folder/summary.json`` atomically; returns its path."""
        return write_json(Path(folder) / "summary.json", self.to_dict(), indent=1,
                          default=float)
