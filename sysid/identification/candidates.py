"""Candidate term libraries: named regressor columns built from data, apart from selection.

A library says *which* terms a classical model may use; a selector
(:func:`~sysid.identification.forward.forward_select`, used by the stepwise, MOF and
cross-validated selections) says *which of them* it keeps. Every library has the same
small interface (:class:`Candidates`):

* ``names`` -- tuple of str, one per candidate column;
* ``evaluate(data, columns=None)`` -- float64 array of shape ``(n, len(columns))``
  (all the candidates by default), column ``j`` the candidate ``columns[j]``.

The libraries:

* :class:`PolynomialCandidates` -- every product of powers of the variables with total
  degree 1 to ``max_degree`` (``x, z, x^2, x*z, z^2`` for two variables and degree 2),
  in scikit-learn's ``PolynomialFeatures`` order;
* :class:`SplineCandidates` -- Morelli's (1998) truncated power splines in one variable,
  ``(v - k)+^s = max(v - k, 0)**s`` at each knot ``k``, and their products with each
  other variable to the first power;
* :class:`ExpressionCandidates` -- user expressions over the columns of a data set
  (``"alpha**2"``, ``"elevator*mach"``; the grammar of
  :mod:`~sysid.identification.features`);
* :class:`CallableCandidates` -- user functions ``f(data) -> (n,)``;
* :class:`CandidateLibrary` -- several libraries side by side (names concatenated).

Polynomial and spline candidates read a *variable matrix*: an array of shape
``(n, len(variables))``, columns in the order of ``variables``, or a DataFrame or mapping
holding each variable name as a column. A candidate is in the units of its expression
(``alpha^2*elevator`` in rad^2*deg; a spline term in the unit of its variable to the
power ``s``, times the multiplier's unit). Non-finite inputs propagate (NumPy's rules);
checking the data is the model's job.

:data:`CANDIDATES` holds the F-16 expression libraries of
:func:`~sysid.identification.selection.stepwise_select`, physically motivated terms of
the build-up of NASA TP-1538 (the hi-fi tables are functions of alpha, beta and
elevator, with leading-edge-flap increments, control derivatives varying with alpha and
rate damping in the **dimensionless** rates ``phat = p*b/(2V)``, ``qhat = q*cbar/(2V)``,
``rhat = r*b/(2V)``). They deliberately also hold inputs the model does **not** depend
on, so a selection can show that it does not need them: Mach number and altitude (the
tables have no Mach or altitude dependence) and their products, and the *dimensional*
rates ``p, q, r``.

* ``"longitudinal"`` (CD, CL, Cm; short-period manoeuvres, 20 terms): a quartic in
  alpha, ``beta`` and ``beta**2`` (the tables are nearly symmetric in beta, so ``beta``
  itself should be weak), elevator with its square and its alpha interactions, the flap
  and its alpha interaction, pitch damping ``qhat``, ``qhat*alpha``, ``qhat*alpha**2``;
  decoys ``mach, mach*alpha, alt, elevator*mach, q``.
* ``"lateral"`` (CY, Cl, Cn; bank-to-bank and Dutch-roll manoeuvres, 24 terms):
  ``beta`` with its alpha interactions and cube, aileron and rudder with their alpha
  interactions, roll and yaw damping ``phat``, ``phat*alpha``, ``rhat``, ``rhat*alpha``,
  the flap and elevator effects on the beta derivatives (``lef*beta``,
  ``elevator*beta``; the hi-fi Cl and Cn tables depend on elevator), the symmetric terms
  ``alpha``, ``alpha**2`` (near zero for a symmetric aircraft); decoys ``mach,
  mach*beta, aileron*mach, alt, p, r``.

Errors: :class:`CandidateError` for a bad library or bad data; expression libraries
raise :class:`~sysid.identification.features.FeatureError` as their feature sets do.
No I/O. scikit-learn (the ``ml`` extra) is imported only to build polynomial exponents.

References
----------
Morelli, E. A., "Global Nonlinear Parametric Modeling with Application to F-16
Aerodynamics", Proc. American Control Conference, Philadelphia, 1998.
"""

import operator
from bisect import bisect_right
from collections.abc import Mapping
from functools import cached_property
from types import MappingProxyType

import numpy as np
import pandas as pd

from ..errors import SysidError, plain
from .features import FeatureSet

__all__ = ["CANDIDATES", "CallableCandidates", "CandidateError", "CandidateLibrary",
           "Candidates", "ExpressionCandidates", "PolynomialCandidates",
           "SplineCandidates", "check_degree", "check_knots"]

#: Group -> candidate expressions (read-only mapping of tuples); see the module docstring.
CANDIDATES = MappingProxyType({
    "longitudinal": (
        "alpha", "alpha**2", "alpha**3", "alpha**4", "beta", "beta**2",
        "elevator", "elevator**2", "elevator*alpha", "elevator*alpha**2",
        "lef", "lef*alpha", "qhat", "qhat*alpha", "qhat*alpha**2",
        "mach", "mach*alpha", "alt", "elevator*mach", "q",
    ),
    "lateral": (
        "beta", "beta*alpha", "beta*alpha**2", "beta**3",
        "aileron", "aileron*alpha", "aileron*alpha**2",
        "rudder", "rudder*alpha", "rudder*alpha**2",
        "phat", "phat*alpha", "rhat", "rhat*alpha", "lef*beta", "elevator*beta",
        "alpha", "alpha**2", "mach", "mach*beta", "aileron*mach", "alt", "p", "r",
    ),
})


class CandidateError(SysidError, ValueError):
    """A candidate library is invalid, or cannot be evaluated on the data given."""


# ---------------------------------------------------------------------------------------
# checks shared with the models (MOFRegressor words its errors with its own argument names)


def check_degree(degree, name="degree"):
    """A positive integer power, as ``int``.

    Parameters
    ----------
    degree : int
        The value to check (``bool`` is refused).
    name : str
        The argument's name, for the message.

    Returns
    -------
    int

    Raises
    ------
    CandidateError
        Not an integer, a bool, or below 1.
    """
    if (isinstance(degree, bool) or not isinstance(degree, (int, np.integer))
            or degree < 1):
        raise CandidateError(f"{name} must be a positive integer, got {degree!r}.")
    return int(degree)


def check_knots(knots, name="knots"):
    """Knots as a float array, checked finite and strictly increasing.

    Parameters
    ----------
    knots : sequence of float
        Knot positions, in the units of the spline variable (rad for alpha). May be
        empty.
    name : str
        The argument's name, for the message.

    Returns
    -------
    numpy.ndarray, shape (K,)
        float64, a new array.

    Raises
    ------
    CandidateError
        Not a 1-D sequence of numbers, not finite, or not strictly increasing.
    """
    try:
        k = np.array(knots, dtype=float)
    except (TypeError, ValueError):
        k = None
    if k is None or k.ndim != 1:
        raise CandidateError(f"{name} must be a sequence of numbers, got {knots!r}.")
    if not np.all(np.isfinite(k)):
        raise CandidateError(f"{name} must be finite, got {k.tolist()}.")
    if np.any(np.diff(k) <= 0):
        raise CandidateError(f"{name} must be strictly increasing, got {k.tolist()}.")
    return k


def _check_variables(variables):
    if isinstance(variables, str):
        raise CandidateError(f"variables must be a sequence of names, not the single "
                             f"string {variables!r}.")
    try:
        out = tuple(variables)
    except TypeError:
        raise CandidateError(f"variables must be a sequence of names, got "
                             f"{variables!r}.") from None
    if not out or not all(isinstance(v, str) and v for v in out):
        raise CandidateError(f"variables must be non-empty strings, at least one, got "
                             f"{list(out)}.")
    if len(set(out)) != len(out):
        raise CandidateError(f"variables must be distinct, got {list(out)}.")
    return out


def _check_names(names):
    out = tuple(names)
    bad = [n for n in out if not isinstance(n, str) or not n]
    if bad:
        raise CandidateError(f"candidate names must be non-empty strings, got {bad}.")
    dup = sorted({n for n in out if out.count(n) > 1})
    if dup:
        raise CandidateError(f"duplicate candidate names {dup}.")
    return out


def _n_rows(data):
    """Number of samples of an array, DataFrame or mapping of column arrays."""
    if isinstance(data, pd.DataFrame):
        return len(data)
    if isinstance(data, Mapping):
        for v in data.values():
            return int(np.shape(v)[0]) if np.ndim(v) else 1
        return 0
    return int(np.shape(data)[0])


# ---------------------------------------------------------------------------------------
# naming (names identify a term exactly: the models' terms_ and the docs rely on them)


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


# ---------------------------------------------------------------------------------------
# the libraries


class Candidates:
    """Interface of a candidate library: :attr:`names` and :meth:`evaluate`.

    Subclasses set ``names`` (tuple of str) and implement ``_evaluate(data, columns)``
    for a checked list of column indices.
    """

    names = ()

    def __len__(self):
        return len(self.names)

    def _columns(self, columns):
        m = len(self)                           # not len(names): no names built here
        if columns is None:
            return list(range(m))
        if isinstance(columns, np.ndarray) and columns.dtype.kind in "iu":
            columns = cols = columns.ravel().tolist()     # fast: e.g. np.flatnonzero(coef)
        else:
            columns = list(columns)
            try:
                cols = [operator.index(c) for c in columns]    # ints, NumPy integers
            except TypeError:
                cols = None
        if cols is None or (cols and not 0 <= min(cols) <= max(cols) < m):
            raise CandidateError(f"columns must be indices in [0, {m}), got "
                                 f"{plain(columns)}.")
        return cols

    def evaluate(self, data, columns=None):
        """Candidate columns of ``data``.

        Parameters
        ----------
        data : numpy.ndarray, pandas.DataFrame or mapping
            The samples (what each library reads: see its class).
        columns : sequence of int, optional
            Indices into :attr:`names`: only those candidates, in that order (e.g. the
            terms a fitted model kept). Default: all.

        Returns
        -------
        numpy.ndarray
            float64, shape ``(n, len(columns))``, in the units of each candidate.

        Raises
        ------
        CandidateError
            A bad ``columns`` entry, or data the library cannot read.
        """
        return self._evaluate(data, self._columns(columns))

    def _evaluate(self, data, columns):  # pragma: no cover - abstract
        raise NotImplementedError

    def __repr__(self):
        return f"{type(self).__name__}({len(self)} candidates)"


class _VariableCandidates(Candidates):
    """Candidates in a fixed list of variables, read as a variable matrix."""

    variables = ()

    def _matrix(self, data):
        """The variable matrix of ``data``, (n, len(variables)) float64 (no copy when
        ``data`` already is one)."""
        if isinstance(data, np.ndarray):        # first: the ABC check below is slow
            cols = None
        elif isinstance(data, (pd.DataFrame, Mapping)):
            missing = [v for v in self.variables if v not in data]
            if missing:
                raise CandidateError(f"the data lack the variables {missing} (needed: "
                                     f"{list(self.variables)}).")
            cols = [data[v] for v in self.variables]
        else:
            cols = None
        try:
            v = (np.asarray(data, dtype=float) if cols is None
                 else np.column_stack([np.asarray(c, dtype=float) for c in cols]))
        except (TypeError, ValueError) as exc:
            raise CandidateError(f"the variables {list(self.variables)} are not "
                                 f"numeric: {exc}") from None
        if v.ndim != 2 or v.shape[1] != len(self.variables):
            raise CandidateError(f"a variable matrix needs shape (n, "
                                 f"{len(self.variables)}) (columns "
                                 f"{list(self.variables)}), got {v.shape}.")
        return v


class PolynomialCandidates(_VariableCandidates):
    """Every product of powers of ``variables`` with total degree 1 to ``max_degree``.

    The order is scikit-learn's ``PolynomialFeatures`` (``include_bias=False``): by
    degree, then lexicographically in the variables, e.g. ``x, z, x^2, x*z, z^2`` for
    ``("x", "z")`` and degree 2. The constant is not a candidate (the models hold it).

    Parameters
    ----------
    variables : sequence of str
        Distinct variable names (e.g. feature names ``"alpha"``, ``"x*w"``).
    max_degree : int
        Highest total degree, at least 1.

    Attributes
    ----------
    variables : tuple of str
    powers : numpy.ndarray of int, shape (m, len(variables))
        The exponent of each variable in each candidate.
    names : tuple of str
        ``"x^2*z"``; a name that is not an identifier is parenthesised, ``"(x*w)^2"``.

    Raises
    ------
    CandidateError
        Bad ``variables`` (not distinct non-empty strings) or ``max_degree``.

    Examples
    --------
    >>> lib = PolynomialCandidates(["x", "z"], 2)
    >>> lib.names
    ('x', 'z', 'x^2', 'x*z', 'z^2')
    >>> lib.evaluate(np.array([[2.0, 3.0]])).tolist()
    [[2.0, 3.0, 4.0, 6.0, 9.0]]
    """

    def __init__(self, variables, max_degree):
        from sklearn.preprocessing import PolynomialFeatures

        self.variables = _check_variables(variables)
        self.max_degree = check_degree(max_degree, "max_degree")
        poly = PolynomialFeatures(self.max_degree, include_bias=False).fit(
            np.zeros((1, len(self.variables))))      # the exponents need no data
        self.powers = np.asarray(poly.powers_, int)

    @classmethod
    def from_powers(cls, variables, powers):
        """The library of given exponents (e.g. a fitted model's ``powers_``).

        Parameters
        ----------
        variables : sequence of str
        powers : array_like of int, shape (m, len(variables))
            Non-negative exponents, one row per candidate.

        Returns
        -------
        PolynomialCandidates
            ``max_degree`` the largest total degree of a row (0 without rows).

        Raises
        ------
        CandidateError
            Bad ``variables``, or ``powers`` not non-negative integers of that shape.
        """
        self = cls.__new__(cls)
        self.variables = _check_variables(variables)
        pw = np.asarray(powers)
        if (pw.ndim != 2 or pw.shape[1] != len(self.variables)
                or not np.issubdtype(pw.dtype, np.integer) or np.any(pw < 0)):
            raise CandidateError(f"powers must be non-negative integers of shape (m, "
                                 f"{len(self.variables)}), got {pw.dtype} {pw.shape}.")
        self.powers = np.asarray(pw, int)
        self.max_degree = int(self.powers.sum(axis=1).max()) if len(pw) else 0
        return self

    @cached_property
    def names(self):
        return tuple(_term_name(self.variables, pw) for pw in self.powers)

    def __len__(self):
        return self.powers.shape[0]

    def _evaluate(self, data, columns):
        """``data``: variable matrix (n, len(variables)), or a DataFrame/mapping of the
        variables. Column ``j``: ``prod_i v_i ** powers[columns[j], i]``."""
        v = self._matrix(data)
        out = np.ones((v.shape[0], len(columns)))
        for j, t in enumerate(columns):                 # loop over terms, not samples
            pw = self.powers[t]
            for i in np.flatnonzero(pw):
                out[:, j] *= v[:, i] ** pw[i]
        return out


class SplineCandidates(_VariableCandidates):
    """Truncated power splines in one variable and their products with the others.

    For each knot ``k`` (in the order given): ``(v - k)+^s = max(v - k, 0)**s`` of the
    spline variable ``v``, then its product with each other variable of ``variables``
    to the first power, in their order (Morelli 1998). With ``s = 1`` a term is a change
    of slope at ``k``, with ``s = 2`` a change of curvature.

    Parameters
    ----------
    variables : sequence of str
        Distinct variable names; the multipliers are all but ``variable``.
    variable : str
        The spline variable, one of ``variables`` (e.g. ``"alpha"``).
    knots : sequence of float
        At least one knot, finite and strictly increasing, in the variable's units
        (rad for alpha).
    degree : int
        The power ``s >= 1``.

    Attributes
    ----------
    variables : tuple of str
    variable : str
    terms : tuple of (float, int, str or None)
        ``(knot, power, multiplier)`` of each candidate, ``multiplier`` None for the
        pure truncated power.
    names : tuple of str
        ``"(alpha-0.2618)+^1"``, ``"(alpha-0.2618)+^1*elevator"``: the knot as
        :func:`repr` of the float (reads back exactly); ``"(alpha+0.1)+^1"`` for
        ``k = -0.1``.

    Raises
    ------
    CandidateError
        Bad ``variables``, ``variable`` not among them, bad or no knots, bad degree.

    Examples
    --------
    >>> lib = SplineCandidates(["alpha", "q"], "alpha", [0.1])
    >>> lib.names
    ('(alpha-0.1)+^1', '(alpha-0.1)+^1*q')
    >>> lib.evaluate(np.array([[0.0, 2.0], [0.3, 2.0]])).round(12).tolist()
    [[0.0, 0.0], [0.2, 0.4]]
    """

    def __init__(self, variables, variable, knots, degree=1):
        variables = _check_variables(variables)
        degree = check_degree(degree, "degree")
        k = check_knots(knots, "knots")
        if not isinstance(variable, str) or variable not in variables:
            raise CandidateError(f"spline variable {variable!r} is not one of the "
                                 f"variables {list(variables)}.")
        if not k.size:
            raise CandidateError("a spline library needs at least one knot.")
        k = k + 0.0                                   # -0.0 -> 0.0 in the names
        others = tuple(u for u in variables if u != variable)
        self._init(variables, variable,
                   tuple((float(kn), degree, mult) for kn in k for mult in (None, *others)))

    def _init(self, variables, variable, terms):
        self.variables = variables
        self.variable = variable
        self.terms = terms
        self._index = variables.index(variable)
        self._mult = tuple(None if m is None else variables.index(m) for _, _, m in terms)

    @classmethod
    def from_terms(cls, variables, variable, terms):
        """The library of given terms (e.g. a fitted model's ``spline_terms_``).

        Parameters
        ----------
        variables : sequence of str
        variable : str
            One of ``variables``.
        terms : sequence of (float, int, str or None)
            ``(knot, power, multiplier)``, ``multiplier`` one of ``variables`` or None.

        Returns
        -------
        SplineCandidates

        Raises
        ------
        CandidateError
            ``variable`` or a multiplier not among ``variables``, or a malformed term.
        """
        self = cls.__new__(cls)
        variables = _check_variables(variables)
        if not isinstance(variable, str) or variable not in variables:
            raise CandidateError(f"spline variable {variable!r} is not one of the "
                                 f"variables {list(variables)}.")
        out = []
        for t in terms:
            try:
                knot, power, mult = t
            except (TypeError, ValueError):
                raise CandidateError(f"a spline term is (knot, power, multiplier), got "
                                     f"{t!r}.") from None
            if mult is not None and mult not in variables:
                raise CandidateError(f"spline multiplier {mult!r} is not one of the "
                                     f"variables {list(variables)}.")
            out.append((knot, power, mult))
        self._init(variables, variable, tuple(out))
        return self

    @cached_property
    def names(self):
        return tuple(_spline_name(self.variable, *t) for t in self.terms)

    def __len__(self):
        return len(self.terms)

    def _evaluate(self, data, columns):
        """``data``: variable matrix (n, len(variables)), or a DataFrame/mapping of the
        variables. Column ``j``: ``max(v - knot, 0)**power [* multiplier]``."""
        v = self._matrix(data)
        out = np.empty((v.shape[0], len(columns)))
        vs = v[:, self._index]
        for j, t in enumerate(columns):
            knot, power, _ = self.terms[t]
            out[:, j] = np.maximum(vs - knot, 0.0) ** power
            if self._mult[t] is not None:
                out[:, j] *= v[:, self._mult[t]]
        return out


class ExpressionCandidates(Candidates):
    """User expressions over the columns of a data set, one candidate each.

    Parameters
    ----------
    expressions : sequence of str or FeatureSet
        Expressions in the grammar of :mod:`~sysid.identification.features`
        (``"alpha**2"``, ``"elevator*mach"``), in the units of their columns.
    name : str
        Name of the underlying feature set.

    Attributes
    ----------
    feature_set : FeatureSet
    expressions, names : tuple of str
        The expressions, in order.

    Raises
    ------
    FeatureError
        An empty list, a single string, bad syntax or duplicate expressions.
    """

    def __init__(self, expressions, name="candidates"):
        if isinstance(expressions, FeatureSet):
            expressions = expressions.expressions
        self.feature_set = FeatureSet(name, expressions)

    @property
    def expressions(self):
        return self.feature_set.expressions

    @property
    def names(self):
        return self.feature_set.expressions

    def required_columns(self):
        """set of str: the data columns the expressions read (aliases resolved)."""
        return self.feature_set.required_columns()

    def validate(self, columns):
        """Check that every name used is one of ``columns`` (raises FeatureError)."""
        self.feature_set.validate(columns)

    def _evaluate(self, data, columns):
        """``data``: DataFrame or mapping of column arrays (FeatureError for a missing or
        non-numeric column)."""
        x = self.feature_set.evaluate(data)
        return x if columns == list(range(len(self))) else x[:, columns]


class CallableCandidates(Candidates):
    """User functions of the data, one candidate each.

    Parameters
    ----------
    functions : mapping of str to callable, or sequence of (str, callable)
        ``name -> f``; ``f(data)`` returns the candidate's samples, array_like of shape
        ``(n,)`` in whatever units the function gives.

    Attributes
    ----------
    names : tuple of str
    functions : tuple of callable

    Raises
    ------
    CandidateError
        No functions, a name that is not a non-empty string or is repeated, or a value
        that is not callable; at evaluation, a result that is not numeric of shape (n,).

    Examples
    --------
    >>> lib = CallableCandidates({"sin(a)": lambda d: np.sin(d["a"])})
    >>> lib.evaluate({"a": np.array([0.0])}).tolist()
    [[0.0]]
    """

    def __init__(self, functions):
        items = list(functions.items() if isinstance(functions, Mapping) else functions)
        if not items:
            raise CandidateError("a callable library needs at least one function.")
        try:
            names, funcs = zip(*items)
        except (TypeError, ValueError):
            raise CandidateError("functions must be a mapping or (name, callable) "
                                 "pairs.") from None
        self.names = _check_names(names)
        bad = [n for n, f in items if not callable(f)]
        if bad:
            raise CandidateError(f"candidates {bad} are not callable.")
        self.functions = tuple(funcs)

    def _evaluate(self, data, columns):
        """``data``: anything the functions read (passed through as is)."""
        if not columns:
            return np.empty((_n_rows(data), 0))
        cols = []
        for t in columns:
            try:
                c = np.asarray(self.functions[t](data), dtype=float)
            except (TypeError, ValueError) as exc:
                raise CandidateError(f"candidate {self.names[t]!r} is not numeric: "
                                     f"{exc}") from None
            if c.ndim != 1 or (cols and c.shape != cols[0].shape):
                raise CandidateError(f"candidate {self.names[t]!r} gave shape {c.shape}; "
                                     "every candidate must give one value per sample, "
                                     f"shape ({cols[0].shape[0] if cols else 'n'},).")
            cols.append(c)
        return np.column_stack(cols)


class CandidateLibrary(Candidates):
    """Several libraries side by side: their names and columns concatenated in order.

    Parameters
    ----------
    parts : sequence of Candidates
        Each reads the same ``data`` (so variable libraries take the same variables).

    Attributes
    ----------
    parts : tuple of Candidates
    names : tuple of str

    Raises
    ------
    CandidateError
        No parts, a part that is not a library, or a name in two parts.
    """

    def __init__(self, parts):
        self.parts = tuple(parts)
        if not self.parts:
            raise CandidateError("a candidate library needs at least one part.")
        bad = [type(p).__name__ for p in self.parts if not isinstance(p, Candidates)]
        if bad:
            raise CandidateError(f"parts must be candidate libraries, got {bad}.")
        self.names = _check_names(n for p in self.parts for n in p.names)
        self._offsets = [0]                    # first column of each part
        for p in self.parts:
            self._offsets.append(self._offsets[-1] + len(p))

    def __len__(self):
        return self._offsets[-1]

    def _evaluate(self, data, columns):
        local = [[] for _ in self.parts]         # each part's own column indices
        where = [[] for _ in self.parts]         # and their places in the output
        for j, c in enumerate(columns):
            k = bisect_right(self._offsets, c) - 1
            local[k].append(c - self._offsets[k])
            where[k].append(j)
        # part 0 is evaluated even with no columns: it gives n for an empty request
        blocks = [(where[k], part._evaluate(data, local[k]))     # local[k]: in range
                  for k, part in enumerate(self.parts) if k == 0 or local[k]]
        n = blocks[0][1].shape[0]
        out = np.empty((n, len(columns)))
        for cols, x in blocks:
            if x.shape[0] != n:
                raise CandidateError(f"the parts of a library gave {n} and {x.shape[0]} "
                                     "samples for the same data.")
            out[:, cols] = x
        return out
