"""Grouped cross-validation over training manoeuvres, one epoch at a time.

Folds are made of whole manoeuvres (``test_point``), so no manoeuvre is ever on both
sides of a fold: samples of one record are strongly correlated, and a split inside a
record would score interpolation, not generalisation. Only the rows given are used: pass
the training manoeuvres, never the validation ones, and nothing the cross-validation
chooses has seen them.
"""

import numpy as np

from .base import clone
from .regressor import CoefficientRegressor, ModelError
from .stacked import iter_stacked, stack_groups

__all__ = ["grouped_folds", "iter_cv", "cv_curve", "cv_epochs"]


def grouped_folds(points, n_folds, seed=0):
    """Split manoeuvre names into ``n_folds`` held-out groups (lists of names).

    The unique names are shuffled with ``seed`` and dealt in turn, so the folds differ in
    size by at most one manoeuvre and every name is held out exactly once.
    """
    names = np.unique(np.asarray(points).astype(str))
    if isinstance(n_folds, bool) or not isinstance(n_folds, (int, np.integer)) or n_folds < 2:
        raise ModelError(f"n_folds must be an integer of at least 2, got {n_folds!r}.")
    if names.size < n_folds:
        raise ModelError(f"{n_folds}-fold grouped cross-validation needs at least "
                         f"{n_folds} manoeuvres; the data have {names.size}.")
    names = names[np.random.default_rng(seed).permutation(names.size)]
    return [sorted(names[i::n_folds].tolist()) for i in range(n_folds)]


def iter_cv(features, target, data, n_folds=3, seed=0, fold_seed=None, family="network",
            **params):
    """Train one model per fold, all at once; yield the mean held-out MSE after each epoch.

    Parameters
    ----------
    features, target, **params
        As for the family's estimator (:mod:`~sysid.identification.families`: the
        plain :class:`~sysid.identification.regressor.CoefficientRegressor`, or the
        structured network with its ``schedule``); ``epochs`` is the length of the
        curve; early stopping is off: ``patience`` and ``validation_fraction`` are
        ignored.
    data : pandas.DataFrame
        Training manoeuvres only (``test_point`` column).
    n_folds : int
    seed : int
        The networks' seed (each fold's model uses it).
    fold_seed : int, optional
        Seed of the fold assignment (default: ``seed``).
    family : {'network', 'structured'}

    Yields
    ------
    dict
        ``epoch`` (1-based), ``cv_mse`` (mean over folds of the held-out mean squared
        error, target units) and ``fold_mse`` (list per fold).
    """
    params = {k: v for k, v in params.items() if k not in ("patience", "validation_fraction")}
    folds = grouped_folds(data["test_point"], n_folds, seed if fold_seed is None else fold_seed)
    from .families import make

    epochs = int(params.get("epochs", CoefficientRegressor(features, target).epochs))
    settings = dict(params, family=family, seed=seed, patience=epochs + 1,
                    validation_fraction=0.0)
    ests = [make(features, target, settings) for _ in folds]
    groups = stack_groups(ests, data, holdout=folds)
    gens = [iter_stacked([ests[i] for i in g], data, holdout=[folds[i] for i in g])
            for g in groups]
    for epoch, fold_mse in enumerate(_lockstep(groups, gens, len(folds)), start=1):
        yield {"epoch": epoch, "cv_mse": float(np.mean(fold_mse)), "fold_mse": fold_mse}


def _lockstep(groups, gens, n):
    """Advance every stack (``gens``, of :func:`iter_stacked`; ``groups``: the towers'
    indices) one epoch at a time; yield the ``n`` towers' latest held-out MSEs (a list)
    after each epoch, until every stack has ended."""
    latest = [np.nan] * n
    while True:
        advanced = False
        for g, gen in zip(groups, gens):
            step = next(gen, None)
            if step is None:
                continue
            advanced = True
            for j, r in zip(g, step):
                latest[j] = r.val_mse
        if not advanced:
            return
        yield list(latest)


def cv_curve(features, target, data, n_folds=3, seed=0, **params):
    """The whole :func:`iter_cv` curve: ``(cv_mse per epoch, best epoch (1-based))``."""
    curve = np.array([r["cv_mse"] for r in iter_cv(features, target, data, n_folds, seed,
                                                   **params)])
    return curve, int(np.argmin(curve)) + 1


def _scored_frame(train, score, fold):
    """A fold's rows when a model is scored on more manoeuvres than it trains on: its
    training rows and the held-out manoeuvres of ``score`` that they lack."""
    import pandas as pd

    own = set(train["test_point"].astype(str))
    points = score["test_point"].astype(str)
    extra = score[points.isin(fold).to_numpy() & ~points.isin(own).to_numpy()]
    return pd.concat([train, extra], ignore_index=True) if len(extra) else train


def cv_epochs(estimators, data, n_folds=3, fold_seed=0, patience=10, progress=None,
              score_data=None):
    """The epoch count of each model by grouped cross-validation over its training rows.

    Every model is trained once per fold (all folds of all models as stacks), one epoch
    at a time; its score after each epoch is the mean over folds of the held-out MSE
    (target units). A model's curve ends ``patience`` epochs after its best score, or at
    its ``epochs``; the run ends when every curve has ended. The epoch count to refit
    with, on all the rows, is the best epoch.

    ``score_data`` scores models of different training rows on the same held-out rows:
    per model, None (its own rows) or a frame holding every manoeuvre of its ``data``
    and more. The folds are then drawn over that frame's manoeuvres; each fold trains on
    the model's own rows outside it and is scored on all of the frame's rows inside it.
    Two models with the same ``score_data`` are scored on the same rows, whatever they
    train on.

    Parameters
    ----------
    estimators : sequence of CoefficientRegressor
        Unfitted; their ``epochs`` is the longest curve (early stopping and
        ``validation_fraction`` are ignored: every row of a fold trains).
    data : pandas.DataFrame or sequence of DataFrame
        Each model's training manoeuvres only (``test_point`` column).
    n_folds : int
    fold_seed : int
        Seed of the fold assignment (:func:`grouped_folds`).
    patience : int
        Epochs without a better score before a curve ends.
    progress : sysid.progress.Progress, optional
        Advanced by one per epoch, with the number of curves still running.
    score_data : sequence of (DataFrame or None), optional
        One per model: the rows it is scored on (training manoeuvres only), see above.

    Returns
    -------
    list of dict
        Per model: ``epochs`` (best epoch, 1-based), ``cv_mse`` (its score), ``curve``
        (score per epoch), ``folds`` (the held-out manoeuvre names per fold).
    """
    ests = list(estimators)
    datas = list(data) if isinstance(data, (list, tuple)) else [data] * len(ests)
    if len(datas) != len(ests):
        raise ModelError(f"cv_epochs: {len(ests)} models but {len(datas)} data sets.")
    if isinstance(patience, bool) or not isinstance(patience, (int, np.integer)) or patience < 1:
        raise ModelError(f"patience must be a positive integer, got {patience!r}.")
    scores = [None] * len(ests) if score_data is None else list(score_data)
    if len(scores) != len(ests):
        raise ModelError(f"cv_epochs: {len(ests)} models but {len(scores)} score_data.")
    towers, frames, holdout, owner, folds_of = [], [], [], [], []
    for i, (est, frame, score) in enumerate(zip(ests, datas, scores)):
        if score is not None:
            missing = (set(frame["test_point"].astype(str))
                       - set(score["test_point"].astype(str)))
            if missing:
                raise ModelError(f"cv_epochs: score_data lacks the training manoeuvres "
                                 f"{sorted(missing)} of model {i}; it must hold every one.")
        folds = grouped_folds((frame if score is None else score)["test_point"], n_folds,
                              fold_seed)
        folds_of.append(folds)
        for fold in folds:
            towers.append(clone(est).set_params(patience=int(est.epochs) + 1,
                                                validation_fraction=0.0))
            frames.append(frame if score is None else _scored_frame(frame, score, fold))
            holdout.append(fold)
            owner.append(i)
    groups = stack_groups(towers, frames, holdout=holdout)
    curves = [[] for _ in ests]
    done = [False] * len(ests)
    # An ended curve's folds leave their stack, which then compacts: the other curves
    # continue unchanged, and no epoch is spent on a curve that is over.
    gens = [iter_stacked([towers[j] for j in g], [frames[j] for j in g],
                         holdout=[holdout[j] for j in g],
                         stop=lambda k, g=g: done[owner[g[k]]]) for g in groups]
    owner = np.asarray(owner)
    for latest in _lockstep(groups, gens, len(towers)):
        for i in range(len(ests)):
            if done[i]:
                continue
            curves[i].append(float(np.mean([latest[j] for j in np.flatnonzero(owner == i)])))
            best = int(np.argmin(curves[i]))
            if len(curves[i]) - 1 - best >= patience or len(curves[i]) >= int(ests[i].epochs):
                done[i] = True
        if progress is not None:
            progress.set_postfix(f"{len(ests) - sum(done)} of {len(ests)} curves running")
            progress.update(1)
        if all(done):
            break
    for gen in gens:
        gen.close()
    out = []
    for i in range(len(ests)):
        best = int(np.argmin(curves[i]))
        out.append({"epochs": best + 1, "cv_mse": curves[i][best], "curve": curves[i],
                    "folds": folds_of[i]})
    return out
