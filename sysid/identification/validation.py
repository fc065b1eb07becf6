"""Validation of the feature matrices and targets the coefficient regressors consume.

The one place the identification regressors (and stacked training) check their inputs,
so every model names a problem the same way: a missing column with the available ones,
NaN/inf in a feature or the target with the column and the number of rows, a feature
matrix of the wrong width with the expected and the given width. The checks only read:
the arrays returned are what :meth:`FeatureSet.evaluate
<sysid.identification.features.FeatureSet.evaluate>` and the target column give, bit for
bit.
"""

import numpy as np

from ..errors import plain
from .networks import ModelError

__all__ = ["feature_matrix", "target_vector", "check_width", "check_feature_names"]


def _first_bad(bad):
    """``"first: row i"`` for a boolean mask (the 0-based position, not the index label)."""
    return f"first: row {int(np.flatnonzero(bad)[0])}"


def feature_matrix(features, data, error=ModelError):
    """The finite feature matrix of ``data``.

    Parameters
    ----------
    features : FeatureSet
    data : pandas.DataFrame or mapping of str -> array_like (n,)
        Holds (at least) ``features.required_columns()``.
    error : type, optional
        Exception class raised for non-finite features (the caller's own error).

    Returns
    -------
    ndarray, shape (n, len(features)), float64
        Column ``j`` is expression ``j``, in the units of its expression.

    Raises
    ------
    FeatureError
        A missing column (naming it and the available ones), or one that is not
        numeric (from :meth:`~sysid.identification.features.FeatureSet.evaluate`).
    error
        NaN/inf in any feature: the features, the number of rows and the first one.
    """
    x = features.evaluate(data)
    bad = ~np.isfinite(x)
    if bad.any():
        rows = bad.any(axis=1)
        cols = [features.names[j] for j in np.flatnonzero(bad.any(axis=0))]
        raise error(f"feature set {features.name!r} gives NaN/inf on this data in "
                    f"{int(rows.sum())} of {x.shape[0]} rows ({_first_bad(rows)}), "
                    f"features {cols}.")
    return x


def target_vector(data, target, error=ModelError):
    """The finite target column of ``data``.

    Parameters
    ----------
    data : pandas.DataFrame or mapping of str -> array_like (n,)
    target : str
        Column name (e.g. ``'cm_ref'``).
    error : type, optional
        Exception class raised (the caller's own error).

    Returns
    -------
    ndarray, shape (n,), float64
        The column, in its own units.

    Raises
    ------
    error
        The column is missing (the available ones are listed), not numeric, not one
        1-D column, or holds NaN/inf (the count, of how many rows, and the first).
    """
    if target not in data:
        raise error(f"target column {target!r} is not in the data; columns: "
                    f"{', '.join(map(str, data.keys()))}.")
    col = data[target]
    try:
        y = col.to_numpy(float) if hasattr(col, "to_numpy") else np.asarray(col, float)
    except (TypeError, ValueError) as exc:
        raise error(f"target column {target!r} is not numeric: {exc}") from None
    if y.ndim != 1:
        raise error(f"target column {target!r} is not a single 1-D column (shape "
                    f"{plain(list(y.shape))}; a duplicated column name?).")
    bad = ~np.isfinite(y)
    if bad.any():
        raise error(f"target column {target!r} has {int(bad.sum())} NaN/inf values in "
                    f"its {y.shape[0]} rows ({_first_bad(bad)}).")
    return y


def check_width(x, n_features, names=None, owner="the model", error=ModelError):
    """Check that an array input is a 2-D feature matrix of the fitted width.

    Parameters
    ----------
    x : ndarray
        The input, expected shape (n, n_features).
    n_features : int
        The width the model was fitted with.
    names : sequence of str, optional
        The expected feature names, quoted in the message.
    owner : str
        Who expects it, for the message (e.g. ``"NumpyNetwork"``).
    error : type, optional

    Returns
    -------
    ndarray
        ``x`` unchanged.

    Raises
    ------
    error
        ``x`` is not 2-D or has another number of columns (expected and got named).
    """
    want = f"{n_features} features" + (f" {list(names)}" if names is not None else "")
    if x.ndim != 2:
        raise error(f"{owner} expects a feature matrix (n, {n_features}) of {want}; got "
                    f"an array of shape {plain(list(x.shape))}.")
    if x.shape[1] != n_features:
        raise error(f"{owner} expects {want}; got {x.shape[1]} columns.")
    return x


def check_feature_names(names, expected, owner="the model", error=ModelError):
    """Check that a feature set still gives the features a model was fitted on.

    Parameters
    ----------
    names : sequence of str
        The feature names now (``FeatureSet.names``).
    expected : sequence of str
        ``feature_names_in_`` of the fitted model.
    owner : str
        Who expects them, for the message.
    error : type, optional

    Raises
    ------
    error
        The names differ: both lists and their lengths are named.
    """
    if tuple(names) != tuple(expected):
        raise error(f"{owner} was fitted on {len(expected)} features {list(expected)}; "
                    f"its feature set now gives {len(names)}: {list(names)}. Refit it, "
                    "or set the features it was fitted on.")
