"""Every identification regressor keeps one estimator interface (scikit-learn's model).

Each test runs once per entry of :data:`FACTORIES`; a new model family is tested by
adding one line there.
"""

import json

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("statsmodels")
pytest.importorskip("sklearn")

from sysid.identification import validation  # noqa: E402
from sysid.identification.base import BaseRegressor, check_is_fitted, clone  # noqa: E402
from sysid.identification.baselines import (  # noqa: E402
    MOFRegressor,
    OLSRegressor,
    StepwiseRegressor,
)
from sysid.identification.features import FeatureError, custom  # noqa: E402
from sysid.identification.networks import ModelError  # noqa: E402
from sysid.identification.regressor import CoefficientRegressor  # noqa: E402
from sysid.identification.structured import StructuredRegressor  # noqa: E402

FS = custom("conformance", ("alpha", "elevator", "mach"))
FS_NARROW = custom("conformance_narrow", ("alpha", "elevator"))


def _network(features, target):
    pytest.importorskip("keras")
    # Tiny and short: the interface is under test, not the fit.
    return CoefficientRegressor(features, target, hidden_layers=1, units=8, epochs=2,
                                batch_size=64, seed=0)


def _structured(features, target):
    pytest.importorskip("keras")
    return StructuredRegressor(features, target, schedule=("alpha",), hidden_layers=1,
                               units=8, epochs=2, batch_size=64, seed=0)


def _input_names(est, features):
    """The columns an estimator is fitted on: a structured model's schedule, then its
    terms; any other model's features."""
    schedule = tuple(custom("s", est.schedule).names) if hasattr(est, "schedule") else ()
    return schedule + tuple(features.names)


#: ``(id, factory)``; ``factory(features, target)`` returns an unfitted estimator.
FACTORIES = [
    ("network", _network),
    ("structured", _structured),
    ("ols", lambda features, target: OLSRegressor(features, target)),
    ("stepwise", lambda features, target: StepwiseRegressor(features, target)),
    ("mof", lambda features, target: MOFRegressor(features, target, max_degree=2)),
]


def _data(n_manoeuvres=4, n=60):
    """Whole manoeuvres (``test_point``) of a smooth 'coefficient' of three inputs."""
    frames = []
    for k in range(n_manoeuvres):
        t = np.arange(n) * 0.02
        alpha = np.radians(4 + 3 * np.sin(2 * np.pi * 0.5 * t + k))
        el = -2 + 2 * np.sin(2 * np.pi * 0.9 * t + 0.5 * k)
        mach = 0.4 + 0.05 * k + 0.01 * np.sin(t)
        frames.append(pd.DataFrame({"alpha_rad": alpha, "elevator_deg": el, "mach": mach,
                                    "test_point": f"m{k}",
                                    "y": 0.1 * alpha - 0.02 * el + 0.3 * alpha ** 2 * mach}))
    return pd.concat(frames, ignore_index=True)


DATA = _data()

factories = pytest.mark.parametrize("factory", [f for _, f in FACTORIES],
                                    ids=[i for i, _ in FACTORIES])


@pytest.fixture(scope="module", params=[f for _, f in FACTORIES],
                ids=[i for i, _ in FACTORIES])
def fitted(request):
    """One fitted estimator per family (for the tests that do not change it)."""
    return request.param(FS, "y").fit(DATA)


@factories
def test_fit_returns_self_and_predicts_one_value_per_row(factory):
    est = factory(FS, "y")
    assert isinstance(est, BaseRegressor)
    assert est.fit(DATA) is est
    pred = est.predict(DATA)
    assert pred.shape == (len(DATA),) and pred.dtype == np.float64
    assert np.isfinite(pred).all()
    names = _input_names(est, FS)
    assert est.n_features_in_ == len(names) and est.feature_names_in_ == names
    assert set(est.evaluate(DATA)) >= {"mse", "r2"}
    assert est.score(DATA) == est.evaluate(DATA)["r2"]


@factories
def test_get_params_set_params_round_trip(factory):
    est = factory(FS, "y")
    params = est.get_params()
    assert list(params) == [p for p in type(est)._get_param_names() if p != "features"] \
        + ["features"]                                   # the saved-model layout
    assert params["features"] == FS.to_dict()
    json.dumps(params)                                   # JSON-serialisable
    assert est.get_params(deep=True) == params
    other = factory(FS_NARROW, "other")
    assert other.set_params(**params) is other
    assert other.get_params() == params
    assert type(est).from_params(params).get_params() == params
    with pytest.raises(ModelError, match=r"no parameter\(s\) \['nope'\]; valid: .*target"):
        est.set_params(nope=1)


@factories
def test_clone_is_unfitted_with_equal_params(factory):
    est = factory(FS, "y").fit(DATA)
    copy = clone(est)
    assert type(copy) is type(est) and copy is not est
    assert copy.get_params() == est.get_params()
    with pytest.raises(ModelError, match="not fitted yet; call fit"):
        check_is_fitted(copy, type(copy)._FITTED_ATTRIBUTE)
    # Same parameters, same data: the refitted clone predicts bit for bit the same.
    assert np.array_equal(copy.fit(DATA).predict(DATA), est.predict(DATA))


def test_save_load_round_trip_predicts_identically(fitted, tmp_path):
    folder = fitted.save(tmp_path / "model")
    loaded = type(fitted).load(folder)
    assert np.array_equal(loaded.predict(DATA), fitted.predict(DATA))
    assert loaded.get_params() == fitted.get_params()
    assert loaded.feature_names_in_ == fitted.feature_names_in_


@factories
def test_nan_in_the_target_raises(factory):
    bad = DATA.copy()
    bad.loc[[7, 9], "y"] = np.nan
    with pytest.raises(ModelError, match=r"target column 'y' has 2 NaN/inf values in its "
                                         r"240 rows \(first: row 7\)"):
        factory(FS, "y").fit(bad)


@factories
def test_nan_in_a_feature_raises(factory):
    bad = DATA.copy()
    bad.loc[3, "elevator_deg"] = np.inf
    with pytest.raises(ModelError, match=r"NaN/inf .* in 1 of 240 rows \(first: row 3\), "
                                         r"features \['elevator'\]"):
        factory(FS, "y").fit(bad)


@factories
def test_missing_columns_are_named_with_the_available_ones(factory):
    with pytest.raises(FeatureError, match=r"'mach'.* columns \[alpha_rad, elevator_deg"):
        factory(FS, "y").fit(DATA.drop(columns="mach"))
    with pytest.raises(ModelError, match=r"target column 'nope' is not in the data; "
                                         r"columns: alpha_rad, elevator_deg"):
        factory(FS, "nope").fit(DATA)


def test_changed_feature_width_after_fit_raises(fitted):
    names = _input_names(fitted, FS)
    fitted.set_params(features=FS_NARROW)      # fitted state kept (scikit-learn's rule)
    try:
        with pytest.raises(ModelError, match=rf"fitted on {len(names)} features "
                                             rf"\[{', '.join(map(repr, names))}\]; its "
                                             rf"feature set now gives {len(names) - 1}"):
            fitted.predict(DATA)
    finally:
        fitted.set_params(features=FS)         # the fixture is shared by the module


@factories
def test_predict_before_fit_raises(factory):
    est = factory(FS, "y")
    with pytest.raises(ModelError, match=f"this {type(est).__name__} is not fitted yet; "
                                         "call fit first"):
        est.predict(DATA)
    with pytest.raises(ModelError, match="not fitted"):
        est.save("never-written")


def test_numpy_network_array_of_wrong_width_names_expected_and_got():
    pytest.importorskip("keras")
    net = _network(FS, "y").fit(DATA).to_numpy()
    assert net.predict_matrix(FS.evaluate(DATA)).shape == (len(DATA),)
    with pytest.raises(ModelError, match=r"NumpyNetwork expects 3 features \['alpha', "
                                         r"'elevator', 'mach'\]; got 2 columns"):
        net.predict_matrix(np.zeros((5, 2)))
    with pytest.raises(ModelError, match=r"expects a feature matrix \(n, 3\).* shape \[3\]"):
        net.predict_matrix(np.zeros(3))


def test_validation_reads_mappings_and_rejects_bad_targets():
    cols = {"alpha_rad": np.array([0.1, 0.2]), "elevator_deg": np.array([1.0, 2.0]),
            "mach": np.array([0.5, 0.5]), "y": np.array([1.0, 2.0])}
    assert validation.feature_matrix(FS, cols).shape == (2, 3)
    assert np.array_equal(validation.target_vector(cols, "y"), [1.0, 2.0])
    with pytest.raises(ModelError, match="'s' is not numeric"):
        validation.target_vector({"s": np.array(["a", "b"])}, "s")
    dup = pd.DataFrame([[1.0, 2.0]], columns=["y", "y"])
    with pytest.raises(ModelError, match="not a single 1-D column"):
        validation.target_vector(dup, "y")
    with pytest.raises(ValueError, match="is not in the data"):
        validation.target_vector(cols, "z", error=ValueError)
