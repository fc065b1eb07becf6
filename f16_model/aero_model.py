"""Pluggable aerodynamic models: the interface, its checks and the tables as a callable.

An *aerodynamic model* is any callable

    ``aero_model(state, controls, ctx) -> ndarray of shape (n, 6)``

that :func:`~f16_model.dynamics.plant`, :func:`~f16_model.dynamics.nlplant` and
:func:`~f16_model.simulate.simulate` call (argument ``aero_model=``) instead of the
table build-up. See ``docs/aero-model.md`` for the full contract; in short:

* ``state`` is a :class:`~f16_model.state.State` and ``controls`` a
  :class:`~f16_model.state.Controls` whose fields are **1-D arrays of one length n**
  (the plant flattens the caller's batch axes, C order) in the plant's units: ft, rad,
  ft/s, rad/s for the state (``vt_fps`` as given, not floored), lbf and deg for the
  controls (``lef_deg`` is the flap the plant sees: 0 on lo-fi rows in ``simulate``).
  Treat the arrays as read-only.
* ``ctx`` is an :class:`AeroContext`: the per-row aircraft parameters, the fidelity
  mask, the ``out_of_range`` mode, the data folder, Mach and dynamic pressure.
* The return value holds, per row, the total body-axis coefficients
  ``(CX, CY, CZ, Cl, Cm_ref, Cn_ref)`` -- forces along body x (forward), y (right),
  z (down); moments about body x, y, z **about the aerodynamic reference point**
  ``xcg_ref``. The plant moves the moments to the c.g. and dimensionalises them.
  The model must be row-wise (row i of the output depends on row i of the inputs only).

:func:`table_aero_model` returns the tables' own build-up as such a callable; the plant
run with it is bit-identical to the plant run without ``aero_model``.
"""

from dataclasses import dataclass

import numpy as np

from .aero import coefficients_flat, fidelity_mask
from .errors import AeroModelError, InputError
from .state import Controls, State
from .units import RAD2DEG

__all__ = [
    "AERO_OUTPUT_NAMES", "AeroContext", "TableAeroModel",
    "table_aero_model", "nondimensional_rates", "evaluate_aero_model", "solve_alpha_dot",
    "ALPHA_DOT_TOL_RPS", "ALPHA_DOT_MAX_EVALS",
]

#: Columns of an aerodynamic model's output, in order.
AERO_OUTPUT_NAMES = ("cx", "cy", "cz", "cl", "cm_ref", "cn_ref")


@dataclass(frozen=True, eq=False)
class AeroContext:
    """Everything besides state and controls that the plant hands an aerodynamic model.

    Attributes
    ----------
    params : dict of str -> float or ndarray (n,)
        Aircraft parameters of each row, as
        :meth:`~f16_model.params.AircraftParams.broadcast_flat` gives them (keys such
        as ``'s_ft2'``, ``'b_ft'``, ``'cbar_ft'``, ``'xcg'``, ``'xcg_ref'``).
    hifi : bool or ndarray of bool, shape (n,)
        The plant's fidelity (True = hi-fi); a mask for mixed batches.
    out_of_range : {'raise', 'clamp'}
        The caller's mode (``simulate`` uses ``'clamp'`` for its final logging pass).
    data_dir : path or None
        The caller's aerodynamic data folder.
    mach, qbar_psf : ndarray, shape (n,)
        Mach number and dynamic pressure (lbf/ft^2) of each row.
    alpha_dot_rps : ndarray, shape (n,), or None
        The rate of the angle of attack (rad/s) at which the plant evaluates a model
        that declares ``uses_alpha_dot = True`` (:func:`solve_alpha_dot`); None for
        every other model.
    """

    params: dict
    hifi: object
    out_of_range: str
    data_dir: object
    mach: np.ndarray
    qbar_psf: np.ndarray
    alpha_dot_rps: object = None


def nondimensional_rates(state, params):
    """``(p*b/(2V), q*cbar/(2V), r*b/(2V))`` exactly as the plant forms them.

    ``V`` is ``max(vt_fps, 0.01)``; ``params`` is the ``ctx.params`` dict.
    """
    half_v = 0.5 / np.maximum(state.vt_fps, 0.01)
    b_ft, cbar = params["b_ft"], params["cbar_ft"]
    return (state.p_rps * (b_ft * half_v), state.q_rps * (cbar * half_v),
            state.r_rps * (b_ft * half_v))


class TableAeroModel:
    """The tables' build-up as an aerodynamic model (see :func:`table_aero_model`)."""

    def __init__(self, fidelity=None, out_of_range=None, data_dir=None):
        if isinstance(fidelity, str) and fidelity not in ("hifi", "lofi"):
            raise InputError(f"fidelity must be None, 'hifi', 'lofi' or an array of flags, "
                             f"got {fidelity!r}.")
        if out_of_range not in (None, "raise", "clamp"):
            raise InputError(f"out_of_range must be None, 'raise' or 'clamp', got "
                             f"{out_of_range!r}.")
        self.fidelity = fidelity
        self.out_of_range = out_of_range
        self.data_dir = data_dir

    def __repr__(self):
        return (f"TableAeroModel(fidelity={self.fidelity!r}, "
                f"out_of_range={self.out_of_range!r}, data_dir={self.data_dir!r})")

    def __call__(self, state, controls, ctx):
        alpha = np.asarray(state.alpha_rad, float)
        n = alpha.shape[0]
        hifi = ctx.hifi if self.fidelity is None else fidelity_mask(self.fidelity, (n,))
        mode = ctx.out_of_range if self.out_of_range is None else self.out_of_range
        data_dir = ctx.data_dir if self.data_dir is None else self.data_dir
        phat, qhat, rhat = nondimensional_rates(state, ctx.params)
        c = controls
        coef = coefficients_flat(
            alpha * RAD2DEG, state.beta_rad * RAD2DEG, c.elevator_deg, c.aileron_deg,
            c.rudder_deg, c.lef_deg, phat, qhat, rhat, hifi, mode, data_dir)
        return np.stack(coef, axis=-1)


def table_aero_model(fidelity=None, out_of_range=None, data_dir=None):
    """The hi-fi / lo-fi table build-up as a pluggable aerodynamic model.

    Parameters
    ----------
    fidelity : None, {'hifi', 'lofi'} or array (n,) of flags
        None (default) follows the plant's own ``fidelity`` (mixed batches included);
        a string forces one build-up for every row.
    out_of_range : None or {'raise', 'clamp'}
        None follows the caller's mode.
    data_dir : path, optional
        None follows the caller's data folder.

    Returns
    -------
    TableAeroModel
        ``plant(s, u, aero_model=table_aero_model())`` equals ``plant(s, u)`` bit for bit.
    """
    return TableAeroModel(fidelity, out_of_range, data_dir)


def _bad_row(bad):
    """First (row, column) where the (n, 6) boolean array ``bad`` is True."""
    row, col = np.unravel_index(int(np.flatnonzero(bad)[0]), bad.shape)
    return int(row), AERO_OUTPUT_NAMES[col]


def evaluate_aero_model(aero_model, x, u, hifi, p, out_of_range, data_dir, mach, qbar,
                        alpha_dot=None):
    """Call ``aero_model`` on flat plant arrays; check and split its output.

    Returns the six flat coefficient arrays ``(cx, cy, cz, cl, cm_ref, cn_ref)``.
    Raises :class:`AeroModelError` (flat batch index) for a bad output.
    ``alpha_dot`` (rad/s, (n,)) becomes ``ctx.alpha_dot_rps``.
    """
    n = x[0].shape[0]
    ctx = AeroContext(params=p, hifi=hifi, out_of_range=out_of_range, data_dir=data_dir,
                      mach=mach, qbar_psf=qbar, alpha_dot_rps=alpha_dot)
    out = aero_model(State(*x), Controls(*u), ctx)
    if out is None:
        raise AeroModelError(f"returned None, not a numeric array of shape ({n}, 6)")
    try:
        arr = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        raise AeroModelError(f"returned {type(out).__name__}, not a numeric array of "
                             f"shape ({n}, 6)") from None
    if arr.shape != (n, 6):
        raise AeroModelError(f"returned an array of shape {arr.shape}; it must have shape "
                             f"({n}, 6): one row per batch entry, columns "
                             f"{', '.join(AERO_OUTPUT_NAMES)}")
    if not np.isfinite(arr).all():
        nan = np.isnan(arr)
        kind = "NaN" if nan.any() else "inf"
        row, col = _bad_row(nan if nan.any() else ~np.isfinite(arr))
        raise AeroModelError(f"returned {kind}", (row,), col)
    return tuple(np.ascontiguousarray(arr.T))


#: Convergence of :func:`solve_alpha_dot`: the largest |residual| it accepts, relative
#: to ``1 + |alpha-dot|`` (rad/s).
ALPHA_DOT_TOL_RPS = 1e-12
# Beyond this relative residual after the last evaluation, the solve has failed.
_ALPHA_DOT_FAIL = 1e-6
#: Most evaluations of the model per plant call in :func:`solve_alpha_dot`; a model
#: affine in alpha-dot (a derivative term, a structured network's) takes three.
ALPHA_DOT_MAX_EVALS = 8


def solve_alpha_dot(evaluate, alpha_dot_of, n):
    """Solve for the rate of the angle of attack of a model that reads it.

    A term in alpha-dot (the downwash lag at the tail, e.g. ``CL_alphadot``) makes the
    equations of motion implicit: the forces depend on alpha-dot, which depends on
    the forces. This finds, row by row, the fixed point ``a = alpha_dot_of(evaluate(a))``
    by the secant method, started at ``a = 0`` and at the first update. The residual
    ``alpha_dot_of(evaluate(a)) - a`` of a model affine in ``a`` is affine, so the
    first secant step is exact (three evaluations); other models iterate until the
    residual is at most :data:`ALPHA_DOT_TOL_RPS` times ``1 + |a|``, for at most
    :data:`ALPHA_DOT_MAX_EVALS` evaluations; a row still off by more than 1e-6 times
    that then fails. Non-finite rows (a diverged flight) are left as they are.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(a) -> coefficients`` for ``a`` an (n,) array of alpha-dot (rad/s).
    alpha_dot_of : callable
        ``alpha_dot_of(coefficients) -> (n,)``: the alpha-dot the equations of motion
        give for those coefficients.
    n : int
        Number of rows.

    Returns
    -------
    (ndarray, object)
        The solved alpha-dot (rad/s), shape (n,), and ``evaluate`` of it.

    Raises
    ------
    AeroModelError
        The iteration did not converge (the model's alpha-dot term cancels the
        kinematic one, or is too nonlinear in it), naming the worst row.
    """
    a_prev = np.zeros(n)
    r_prev = np.asarray(alpha_dot_of(evaluate(a_prev)), float)    # residual at a = 0
    a = r_prev                                                     # the first update
    for _ in range(ALPHA_DOT_MAX_EVALS - 1):
        c = evaluate(a)
        r = np.asarray(alpha_dot_of(c), float) - a
        if not (np.abs(r) > ALPHA_DOT_TOL_RPS * (1.0 + np.abs(a))).any():
            return a, c           # (a non-finite row, a diverged flight's, is no failure)
        den = r - r_prev
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(den != 0.0, r * (a - a_prev) / den, 0.0)
        a_prev, r_prev = a, r
        a = a - step
    miss = np.abs(r) > _ALPHA_DOT_FAIL * (1.0 + np.abs(a))
    if not miss.any():
        return a, c
    bad = int(np.argmax(miss))
    raise AeroModelError(f"alpha-dot did not converge in {ALPHA_DOT_MAX_EVALS} evaluations "
                         f"(residual {float(r[bad]):.3g} rad/s); the model's alpha-dot term "
                         f"must not cancel the kinematic rate", (bad,))
