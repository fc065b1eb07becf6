"""Goodness-of-fit metrics of model predictions against measured (reconstructed) values.

Every metric takes ``y_true`` (measured, e.g. a coefficient reconstructed by
:func:`sysid.coefficients.preprocess.preprocess_logs`) and ``y_pred`` (model output), 1-D, of equal
length >= 1 and finite, and returns a float.  With ``e = y_pred - y_true``:

``mse``
    mean(e^2), units of y squared -- the thesis' "loss".
``mae``
    mean(|e|), units of y.
``rmse``
    sqrt(mse), units of y.
``r2``
    Coefficient of determination ``1 - SS_res / SS_tot``, ``SS_res = sum(e^2)``,
    ``SS_tot = sum((y_true - mean(y_true))^2)``; dimensionless, 1 is perfect and it is
    negative for predictions worse than the mean.  When ``y_true`` is constant
    (``SS_tot == 0``, tested exactly as ``max(y_true) == min(y_true)``) it is
    ``1.0`` if ``SS_res == 0`` and ``nan`` otherwise.
``theil_u``
    Theil's inequality coefficient ``U = rmse / (sqrt(mean(y_true^2)) +
    sqrt(mean(y_pred^2)))``, dimensionless in [0, 1]: 0 for identical signals, 1 for
    ``y_pred = -y_true`` (or one signal all zero); ``nan`` when both are all zero.
``nrmse``
    ``rmse / (max(y_true) - min(y_true))``, dimensionless; ``nan`` when the range is 0.

:func:`score` gives all of them, :func:`score_groups` all of them per group of a
DataFrame (per test point, region...).  Bad input raises :class:`MetricError`.
"""

import numpy as np
import pandas as pd

from ..errors import SysidError

__all__ = ["MetricError", "mse", "mae", "rmse", "r2", "theil_u", "nrmse", "METRICS",
           "score", "score_groups"]


class MetricError(SysidError, ValueError):
    """Inputs of a metric are invalid (shape, length, NaN/inf, non-numeric...)."""


def _pair(y_true, y_pred):
    """Checked float64 1-D copies of the two inputs."""
    arrays = []
    for label, y in (("y_true", y_true), ("y_pred", y_pred)):
        try:
            a = np.asarray(y, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise MetricError(f"{label} is not numeric: {exc}") from None
        if a.ndim != 1:
            raise MetricError(f"{label} must be 1-D, got shape {a.shape}.")
        if a.size == 0:
            raise MetricError(f"{label} is empty.")
        if not np.isfinite(a).all():
            bad = int(np.count_nonzero(~np.isfinite(a)))
            raise MetricError(f"{label} has {bad} non-finite value(s) (NaN or inf).")
        arrays.append(a)
    if arrays[0].shape != arrays[1].shape:
        raise MetricError(f"y_true and y_pred differ in length: {arrays[0].size} vs "
                          f"{arrays[1].size}.")
    return arrays


def _ratio(num, den):
    """num / den, nan where den == 0 (no warnings); arrays or scalars."""
    num, den = np.asarray(num, np.float64), np.asarray(den, np.float64)
    out = np.full(np.broadcast(num, den).shape, np.nan)
    np.divide(num, den, out=out, where=den != 0)
    return out


def _r2(ss_res, ss_tot, constant):
    """r2 from the sums; ``constant`` marks a constant y_true (SS_tot taken as 0)."""
    ss_res, constant = np.asarray(ss_res, np.float64), np.asarray(constant, bool)
    safe_tot = np.where(constant, 1.0, ss_tot)
    return np.where(constant, np.where(ss_res == 0, 1.0, np.nan), 1.0 - ss_res / safe_tot)


def mse(y_true, y_pred):
    """Mean squared error (the thesis' loss).

    Parameters
    ----------
    y_true, y_pred : array_like
        1-D, equal length >= 1, finite; any units (the same for both).

    Returns
    -------
    float
        ``mean((y_pred - y_true)^2)``, units of y squared.
    """
    y, yh = _pair(y_true, y_pred)
    return float(np.mean((yh - y) ** 2))


def mae(y_true, y_pred):
    """Mean absolute error.

    Parameters
    ----------
    y_true, y_pred : array_like
        1-D, equal length >= 1, finite.

    Returns
    -------
    float
        ``mean(|y_pred - y_true|)``, units of y.
    """
    y, yh = _pair(y_true, y_pred)
    return float(np.mean(np.abs(yh - y)))


def rmse(y_true, y_pred):
    """Root mean squared error.

    Parameters
    ----------
    y_true, y_pred : array_like
        1-D, equal length >= 1, finite.

    Returns
    -------
    float
        ``sqrt(mse)``, units of y.
    """
    return float(np.sqrt(mse(y_true, y_pred)))


def r2(y_true, y_pred):
    """Coefficient of determination.

    Parameters
    ----------
    y_true, y_pred : array_like
        1-D, equal length >= 1, finite.

    Returns
    -------
    float
        ``1 - SS_res / SS_tot`` (dimensionless).  For a constant ``y_true``
        (``SS_tot == 0``): ``1.0`` if the prediction is exact, else ``nan``.
    """
    y, yh = _pair(y_true, y_pred)
    ss_res = np.sum((yh - y) ** 2)
    ss_tot = np.sum((y - np.mean(y)) ** 2)
    return float(_r2(ss_res, ss_tot, y.max() == y.min()))


def theil_u(y_true, y_pred):
    """Theil's inequality coefficient.

    Parameters
    ----------
    y_true, y_pred : array_like
        1-D, equal length >= 1, finite.

    Returns
    -------
    float
        ``rmse / (sqrt(mean(y_true^2)) + sqrt(mean(y_pred^2)))`` in [0, 1]
        (dimensionless): 0 for identical signals, 1 for ``y_pred = -y_true``; ``nan``
        when both signals are all zero.
    """
    y, yh = _pair(y_true, y_pred)
    num = np.sqrt(np.mean((yh - y) ** 2))
    den = np.sqrt(np.mean(y ** 2)) + np.sqrt(np.mean(yh ** 2))
    return float(_ratio(num, den))


def nrmse(y_true, y_pred):
    """Root mean squared error normalised by the range of ``y_true``.

    Parameters
    ----------
    y_true, y_pred : array_like
        1-D, equal length >= 1, finite.

    Returns
    -------
    float
        ``rmse / (max(y_true) - min(y_true))`` (dimensionless); ``nan`` when
        ``y_true`` is constant.
    """
    y, yh = _pair(y_true, y_pred)
    return float(_ratio(np.sqrt(np.mean((yh - y) ** 2)), y.max() - y.min()))


#: Metric name -> function ``f(y_true, y_pred) -> float``.
METRICS = {"mse": mse, "mae": mae, "rmse": rmse, "r2": r2, "theil_u": theil_u,
           "nrmse": nrmse}


def score(y_true, y_pred):
    """All metrics of :data:`METRICS`.

    Parameters
    ----------
    y_true, y_pred : array_like
        1-D, equal length >= 1, finite.

    Returns
    -------
    dict
        Metric name -> Python float, in the order of :data:`METRICS`.
    """
    y, yh = _pair(y_true, y_pred)
    return {name: float(f(y, yh)) for name, f in METRICS.items()}


def score_groups(df, y_true_col, y_pred_col, by):
    """All metrics per group of a DataFrame.

    Parameters
    ----------
    df : pandas.DataFrame
        Data with the two value columns and the grouping column(s).
    y_true_col, y_pred_col : str
        Columns of measured and predicted values (finite, numeric).
    by : str or list of str
        Grouping column(s), e.g. ``"test_point"`` or ``["region", "manoeuvre"]``.
        Missing keys form their own group; unused categories are left out.

    Returns
    -------
    pandas.DataFrame
        One row per group (index: the group keys, sorted), columns ``n_samples`` and
        the metrics of :data:`METRICS` in that order; each value equals the
        corresponding metric function applied to the group's rows (to rounding).

    Raises
    ------
    MetricError
        Missing columns, empty frame, or values that are not finite numbers.
    """
    if not isinstance(df, pd.DataFrame):
        raise MetricError(f"score_groups() needs a pandas DataFrame, got "
                          f"{type(df).__name__}.")
    keys = [by] if isinstance(by, str) else list(by)
    if not keys:
        raise MetricError("score_groups() needs at least one grouping column.")
    missing = [c for c in [y_true_col, y_pred_col, *keys] if c not in df.columns]
    if missing:
        raise MetricError(f"Columns {missing} are not in the DataFrame (columns: "
                          f"{list(df.columns)}).")
    y, yh = _pair(df[y_true_col], df[y_pred_col])
    e = yh - y
    work = pd.DataFrame({"e2": e * e, "ae": np.abs(e), "y": y, "y2": y * y,
                         "yh2": yh * yh})
    groupers = [df[k].reset_index(drop=True) for k in keys]
    g = work.groupby(groupers, observed=True, dropna=False, sort=True)
    work["dev2"] = (y - g["y"].transform("mean").to_numpy()) ** 2
    g = work.groupby(groupers, observed=True, dropna=False, sort=True)
    sums = g[["e2", "ae", "y2", "yh2", "dev2"]].sum()
    n = g.size().to_numpy().astype(np.float64)
    ymin, ymax = g["y"].min().to_numpy(), g["y"].max().to_numpy()
    mse_g = sums["e2"].to_numpy() / n
    rmse_g = np.sqrt(mse_g)
    out = pd.DataFrame(index=sums.index)
    out["n_samples"] = n.astype(np.int64)
    out["mse"] = mse_g
    out["mae"] = sums["ae"].to_numpy() / n
    out["rmse"] = rmse_g
    out["r2"] = _r2(sums["e2"].to_numpy(), sums["dev2"].to_numpy(), ymax == ymin)
    out["theil_u"] = _ratio(rmse_g, np.sqrt(sums["y2"].to_numpy() / n)
                            + np.sqrt(sums["yh2"].to_numpy() / n))
    out["nrmse"] = _ratio(rmse_g, ymax - ymin)
    return out
