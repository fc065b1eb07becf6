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
from .features import FeatureSet, feature_set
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
        """Prediction from a feature matrix ``(n, n_features)``; returns ``(n,)``."""
        z = self.x_scaler.transform(x)
        act = _NUMPY_ACTIVATIONS[self.activation]
        for w, b in zip(self.weights[:-1], self.biases[:-1]):
            z = act(z @ w + b)
        z = z @ self.weights[-1] + self.biases[-1]
        return self.y_scaler.inverse_transform(z)[:, 0]

    def predict(self, data):
        """Predicted coefficient, shape (n,), from a DataFrame or a mapping of columns."""
        return self.predict_matrix(self.features.evaluate(data))


class CoefficientRegressor:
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
    """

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

    _PARAMS = ("target", "hidden_layers", "units", "activation", "learning_rate",
               "batch_size", "epochs", "patience", "validation_fraction", "seed",
               "steps_per_execution", "verbose", "lr_decay")

    def get_params(self):
        """Constructor arguments (the feature set as a dict), JSON-serialisable."""
        p = {k: getattr(self, k) for k in self._PARAMS}
        p["features"] = feature_set(self.features).to_dict()
        return p

    def _xy(self, data, need_y=True):
        fs = feature_set(self.features)
        x = fs.evaluate(data)
        if not np.isfinite(x).all():
            raise ModelError(f"feature set {fs.name!r} gives NaN/inf on this data.")
        y = None
        if need_y:
            if self.target not in data.columns:
                raise ModelError(f"target column {self.target!r} is not in the data.")
            y = data[self.target].to_numpy(float)
        return x, y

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

    def _check_fitted(self):
        if not hasattr(self, "model_"):
            raise ModelError("this CoefficientRegressor is not fitted yet; call fit first.")

    def predict(self, data):
        """Predicted coefficient, shape (n_samples,)."""
        self._check_fitted()
        keras = load_keras()

        x, _ = self._xy(data, need_y=False)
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
        weights, biases = [], []
        for layer in self.model_.layers:
            w = layer.get_weights()
            if len(w) != 2:
                raise ModelError(f"to_numpy handles Dense layers only; layer "
                                 f"{layer.name!r} has {len(w)} weight arrays.")
            weights.append(w[0])
            biases.append(w[1])
        return NumpyNetwork(self.features, weights, biases, self.activation,
                            self.x_scaler_, self.y_scaler_)

    @property
    def n_params_(self):
        """Number of trainable weights and biases of the network."""
        self._check_fitted()
        return int(sum(int(np.prod(w.shape)) for w in self.model_.trainable_weights))

    def evaluate(self, data):
        """Every metric of :mod:`sysid.identification.metrics` on ``data`` (a dict of floats)."""
        _, y = self._xy(data)
        return score_all(y, self.predict(data))

    def score(self, data):
        """Coefficient of determination R^2 (scikit-learn's convention for regressors)."""
        return self.evaluate(data)["r2"]

    def save(self, folder):
        """Save into ``folder``: ``model.keras`` (Keras native) and ``model.json``."""
        self._check_fitted()
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        keras = load_keras()
        self.model_.save(folder / "model.keras")
        meta = {"params": self.get_params(), "x_scaler": self.x_scaler_.to_dict(),
                "y_scaler": self.y_scaler_.to_dict(), "history": self.history_,
                "held_out_points": self.held_out_points_, "keras_version": keras.__version__,
                "fit_time_s": getattr(self, "fit_time_s_", None),
                "backend": keras.backend.backend()}
        tmp = folder / "model.json.tmp"
        tmp.write_text(json.dumps(meta, indent=1))
        tmp.replace(folder / "model.json")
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
        params = dict(meta["params"])
        params["features"] = FeatureSet.from_dict(params["features"])
        est = cls(**params)
        est.model_ = model
        est.x_scaler_ = Normaliser.from_dict(meta["x_scaler"])
        est.y_scaler_ = Normaliser.from_dict(meta["y_scaler"])
        est.history_ = meta["history"]
        est.held_out_points_ = meta["held_out_points"]
        est.fit_time_s_ = meta.get("fit_time_s")       # None for models saved before it
        est.n_features_in_ = int(model.inputs[0].shape[-1])
        est.feature_names_in_ = tuple(params["features"].names)
        est.epochs_run_ = len(est.history_.get("loss", []))
        return est
