"""Greedy forward selection of terms, with SIDPAC's optional backward-elimination step.

The one selection loop of the classical models; what is scored and when to stop belong
to the caller, through callbacks:

* :class:`~sysid.identification.baselines.StepwiseRegressor` scores a subset by its
  least-squares residual sum of squares (:func:`lstsq_sse`) and accepts an entry or a
  removal by partial F or by the predicted squared error; it uses the backward step;
* :class:`~sysid.identification.baselines.MOFRegressor` scores a candidate by the change
  of the squared fit error when its orthogonalised function enters (vectorised over the
  candidates), accepts every entry up to ``max_terms`` and keeps the prefix of the path
  with the smallest PSE afterwards;
* :func:`~sysid.identification.selection.stepwise_select` scores a subset by its grouped
  cross-validated MSE and stops when the relative improvement is too small.

Ordinary least squares on all the terms (:class:`~sysid.identification.baselines.
OLSRegressor`) is the trivial case with nothing to select.

The loop, one step at a time (at most ``max_steps`` steps):

1. with a backward step: score the model without each of its terms except the one that
   entered last (SIDPAC never removes the newest term, else it could leave at once); the
   lowest score's term leaves if ``accept_removal`` says so, and the step is done;
2. stop (``"max_terms"``) when the model holds ``max_terms`` terms;
3. score the model with each remaining candidate; stop (``"no_candidates"``) when none
   is left or none can be fitted (a score of NaN or None);
4. the lowest-scored candidate enters if ``accept`` says so; else stop (``"rejected"``,
   the refused candidate is kept as :attr:`ForwardPath.rejected`);
5. stop (``"cycle"``) instead of making a step that would give a set of terms seen
   before (possible only with the backward step).

Ties between equal scores go to the candidate listed first in ``candidates`` (so, with
``candidates = range(m)``, to the smallest index), for entries and removals alike.

No I/O; nothing here depends on what the scores mean, except that lower is better.
"""

from dataclasses import dataclass

import numpy as np

__all__ = ["ForwardPath", "Step", "forward_select", "lstsq_sse"]

def lstsq_sse(design, y):
    """Residual sum of squares of the least-squares fit of ``y`` on ``design``.

    Parameters
    ----------
    design : numpy.ndarray, shape (n, p)
        Regressor matrix (a column of ones for the constant, if wanted, included).
    y : numpy.ndarray, shape (n,)
        Target, in its own units.

    Returns
    -------
    float
        ``||y - design @ theta||^2`` (units of ``y`` squared) with ``theta`` the
        minimum-norm least-squares solution (:func:`numpy.linalg.lstsq`).
    """
    theta, *_ = np.linalg.lstsq(design, y, rcond=None)
    r = y - design @ theta
    return float(r @ r)


@dataclass(frozen=True)
class Step:
    """One step of a selection path.

    Attributes
    ----------
    action : str
        ``"entered"`` or ``"removed"``.
    term : int
        The candidate that entered or left.
    score : float
        Its score: that of the model after the step, as returned by the callback.
    previous : float or None
        Score of the model before the step (``initial_score`` for the first step).
    n_before : int
        Terms in the model before the step.
    """

    action: str
    term: int
    score: float
    previous: float | None
    n_before: int


@dataclass(frozen=True)
class ForwardPath:
    """Outcome of :func:`forward_select`.

    Attributes
    ----------
    selected : tuple of int
        The terms of the final model, in order of entry.
    steps : tuple of Step
        Every step made, in order.
    stop_reason : str
        ``"max_terms"``, ``"no_candidates"``, ``"rejected"``, ``"cycle"`` or
        ``"max_steps"``.
    rejected : Step or None
        With ``stop_reason == "rejected"``: the best candidate, which ``accept``
        refused (``action`` ``"entered"``; not in :attr:`steps`); else None.
    """

    selected: tuple
    steps: tuple
    stop_reason: str
    rejected: Step | None = None


def _best(scores, trial):
    """Index into ``trial`` of the lowest score that is not NaN/None, or None.

    ``np.argmin`` returns the first of equal minima, so ties go to the earlier trial.
    """
    s = np.array([np.nan if v is None else v for v in scores], dtype=float)
    if s.shape != (len(trial),):
        raise ValueError(f"a score callback returned {s.shape[0] if s.ndim else 'a scalar'}"
                         f" scores for {len(trial)} trials.")
    ok = np.flatnonzero(~np.isnan(s))
    if not ok.size:
        return None, None
    i = int(ok[np.argmin(s[ok])])
    return i, float(s[i])


def forward_select(candidates, score, *, initial_score=None, accept=None, max_terms=None,
                   removal_score=None, accept_removal=None, max_steps=None, on_step=None):
    """Greedy forward selection, optionally with a backward step before each entry.

    Parameters
    ----------
    candidates : sequence of int
        The pool of candidate terms (e.g. column indices), in the order that breaks ties.
    score : callable ``(chosen, trial) -> sequence of float``
        Scores of the model ``chosen + [j]`` for each ``j`` of ``trial`` (lists of
        terms; ``chosen`` in order of entry), lower is better; NaN or None for a trial
        that cannot be fitted. Only scores of one call are compared with each other.
    initial_score : float, optional
        Score of the starting model (no terms), passed to the rules as the current
        score of the first step.
    accept : callable ``(new, current, chosen) -> bool``, optional
        Entry rule: whether the best trial, scored ``new``, enters the model ``chosen``
        scored ``current`` (the score of the last step, or ``initial_score``). Default:
        every entry is accepted.
    max_terms : int, optional
        Most terms in the model (default: no limit but the pool).
    removal_score : callable ``(chosen, trial) -> sequence of float``, optional
        The backward step: scores of ``chosen`` without each ``j`` of ``trial``. With
        ``accept_removal``; None (default) for forward selection only.
    accept_removal : callable ``(new, current, chosen) -> bool``, optional
        Removal rule, as ``accept`` for the best removal.
    max_steps : int, optional
        Most steps (entries plus removals; default: no limit).
    on_step : callable ``(step) -> None``, optional
        Called with each :class:`Step` once it is made (before the next scoring), e.g.
        to update a caller's state that the next scores depend on, or to keep what the
        callback computed for the term that won.

    Returns
    -------
    ForwardPath

    Raises
    ------
    ValueError
        Only one of ``removal_score`` and ``accept_removal`` given, or a callback
        returning the wrong number of scores.
    """
    if (removal_score is None) != (accept_removal is None):
        raise ValueError("removal_score and accept_removal go together (the backward "
                         "step needs both).")
    pool = list(candidates)
    rank = {j: r for r, j in enumerate(pool)}
    chosen, steps, seen = [], [], {frozenset()}
    current = initial_score
    stop, rejected = "max_steps", None
    while max_steps is None or len(steps) < max_steps:
        step = None
        if removal_score is not None and len(chosen) > 1:
            # never the newest term; ties to the term listed first in ``candidates``
            trial = sorted(chosen[:-1], key=rank.__getitem__)
            i, new = _best(removal_score(list(chosen), trial), trial)
            if i is not None and accept_removal(new, current, list(chosen)):
                step = Step("removed", trial[i], new, current, len(chosen))
        if step is None:
            if max_terms is not None and len(chosen) >= max_terms:
                stop = "max_terms"
                break
            trial = [j for j in pool if j not in chosen]
            i, new = _best(score(list(chosen), trial), trial) if trial else (None, None)
            if i is None:
                stop = "no_candidates"
                break
            step = Step("entered", trial[i], new, current, len(chosen))
            if accept is not None and not accept(new, current, list(chosen)):
                stop, rejected = "rejected", step
                break
        after = ([t for t in chosen if t != step.term] if step.action == "removed"
                 else chosen + [step.term])
        key = frozenset(after)
        if key in seen:
            stop = "cycle"
            break
        seen.add(key)
        chosen, current = after, step.score
        steps.append(step)
        if on_step is not None:
            on_step(step)
    return ForwardPath(tuple(chosen), tuple(steps), stop, rejected)
