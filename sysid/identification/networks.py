"""The network pieces shared by single and stacked training.

:class:`ModelError`, the training-data :class:`Normaliser`, the thesis' Sequential
network (:func:`build_network`) and the early-stopping hold-out of whole manoeuvres.
"""

import numpy as np

from ..backend import load_keras
from ..errors import SysidError

__all__ = ["ModelError", "Normaliser", "build_network", "split_by_manoeuvre"]


class ModelError(SysidError, ValueError):
    """A model cannot be fitted, used or loaded as asked."""


class Normaliser:
    """Standardisation ``(x - mean_) / scale_`` fitted on training data only."""

    def fit(self, x):
        x = np.asarray(x, float)
        self.mean_ = x.mean(axis=0)
        std = x.std(axis=0)
        self.scale_ = np.where(std > 0, std, 1.0)     # a constant feature stays finite
        return self

    def transform(self, x):
        return (np.asarray(x, float) - self.mean_) / self.scale_

    def inverse_transform(self, z):
        return np.asarray(z, float) * self.scale_ + self.mean_

    def to_dict(self):
        return {"mean": np.atleast_1d(self.mean_).tolist(),
                "scale": np.atleast_1d(self.scale_).tolist()}

    @classmethod
    def from_dict(cls, d):
        n = cls()
        n.mean_ = np.asarray(d["mean"], float)
        n.scale_ = np.asarray(d["scale"], float)
        return n


def build_network(n_inputs, hidden_layers=10, units=128, activation="relu",
                  output_activation="linear"):
    """The Sequential regressor: ``hidden_layers`` Dense layers, one linear output."""
    keras = load_keras()

    layers = [keras.Input(shape=(n_inputs,))]
    layers += [keras.layers.Dense(units, activation=activation) for _ in range(hidden_layers)]
    layers.append(keras.layers.Dense(1, activation=output_activation))
    return keras.Sequential(layers)


def split_by_manoeuvre(groups, fraction, rng):
    """Boolean mask of the samples held out for early stopping, whole manoeuvres only.

    With a single training manoeuvre the last ``fraction`` of its record is held out
    (a contiguous block, never interleaved samples).
    """
    names = np.unique(groups)
    held = np.zeros(groups.shape[0], bool)
    if fraction <= 0:
        return held
    if names.size >= 2:
        k = max(1, int(round(fraction * names.size)))
        k = min(k, names.size - 1)
        chosen = rng.choice(names, size=k, replace=False)
        return np.isin(groups, chosen)
    n = groups.shape[0]
    held[int(round((1 - fraction) * n)):] = True
    return held
