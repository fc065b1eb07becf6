"""Grouped cross-validation over training manoeuvres, one epoch at a time.

Folds are made of whole manoeuvres (``test_point``), so no manoeuvre is ever on both
sides of a fold: samples of one record are strongly correlated, and a split inside a
record would score interpolation, not generalisation. Only the rows given are used: pass
the training manoeuvres, never the validation ones, and nothing the cross-validation
chooses has seen them.
"""

import numpy as np

from .regressor import CoefficientRegressor, ModelError
from .stacked import iter_stacked, stack_groups

__all__ = ["grouped_folds", "iter_cv", "cv_curve"]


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


def iter_cv(features, target, data, n_folds=3, seed=0, fold_seed=None, **params):
    """Train one model per fold, all at once; yield the mean held-out MSE after each epoch.

    Parameters
    ----------
    features, target, **params
        As for :class:`~sysid.identification.regressor.CoefficientRegressor` (``epochs``
        is the length of the curve; early stopping is off: ``patience`` and
        ``validation_fraction`` are ignored).
    data : pandas.DataFrame
        Training manoeuvres only (``test_point`` column).
    n_folds : int
    seed : int
        The networks' seed (each fold's model uses it).
    fold_seed : int, optional
        Seed of the fold assignment (default: ``seed``).

    Yields
    ------
    dict
        ``epoch`` (1-based), ``cv_mse`` (mean over folds of the held-out mean squared
        error, target units) and ``fold_mse`` (list per fold).
    """
    params = {k: v for k, v in params.items() if k not in ("patience", "validation_fraction")}
    folds = grouped_folds(data["test_point"], n_folds, seed if fold_seed is None else fold_seed)
    epochs = int(params.get("epochs", CoefficientRegressor(features, target).epochs))
    ests = [CoefficientRegressor(features, target, seed=seed, patience=epochs + 1,
                                 validation_fraction=0.0, **params) for _ in folds]
    groups = stack_groups(ests, data, holdout=folds)
    gens = [iter_stacked([ests[i] for i in g], data, holdout=[folds[i] for i in g])
            for g in groups]
    fold_mse = [None] * len(folds)
    epoch = 0
    while True:
        advanced = False
        for g, gen in zip(groups, gens):
            step = next(gen, None)
            if step is None:
                continue
            advanced = True
            for i, r in zip(g, step):
                fold_mse[i] = r.val_mse
        if not advanced:
            return
        epoch += 1
        yield {"epoch": epoch, "cv_mse": float(np.mean(fold_mse)),
               "fold_mse": list(fold_mse)}


def cv_curve(features, target, data, n_folds=3, seed=0, **params):
    """The whole :func:`iter_cv` curve: ``(cv_mse per epoch, best epoch (1-based))``."""
    curve = np.array([r["cv_mse"] for r in iter_cv(features, target, data, n_folds, seed,
                                                   **params)])
    return curve, int(np.argmin(curve)) + 1
