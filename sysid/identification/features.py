"""Regressor (feature) sets for the aerodynamic models, built from modelling columns.

A feature is a short arithmetic *expression* over columns of the modelling data set
(:func:`sysid.coefficients.preprocess.preprocess_logs`), e.g. ``"alpha"``, ``"alpha**2"``,
``"elevator*mach"`` or ``"elevator_deg*alpha_rad"``.  Each feature keeps the units of
its expression: ``alpha`` is in rad, ``elevator`` in deg, so ``elevator*alpha`` is in
deg*rad, ``alpha*mach`` in rad (Mach is dimensionless), ``q`` in rad/s, and so on.

Expressions are parsed with :mod:`ast` and interpreted by this module -- nothing is
passed to :func:`eval` or :func:`exec`.  Allowed are:

* names: the aliases of :data:`ALIASES` and full column names;
* numeric constants (int or float; evaluated in float64);
* binary ``+ - * / **``, unary ``+ -`` and parentheses;
* calls, with one positional argument, of the whitelisted NumPy functions of
  :data:`FUNCTIONS`: ``abs, sqrt, sin, cos, tan, exp, log, sign`` (trigonometric
  functions take rad, ``log`` is the natural logarithm).

Anything else (attribute access, subscripts, comparisons, lambdas, keywords, other
functions...) raises :class:`FeatureError` naming the offending construct.

Short aliases (:data:`ALIASES`; an alias always wins over a column of the same name):

============  ================  =====
alias         column            unit
============  ================  =====
``alpha``     ``alpha_rad``     rad
``beta``      ``beta_rad``      rad
``elevator``  ``elevator_deg``  deg
``aileron``   ``aileron_deg``   deg
``rudder``    ``rudder_deg``    deg
``lef``       ``lef_deg``       deg
``p``         ``p_rps``         rad/s
``q``         ``q_rps``         rad/s
``r``         ``r_rps``         rad/s
``vt``        ``vt_fps``        ft/s
``qbar``      ``qbar_psf``      lbf/ft^2
``alt``       ``alt_ft``        ft
``phi``       ``phi_rad``       rad
``theta``     ``theta_rad``     rad
``psi``       ``psi_rad``       rad
``thrust``    ``thrust_lbf``    lbf
``mach``      ``mach``          --
``phat``      ``phat``          --  (p*b/2V)
``qhat``      ``qhat``          --  (q*cbar/2V)
``rhat``      ``rhat``          --  (r*b/2V)
``adothat``   ``alphadot_hat``  --  (alpha_dot*cbar/2V)
============  ================  =====

The feature sets of the MSc thesis (Tables 5.1 and 5.2) are module constants and are
registered in :data:`FEATURE_SETS`. On an aircraft without one of the surfaces
(:func:`absent_surfaces`, e.g. no leading-edge flap on a Cessna) a set drops the
features that read it (:meth:`FeatureSet.without`); an aircraft whose data declare an
aerodynamic effect (:data:`EFFECT_TERMS`, e.g. a propeller's slipstream over the tail)
gains its terms (:meth:`FeatureSet.with_effects`).

The thesis' sets:

* :data:`LONGITUDINAL_FS1` (``"long_fs1"``, 8 features) and :data:`LONGITUDINAL_FS2`
  (``"long_fs2"``, 15 features) for ``CX, CZ, Cm``;
* :data:`LATERAL_FS1` (``"lat_fs1"``, 5 features) and :data:`LATERAL_FS2`
  (``"lat_fs2"``, 15 features) for ``CY, Cl, Cn``.

Beyond the thesis, physics-informed sets built from the variables the aircraft's
aerodynamics depend on, with nondimensional rates and no Mach:
:data:`LONGITUDINAL_PHYS` (``"long_phys"``) and :data:`LATERAL_PHYS` (``"lat_phys"``).

No I/O; every error is a :class:`FeatureError` naming the problem.
"""

import ast
import operator
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
import pandas as pd

from ..errors import SysidError

__all__ = [
    "FeatureError", "FeatureSet", "ALIASES", "FUNCTIONS", "FEATURE_SETS",
    "LONGITUDINAL_FS1", "LONGITUDINAL_FS2", "LATERAL_FS1", "LATERAL_FS2",
    "LONGITUDINAL_PHYS", "LATERAL_PHYS", "LONGITUDINAL_TERMS", "LATERAL_TERMS",
    "feature_set", "custom", "resolve_name", "SURFACES", "absent_surfaces", "EFFECT_TERMS",
]


class FeatureError(SysidError, ValueError):
    """A feature expression or feature set is invalid, or cannot be evaluated."""


#: Short name -> column of the modelling data set (read-only mapping).
ALIASES = MappingProxyType({
    "alpha": "alpha_rad", "beta": "beta_rad",
    "elevator": "elevator_deg", "aileron": "aileron_deg", "rudder": "rudder_deg",
    "lef": "lef_deg",
    "p": "p_rps", "q": "q_rps", "r": "r_rps",
    "vt": "vt_fps", "qbar": "qbar_psf", "alt": "alt_ft",
    "phi": "phi_rad", "theta": "theta_rad", "psi": "psi_rad",
    "thrust": "thrust_lbf", "mach": "mach",
    "phat": "phat", "qhat": "qhat", "rhat": "rhat", "adothat": "alphadot_hat",
})

#: Whitelisted functions callable in an expression (NumPy ufuncs, one argument).
FUNCTIONS = MappingProxyType({
    "abs": np.abs, "sqrt": np.sqrt, "sin": np.sin, "cos": np.cos, "tan": np.tan,
    "exp": np.exp, "log": np.log, "sign": np.sign,
})

_BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}
_UNARYOPS = {ast.UAdd: operator.pos, ast.USub: operator.neg}
_OP_SYMBOLS = {ast.FloorDiv: "//", ast.Mod: "%", ast.MatMult: "@", ast.LShift: "<<",
               ast.RShift: ">>", ast.BitOr: "|", ast.BitXor: "^", ast.BitAnd: "&",
               ast.Not: "not", ast.Invert: "~"}
_CONSTRUCTS = {ast.Attribute: "attribute access", ast.Subscript: "subscript",
               ast.Lambda: "lambda", ast.Compare: "comparison",
               ast.BoolOp: "boolean operator", ast.IfExp: "conditional expression",
               ast.Starred: "starred expression", ast.NamedExpr: "assignment expression",
               ast.JoinedStr: "f-string", ast.Tuple: "tuple", ast.List: "list",
               ast.Dict: "dict", ast.Set: "set", ast.ListComp: "comprehension",
               ast.SetComp: "comprehension", ast.DictComp: "comprehension",
               ast.GeneratorExp: "generator expression", ast.Await: "await",
               ast.Yield: "yield", ast.YieldFrom: "yield", ast.Slice: "slice"}
_MAX_LENGTH = 1000   # characters per expression
_MAX_DEPTH = 64      # levels of the syntax tree


def resolve_name(name):
    """Column a name of an expression refers to.

    Parameters
    ----------
    name : str
        An alias of :data:`ALIASES` or a full column name.

    Returns
    -------
    str
        ``ALIASES[name]`` for an alias, else ``name`` itself.
    """
    return ALIASES.get(name, name)


def _bad(expr, node, what):
    seg = ast.get_source_segment(expr.strip(), node) if hasattr(node, "lineno") else None
    where = f" ({seg!r})" if seg else ""
    return FeatureError(f"Expression {expr!r}: {what}{where} is not allowed; allowed are "
                        "names, numeric constants, + - * / **, unary + -, parentheses and "
                        f"calls of {', '.join(FUNCTIONS)}.")


def _check(expr, node, names, depth=0):
    """Walk the tree, reject anything outside the grammar, collect the names used.

    Returns a canonical text of the node with aliases resolved (for duplicates).
    """
    if depth > _MAX_DEPTH:
        raise FeatureError(f"Expression {expr!r} is nested more than {_MAX_DEPTH} deep.")
    sub = depth + 1
    if isinstance(node, ast.Expression):
        return _check(expr, node.body, names, sub)
    if isinstance(node, ast.Name):
        names.append(node.id)
        return f"Name({resolve_name(node.id)!r})"
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            raise _bad(expr, node, f"constant {node.value!r} (only int and float)")
        try:
            value = float(node.value)
        except OverflowError:
            raise FeatureError(f"Expression {expr!r}: constant too large for "
                               "float64.") from None
        return f"Constant({value!r})"
    if isinstance(node, ast.BinOp):
        if type(node.op) not in _BINOPS:
            raise _bad(expr, node, f"operator {_OP_SYMBOLS.get(type(node.op), '?')!r}")
        left = _check(expr, node.left, names, sub)
        right = _check(expr, node.right, names, sub)
        return f"{type(node.op).__name__}({left}, {right})"
    if isinstance(node, ast.UnaryOp):
        if type(node.op) not in _UNARYOPS:
            raise _bad(expr, node, f"operator {_OP_SYMBOLS.get(type(node.op), '?')!r}")
        return f"{type(node.op).__name__}({_check(expr, node.operand, names, sub)})"
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name):
            raise _bad(expr, node, "call of something other than a plain function name")
        if node.func.id not in FUNCTIONS:
            raise _bad(expr, node, f"function {node.func.id!r}")
        if node.keywords or len(node.args) != 1 or isinstance(node.args[0], ast.Starred):
            raise _bad(expr, node, f"call of {node.func.id!r} with other than exactly "
                       "one positional argument")
        return f"{node.func.id}({_check(expr, node.args[0], names, sub)})"
    what = _CONSTRUCTS.get(type(node), type(node).__name__)
    raise _bad(expr, node, what)


def _parse(expr):
    """Parse and check one expression.

    Returns ``(tree, names in order of first appearance, canonical text)``.
    """
    if not isinstance(expr, str):
        raise FeatureError(f"Feature expressions must be strings, got {expr!r} "
                           f"({type(expr).__name__}).")
    if len(expr) > _MAX_LENGTH:
        raise FeatureError(f"Expression {expr[:40]!r}... is longer than {_MAX_LENGTH} "
                           "characters.")
    try:
        tree = ast.parse(expr.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError) as exc:
        msg = getattr(exc, "msg", None) or str(exc) or type(exc).__name__
        raise FeatureError(f"Expression {expr!r} is not valid syntax: {msg}.") from None
    names = []
    try:
        canon = _check(expr, tree, names)
    except RecursionError:  # pragma: no cover - _MAX_DEPTH comes first
        raise FeatureError(f"Expression {expr!r} is nested too deeply.") from None
    return tree, tuple(dict.fromkeys(names)), canon


def _interpret(node, env):
    """Vectorised value of a checked tree; ``env`` maps column names to float64 arrays."""
    if isinstance(node, ast.Expression):
        return _interpret(node.body, env)
    if isinstance(node, ast.Name):
        return env[resolve_name(node.id)]
    if isinstance(node, ast.Constant):
        return np.float64(node.value)   # float64, never Python ints (no 9**9**9 bignums)
    if isinstance(node, ast.BinOp):
        return _BINOPS[type(node.op)](_interpret(node.left, env),
                                      _interpret(node.right, env))
    if isinstance(node, ast.UnaryOp):
        return _UNARYOPS[type(node.op)](_interpret(node.operand, env))
    if isinstance(node, ast.Call):
        return FUNCTIONS[node.func.id](_interpret(node.args[0], env))
    raise FeatureError(f"Unexpected node {type(node).__name__}.")  # pragma: no cover


@dataclass(frozen=True)
class FeatureSet:
    """A named, ordered set of feature expressions.

    Parameters
    ----------
    name : str
        Name of the set, e.g. ``"long_fs2"``.
    expressions : tuple of str
        Feature expressions (see the module docstring for the grammar); a list is
        converted to a tuple.  Each is parsed once here.

    Raises
    ------
    FeatureError
        Empty name or set, an expression that is not valid syntax or uses a disallowed
        construct, or duplicate expressions (also when they differ only in aliases or
        spacing, e.g. ``"alpha*mach"`` and ``"alpha_rad * mach"``).
    """

    name: str
    expressions: tuple[str, ...]
    _parsed: tuple = field(init=False, repr=False, compare=False, hash=False)

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise FeatureError(f"A feature set needs a non-empty string name, got "
                               f"{self.name!r}.")
        exprs = self.expressions
        if isinstance(exprs, str):
            raise FeatureError(f"Feature set {self.name!r}: expressions must be a "
                               f"sequence of strings, not the single string {exprs!r}.")
        try:
            exprs = tuple(exprs)
        except TypeError:
            raise FeatureError(f"Feature set {self.name!r}: expressions must be a "
                               f"sequence of strings, got {exprs!r}.") from None
        if not exprs:
            raise FeatureError(f"Feature set {self.name!r} is empty.")
        parsed, seen = [], {}
        for expr in exprs:
            tree, names, key = _parse(expr)
            if key in seen:
                same = "" if seen[key] == expr else f" (same as {seen[key]!r})"
                raise FeatureError(f"Feature set {self.name!r}: duplicate expression "
                                   f"{expr!r}{same}.")
            seen[key] = expr
            parsed.append((tree, names))
        object.__setattr__(self, "expressions", exprs)
        object.__setattr__(self, "_parsed", tuple(parsed))

    def __len__(self):
        return len(self.expressions)

    @property
    def names(self):
        """tuple of str: the feature names (the expressions, in order)."""
        return self.expressions

    def required_columns(self):
        """Columns the features read.

        Returns
        -------
        set of str
            Column names (aliases resolved), e.g. ``{"alpha_rad", "mach"}``.
        """
        return {resolve_name(n) for _, names in self._parsed for n in names}

    def validate(self, columns):
        """Check that every name used resolves to one of ``columns``.

        Parameters
        ----------
        columns : iterable of str
            Available column names (e.g. ``df.columns``).

        Raises
        ------
        FeatureError
            Naming each unknown name with the expression it occurs in, and listing the
            valid names (aliases whose column is present, and ``columns``).
        """
        cols = [c for c in columns]
        present = set(cols)
        problems = []
        for expr, (_, names) in zip(self.expressions, self._parsed):
            for n in names:
                col = resolve_name(n)
                if col in present:
                    continue
                if n in ALIASES and col != n:
                    problems.append(f"{n!r} (alias of column {col!r}, which is missing) "
                                    f"in expression {expr!r}")
                else:
                    problems.append(f"unknown name {n!r} in expression {expr!r}")
        if problems:
            aliases = sorted(a for a, c in ALIASES.items() if c in present)
            raise FeatureError(
                f"Feature set {self.name!r}: " + "; ".join(problems) + ". Valid names: "
                f"aliases [{', '.join(aliases)}] and columns "
                f"[{', '.join(str(c) for c in cols)}].")

    def evaluate(self, df):
        """Feature matrix of a data set.

        Parameters
        ----------
        df : pandas.DataFrame or mapping of str -> array_like (n,)
            Modelling data set with (at least) :meth:`required_columns`, numeric. A
            mapping of 1-D arrays of one length (e.g. built from a simulator's state
            inside an integration loop) skips the DataFrame's overhead.

        Returns
        -------
        numpy.ndarray
            float64, shape ``(len(df), len(self))``; column ``j`` is expression ``j`` in
            the units of its expression (e.g. rad for ``alpha``, deg*rad for
            ``elevator*alpha``).  Invalid arithmetic follows NumPy (``inf``/``nan``).

        Raises
        ------
        FeatureError
            ``df`` neither a DataFrame nor a mapping, a missing name (see
            :meth:`validate`), a column that cannot be converted to float, or mapping
            arrays that are not 1-D of one length.
        """
        is_frame = isinstance(df, pd.DataFrame)
        if not is_frame and not isinstance(df, Mapping):
            raise FeatureError(f"evaluate() needs a pandas DataFrame or a mapping of "
                               f"column arrays, got {type(df).__name__}.")
        self.validate(df.columns if is_frame else df.keys())
        env = {}
        for col in self.required_columns():
            try:
                env[col] = (df[col].to_numpy(dtype=np.float64) if is_frame
                            else np.asarray(df[col], dtype=np.float64))
            except (TypeError, ValueError) as exc:
                raise FeatureError(f"Column {col!r} is not numeric: {exc}") from None
            if env[col].ndim != 1:
                raise FeatureError(f"Column name {col!r} is not unique in the DataFrame."
                                   if is_frame else f"Column {col!r} is not a 1-D array.")
        if is_frame:
            n = len(df)
        else:
            lengths = {a.shape[0] for a in env.values()}
            if len(lengths) > 1:
                raise FeatureError(f"Columns of the mapping differ in length: "
                                   f"{sorted(lengths)}.")
            n = lengths.pop() if lengths else 0
        out = np.empty((n, len(self.expressions)), dtype=np.float64)
        for j, (tree, _) in enumerate(self._parsed):
            out[:, j] = _interpret(tree, env)       # a constant broadcasts on assignment
        return out

    def without(self, variables):
        """This set without the features that read any of ``variables``.

        Parameters
        ----------
        variables : iterable of str
            Aliases or column names (e.g. ``("lef",)``, an aircraft without the
            leading-edge flap).

        Returns
        -------
        FeatureSet
            ``self`` when no feature reads them; else a set named
            ``'<name>_no_<alias>[_<alias>...]'`` (the variables it dropped, sorted) with
            the other features, in order.

        Raises
        ------
        FeatureError
            Every feature reads one of them (nothing would be left).
        """
        cols = {resolve_name(v): v for v in variables}
        keep, dropped = [], set()
        for expr, (_, names) in zip(self.expressions, self._parsed):
            hit = {cols[c] for c in map(resolve_name, names) if c in cols}
            if hit:
                dropped |= hit
            else:
                keep.append(expr)
        if not dropped:
            return self
        if not keep:
            raise FeatureError(f"Feature set {self.name!r}: every feature reads one of "
                               f"{sorted(dropped)}; nothing is left without them.")
        return FeatureSet(f"{self.name}_no_{'_'.join(sorted(dropped))}", tuple(keep))

    def with_effects(self, effects, group):
        """This set with the terms of the aircraft's aerodynamic ``effects``.

        Parameters
        ----------
        effects : iterable of str
            Names of :data:`EFFECT_TERMS` (e.g. ``("propwash",)``).
        group : {'longitudinal', 'lateral'}
            The coefficient group the set models.

        Returns
        -------
        FeatureSet
            ``self`` when ``effects`` adds nothing; else a set named
            ``'<name>_<effect>[_<effect>...]'`` (sorted; the effects that add a term
            to the group) with the effects' terms after
            its own features (a term it has already is not repeated).

        Raises
        ------
        FeatureError
            An unknown effect or group.
        """
        effects = sorted(set(effects))
        unknown = [e for e in effects if e not in EFFECT_TERMS]
        if unknown:
            raise FeatureError(f"Unknown aerodynamic effect(s) {unknown}; valid: "
                               f"{sorted(EFFECT_TERMS)}.")
        if group not in ("longitudinal", "lateral"):
            raise FeatureError(f"group must be 'longitudinal' or 'lateral', got {group!r}.")
        terms, named = [], []
        for e in effects:
            new = [t for t in EFFECT_TERMS[e][group]
                   if t not in self.expressions and t not in terms]
            terms += new
            named += [e] if new else []
        if not terms:
            return self
        return FeatureSet(f"{self.name}_{'_'.join(named)}", self.expressions + tuple(terms))

    def for_aircraft(self, group, absent=(), effects=()):
        """:meth:`without` the ``absent`` surfaces, then :meth:`with_effects`: the set
        as it reads the data of an aircraft (``self`` for the built-in F-16)."""
        return self.without(absent).with_effects(effects, group)

    def to_dict(self):
        """JSON-ready description.

        Returns
        -------
        dict
            ``{"name": str, "expressions": list of str}``.
        """
        return {"name": self.name, "expressions": list(self.expressions)}

    @classmethod
    def from_dict(cls, d):
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        d : dict
            With keys ``"name"`` and ``"expressions"`` (no others).

        Returns
        -------
        FeatureSet
        """
        if not isinstance(d, dict):
            raise FeatureError(f"from_dict() needs a dict, got {type(d).__name__}.")
        keys = set(d)
        if keys != {"name", "expressions"}:
            missing = sorted({"name", "expressions"} - keys)
            extra = sorted(map(str, keys - {"name", "expressions"}))
            raise FeatureError(f"Feature set dict: missing keys {missing}, unexpected "
                               f"keys {extra}.")
        return cls(d["name"], d["expressions"])


_LONG_BASE = ("alpha", "beta", "elevator", "aileron", "rudder", "lef", "mach", "q")
_LAT_BASE = ("beta", "aileron", "rudder", "p", "r")

#: Thesis Table 5.1, longitudinal feature set 1 (8 features).
LONGITUDINAL_FS1 = FeatureSet("long_fs1", _LONG_BASE)
#: Thesis Table 5.1, longitudinal feature set 2 (15 features).
LONGITUDINAL_FS2 = FeatureSet("long_fs2", _LONG_BASE + (
    "alpha**2", "alpha**3", "elevator*alpha", "alpha*mach", "q*alpha", "elevator*mach",
    "lef*mach"))
#: Thesis Table 5.2, lateral-directional feature set 1 (5 features).
LATERAL_FS1 = FeatureSet("lat_fs1", _LAT_BASE)
#: Thesis Table 5.2, lateral-directional feature set 2 (15 features).
LATERAL_FS2 = FeatureSet("lat_fs2", _LAT_BASE
                         + tuple(f"{v}*alpha" for v in _LAT_BASE)
                         + tuple(f"{v}*mach" for v in _LAT_BASE))

#: Physics-informed longitudinal set (``"long_phys"``, 11 features): the variables the
#: F-16's longitudinal tables depend on (alpha, elevator, leading-edge flap, sideslip
#: through beta**2) with alpha-dependent terms, and the pitch rate in its
#: nondimensional form ``qhat = q*cbar/(2V)`` with its alpha-dependent derivative. No
#: Mach or altitude: this aircraft's aerodynamics do not depend on them, and a network
#: given them uses them as a proxy for the trim condition.
LONGITUDINAL_PHYS = FeatureSet("long_phys", (
    "alpha", "alpha**2", "alpha**3", "elevator", "elevator*alpha", "elevator**2", "lef",
    "lef*alpha", "qhat", "qhat*alpha", "beta**2"))
#: Physics-informed lateral-directional set (``"lat_phys"``, 13 features): sideslip,
#: aileron, rudder and the nondimensional rates ``phat = p*b/(2V)``, ``rhat = r*b/(2V)``,
#: each with its alpha-dependent term, and the flap and elevator through their sideslip
#: interactions. No Mach or altitude.
LATERAL_PHYS = FeatureSet("lat_phys", (
    "beta", "beta*alpha", "beta*alpha**2", "aileron", "aileron*alpha", "rudder",
    "rudder*alpha", "phat", "phat*alpha", "rhat", "rhat*alpha", "lef*beta",
    "elevator*beta"))

#: Excitation terms of the structured longitudinal models (``"long_struct"``, 4 terms;
#: :mod:`sysid.identification.structured`): elevator, with its square (the tables'
#: curvature in it), leading-edge flap and nondimensional pitch rate, each multiplied
#: by a function of the scheduling variables.
LONGITUDINAL_TERMS = FeatureSet("long_struct", ("elevator", "elevator**2", "lef", "qhat"))
#: Excitation terms of the structured lateral-directional models (``"lat_struct"``,
#: 5 terms): aileron, rudder, flap and the nondimensional roll and yaw rates.
LATERAL_TERMS = FeatureSet("lat_struct", ("aileron", "rudder", "lef", "phat", "rhat"))

#: Registered feature sets by name (read-only mapping).
FEATURE_SETS = MappingProxyType({fs.name: fs for fs in
                                 (LONGITUDINAL_FS1, LONGITUDINAL_FS2, LATERAL_FS1,
                                  LATERAL_FS2, LONGITUDINAL_PHYS, LATERAL_PHYS,
                                  LONGITUDINAL_TERMS, LATERAL_TERMS)})


#: Terms that an aerodynamic effect of an aircraft adds to the feature sets of each
#: group (``'longitudinal'``: CD, CL, Cm; ``'lateral'``: CY, Cl, Cn), when its data declare it
#: (:meth:`FeatureSet.with_effects`; a campaign's ``aero_effects``). ``propwash``: the
#: propeller's slipstream over the tail, which scales the elevator's and the rudder's
#: effectiveness and adds a pitching moment with the thrust coefficient, here as
#: ``thrust/qbar`` (the thrust coefficient times the wing area, a constant of the
#: aircraft): JSBSim's light aircraft take their elevator and rudder moments on the
#: dynamic pressure of the propeller-induced velocity. ``alphadot``: the lag of the
#: downwash at the tail, as the nondimensional rate of the angle of attack ``adothat``
#: (JSBSim's ``CLadot``, ``Cmadot``); a model with it is flown with alpha-dot solved in
#: the plant (:func:`f16_model.dynamics.plant_flat`).
EFFECT_TERMS = MappingProxyType({
    "propwash": MappingProxyType({"longitudinal": ("thrust/qbar", "elevator*thrust/qbar"),
                                  "lateral": ("rudder*thrust/qbar",)}),
    "alphadot": MappingProxyType({"longitudinal": ("adothat",), "lateral": ()}),
})


#: The control surfaces a feature set may use (aliases), in the schema's order. An
#: aircraft lacks one when its column is constant over the data (:func:`absent_surfaces`).
SURFACES = ("elevator", "aileron", "rudder", "lef")
# A surface column whose range over the data is at most this (deg) does not move.
_STILL_DEG = 1e-9


def absent_surfaces(data):
    """The control surfaces the aircraft of ``data`` does not have, or never moved.

    Parameters
    ----------
    data : pandas.DataFrame or mapping of str to array
        Modelling data (one row a sample), e.g. a campaign's preprocessed logs.

    Returns
    -------
    tuple of str
        Aliases of :data:`SURFACES` whose column is missing, or spans at most 1e-9 deg
        over every row (a Cessna's ``lef``: its logs carry the flap at 0), in the order
        of :data:`SURFACES`. A feature set drops them with :meth:`FeatureSet.without`.
    """
    out = []
    for name in SURFACES:
        col = ALIASES[name]
        if col not in data:
            out.append(name)
            continue
        x = np.asarray(data[col], dtype=np.float64)
        if x.size and np.all(np.isfinite(x)) and np.ptp(x) <= _STILL_DEG:
            out.append(name)
    return tuple(out)


def feature_set(name_or_obj):
    """Look up a feature set.

    Parameters
    ----------
    name_or_obj : str or FeatureSet
        A name of :data:`FEATURE_SETS`, or a :class:`FeatureSet` (returned as is).

    Returns
    -------
    FeatureSet

    Raises
    ------
    FeatureError
        Unknown name (the message lists the valid ones) or wrong type.
    """
    if isinstance(name_or_obj, FeatureSet):
        return name_or_obj
    if isinstance(name_or_obj, str):
        try:
            return FEATURE_SETS[name_or_obj]
        except KeyError:
            raise FeatureError(f"Unknown feature set {name_or_obj!r}; valid names: "
                               f"{', '.join(FEATURE_SETS)}.") from None
    raise FeatureError(f"Expected a feature set name or FeatureSet, got "
                       f"{type(name_or_obj).__name__}.")


def custom(name, expressions):
    """Build a (non-registered) feature set.

    Parameters
    ----------
    name : str
        Name of the set.
    expressions : iterable of str
        Feature expressions.

    Returns
    -------
    FeatureSet
    """
    return FeatureSet(name, expressions)
