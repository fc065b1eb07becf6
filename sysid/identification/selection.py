"""Stepwise (forward) regressor selection scored by grouped cross-validation.

A fast, classical proxy to choose the input features of a network: forward stepwise
regression in the spirit of SIDPAC (Klein & Morelli 2006, ch. 5), where each candidate
term is tried in turn and the one that most lowers the **leave-manoeuvres-out
cross-validated** mean squared error of an ordinary-least-squares model enters. Only the
*training* manoeuvres of the coefficient are read (``coefficient_data(...).train``); the
folds are whole manoeuvres (:func:`~sysid.identification.crossval.grouped_folds`), so the
validation manoeuvres never influence the selection and no manoeuvre is ever on both
sides of a fold.

Model and score
---------------
For a subset ``S`` of candidates the model is OLS with an intercept on the candidate
columns standardised by the training rows' mean and standard deviation (the target is
standardised as well; scores are converted back to target units). OLS with an intercept
is invariant to affine rescaling of its columns, so the standardisation only conditions
the normal equations; using the mean/std of all training rows rather than of each fold's
training part changes no prediction. The score is the mean over folds of the held-out
mean squared error (target units, e.g. ``1`` for the dimensionless coefficients).

Speed: the full library matrix ``Z = [1, standardised candidates, target]`` is reduced
once per fold to its held-out Gram matrix ``Z_h^T Z_h``; a fold's training Gram is the
total minus the held-out one, and the held-out SSE of any subset follows from the
held-out Gram alone, ``y^T y - 2 b^T X^T y + b^T X^T X b``. After that one pass over the
samples every trial is a batch of small (at most ``max_terms + 1`` square) solves, one
per fold, independent of the number of samples.

A candidate is skipped at a step when, on some fold's training rows, it is constant or
(nearly) a linear combination of the intercept and the terms already selected: the
Jacobi-scaled normal matrix of the trial subset has a condition number above
``1e10`` (see ``_COND_MAX``). Candidates constant on all training rows are listed in
:attr:`SelectionResult.constant`.

Forward step (:func:`~sysid.identification.forward.forward_select`, the loop shared
with the stepwise and MOF baselines): add the candidate with the lowest CV MSE; stop when
the best relative improvement ``(mse_prev - mse_new) / mse_prev`` is below
``min_improvement`` (or not positive), at ``max_terms`` terms, or when no candidate is
left. The first term is always taken (a feature set cannot be empty); its improvement
over the intercept-only baseline (step 0) is reported all the same.

Candidate libraries (:data:`CANDIDATES`)
----------------------------------------
The default libraries, ``"longitudinal"`` (CD, CL, Cm; 20 terms) and ``"lateral"`` (CY,
Cl, Cn; 24 terms), are physically motivated terms of the F-16 build-up (NASA TP-1538)
with deliberate decoys (Mach, altitude, the *dimensional* rates ``p, q, r``) that the
selection should leave out. They are defined, and described term by term, in
:mod:`~sysid.identification.candidates` (re-exported here); a user list of expressions
is an :class:`~sysid.identification.candidates.ExpressionCandidates` library.

Units follow the expressions (:mod:`~sysid.identification.features`); they do not matter
for the selection since every column is standardised.

References
----------
Klein, V. and Morelli, E. A., *Aircraft System Identification: Theory and Practice*,
AIAA Education Series, 2006, chapter 5 (stepwise regression).
"""

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SysidError, plain
from .candidates import CANDIDATES, ExpressionCandidates
from .crossval import grouped_folds
from .datasets import COEFFICIENTS, DatasetError, coefficient_data
from .features import FeatureSet
from .forward import forward_select

__all__ = ["CANDIDATES", "SelectionError", "SelectionResult", "stepwise_select",
           "subset_cv_mse"]

_COND_MAX = 1e10     # Jacobi-scaled condition number above which a subset is singular
_CONST_RTOL = 1e-10  # a column with std <= _CONST_RTOL * |mean| is constant


class SelectionError(SysidError, ValueError):
    """Stepwise selection cannot run with the given data or settings."""


@dataclass(frozen=True)
class SelectionResult:
    """Outcome of :func:`stepwise_select`.

    Attributes
    ----------
    coefficient : str
        ``'CD'``, ``'CL'``, ``'Cm'``, ``'CY'``, ``'Cl'`` or ``'Cn'``.
    group : str
        ``'longitudinal'`` or ``'lateral'``.
    feature_set : FeatureSet
        Named ``f"sel_{coefficient}"``; the selected expressions in the order selected.
    steps : tuple of dict
        One per accepted step, the intercept-only baseline first: ``step`` (0 for the
        baseline, then 1-based), ``added`` (expression; ``None`` at step 0), ``n_terms``
        (terms besides the intercept), ``cv_mse`` (mean over folds of the held-out MSE,
        target units squared), ``cv_mse_sd`` (standard deviation over folds, ddof = 1),
        ``fold_mse`` (list, one per fold, in the order of :attr:`folds`) and
        ``improvement`` (relative drop of ``cv_mse`` from the previous step; ``None`` at
        step 0).
    cv_mse : float
        CV MSE of the final model (that of the last step).
    n_folds : int
    fold_seed : int
        Seed of the fold assignment.
    candidates : tuple of str
        The candidate library searched.
    folds : tuple of tuple of str
        Held-out manoeuvre names (``test_point``) of each fold.
    stop_reason : str
        ``'min_improvement'``, ``'max_terms'`` or ``'no_candidates'`` (all used, or the
        rest constant or collinear).
    next_best : dict or None
        When stopped by ``'min_improvement'``: the best rejected candidate,
        ``{"expression", "cv_mse", "improvement"}``; else ``None``.
    constant : tuple of str
        Candidates constant on the training rows (never eligible).
    n_train_rows : int
        Training samples used.
    """

    coefficient: str
    group: str
    feature_set: FeatureSet
    steps: tuple
    cv_mse: float
    n_folds: int
    fold_seed: int
    candidates: tuple
    folds: tuple = ()
    stop_reason: str = ""
    next_best: dict | None = None
    constant: tuple = ()
    n_train_rows: int = 0

    @property
    def selected(self):
        """tuple of str: the selected expressions, in the order selected."""
        return self.feature_set.expressions

    def to_dict(self):
        """JSON-ready description.

        Returns
        -------
        dict
            Every attribute, with ``feature_set`` as its
            :meth:`~sysid.identification.features.FeatureSet.to_dict` and tuples as
            lists; numbers are plain ``int``/``float``.
        """
        return {
            "coefficient": self.coefficient, "group": self.group,
            "feature_set": self.feature_set.to_dict(),
            "steps": [_plain_step(s) for s in self.steps],
            "cv_mse": float(self.cv_mse), "n_folds": int(self.n_folds),
            "fold_seed": int(self.fold_seed), "candidates": list(self.candidates),
            "folds": [list(f) for f in self.folds], "stop_reason": self.stop_reason,
            "next_best": None if self.next_best is None else dict(self.next_best),
            "constant": list(self.constant), "n_train_rows": int(self.n_train_rows),
        }


def _plain_step(s):
    return {"step": int(s["step"]), "added": s["added"], "n_terms": int(s["n_terms"]),
            "cv_mse": float(s["cv_mse"]), "cv_mse_sd": float(s["cv_mse_sd"]),
            "fold_mse": [float(v) for v in s["fold_mse"]],
            "improvement": None if s["improvement"] is None else float(s["improvement"])}


# ---------------------------------------------------------------------------------------
# argument checks and data preparation


def _check_int(name, value, minimum):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise SelectionError(f"{name} must be an integer of at least {minimum}, got "
                             f"{plain(value)}.")
    return int(value)


def _check_args(n_folds, seed, max_terms, min_improvement):
    n_folds = _check_int("n_folds", n_folds, 2)
    seed = _check_int("seed", seed, 0)
    max_terms = _check_int("max_terms", max_terms, 1)
    if (isinstance(min_improvement, bool)
            or not isinstance(min_improvement, (int, float, np.integer, np.floating))
            or not math.isfinite(min_improvement) or not 0.0 <= min_improvement < 1.0):
        raise SelectionError(f"min_improvement must be a finite number in [0, 1) (a "
                             f"relative drop of the CV MSE), got {plain(min_improvement)}.")
    return n_folds, seed, max_terms, float(min_improvement)


def _library(coefficient, candidates):
    """(group, candidate ExpressionCandidates library) of a coefficient."""
    if not isinstance(coefficient, str) or coefficient not in COEFFICIENTS:
        raise DatasetError(f"unknown coefficient {coefficient!r}; valid: "
                           f"{list(COEFFICIENTS)}.")
    group = COEFFICIENTS[coefficient][2]
    if candidates is None:
        candidates = CANDIDATES[group]
    # FeatureError for an empty list, a single string, bad syntax or duplicates.
    return group, ExpressionCandidates(candidates, f"candidates_{coefficient}")


def _finite_column(train, col, coefficient, what):
    try:
        values = train[col].to_numpy(dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise SelectionError(f"{coefficient}: {what} column {col!r} is not numeric: "
                             f"{exc}") from None
    bad = int(np.count_nonzero(~np.isfinite(values)))
    if bad:
        raise SelectionError(f"{coefficient}: {what} column {col!r} has {bad} non-finite "
                             f"(NaN or inf) value(s) in the {len(train)} training rows; "
                             "clean or drop those rows before the selection.")
    return values


def _prepare(data, coefficient, candidates, n_folds, seed, train_points,
             training_data="per_type"):
    """Training matrix, target, folds and per-row fold index (validation never read)."""
    group, library = _library(coefficient, candidates)
    cd = coefficient_data(data, coefficient, train_points=train_points,
                          training_data=training_data)
    train = cd.train
    if cd.target not in train.columns:
        raise SelectionError(f"{coefficient}: the modelling data set lacks the target "
                             f"column {cd.target!r}.")
    if "test_point" not in train.columns:  # pragma: no cover - coefficient_data checks
        raise SelectionError("the modelling data set lacks the column 'test_point'.")
    library.validate(train.columns)
    y = _finite_column(train, cd.target, coefficient, "target")
    for col in sorted(library.required_columns()):
        _finite_column(train, col, coefficient, "candidate")
    with np.errstate(all="ignore"):      # a non-finite feature is reported just below
        X = library.evaluate(train)
    bad = ~np.isfinite(X)
    if bad.any():
        j = int(np.flatnonzero(bad.any(axis=0))[0])
        raise SelectionError(f"{coefficient}: candidate {library.expressions[j]!r} is "
                             f"non-finite in {int(bad[:, j].sum())} of the {len(train)} "
                             "training rows (its columns are finite; check the "
                             "expression's domain).")
    points = train["test_point"].astype(str).to_numpy()
    names, inverse = np.unique(points, return_inverse=True)
    if names.size < n_folds:
        raise SelectionError(f"{coefficient}: {n_folds}-fold grouped cross-validation "
                             f"needs at least {n_folds} training manoeuvres; the data "
                             f"have {names.size} ({', '.join(names.tolist())}).")
    folds = grouped_folds(names, n_folds, seed)
    fold_of_name = np.empty(names.size, dtype=np.intp)
    lookup = {n: i for i, n in enumerate(names.tolist())}
    for f, held in enumerate(folds):
        fold_of_name[[lookup[n] for n in held]] = f
    return (group, library, X, y, fold_of_name[inverse.ravel()],
            tuple(tuple(f) for f in folds))


class _FoldGrams:
    """Per-fold held-out and training Gram matrices of ``[1, standardised X, y]``.

    Parameters
    ----------
    X : numpy.ndarray, shape (n, k)
        Candidate columns of the training rows (finite).
    y : numpy.ndarray, shape (n,)
        Target (finite).
    fold_of_row : numpy.ndarray of int, shape (n,)
        Index of the fold that holds each row out.
    n_folds : int
    """

    def __init__(self, X, y, fold_of_row, n_folds):
        n, k = X.shape
        mean = X.mean(axis=0)
        std = X.std(axis=0)
        self.constant = (np.ptp(X, axis=0) == 0) | (std <= _CONST_RTOL * np.abs(mean))
        std = np.where(self.constant, 1.0, std)
        self.y_scale = float(y.std()) or 1.0
        A = np.empty((n, k + 2), dtype=np.float64)
        A[:, 0] = 1.0
        np.subtract(X, mean, out=A[:, 1:k + 1])
        A[:, 1:k + 1] /= std
        A[:, 1:k + 1][:, self.constant] = 0.0
        A[:, k + 1] = (y - y.mean()) / self.y_scale
        held = np.empty((n_folds, k + 2, k + 2))
        self.n_held = np.empty(n_folds)
        for f in range(n_folds):
            rows = A[fold_of_row == f]
            held[f] = rows.T @ rows
            self.n_held[f] = rows.shape[0]
        self.held = held
        self.train = held.sum(axis=0)[None] - held
        self.k = k

    def fold_mse(self, cols):
        """Held-out MSE per fold (target units) of OLS on ``cols``, or ``None``.

        Parameters
        ----------
        cols : sequence of int
            Columns of ``[1, X]`` (0 is the intercept, ``j + 1`` is candidate ``j``).

        Returns
        -------
        numpy.ndarray, shape (n_folds,), or None
            ``None`` when the subset is constant or collinear on some fold's training
            rows (condition number of the Jacobi-scaled normal matrix above
            ``_COND_MAX``).
        """
        idx = np.asarray(cols, dtype=np.intp)
        yc = self.k + 1
        G = self.train[:, idx[:, None], idx]
        g = self.train[:, idx, yc]
        d = np.sqrt(np.einsum("fii->fi", G))
        if not np.all(d > 0):
            return None
        C = G / (d[:, :, None] * d[:, None, :])
        if not np.all(np.linalg.cond(C) <= _COND_MAX):
            return None
        try:
            b = np.linalg.solve(C, (g / d)[:, :, None])[:, :, 0] / d
        except np.linalg.LinAlgError:  # pragma: no cover - the condition check comes first
            return None
        Gh = self.held[:, idx[:, None], idx]
        gh = self.held[:, idx, yc]
        yy = self.held[:, yc, yc]
        sse = (yy - 2.0 * np.einsum("fi,fi->f", b, gh)
               + np.einsum("fi,fij,fj->f", b, Gh, b))
        return np.maximum(sse, 0.0) / self.n_held * self.y_scale ** 2


def _step(step, added, n_terms, fold_mse, previous):
    cv = float(np.mean(fold_mse))
    return {"step": step, "added": added, "n_terms": n_terms, "cv_mse": cv,
            "cv_mse_sd": float(np.std(fold_mse, ddof=1)),
            "fold_mse": [float(v) for v in fold_mse],
            "improvement": None if previous is None else _relative(previous, cv)}


def _relative(previous, new):
    if previous > 0:
        return (previous - new) / previous
    return 0.0 if new >= previous else math.inf  # pragma: no cover - exact fit before


# ---------------------------------------------------------------------------------------
# public functions


def stepwise_select(data, coefficient, candidates=None, n_folds=5, seed=0, max_terms=12,
                    min_improvement=0.01, train_points=None, training_data="per_type"):
    """Choose input features of a coefficient by forward stepwise regression.

    Parameters
    ----------
    data : pandas.DataFrame
        Modelling data set (:func:`sysid.coefficients.preprocess.preprocess_logs`): needs
        ``test_point``, ``manoeuvre``, ``role``, the coefficient's target column and the
        columns the candidates read. Only the coefficient's **training** manoeuvres are
        read (validation rows may hold anything, NaN included).
    coefficient : {'CD', 'CL', 'Cm', 'CY', 'Cl', 'Cn'}
    candidates : sequence of str or FeatureSet, optional
        Candidate expressions (default: ``CANDIDATES[group]`` of the coefficient).
    n_folds : int, default 5
        Folds of whole training manoeuvres (at least 2, at most the number of training
        manoeuvres).
    seed : int, default 0
        Seed of the fold assignment (:func:`~sysid.identification.crossval.grouped_folds`).
    max_terms : int, default 12
        Most terms selected (besides the intercept).
    min_improvement : float, default 0.01
        Stop when the best candidate lowers the CV MSE by less than this fraction of the
        previous CV MSE, in [0, 1).
    train_points : sequence of str, optional
        Restrict training to these test points (as
        :func:`~sysid.identification.datasets.coefficient_data`).
    training_data : {'per_type', 'global'}
        The coefficient's own manoeuvre types or every training manoeuvre (as
        :func:`~sysid.identification.datasets.coefficient_data`).

    Returns
    -------
    SelectionResult

    Raises
    ------
    DatasetError
        Unknown coefficient, or no training/validation manoeuvres
        (:func:`~sysid.identification.datasets.coefficient_data`).
    FeatureError
        An empty or invalid candidate list, or a candidate reading a missing column.
    SelectionError
        Bad ``n_folds``, ``seed``, ``max_terms`` or ``min_improvement``; fewer training
        manoeuvres than folds; non-finite training values (naming the column and the
        number of rows); no candidate that can be fitted.

    Notes
    -----
    Deterministic: the same inputs and seed give the same result, bit for bit.
    """
    n_folds, seed, max_terms, min_improvement = _check_args(n_folds, seed, max_terms,
                                                            min_improvement)
    group, library, X, y, fold_of_row, folds = _prepare(data, coefficient, candidates,
                                                        n_folds, seed, train_points,
                                                        training_data)
    grams = _FoldGrams(X, y, fold_of_row, n_folds)
    exprs = library.expressions
    steps = [_step(0, None, 0, grams.fold_mse([0]), None)]
    trial_mse = {}                       # fold MSEs of the latest trials, by candidate

    def score(chosen, trial):
        # CV MSE of chosen + [j]; None when constant or collinear on a fold
        trial_mse.clear()
        out = []
        for j in trial:
            mse = trial_mse[j] = grams.fold_mse([0] + [s + 1 for s in chosen] + [j + 1])
            out.append(None if mse is None else float(np.mean(mse)))
        return out

    def accept(cv, previous, chosen):
        # the first term always enters: a feature set cannot be empty
        improvement = _relative(previous, cv)
        return not chosen or (improvement > 0 and improvement >= min_improvement)

    def record(step):
        # the fold MSEs the winner was scored with (kept, not recomputed)
        steps.append(_step(len(steps), exprs[step.term], len(steps), trial_mse[step.term],
                           step.previous))

    path = forward_select([j for j in range(len(exprs)) if not grams.constant[j]], score,
                          initial_score=steps[0]["cv_mse"], accept=accept,
                          max_terms=max_terms, on_step=record)
    selected = list(path.selected)
    stop, next_best = path.stop_reason, None
    if stop == "rejected":
        r = path.rejected
        stop = "min_improvement"
        next_best = {"expression": exprs[r.term], "cv_mse": r.score,
                     "improvement": float(_relative(r.previous, r.score))}
    if not selected:
        raise SelectionError(f"{coefficient}: no candidate can be fitted (every one is "
                             "constant or collinear with the intercept on the training "
                             f"rows): {list(exprs)}.")
    return SelectionResult(
        coefficient=coefficient, group=group,
        feature_set=FeatureSet(f"sel_{coefficient}", tuple(exprs[j] for j in selected)),
        steps=tuple(steps), cv_mse=steps[-1]["cv_mse"], n_folds=n_folds, fold_seed=seed,
        candidates=exprs, folds=folds, stop_reason=stop, next_best=next_best,
        constant=tuple(e for e, c in zip(exprs, grams.constant) if c),
        n_train_rows=int(y.size))


def subset_cv_mse(data, coefficient, expressions, n_folds=5, seed=0, train_points=None):
    """Grouped-CV MSE of OLS (with intercept) on a fixed set of expressions.

    The same folds, model and score as :func:`stepwise_select`, e.g. to score a thesis
    feature set on the folds of a selection.

    Parameters
    ----------
    data, coefficient, n_folds, seed, train_points
        As for :func:`stepwise_select`.
    expressions : sequence of str or FeatureSet
        The regressors (the intercept is added).

    Returns
    -------
    dict
        ``cv_mse`` (float, mean over folds of the held-out MSE, target units squared),
        ``cv_mse_sd`` (ddof = 1), ``fold_mse`` (list per fold) and ``folds`` (tuple of
        tuples of held-out manoeuvre names).

    Raises
    ------
    SelectionError
        As for :func:`stepwise_select`, and when the set is constant or collinear on some
        fold's training rows.
    """
    n_folds, seed, _, _ = _check_args(n_folds, seed, 1, 0.0)
    _, library, X, y, fold_of_row, folds = _prepare(data, coefficient, expressions,
                                                    n_folds, seed, train_points)
    grams = _FoldGrams(X, y, fold_of_row, n_folds)
    mse = grams.fold_mse(range(len(library) + 1))
    if mse is None:
        raise SelectionError(f"{coefficient}: the expressions {list(library.expressions)} "
                             "are constant or collinear on some fold's training rows.")
    return {"cv_mse": float(np.mean(mse)), "cv_mse_sd": float(np.std(mse, ddof=1)),
            "fold_mse": [float(v) for v in mse], "folds": folds}
