"""Classical baselines: OLS, stepwise regression and multivariate orthogonal functions."""

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("statsmodels")
pytest.importorskip("sklearn")

from sysid.errors import SysidError  # noqa: E402
from sysid.identification.baselines import (  # noqa: E402
    MOFRegressor,
    OLSRegressor,
    StepwiseRegressor,
    predicted_squared_error,
)
from sysid.identification.features import FeatureError, custom  # noqa: E402
from sysid.identification.metrics import METRICS  # noqa: E402
from sysid.identification.regressor import ModelError  # noqa: E402

AB = custom("ab", ("a", "b"))


def _linear(n=200, noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=n), rng.uniform(-2, 2, size=n)
    y = 1.5 + 2 * a - 3 * b + noise * rng.normal(size=n)
    return pd.DataFrame({"a": a, "b": b, "y": y})


def test_ols_recovers_exact_parameters():
    df = _linear()
    m = OLSRegressor(AB, "y").fit(df)
    assert_allclose(m.intercept_, 1.5, atol=1e-10)
    assert_allclose(m.coef_, [2.0, -3.0], atol=1e-10)
    assert m.n_params_ == 3 and m.terms_ == ("a", "b")
    assert m.fit_time_s_ >= 0
    assert_allclose(m.score(df), 1.0, atol=1e-12)


def test_ols_intervals_and_textbook_standard_errors():
    df = _linear(n=300, noise=0.1, seed=3)
    m = OLSRegressor(AB, "y").fit(df)
    truth = np.array([1.5, 2.0, -3.0])
    assert m.conf_int_.shape == (3, 2) and m.stderr_.shape == (3,)
    assert np.all((m.conf_int_[:, 0] < truth) & (truth < m.conf_int_[:, 1]))
    x = np.column_stack([np.ones(len(df)), df[["a", "b"]].to_numpy()])
    theta = np.linalg.solve(x.T @ x, x.T @ df["y"].to_numpy())
    resid = df["y"].to_numpy() - x @ theta
    s2 = resid @ resid / (len(df) - 3)
    assert_allclose(m.stderr_, np.sqrt(np.diag(s2 * np.linalg.inv(x.T @ x))), rtol=1e-10)
    assert "const" in m.summary_ and "a" in m.summary_


def test_ols_intervals_cover_the_truth_95_percent_of_the_time():
    truth = np.array([1.5, 2.0, -3.0])
    ci = np.array([OLSRegressor(AB, "y").fit(_linear(n=40, noise=0.3, seed=100 + s))
                   .conf_int_ for s in range(300)])                # (300, 3, 2)
    inside = (ci[:, :, 0] < truth) & (truth < ci[:, :, 1])
    # binomial(300, 0.95): standard deviation 1.3 %, so 0.90..0.99 is over 3.5 sigma wide
    assert np.all((inside.mean(axis=0) > 0.90) & (inside.mean(axis=0) < 0.99))


def _distractors(n=400, seed=2):
    rng = np.random.default_rng(seed)
    cols = {f"x{j}": rng.normal(size=n) for j in range(11)}
    y = (0.5 + 2.0 * cols["x1"] - 1.0 * cols["x4"] + 0.8 * cols["x7"]
         + 0.1 * rng.normal(size=n))
    return pd.DataFrame({**cols, "y": y}), custom("x11", tuple(cols))


# With F-to-enter 4 each null distractor passes with probability ~0.05, so with 8 of them
# one slips in about a third of the time (25 of 40 seeds were clean); F = 12 (p ~ 6e-4
# per distractor) selected exactly the true terms for 100 of 100 seeds, PSE for 40 of 40.
@pytest.mark.parametrize("kw", [{"criterion": "pse"},
                                {"criterion": "f", "f_in": 12.0, "f_out": 12.0}])
def test_stepwise_selects_the_true_terms(kw):
    df, fs = _distractors()
    m = StepwiseRegressor(fs, "y", **kw).fit(df)
    assert set(m.selected_) == {"x1", "x4", "x7"}
    assert m.selected_[0] == "x1"                      # the largest effect enters first
    assert m.n_params_ == 4
    assert_allclose(m.coef_[[1, 4, 7]], [2.0, -1.0, 0.8], atol=0.03)
    assert np.count_nonzero(m.coef_) == 3
    assert m.stderr_.shape == (4,) and m.conf_int_.shape == (4, 2)
    assert [h["action"] for h in m.history_] == ["entered"] * 3
    assert all(np.diff([h["r2"] for h in m.history_]) > 0)


def test_stepwise_removes_a_term_made_redundant():
    """x2 = x0 + x1 alone explains most; once x0 and x1 are in, x2 adds nothing."""
    rng = np.random.default_rng(3)
    n = 300
    x0, x1 = rng.normal(size=n), rng.normal(size=n)
    x2 = x0 + x1 + 0.05 * rng.normal(size=n)
    y = x0 + 1.2 * x1 + 0.02 * rng.normal(size=n)
    df = pd.DataFrame({"x0": x0, "x1": x1, "x2": x2, "y": y})
    m = StepwiseRegressor(custom("t", ("x0", "x1", "x2")), "y", criterion="f").fit(df)
    assert set(m.selected_) == {"x0", "x1"}
    assert "removed" in [h["action"] for h in m.history_]


def _poly(n=500, seed=4, noise=0.0):
    rng = np.random.default_rng(seed)
    x, z = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    y = 0.2 + 1.5 * x - 0.7 * x ** 2 + 0.3 * x * z + noise * rng.normal(size=n)
    return pd.DataFrame({"x": x, "z": z, "y": y})


def test_mof_reproduces_a_known_polynomial():
    df = _poly()
    m = MOFRegressor(custom("xz", ("x", "z")), "y", max_degree=3).fit(df)
    assert m.terms_[:5] == ("x", "z", "x^2", "x*z", "z^2")
    assert set(m.selected_) == {"x", "x^2", "x*z"}
    truth = dict.fromkeys(m.terms_, 0.0) | {"x": 1.5, "x^2": -0.7, "x*z": 0.3}
    assert_allclose(m.intercept_, 0.2, atol=1e-10)
    assert_allclose(m.coef_, [truth[t] for t in m.terms_], atol=1e-10)
    assert m.n_params_ == 4 and len(m.terms_) == 9
    assert m.history_[0]["term"] == "x" and m.fit_time_s_ >= 0


def test_mof_with_noise_matches_least_squares_on_the_selected_terms():
    df = _poly(noise=0.01, seed=5)
    m = MOFRegressor(custom("xz", ("x", "z")), "y", max_degree=3).fit(df)
    assert set(m.selected_) == {"x", "x^2", "x*z"}
    x = np.column_stack([np.ones(len(df)), m.design_matrix(df)[:, [m.terms_.index(t)
                                                                    for t in m.selected_]]])
    theta, *_ = np.linalg.lstsq(x, df["y"].to_numpy(), rcond=None)
    got = np.r_[m.intercept_, [m.coef_[m.terms_.index(t)] for t in m.selected_]]
    assert_allclose(got, theta, rtol=1e-9, atol=1e-12)
    assert_allclose(m.intercept_, 0.2, atol=5e-3)
    # the kept prefix has the smallest PSE of the path
    pses = [h["pse"] for h in m.history_]
    assert min(pses) == pses[m.n_params_ - 2]


def test_mof_variables_and_compound_names():
    df = _poly()
    df["w"] = 0.0 * df["x"] + 1.0
    fs = custom("xzw", ("x", "z", "x*w"))
    m = MOFRegressor(fs, "y", max_degree=2, variables=["x*w", "z"]).fit(df)
    assert m.terms_ == ("(x*w)", "z", "(x*w)^2", "(x*w)*z", "z^2")
    assert set(m.selected_) == {"(x*w)", "(x*w)^2", "(x*w)*z"}


@pytest.mark.parametrize("make", [
    lambda: OLSRegressor(AB, "y"),
    lambda: StepwiseRegressor(AB, "y", criterion="f"),
    lambda: StepwiseRegressor(AB, "y"),
    lambda: MOFRegressor(AB, "y", max_degree=2),
])
def test_predict_is_design_matrix_times_coef(make):
    df = _linear(n=100, noise=0.05, seed=6)
    m = make().fit(df)
    assert_allclose(m.predict(df), m.intercept_ + m.design_matrix(df) @ m.coef_)
    assert m.predict(df).shape == (100,)
    ev = m.evaluate(df)
    assert list(ev) == list(METRICS) and ev["r2"] == m.score(df)
    assert m.n_params_ == 1 + np.count_nonzero(m.coef_)


def test_predicted_squared_error_formula():
    z = np.array([1.0, 2.0, 4.0, 5.0])
    y = np.array([1.5, 2.0, 3.5, 5.0])
    assert_allclose(predicted_squared_error(z, y, 2), 0.125 + 2.5 * 2 / 4)


def test_bad_inputs_raise_clear_errors():
    df = _linear(n=20)
    with pytest.raises(ModelError, match="target column 'nope'"):
        OLSRegressor(AB, "nope").fit(df)
    with pytest.raises(FeatureError, match="unknown name 'b'"):
        OLSRegressor(AB, "y").fit(df.drop(columns="b"))
    bad = df.copy()
    bad.loc[3, "a"] = np.nan
    with pytest.raises(ModelError, match=r"NaN/inf .* features \['a'\]"):
        StepwiseRegressor(AB, "y").fit(bad)
    bad = df.copy()
    bad.loc[[2, 5], "y"] = np.inf
    with pytest.raises(ModelError, match="'y' has 2 NaN/inf"):
        MOFRegressor(AB, "y").fit(bad)
    with pytest.raises(ModelError, match="needs at least 4 samples, got 3"):
        OLSRegressor(AB, "y").fit(df.iloc[:3])
    with pytest.raises(ModelError, match="at least 3 samples"):
        StepwiseRegressor(AB, "y").fit(df.iloc[:2])
    df["c"] = 2 * df["a"]
    with pytest.raises(ModelError, match="linearly dependent"):
        OLSRegressor(custom("abc", ("a", "b", "c")), "y").fit(df)
    with pytest.raises(ModelError, match="criterion must be"):
        StepwiseRegressor(AB, "y", criterion="aic").fit(df)
    with pytest.raises(ModelError, match="f_out"):
        StepwiseRegressor(AB, "y", criterion="f", f_in=2.0, f_out=5.0).fit(df)
    with pytest.raises(ModelError, match="max_degree"):
        MOFRegressor(AB, "y", max_degree=0).fit(df)
    with pytest.raises(ModelError, match=r"variables \['c'\] are not features"):
        MOFRegressor(AB, "y", variables=["c"]).fit(df)
    with pytest.raises(ModelError, match="not fitted"):
        OLSRegressor(AB, "y").predict(df)
    assert issubclass(ModelError, SysidError)


def test_feature_set_by_name():
    rng = np.random.default_rng(7)
    names = ("alpha_rad", "beta_rad", "elevator_deg", "aileron_deg", "rudder_deg",
             "lef_deg", "mach", "q_rps")
    df = pd.DataFrame({c: rng.normal(size=60) for c in names})
    df["cm"] = 0.1 - 0.5 * df["alpha_rad"] - 0.02 * df["elevator_deg"]
    m = OLSRegressor("long_fs1", "cm").fit(df)
    assert_allclose(m.coef_[[0, 2]], [-0.5, -0.02], atol=1e-10)
    assert m.get_params()["features"]["name"] == "long_fs1"
