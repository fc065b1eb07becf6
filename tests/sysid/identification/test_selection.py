"""Stepwise regressor selection scored by grouped cross-validation over training manoeuvres."""

import json

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sysid.identification.crossval import grouped_folds
from sysid.identification.datasets import DatasetError
from sysid.identification.features import FeatureError, FeatureSet
from sysid.identification.selection import (
    CANDIDATES,
    SelectionError,
    SelectionResult,
    stepwise_select,
    subset_cv_mse,
)

NOISE_SD = 0.002
TRUE_TERMS = {"alpha", "alpha**2", "elevator"}


def _frame(seed=0, n_train=12, n_val=3, n_per=200, alpha_range=(-0.3, 0.3)):
    """Synthetic short-period data: ``cm_ref = 0.3 alpha - 2 alpha^2 + 0.05 elevator + e``.

    Every other column of the longitudinal library is random and irrelevant; Mach and
    altitude are nearly constant within a manoeuvre, as in flight test. ``noise`` holds
    ``e`` (N(0, NOISE_SD^2)); it is no candidate.
    """
    rng = np.random.default_rng(seed)
    parts = []
    for i in range(n_train + n_val):
        alpha = rng.uniform(*alpha_range, n_per)
        d = {"test_point": f"sp{i:02d}", "manoeuvre": "short_period",
             "role": "train" if i < n_train else "validation",
             "alpha_rad": alpha, "beta_rad": rng.normal(0.0, 0.02, n_per),
             "elevator_deg": rng.uniform(-5.0, 5.0, n_per),
             "lef_deg": rng.uniform(0.0, 25.0, n_per),
             "qhat": rng.normal(0.0, 0.01, n_per), "q_rps": rng.normal(0.0, 0.2, n_per),
             "mach": rng.uniform(0.3, 0.9) + rng.normal(0.0, 0.005, n_per),
             "alt_ft": rng.uniform(5e3, 4e4) + rng.normal(0.0, 20.0, n_per),
             "noise": NOISE_SD * rng.normal(size=n_per)}
        d["cm_ref"] = 0.3 * alpha - 2.0 * alpha ** 2 + 0.05 * d["elevator_deg"] + d["noise"]
        parts.append(pd.DataFrame(d))
    return pd.concat(parts, ignore_index=True)


@pytest.fixture(scope="module")
def data():
    return _frame()


@pytest.fixture(scope="module")
def result(data):
    return stepwise_select(data, "Cm")


def _direct_fold_mse(data, expressions, folds):
    """Held-out MSE per fold of a plain lstsq refit (no Gram matrices, no scaling)."""
    train = data[data.role == "train"]
    fs = FeatureSet("direct", expressions)
    out = []
    for held in folds:
        h = train.test_point.isin(held).to_numpy()
        X = np.column_stack([np.ones(len(train)), fs.evaluate(train)])
        y = train.cm_ref.to_numpy()
        b, *_ = np.linalg.lstsq(X[~h], y[~h], rcond=None)
        out.append(np.mean((y[h] - X[h] @ b) ** 2))
    return np.array(out)


# --- 1. the analytic case -------------------------------------------------------------

def test_recovers_the_true_terms_and_stops(data, result):
    # alpha is symmetric about 0 here, so alpha and alpha**2 are uncorrelated and the
    # greedy order is unambiguous: elevator (largest contribution, variance 0.0208),
    # then alpha**2 (0.0064), then alpha (0.0027).
    assert isinstance(result, SelectionResult)
    assert result.coefficient == "Cm" and result.group == "longitudinal"
    assert result.candidates == CANDIDATES["longitudinal"]
    assert result.feature_set.name == "sel_Cm"
    assert set(result.selected[:3]) == TRUE_TERMS
    assert result.selected[:3] == ("elevator", "alpha**2", "alpha")
    assert len(result.selected) <= 5
    assert not {"mach", "alt", "mach*alpha", "elevator*mach", "q"} & set(result.selected)
    assert result.stop_reason == "min_improvement"
    assert result.next_best["improvement"] < 0.01
    # baseline step 0 and bookkeeping
    s0 = result.steps[0]
    assert s0["step"] == 0 and s0["added"] is None and s0["n_terms"] == 0
    assert s0["improvement"] is None
    assert [s["step"] for s in result.steps] == list(range(len(result.selected) + 1))
    assert [s["added"] for s in result.steps[1:]] == list(result.selected)
    cv = np.array([s["cv_mse"] for s in result.steps])
    assert np.all(np.diff(cv) < 0)
    assert_allclose([s["improvement"] for s in result.steps[1:]], 1 - cv[1:] / cv[:-1],
                    rtol=1e-12)
    assert all(s["improvement"] >= 0.01 for s in result.steps[1:])
    assert_allclose([np.mean(s["fold_mse"]) for s in result.steps], cv, rtol=1e-14)
    assert_allclose([np.std(s["fold_mse"], ddof=1) for s in result.steps],
                    [s["cv_mse_sd"] for s in result.steps], rtol=1e-14)
    assert result.cv_mse == result.steps[-1]["cv_mse"]
    # The right model leaves only the noise: within 10 % of its variance (the sample
    # variance of 2400 draws has a 3 % standard deviation), and within 1 % of the
    # realised held-out noise power (the parameter error adds ~p/n = 0.2 %).
    assert_allclose(result.cv_mse, NOISE_SD ** 2, rtol=0.10)
    train = data[data.role == "train"]
    realised = np.mean([np.mean(train.noise[train.test_point.isin(f)] ** 2)
                        for f in result.folds])
    assert_allclose(result.cv_mse, realised, rtol=0.01)
    assert result.n_train_rows == len(train)


def test_correlated_powers_still_reach_the_noise():
    """On a positive alpha range the powers of alpha are strongly correlated and the
    greedy forward search may take another power first (it cannot remove terms), but the
    true terms all enter and the CV MSE reaches the noise."""
    r = stepwise_select(_frame(alpha_range=(0.02, 0.3)), "Cm")
    assert TRUE_TERMS <= set(r.selected) and len(r.selected) <= 5
    assert r.selected[0] == "elevator"
    assert_allclose(r.cv_mse, NOISE_SD ** 2, rtol=0.10)


# --- 2. the validation manoeuvres are never read ---------------------------------------

def test_poisoned_validation_gives_identical_result(data, result):
    bad = data.copy()
    val = (bad.role == "validation").to_numpy()
    numeric = [c for c in bad.columns if c not in ("test_point", "manoeuvre", "role")]
    for i, c in enumerate(numeric):
        bad.loc[val, c] = np.nan if i % 2 else 1e300
    assert bad.loc[val, "cm_ref"].isna().all() or (bad.loc[val, "cm_ref"] == 1e300).all()
    poisoned = stepwise_select(bad, "Cm")
    assert poisoned == result
    assert poisoned.to_dict() == result.to_dict()
    assert ([s["cv_mse"] for s in poisoned.steps] == [s["cv_mse"] for s in result.steps])


# --- 3. the folds ------------------------------------------------------------------------

def test_folds_partition_the_training_manoeuvres(data, result):
    train_names = set(data.test_point[data.role == "train"])
    val_names = set(data.test_point[data.role == "validation"])
    held = [n for f in result.folds for n in f]
    assert len(result.folds) == result.n_folds == 5
    assert sorted(held) == sorted(train_names)          # each held out exactly once
    assert not set(held) & val_names
    for f in result.folds:
        assert set(f).isdisjoint(train_names - set(f)) and f   # never on both sides
    assert [list(f) for f in result.folds] == grouped_folds(sorted(train_names), 5, 0)
    # the folds reported are the folds used: a direct refit on them gives the steps' MSEs
    direct = _direct_fold_mse(data, result.selected, result.folds)
    assert_allclose(result.steps[-1]["fold_mse"], direct, rtol=1e-8)


# --- 4. the Gram-matrix shortcut equals a direct refit ------------------------------------

def test_gram_cv_equals_direct_lstsq(data, result):
    for m in range(1, len(result.selected) + 1):
        direct = _direct_fold_mse(data, result.selected[:m], result.folds)
        assert_allclose(result.steps[m]["fold_mse"], direct, rtol=1e-8)
    train = data[data.role == "train"]
    base = [np.mean((train.cm_ref[train.test_point.isin(f)]
                     - train.cm_ref[~train.test_point.isin(f)].mean()) ** 2)
            for f in result.folds]
    assert_allclose(result.steps[0]["fold_mse"], base, rtol=1e-10)
    # an ill-conditioned subset (four powers of a positive alpha, decoys), other folds
    pos = _frame(seed=3, alpha_range=(0.02, 0.3))
    exprs = ("alpha", "alpha**2", "alpha**3", "alpha**4", "elevator", "mach", "alt")
    got = subset_cv_mse(pos, "Cm", exprs, n_folds=4, seed=7)
    direct = _direct_fold_mse(pos, exprs, got["folds"])
    assert_allclose(got["fold_mse"], direct, rtol=1e-8)
    assert_allclose(got["cv_mse"], direct.mean(), rtol=1e-8)


# --- 5. bad inputs --------------------------------------------------------------------------

def test_non_finite_training_values_are_named(data):
    bad = data.copy()
    rows = np.flatnonzero((bad.role == "train").to_numpy())[[3, 50, 700]]
    bad.loc[rows, "alpha_rad"] = [np.nan, np.inf, np.nan]
    with pytest.raises(SelectionError, match=r"'alpha_rad' has 3 non-finite"):
        stepwise_select(bad, "Cm")
    bad = data.copy()
    bad.loc[rows[:1], "cm_ref"] = np.nan
    with pytest.raises(SelectionError, match=r"target column 'cm_ref' has 1 non-finite"):
        stepwise_select(bad, "Cm")
    with pytest.raises(SelectionError, match=r"candidate 'log\(alpha\)' is non-finite"):
        stepwise_select(data, "Cm", candidates=["alpha", "log(alpha)"])


def test_bad_arguments(data):
    with pytest.raises(SelectionError, match="needs at least 13 training manoeuvres"):
        stepwise_select(data, "Cm", n_folds=13)
    with pytest.raises(SelectionError, match="needs at least 6"):
        stepwise_select(data, "Cm", n_folds=6, train_points=["sp00", "sp01", "sp02"])
    for kw in ({"n_folds": 1}, {"n_folds": True}, {"n_folds": 2.5}, {"max_terms": 0},
               {"seed": -1}, {"seed": 1.5}, {"min_improvement": -0.1},
               {"min_improvement": 1.0}, {"min_improvement": np.nan},
               {"min_improvement": "0.1"}):
        with pytest.raises(SelectionError, match=next(iter(kw))):
            stepwise_select(data, "Cm", **kw)
    with pytest.raises(DatasetError, match="unknown coefficient"):
        stepwise_select(data, "Cq")
    with pytest.raises(DatasetError, match="unknown coefficient"):
        stepwise_select(data, ["Cm"])
    with pytest.raises(FeatureError, match="empty"):
        stepwise_select(data, "Cm", candidates=[])
    with pytest.raises(FeatureError, match="single string"):
        stepwise_select(data, "Cm", candidates="alpha")
    with pytest.raises(FeatureError, match="duplicate"):
        stepwise_select(data, "Cm", candidates=["alpha", "alpha_rad"])
    with pytest.raises(FeatureError, match="unknown name 'gamma_rad'"):
        stepwise_select(data, "Cm", candidates=["alpha", "gamma_rad"])
    with pytest.raises(FeatureError, match="not allowed"):
        stepwise_select(data, "Cm", candidates=["alpha.real"])
    with pytest.raises(SelectionError, match="no candidate can be fitted"):
        stepwise_select(data, "Cm", candidates=["0*alpha", "mach - mach"])
    with pytest.raises(SelectionError, match="collinear"):
        subset_cv_mse(data, "Cm", ["alpha", "2*alpha"])
    with pytest.raises(SelectionError, match="collinear"):   # equal only up to rounding
        subset_cv_mse(data, "Cm", ["alpha", "elevator", "2*alpha + 1"])


def test_constant_and_collinear_candidates_are_skipped(data):
    r = stepwise_select(data, "Cm", candidates=["alpha", "2*alpha + 1", "elevator",
                                                "0*mach", "alpha**2"])
    assert r.constant == ("0*mach",)
    assert set(r.selected) in ({"alpha", "elevator", "alpha**2"},
                               {"2*alpha + 1", "elevator", "alpha**2"})
    assert_allclose(r.cv_mse, NOISE_SD ** 2, rtol=0.10)


def test_stopping_rules(data, result):
    one = stepwise_select(data, "Cm", max_terms=1)
    assert one.selected == ("elevator",) and one.stop_reason == "max_terms"
    assert one.steps == result.steps[:2]
    few = stepwise_select(data, "Cm", candidates=["elevator", "mach"], min_improvement=0.0)
    assert few.stop_reason in ("no_candidates", "min_improvement")
    assert few.selected[0] == "elevator" and len(few.selected) <= 2


# --- 6. determinism and serialisation ----------------------------------------------------------

def test_deterministic_and_json_ready(data, result):
    again = stepwise_select(data.copy(), "Cm")
    assert again == result and again.to_dict() == result.to_dict()
    d = json.loads(json.dumps(result.to_dict()))
    assert d == result.to_dict()
    assert FeatureSet.from_dict(d["feature_set"]) == result.feature_set
    assert d["steps"][0]["improvement"] is None and d["fold_seed"] == 0
    other = stepwise_select(data, "Cm", seed=1)
    assert other.folds != result.folds and other.fold_seed == 1
    assert set(other.selected[:3]) == TRUE_TERMS


def test_candidate_libraries_are_valid_and_hold_decoys():
    for group, exprs in CANDIDATES.items():
        assert isinstance(exprs, tuple)
        FeatureSet(group, exprs)                          # parses, no duplicates
        assert {"mach", "alt"} <= set(exprs)
    assert {"qhat", "q"} <= set(CANDIDATES["longitudinal"])
    assert {"phat", "rhat", "p", "r"} <= set(CANDIDATES["lateral"])
    with pytest.raises(TypeError):
        CANDIDATES["longitudinal"] = ()
    assert_array_equal(sorted(CANDIDATES), ["lateral", "longitudinal"])
