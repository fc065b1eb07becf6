"""Classical equation-error baselines beside the networks, on the same feature sets.

Three linear-in-the-parameters models of one coefficient, each with the interface of
:class:`~sysid.identification.regressor.CoefficientRegressor` (built from a
:class:`~sysid.identification.features.FeatureSet` or its name and a ``target`` column;
``fit(data)`` returns ``self``, ``predict(data)`` gives shape (n,), ``evaluate(data)``
every metric of :func:`sysid.identification.metrics.score`, ``score(data)`` R^2):

* :class:`OLSRegressor` -- ordinary least squares on all the features (statsmodels), with
  parameter standard errors and 95 % confidence intervals;
* :class:`StepwiseRegressor` -- stepwise regression in the SIDPAC style (Klein & Morelli
  2006, ch. 5): terms enter and leave by partial F or by the predicted squared error;
* :class:`MOFRegressor` -- multivariate orthogonal-function modelling (Morelli 1998):
  candidate polynomial terms in the feature-set variables, optionally with spline terms
  in one variable (alpha in Morelli's F-16 models), are orthogonalised in their order of
  entry, selected by the predicted squared error, and the result is expanded back into
  an ordinary polynomial (plus splines).

Predicted squared error (Morelli 1998; Klein & Morelli 2006, section 5.4)::

    PSE = (1/N) (z - y)^T (z - y) + sigma_max^2 * p / N,
    sigma_max^2 = (1/N) sum_i (z_i - mean(z))^2

with ``z`` the measured target, ``y`` the model output, ``N`` the number of samples and
``p`` the number of model parameters (the constant term included). The first part is the
mean squared fit error, the second a penalty for each added term, using the variance of
the target about its mean as an upper bound of the fit-error variance.

Every fitted model has ``terms_`` (the regressor names), ``coef_`` (one per term, zero for
a term not selected), ``intercept_``, ``n_params_`` (intercept plus non-zero terms) and
``fit_time_s_`` (wall time of the fit, s), ``n_features_in_`` and ``feature_names_in_``.
``save(folder)`` writes the parameters and that fitted state as ``model.json`` (exact:
floats as their shortest round-trip text) and ``load(folder)`` reads it back, predicting
identically. statsmodels and scikit-learn (the ``ml`` extra) are imported when a model
is fitted, not with this module.

References
----------
Morelli, E. A., "Global Nonlinear Parametric Modeling with Application to F-16
Aerodynamics", Proc. American Control Conference, Philadelphia, 1998.
Klein, V. and Morelli, E. A., *Aircraft System Identification: Theory and Practice*,
AIAA Education Series, 2006, chapter 5 (regression, stepwise regression, orthogonal
functions, PSE).
"""

import json
import time
import warnings
from pathlib import Path

import numpy as np
from scipy.linalg import solve_triangular

from ..io import write_json
from . import validation
from .base import BaseRegressor
from .candidates import (
    CandidateError,
    CandidateLibrary,
    PolynomialCandidates,
    SplineCandidates,
    check_degree,
    check_knots,
)
from .features import feature_set
from .forward import forward_select, lstsq_sse
from .metrics import score as score_all
from .regressor import ModelError

__all__ = ["MOFRegressor", "OLSRegressor", "StepwiseRegressor", "predicted_squared_error"]


def predicted_squared_error(z, y, n_params, sigma2_max=None):
    """Morelli's predicted squared error ``MSFE + sigma_max^2 * p / N``.

    Parameters
    ----------
    z, y : array_like
        Measured and modelled values, 1-D, equal length ``N``.
    n_params : int
        ``p``, the number of model parameters (the constant term included).
    sigma2_max : float, optional
        Upper bound of the fit-error variance; default the variance of ``z`` about its
        mean, ``(1/N) sum (z - mean(z))^2``.

    Returns
    -------
    float
    """
    z = np.asarray(z, float)
    y = np.asarray(y, float)
    n = z.shape[0]
    if sigma2_max is None:
        sigma2_max = float(np.mean((z - z.mean()) ** 2))
    return float(np.mean((z - y) ** 2) + sigma2_max * n_params / n)


def _ols_statsmodels(x, y):
    """statsmodels OLS of ``y`` on ``[1, x]``: (results, params, bse, conf_int)."""
    import statsmodels.api as sm

    design = np.column_stack([np.ones(x.shape[0]), x])
    res = sm.OLS(y, design).fit()
    return res, np.asarray(res.params), np.asarray(res.bse), np.asarray(res.conf_int(0.05))


def _encode_state(value):
    """A fitted attribute as JSON: arrays and tuples tagged so they read back as such."""
    if isinstance(value, np.ndarray):
        return {"__ndarray__": value.tolist(), "dtype": value.dtype.str,
                "shape": list(value.shape)}
    if isinstance(value, tuple):
        return {"__tuple__": [_encode_state(v) for v in value]}
    if isinstance(value, list):
        return [_encode_state(v) for v in value]
    if isinstance(value, dict):
        return {k: _encode_state(v) for k, v in value.items()}
    if isinstance(value, np.generic):
        return value.item()
    return value


def _decode_state(value):
    """Inverse of :func:`_encode_state`."""
    if isinstance(value, dict):
        if "__ndarray__" in value:
            return np.asarray(value["__ndarray__"], dtype=value["dtype"]).reshape(
                value["shape"])
        if "__tuple__" in value:
            return tuple(_decode_state(v) for v in value["__tuple__"])
        return {k: _decode_state(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_decode_state(v) for v in value]
    return value


class _LinearBaseline(BaseRegressor):
    """Shared data handling, prediction, metrics and save/load of the linear baselines.

    Parameters and validated inputs come from
    :class:`~sysid.identification.base.BaseRegressor`.
    """

    #: Set means fitted (:func:`~sysid.identification.base.check_is_fitted`).
    _FITTED_ATTRIBUTE = "coef_"

    def design_matrix(self, data):
        """Regressor matrix of ``data``, shape (n, len(terms_)), columns as ``terms_``."""
        return self.validated_x(data)

    def save(self, folder):
        """Save into ``folder`` as ``model.json`` (atomic): parameters and fitted state.

        Parameters
        ----------
        folder : str or path-like
            Created if missing.

        Returns
        -------
        pathlib.Path
            ``folder``.
        """
        self._check_fitted()
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        # Every public fitted attribute (name ending in "_"); floats are written as
        # their shortest round-trip text, so the loaded model predicts bit for bit.
        state = {k: _encode_state(v) for k, v in vars(self).items()
                 if k.endswith("_") and not k.startswith("_")}
        write_json(folder / "model.json", {"class": type(self).__name__,
                                           "params": self.get_params(), "state": state},
                   indent=1)
        return folder

    @classmethod
    def load(cls, folder):
        """Load a model saved by :meth:`save`; it predicts identically.

        Raises
        ------
        ModelError
            No readable ``model.json`` of this class in ``folder``.
        """
        folder = Path(folder)
        try:
            meta = json.loads((folder / "model.json").read_text())
            if meta.get("class") != cls.__name__:
                raise ValueError(f"it holds a {meta.get('class')!r}, not a {cls.__name__}")
            est = cls.from_params(meta["params"])
            for k, v in meta["state"].items():
                setattr(est, k, _decode_state(v))
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as err:
            raise ModelError(f"cannot load the model in {folder}: {err}. Delete the folder "
                             "to refit it.") from None
        return est

    def predict(self, data):
        """Model output ``intercept_ + design_matrix(data) @ coef_``, shape (n_samples,)."""
        self._check_fitted()
        return self.intercept_ + self.design_matrix(data) @ self.coef_

    def evaluate(self, data):
        """Every metric of :mod:`sysid.identification.metrics` on ``data`` (floats)."""
        self._check_fitted()
        y = validation.target_vector(data, self.target)
        return score_all(y, self.predict(data))

    def score(self, data):
        """Coefficient of determination R^2 (scikit-learn's convention for regressors)."""
        return self.evaluate(data)["r2"]


class OLSRegressor(_LinearBaseline):
    """Ordinary least squares of ``target`` on a constant and every feature (statsmodels).

    Parameters
    ----------
    features : FeatureSet or str
        The regressors (a feature set or the name of a registered one).
    target : str
        Column of the data to model.

    Attributes (after :meth:`fit`)
    -------------------------------
    terms_ : tuple of str
        The feature names, the order of ``coef_``.
    coef_ : ndarray, shape (k,)
    intercept_ : float
    stderr_ : ndarray, shape (k + 1,)
        Standard errors of ``[intercept_, *coef_]``: the square roots of the diagonal of
        ``s^2 (X^T X)^-1``, ``s^2 = SSE / (N - k - 1)``.
    conf_int_ : ndarray, shape (k + 1, 2)
        95 % confidence intervals (Student t) of ``[intercept_, *coef_]``.
    summary_ : str
        statsmodels' summary table.
    n_params_ : int
        ``k + 1``.
    fit_time_s_ : float
    """

    def __init__(self, features, target):
        self.features = features
        self.target = target

    def fit(self, data):
        """Fit on ``data`` (the feature-set inputs and the target). Returns ``self``.

        Raises
        ------
        ModelError
            NaN/inf in the features or target, a missing target column, fewer samples
            than ``k + 2`` (no residual degree of freedom), or linearly dependent
            regressors.
        """
        t0 = time.perf_counter()
        x, y = self.validated_xy(data, reset=True)
        n, k = x.shape
        if n < k + 2:
            raise ModelError(f"OLS with {k + 1} parameters needs at least {k + 2} samples, "
                             f"got {n}.")
        design = np.column_stack([np.ones(n), x])
        rank = np.linalg.matrix_rank(design)
        if rank < k + 1:
            raise ModelError(f"the constant and the {k} features of "
                             f"{feature_set(self.features).name!r} are linearly dependent "
                             f"on this data (rank {rank} < {k + 1}).")
        res, params, bse, ci = _ols_statsmodels(x, y)
        self.terms_ = tuple(feature_set(self.features).names)
        self.intercept_ = float(params[0])
        self.coef_ = params[1:].copy()
        self.stderr_ = bse
        self.conf_int_ = ci
        self.n_params_ = k + 1
        self.fit_time_s_ = time.perf_counter() - t0
        with warnings.catch_warnings():       # small-sample normality-test warnings
            warnings.simplefilter("ignore")
            self.summary_ = res.summary(yname=self.target,
                                        xname=["const", *self.terms_]).as_text()
        return self


class StepwiseRegressor(_LinearBaseline):
    """Stepwise regression over the features, SIDPAC style (Klein & Morelli 2006, ch. 5).

    The model starts with the constant only. Each step first tries to remove a term,
    then to add one:

    * ``criterion="f"``: the term in the model with the smallest partial F,
      ``F = (SSE_without - SSE) / (SSE / (N - p))``, leaves if ``F < f_out``; otherwise
      the candidate with the largest partial F, ``F = (SSE - SSE_with) / (SSE_with /
      (N - p - 1))``, enters if ``F > f_in``;
    * ``criterion="pse"``: the removal that lowers the predicted squared error most is
      made if it lowers it; otherwise the candidate that lowers it most enters if it
      lowers it (see :func:`predicted_squared_error`).

    It stops when nothing changes, when a set of terms would repeat, or after
    ``max_steps``. The final terms are refitted by statsmodels OLS.

    Parameters
    ----------
    features : FeatureSet or str
        The candidate terms.
    target : str
    criterion : {"pse", "f"}
    f_in, f_out : float
        Partial-F thresholds to enter and to leave (``f_out <= f_in``, else a term could
        cycle in and out); used with ``criterion="f"``.
    max_terms : int, optional
        Most terms in the model besides the constant (default: all the features).
    max_steps : int, optional
        Default ``4 * k + 10``.

    Attributes (after :meth:`fit`)
    -------------------------------
    terms_ : tuple of str
        All feature names, the order of ``coef_`` (zero for terms not selected).
    selected_ : tuple of str
        The selected terms, in order of entry.
    history_ : list of dict
        One row per step: ``step``, ``term``, ``action`` (``"entered"``/``"removed"``),
        ``f`` (partial F of the term), ``pse``, ``r2`` and ``n_params`` after the step.
    coef_, intercept_, n_params_, fit_time_s_
    stderr_, conf_int_ : ndarray, shape (s + 1,) and (s + 1, 2)
        Standard errors and 95 % intervals of ``[intercept_, *coef of selected_]``.
    """

    def __init__(self, features, target, criterion="pse", f_in=4.0, f_out=4.0,
                 max_terms=None, max_steps=None):
        self.features = features
        self.target = target
        self.criterion = criterion
        self.f_in = f_in
        self.f_out = f_out
        self.max_terms = max_terms
        self.max_steps = max_steps

    def fit(self, data):
        """Select and fit the terms on ``data``. Returns ``self``.

        Raises
        ------
        ModelError
            Unknown criterion, ``f_out > f_in``, NaN/inf in the data, a missing target
            column or fewer than three samples.
        """
        t0 = time.perf_counter()
        if self.criterion not in ("pse", "f"):
            raise ModelError(f"criterion must be 'pse' or 'f', got {self.criterion!r}.")
        if self.criterion == "f" and not self.f_out <= self.f_in:
            raise ModelError(f"f_out ({self.f_out}) must not exceed f_in ({self.f_in}): "
                             "a term could enter and leave forever.")
        x, y = self.validated_xy(data, reset=True)
        n, k = x.shape
        if n < 3:
            raise ModelError(f"stepwise regression needs at least 3 samples, got {n}.")
        names = tuple(feature_set(self.features).names)
        max_terms = min(k, n - 2) if self.max_terms is None else min(self.max_terms, k,
                                                                        n - 2)
        max_steps = 4 * k + 10 if self.max_steps is None else self.max_steps
        ones = np.ones((n, 1))
        sst = float(np.sum((y - y.mean()) ** 2))
        s2_max = sst / n
        floor = np.finfo(float).eps * max(sst, np.finfo(float).tiny)

        def sse_of(terms):
            return lstsq_sse(np.column_stack([ones, x[:, list(terms)]]), y)

        def pse(sse_val, p):
            return sse_val / n + s2_max * p / n

        def r2(sse_val):
            return 1.0 - sse_val / sst if sst > 0 else float(sse_val == 0)

        # partial F of a term entering / leaving a model of p parameters (SSE ``sse``);
        # the floor keeps an exact fit from dividing by zero
        def f_enter(sse_a, sse, p):
            return (sse - sse_a) / max(sse_a / (n - p - 1), floor)

        def f_leave(sse_d, sse, p):
            return (sse_d - sse) / max(sse / (n - p), floor)

        def accept_entry(sse_a, sse, model):
            p = len(model) + 1
            return (f_enter(sse_a, sse, p) > self.f_in if self.criterion == "f"
                    else pse(sse_a, p + 1) < pse(sse, p))

        def accept_removal(sse_d, sse, model):
            p = len(model) + 1
            return (f_leave(sse_d, sse, p) < self.f_out if self.criterion == "f"
                    else pse(sse_d, p - 1) < pse(sse, p))

        # the SSE scores every trial subset; removal is tried first at each step
        path = forward_select(
            range(k), lambda model, trial: [sse_of(model + [j]) for j in trial],
            initial_score=sse_of([]), accept=accept_entry, max_terms=max_terms,
            removal_score=lambda model, trial: [sse_of([t for t in model if t != j])
                                                for j in trial],
            accept_removal=accept_removal, max_steps=max_steps)
        model, history = list(path.selected), []
        for i, st in enumerate(path.steps):
            p = st.n_before + 1
            removed = st.action == "removed"
            f_val = (f_leave if removed else f_enter)(st.score, st.previous, p)
            p_after = p - 1 if removed else p + 1
            history.append({"step": i + 1, "term": names[st.term], "action": st.action,
                            "f": float(f_val), "pse": pse(st.score, p_after),
                            "r2": r2(st.score), "n_params": p_after})

        _, params, bse, ci = _ols_statsmodels(x[:, model], y)
        coef = np.zeros(k)
        coef[model] = params[1:]
        self.terms_ = names
        self.selected_ = tuple(names[j] for j in model)
        self.history_ = history
        self.intercept_ = float(params[0])
        self.coef_ = coef
        self.stderr_ = bse
        self.conf_int_ = ci
        self.n_params_ = len(model) + 1
        self.fit_time_s_ = time.perf_counter() - t0
        return self


class MOFRegressor(_LinearBaseline):
    """Multivariate orthogonal-function model (Morelli 1998; Klein & Morelli 2006, ch. 5).

    Candidates are all the products of powers of the ``variables`` with total degree 1
    to ``max_degree`` (scikit-learn's ``PolynomialFeatures``), e.g. ``x, z, x^2, x*z,
    z^2`` for two variables and degree 2, and, with ``spline_variable``, Morelli's
    spline terms: for each knot ``k`` the truncated power function ``(v - k)+^s =
    max(v - k, 0)**s`` of that variable and its products with each other variable to
    the first power (``(alpha-k)+^1``, ``(alpha-k)+^1*elevator``, ...). They let the
    model bend at the knots (a change of slope for ``s = 1``) without a high-degree
    polynomial. Polynomial and spline candidates compete in the same forward selection,
    starting from the constant function: at each step every remaining candidate is
    orthogonalised (modified Gram-Schmidt) against the orthogonal functions already
    chosen, and the one whose orthogonal part reduces the squared fit error most,
    ``(p_j^T z)^2 / (p_j^T p_j)``, enters. Because the functions are mutually
    orthogonal, each one's parameter and its error reduction are independent of the
    others. The path runs to ``max_terms``; the model kept is the prefix with the
    smallest PSE (:func:`predicted_squared_error`).

    The kept orthogonal functions ``P`` relate to the ordinary candidate terms ``X``
    (the constant first, in order of entry) by ``X = P R`` with ``R`` upper triangular,
    so the model ``P a`` is the polynomial ``X theta`` with ``theta = R^-1 a``: ``coef_``
    gives one ordinary coefficient per candidate term of ``terms_`` (zero for terms not
    selected), spline terms included.

    Parameters
    ----------
    features : FeatureSet or str
        Supplies the variables (each feature is one variable).
    target : str
    max_degree : int
        Highest total degree of a candidate term.
    variables : sequence of str, optional
        Names of the features to build the candidates from (default: all of them).
    max_terms : int, optional
        Longest selection path besides the constant (default: all candidates, at most
        ``N - 2``).
    tol : float
        A candidate whose orthogonal part has a norm below ``tol`` times its own norm is
        dependent on the chosen ones and is dropped. This also drops the spline terms of
        a knot outside the training range of ``spline_variable``: above it they are
        zero, below it (with ``spline_degree <= max_degree``) they duplicate polynomial
        terms -- the first of such a pair to enter keeps the coefficient.
    spline_variable : str, optional
        The variable (one of ``variables``, e.g. ``"alpha"``) the splines are in; None
        (default) for polynomial candidates only.
    spline_knots : sequence of float
        Knots ``k`` in the units of ``spline_variable`` (rad for alpha), finite and
        strictly increasing; required with ``spline_variable``, empty without it.
    spline_degree : int
        The power ``s >= 1`` of the truncated power functions.

    Attributes (after :meth:`fit`)
    -------------------------------
    terms_ : tuple of str
        Candidate terms, the order of ``coef_``: the polynomial terms (e.g.
        ``"alpha^2*elevator"``), then the spline terms (e.g. ``"(alpha-0.2618)+^1"``,
        ``"(alpha-0.2618)+^1*elevator"``; the knot as :func:`repr` of the float, which
        reads back exactly, ``"(alpha+0.1)+^1"`` for ``k = -0.1``).
    powers_ : ndarray, shape (len(terms_) - len(spline_terms_), len(variables_))
        The exponent of each variable in each polynomial term (the first entries of
        ``terms_``).
    spline_terms_ : tuple of (float, int, str or None)
        ``(knot, power, multiplier)`` of each spline term (the last entries of ``terms_``):
        the term is ``max(v - knot, 0)**power``, times the variable ``multiplier`` unless
        it is None; knots in the order given, the pure term first, then the other
        variables in the order of ``variables_``. Empty without ``spline_variable``.
    spline_variable_ : str or None
        The variable of the splines.
    variables_ : tuple of str
    selected_ : tuple of str
        Terms kept, in order of entry.
    history_ : list of dict
        The selection path: ``step``, ``term``, ``action`` (``"entered"`` for a term kept,
        ``"rejected"`` for a term of the path past the PSE minimum), ``pse``, ``r2`` and
        ``n_params`` after its entry.
    coef_, intercept_, n_params_, fit_time_s_
    """

    def __init__(self, features, target, max_degree=3, variables=None, max_terms=None,
                 tol=1e-8, spline_variable=None, spline_knots=(), spline_degree=1):
        self.features = features
        self.target = target
        self.max_degree = max_degree
        self.variables = variables
        self.max_terms = max_terms
        self.tol = tol
        self.spline_variable = spline_variable
        self.spline_knots = spline_knots
        self.spline_degree = spline_degree

    def get_params(self, deep=False):
        """As :meth:`BaseRegressor.get_params
        <sysid.identification.base.BaseRegressor.get_params>`, with ``variables`` and
        ``spline_knots`` as plain lists (JSON)."""
        p = super().get_params(deep)
        if p["variables"] is not None:
            p["variables"] = list(p["variables"])
        p["spline_knots"] = np.asarray(p["spline_knots"]).tolist()   # plain floats, JSON
        return p

    def _variable_index(self):
        names = tuple(feature_set(self.features).names)
        if self.variables is None:
            return names, list(range(len(names)))
        if isinstance(self.variables, str):
            raise ModelError(f"variables must be a sequence of feature names, not the "
                             f"single string {self.variables!r}.")
        missing = [v for v in self.variables if v not in names]
        if missing:
            raise ModelError(f"variables {missing} are not features of "
                             f"{feature_set(self.features).name!r} (features: "
                             f"{list(names)}).")
        if len(set(self.variables)) != len(self.variables) or not self.variables:
            raise ModelError(f"variables must be distinct and non-empty, got "
                             f"{list(self.variables)}.")
        return tuple(self.variables), [names.index(v) for v in self.variables]

    def _spline_spec(self, variables):
        """Checked ``(spline_variable, knots (K,), degree)``, or None without splines."""
        try:                    # the spline library's checks, worded with our arguments
            s = check_degree(self.spline_degree, "spline_degree")
            knots = check_knots(self.spline_knots, "spline_knots")
        except CandidateError as exc:
            raise ModelError(str(exc)) from None
        if self.spline_variable is None:
            if knots.size:
                raise ModelError(f"spline_knots {knots.tolist()} given without "
                                 "spline_variable.")
            return None
        sv = self.spline_variable
        if not isinstance(sv, str) or sv not in variables:
            raise ModelError(f"spline_variable {sv!r} is not one of the variables "
                             f"{list(variables)}.")
        if not knots.size:
            raise ModelError(f"spline_variable {sv!r} needs at least one knot in "
                             "spline_knots.")
        return sv, knots + 0.0, int(s)                     # + 0.0: -0.0 -> 0.0 in names

    def _candidate_library(self):
        """The fitted candidates, ``terms_`` in order: polynomial, then spline terms.

        Built from ``variables_``, ``powers_``, ``spline_variable_`` and
        ``spline_terms_`` (so a loaded model has it too) and kept while those stay the
        same objects: predicting a few samples at a time (inside an integration loop)
        should not rebuild it.
        """
        key = (self.variables_, self.powers_, self.spline_variable_, self.spline_terms_)
        cached = vars(self).get("_library")
        if cached is None or any(a is not b for a, b in zip(cached[0], key)):
            parts = [PolynomialCandidates.from_powers(self.variables_, self.powers_)]
            if self.spline_terms_:
                parts.append(SplineCandidates.from_terms(
                    self.variables_, self.spline_variable_, self.spline_terms_))
            cached = self._library = (key, CandidateLibrary(parts))
        return cached[1]

    def _candidates(self, v, subset=None):
        """(n, len(terms_)) candidate terms of the variable matrix ``v`` (n, n_vars).

        ``subset``: indices into ``terms_``; only those columns, in that order.
        """
        return self._candidate_library().evaluate(v, subset)

    def predict(self, data):
        """Model output, shape (n_samples,): ``intercept_ + design_matrix(data) @ coef_``,
        evaluating only the terms with a non-zero coefficient (fast for small batches,
        e.g. inside an integration loop)."""
        self._check_fitted()
        v = self.validated_x(data)       # first: it names a feature set changed since fit
        names = tuple(feature_set(self.features).names)
        cols = [names.index(name) for name in self.variables_]
        keep = np.flatnonzero(self.coef_)
        x = self._candidates(v[:, cols], keep)
        return self.intercept_ + x @ self.coef_[keep]

    def design_matrix(self, data):
        """Candidate terms of ``data``, shape (n, len(terms_)), columns as ``terms_``."""
        self._check_fitted()
        v = self.validated_x(data)       # first: it names a feature set changed since fit
        names = tuple(feature_set(self.features).names)
        cols = [names.index(name) for name in self.variables_]
        return self._candidates(v[:, cols])

    def fit(self, data):
        """Select orthogonal functions, expand them to a polynomial. Returns ``self``.

        Raises
        ------
        ModelError
            Bad ``max_degree`` or ``variables``; a ``spline_variable`` not among the
            variables, ``spline_knots`` not finite or not strictly increasing (or given
            without ``spline_variable``, or empty with it), ``spline_degree`` not a
            positive integer; NaN/inf in the data, a missing target column or fewer
            than three samples.
        """
        t0 = time.perf_counter()
        if not isinstance(self.max_degree, (int, np.integer)) or self.max_degree < 1:
            raise ModelError(f"max_degree must be an integer >= 1, got "
                             f"{self.max_degree!r}.")
        variables, cols = self._variable_index()
        spline = self._spline_spec(variables)
        x, z = self.validated_xy(data, reset=True)
        n = x.shape[0]
        if n < 3:
            raise ModelError(f"MOF modelling needs at least 3 samples, got {n}.")
        v = x[:, cols]
        self.powers_ = PolynomialCandidates(variables, int(self.max_degree)).powers
        self.variables_ = variables
        self.spline_variable_ = None if spline is None else spline[0]
        self.spline_terms_ = () if spline is None else SplineCandidates(variables,
                                                                         *spline).terms
        cand = self._candidates(v)                            # (n, m)
        m = cand.shape[1]
        max_terms = min(m, n - 2) if self.max_terms is None else min(self.max_terms, m,
                                                                        n - 2)
        # scale each ordinary function to unit RMS (the constant first): conditioning only
        full = np.column_stack([np.ones(n), cand])
        scale = np.sqrt(np.mean(full ** 2, axis=0))
        scale[scale == 0] = 1.0
        xs = full / scale
        q0 = xs[:, 0] / np.linalg.norm(xs[:, 0])
        q_list, order = [q0], [0]
        w = xs[:, 1:] - np.outer(q0, q0 @ xs[:, 1:])       # orthogonal parts, (n, m)
        norms0 = np.linalg.norm(xs[:, 1:], axis=0)
        alive = norms0 > 0                     # all-zero candidates never enter
        sst = float(np.sum((z - z.mean()) ** 2))
        s2_max = sst / n
        resid = z - q0 * (q0 @ z)
        path = []

        def score(_chosen, trial):
            # change of the squared fit error if candidate j's orthogonal part enters,
            # -(p_j^T z)^2 / (p_j^T p_j) (the entered ones are not in ``trial``); NaN
            # for a candidate dependent on the chosen functions
            wn = np.linalg.norm(w, axis=0)
            ok = alive & (wn > self.tol * np.where(norms0 > 0, norms0, 1.0))
            gain = np.where(ok, (w.T @ resid) ** 2 / np.where(ok, wn, 1.0) ** 2, -np.inf)
            return np.where(ok, -gain, np.nan)[trial]

        def enter(step):
            # orthogonalise what is left against the function that entered
            nonlocal w, resid
            j = step.term
            qj = w[:, j].copy()
            qmat = np.column_stack(q_list)
            qj -= qmat @ (qmat.T @ qj)                        # re-orthogonalise
            qj /= np.linalg.norm(qj)
            q_list.append(qj)
            order.append(j + 1)
            w -= np.outer(qj, qj @ w)
            resid = resid - qj * (qj @ resid)
            sse = float(resid @ resid)
            path.append((j, sse / n + s2_max * len(order) / n,
                         1.0 - sse / sst if sst > 0 else float(sse == 0), len(order)))

        # the whole path to max_terms (every entry accepted); PSE picks its prefix below
        forward_select(range(m), score, max_terms=max_terms, on_step=enter)
        pses = [s2_max + s2_max / n] + [pp[1] for pp in path]   # [0]: the constant alone
        keep = int(np.argmin(pses))                           # terms kept besides 1
        sel = order[:keep + 1]
        qmat = np.column_stack(q_list[:keep + 1])
        r = qmat.T @ xs[:, sel]                               # upper triangular
        a = qmat.T @ z
        theta = solve_triangular(np.triu(r), a) / scale[sel]
        coef = np.zeros(m)
        coef[np.asarray(sel[1:], int) - 1] = theta[1:]
        self.terms_ = self._candidate_library().names
        self.selected_ = tuple(self.terms_[j - 1] for j in sel[1:])
        self.history_ = [{"step": i + 1, "term": self.terms_[j],
                          "action": "entered" if i < keep else "rejected", "pse": pse_i,
                          "r2": r2_i, "n_params": p_i}
                         for i, (j, pse_i, r2_i, p_i) in enumerate(path)]
        self.intercept_ = float(theta[0])
        self.coef_ = coef
        self.n_params_ = keep + 1
        self.fit_time_s_ = time.perf_counter() - t0
        return self
