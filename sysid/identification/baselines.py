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
``fit_time_s_`` (wall time of the fit, s). statsmodels and scikit-learn (the ``ml``
extra) are imported when a model is fitted, not with this module.

References
----------
Morelli, E. A., "Global Nonlinear Parametric Modeling with Application to F-16
Aerodynamics", Proc. American Control Conference, Philadelphia, 1998.
Klein, V. and Morelli, E. A., *Aircraft System Identification: Theory and Practice*,
AIAA Education Series, 2006, chapter 5 (regression, stepwise regression, orthogonal
functions, PSE).
"""

import time
import warnings

import numpy as np
from scipy.linalg import solve_triangular

from .features import feature_set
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


class _LinearBaseline:
    """Shared data handling, prediction and metrics of the linear baselines."""

    _PARAMS = ("target",)

    def get_params(self):
        """Constructor arguments (the feature set as a dict), JSON-serialisable."""
        p = {k: getattr(self, k) for k in self._PARAMS}
        p["features"] = feature_set(self.features).to_dict()
        return p

    def _features(self, data):
        fs = feature_set(self.features)
        x = fs.evaluate(data)                 # FeatureError names a missing column
        bad = ~np.isfinite(x)
        if bad.any():
            cols = [fs.names[j] for j in np.flatnonzero(bad.any(axis=0))]
            raise ModelError(f"feature set {fs.name!r} gives NaN/inf on this data in "
                             f"{bad.any(axis=1).sum()} rows, features {cols}.")
        return x

    def _target(self, data):
        if self.target not in data.columns:
            raise ModelError(f"target column {self.target!r} is not in the data.")
        try:
            y = data[self.target].to_numpy(float)
        except (TypeError, ValueError) as exc:
            raise ModelError(f"target column {self.target!r} is not numeric: "
                             f"{exc}") from None
        bad = ~np.isfinite(y)
        if bad.any():
            raise ModelError(f"target column {self.target!r} has {bad.sum()} NaN/inf "
                             "values.")
        return y

    def _xy(self, data):
        return self._features(data), self._target(data)

    def design_matrix(self, data):
        """Regressor matrix of ``data``, shape (n, len(terms_)), columns as ``terms_``."""
        return self._features(data)

    def _check_fitted(self):
        if not hasattr(self, "coef_"):
            raise ModelError(f"this {type(self).__name__} is not fitted yet; call fit "
                             "first.")

    def predict(self, data):
        """Model output ``intercept_ + design_matrix(data) @ coef_``, shape (n_samples,)."""
        self._check_fitted()
        return self.intercept_ + self.design_matrix(data) @ self.coef_

    def evaluate(self, data):
        """Every metric of :mod:`sysid.identification.metrics` on ``data`` (floats)."""
        self._check_fitted()
        y = self._target(data)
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
        x, y = self._xy(data)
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


def _sse(design, y):
    """Residual sum of squares of the least-squares fit of ``y`` on ``design``."""
    theta, *_ = np.linalg.lstsq(design, y, rcond=None)
    r = y - design @ theta
    return float(r @ r)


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

    _PARAMS = ("target", "criterion", "f_in", "f_out", "max_terms", "max_steps")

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
        x, y = self._xy(data)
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
            return _sse(np.column_stack([ones, x[:, list(terms)]]), y)

        def pse(sse_val, p):
            return sse_val / n + s2_max * p / n

        def r2(sse_val):
            return 1.0 - sse_val / sst if sst > 0 else float(sse_val == 0)

        model, history, seen = [], [], {()}
        sse = sse_of(model)
        for step in range(1, max_steps + 1):
            p = len(model) + 1
            action = None
            # removal first (never the only-just-entered term in the same step)
            if len(model) > 1:
                drops = [(sse_of([t for t in model if t != j]), j) for j in model[:-1]]
                sse_d, j = min(drops)
                f_j = (sse_d - sse) / max(sse / (n - p), floor)
                if (f_j < self.f_out if self.criterion == "f"
                        else pse(sse_d, p - 1) < pse(sse, p)):
                    action, term, new_sse, f_val = "removed", j, sse_d, f_j
            if action is None and len(model) < max_terms:
                cands = [j for j in range(k) if j not in model]
                if cands:
                    adds = [(sse_of(model + [j]), j) for j in cands]
                    sse_a, j = min(adds)
                    f_j = (sse - sse_a) / max(sse_a / (n - p - 1), floor)
                    if (f_j > self.f_in if self.criterion == "f"
                            else pse(sse_a, p + 1) < pse(sse, p)):
                        action, term, new_sse, f_val = "entered", j, sse_a, f_j
            if action is None:
                break
            new_model = ([t for t in model if t != term] if action == "removed"
                         else model + [term])
            key = tuple(sorted(new_model))
            if key in seen:
                break
            seen.add(key)
            model, sse = new_model, new_sse
            history.append({"step": step, "term": names[term], "action": action,
                            "f": float(f_val), "pse": pse(sse, len(model) + 1),
                            "r2": r2(sse), "n_params": len(model) + 1})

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


def _base(name):
    """A variable's name as a factor of a term: parenthesised unless an identifier."""
    return name if name.isidentifier() else f"({name})"


def _term_name(variables, powers):
    parts = []
    for v, k in zip(variables, powers):
        if k == 0:
            continue
        base = _base(v)
        parts.append(base if k == 1 else f"{base}^{int(k)}")
    return "*".join(parts)


def _spline_name(variable, knot, power, multiplier):
    """Name of a spline term, e.g. ``"(alpha-0.2618)+^1*elevator"``.

    The knot is written with :func:`repr` of the float, the shortest text that reads
    back as the same float, so ``float`` of the text between the sign and ``")+"``
    recovers the knot exactly; a negative knot is written as ``"(alpha+0.1)+^1"``.
    """
    sign, mag = ("+", -knot) if knot < 0 else ("-", knot)
    name = f"({_base(variable)}{sign}{mag!r})+^{power}"
    return name if multiplier is None else f"{name}*{_base(multiplier)}"


def _spline_candidates(v, variables, spline_variable, spline_terms):
    """Spline columns ``max(v_s - k, 0)**s [* v_m]``, (n, len(spline_terms)).

    ``v`` (n, len(variables)) holds the variables; ``v_s`` is ``spline_variable``'s
    column, ``v_m`` the multiplier's.
    """
    out = np.empty((v.shape[0], len(spline_terms)))
    vs = v[:, variables.index(spline_variable)]
    for t, (knot, power, mult) in enumerate(spline_terms):
        out[:, t] = np.maximum(vs - knot, 0.0) ** power
        if mult is not None:
            out[:, t] *= v[:, variables.index(mult)]
    return out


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

    _PARAMS = ("target", "max_degree", "variables", "max_terms", "tol", "spline_variable",
               "spline_knots", "spline_degree")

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

    def get_params(self):
        p = super().get_params()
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
        s = self.spline_degree
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 1:
            raise ModelError(f"spline_degree must be a positive integer, got {s!r}.")
        try:
            knots = np.asarray(self.spline_knots, dtype=float)
        except (TypeError, ValueError):
            knots = None
        if knots is None or knots.ndim != 1:
            raise ModelError(f"spline_knots must be a sequence of numbers, got "
                             f"{self.spline_knots!r}.")
        if not np.all(np.isfinite(knots)):
            raise ModelError(f"spline_knots must be finite, got {knots.tolist()}.")
        if np.any(np.diff(knots) <= 0):
            raise ModelError(f"spline_knots must be strictly increasing, got "
                             f"{knots.tolist()}.")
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

    def _candidates(self, v, subset=None):
        """(n, len(terms_)) candidate terms of the variable matrix ``v`` (n, n_vars).

        ``subset``: indices into ``terms_``; only those columns, in that order.
        """
        n_poly = self.powers_.shape[0]
        if subset is None:
            subset = range(n_poly + len(self.spline_terms_))
        subset = list(subset)
        out = np.ones((v.shape[0], len(subset)))
        spline = []
        for j, t in enumerate(subset):                   # loop over terms, not samples
            if t >= n_poly:
                spline.append((j, self.spline_terms_[t - n_poly]))
                continue
            pw = self.powers_[t]
            for i in np.flatnonzero(pw):
                out[:, j] *= v[:, i] ** pw[i]
        if spline:
            cols = [j for j, _ in spline]
            out[:, cols] = _spline_candidates(v, self.variables_, self.spline_variable_,
                                              [term for _, term in spline])
        return out

    def predict(self, data):
        """Model output, shape (n_samples,): ``intercept_ + design_matrix(data) @ coef_``,
        evaluating only the terms with a non-zero coefficient (fast for small batches,
        e.g. inside an integration loop)."""
        self._check_fitted()
        names = tuple(feature_set(self.features).names)
        cols = [names.index(name) for name in self.variables_]
        keep = np.flatnonzero(self.coef_)
        x = self._candidates(self._features(data)[:, cols], keep)
        return self.intercept_ + x @ self.coef_[keep]

    def design_matrix(self, data):
        """Candidate terms of ``data``, shape (n, len(terms_)), columns as ``terms_``."""
        self._check_fitted()
        names = tuple(feature_set(self.features).names)
        cols = [names.index(name) for name in self.variables_]
        return self._candidates(self._features(data)[:, cols])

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
        from sklearn.preprocessing import PolynomialFeatures

        t0 = time.perf_counter()
        if not isinstance(self.max_degree, (int, np.integer)) or self.max_degree < 1:
            raise ModelError(f"max_degree must be an integer >= 1, got "
                             f"{self.max_degree!r}.")
        variables, cols = self._variable_index()
        spline = self._spline_spec(variables)
        x, z = self._xy(data)
        n = x.shape[0]
        if n < 3:
            raise ModelError(f"MOF modelling needs at least 3 samples, got {n}.")
        v = x[:, cols]
        poly = PolynomialFeatures(self.max_degree, include_bias=False).fit(v[:1])
        self.powers_ = np.asarray(poly.powers_, int)
        self.variables_ = variables
        self.spline_variable_ = None if spline is None else spline[0]
        self.spline_terms_ = () if spline is None else tuple(
            (float(k), spline[2], mult) for k in spline[1]
            for mult in (None, *(u for u in variables if u != spline[0])))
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
        alive = norms0 > 0
        sst = float(np.sum((z - z.mean()) ** 2))
        s2_max = sst / n
        resid = z - q0 * (q0 @ z)
        path = []
        for _ in range(max_terms):
            wn = np.linalg.norm(w, axis=0)
            ok = alive & (wn > self.tol * np.where(norms0 > 0, norms0, 1.0))
            if not ok.any():
                break
            gain = np.where(ok, (w.T @ resid) ** 2 / np.where(ok, wn, 1.0) ** 2, -np.inf)
            j = int(np.argmax(gain))
            qj = w[:, j].copy()
            qmat = np.column_stack(q_list)
            qj -= qmat @ (qmat.T @ qj)                        # re-orthogonalise
            qj /= np.linalg.norm(qj)
            q_list.append(qj)
            order.append(j + 1)
            alive[j] = False
            w -= np.outer(qj, qj @ w)
            resid = resid - qj * (qj @ resid)
            sse = float(resid @ resid)
            path.append((j, sse / n + s2_max * len(order) / n,
                         1.0 - sse / sst if sst > 0 else float(sse == 0), len(order)))
        pses = [s2_max + s2_max / n] + [pp[1] for pp in path]   # [0]: the constant alone
        keep = int(np.argmin(pses))                           # terms kept besides 1
        sel = order[:keep + 1]
        qmat = np.column_stack(q_list[:keep + 1])
        r = qmat.T @ xs[:, sel]                               # upper triangular
        a = qmat.T @ z
        theta = solve_triangular(np.triu(r), a) / scale[sel]
        coef = np.zeros(m)
        coef[np.asarray(sel[1:], int) - 1] = theta[1:]
        self.terms_ = (tuple(_term_name(variables, pw) for pw in self.powers_)
                       + tuple(_spline_name(self.spline_variable_, *st)
                               for st in self.spline_terms_))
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
