"""The network pieces shared by single and stacked training.

:class:`ModelError`, the training-data :class:`Normaliser`, the thesis' Sequential
network (:func:`build_network`), the early-stopping hold-out of whole manoeuvres and
:func:`carry_adam_state`, the one place that reads Keras optimizer internals.
"""

import numpy as np

from ..backend import load_keras
from ..errors import SysidError

__all__ = ["ModelError", "Normaliser", "build_network", "split_by_manoeuvre",
           "carry_adam_state"]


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
                  output_activation="linear", n_outputs=1):
    """The Sequential regressor: ``hidden_layers`` Dense layers, ``n_outputs`` linear
    outputs (one for a plain model; one per function of a structured model)."""
    keras = load_keras()

    layers = [keras.Input(shape=(n_inputs,))]
    layers += [keras.layers.Dense(units, activation=activation) for _ in range(hidden_layers)]
    layers.append(keras.layers.Dense(n_outputs, activation=output_activation))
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


def carry_adam_state(source, target, variables, keep):
    """Carry a Keras Adam's state into another Adam, keeping some rows of each slot.

    Stacked training (:mod:`~sysid.identification.stacked`) drops finished towers by
    moving the others into a smaller model; their Adam state must follow unchanged, so
    they continue as if nothing happened: the step count and, of every moment estimate,
    the rows (towers, the slots' first axis) in ``keep``.

    Parameters
    ----------
    source : keras.optimizers.Adam
        The optimizer that trained the larger model (built).
    target : keras.optimizers.Adam
        The new model's optimizer (unbuilt); built here on ``variables``.
    variables : list of keras.Variable
        The new model's trainable variables, in the order of ``source``'s.
    keep : ndarray of int
        Indices, along the first axis of every slot, of the rows to keep.

    Raises
    ------
    ModelError
        The optimizer does not keep its moments where Keras 3's Adam does.

    Notes
    -----
    Keras 3 has no public API for an optimizer's slot variables; Adam keeps them in the
    private lists ``_momentums`` and ``_velocities``, one per trainable variable in the
    variables' order. This function is the only code of the project that reads them, so
    a Keras that renames them fails here, loudly, instead of restarting the moments.
    """
    target.build(variables)
    target.iterations.assign(source.iterations)
    try:
        slots = ((source._momentums, target._momentums),
                 (source._velocities, target._velocities))
    except AttributeError:
        raise ModelError(f"cannot carry the state of a {type(source).__name__} optimizer: "
                         "it has no Adam moments (_momentums, _velocities); this Keras "
                         "version stores them elsewhere.") from None
    for src, dst in slots:
        for a, b in zip(src, dst):
            b.assign(np.asarray(a)[keep])
