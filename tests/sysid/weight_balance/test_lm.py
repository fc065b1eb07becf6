"""Levenberg–Marquardt training: known least-squares answers, stopping rules, errors.

Speed, informally (2-core CPU; one Jacobian of a float32 2-10-1 tanh net, 41 weights):
the forward-mode Jacobian used by ``fit_lm`` (``ForwardAccumulator`` under
``tf.vectorized_map`` over one-hot tangents) took about 1.2 ms for 200 samples and 5 ms
for 2000, against 2.7 ms and 207 ms for ``GradientTape.jacobian(...,
experimental_use_pfor=True)`` on all samples at once (its memory grows with the square
of the samples) and 21 ms for the same in chunks of 256 samples. The whole nonlinear fit
below (7 iterations) takes well under a second. No timing is asserted.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

keras = pytest.importorskip("keras")

from sysid.errors import SysidError  # noqa: E402
from sysid.weight_balance.lm import (  # noqa: E402
    STOP_REASONS,
    LMError,
    LMResult,
    fit_lm,
    flatten_weights,
    set_flat_weights,
)

F64 = "float64"


def _linear_model(n_in=3, n_out=1):
    return keras.Sequential([keras.Input((n_in,), dtype=F64),
                             keras.layers.Dense(n_out, dtype=F64)])


def _tanh_net(n_in=2, hidden=3):
    return keras.Sequential([keras.Input((n_in,), dtype=F64),
                             keras.layers.Dense(hidden, activation="tanh", dtype=F64),
                             keras.layers.Dense(1, dtype=F64)])


# Known weights of the 2-3-1 teacher: kernel (2x3), bias (3), kernel (3x1), bias (1).
TEACHER = np.r_[[1.0, -0.5, 0.8, 0.3, 0.9, -1.1], [0.2, -0.4, 0.1], [1.5, -1.0, 0.8], [0.3]]


def _teacher_data(n=100, seed=0):
    teacher = _tanh_net()
    set_flat_weights(teacher, TEACHER)
    x = np.random.default_rng(seed).uniform(-2.0, 2.0, (n, 2))
    return x, keras.ops.convert_to_numpy(teacher(x))


def _linear_data(n=200, seed=0, noise=1e-3):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1.0, 1.0, (n, 3))
    y = x @ np.array([1.5, -2.0, 0.5]) + 0.3 + noise * rng.normal(size=n)
    return x, y


def _mse(model, x, y):
    out = keras.ops.convert_to_numpy(model(x)).reshape(-1)
    return float(np.mean((out - np.asarray(y).reshape(-1)) ** 2))


def test_linear_least_squares_matches_lstsq():
    x, y = _linear_data()
    model = _linear_model()
    set_flat_weights(model, np.zeros(4))
    res = fit_lm(model, x, y)
    expected = np.linalg.lstsq(np.c_[x, np.ones(len(x))], y, rcond=None)[0]
    assert isinstance(res, LMResult)
    assert res.reason in ("gradient", "step")
    assert res.iterations <= 5
    assert_allclose(res.weights, expected, rtol=1e-8, atol=0)
    assert_allclose(flatten_weights(model), res.weights, rtol=0, atol=0)
    # the cost is half the sum of squares at the returned weights
    r = np.c_[x, np.ones(len(x))] @ expected - y
    assert_allclose(res.cost, 0.5 * r @ r, rtol=1e-9)
    assert len(res.history) == res.iterations + 1


def test_weighted_multi_output_least_squares():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(80, 3))
    y = x @ rng.normal(size=(3, 2)) + rng.normal(size=2) + 0.1 * rng.normal(size=(80, 2))
    s = rng.uniform(0.5, 2.0, 80)
    model = _linear_model(3, 2)
    set_flat_weights(model, np.zeros(8))
    res = fit_lm(model, x, y, sample_weight=s)
    a = np.c_[x, np.ones(80)] * np.sqrt(s)[:, None]
    coef = np.linalg.lstsq(a, y * np.sqrt(s)[:, None], rcond=None)[0]   # (4, 2)
    assert_allclose(res.weights, np.r_[coef[:3].ravel(), coef[3]], rtol=1e-8, atol=1e-12)


def test_nonlinear_fit_recovers_the_teacher():
    x, y = _teacher_data()
    model = _tanh_net()
    set_flat_weights(model, TEACHER + 0.3 * np.random.default_rng(5).normal(size=TEACHER.size))
    res = fit_lm(model, x, y, tol_grad=1e-14, max_iter=50)
    assert res.cost < 1e-20
    assert res.iterations < 20
    assert _mse(model, x, y) < 1e-24
    assert_allclose(keras.ops.convert_to_numpy(model(x)), y, rtol=0, atol=1e-10)
    assert_allclose(res.weights, TEACHER, rtol=0, atol=1e-8)
    history = np.array(res.history)
    assert np.all(np.diff(history) <= 0.0)
    assert history[0] > 1e-3

    # deterministic: the same start gives bit-identical results
    set_flat_weights(model, TEACHER + 0.3 * np.random.default_rng(5).normal(size=TEACHER.size))
    again = fit_lm(model, x, y, tol_grad=1e-14, max_iter=50)
    assert_array_equal(again.weights, res.weights)
    assert again.history == res.history


def test_float32_model_trains():
    x, y = _teacher_data()
    model = keras.Sequential([keras.Input((2,)), keras.layers.Dense(3, activation="tanh"),
                              keras.layers.Dense(1)])
    set_flat_weights(model, TEACHER + 0.3 * np.random.default_rng(5).normal(size=TEACHER.size))
    res = fit_lm(model, x, y, max_iter=30)
    assert res.weights.dtype == np.float64
    assert_array_equal(res.weights, flatten_weights(model))
    assert 2 * res.cost / len(x) < 1e-8
    assert np.all(np.diff(res.history) <= 0.0)


def test_stops_at_the_noise_floor():
    x, y = _teacher_data()
    sigma = 0.05
    noise = np.random.default_rng(11).normal(size=y.shape)
    noise *= sigma / np.sqrt(np.mean(noise ** 2))      # the teacher's MSE is exactly sigma^2
    start = TEACHER + 0.3 * np.random.default_rng(5).normal(size=TEACHER.size)
    model = _tanh_net()
    set_flat_weights(model, start)
    res = fit_lm(model, x, y + noise, noise_floor=sigma ** 2, max_iter=100)
    assert res.reason == "noise_floor"
    assert res.iterations < 100
    mse = 2.0 * np.array(res.history) / len(x)
    assert mse[-1] <= sigma ** 2 < mse[-2]            # stops at the first iteration below
    assert_allclose(_mse(model, x, y + noise), mse[-1], rtol=1e-10)

    set_flat_weights(model, start)
    full = fit_lm(model, x, y + noise, max_iter=100)
    assert full.iterations > res.iterations
    assert full.cost < res.cost


def test_validation_early_stopping_restores_the_best_weights():
    # Training targets sin(2x), validation prefers half its amplitude: validation first
    # improves, then worsens as the fit proceeds.
    x = np.linspace(-2.0, 2.0, 60)[:, None]
    x_val = np.linspace(-2.0, 2.0, 41)[:, None]
    y, y_val = np.sin(2 * x), 0.5 * np.sin(2 * x_val)
    model = _tanh_net(n_in=1, hidden=8)
    start = 0.5 * np.random.default_rng(3).normal(size=25)
    set_flat_weights(model, start)
    max_fail = 3
    res = fit_lm(model, x, y, x_val=x_val, y_val=y_val, max_fail=max_fail, max_iter=100)
    assert res.reason == "validation"
    best_iteration = res.iterations - max_fail
    assert best_iteration >= 1
    assert_array_equal(flatten_weights(model), res.weights)

    # The deterministic run stopped at the best iteration gives the same weights...
    set_flat_weights(model, start)
    at_best = fit_lm(model, x, y, max_iter=best_iteration)
    assert at_best.reason == "max_iter"
    assert_allclose(res.weights, at_best.weights, rtol=1e-12, atol=1e-14)
    assert_allclose(res.cost, at_best.cost, rtol=1e-12)
    assert res.history[:best_iteration + 1] == at_best.history
    best_val = _mse(model, x_val, y_val)
    # ...which beat the weights training had reached when it stopped, and the start.
    set_flat_weights(model, start)
    last = fit_lm(model, x, y, max_iter=res.iterations)
    assert last.history == res.history
    assert best_val < _mse(model, x_val, y_val)
    set_flat_weights(model, start)
    assert best_val < _mse(model, x_val, y_val)


def test_non_trainable_weights_are_untouched():
    model = keras.Sequential([
        keras.Input((2,), dtype=F64),
        keras.layers.Dense(4, activation="tanh", trainable=False, dtype=F64, name="frozen"),
        keras.layers.BatchNormalization(dtype=F64, name="bn"),
        keras.layers.Dense(1, dtype=F64, name="head"),
    ])
    frozen = [w.copy() for w in model.get_layer("frozen").get_weights()]
    bn = model.get_layer("bn")
    moving = [keras.ops.convert_to_numpy(v).copy() for v in bn.non_trainable_variables]
    assert flatten_weights(model).size == 4 + 4 + 4 + 1      # gamma, beta, kernel, bias
    x, y = _teacher_data(60)
    before = flatten_weights(model)
    res = fit_lm(model, x, y, max_iter=5)
    assert res.iterations >= 1
    assert not np.array_equal(before, res.weights)
    for a, b in zip(frozen, model.get_layer("frozen").get_weights()):
        assert_array_equal(a, b)
    for a, v in zip(moving, bn.non_trainable_variables):
        assert_array_equal(a, keras.ops.convert_to_numpy(v))


def test_flat_weights_round_trip():
    model = _tanh_net()
    w = np.arange(TEACHER.size, dtype=float) / 7.0
    set_flat_weights(model, w)
    assert_array_equal(flatten_weights(model), w)
    assert_array_equal(model.layers[0].get_weights()[0], w[:6].reshape(2, 3))
    with pytest.raises(LMError):
        set_flat_weights(model, w[:-1])
    with pytest.raises(LMError):
        set_flat_weights(model, np.full(w.size, np.nan))


def test_bad_input_raises():
    x, y = _linear_data(20)
    model = _linear_model()
    start = flatten_weights(model)
    bad_x = x.copy()
    bad_x[3, 1] = np.nan
    bad_y = y.copy()
    bad_y[5] = np.inf
    cases = [
        {"x": bad_x, "y": y},
        {"x": x, "y": bad_y},
        {"x": x, "y": y[:-1]},  # sample counts differ
        {"x": x, "y": np.c_[y, y]},  # output shape differs
        {"x": x[:, :2], "y": y},  # input width differs
        {"x": x, "y": y, "max_iter": 0},
        {"x": x, "y": y, "max_iter": 2.5},
        {"x": x, "y": y, "mu0": -1.0},
        {"x": x, "y": y, "mu_inc": 0.5},
        {"x": x, "y": y, "max_fail": 0},
        {"x": x, "y": y, "noise_floor": -1.0},
        {"x": x, "y": y, "x_val": x},  # y_val missing
        {"x": x, "y": y, "x_val": x, "y_val": bad_y},
        {"x": x, "y": y, "sample_weight": np.ones(19)},
        {"x": x, "y": y, "sample_weight": -np.ones(20)},
    ]
    for kwargs in cases:
        data = {k: kwargs.pop(k) for k in ("x", "y")}
        with pytest.raises(LMError):
            fit_lm(model, data["x"], data["y"], **kwargs)
    assert_array_equal(flatten_weights(model), start)
    assert issubclass(LMError, SysidError) and issubclass(LMError, ValueError)
    assert "validation" in STOP_REASONS and len(STOP_REASONS) == 7
