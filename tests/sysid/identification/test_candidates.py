"""Candidate libraries: polynomial, spline, expression and callable candidates."""

import doctest

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sysid.errors import SysidError
from sysid.identification import candidates as cmod
from sysid.identification.candidates import (
    CANDIDATES,
    CallableCandidates,
    CandidateError,
    CandidateLibrary,
    ExpressionCandidates,
    PolynomialCandidates,
    SplineCandidates,
    check_degree,
    check_knots,
)
from sysid.identification.features import FeatureError, FeatureSet, custom

V2 = np.array([[2.0, 3.0], [-1.0, 0.5], [0.0, -2.0]])      # (n, 2): columns x, z


@pytest.fixture
def sklearn():
    return pytest.importorskip("sklearn")


# --- polynomial candidates ------------------------------------------------------------

def test_polynomial_names_and_values(sklearn):
    lib = PolynomialCandidates(["x", "z"], 2)
    assert lib.names == ("x", "z", "x^2", "x*z", "z^2") and len(lib) == 5
    assert_array_equal(lib.powers, [[1, 0], [0, 1], [2, 0], [1, 1], [0, 2]])
    x, z = V2.T
    assert_array_equal(lib.evaluate(V2), np.column_stack([x, z, x ** 2, x * z, z ** 2]))
    cubic = PolynomialCandidates(["x", "z"], 3)
    assert cubic.names[5:] == ("x^3", "x^2*z", "x*z^2", "z^3")
    assert_array_equal(cubic.evaluate(V2)[:, 6], [12.0, 0.5, -0.0])


@pytest.mark.parametrize("n_vars, degree", [(1, 1), (1, 4), (2, 3), (3, 3), (4, 2)])
def test_polynomial_order_is_scikit_learns(sklearn, n_vars, degree):
    from sklearn.preprocessing import PolynomialFeatures

    lib = PolynomialCandidates([f"v{i}" for i in range(n_vars)], degree)
    ref = PolynomialFeatures(degree, include_bias=False).fit(np.zeros((1, n_vars)))
    assert_array_equal(lib.powers, ref.powers_)
    v = np.random.default_rng(0).normal(size=(7, n_vars))
    assert_allclose(lib.evaluate(v), ref.transform(v), rtol=1e-14)


def test_polynomial_compound_names_columns_and_mappings(sklearn):
    lib = PolynomialCandidates(["x*w", "z"], 2)
    assert lib.names == ("(x*w)", "z", "(x*w)^2", "(x*w)*z", "z^2")
    full = lib.evaluate(V2)
    assert_array_equal(lib.evaluate(V2, [4, 0, 4]), full[:, [4, 0, 4]])
    assert lib.evaluate(V2, []).shape == (3, 0)
    frame = pd.DataFrame({"z": V2[:, 1], "x*w": V2[:, 0], "other": 1.0})
    assert_array_equal(lib.evaluate(frame), full)
    assert_array_equal(lib.evaluate({"x*w": V2[:, 0], "z": V2[:, 1]}), full)
    again = PolynomialCandidates.from_powers(lib.variables, lib.powers)
    assert again.names == lib.names and again.max_degree == 2
    assert_array_equal(again.evaluate(V2), full)


@pytest.mark.parametrize("make, match", [
    (lambda: PolynomialCandidates(["x"], 0), "max_degree must be a positive integer"),
    (lambda: PolynomialCandidates(["x"], 2.0), "max_degree must be a positive integer"),
    (lambda: PolynomialCandidates(["x"], True), "max_degree must be a positive integer"),
    (lambda: PolynomialCandidates("xz", 2), "not the single string"),
    (lambda: PolynomialCandidates([], 2), "at least one"),
    (lambda: PolynomialCandidates(["x", "x"], 2), "distinct"),
    (lambda: PolynomialCandidates.from_powers(["x"], [[1, 0]]), r"shape \(m, 1\)"),
    (lambda: PolynomialCandidates.from_powers(["x"], [[-1]]), "non-negative integers"),
    (lambda: PolynomialCandidates.from_powers(["x"], [[0.5]]), "non-negative integers"),
])
def test_polynomial_bad_arguments_raise(sklearn, make, match):
    with pytest.raises(CandidateError, match=match):
        make()


def test_bad_data_and_columns_raise(sklearn):
    lib = PolynomialCandidates(["x", "z"], 2)
    with pytest.raises(CandidateError, match=r"shape \(n, 2\)"):
        lib.evaluate(V2[:, :1])
    with pytest.raises(CandidateError, match=r"shape \(n, 2\)"):
        lib.evaluate(V2[:, 0])
    with pytest.raises(CandidateError, match=r"lack the variables \['z'\]"):
        lib.evaluate({"x": V2[:, 0]})
    with pytest.raises(CandidateError, match="not numeric"):
        lib.evaluate({"x": ["a", "b"], "z": [1.0, 2.0]})
    for cols in ([5], [-1], [0.0], ["x"]):
        with pytest.raises(CandidateError, match=r"indices in \[0, 5\)"):
            lib.evaluate(V2, cols)
    assert issubclass(CandidateError, SysidError) and issubclass(CandidateError, ValueError)


# --- spline candidates ----------------------------------------------------------------

def test_spline_values_at_and_around_the_knots():
    # binary-exact values, so the checks can be exact
    a = np.array([-1.0, 0.0, 0.25, 0.5, 1.0])
    q = np.array([2.0, -2.0, 4.0, 0.5, -1.0])
    lib = SplineCandidates(["alpha", "q"], "alpha", [0.25, 0.5])
    assert lib.names == ("(alpha-0.25)+^1", "(alpha-0.25)+^1*q",
                         "(alpha-0.5)+^1", "(alpha-0.5)+^1*q")
    assert lib.terms == ((0.25, 1, None), (0.25, 1, "q"), (0.5, 1, None), (0.5, 1, "q"))
    x = lib.evaluate(np.column_stack([a, q]))
    h = np.array([0.0, 0.0, 0.0, 0.25, 0.75])            # zero up to and at the knot
    assert_array_equal(x[:, 0], h)
    assert_array_equal(x[:, 1], h * q)
    assert_array_equal(x[:, 2], [0.0, 0.0, 0.0, 0.0, 0.5])
    sq = SplineCandidates(["alpha"], "alpha", [0.25], degree=2).evaluate(a[:, None])
    assert_array_equal(sq[:, 0], h ** 2)


@pytest.mark.parametrize("degree", [1, 2, 3])
def test_spline_is_continuous_with_a_jump_in_its_degree_th_derivative(degree):
    knot, e = 0.3, 1e-4
    lib = SplineCandidates(["v"], "v", [knot], degree=degree)
    v = knot + np.array([-2 * e, -e, 0.0, e, 2 * e])
    y = lib.evaluate(v[:, None])[:, 0]
    assert_array_equal(y[:3], 0.0)                        # flat at and left of the knot
    assert_allclose(y[3:], (v[3:] - knot) ** degree, rtol=1e-9)
    assert y[3] < 1.1 * e ** degree                         # continuous at the knot
    if degree == 1:                                        # slope 0 left, 1 right
        assert_allclose((y[4] - y[3]) / e, 1.0, rtol=1e-6)


def test_spline_names_read_back_the_knots_exactly():
    lib = SplineCandidates(["alpha", "elevator"], "alpha", [-0.1, -0.0, 1 / 3])
    assert lib.names[0] == "(alpha+0.1)+^1"
    assert lib.names[2] == "(alpha-0.0)+^1"                # -0.0 written as 0.0
    assert lib.names[4] == "(alpha-0.3333333333333333)+^1"
    assert lib.names[5] == "(alpha-0.3333333333333333)+^1*elevator"
    for name, (knot, _, _) in zip(lib.names, lib.terms):
        sign, rest = name[6], name[7:name.index(")+^")]
        assert float(rest) * (-1 if sign == "+" else 1) == knot
    compound = SplineCandidates(["x*w", "z"], "x*w", [0.5])
    assert compound.names == ("((x*w)-0.5)+^1", "((x*w)-0.5)+^1*z")
    again = SplineCandidates.from_terms(lib.variables, lib.variable, lib.terms)
    v = np.random.default_rng(1).normal(size=(6, 2))
    assert again.names == lib.names
    assert_array_equal(again.evaluate(v), lib.evaluate(v))
    assert_array_equal(lib.evaluate(v, [5, 1]), lib.evaluate(v)[:, [5, 1]])


@pytest.mark.parametrize("kw, match", [
    ({"variable": "beta"}, r"spline variable 'beta' is not one of the variables"),
    ({"knots": []}, "at least one knot"),
    ({"knots": [0.2, 0.1]}, "knots must be strictly increasing"),
    ({"knots": [0.1, 0.1]}, "knots must be strictly increasing"),
    ({"knots": [0.1, np.nan]}, "knots must be finite"),
    ({"knots": [np.inf]}, "knots must be finite"),
    ({"knots": 0.1}, "knots must be a sequence of numbers"),
    ({"knots": ["a"]}, "knots must be a sequence of numbers"),
    ({"degree": 0}, "degree must be a positive integer"),
    ({"degree": 1.5}, "degree must be a positive integer"),
    ({"degree": True}, "degree must be a positive integer"),
    ({"variables": ["alpha", "alpha"]}, "distinct"),
])
def test_spline_bad_arguments_raise(kw, match):
    args = {"variables": ["alpha", "q"], "variable": "alpha", "knots": [0.1], **kw}
    with pytest.raises(CandidateError, match=match):
        SplineCandidates(**args)


def test_spline_bad_terms_raise():
    with pytest.raises(CandidateError, match="multiplier 'r' is not one of"):
        SplineCandidates.from_terms(["alpha", "q"], "alpha", [(0.1, 1, "r")])
    with pytest.raises(CandidateError, match=r"\(knot, power, multiplier\)"):
        SplineCandidates.from_terms(["alpha", "q"], "alpha", [(0.1, 1)])


def test_shared_checks_name_the_argument():
    assert check_degree(np.int64(3)) == 3 and type(check_degree(np.int64(3))) is int
    assert_array_equal(check_knots((0.1, 0.2)), [0.1, 0.2])
    assert check_knots(()).shape == (0,)
    with pytest.raises(CandidateError, match="spline_knots must be finite"):
        check_knots([np.nan], "spline_knots")
    with pytest.raises(CandidateError, match="spline_degree must be a positive integer"):
        check_degree(0, "spline_degree")


# --- custom candidates ----------------------------------------------------------------

def _frame():
    rng = np.random.default_rng(2)
    return pd.DataFrame({"alpha_rad": rng.uniform(-0.2, 0.4, 9),
                         "elevator_deg": rng.uniform(-5, 5, 9), "mach": 0.6})


def test_expression_candidates():
    df = _frame()
    lib = ExpressionCandidates(["alpha**2", "elevator*mach", "1"])
    assert lib.names == lib.expressions == ("alpha**2", "elevator*mach", "1")
    assert lib.required_columns() == {"alpha_rad", "elevator_deg", "mach"}
    x = lib.evaluate(df)
    a, e = df["alpha_rad"].to_numpy(), df["elevator_deg"].to_numpy()
    assert_array_equal(x, np.column_stack([a ** 2, e * 0.6, np.ones(9)]))
    assert_array_equal(lib.evaluate(df, [2, 0]), x[:, [2, 0]])
    assert ExpressionCandidates(custom("fs", ("alpha",))).names == ("alpha",)
    assert isinstance(lib.feature_set, FeatureSet)
    with pytest.raises(FeatureError, match="empty"):
        ExpressionCandidates([])
    with pytest.raises(FeatureError, match="duplicate"):
        ExpressionCandidates(["alpha", "alpha_rad"])
    with pytest.raises(FeatureError, match="unknown name 'gamma'"):
        ExpressionCandidates(["gamma"]).evaluate(df)


def test_callable_candidates():
    df = _frame()
    lib = CallableCandidates({"sin(alpha)": lambda d: np.sin(d["alpha_rad"]),
                              "ones": lambda d: np.ones(len(d))})
    assert lib.names == ("sin(alpha)", "ones")
    x = lib.evaluate(df)
    assert_array_equal(x, np.column_stack([np.sin(df["alpha_rad"]), np.ones(9)]))
    assert_array_equal(lib.evaluate(df, [1]), x[:, [1]])
    assert lib.evaluate(df, []).shape == (9, 0)
    pairs = CallableCandidates([("a2", lambda v: v[:, 0] ** 2)])
    assert_array_equal(pairs.evaluate(V2)[:, 0], V2[:, 0] ** 2)
    with pytest.raises(CandidateError, match=r"'scalar' gave shape \(\)"):
        CallableCandidates({"scalar": lambda d: 1.0}).evaluate(df)
    with pytest.raises(CandidateError, match=r"'short' gave shape \(3,\)"):
        CallableCandidates({"ok": lambda d: np.ones(9),
                            "short": lambda d: np.ones(3)}).evaluate(df)
    with pytest.raises(CandidateError, match="'text' is not numeric"):
        CallableCandidates({"text": lambda d: ["a"] * 9}).evaluate(df)
    with pytest.raises(CandidateError, match=r"\['f'\] are not callable"):
        CallableCandidates({"f": 3.0})
    with pytest.raises(CandidateError, match="duplicate candidate names"):
        CallableCandidates([("f", abs), ("f", abs)])
    with pytest.raises(CandidateError, match="at least one function"):
        CallableCandidates({})


def test_library_concatenates_parts(sklearn):
    poly = PolynomialCandidates(["alpha", "q"], 2)
    spl = SplineCandidates(["alpha", "q"], "alpha", [0.25])
    lib = CandidateLibrary([poly, spl])
    assert lib.names == poly.names + spl.names and len(lib) == 7
    v = np.random.default_rng(3).normal(size=(5, 2))
    full = lib.evaluate(v)
    assert_array_equal(full, np.column_stack([poly.evaluate(v), spl.evaluate(v)]))
    assert_array_equal(lib.evaluate(v, [6, 0, 5, 2]), full[:, [6, 0, 5, 2]])
    assert lib.evaluate(v, [6]).shape == (5, 1) and lib.evaluate(v, []).shape == (5, 0)
    with pytest.raises(CandidateError, match=r"duplicate candidate names \['alpha'\]"):
        CandidateLibrary([poly, CallableCandidates({"alpha": lambda d: d[:, 0]})])
    with pytest.raises(CandidateError, match="at least one part"):
        CandidateLibrary([])
    with pytest.raises(CandidateError, match="must be candidate libraries"):
        CandidateLibrary([poly, ["alpha"]])


def test_a_fitted_mof_model_is_its_candidate_library(sklearn):
    pytest.importorskip("statsmodels")
    from sysid.identification.baselines import MOFRegressor

    rng = np.random.default_rng(4)
    df = pd.DataFrame({"alpha_rad": rng.uniform(-0.1, 0.5, 200),
                       "q_rps": rng.normal(0, 0.3, 200)})
    df["cm"] = -0.5 * df.alpha_rad + 2 * np.maximum(df.alpha_rad - 0.25, 0) * df.q_rps
    m = MOFRegressor(custom("aq", ("alpha", "q")), "cm", max_degree=2,
                     spline_variable="alpha", spline_knots=[0.25]).fit(df)
    lib = CandidateLibrary([
        PolynomialCandidates.from_powers(m.variables_, m.powers_),
        SplineCandidates.from_terms(m.variables_, m.spline_variable_, m.spline_terms_)])
    v = df[["alpha_rad", "q_rps"]].to_numpy()
    assert lib.names == m.terms_
    assert lib.evaluate(v).tobytes() == m.design_matrix(df).tobytes()
    assert "(alpha-0.25)+^1*q" in m.selected_


def test_f16_libraries_are_the_selections():
    from sysid.identification import selection

    assert selection.CANDIDATES is CANDIDATES
    assert set(CANDIDATES) == {"longitudinal", "lateral"}
    for exprs in CANDIDATES.values():
        assert ExpressionCandidates(exprs).names == exprs


def test_docstring_examples_run(sklearn):
    res = doctest.testmod(cmod, extraglobs={"np": np}, optionflags=doctest.ELLIPSIS)
    assert res.attempted >= 3 and res.failed == 0
