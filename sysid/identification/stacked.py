"""Stacked training: several coefficient networks trained at once, as one computation.

A stack of ``K`` towers is one Keras model whose every layer holds ``K`` independent
weight matrices, shape ``(K, n_in, n_out)``, applied by one batched matrix product; the
loss is the sum of the towers' mean squared errors. The towers share nothing but the
computation:

- each tower has its own inputs (feature set, zero-padded to the widest), target,
  scalers, seed, initial weights and shuffle of its own training rows;
- the gradient of the summed loss with respect to tower ``k`` is the gradient of tower
  ``k``'s own loss, and Adam updates each weight from its own gradient, so every tower
  follows the path it would follow alone (up to floating-point order);
- each tower keeps its own early stopping (patience, best weights) on its own held-out
  manoeuvres; finished towers are dropped from the computation once they are half of
  it (:data:`COMPACT_FRACTION`; the others' weights and Adam state are carried into a
  smaller stack, so they continue unchanged).

:meth:`CoefficientRegressor.fit <sysid.identification.regressor.CoefficientRegressor.fit>`
is a stack of one, so training a model alone and in a stack run the same code. Why it
pays: a 10 x 128 network at batch 1024 is too small a computation per step for the
machine's matrix units; ``K`` towers per step multiply the work per operation by ``K``
(``python benchmarks/bench_training.py`` prints both rates against the FLOP limit).

Requirements, checked by :func:`fit_stacked`: the towers share the network shape,
activation, learning rate, batch size and epoch limit, and train on the same number of
rows (e.g. models of different coefficients or feature sets on the same manoeuvres, or
seeds of one model); :func:`stack_groups` sorts a list of models into such stacks.
"""

import time

import numpy as np

from ..backend import load_keras
from .networks import (ModelError, Normaliser, build_network, carry_adam_state,
                       split_by_manoeuvre)

__all__ = ["fit_stacked", "iter_stacked", "stack_groups", "EpochResult", "STACK_SHARED_PARAMS",
           "COMPACT_FRACTION"]

#: Finished towers are dropped once they are this share of the stack: each rebuild costs
#: a graph trace (about a second), a finished tower its share of every epoch.
COMPACT_FRACTION = 0.5

#: Constructor arguments every tower of a stack must share.
STACK_SHARED_PARAMS = ("hidden_layers", "units", "activation", "learning_rate",
                       "batch_size", "epochs", "steps_per_execution", "lr_decay")


def _model_error(msg):
    return ModelError(msg)


def _glorot_weights(n_in, hidden_layers, units, rng, n_out=1):
    """Initial ``(W, b)`` per layer: Glorot-uniform kernels, zero biases (Keras' default)."""
    sizes = [n_in] + [units] * hidden_layers + [n_out]
    out = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        lim = np.sqrt(6.0 / (a + b))
        out.append((rng.uniform(-lim, lim, (a, b)).astype("float32"),
                    np.zeros(b, "float32")))
    return out


_LAYER_CLASS = {}


def _tower_dense_class():
    """The Keras layer of ``K`` dense maps on inputs ``(K, batch, n_in)`` (built once)."""
    if "cls" in _LAYER_CLASS:
        return _LAYER_CLASS["cls"]
    keras = load_keras()
    ops = keras.ops

    class TowerDense(keras.layers.Layer):
        def __init__(self, towers, n_in, n_out, activation=None, **kw):
            super().__init__(**kw)
            self.towers, self.n_in, self.n_out = towers, n_in, n_out
            self.activation = keras.activations.get(activation)

        def build(self, input_shape):
            self.kernel = self.add_weight(shape=(self.towers, self.n_in, self.n_out),
                                          initializer="zeros", name="kernel")
            self.bias = self.add_weight(shape=(self.towers, 1, self.n_out),
                                        initializer="zeros", name="bias")

        def call(self, x):
            return self.activation(ops.matmul(x, self.kernel) + self.bias)

    _LAYER_CLASS["cls"] = TowerDense
    return TowerDense


def _stacked_model(towers, n_in, hidden_layers, units, activation, n_terms=0):
    """Input ``(batch, K, n_in + n_terms)``, output ``(batch, K)``.

    The network reads the first ``n_in`` columns; with ``n_terms`` excitation terms in
    the last columns its ``1 + n_terms`` outputs ``g`` give ``g0 + sum_k g_k * term_k``
    (a structured model); without them its one output is the prediction.
    """
    keras = load_keras()
    ops = keras.ops
    dense = _tower_dense_class()
    inp = keras.Input(shape=(towers, n_in + n_terms))
    x = ops.transpose(inp, (1, 0, 2))                               # (K, B, n_in + n_terms)
    z = x[..., :n_in] if n_terms else x
    widths = [n_in] + [units] * hidden_layers
    for k in range(hidden_layers):
        z = dense(towers, widths[k], units, activation)(z)
    z = dense(towers, widths[-1], 1 + n_terms, None)(z)             # (K, B, 1 + n_terms)
    pred = z[..., 0]
    if n_terms:
        pred = pred + ops.sum(z[..., 1:] * x[..., n_in:], axis=-1)
    out = ops.transpose(pred, (1, 0))
    return keras.Model(inp, out)


def _summed_mse(y_true, y_pred):
    # Summed over towers, averaged over the batch by Keras: each tower's gradient is
    # that of its own mean squared error.
    keras = load_keras()
    return keras.ops.sum(keras.ops.square(y_true - y_pred), axis=-1)


def _tower_metric(k):
    keras = load_keras()

    def metric(y_true, y_pred):
        return keras.ops.square(y_true[:, k] - y_pred[:, k])

    metric.__name__ = f"tower_{k}"
    return metric


def _held_rows(est, data, holdout=None):
    """Boolean mask of ``data``'s rows held out for early stopping: the test points in
    ``holdout``, or the model's own ``validation_fraction`` draw from its seed."""
    points = data["test_point"].astype(str).to_numpy()
    if holdout is None:
        return split_by_manoeuvre(points, est.validation_fraction,
                                  np.random.default_rng(est.seed))
    unknown = set(map(str, holdout)) - set(points)
    if unknown:
        raise _model_error(f"hold-out manoeuvres {sorted(unknown)} are not in the "
                           "model's data.")
    return np.isin(points, [str(h) for h in holdout])


class _Tower:
    """One estimator's data and training state inside a stack."""

    def __init__(self, est, data, holdout=None):

        if "test_point" not in data.columns:
            raise _model_error("fit needs a 'test_point' column to hold out whole "
                               "manoeuvres.")
        x, y = est.validated_xy(data)
        if x.shape[0] < 2:
            raise _model_error("fit needs at least two samples.")
        held = _held_rows(est, data, holdout)
        fit_rows = ~held
        if not fit_rows.any():
            raise _model_error("the hold-out leaves no training rows.")
        self.est = est
        # Network inputs first, then the excitation terms of a structured model.
        self.n_in, self.n_terms = est.tower_layout()
        self.x_scaler = est.fit_input_scaler(x[fit_rows])
        self.y_scaler = Normaliser().fit(y[fit_rows, None])
        xs = self.x_scaler.transform(x).astype("float32")
        ys = self.y_scaler.transform(y[:, None])[:, 0].astype("float32")
        self.x_fit, self.y_fit = xs[fit_rows], ys[fit_rows]
        self.x_val, self.y_val = xs[held], ys[held]
        self.held_points = sorted(set(data["test_point"].astype(str)[held]))
        self.shuffle_rng = np.random.default_rng([int(est.seed), 2])
        self.init = _glorot_weights(self.n_in, est.hidden_layers, est.units,
                                    np.random.default_rng([int(est.seed), 1]),
                                    n_out=1 + self.n_terms)
        self.loss, self.val_loss, self.val_mse = [], [], []
        self.best, self.best_weights, self.wait, self.stopped = np.inf, None, 0, None
        self.weights = None               # the tower's latest weights, once it leaves

    def lay_out(self, dest, x, n_in):
        """Write ``x`` (rows of this tower) into ``dest`` ``(rows, n_in + n_terms)``:
        the network inputs from column 0, the excitation terms from column ``n_in``."""
        dest[:, :self.n_in] = x[:, :self.n_in]
        if self.n_terms:
            dest[:, n_in:n_in + self.n_terms] = x[:, self.n_in:]


def _check_compatible(estimators, towers):
    first = estimators[0]
    for est in estimators[1:]:
        for p in STACK_SHARED_PARAMS:
            if getattr(est, p) != getattr(first, p):
                raise _model_error(
                    f"models in one stack must share {p}: {getattr(first, p)!r} against "
                    f"{getattr(est, p)!r}; train them in separate stacks (stack_groups).")
    sizes = {t.x_fit.shape[0] for t in towers}
    if len(sizes) > 1:
        raise _model_error(f"models in one stack must train on the same number of rows; "
                           f"got {sorted(sizes)}. Use stack_groups to sort them.")


def _compile(model, est, n_towers, optimizer=None):
    keras = load_keras()
    model.compile(optimizer=optimizer or keras.optimizers.Adam(est.learning_rate),
                  loss=_summed_mse, metrics=[_tower_metric(k) for k in range(n_towers)],
                  steps_per_execution=est.steps_per_execution)


def _pad(a, shape):
    """``a`` zero-padded at the end of each axis to ``shape``."""
    if a.shape == tuple(shape):
        return a
    return np.pad(a, [(0, n - m) for m, n in zip(a.shape, shape)])


def _set_weights(model, per_tower, n_in, n_out=1):
    """Stack the towers' ``(W, b)`` lists into the model (first kernels' rows and last
    layers' outputs zero-padded: a padded input is zero, a padded output multiplies a
    zero term, so neither changes a tower or receives a gradient)."""
    arrays = []
    last = len(per_tower[0]) - 1
    for layer_k, _ in enumerate(per_tower[0]):
        ws, bs = [], []
        for tw in per_tower:
            w, b = tw[layer_k]
            rows = n_in if layer_k == 0 else w.shape[0]
            cols = n_out if layer_k == last else w.shape[1]
            ws.append(_pad(w, (rows, cols)))
            bs.append(_pad(b, (cols,)))
        arrays.append(np.stack(ws))
        arrays.append(np.stack(bs)[:, None, :])
    model.set_weights(arrays)


def _get_weights(model):
    """Per tower, a list of ``(W, b)`` (padded first kernel) from the stacked model."""
    arrays = model.get_weights()
    k = arrays[0].shape[0]
    return [[(arrays[i][t], arrays[i + 1][t, 0]) for i in range(0, len(arrays), 2)]
            for t in range(k)]


def _carry_over(old_model, new_model, keep):
    """Move the kept towers' weights and Adam state into a smaller model."""
    new_model.set_weights([w[keep] for w in old_model.get_weights()])
    carry_adam_state(old_model.optimizer, new_model.optimizer,
                     new_model.trainable_variables, keep)


def _predict_towers(model, towers, n_in, n_terms=0):
    """Each tower's prediction on its own held-out rows (normalised units); ``n_in`` and
    ``n_terms`` are the stack's widths."""
    keras = load_keras()
    m = max(t.x_val.shape[0] for t in towers)
    if m == 0:
        return [t.y_val for t in towers]
    x = np.zeros((m, len(towers), n_in + n_terms), "float32")
    for k, t in enumerate(towers):
        t.lay_out(x[:t.x_val.shape[0], k], t.x_val, n_in)
    z = np.concatenate([keras.ops.convert_to_numpy(model(x[i:i + 65536], training=False))
                        for i in range(0, m, 65536)], axis=0)
    return [z[:t.x_val.shape[0], k] for k, t in enumerate(towers)]


def fit_stacked(estimators, data, progress=None, compact=True, holdout=None):
    """Train several :class:`~sysid.identification.regressor.CoefficientRegressor` at once.

    Parameters
    ----------
    estimators : sequence of CoefficientRegressor
        Unfitted models sharing :data:`STACK_SHARED_PARAMS`; features, target, seed,
        patience and validation fraction may differ. Only their public interface is
        used: the parameters, ``validated_xy`` (the training arrays),
        ``tower_layout`` and ``fit_input_scaler`` (which columns feed the network,
        which are excitation terms, and their scaling) and ``set_fitted_state`` (the
        trained network, scalers and history). Plain and structured models
        (:class:`~sysid.identification.structured.StructuredRegressor`) may share a
        stack.
    data : pandas.DataFrame or sequence of DataFrame
        The modelling data set (rows of whole manoeuvres, ``test_point`` column), one
        for all or one per model; every model must train on the same number of rows
        (after its early-stopping hold-out).
    progress : sysid.progress.Progress, optional
        Advanced once per epoch of the stack.
    compact : bool
        Drop finished towers from the computation once they are half of it (speed
        only: the result is the same).
    holdout : sequence of collections of str, optional
        Per model, the test points held out for early stopping (instead of the
        ``validation_fraction`` draw), e.g. a cross-validation fold.

    Returns
    -------
    list of CoefficientRegressor
        The same objects, fitted: each as if trained alone (``fit_time_s_`` is the
        stack's wall time, ``stack_size_`` its number of towers).
    """
    for epoch in iter_stacked(estimators, data, compact=compact, holdout=holdout):
        if progress is not None:
            if len(epoch) == 1:
                shown = {"loss": epoch[0].loss, "val_loss": epoch[0].val_loss}
                progress.set_postfix(", ".join(f"{k} {v:.3g}" for k, v in shown.items()
                                               if v is not None))
            progress.update(1)
    return list(estimators)


class EpochResult:
    """One tower's figures after one epoch of :func:`iter_stacked`.

    Attributes
    ----------
    epoch : int
        0-based epoch of the stack.
    loss, val_loss : float or None
        Training and held-out mean squared error in normalised target units (Keras'
        ``loss``/``val_loss``); None once the tower has stopped, ``val_loss`` None
        without held-out rows.
    val_mse : float or None
        The held-out mean squared error in the target's own units.
    stopped : bool
        Early stopping has ended this tower (at this epoch or before).
    """

    __slots__ = ("epoch", "loss", "val_loss", "val_mse", "stopped")

    def __init__(self, epoch, loss, val_loss, val_mse, stopped):
        self.epoch, self.loss, self.val_loss = epoch, loss, val_loss
        self.val_mse, self.stopped = val_mse, stopped


def iter_stacked(estimators, data, compact=True, holdout=None, stop=None):
    """:func:`fit_stacked` one epoch at a time: yields a list of :class:`EpochResult`.

    The estimators are fitted when the generator is exhausted (the loop ends at the epoch
    limit or when every tower has stopped). Closing it early leaves them unfitted.
    ``stop``: optional callable of a tower's index, asked after each yielded epoch for
    every running tower; True stops that tower there, as its early stopping would (a
    grouped CV ends a curve's folds this way), so the stack compacts without it.
    """
    keras = load_keras()

    estimators = list(estimators)
    if not estimators:
        raise _model_error("fit_stacked needs at least one model.")
    datas = list(data) if isinstance(data, (list, tuple)) else [data] * len(estimators)
    if len(datas) != len(estimators):
        raise _model_error(f"fit_stacked got {len(estimators)} models and {len(datas)} "
                           "data sets; give one data set, or one per model.")
    holds = [None] * len(estimators) if holdout is None else list(holdout)
    if len(holds) != len(estimators):
        raise _model_error(f"holdout needs one entry per model ({len(estimators)}).")
    towers = [_Tower(est, d, h) for est, d, h in zip(estimators, datas, holds)]
    _check_compatible(estimators, towers)
    first = estimators[0]
    n_in = max(t.n_in for t in towers)
    n_terms = max(t.n_terms for t in towers)
    n = towers[0].x_fit.shape[0]

    t0 = time.perf_counter()
    keras.utils.set_random_seed(int(first.seed))      # nothing random is left to Keras
    active = list(range(len(towers)))
    model = _stacked_model(len(active), n_in, first.hidden_layers, first.units,
                           first.activation, n_terms)
    _set_weights(model, [t.init for t in towers], n_in, 1 + n_terms)
    _compile(model, first, len(active))
    x_ep = np.zeros((n, len(active), n_in + n_terms), "float32")
    y_ep = np.zeros((n, len(active)), "float32")
    decay = float(getattr(first, "lr_decay", 1.0))
    for epoch in range(int(first.epochs)):
        if decay != 1.0:
            model.optimizer.learning_rate.assign(float(first.learning_rate) * decay ** epoch)
        for j, k in enumerate(active):
            t = towers[k]
            perm = t.shuffle_rng.permutation(n)
            t.lay_out(x_ep[:, j], t.x_fit[perm], n_in)
            y_ep[:, j] = t.y_fit[perm]
        hist = model.fit(x_ep, y_ep, batch_size=first.batch_size, epochs=1, shuffle=False,
                         verbose=0).history
        val = _predict_towers(model, [towers[k] for k in active], n_in, n_terms)
        current = None
        for j, k in enumerate(active):
            t = towers[k]
            if t.stopped is not None:
                continue
            t.loss.append(float(hist[f"tower_{j}"][-1]))
            if t.x_val.shape[0] == 0:
                continue
            vl = float(np.mean((val[j].astype(float) - t.y_val) ** 2))
            t.val_loss.append(vl)
            t.val_mse.append(vl * float(t.y_scaler.scale_[0]) ** 2)
            if current is None:
                current = _get_weights(model)
            # Keras' EarlyStopping, per tower: patience epochs without improvement.
            t.wait += 1
            if vl < t.best:
                t.best, t.wait = vl, 0
                t.best_weights = current[j]
            elif t.wait >= t.est.patience and epoch > 0:
                t.stopped = epoch
        yield [EpochResult(epoch, t.loss[-1] if len(t.loss) == epoch + 1 else None,
                           t.val_loss[-1] if len(t.val_loss) == epoch + 1 else None,
                           t.val_mse[-1] if len(t.val_mse) == epoch + 1 else None,
                           t.stopped is not None) for t in towers]
        if stop is not None:
            for k in active:
                if towers[k].stopped is None and stop(k):
                    towers[k].stopped = epoch
        running = [k for k in active if towers[k].stopped is None]
        if not running:
            break
        if compact and len(active) - len(running) >= COMPACT_FRACTION * len(active):
            current = _get_weights(model)
            for j, k in enumerate(active):
                if towers[k].stopped is not None:
                    towers[k].weights = current[j]
            keep = [j for j, k in enumerate(active) if towers[k].stopped is None]
            small = _stacked_model(len(running), n_in, first.hidden_layers, first.units,
                                   first.activation, n_terms)
            _compile(small, first, len(running))
            _carry_over(model, small, np.asarray(keep))
            model, active = small, running
            x_ep = np.zeros((n, len(active), n_in + n_terms), "float32")
            y_ep = np.zeros((n, len(active)), "float32")
    final = _get_weights(model)
    for j, k in enumerate(active):
        towers[k].weights = final[j]
    elapsed = time.perf_counter() - t0

    for t in towers:
        _finish(t, t.best_weights if t.best_weights is not None else t.weights, elapsed,
                len(towers))


def _finish(tower, weights, elapsed, stack_size):
    """Give the estimator its tower as a plain Sequential network and its history
    (through its public ``set_fitted_state``)."""
    est = tower.est
    n_out = 1 + tower.n_terms
    model = build_network(tower.n_in, est.hidden_layers, est.units, est.activation,
                          n_outputs=n_out)
    flat = []
    last = len(weights) - 1
    for i, (w, b) in enumerate(weights):
        w = w[:tower.n_in] if i == 0 else w
        flat += [w[:, :n_out], b[:n_out]] if i == last else [w, b]
    model.set_weights(flat)
    history = {"loss": list(tower.loss)}
    if tower.val_loss:
        history["val_loss"] = list(tower.val_loss)
    est.set_fitted_state(model, tower.x_scaler, tower.y_scaler, history,
                         tower.held_points, fit_time_s=elapsed, stack_size=stack_size)


def stack_groups(estimators, data, max_towers=None, holdout=None):
    """Sort models into stacks :func:`fit_stacked` accepts; returns lists of indices.

    Models go together when they share :data:`STACK_SHARED_PARAMS` and their number of
    training rows after the hold-out (``data``: one DataFrame, or one per model;
    ``holdout`` as in :func:`fit_stacked`). The order within a stack is the input order;
    ``max_towers`` caps a stack's size.
    """
    datas = list(data) if isinstance(data, (list, tuple)) else [data] * len(estimators)
    holds = [None] * len(estimators) if holdout is None else list(holdout)
    groups = {}
    for i, (est, d, h) in enumerate(zip(estimators, datas, holds)):
        held = _held_rows(est, d, h)
        key = (tuple(getattr(est, p) for p in STACK_SHARED_PARAMS), int((~held).sum()))
        groups.setdefault(key, []).append(i)
    out = []
    for members in groups.values():
        step = max_towers or len(members)
        out += [members[i:i + step] for i in range(0, len(members), step)]
    return out
