"""One headline model per coefficient, chosen without validation data.

Every candidate -- a feature-set choice of ``RunConfig.headline_choices`` (default the
physics-informed plain network ``phys`` on the per-type data and the structured network
``struct``; also ``fs1``, ``fs2`` or the stepwise-selected ``sel``: the family comes with
the choice) on each training data
(:data:`TRAINING_DATA`: the coefficient's own manoeuvre types, or every training
manoeuvre; ``'phys:per_type'`` names one) -- draws a grouped cross-validation curve over
the training manoeuvres of the first seed (:func:`sysid.compare.epochs.cv_epochs`, the
same fold count, seed and patience as the epoch choice, cached). Every candidate is
scored on the held-out manoeuvres of every type
(:data:`~sysid.compare.epochs.CANDIDATES_SCORED_ON`), whatever it trains on, so that the
candidates of a coefficient are compared on the same rows. The headline of a
coefficient is the candidate with the lowest cross-validated loss, and it trains for
that curve's best epoch, on every seed.

Nothing here reads a validation manoeuvre: the curves see ``coefficient_data(...).train``
only (a test poisons the validation rows and gets the same choice).
"""

from ..errors import CompareError
from ..identification.datasets import TRAINING_DATA
from .specs import ModelSpec, absent_of, effects_of, feature_sets_of, training_of

__all__ = ["LABEL", "candidate_jobs", "choose", "headline_specs", "member_specs"]

#: First part of a candidate's CV label: ``("candidate", "CD phys per_type")``.
LABEL = "candidate"


def candidate_jobs(coefficients, choices, selected, training_data=TRAINING_DATA,
                   absent=(), effects=()):
    """The candidates' CV jobs: ``[(label, coefficient, FeatureSet, choice,
    training_data)]`` (the form :func:`~sysid.compare.epochs.cv_epochs` takes).

    Parameters
    ----------
    coefficients : sequence of str
    choices : sequence of str
        The run's headline choices: a feature-set choice (tried on every one of
        ``training_data``) or ``'choice:training_data'`` (on that one only).
    selected : dict
        Coefficient -> the first seed's stepwise-selected :class:`FeatureSet` (``sel``).
    training_data : sequence of str
        The training data to try each choice on.
    absent : sequence of str
        The surfaces the aircraft lacks (:func:`~sysid.compare.specs.absent_of`).
    effects : sequence of str
        Its declared aerodynamic effects (:func:`~sysid.compare.specs.effects_of`).
    """
    only = {c.split(":")[0]: (c.split(":")[1],) for c in choices if ":" in c}
    names = [c.split(":")[0] for c in choices]
    jobs = []
    for coef in coefficients:
        for choice, fs in feature_sets_of(coef, names, selected, absent, effects):
            for td in only.get(choice, training_data):
                jobs.append(((LABEL, f"{coef} {choice} {td}"), coef, fs, choice, td))
    return jobs


def choose(records, coefficients):
    """The headline of each coefficient from the candidates' CV records.

    Parameters
    ----------
    records : dict
        ``"candidate <coef> <choice> <training data>"`` -> CV record (``cv_mse``,
        ``epochs``, ``feature_set``), as :class:`~sysid.compare.epochs.EpochChoice`
        keeps them.
    coefficients : sequence of str

    Returns
    -------
    dict
        ``{coef: {"choice", "feature_set", "training_data", "epochs", "cv_mse",
        "candidates": {"<choice> <training data>": {"cv_mse", "epochs",
        "feature_set", "scored_on"}}}}``; the lowest ``cv_mse`` wins (the first
        candidate on a tie).

    Raises
    ------
    CompareError
        A coefficient without a candidate.
    """
    out = {}
    for coef in coefficients:
        prefix = f"{LABEL} {coef} "
        cands = {label[len(prefix):]: rec for label, rec in records.items()
                 if label.startswith(prefix)}
        if not cands:
            raise CompareError(f"no headline candidate was cross-validated for {coef}.")
        best = min(cands, key=lambda k: float(cands[k]["cv_mse"]))
        choice, td = best.split(" ")
        rec = cands[best]
        out[coef] = {"choice": choice, "feature_set": rec["feature_set"],
                     "training_data": td, "epochs": int(rec["epochs"]),
                     "cv_mse": float(rec["cv_mse"]),
                     "candidates": {k: {"cv_mse": float(r["cv_mse"]),
                                        "epochs": int(r["epochs"]),
                                        "feature_set": r["feature_set"],
                                        # a curve drawn before the rule: its own rows
                                        "scored_on": r.get("scored_on", k.split(" ")[1])}
                                    for k, r in cands.items()}}
    return out


def headline_specs(chosen, data_key, train_cfg, selected, seed=None):
    """The headline models of one seed (:class:`ModelSpec`, kind ``headline``).

    ``chosen``: :func:`choose`'s result; ``selected``: this seed's stepwise-selected sets
    (a ``sel`` headline trains on its seed's own selection). A headline with the same
    settings as a feature-set model shares its cache key, so it is trained once.
    """
    specs = []
    for coef, c in chosen.items():
        fs = dict(feature_sets_of(coef, (c["choice"],), selected, absent_of(data_key),
                                  effects_of(data_key))).get(c["choice"])
        if fs is None:
            raise CompareError(f"{coef}: the headline is the selected set, but seed {seed} "
                               "selected none.")
        cfg = dict(training_of(c["choice"], train_cfg), epochs=int(c["epochs"]))
        specs.append(ModelSpec("headline", coef, fs.name, c["choice"], fs.to_dict(), None,
                               cfg, data_key, None, seed, training_data=c["training_data"]))
    return specs


def member_specs(headlines, n_members):
    """The deep-ensemble members of headline specs (kind ``member``, ``case``
    ``'m<k>'``): the headline's settings with each member's own training seed
    (:func:`~sysid.identification.ensemble.member_seeds` of the run seed), on the run
    seed's data. They share rows and settings, so each coefficient's members train as
    one stack."""
    from ..identification.ensemble import member_seeds

    out = []
    for h in headlines:
        for k, ms in enumerate(member_seeds(h.seed if h.seed is not None else h.train["seed"],
                                            n_members)):
            out.append(ModelSpec("member", h.coefficient, h.feature_set, h.choice,
                                 h.features, None, dict(h.train, seed=ms), h.data_key,
                                 f"m{k}", h.seed, training_data=h.training_data))
    return out
