"""The forward selector shared by the stepwise, MOF and cross-validated selections."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sysid.identification.forward import ForwardPath, Step, forward_select, lstsq_sse

TRUE = (2, 5, 8)                     # the columns y is built from, largest effect first


def _problem(n=500, seed=12, noise=0.05):
    """10 independent N(0, 1) columns; y = 0.7 + 3 x2 - 2 x5 + 1 x8 + noise."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 10))
    y = 0.7 + 3.0 * x[:, 2] - 2.0 * x[:, 5] + 1.0 * x[:, 8] + noise * rng.normal(size=n)
    return x, y


def _sse_of(x, y):
    ones = np.ones((x.shape[0], 1))
    return lambda terms: lstsq_sse(np.column_stack([ones, x[:, list(terms)]]), y)


def _pse_rule(y):
    """Morelli's PSE: accept a change that lowers SSE/N + sigma_max^2 p / N."""
    n = y.size
    s2_max = float(np.mean((y - y.mean()) ** 2))

    def pse(sse, p):
        return sse / n + s2_max * p / n

    def enter(new, current, chosen):
        return pse(new, len(chosen) + 2) < pse(current, len(chosen) + 1)

    def leave(new, current, chosen):
        return pse(new, len(chosen)) < pse(current, len(chosen) + 1)

    return enter, leave


def test_lstsq_sse_is_the_residual_sum_of_squares():
    x, y = _problem(n=50)
    design = np.column_stack([np.ones(50), x[:, :3]])
    theta = np.linalg.solve(design.T @ design, design.T @ y)
    assert_allclose(lstsq_sse(design, y), np.sum((y - design @ theta) ** 2), rtol=1e-10)
    assert isinstance(lstsq_sse(design, y), float)


@pytest.mark.parametrize("seed", [12, 13, 14])
def test_finds_exactly_the_true_columns_in_order(seed):
    x, y = _problem(seed=seed)
    sse_of = _sse_of(x, y)
    enter, _ = _pse_rule(y)
    path = forward_select(range(10), lambda chosen, trial: [sse_of(chosen + [j])
                                                            for j in trial],
                          initial_score=sse_of([]), accept=enter)
    assert isinstance(path, ForwardPath)
    assert path.selected == TRUE                         # largest variance first
    assert [s.term for s in path.steps] == list(TRUE)
    assert [s.action for s in path.steps] == ["entered"] * 3
    assert path.stop_reason == "rejected" and path.rejected.term not in TRUE
    # scores chain: each step's previous is the last score; the final SSE is the noise
    assert path.steps[0].previous == sse_of([])
    assert [s.previous for s in path.steps[1:]] == [s.score for s in path.steps[:-1]]
    assert [s.n_before for s in path.steps] == [0, 1, 2]
    assert_allclose(path.steps[-1].score / y.size, 0.05 ** 2, rtol=0.2)
    # the same path with the backward step (nothing to remove here)
    both = forward_select(range(10), lambda c, t: [sse_of(c + [j]) for j in t],
                          initial_score=sse_of([]), accept=enter,
                          removal_score=lambda c, t: [sse_of([u for u in c if u != j])
                                                      for j in t],
                          accept_removal=_pse_rule(y)[1])
    assert both.selected == TRUE and both.steps == path.steps


def test_batch_scores_with_nan_for_infeasible_and_max_terms():
    x, y = _problem()
    sse_of = _sse_of(x, y)
    seen = []

    def score(chosen, trial):
        seen.append(list(trial))
        # column 2 "cannot be fitted": the best feasible ones enter instead
        return np.array([np.nan if j == 2 else sse_of(chosen + [j]) for j in trial])

    path = forward_select(range(10), score, max_terms=2)
    assert path.selected == (5, 8) and path.stop_reason == "max_terms"
    assert seen[0] == list(range(10)) and seen[1] == [0, 1, 2, 3, 4, 6, 7, 8, 9]
    none_left = forward_select([2], score)
    assert none_left.selected == () and none_left.stop_reason == "no_candidates"
    assert forward_select([], score).stop_reason == "no_candidates"


def test_backward_step_removes_a_term_made_redundant():
    """x2 = x0 + x1 enters first; once x0 and x1 are in, it adds nothing and leaves."""
    rng = np.random.default_rng(3)
    n = 300
    x0, x1 = rng.normal(size=n), rng.normal(size=n)
    x = np.column_stack([x0, x1, x0 + x1 + 0.05 * rng.normal(size=n)])
    y = x0 + 1.2 * x1 + 0.02 * rng.normal(size=n)
    sse_of = _sse_of(x, y)

    def f_in(new, current, chosen):                # partial F > 4 to enter
        return (current - new) / (new / (n - len(chosen) - 2)) > 4.0

    def f_out(new, current, chosen):               # partial F < 4 to leave
        return (new - current) / (current / (n - len(chosen) - 1)) < 4.0

    path = forward_select(range(3), lambda c, t: [sse_of(c + [j]) for j in t],
                          initial_score=sse_of([]), accept=f_in,
                          removal_score=lambda c, t: [sse_of([u for u in c if u != j])
                                                      for j in t],
                          accept_removal=f_out)
    assert [(s.action, s.term) for s in path.steps] == [
        ("entered", 2), ("entered", 1), ("entered", 0), ("removed", 2)]
    assert path.selected == (1, 0) and path.stop_reason == "rejected"
    assert path.rejected.term == 2                 # it would come back, but F is too low


def test_ties_go_to_the_candidate_listed_first():
    flat = lambda chosen, trial: [1.0] * len(trial)              # noqa: E731
    assert forward_select([4, 1, 3], flat, max_terms=2).selected == (4, 1)
    assert forward_select(range(3), flat, max_terms=3).selected == (0, 1, 2)
    # removals too: entries 1, 0, 2 (by score); of the removable 1 and 0 (never the
    # newest, 2) the tie goes to 0, listed first in the pool, though 1 entered first;
    # re-entering 0 would repeat the set {0, 1, 2}: a cycle
    order = []
    path = forward_select([0, 1, 2], lambda c, t: [{1: 0.0, 0: 1.0, 2: 2.0}[j] for j in t],
                          removal_score=lambda c, t: [0.0] * len(t),
                          accept_removal=lambda new, cur, c: len(c) == 3,
                          on_step=lambda s: order.append((s.action, s.term)))
    assert order == [("entered", 1), ("entered", 0), ("entered", 2), ("removed", 0)]
    assert path.stop_reason == "cycle" and path.selected == (1, 2)


def test_max_steps_on_step_and_bad_callbacks():
    calls = []
    path = forward_select(range(5), lambda c, t: [float(-j) for j in t], max_steps=2,
                          on_step=calls.append)
    assert path.selected == (4, 3) and path.stop_reason == "max_steps"
    assert calls == list(path.steps) and all(isinstance(s, Step) for s in calls)
    assert forward_select(range(5), lambda c, t: [0.0] * len(t),
                          max_steps=0).selected == ()
    with pytest.raises(ValueError, match="go together"):
        forward_select(range(3), lambda c, t: [0.0] * len(t),
                       removal_score=lambda c, t: [0.0] * len(t))
    with pytest.raises(ValueError, match="returned 1 scores for 3 trials"):
        forward_select(range(3), lambda c, t: [0.0])
    scores = iter([[1.0, 2.0, None]])
    assert forward_select(range(3), lambda c, t: next(scores), max_terms=1).selected == (0,)
