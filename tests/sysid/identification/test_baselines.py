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


# --- MOF spline candidates (Morelli 1998) ---------------------------------------------

KNOT = 0.2618                                   # rad, 15 deg
AEQ = custom("aeq", ("alpha", "elevator", "q"))


def _kinked_value(df):
    """Cm-like target: piecewise linear in alpha (rad) with a kink at KNOT, whose slope
    change also depends on the elevator (deg), plus linear elevator and q terms."""
    a, e, q = (df[c].to_numpy() for c in ("alpha_rad", "elevator_deg", "q_rps"))
    h = np.maximum(a - KNOT, 0.0)
    return -0.02 - 0.6 * a + 0.01 * e + 0.3 * q + 1.4 * h - 0.05 * h * e


def _kinked(n=600, seed=8):
    """Noise-free samples of :func:`_kinked_value`, alpha over -0.1..0.6 rad."""
    rng = np.random.default_rng(seed)
    df = pd.DataFrame({"alpha_rad": rng.uniform(-0.1, 0.6, n),
                       "elevator_deg": rng.uniform(-10, 10, n),
                       "q_rps": rng.normal(scale=0.5, size=n)})
    return df.assign(cm=_kinked_value(df))


_KINK_TRUTH = {"alpha": -0.6, "elevator": 0.01, "q": 0.3, "(alpha-0.2618)+^1": 1.4,
               "(alpha-0.2618)+^1*elevator": -0.05}


@pytest.mark.parametrize("max_degree", [1, 2])
def test_mof_splines_reproduce_a_kinked_model(max_degree):
    df = _kinked()
    m = MOFRegressor(AEQ, "cm", max_degree=max_degree, spline_variable="alpha",
                     spline_knots=(0.0873, KNOT, 0.4363)).fit(df)
    n_poly = len(m.powers_)
    assert m.spline_variable_ == "alpha"
    assert m.spline_terms_[:3] == ((0.0873, 1, None), (0.0873, 1, "elevator"),
                                   (0.0873, 1, "q"))
    assert len(m.spline_terms_) == 9 and len(m.terms_) == n_poly + 9
    assert m.terms_[n_poly:n_poly + 3] == (
        "(alpha-0.0873)+^1", "(alpha-0.0873)+^1*elevator", "(alpha-0.0873)+^1*q")
    assert set(_KINK_TRUTH) <= set(m.selected_)
    truth = dict.fromkeys(m.terms_, 0.0) | _KINK_TRUTH
    assert_allclose(m.intercept_, -0.02, atol=1e-10)
    assert_allclose(m.coef_, [truth[t] for t in m.terms_], atol=1e-10)
    assert_allclose(m.predict(df), df["cm"], rtol=0, atol=1e-9)
    assert_allclose(m.predict(df), m.intercept_ + m.design_matrix(df) @ m.coef_,
                    rtol=0, atol=1e-15)
    # new data, past the range of the fit: the spline columns follow the definition
    new = _kinked(n=50, seed=9)
    new["alpha_rad"] += 0.2
    h = np.maximum(new["alpha_rad"].to_numpy() - KNOT, 0.0)
    x = m.design_matrix(new)
    assert_allclose(x[:, m.terms_.index("(alpha-0.2618)+^1*q")], h * new["q_rps"],
                    rtol=1e-15, atol=0)
    assert_allclose(m.predict(new), _kinked_value(new), rtol=0, atol=1e-9)
    assert m.get_params()["spline_knots"] == [0.0873, KNOT, 0.4363]


def test_mof_spline_degree_and_names_round_trip():
    df = _kinked()
    a = df["alpha_rad"].to_numpy()
    df["cm"] = 0.1 - 0.5 * a + 3.0 * np.maximum(a - 0.1, 0.0) ** 2
    knots = (-0.05, 0.1, 1 / 3)
    m = MOFRegressor(AEQ, "cm", max_degree=1, variables=["alpha", "q"],
                     spline_variable="alpha", spline_knots=knots, spline_degree=2).fit(df)
    assert m.terms_[2:4] == ("(alpha+0.05)+^2", "(alpha+0.05)+^2*q")
    for name, (knot, power, mult) in zip(m.terms_[2:], m.spline_terms_):
        sign, rest = name[6], name[7:name.index(")+^")]     # "(alpha" is six characters
        assert float(rest) * (-1 if sign == "+" else 1) == knot and power == 2
        assert name.endswith("" if mult is None else f"*{mult}")
    assert set(m.selected_) == {"alpha", "(alpha-0.1)+^2", "(alpha-0.3333333333333333)+^2"}
    truth = dict.fromkeys(m.terms_, 0.0) | {"alpha": -0.5, "(alpha-0.1)+^2": 3.0}
    assert_allclose(m.intercept_, 0.1, atol=1e-10)
    assert_allclose(m.coef_, [truth[t] for t in m.terms_], atol=1e-9)
    assert_allclose(m.predict(df), df["cm"], rtol=0, atol=1e-9)


def test_mof_knots_outside_the_data_are_dropped_not_fatal():
    """Above the range the spline terms are zero; below it (alpha + 0.3)+ = alpha + 0.3
    duplicates alpha and (alpha + 0.3)+ * q duplicates alpha*q + 0.3 q."""
    df = _kinked()
    m = MOFRegressor(AEQ, "cm", max_degree=2, spline_variable="alpha",
                     spline_knots=(-0.3, KNOT, 0.9)).fit(df)
    dead = [t for t in m.terms_ if t.startswith("(alpha-0.9)")]
    assert len(dead) == 3
    assert not set(dead) & {h["term"] for h in m.history_}
    assert_allclose(m.coef_[[m.terms_.index(t) for t in dead]], 0.0, atol=0)
    # of each duplicate pair at most one enters (whichever the rounding favours)
    for pair in [("alpha", "(alpha+0.3)+^1"), ("alpha*q", "(alpha+0.3)+^1*q")]:
        assert len(set(pair) & {h["term"] for h in m.history_}) <= 1
    assert_allclose(m.predict(df), df["cm"], rtol=0, atol=1e-9)
    ref = MOFRegressor(AEQ, "cm", max_degree=2, spline_variable="alpha",
                       spline_knots=(KNOT,)).fit(df)
    assert_allclose(m.predict(df), ref.predict(df), rtol=0, atol=1e-9)


@pytest.mark.parametrize("max_degree", [1, 3])
def test_mof_without_splines_is_bit_identical(max_degree):
    df = _kinked(seed=10)
    df["cm"] += 0.3 * np.sin(4 * df["alpha_rad"]) + 0.01 * np.random.default_rng(1).normal(
        size=len(df))
    old = MOFRegressor(AEQ, "cm", max_degree=max_degree).fit(df)
    new = MOFRegressor(AEQ, "cm", max_degree=max_degree, spline_variable=None,
                       spline_knots=(), spline_degree=1).fit(df)
    assert new.terms_ == old.terms_ and new.selected_ == old.selected_
    assert new.history_ == old.history_ and new.spline_terms_ == ()
    assert new.intercept_ == old.intercept_
    for attr in ("coef_", "powers_"):
        assert getattr(new, attr).tobytes() == getattr(old, attr).tobytes()
    assert new.predict(df).tobytes() == old.predict(df).tobytes()
    assert new.design_matrix(df).shape == (len(df), len(old.terms_))


@pytest.mark.parametrize("kw, match", [
    ({"spline_variable": "beta", "spline_knots": (0.1,)},
     r"spline_variable 'beta' is not one of the variables \['alpha', 'elevator', 'q'\]"),
    ({"spline_variable": "q", "variables": ["alpha", "elevator"], "spline_knots": (0.1,)},
     r"spline_variable 'q' is not one of the variables \['alpha', 'elevator'\]"),
    ({"spline_variable": "alpha", "spline_knots": (0.1, np.nan)}, "must be finite"),
    ({"spline_variable": "alpha", "spline_knots": (0.1, np.inf)}, "must be finite"),
    ({"spline_variable": "alpha", "spline_knots": (0.2, 0.1)}, "strictly increasing"),
    ({"spline_variable": "alpha", "spline_knots": (0.1, 0.1)}, "strictly increasing"),
    ({"spline_variable": "alpha", "spline_knots": ("a",)}, "sequence of numbers"),
    ({"spline_variable": "alpha", "spline_knots": 0.1}, "sequence of numbers"),
    ({"spline_variable": "alpha", "spline_knots": ()}, "at least one knot"),
    ({"spline_knots": (0.1,)}, "without spline_variable"),
    ({"spline_variable": "alpha", "spline_knots": (0.1,), "spline_degree": 0},
     "spline_degree must be a positive integer"),
    ({"spline_variable": "alpha", "spline_knots": (0.1,), "spline_degree": 1.5},
     "spline_degree must be a positive integer"),
    ({"spline_variable": "alpha", "spline_knots": (0.1,), "spline_degree": True},
     "spline_degree must be a positive integer"),
])
def test_mof_bad_spline_options_raise(kw, match):
    with pytest.raises(ModelError, match=match):
        MOFRegressor(AEQ, "cm", max_degree=1, **kw).fit(_kinked(n=30))
