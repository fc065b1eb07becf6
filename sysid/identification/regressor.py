"""Keras identification of one aerodynamic coefficient from a feature set.

:class:`CoefficientRegressor` follows scikit-learn's rules: ``__init__`` only stores
its arguments, :meth:`~CoefficientRegressor.fit` returns ``self``, learned state ends in
``_``. Its default network is the thesis' (section 4.2): 10 hidden Dense layers of 128
ReLU units, a linear output, Adam and the mean squared error. The model code uses only
``keras`` (no ``tf.*``), so ``KERAS_BACKEND=jax`` works too.
"""

import json
from pathlib import Path

import numpy as np

from ..backend import load_keras
from ..io import write_json
from . import validation
from .base import BaseRegressor
from .features import feature_set
from .metrics import score as score_all
from .networks import ModelError, Normaliser, build_network
from .stacked import fit_stacked

__all__ = ["CoefficientRegressor", "Normaliser", "ModelError", "build_network", "NumpyNetwork"]


#: Hidden activations :class:`NumpyNetwork` evaluates (Keras names).
_NUMPY_ACTIVATIONS = {
    "relu": lambda z: np.maximum(z, 0.0),
    "tanh": np.tanh,
    "sigmoid": lambda z: 0.5 * (1.0 + np.tanh(0.5 * z)),
    "linear": lambda z: z,
    "elu": lambda z: np.where(z > 0, z, np.expm1(np.minimum(z, 0.0))),
}


class NumpyNetwork:
    """A fitted :class:`CoefficientRegressor` as plain NumPy arrays (float64).

    For inference inside an integration loop (e.g. an aerodynamic model flown by
    :func:`f16_model.simulate.simulate`), where a Keras call per RK4 stage costs
    milliseconds. Built by :meth:`CoefficientRegressor.to_numpy`; predicts what the
    Keras network predicts up to float32 rounding (the network computes in float32).

    Attributes
    ----------
    features : FeatureSet
    weights, biases : list of ndarray
        Layer ``k`` maps ``z -> act(z @ weights[k] + biases[k])``; the last layer is linear.
    activation : str
    x_scaler, y_scaler : Normaliser
    """

    def __init__(self, features, weights, biases, activation, x_scaler, y_scaler):
        if activation not in _NUMPY_ACTIVATIONS:
            raise ModelError(f"NumpyNetwork cannot evaluate the activation {activation!r}; "
                             f"valid: {', '.join(_NUMPY_ACTIVATIONS)}.")
        self.features = feature_set(features)
        self.weights = [np.asarray(w, float) for w in weights]
        self.biases = [np.asarray(b, float) for b in biases]
        self.activation = activation
        self.x_scaler = x_scaler
        self.y_scaler = y_scaler

    @property
    def n_params(self):
        """Number of weights and biases."""
        return int(sum(w.size + b.size for w, b in zip(self.weights, self.biases)))

    def predict_matrix(self, x):
        """Prediction from a feature matrix ``(n, n_features)``; returns ``(n,)``.

        Raises
        ------
        ModelError
            ``x`` is not 2-D or not ``n_features`` wide (expected and got named).
        """
        x = validation.check_width(np.asarray(x, float), self.weights[0].shape[0],
                                   self.features.names, "NumpyNetwork")
        z = self.x_scaler.transform(x)
        act = _NUMPY_ACTIVATIONS[self.activation]
        for w, b in zip(self.weights[:-1], self.biases[:-1]):
            z = act(z @ w + b)
        z = z @ self.weights[-1] + self.biases[-1]
        return self.y_scaler.inverse_transform(z)[:, 0]

    def predict(self, data):
        """Predicted coefficient, shape (n,), from a DataFrame or a mapping of columns."""
        return self.predict_matrix(self.features.evaluate(data))


class CoefficientRegressor(BaseRegressor):
    """Feed-forward network mapping a feature set to one coefficient.

    Parameters
    ----------
    features : FeatureSet or str
        The inputs (a :class:`~sysid.identification.features.FeatureSet` or the name of one).
    target : str
        Column of the modelling data set to learn (e.g. ``'cm_ref'``).
    hidden_layers, units : int
        Network depth and width (thesis: 10 x 128).
    activation : str
        Hidden activation (thesis: ``'relu'``).
    learning_rate : float
        Adam step size (of the first epoch).
    lr_decay : float
        Factor on the step size per epoch: epoch ``k`` (0-based) trains at
        ``learning_rate * lr_decay**k``; 1 keeps it constant (the thesis' Adam).
    batch_size : int
    epochs : int
        Upper limit; early stopping ends sooner.
    patience : int
        Epochs without improvement of the early-stopping loss before stopping (the best
        weights are restored).
    validation_fraction : float
        Share of the training *manoeuvres* held out for early stopping.
    seed : int
        Seeds Keras, NumPy and the hold-out choice: the same seed gives the same model.
    steps_per_execution : int
        Keras' batching of training steps (speed only).
    verbose : int

    Attributes (after :meth:`fit`, :meth:`load` or :meth:`set_fitted_state`)
    ------------------------------------------------------------------------
    model_ : keras.Sequential
    x_scaler_, y_scaler_ : Normaliser
        Feature and target standardisation (training rows only).
    history_ : dict of list of float
        ``loss`` (and ``val_loss`` with held-out rows) per epoch, normalised units.
    held_out_points_ : list of str
        The early-stopping manoeuvres.
    fit_time_s_ : float or None
        Wall time of the training (of the whole stack), s.
    stack_size_ : int
        Towers of the stack it trained in (not set on a loaded model).
    n_features_in_ : int
    feature_names_in_ : tuple of str
    epochs_run_ : int
    """

    #: Set means fitted (:func:`~sysid.identification.base.check_is_fitted`).
    _FITTED_ATTRIBUTE = "model_"

    def __init__(self, features, target, hidden_layers=10, units=128, activation="relu",
                 learning_rate=1e-3, batch_size=1024, epochs=200, patience=20,
                 validation_fraction=0.2, seed=0, steps_per_execution=8, verbose=0,
                 lr_decay=1.0):
        self.features = features
        self.target = target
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

    def fit(self, data, progress=None):
        """Train on a modelling data set (rows of whole manoeuvres, ``test_point`` column).

        Parameters
        ----------
        data : pandas.DataFrame
            The feature-set inputs, the target and ``test_point``.
        progress : sysid.progress.Progress, optional
            Advanced by one per epoch, with the losses as its status.

        Returns
        -------
        self

        Notes
        -----
        A stack of one (:func:`sysid.identification.stacked.fit_stacked`): training alone
        and in a stack run the same code. Initial weights (Glorot-uniform, zero biases)
        and the shuffle of the training rows come from ``seed``; early stopping keeps the
        best weights on the held-out manoeuvres (Keras' ``EarlyStopping`` rule).
        """
        fit_stacked([self], data, progress=progress)
        return self

    def tower_layout(self):
        """``(n_network_inputs, n_terms)`` of the validated feature matrix: every column is
        a network input (a structured model's excitation terms follow its inputs)."""
        return len(feature_set(self.features)), 0

    def fit_input_scaler(self, x):
        """The feature standardisation, fitted on the training rows ``x`` (n, n_features)."""
        return Normaliser().fit(x)

    def set_fitted_state(self, model, x_scaler, y_scaler, history, held_out_points,
                         fit_time_s=None, stack_size=None):
        """Install a trained network as this estimator's fitted state; returns ``self``.

        The public way for the training code (:mod:`~sysid.identification.stacked`) and
        :meth:`load` to make the estimator fitted: every fitted attribute is set here,
        together, and the derived ones (``n_features_in_``, ``feature_names_in_``,
        ``epochs_run_``) are computed here.

        Parameters
        ----------
        model : keras.Model
            Maps the standardised features ``(n, n_features)`` to the standardised
            target ``(n, 1)``.
        x_scaler, y_scaler : Normaliser
            Fitted feature and target standardisation.
        history : dict of list of float
            ``"loss"`` per epoch (and ``"val_loss"``), normalised units.
        held_out_points : list of str
            Test points held out for early stopping.
        fit_time_s : float, optional
            Training wall time, s.
        stack_size : int, optional
            Towers trained together; left unset when None (a loaded model).

        Raises
        ------
        ModelError
            The network's input width differs from the feature set's.
        """
        names = self._check_network(model)
        self.model_ = model
        self.x_scaler_, self.y_scaler_ = x_scaler, y_scaler
        self.history_ = history
        self.held_out_points_ = held_out_points
        self.fit_time_s_ = fit_time_s
        if stack_size is not None:
            self.stack_size_ = stack_size
        self.n_features_in_ = len(names)
        self.feature_names_in_ = names
        self.epochs_run_ = len(history.get("loss", []))
        return self

    def _check_network(self, model):
        """The input names of a network that fits this estimator (else ModelError)."""
        names = tuple(feature_set(self.features).names)
        n_in = int(model.inputs[0].shape[-1])
        if n_in != len(names):
            raise ModelError(f"the network takes {n_in} inputs but the feature set gives "
                             f"{len(names)} features {list(names)}.")
        return names

    def _dense_arrays(self):
        """``(weights, biases)`` of the fitted network's Dense layers, for NumPy export."""
        weights, biases = [], []
        for layer in self.model_.layers:
            w = layer.get_weights()
            if len(w) != 2:
                raise ModelError(f"to_numpy handles Dense layers only; layer "
                                 f"{layer.name!r} has {len(w)} weight arrays.")
            weights.append(w[0])
            biases.append(w[1])
        return weights, biases

    def predict(self, data):
        """Predicted coefficient, shape (n_samples,)."""
        self._check_fitted()
        keras = load_keras()

        x = self.validated_x(data)
        xs = self.x_scaler_.transform(x).astype("float32")
        # A direct call per chunk: Model.predict retraces its graph for every new input
        # length, which is slow and noisy for many short validation records.
        z = np.concatenate([keras.ops.convert_to_numpy(self.model_(xs[i:i + 65536],
                                                                   training=False))
                            for i in range(0, max(len(xs), 1), 65536)], axis=0)
        return self.y_scaler_.inverse_transform(np.asarray(z, float))[:, 0]

    def to_numpy(self):
        """The fitted network as a :class:`NumpyNetwork` (float64 NumPy inference)."""
        self._check_fitted()
        weights, biases = self._dense_arrays()
        return NumpyNetwork(self.features, weights, biases, self.activation,
                            self.x_scaler_, self.y_scaler_)

    @property
    def n_params_(self):
        """Number of trainable weights and biases of the network."""
        self._check_fitted()
        return int(sum(int(np.prod(w.shape)) for w in self.model_.trainable_weights))

    def evaluate(self, data):
        """Every metric of :mod:`sysid.identification.metrics` on ``data`` (a dict of floats)."""
        self._check_fitted()
        y = validation.target_vector(data, self.target)
        return score_all(y, self.predict(data))

    def score(self, data):
        """Coefficient of determination R^2 (scikit-learn's convention for regressors)."""
        return self.evaluate(data)["r2"]

    def save(self, folder):
        """Save into ``folder``: ``model.keras`` (Keras native) and ``model.json``.

        ``model.json`` holds the parameters, scalers, history and ``provenance``
        (:func:`sysid.provenance.provenance`: commit, library versions, command, CPUs)."""
        from ..provenance import provenance

        self._check_fitted()
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        keras = load_keras()
        self.model_.save(folder / "model.keras")
        meta = {"params": self.get_params(), "x_scaler": self.x_scaler_.to_dict(),
                "y_scaler": self.y_scaler_.to_dict(), "history": self.history_,
                "held_out_points": self.held_out_points_, "keras_version": keras.__version__,
                "fit_time_s": getattr(self, "fit_time_s_", None),
                "backend": keras.backend.backend(), "provenance": provenance()}
        write_json(folder / "model.json", meta, indent=1)
        return folder

    @classmethod
    def load(cls, folder):
        """Load a model saved by :meth:`save`; it predicts identically."""
        keras = load_keras()
        folder = Path(folder)
        try:
            meta = json.loads((folder / "model.json").read_text())
            model = keras.models.load_model(folder / "model.keras", compile=False)
        except (OSError, ValueError, KeyError) as err:
            raise ModelError(f"cannot load the model in {folder}: {err}. Delete the folder "
                             "to retrain it.") from None
        return cls.from_params(meta["params"]).set_fitted_state(
            model, Normaliser.from_dict(meta["x_scaler"]),
            Normaliser.from_dict(meta["y_scaler"]), meta["history"],
            meta["held_out_points"],
            fit_time_s=meta.get("fit_time_s"))          # None for models saved before it
