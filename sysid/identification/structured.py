"""Structured aerodynamic networks: a stability-derivative model whose derivatives are
functions computed by a network.

A coefficient is modelled as a sum of known excitation terms, each multiplied by a
function of a few scheduling variables ``s``::

    C = g0(s) + g1(s) * x1 + ... + gK(s) * xK

e.g. ``Cm = Cm0(alpha, beta) + Cm_de(alpha, beta) * elevator + Cm_q(alpha, beta) * qhat``.
One network maps ``s`` to ``(g0, ..., gK)``; the terms enter linearly. This is the form
of the classical stability-derivative model (and of the structured networks of the
weight-and-balance paper): away from the training data it extrapolates in the terms as a
derivative model does, and the functions ``g`` are read like derivatives
(:meth:`StructuredRegressor.derivatives`).

:class:`StructuredRegressor` is a :class:`~sysid.identification.regressor.CoefficientRegressor`
whose ``features`` are the terms and whose ``schedule`` are the network's inputs. It
trains in the same stacks (:mod:`~sysid.identification.stacked`), saves and loads the
same way, and exports to NumPy for flight (:class:`NumpyStructured`).

Scaling. The network sees the standardised schedule; the terms are divided by their
root mean square on the training rows (no shift, so that the model stays linear in each
term with zero at zero), the target is standardised. With ``C = mu + sigma * z`` and
``x_k = r_k * x'_k`` the network's outputs ``g'`` give ``g0 = mu + sigma * g'0`` and
``g_k = sigma * g'_k / r_k`` in the coefficient's units per unit of the term.

The F-16's terms are the registered feature sets ``long_struct`` and ``lat_struct``
(:data:`~sysid.identification.features.LONGITUDINAL_TERMS`, ``LATERAL_TERMS``: the
inputs its tables enter linearly or as small corrections); :data:`SCHEDULE` its default
scheduling variables. No I/O beyond :meth:`~CoefficientRegressor.save`.
"""

import numpy as np
import pandas as pd

from ..backend import load_keras
from . import validation
from .features import LATERAL_TERMS, LONGITUDINAL_TERMS, FeatureSet, custom, feature_set
from .networks import ModelError, Normaliser
from .regressor import _NUMPY_ACTIVATIONS, CoefficientRegressor

__all__ = ["StructuredRegressor", "NumpyStructured", "SCHEDULE", "LONGITUDINAL_TERMS",
           "LATERAL_TERMS", "CONSTANT", "STRUCTURED_NETWORK"]

#: Name of the term-free function ``g0`` in :meth:`StructuredRegressor.derivatives`.
CONSTANT = "1"
#: Default scheduling variables: the aerodynamic angles, on which the F-16's tables
#: (and every derivative) depend; no Mach (this aircraft's tables have none).
SCHEDULE = ("alpha", "beta")
#: Settings of a structured model that differ from the plain network's (the
#: comparison's ``struct`` choice trains with them).
STRUCTURED_NETWORK = {"hidden_layers": 3, "units": 64, "activation": "tanh"}


class StructuredRegressor(CoefficientRegressor):
    """``C = g0(s) + sum_k g_k(s) * x_k``, the functions ``g`` from one network of ``s``.

    Parameters
    ----------
    features : FeatureSet or str
        The excitation terms ``x_k`` (expressions of the modelling columns, e.g.
        :data:`LONGITUDINAL_TERMS`); may be a registered set's name.
    target : str
        Column to learn (e.g. ``'cm_ref'``).
    schedule : sequence of str
        The scheduling variables ``s``, the network's inputs (expressions; default
        :data:`SCHEDULE`, alpha and beta in rad).
    hidden_layers, units, activation
        The network of ``s`` (default 3 x 64, tanh: smooth functions, bounded slopes
        outside the data).
    learning_rate, lr_decay, batch_size, epochs, patience, validation_fraction, seed,
    steps_per_execution, verbose
        As :class:`~sysid.identification.regressor.CoefficientRegressor`.

    Attributes
    ----------
    As :class:`~sysid.identification.regressor.CoefficientRegressor`; ``model_`` maps the
    standardised schedule ``(n, n_schedule)`` to the scaled functions
    ``(n, 1 + n_terms)``, and ``feature_names_in_`` lists the schedule, then the terms.
    """

    def __init__(self, features, target, schedule=SCHEDULE, hidden_layers=3, units=64,
                 activation="tanh", learning_rate=1e-3, batch_size=1024, epochs=200,
                 patience=20, validation_fraction=0.2, seed=0, steps_per_execution=8,
                 verbose=0, lr_decay=1.0):
        self.features = features
        self.target = target
        self.schedule = schedule
        self.hidden_layers = hidden_layers
        self.units = units
        self.activation = activation
        self.learning_rate = learning_rate
        self.lr_decay = lr_decay
        self.batch_size = batch_size
        self.epochs = epochs
        self.patience = patience
        self.validation_fraction = validation_fraction
        self.seed = seed
        self.steps_per_execution = steps_per_execution
        self.verbose = verbose

    def get_params(self, deep=False):
        """As :meth:`BaseRegressor.get_params
        <sysid.identification.base.BaseRegressor.get_params>`, the schedule as a list
        (its JSON form, so a saved and loaded model has equal parameters)."""
        params = super().get_params(deep)
        params["schedule"] = list(self.schedule_set().names)
        return params

    # -- the two input blocks -------------------------------------------------------
    def schedule_set(self):
        """The scheduling variables as a :class:`FeatureSet` (``'<terms>:schedule'``)."""
        sched = self.schedule
        if isinstance(sched, str) or not len(tuple(sched)):
            raise ModelError(f"schedule must be a non-empty sequence of expressions, got "
                             f"{sched!r}.")
        return custom(f"{feature_set(self.features).name}:schedule", tuple(sched))

    def _names(self):
        return tuple(self.schedule_set().names) + tuple(feature_set(self.features).names)

    def _matrix(self, data):
        return np.hstack([validation.feature_matrix(self.schedule_set(), data),
                          validation.feature_matrix(feature_set(self.features), data)])

    def validated_xy(self, data, reset=False):
        """The schedule and the terms side by side ``(n, n_schedule + n_terms)``, and the
        target ``(n,)`` (validated as :meth:`BaseRegressor.validated_xy
        <sysid.identification.base.BaseRegressor.validated_xy>`)."""
        x = self._matrix(data)
        y = validation.target_vector(data, self.target)
        if reset:
            self.n_features_in_ = x.shape[1]
            self.feature_names_in_ = self._names()
        return x, y

    def validated_x(self, data):
        """The schedule and the terms of ``data`` for prediction ``(n, n_schedule + n_terms)``."""
        expected = vars(self).get("feature_names_in_")
        if expected is not None:
            validation.check_feature_names(self._names(), expected, type(self).__name__)
        return self._matrix(data)

    def tower_layout(self):
        """``(n_schedule, n_terms)``: the network reads the schedule, the terms follow."""
        return len(self.schedule_set()), len(feature_set(self.features))

    def fit_input_scaler(self, x):
        """Schedule standardised; terms divided by their RMS, unshifted (see the module)."""
        n_s = len(self.schedule_set())
        scaler = Normaliser().fit(x)
        rms = np.sqrt(np.mean(np.asarray(x[:, n_s:], float) ** 2, axis=0))
        scaler.mean_[n_s:] = 0.0
        scaler.scale_[n_s:] = np.where(rms > 0, rms, 1.0)
        return scaler

    def _check_network(self, model):
        """The network maps the schedule to ``1 + n_terms`` functions (else ModelError,
        from :meth:`set_fitted_state`); returns the input names, schedule then terms."""
        n_s, n_t = self.tower_layout()
        n_in, n_out = int(model.inputs[0].shape[-1]), int(model.outputs[0].shape[-1])
        if (n_in, n_out) != (n_s, 1 + n_t):
            raise ModelError(f"the network maps {n_in} inputs to {n_out} outputs; the "
                             f"structure needs {n_s} scheduling variables to 1 + {n_t} "
                             "functions.")
        return self._names()

    # -- prediction ------------------------------------------------------------------
    def _scaled_functions(self, xs):
        keras = load_keras()
        n_s = len(self.schedule_set())
        s = xs[:, :n_s].astype("float32")
        return np.concatenate(
            [np.asarray(keras.ops.convert_to_numpy(self.model_(s[i:i + 65536],
                                                               training=False)), float)
             for i in range(0, max(len(s), 1), 65536)], axis=0)

    def predict(self, data):
        """Predicted coefficient, shape (n_samples,)."""
        self._check_fitted()
        xs = self.x_scaler_.transform(self.validated_x(data))
        g = self._scaled_functions(xs)
        n_s = len(self.schedule_set())
        z = g[:, 0] + np.sum(g[:, 1:] * xs[:, n_s:], axis=1)
        return self.y_scaler_.inverse_transform(z[:, None])[:, 0]

    def derivatives(self, data):
        """The identified functions ``g`` at the rows of ``data``, in physical units.

        Parameters
        ----------
        data : pandas.DataFrame or mapping of column -> (n,)
            Holds the schedule's columns (the terms' columns are not needed).

        Returns
        -------
        pandas.DataFrame, shape (n, 1 + n_terms)
            Column :data:`CONSTANT` (``'1'``) is ``g0`` in the coefficient's units;
            column ``term`` is ``g_k = dC/d(term)`` in the coefficient's units per unit
            of the term (e.g. per deg for ``'elevator'``).
        """
        self._check_fitted()
        return self.to_numpy().derivatives(data)

    def to_numpy(self):
        """The fitted model as a :class:`NumpyStructured` (float64 NumPy inference)."""
        self._check_fitted()
        weights, biases = self._dense_arrays()
        return NumpyStructured(self.features, self.schedule, weights, biases,
                               self.activation, self.x_scaler_, self.y_scaler_)


class NumpyStructured:
    """A fitted :class:`StructuredRegressor` as plain NumPy arrays (float64).

    Predicts what the Keras model predicts up to float32 rounding, and gives the
    identified functions (:meth:`derivatives`). Built by
    :meth:`StructuredRegressor.to_numpy`; flown by
    :class:`~sysid.identification.simulation.IdentifiedAeroModel` through :meth:`predict`.

    Attributes
    ----------
    features : FeatureSet
        The excitation terms.
    schedule : FeatureSet
        The scheduling variables.
    weights, biases : list of ndarray
    activation : str
    x_scaler, y_scaler : Normaliser
    """

    def __init__(self, features, schedule, weights, biases, activation, x_scaler, y_scaler):
        if activation not in _NUMPY_ACTIVATIONS:
            raise ModelError(f"NumpyStructured cannot evaluate the activation {activation!r}; "
                             f"valid: {', '.join(_NUMPY_ACTIVATIONS)}.")
        self.features = feature_set(features)
        self.schedule = (schedule if isinstance(schedule, FeatureSet)
                         else custom(f"{self.features.name}:schedule", tuple(schedule)))
        self.weights = [np.asarray(w, float) for w in weights]
        self.biases = [np.asarray(b, float) for b in biases]
        self.activation = activation
        self.x_scaler, self.y_scaler = x_scaler, y_scaler

    @property
    def n_params(self):
        """Number of weights and biases."""
        return int(sum(w.size + b.size for w, b in zip(self.weights, self.biases)))

    def _scaled_functions(self, s):
        n_s = len(self.schedule)
        z = (s - self.x_scaler.mean_[:n_s]) / self.x_scaler.scale_[:n_s]
        act = _NUMPY_ACTIVATIONS[self.activation]
        for w, b in zip(self.weights[:-1], self.biases[:-1]):
            z = act(z @ w + b)
        return z @ self.weights[-1] + self.biases[-1]

    def derivatives(self, data):
        """The functions ``g`` in physical units (see :meth:`StructuredRegressor.derivatives`)."""
        s = validation.feature_matrix(self.schedule, data)
        g = self._scaled_functions(s)
        n_s = len(self.schedule)
        mu, sigma = float(self.y_scaler.mean_[0]), float(self.y_scaler.scale_[0])
        out = {CONSTANT: mu + sigma * g[:, 0]}
        for k, name in enumerate(self.features.names):
            out[name] = sigma * g[:, 1 + k] / float(self.x_scaler.scale_[n_s + k])
        return pd.DataFrame(out, index=getattr(data, "index", None))

    def predict(self, data):
        """Predicted coefficient, shape (n,), from a DataFrame or a mapping of columns."""
        d = self.derivatives(data)
        x = validation.feature_matrix(self.features, data)
        return d[CONSTANT].to_numpy() + np.sum(d.to_numpy()[:, 1:] * x, axis=1)
