"""Stacked training equals separate training (same seeds), and its preconditions."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("keras")

from sysid.identification.features import custom  # noqa: E402
from sysid.identification.regressor import CoefficientRegressor, ModelError  # noqa: E402
from sysid.identification.stacked import fit_stacked, stack_groups  # noqa: E402

from .test_regressor import _synthetic  # noqa: E402

FS3 = custom("three", ("alpha", "elevator", "mach"))
FS2 = custom("two", ("alpha", "elevator"))
SMALL = dict(hidden_layers=3, units=32, batch_size=128, epochs=12)


def _towers(data):
    data = data.assign(y2=np.sin(3 * data["alpha_rad"]) + 0.01 * data["elevator_deg"])
    # Different feature sets (3 and 2 inputs), targets, seeds and patiences. All hold out
    # 2 of 6 equally long manoeuvres, so they train on the same number of rows.
    return data, [CoefficientRegressor(FS3, "y", seed=0, patience=2, **SMALL),
                  CoefficientRegressor(FS2, "y2", seed=1, patience=1, **SMALL),
                  CoefficientRegressor(FS2, "y", seed=2, patience=100, **SMALL)]


def test_stacked_equals_separate_training():
    data, stacked = _towers(_synthetic(6, 256))
    _, alone = _towers(_synthetic(6, 256))
    fit_stacked(stacked, data)
    for s, a in zip(stacked, alone):
        a.fit(data)
        assert s.stack_size_ == 3 and a.stack_size_ == 1
        assert s.held_out_points_ == a.held_out_points_
        assert s.epochs_run_ == a.epochs_run_
        # Measured bit-identical on TensorFlow's CPU kernels; the tolerances allow for
        # another backend's order of floating-point operations.
        assert_allclose(s.history_["val_loss"], a.history_["val_loss"], rtol=2e-4)
        assert_allclose(s.history_["loss"], a.history_["loss"], rtol=2e-4)
        assert_allclose(s.predict(data), a.predict(data), rtol=0, atol=2e-4)
    # Early stopping is per tower (measured: 6, 9 and 12 epochs); after the second stop
    # the stack compacted and trained the patient tower alone, carrying its Adam state.
    epochs = [s.epochs_run_ for s in stacked]
    assert epochs[0] < epochs[1] < epochs[2] == SMALL["epochs"], epochs


def test_stack_needs_shared_settings_and_equal_rows():
    data = _synthetic(6, 100)
    a = CoefficientRegressor(FS3, "y", **SMALL)
    b = CoefficientRegressor(FS3, "y", **{**SMALL, "units": 16})
    with pytest.raises(ModelError, match="share units"):
        fit_stacked([a, b], data)
    c = CoefficientRegressor(FS3, "y", **SMALL)
    d = CoefficientRegressor(FS3, "y", validation_fraction=0.0, **SMALL)
    with pytest.raises(ModelError, match="same number of rows"):
        fit_stacked([c, d], data)
    assert stack_groups([a, b, c, d], data) == [[0, 2], [1], [3]]
    assert stack_groups([a, c], data, max_towers=1) == [[0], [1]]
    with pytest.raises(ModelError, match="one per model"):
        fit_stacked([a, c], [data])


def test_learning_rate_decay_per_epoch_is_applied_and_stacks():
    """lr_decay=d trains epoch k at lr * d**k: a stack with decay equals the same models
    alone, and differs from the constant-rate training."""
    data = _synthetic(6, 256)
    decay = dict(SMALL, epochs=5, lr_decay=0.5, validation_fraction=0.0)
    stacked = [CoefficientRegressor(FS2, "y", seed=s, **decay) for s in (0, 1)]
    alone = [CoefficientRegressor(FS2, "y", seed=s, **decay) for s in (0, 1)]
    fit_stacked(stacked, data)
    for s, a in zip(stacked, alone):
        a.fit(data)
        assert_allclose(s.history_["loss"], a.history_["loss"], rtol=2e-4)
    const = CoefficientRegressor(FS2, "y", seed=0, **dict(decay, lr_decay=1.0)).fit(data)
    assert abs(const.history_["loss"][-1] - stacked[0].history_["loss"][-1]) > 1e-6
    assert stack_groups([stacked[0], const], data) == [[0], [1]]
    assert CoefficientRegressor(FS2, "y", **decay).get_params()["lr_decay"] == 0.5


def test_a_tower_stopped_from_outside_leaves_the_others_unchanged():
    """``iter_stacked(stop=...)`` ends a tower at the epoch it is told (a grouped CV's
    ended curve); the stack compacts and the others train on as they would alone."""
    from sysid.identification.stacked import iter_stacked

    data = _synthetic(6, 256)
    cfg = dict(SMALL, epochs=8, validation_fraction=0.0)
    stacked = [CoefficientRegressor(FS2, "y", seed=s, **cfg) for s in (0, 1, 2)]
    seen = []
    for epoch in iter_stacked(stacked, data, stop=lambda k: k == 1 and len(seen) >= 3):
        seen.append([r.stopped for r in epoch])
    assert len(seen) == 8
    assert [s[1] for s in seen] == [False] * 3 + [True] * 5
    assert len(stacked[1].history_["loss"]) == 3
    for k in (0, 2):
        alone = CoefficientRegressor(FS2, "y", seed=k, **cfg).fit(data)
        assert len(stacked[k].history_["loss"]) == 8
        assert_allclose(stacked[k].history_["loss"], alone.history_["loss"], rtol=2e-4)
        assert_allclose(stacked[k].predict(data), alone.predict(data), rtol=0, atol=2e-4)
