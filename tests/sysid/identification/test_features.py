"""Feature sets: thesis tables, safe expression parsing, evaluation, round trip."""

import json
import pickle

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from sysid.coefficients.preprocess import ALPHADOT_COLUMN, RATE_COLUMNS, STATE_COLUMNS
from sysid.errors import SysidError
from sysid.identification.features import (
    ALIASES,
    FEATURE_SETS,
    LATERAL_FS1,
    LATERAL_FS2,
    LONGITUDINAL_FS1,
    LONGITUDINAL_FS2,
    FeatureError,
    FeatureSet,
    custom,
    feature_set,
)

LONG_BASE = ["alpha", "beta", "elevator", "aileron", "rudder", "lef", "mach", "q"]
LAT_BASE = ["beta", "aileron", "rudder", "p", "r"]


@pytest.fixture
def frame():
    """Three samples of every state column with distinct, exactly representable values."""
    rng = np.random.default_rng(3)
    data = {c: rng.integers(-8, 9, 3) / 4.0 for c in STATE_COLUMNS + RATE_COLUMNS}
    data["alpha_rad"] = np.array([0.25, -0.5, 1.0])
    data["mach"] = np.array([0.5, 0.75, 0.25])
    data["elevator_deg"] = np.array([-2.0, 4.0, 8.0])
    data["q_rps"] = np.array([0.125, -0.25, 2.0])
    data["region"] = ["a", "b", "a"]
    return pd.DataFrame(data)


def test_thesis_sets_counts_and_expressions():
    assert LONGITUDINAL_FS1.name == "long_fs1"
    assert LONGITUDINAL_FS1.expressions == tuple(LONG_BASE)
    assert LONGITUDINAL_FS2.name == "long_fs2"
    assert LONGITUDINAL_FS2.expressions == tuple(LONG_BASE) + (
        "alpha**2", "alpha**3", "elevator*alpha", "alpha*mach", "q*alpha",
        "elevator*mach", "lef*mach")
    assert LATERAL_FS1.name == "lat_fs1"
    assert LATERAL_FS1.expressions == tuple(LAT_BASE)
    assert LATERAL_FS2.name == "lat_fs2"
    assert LATERAL_FS2.expressions == tuple(LAT_BASE) + (
        "beta*alpha", "aileron*alpha", "rudder*alpha", "p*alpha", "r*alpha",
        "beta*mach", "aileron*mach", "rudder*mach", "p*mach", "r*mach")
    counts = {fs.name: len(fs.names) for fs in FEATURE_SETS.values()}
    assert counts == {"long_fs1": 8, "long_fs2": 15, "lat_fs1": 5, "lat_fs2": 15,
                      "long_phys": 11, "lat_phys": 13, "long_struct": 4, "lat_struct": 5}


def test_physics_sets_use_no_mach_or_altitude_and_nondimensional_rates():
    for name, rates in (("long_phys", {"qhat"}), ("lat_phys", {"phat", "rhat"})):
        cols = FEATURE_SETS[name].required_columns()
        assert not cols & {"mach", "alt_ft", "p_rps", "q_rps", "r_rps"}, cols
        assert rates <= cols


def test_registry_lookup():
    for name, fs in FEATURE_SETS.items():
        assert feature_set(name) is fs
    assert feature_set(LATERAL_FS2) is LATERAL_FS2
    with pytest.raises(FeatureError) as exc:
        feature_set("long_fs3")
    msg = str(exc.value)
    assert "long_fs3" in msg and all(n in msg for n in FEATURE_SETS)
    with pytest.raises(FeatureError):
        feature_set(3)


def test_errors_are_sysid_value_errors():
    assert issubclass(FeatureError, SysidError) and issubclass(FeatureError, ValueError)


def test_aliases_point_at_modelling_columns():
    assert set(ALIASES.values()) <= set(STATE_COLUMNS) | set(RATE_COLUMNS) | {
        ALPHADOT_COLUMN}
    assert ALIASES["alpha"] == "alpha_rad" and ALIASES["q"] == "q_rps"
    assert ALIASES["mach"] == "mach" and ALIASES["thrust"] == "thrust_lbf"


def test_required_columns():
    assert LONGITUDINAL_FS2.required_columns() == {
        "alpha_rad", "beta_rad", "elevator_deg", "aileron_deg", "rudder_deg", "lef_deg",
        "mach", "q_rps"}
    assert LATERAL_FS2.required_columns() == {
        "beta_rad", "aileron_deg", "rudder_deg", "p_rps", "r_rps", "alpha_rad", "mach"}


def test_evaluate_hand_computed(frame):
    x = LONGITUDINAL_FS2.evaluate(frame)
    assert x.shape == (3, 15) and x.dtype == np.float64
    a, m, q = (frame[c].to_numpy() for c in ("alpha_rad", "mach", "q_rps"))
    cols = dict(zip(LONGITUDINAL_FS2.names, x.T))
    assert_allclose(cols["alpha"], [0.25, -0.5, 1.0], rtol=0, atol=0)
    assert_allclose(cols["alpha**2"], [0.0625, 0.25, 1.0], rtol=0, atol=0)
    assert_allclose(cols["alpha**3"], [0.015625, -0.125, 1.0], rtol=0, atol=0)
    assert_allclose(cols["elevator*mach"], [-1.0, 3.0, 2.0], rtol=0, atol=0)
    assert_allclose(cols["elevator*alpha"], [-0.5, -2.0, 8.0], rtol=0, atol=0)
    assert_allclose(cols["alpha*mach"], [0.125, -0.375, 0.25], rtol=0, atol=0)
    assert_allclose(cols["q*alpha"], q * a, rtol=0, atol=0)
    assert_allclose(cols["lef*mach"], frame["lef_deg"].to_numpy() * m, rtol=0, atol=0)
    for j, alias in enumerate(LONG_BASE):
        assert_allclose(x[:, j], frame[ALIASES[alias]].to_numpy(), rtol=0, atol=0)


def test_lateral_evaluate(frame):
    x = LATERAL_FS2.evaluate(frame)
    assert x.shape == (3, 15)
    a, m = frame["alpha_rad"].to_numpy(), frame["mach"].to_numpy()
    for j, v in enumerate(LAT_BASE):
        col = frame[ALIASES[v]].to_numpy()
        assert_allclose(x[:, j], col, rtol=0, atol=0)
        assert_allclose(x[:, 5 + j], col * a, rtol=0, atol=0)
        assert_allclose(x[:, 10 + j], col * m, rtol=0, atol=0)


def test_aliases_and_full_names_agree(frame):
    short = custom("s", ["alpha*mach", "elevator*alpha", "q**2", "-beta + 2*rudder"])
    full = custom("f", ["alpha_rad*mach", "elevator_deg*alpha_rad", "q_rps**2",
                        "-beta_rad + 2*rudder_deg"])
    assert short.required_columns() == full.required_columns()
    assert_allclose(short.evaluate(frame), full.evaluate(frame), rtol=0, atol=0)


def test_functions_constants_and_precedence(frame):
    fs = custom("fn", ["sqrt(abs(alpha))", "abs(elevator)", "sign(alpha)", "exp(alpha)",
                       "log(mach)", "sin(alpha) + cos(alpha)", "tan(alpha)",
                       "(alpha + 1) * 2", "alpha + 1 * 2", "2**-1", "+alpha - -mach",
                       "elevator / 4", "2 ** alpha ** 2"])
    x = fs.evaluate(frame)
    a, m = frame["alpha_rad"].to_numpy(), frame["mach"].to_numpy()
    de = frame["elevator_deg"].to_numpy()
    assert_allclose(x[:, 0], [0.5, np.sqrt(0.5), 1.0], rtol=1e-15, atol=0)
    assert_allclose(x[:, 1], [2.0, 4.0, 8.0], rtol=0, atol=0)
    assert_allclose(x[:, 2], [1.0, -1.0, 1.0], rtol=0, atol=0)
    assert_allclose(x[:, 3], np.exp(a), rtol=1e-15, atol=0)
    assert_allclose(x[:, 4], np.log(m), rtol=1e-15, atol=0)
    assert_allclose(x[:, 5], np.sin(a) + np.cos(a), rtol=1e-15, atol=0)
    assert_allclose(x[:, 6], np.tan(a), rtol=1e-15, atol=0)
    assert_allclose(x[:, 7], [2.5, 1.0, 4.0], rtol=0, atol=0)
    assert_allclose(x[:, 8], [2.25, 1.5, 3.0], rtol=0, atol=0)
    assert_allclose(x[:, 9], [0.5, 0.5, 0.5], rtol=0, atol=0)       # broadcast constant
    assert_allclose(x[:, 10], a + m, rtol=0, atol=0)
    assert_allclose(x[:, 11], de / 4, rtol=0, atol=0)
    assert_allclose(x[:, 12], 2.0 ** (a ** 2), rtol=1e-15, atol=0)  # ** is right-assoc.


def test_evaluate_empty_frame(frame):
    x = LATERAL_FS1.evaluate(frame.iloc[:0])
    assert x.shape == (0, 5) and x.dtype == np.float64


def test_unknown_name_message():
    fs = custom("bad", ["alpha", "alpha*foo"])
    assert "foo" in fs.required_columns()
    with pytest.raises(FeatureError) as exc:
        fs.validate(["alpha_rad", "mach"])
    msg = str(exc.value)
    assert "'foo'" in msg and "'alpha*foo'" in msg
    assert "alpha" in msg and "alpha_rad" in msg and "mach" in msg  # valid names listed


def test_missing_alias_target_and_evaluate_validates(frame):
    with pytest.raises(FeatureError, match=r"'q'.*q_rps.*'q\*alpha'"):
        LONGITUDINAL_FS2.evaluate(frame.drop(columns="q_rps"))
    with pytest.raises(FeatureError, match="zeta"):
        custom("z", ["zeta"]).evaluate(frame)
    LONGITUDINAL_FS2.validate(frame.columns)  # no error


def test_non_numeric_column_and_non_frame(frame):
    with pytest.raises(FeatureError, match="region"):
        custom("c", ["region"]).evaluate(frame)
    with pytest.raises(FeatureError, match="DataFrame"):
        LATERAL_FS1.evaluate(frame.to_numpy())
    # a mapping of column lists is accepted (see test_evaluate_accepts_a_mapping_of_arrays)
    assert np.array_equal(LATERAL_FS1.evaluate(frame.to_dict("list")),
                          LATERAL_FS1.evaluate(frame))


@pytest.mark.parametrize("expr,what", [
    ("__import__('os')", "__import__"),
    ("__import__('os').system('true')", "call"),
    ("alpha.real", "attribute"),
    ("a.b", "attribute"),
    ("alpha[0]", "subscript"),
    ("lambda: 1", "lambda"),
    ("alpha < 1", "comparison"),
    ("alpha and mach", "boolean"),
    ("alpha // 2", "//"),
    ("alpha % 2", "%"),
    ("~alpha", "~"),
    ("'alpha'", "constant"),
    ("True", "constant"),
    ("1j", "constant"),
    ("max(alpha)", "max"),
    ("sqrt(alpha, mach)", "one positional argument"),
    ("sqrt(x=alpha)", "one positional argument"),
    ("[alpha]", "list"),
    ("alpha if mach else beta", "conditional"),
    ("(x := 1)", "assignment"),
])
def test_disallowed_constructs(expr, what):
    with pytest.raises(FeatureError) as exc:
        custom("x", [expr])
    msg = str(exc.value)
    assert what in msg and repr(expr) in msg


@pytest.mark.parametrize("expr", ["alpha +", "", "   ", "alpha mach", "(alpha", "a\x00",
                                  "alpha = 1", "import os"])
def test_syntax_errors(expr):
    with pytest.raises(FeatureError, match="not valid syntax") as exc:
        custom("x", [expr])
    assert repr(expr) in str(exc.value)


def test_limits():
    with pytest.raises(FeatureError, match="longer"):
        custom("x", ["alpha+" * 300 + "alpha"])
    with pytest.raises(FeatureError, match="nested"):
        custom("x", ["-" * 200 + "alpha"])
    with pytest.raises(FeatureError, match="too large"):
        custom("x", ["1" + "0" * 400])


def test_huge_power_stays_float(frame):
    with np.errstate(over="ignore"):
        x = custom("big", ["9**9**9"]).evaluate(frame)
    assert np.isinf(x).all()


def test_duplicates_empty_and_bad_arguments():
    with pytest.raises(FeatureError, match="duplicate.*'alpha'"):
        custom("d", ["alpha", "mach", "alpha"])
    with pytest.raises(FeatureError, match="same as 'alpha\\*mach'"):
        custom("d", ["alpha*mach", "alpha_rad * mach"])
    with pytest.raises(FeatureError, match="empty"):
        custom("e", [])
    with pytest.raises(FeatureError, match="empty"):
        FeatureSet("e", ())
    with pytest.raises(FeatureError, match="name"):
        FeatureSet("", ("alpha",))
    with pytest.raises(FeatureError, match="single string"):
        custom("s", "alpha")
    with pytest.raises(FeatureError, match="strings"):
        custom("n", ["alpha", 3])


def test_list_input_frozen_and_hashable():
    fs = custom("l", ["alpha", "mach"])
    assert fs.expressions == ("alpha", "mach") and fs.names == fs.expressions
    assert fs == FeatureSet("l", ("alpha", "mach")) and hash(fs) == hash(
        FeatureSet("l", ("alpha", "mach")))
    with pytest.raises(AttributeError):
        fs.name = "other"


def test_dict_round_trip(frame):
    for fs in [*FEATURE_SETS.values(), custom("c", ["sqrt(abs(alpha))*mach", "q**2"])]:
        d = json.loads(json.dumps(fs.to_dict()))
        assert d == {"name": fs.name, "expressions": list(fs.expressions)}
        back = FeatureSet.from_dict(d)
        assert back == fs
        assert_allclose(back.evaluate(frame), fs.evaluate(frame), rtol=0, atol=0)
    with pytest.raises(FeatureError, match="expressions"):
        FeatureSet.from_dict({"name": "x"})
    with pytest.raises(FeatureError, match="extra"):
        FeatureSet.from_dict({"name": "x", "expressions": ["alpha"], "extra": 1})


def test_pickle_round_trip(frame):
    back = pickle.loads(pickle.dumps(LONGITUDINAL_FS2))
    assert back == LONGITUDINAL_FS2
    assert_allclose(back.evaluate(frame), LONGITUDINAL_FS2.evaluate(frame), rtol=0, atol=0)


def test_evaluate_accepts_a_mapping_of_arrays():
    """A dict of 1-D column arrays gives the same matrix as a DataFrame; ragged or
    non-1-D arrays and other types are errors."""
    import pandas as pd

    from sysid.identification.features import LONGITUDINAL_FS2

    rng = np.random.default_rng(0)
    cols = {c: rng.normal(size=7) for c in LONGITUDINAL_FS2.required_columns()}
    assert np.array_equal(LONGITUDINAL_FS2.evaluate(cols),
                          LONGITUDINAL_FS2.evaluate(pd.DataFrame(cols)))
    bad = dict(cols, alpha_rad=np.zeros(3))
    with pytest.raises(FeatureError, match="differ in length"):
        LONGITUDINAL_FS2.evaluate(bad)
    with pytest.raises(FeatureError, match="not a 1-D array"):
        LONGITUDINAL_FS2.evaluate(dict(cols, mach=np.zeros((7, 1))))
    with pytest.raises(FeatureError, match="DataFrame or a mapping"):
        LONGITUDINAL_FS2.evaluate([1, 2, 3])


def test_without_drops_the_features_that_read_an_absent_surface():
    from sysid.identification.features import LATERAL_PHYS, LONGITUDINAL_PHYS

    got = LONGITUDINAL_PHYS.without(("lef",))
    assert got.name == "long_phys_no_lef"
    assert got.expressions == tuple(e for e in LONGITUDINAL_PHYS.expressions
                                    if e not in ("lef", "lef*alpha"))
    # a column name means its alias; the dropped names are sorted into the set's name
    assert LONGITUDINAL_PHYS.without(("lef_deg",)).expressions == got.expressions
    two = LATERAL_PHYS.without(("lef", "elevator"))
    assert two.name == "lat_phys_no_elevator_lef"
    assert "lef*beta" not in two.expressions and "elevator*beta" not in two.expressions
    assert len(two) == len(LATERAL_PHYS) - 2
    # nothing to drop: the same set, whose name (and cache key) is the thesis'
    assert LATERAL_FS2.without(("lef",)) is LATERAL_FS2
    assert LONGITUDINAL_FS1.without(()) is LONGITUDINAL_FS1
    with pytest.raises(FeatureError, match="nothing is left"):
        custom("flap", ("lef", "lef*alpha")).without(("lef",))


def test_absent_surfaces_are_missing_or_still_columns(frame):
    from sysid.identification.features import SURFACES, absent_surfaces

    assert SURFACES == ("elevator", "aileron", "rudder", "lef")
    df = frame.assign(lef_deg=0.0, aileron_deg=[0.5, -1.0, 0.0]).drop(columns="rudder_deg")
    assert absent_surfaces(df) == ("rudder", "lef")
    # a flap held at a constant deflection does not move either; one that moves does
    moved = [1.0, 2.0, -1.0]
    assert absent_surfaces(df.assign(lef_deg=3.0, rudder_deg=moved)) == ("lef",)
    assert absent_surfaces(df.assign(lef_deg=[0.0, 0.0, 1e-6], rudder_deg=moved)) == ()
    # a NaN is not a still surface: the data's own checks name it
    assert absent_surfaces(df.assign(lef_deg=[0.0, np.nan, 0.0], rudder_deg=[1, 2, 3])) == ()


def test_with_effects_adds_the_terms_an_aircraft_declares():
    from sysid.flighttest.campaign import AERO_EFFECTS
    from sysid.identification.features import (EFFECT_TERMS, LATERAL_PHYS, LATERAL_TERMS,
                                               LONGITUDINAL_PHYS)

    assert tuple(EFFECT_TERMS) == AERO_EFFECTS
    got = LONGITUDINAL_PHYS.with_effects(("propwash",), "longitudinal")
    assert got.name == "long_phys_propwash"
    assert got.expressions == LONGITUDINAL_PHYS.expressions + ("thrust/qbar",
                                                               "elevator*thrust/qbar")
    assert LATERAL_TERMS.with_effects(["propwash"], "lateral").expressions[-1] == \
        "rudder*thrust/qbar"
    # none declared (the F-16): the same set, whose name and cache key stay
    assert LATERAL_PHYS.with_effects((), "lateral") is LATERAL_PHYS
    assert LONGITUDINAL_PHYS.for_aircraft("longitudinal") is LONGITUDINAL_PHYS
    # a term the set has already is not repeated
    has = custom("mine", ("alpha", "thrust/qbar"))
    assert has.with_effects(("propwash",), "longitudinal").expressions == (
        "alpha", "thrust/qbar", "elevator*thrust/qbar")
    # absent surfaces first, then the effects, in the name as in the terms
    both = LONGITUDINAL_PHYS.for_aircraft("longitudinal", ("lef",), ("propwash",))
    assert both.name == "long_phys_no_lef_propwash"
    assert "lef" not in both.expressions and "thrust/qbar" in both.expressions
    # alpha-dot: a longitudinal term only; the name lists the effects that add a term
    lon = LONGITUDINAL_PHYS.with_effects(("propwash", "alphadot"), "longitudinal")
    assert lon.name == "long_phys_alphadot_propwash"
    assert lon.expressions[-3:] == ("adothat", "thrust/qbar", "elevator*thrust/qbar")
    assert lon.required_columns() >= {"alphadot_hat", "thrust_lbf", "qbar_psf"}
    lat = LATERAL_PHYS.with_effects(("propwash", "alphadot"), "lateral")
    assert lat.name == "lat_phys_propwash" and "adothat" not in lat.expressions
    assert LATERAL_PHYS.with_effects(("alphadot",), "lateral") is LATERAL_PHYS
    with pytest.raises(FeatureError, match="Unknown aerodynamic effect"):
        LONGITUDINAL_PHYS.with_effects(("ground_effect",), "longitudinal")
    with pytest.raises(FeatureError, match="group"):
        LONGITUDINAL_PHYS.with_effects(("propwash",), "long")


def test_the_propwash_terms_make_a_slipstream_moment_exact_for_least_squares():
    # A pitching moment whose elevator term acts on the slipstream's dynamic pressure,
    # (1 + k*T/qbar) times the free stream's, as JSBSim's Cessna's does: exact with the
    # propwash terms, not without them.
    from sysid.identification.baselines import OLSRegressor
    from sysid.identification.features import LONGITUDINAL_PHYS

    rng = np.random.default_rng(3)
    n = 400
    df = pd.DataFrame({"alpha_rad": rng.uniform(-0.05, 0.2, n), "beta_rad": rng.normal(0, 0.02, n),
                       "elevator_deg": rng.uniform(-10, 10, n), "lef_deg": 0.0,
                       "qhat": rng.normal(0, 0.01, n), "thrust_lbf": rng.uniform(100, 500, n),
                       "qbar_psf": rng.uniform(15, 45, n)})
    df["cm_ref"] = (0.02 - 0.9 * df.alpha_rad - 12.0 * df.qhat
                    - 0.02 * df.elevator_deg * (1.0 + 0.012 * df.thrust_lbf / df.qbar_psf)
                    + 1e-4 * df.thrust_lbf / df.qbar_psf)
    plain = LONGITUDINAL_PHYS.without(("lef",))
    with_pw = plain.with_effects(("propwash",), "longitudinal")
    err = {fs.name: np.sqrt(np.mean((OLSRegressor(fs, "cm_ref").fit(df).predict(df)
                                     - df.cm_ref) ** 2)) for fs in (plain, with_pw)}
    assert err[with_pw.name] < 1e-12
    assert err[plain.name] > 1e-4
