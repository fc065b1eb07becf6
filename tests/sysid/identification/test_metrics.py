"""Metrics: hand-computed values, special cases, bad input, per-group scores."""

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from sysid.errors import SysidError
from sysid.identification.metrics import (
    METRICS,
    MetricError,
    mae,
    mse,
    nrmse,
    r2,
    rmse,
    score,
    score_groups,
    theil_u,
)

Y = np.array([1.0, 2.0, 3.0, 4.0])
YH = np.array([1.0, 3.0, 2.0, 6.0])   # errors 0, 1, -1, 2


def test_hand_computed_values():
    assert_allclose(mse(Y, YH), 6.0 / 4.0, rtol=1e-15, atol=0)
    assert_allclose(mae(Y, YH), 4.0 / 4.0, rtol=1e-15, atol=0)
    assert_allclose(rmse(Y, YH), np.sqrt(1.5), rtol=1e-15, atol=0)
    # SS_res = 6, SS_tot = 2.25 + 0.25 + 0.25 + 2.25 = 5
    assert_allclose(r2(Y, YH), 1.0 - 6.0 / 5.0, rtol=1e-14, atol=0)
    # mean(y^2) = 30/4, mean(yhat^2) = 50/4
    assert_allclose(theil_u(Y, YH), np.sqrt(1.5) / (np.sqrt(7.5) + np.sqrt(12.5)),
                    rtol=1e-14, atol=0)
    assert_allclose(nrmse(Y, YH), np.sqrt(1.5) / 3.0, rtol=1e-15, atol=0)


def test_accepts_lists_series_and_ints():
    assert_allclose(mse([0, 0, 0], pd.Series([1, 2, 3])), 14.0 / 3.0, rtol=1e-15, atol=0)
    assert_allclose(mae([5], [2]), 3.0, rtol=0, atol=0)


def test_perfect_prediction():
    y = np.sin(np.linspace(0.0, 3.0, 50))
    s = score(y, y.copy())
    assert s == {"mse": 0.0, "mae": 0.0, "rmse": 0.0, "r2": 1.0, "theil_u": 0.0,
                 "nrmse": 0.0}


def test_theil_u_special_cases():
    y = np.array([0.3, -1.2, 2.5, 0.0, 4.0])
    assert_allclose(theil_u(y, y), 0.0, rtol=0, atol=0)
    assert_allclose(theil_u(y, -y), 1.0, rtol=1e-15, atol=0)
    assert_allclose(theil_u(y, np.zeros_like(y)), 1.0, rtol=1e-15, atol=0)
    assert np.isnan(theil_u(np.zeros(3), np.zeros(3)))
    rng = np.random.default_rng(0)
    u = theil_u(rng.normal(size=100), rng.normal(size=100))
    assert 0.0 <= u <= 1.0


def test_r2_constant_truth():
    c = np.full(4, 0.1)
    assert r2(c, c) == 1.0
    assert np.isnan(r2(c, c + 1e-3))
    assert_allclose(r2(Y, np.full(4, Y.mean())), 0.0, rtol=0, atol=1e-15)


def test_nrmse_zero_range():
    assert np.isnan(nrmse(np.full(3, 2.0), np.array([1.0, 2.0, 3.0])))
    assert np.isnan(nrmse([7.0], [7.0]))


def test_score_is_all_metrics_as_floats():
    s = score(Y, YH)
    assert list(s) == list(METRICS) == ["mse", "mae", "rmse", "r2", "theil_u", "nrmse"]
    for name, value in s.items():
        assert type(value) is float
        assert_allclose(value, METRICS[name](Y, YH), rtol=0, atol=0)


@pytest.mark.parametrize("y_true,y_pred,match", [
    ([1.0, np.nan], [1.0, 2.0], "y_true.*non-finite"),
    ([1.0, 2.0], [1.0, np.inf], "y_pred.*non-finite"),
    ([1.0, 2.0], [1.0, 2.0, 3.0], "length"),
    ([], [], "empty"),
    ([[1.0, 2.0]], [[1.0, 2.0]], "1-D"),
    (3.0, 3.0, "1-D"),
    (["a", "b"], [1.0, 2.0], "numeric"),
])
def test_bad_input(y_true, y_pred, match):
    for f in [*METRICS.values(), score]:
        with pytest.raises(MetricError, match=match):
            f(y_true, y_pred)


def test_metric_error_class():
    assert issubclass(MetricError, SysidError) and issubclass(MetricError, ValueError)


def _two_group_frame():
    rng = np.random.default_rng(42)
    n = 40
    df = pd.DataFrame({
        "test_point": np.repeat(["tp_b", "tp_a"], n // 2),
        "region": pd.Categorical(np.tile(["low", "high"], n // 2),
                                 categories=["low", "high", "unused"]),
        "cm": rng.normal(size=n),
    })
    df["cm_hat"] = df["cm"] + 0.1 * rng.normal(size=n)
    df.index = rng.permutation(n) + 100     # groupby must not depend on the index
    return df


def test_score_groups_matches_per_group_calls():
    df = _two_group_frame()
    out = score_groups(df, "cm", "cm_hat", "test_point")
    assert list(out.index) == ["tp_a", "tp_b"]
    assert list(out.columns) == ["n_samples", *METRICS]
    for key, grp in df.groupby("test_point"):
        expected = score(grp["cm"], grp["cm_hat"])
        assert out.loc[key, "n_samples"] == len(grp)
        for name, value in expected.items():
            assert_allclose(out.loc[key, name], value, rtol=1e-12, atol=1e-15,
                            err_msg=f"{key} {name}")


def test_score_groups_several_keys_and_categories():
    df = _two_group_frame()
    out = score_groups(df, "cm", "cm_hat", ["test_point", "region"])
    assert len(out) == 4 and out.index.names == ["test_point", "region"]
    assert out["n_samples"].sum() == len(df)
    for (tp, reg), grp in df.groupby(["test_point", "region"], observed=True):
        for name, value in score(grp["cm"], grp["cm_hat"]).items():
            assert_allclose(out.loc[(tp, reg), name], value, rtol=1e-12, atol=1e-15)
    by_region = score_groups(df, "cm", "cm_hat", "region")
    assert list(by_region.index) == ["low", "high"]      # unused category left out


def test_score_groups_special_cases():
    df = pd.DataFrame({"g": ["a", "a", "b", "b"], "y": [1.0, 1.0, 0.0, 0.0],
                       "yh": [1.0, 1.0, 0.0, 0.0]})
    out = score_groups(df, "y", "yh", "g")
    assert out.loc["a", "r2"] == 1.0 and np.isnan(out.loc["a", "nrmse"])
    assert out.loc["a", "theil_u"] == 0.0 and np.isnan(out.loc["b", "theil_u"])
    df.loc[1, "yh"] = 2.0
    out = score_groups(df, "y", "yh", "g")
    assert np.isnan(out.loc["a", "r2"]) and np.isnan(r2([1.0, 1.0], [1.0, 2.0]))


def test_score_groups_bad_input():
    df = _two_group_frame()
    with pytest.raises(MetricError, match="missing_col"):
        score_groups(df, "cm", "cm_hat", "missing_col")
    with pytest.raises(MetricError, match="nope"):
        score_groups(df, "nope", "cm_hat", "test_point")
    with pytest.raises(MetricError, match="grouping"):
        score_groups(df, "cm", "cm_hat", [])
    with pytest.raises(MetricError, match="empty"):
        score_groups(df.iloc[:0], "cm", "cm_hat", "test_point")
    bad = df.copy()
    bad.iloc[3, bad.columns.get_loc("cm_hat")] = np.nan
    with pytest.raises(MetricError, match="non-finite"):
        score_groups(bad, "cm", "cm_hat", "test_point")
    with pytest.raises(MetricError, match="DataFrame"):
        score_groups(df.to_dict("list"), "cm", "cm_hat", "test_point")
