"""The Keras coefficient regressor: accuracy on a known function, save/load, seeds."""

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("keras")

from sysid.identification.features import LONGITUDINAL_FS1, custom  # noqa: E402
from sysid.identification.networks import split_by_manoeuvre as _split_by_manoeuvre  # noqa: E402
from sysid.identification.regressor import (  # noqa: E402
    CoefficientRegressor,
    ModelError,
    Normaliser,
)


def _synthetic(n_manoeuvres=6, n=600, seed=0):
    """A smooth synthetic 'coefficient' of alpha and elevator over several manoeuvres."""
    rng = np.random.default_rng(seed)
    frames = []
    for k in range(n_manoeuvres):
        t = np.arange(n) * 0.01
        alpha = np.radians(4 + 3 * np.sin(2 * np.pi * (0.3 + 0.05 * k) * t + k))
        el = -2 + 2 * np.sin(2 * np.pi * 0.7 * t + 0.5 * k)
        frames.append(pd.DataFrame({
            "alpha_rad": alpha, "elevator_deg": el, "mach": np.full(n, 0.4 + 0.05 * k),
            "test_point": f"m{k}", "y": -0.1 * np.degrees(alpha) ** 1.5 / 10 + 0.02 * el
            + 0.01 * np.sin(np.degrees(alpha) / 3)}))
    del rng
    return pd.concat(frames, ignore_index=True)


FS = custom("synthetic", ("alpha", "elevator", "mach"))


def test_normaliser_uses_training_statistics_only():
    x = np.array([[1.0, 5.0], [3.0, 5.0]])
    nz = Normaliser().fit(x)
    assert_allclose(nz.mean_, [2.0, 5.0])
    assert_allclose(nz.scale_, [1.0, 1.0])          # constant column keeps scale 1
    assert_allclose(nz.transform([[4.0, 6.0]]), [[2.0, 1.0]])
    assert_allclose(nz.inverse_transform(nz.transform(x)), x)


def test_hold_out_is_whole_manoeuvres():
    groups = np.repeat(np.array(["a", "b", "c", "d", "e"]), 10)
    held = _split_by_manoeuvre(groups, 0.4, np.random.default_rng(0))
    assert set(groups[held]).isdisjoint(set(groups[~held]))
    assert len(set(groups[held])) == 2
    single = _split_by_manoeuvre(np.array(["a"] * 10), 0.2, np.random.default_rng(0))
    assert single.tolist() == [False] * 8 + [True] * 2      # the record's last 20 %


def test_default_network_reaches_stated_accuracy_on_a_smooth_function():
    """Regression guard: the thesis network (10 x 128 ReLU, Adam, MSE) fits a smooth
    synthetic coefficient (standard deviation ~0.06) on an unseen manoeuvre to an RMSE
    of 2.0e-3 (measured, seed 1, early stop after 35 epochs); the bound is 6e-3, far
    below the 0.06 of a network that learnt nothing."""
    data = _synthetic()
    train, test = data[data.test_point != "m5"], data[data.test_point == "m5"]
    est = CoefficientRegressor(FS, "y", epochs=60, patience=15, batch_size=256, seed=1)
    assert est.fit(train) is est
    m = est.evaluate(test)
    assert m["rmse"] < 6e-3, m
    assert est.score(test) == m["r2"] and m["r2"] > 0.99


def test_save_load_predicts_identically_and_seeds_repeat(tmp_path):
    data = _synthetic(4, 300)
    kw = dict(hidden_layers=2, units=16, epochs=5, batch_size=128, seed=3)
    a = CoefficientRegressor(FS, "y", **kw).fit(data)
    b = CoefficientRegressor(FS, "y", **kw).fit(data)
    assert_allclose(a.predict(data), b.predict(data), rtol=0, atol=0)   # same seed
    a.save(tmp_path / "m")
    c = CoefficientRegressor.load(tmp_path / "m")
    assert np.array_equal(c.predict(data), a.predict(data))
    assert c.get_params() == a.get_params()
    assert c.feature_names_in_ == ("alpha", "elevator", "mach")


def test_errors(tmp_path):
    data = _synthetic(2, 100)
    est = CoefficientRegressor(LONGITUDINAL_FS1, "y", epochs=1)
    with pytest.raises(ModelError, match="not fitted"):
        est.predict(data)
    from sysid.identification.features import FeatureError
    with pytest.raises(FeatureError, match="beta"):
        est.fit(data)                     # the thesis set needs beta, q, ... columns
    with pytest.raises(ModelError, match="target"):
        CoefficientRegressor(FS, "nope", epochs=1).fit(data)
    with pytest.raises(ModelError, match="test_point"):
        CoefficientRegressor(FS, "y", epochs=1).fit(data.drop(columns="test_point"))
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "model.json").write_text("{not json")
    with pytest.raises(ModelError, match="Delete the folder"):
        CoefficientRegressor.load(tmp_path / "bad")


def test_numpy_export_predicts_as_keras():
    """The NumPy network equals Keras up to float32 rounding (1e-5 of the target's
    spread), from a DataFrame and from a mapping of column arrays alike."""
    data = _synthetic(4, 300)
    est = CoefficientRegressor(FS, "y", hidden_layers=3, units=32, epochs=5,
                               batch_size=128, seed=2).fit(data)
    net = est.to_numpy()
    keras_pred = est.predict(data)
    spread = data["y"].std()
    assert_allclose(net.predict(data), keras_pred, rtol=0, atol=1e-5 * spread)
    cols = {c: data[c].to_numpy() for c in ("alpha_rad", "elevator_deg", "mach")}
    assert np.array_equal(net.predict(cols), net.predict(data))
    assert net.n_params == est.n_params_ == 3 * 32 + 32 + 2 * (32 * 32 + 32) + 33
    with pytest.raises(ModelError, match="activation"):
        type(net)(FS, net.weights, net.biases, "swish_v9", net.x_scaler, net.y_scaler)
