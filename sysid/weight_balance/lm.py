"""Levenberg–Marquardt training of small Keras models (MATLAB's ``trainlm``).

:func:`fit_lm` minimises the (optionally sample-weighted) sum of squared residuals
``r = model(x) - y`` over the flattened trainable weights of a Keras model. Each
iteration computes the Jacobian ``J`` of the residuals with respect to the weights once
(TensorFlow forward-mode automatic differentiation), then solves the damped normal
equations

.. math:: (J^T J + \\mu I)\\,\\Delta w = -J^T r

in float64 with SciPy's Cholesky factorisation, retrying with a larger damping ``mu``
(without recomputing ``J``) until the cost decreases, exactly as ``trainlm`` does. It is
meant for networks of up to a few hundred weights, where ``J^T J`` is small and the
second-order steps converge in tens of iterations instead of thousands of Adam epochs.

The models themselves stay backend-agnostic Keras; only this training utility uses
TensorFlow (imported lazily), so :func:`fit_lm` needs ``KERAS_BACKEND=tensorflow``.
:func:`flatten_weights` and :func:`set_flat_weights` work with any backend.

Precision: the normal equations are always solved in float64, but the model is
evaluated in its own dtype. A float32 model (Keras' default) therefore reaches costs
only down to float32 round-off; build the layers with ``dtype="float64"`` (or call
``keras.config.set_floatx("float64")`` before building) for results accurate to float64.

Everything is deterministic: there is no randomness inside :func:`fit_lm`, so the same
model weights and data always give the same result.
"""

from dataclasses import dataclass

import numpy as np

from ..backend import load_keras, load_tensorflow
from ..errors import SysidError

__all__ = [
    "STOP_REASONS",
    "LMError",
    "LMResult",
    "fit_lm",
    "flatten_weights",
    "set_flat_weights",
]

#: Every value :attr:`LMResult.reason` can take.
STOP_REASONS = ("gradient", "step", "cost", "max_iter", "noise_floor", "mu_max",
                "validation")

# Upper bound on Jacobian entries (residuals x weights) computed in one TensorFlow call;
# larger data sets are processed in chunks of samples to bound the memory.
_CHUNK_ENTRIES = 2 ** 21


class LMError(SysidError, ValueError):
    """Levenberg–Marquardt training cannot proceed with the given model, data or settings."""


@dataclass(frozen=True)
class LMResult:
    """The outcome of :func:`fit_lm`.

    Attributes
    ----------
    weights : numpy.ndarray
        The final flat vector of trainable weights (float64, in the order of
        :func:`flatten_weights`); the model holds exactly these values on return.
    cost : float
        The cost at :attr:`weights`: **half the sum of squared residuals**,
        ``0.5 * sum(sample_weight * r**2)`` over all outputs of all samples (not the
        mean). The mean squared error is ``2 * cost / r.size`` without sample weights.
    history : tuple of float
        The training cost before the first iteration (``history[0]``) and after each
        iteration, so ``len(history) == iterations + 1``. It never increases, since only
        steps that decrease the cost are accepted. With validation data the returned
        :attr:`cost` may be larger than ``history[-1]`` (best-validation weights).
    iterations : int
        The number of iterations done (Jacobian evaluations followed by a step search).
    reason : str
        Why training stopped, one of :data:`STOP_REASONS`: ``'gradient'`` (gradient norm
        below ``tol_grad``), ``'step'`` (step below ``tol_step``), ``'cost'`` (cost at or
        below ``tol_cost``), ``'max_iter'``, ``'noise_floor'`` (MSE at or below
        ``noise_floor``), ``'mu_max'`` (no decreasing step before ``mu`` exceeded
        ``mu_max``) or ``'validation'`` (``max_fail`` iterations without a validation
        improvement).
    """

    weights: np.ndarray
    cost: float
    history: tuple
    iterations: int
    reason: str


def _to_numpy(v):
    keras = load_keras()

    return np.asarray(keras.ops.convert_to_numpy(v))


def flatten_weights(model):
    """The model's trainable weights as one flat float64 vector.

    Parameters
    ----------
    model : keras.Model
        A built Keras model (or layer).

    Returns
    -------
    numpy.ndarray
        The concatenation of ``model.trainable_variables``, each flattened in C order, as
        a new float64 array. Non-trainable variables (frozen layers, batch-normalisation
        statistics) are not included.
    """
    variables = list(model.trainable_variables)
    if not variables:
        return np.zeros(0)
    return np.concatenate([_to_numpy(v).astype(np.float64).ravel() for v in variables])


def set_flat_weights(model, flat):
    """Assign a flat vector (as from :func:`flatten_weights`) to the trainable weights.

    Parameters
    ----------
    model : keras.Model
        The model whose ``trainable_variables`` are assigned; non-trainable variables
        are left untouched.
    flat : array_like
        The 1-D vector of all trainable weights, cast to each variable's dtype.

    Raises
    ------
    LMError
        If ``flat`` is not a finite 1-D vector of the right length.
    """
    variables = list(model.trainable_variables)
    flat = np.asarray(flat, dtype=np.float64)
    sizes = [int(np.prod(v.shape)) for v in variables]
    if flat.ndim != 1 or flat.size != sum(sizes):
        raise LMError(f"expected a flat vector of {sum(sizes)} weights, got shape "
                      f"{flat.shape}")
    if not np.all(np.isfinite(flat)):
        raise LMError("the weight vector contains NaN or infinite values")
    offset = 0
    for v, k in zip(variables, sizes):
        v.assign(flat[offset:offset + k].reshape(tuple(v.shape)).astype(v.dtype))
        offset += k


def _check_data(x, y, name_x, name_y):
    """Finite float64 arrays with matching numbers of samples."""
    try:
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise LMError(f"{name_x} and {name_y} must be numeric arrays: {exc}") from exc
    if x.ndim < 1 or x.shape[0] == 0:
        raise LMError(f"{name_x} needs at least one sample (shape {x.shape})")
    if y.ndim < 1 or y.shape[0] != x.shape[0]:
        raise LMError(f"{name_x} has {x.shape[0]} samples but {name_y} has shape {y.shape}")
    if not np.all(np.isfinite(x)):
        raise LMError(f"{name_x} contains NaN or infinite values")
    if not np.all(np.isfinite(y)):
        raise LMError(f"{name_y} contains NaN or infinite values")
    return x, y


def _match_target(out_shape, y, name):
    """``y`` reshaped to the model output shape, accepting (N,) against (N, 1)."""
    if y.shape == tuple(out_shape):
        return y
    if y.size == int(np.prod(out_shape)) and (y.ndim == 1 or len(out_shape) == 1):
        return y.reshape(out_shape)
    raise LMError(f"{name} has shape {y.shape} but the model outputs {tuple(out_shape)}")


def _check_settings(max_iter, mu0, mu_inc, mu_dec, mu_max, tol_grad, tol_step, tol_cost,
                    noise_floor, max_fail):
    def is_int(v):
        return isinstance(v, (int, np.integer)) and not isinstance(v, bool)

    if not is_int(max_iter) or max_iter < 1:
        raise LMError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    if not is_int(max_fail) or max_fail < 1:
        raise LMError(f"max_fail must be an integer >= 1, got {max_fail!r}")
    try:
        _check_numbers(mu0, mu_inc, mu_dec, mu_max, tol_grad, tol_step, tol_cost,
                       noise_floor)
    except TypeError as exc:
        raise LMError(f"the damping factors and tolerances must be numbers: {exc}") from exc


def _check_numbers(mu0, mu_inc, mu_dec, mu_max, tol_grad, tol_step, tol_cost, noise_floor):
    checks = [
        (np.isfinite(mu0) and mu0 > 0, f"mu0 must be > 0, got {mu0!r}"),
        (np.isfinite(mu_inc) and mu_inc > 1, f"mu_inc must be > 1, got {mu_inc!r}"),
        (0 < mu_dec < 1, f"mu_dec must be in (0, 1), got {mu_dec!r}"),
        (mu_max >= mu0, f"mu_max ({mu_max!r}) must be >= mu0 ({mu0!r})"),
        (tol_grad >= 0, f"tol_grad must be >= 0, got {tol_grad!r}"),
        (tol_step >= 0, f"tol_step must be >= 0, got {tol_step!r}"),
        (tol_cost >= 0, f"tol_cost must be >= 0, got {tol_cost!r}"),
        (noise_floor is None or noise_floor >= 0,
         f"noise_floor must be None or >= 0, got {noise_floor!r}"),
    ]
    for ok, message in checks:
        if not ok:
            raise LMError(message)


class _Evaluator:
    """Model outputs and output Jacobians in TensorFlow, chunked over samples.

    The Jacobian is computed in forward mode: one Jacobian-vector product per weight,
    vectorised with ``tf.vectorized_map`` over the one-hot tangents. Its cost and memory
    grow as (samples x weights), whereas reverse mode (``GradientTape.jacobian`` with
    ``experimental_use_pfor``) vectorises one backward pass per residual and grows with
    the square of the number of samples in a chunk.
    """

    def __init__(self, model):
        tf = load_tensorflow()

        self.model = model
        self.variables = list(model.trainable_variables)
        self.n_weights = sum(int(np.prod(v.shape)) for v in self.variables)
        self.dtype = self.variables[0].dtype
        try:
            self.input_dtype = model.inputs[0].dtype
        except (AttributeError, IndexError, TypeError, ValueError):
            self.input_dtype = self.dtype
        variables = self.variables
        primals = [getattr(v, "value", v) for v in variables]
        n_weights = self.n_weights

        def call(x):
            out = model(x, training=False)
            if not tf.is_tensor(out):
                raise LMError("fit_lm needs a model with a single output tensor")
            return out

        @tf.function(reduce_retracing=True)
        def predict(x):
            return call(x)

        @tf.function(reduce_retracing=True)
        def jacobian(x):
            tangents, offset = [], 0
            for v in variables:
                k = int(np.prod(v.shape))
                # row i is the one-hot tangent of flat weight i restricted to v
                cols = tf.one_hot(tf.range(n_weights) - offset, k, dtype=v.dtype)
                tangents.append(tf.reshape(cols, [n_weights] + list(v.shape)))
                offset += k

            def jvp(tangent):
                with tf.autodiff.ForwardAccumulator(primals, tangent) as acc:
                    out = tf.reshape(call(x), [-1])
                return acc.jvp(out, unconnected_gradients=tf.UnconnectedGradients.ZERO)

            return tf.transpose(tf.vectorized_map(jvp, tangents))

        self._predict = predict
        self._jacobian = jacobian
        self._tf = tf

    def _chunks(self, x, per_sample):
        step = max(1, _CHUNK_ENTRIES // max(1, per_sample * self.n_weights))
        for i in range(0, x.shape[0], step):
            yield self._tf.constant(x[i:i + step].astype(self.input_dtype))

    def predict(self, x):
        """Model outputs for all of ``x`` as float64."""
        outs = [np.asarray(self._predict(c).numpy(), dtype=np.float64)
                for c in self._chunks(x, 1)]
        return np.concatenate(outs, axis=0)

    def jacobian(self, x, per_sample):
        """d(outputs, flattened in C order)/d(flat weights), float64 (n_res x n_w)."""
        blocks = [np.asarray(self._jacobian(c).numpy(), dtype=np.float64)
                  for c in self._chunks(x, per_sample)]
        return np.concatenate(blocks, axis=0)


def _first_predict(ev, x, name):
    """The first evaluation, turning the model's own shape errors into :class:`LMError`."""
    try:
        return ev.predict(x)
    except LMError:
        raise
    except Exception as exc:     # Keras / TensorFlow shape and dtype errors
        raise LMError(f"the model cannot be evaluated on {name} of shape {x.shape}: "
                      f"{exc}") from exc


def _solve(a, g, mu):
    """Solve ``(a + mu I) dw = -g`` in float64 (Cholesky, least squares if that fails)."""
    from scipy.linalg import LinAlgError, cho_factor, cho_solve

    m = a + mu * np.eye(a.shape[0])
    try:
        return -cho_solve(cho_factor(m, check_finite=False), g, check_finite=False)
    except (LinAlgError, ValueError):
        return -np.linalg.lstsq(m, g, rcond=None)[0]


def fit_lm(model, x, y, *, x_val=None, y_val=None, max_iter=200, mu0=1e-3, mu_inc=10.0,
           mu_dec=0.1, mu_max=1e10, tol_grad=1e-7, tol_step=1e-10, tol_cost=0.0,
           noise_floor=None, max_fail=6, sample_weight=None, verbose=False):
    """Train a small Keras model by Levenberg–Marquardt (as MATLAB's ``trainlm``).

    The cost is ``0.5 * sum(s * r**2)`` with residuals ``r = model(x) - y`` over every
    output of every sample and sample weights ``s`` (1 by default). The model is
    evaluated with ``training=False`` (dropout off, batch-normalisation statistics
    frozen) and only ``model.trainable_variables`` change.

    Each iteration computes the residual Jacobian ``J`` once and tries the step
    ``dw = -(J^T J + mu I)^{-1} J^T r``: if the cost decreases the step is accepted and
    ``mu *= mu_dec``; otherwise ``mu *= mu_inc`` and the step is recomputed from the same
    ``J``, until a step is accepted or ``mu > mu_max``.

    Parameters
    ----------
    model : keras.Model
        A built Keras model with one input and one output tensor (TensorFlow backend).
        Its current weights are the starting point; it holds the solution on return.
    x, y : array_like
        Inputs (N, ...) and targets. ``y`` has the model's output shape, or (N,) for an
        (N, 1) output. NaN or infinite values are refused.
    x_val, y_val : array_like, optional
        Validation data (both or neither). If given, training stops after ``max_fail``
        consecutive iterations in which the validation mean squared error did not
        improve on its best value, and the weights with the best validation MSE seen
        (iteration 0 included) are restored whatever the stopping reason, as
        ``trainlm`` does.
    max_iter : int
        The most iterations (Jacobian evaluations), >= 1.
    mu0, mu_inc, mu_dec, mu_max : float
        Initial damping, its factor after a rejected step (> 1), its factor after an
        accepted step (in (0, 1)) and the damping above which training stops.
    tol_grad : float
        Stop when the gradient norm ``||J^T s r||_2`` is below this.
    tol_step : float
        Stop when a step ``dw`` (accepted, or rejected: a larger ``mu`` only shortens it)
        has ``||dw|| < tol_step * (||w|| + tol_step)``.
    tol_cost : float
        Stop when the cost is at or below this (``trainlm``'s performance goal).
    noise_floor : float, optional
        Stopping at the noise floor: stop when the (weighted) mean squared residual
        ``sum(s * r**2) / (sum(s) * outputs per sample)`` reaches ``noise_floor``, e.g.
        the known variance of the label noise, beyond which further fitting only fits
        the noise.
    max_fail : int
        Validation failures allowed before stopping (``trainlm``'s ``max_fail``).
    sample_weight : array_like, optional
        Non-negative weights, one per sample, multiplying the squared residuals.
    verbose : bool
        Print one line per iteration.

    Returns
    -------
    LMResult
        The final weights, cost, cost history, iteration count and stopping reason.

    Raises
    ------
    LMError
        For invalid data (NaN, infinite, mismatched shapes), settings (``max_iter < 1``,
        ...) or models (no trainable weights, several outputs, a backend other than
        TensorFlow).
    """
    keras = load_keras()

    if keras.backend.backend() != "tensorflow":
        raise LMError("fit_lm computes Jacobians with TensorFlow and needs "
                      f"KERAS_BACKEND=tensorflow, not {keras.backend.backend()!r}")
    _check_settings(max_iter, mu0, mu_inc, mu_dec, mu_max, tol_grad, tol_step, tol_cost,
                    noise_floor, max_fail)
    if not list(model.trainable_variables):
        raise LMError("the model has no trainable weights (is it built?)")
    x, y = _check_data(x, y, "x", "y")
    if (x_val is None) != (y_val is None):
        raise LMError("give both x_val and y_val, or neither")
    validate = x_val is not None
    if validate:
        x_val, y_val = _check_data(x_val, y_val, "x_val", "y_val")
    n = x.shape[0]
    if sample_weight is None:
        s = np.ones(n)
    else:
        try:
            s = np.asarray(sample_weight, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise LMError(f"sample_weight must be numeric: {exc}") from exc
        if s.shape != (n,):
            raise LMError(f"sample_weight must have shape ({n},), got {s.shape}")
        if not np.all(np.isfinite(s)) or np.any(s < 0) or not np.any(s > 0):
            raise LMError("sample_weight must be finite, >= 0 and not all zero")

    ev = _Evaluator(model)
    w = flatten_weights(model)
    out = _first_predict(ev, x, "x")
    if out.shape[0] != n:
        raise LMError(f"the model returned {out.shape[0]} rows for {n} samples")
    y = _match_target(out.shape, y, "y")
    per_sample = int(np.prod(out.shape[1:]))
    # sqrt(s) per residual, in the C order of the flattened outputs
    root_s = np.repeat(np.sqrt(s), per_sample)
    mse_norm = s.sum() * per_sample
    y_flat = y.reshape(-1)
    if validate:
        out_val = _first_predict(ev, x_val, "x_val")
        if out_val.shape[0] != x_val.shape[0]:
            raise LMError("the model returned the wrong number of validation rows")
        y_val_flat = _match_target(out_val.shape, y_val, "y_val").reshape(-1)

    def residuals(out):
        return root_s * (out.reshape(-1) - y_flat)

    def val_mse():
        return float(np.mean((ev.predict(x_val).reshape(-1) - y_val_flat) ** 2))

    r = residuals(out)
    cost = 0.5 * float(r @ r)
    history = [cost]
    mu = float(mu0)
    it = 0
    reason = None
    small_step = False
    if validate:
        best_val, best_w, best_cost, fails = val_mse(), w.copy(), cost, 0
    try:
        while True:
            if cost <= tol_cost:
                reason = "cost"
            elif noise_floor is not None and 2.0 * cost / mse_norm <= noise_floor:
                reason = "noise_floor"
            elif validate and fails >= max_fail:
                reason = "validation"
            elif small_step:
                reason = "step"
            elif it >= max_iter:
                reason = "max_iter"
            if reason is not None:
                break

            jac = ev.jacobian(x, per_sample) * root_s[:, None]
            g = jac.T @ r
            grad_norm = float(np.linalg.norm(g))
            if grad_norm < tol_grad:
                reason = "gradient"
                break
            a = jac.T @ jac
            it += 1
            step_limit = tol_step * (float(np.linalg.norm(w)) + tol_step)
            while True:
                dw = _solve(a, g, mu)
                w_try = w + dw
                accepted = False
                if np.all(np.isfinite(w_try)):
                    set_flat_weights(model, w_try)
                    w_try = flatten_weights(model)     # as rounded to the model's dtype
                    r_try = residuals(ev.predict(x))
                    cost_try = 0.5 * float(r_try @ r_try)
                    accepted = np.isfinite(cost_try) and cost_try < cost
                    step_norm = float(np.linalg.norm(w_try - w))
                else:
                    step_norm = np.inf
                if accepted:
                    w, r, cost = w_try, r_try, cost_try
                    mu *= mu_dec
                    small_step = step_norm < step_limit
                    break
                if step_norm < step_limit:
                    reason = "step"
                    break
                mu *= mu_inc
                if mu > mu_max:
                    reason = "mu_max"
                    break
            history.append(cost)
            extra = ""
            if validate and reason is None:
                current_val = val_mse()
                if current_val < best_val:
                    best_val, best_w, best_cost, fails = current_val, w.copy(), cost, 0
                else:
                    fails += 1
                extra = f" val_mse={current_val:.6g} fails={fails}"
            if verbose:
                print(f"fit_lm iter {it}: cost={cost:.6g} mse={2.0 * cost / mse_norm:.6g}"
                      f" |g|={grad_norm:.3g} mu={mu:.3g}{extra}")
            if reason is not None:
                break
    except BaseException:
        set_flat_weights(model, w)
        raise
    if validate:
        w, cost = best_w, best_cost
    set_flat_weights(model, w)
    if verbose:
        print(f"fit_lm stopped ({reason}) after {it} iterations: cost={cost:.6g}")
    return LMResult(weights=flatten_weights(model), cost=float(cost),
                    history=tuple(float(c) for c in history), iterations=int(it),
                    reason=reason)
