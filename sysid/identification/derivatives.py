"""Local derivatives of a coefficient: of an identified model and of the plant itself.

An identified model is read like a stability-derivative model when its local derivative
``dC/dv`` (``v`` an input: elevator, qhat, beta...) at a flown state matches the
plant's own. :func:`plant_derivatives` gives the truth: central finite differences of
the F-16 aerodynamic build-up (:func:`f16_model.aero.hifi_coefficients` or the lo-fi
model) at the same states; :func:`model_derivatives` gives the same finite differences
of any fitted model's ``predict``. For a structured model
(:class:`~sysid.identification.structured.StructuredRegressor`) with a term linear in
``v`` the finite difference equals the identified function ``g_v`` exactly. A step in
a nondimensional rate moves its dimensional column with it (:data:`RATE_PAIRS`), so a
model of ``q`` and a model of ``qhat`` are differentiated alike.

The coefficients are the modelling data set's targets (:data:`TARGETS`): drag and lift
in stability axes (``cd``, ``clift``), side force ``cy``, and the moments about the
aerodynamic reference point (``cl_ref``, ``cm_ref``, ``cn_ref``). No I/O beyond the
tables the plant loads.
"""

import numpy as np

from f16_model.aero import HIFI_RANGE_DEG, hifi_coefficients, lofi_coefficients
from f16_model.units import RAD2DEG

from ..errors import SysidError

__all__ = ["DerivativeError", "TARGETS", "STEPS", "RATE_PAIRS", "plant_coefficient",
           "plant_derivatives", "model_derivatives"]

#: Targets :func:`plant_coefficient` computes.
TARGETS = ("cd", "clift", "cy", "cl_ref", "cm_ref", "cn_ref")
#: Default central-difference half-step per input column, in its unit: small against
#: the tables' breakpoint spacing (alpha 5 deg, beta 5 deg, elevator 5-10 deg) and far
#: above rounding; the interpolation is piecewise linear, so a step inside one cell is
#: exact there.
STEPS = {"alpha_rad": 0.05 / RAD2DEG, "beta_rad": 0.05 / RAD2DEG, "elevator_deg": 0.05,
         "aileron_deg": 0.05, "rudder_deg": 0.05, "lef_deg": 0.05, "phat": 1e-4,
         "qhat": 1e-4, "rhat": 1e-4}
_INPUTS = ("alpha_rad", "beta_rad", "elevator_deg", "aileron_deg", "rudder_deg", "lef_deg",
           "phat", "qhat", "rhat")


#: A nondimensional rate and its dimensional column: ``p_rps = phat * 2 V / b`` (and q
#: with cbar, r with b). Perturbing one perturbs the other, so that a model reading the
#: dimensional rate (the thesis' feature sets read ``q``) sees the same change.
RATE_PAIRS = {"phat": "p_rps", "qhat": "q_rps", "rhat": "r_rps"}


def _rate_factor(base, hat, rate):
    """``d rate / d hat`` per row, ``2 V / length``, with the reference length fitted by
    least squares to ``rate / (2 V) = hat / length`` over the data's own rows."""
    v = np.asarray(base["vt_fps"], float)
    x, y = np.asarray(base[hat], float), np.asarray(base[rate], float) / (2 * v)
    den = float(np.sum(y * y))
    if den <= 0:
        return None
    length = float(np.sum(x * y)) / den
    return 2 * v / length


class DerivativeError(SysidError, ValueError):
    """A derivative cannot be computed as asked (unknown target or column...)."""


def _columns(data, names):
    try:
        return {c: np.asarray(data[c], float) for c in names}
    except KeyError as err:
        raise DerivativeError(f"the data have no column {err.args[0]!r}; the plant's "
                              f"coefficients need {', '.join(names)}.") from None


def plant_coefficient(target, data, fidelity="hifi", data_dir=None):
    """The plant's coefficient ``target`` at the rows of ``data``.

    Parameters
    ----------
    target : str
        One of :data:`TARGETS`.
    data : pandas.DataFrame or mapping of column -> (n,)
        ``alpha_rad, beta_rad, elevator_deg, aileron_deg, rudder_deg, lef_deg, phat,
        qhat, rhat``.
    fidelity : {'hifi', 'lofi'}
    data_dir : path, optional
        The aerodynamic tables' folder (resolved as :mod:`f16_model` does).

    Returns
    -------
    ndarray, shape (n,)

    Raises
    ------
    DerivativeError
        An unknown target or fidelity, or a missing column.
    """
    if target not in TARGETS:
        raise DerivativeError(f"unknown target {target!r}; valid: {', '.join(TARGETS)}.")
    if fidelity not in ("hifi", "lofi"):
        raise DerivativeError(f"fidelity must be 'hifi' or 'lofi', got {fidelity!r}.")
    c = _columns(data, _INPUTS)
    a_deg, b_deg = c["alpha_rad"] * RAD2DEG, c["beta_rad"] * RAD2DEG
    args = (a_deg, b_deg, c["elevator_deg"], c["aileron_deg"], c["rudder_deg"])
    rates = (c["phat"], c["qhat"], c["rhat"])
    if fidelity == "hifi":
        cx, cy, cz, cl, cm, cn = hifi_coefficients(*args, c["lef_deg"], *rates,
                                                   out_of_range="clamp", data_dir=data_dir)
    else:
        cx, cy, cz, cl, cm, cn = lofi_coefficients(*args, *rates, out_of_range="clamp",
                                                   data_dir=data_dir)
    ca, sa = np.cos(c["alpha_rad"]), np.sin(c["alpha_rad"])
    out = {"cd": -cx * ca - cz * sa, "clift": cx * sa - cz * ca, "cy": cy, "cl_ref": cl,
           "cm_ref": cm, "cn_ref": cn}
    return out[target]


def _central(fn, data, variables, steps):
    # Columns as arrays (a DataFrame's too, text columns untouched); only the
    # differentiated ones are perturbed.
    base = {k: np.asarray(v) for k, v in data.items()}
    out = {}
    for v in variables:
        if v not in base:
            raise DerivativeError(f"the data have no column {v!r} to differentiate by; "
                                  f"columns: {', '.join(map(str, base))}.")
        base[v] = base[v].astype(float)
        h = float(steps.get(v, STEPS.get(v, 0.0)))
        if not h > 0:
            raise DerivativeError(f"no finite-difference step for {v!r}; give one in "
                                  "steps.")
        up, down = dict(base), dict(base)
        up[v], down[v] = base[v] + h, base[v] - h
        rate = RATE_PAIRS.get(v)
        if rate in base and "vt_fps" in base:
            k = _rate_factor(base, v, rate)
            if k is not None:
                up[rate] = np.asarray(base[rate], float) + h * k
                down[rate] = np.asarray(base[rate], float) - h * k
        out[v] = (np.asarray(fn(up), float) - np.asarray(fn(down), float)) / (2 * h)
    return out


def plant_derivatives(target, data, variables, steps=None, fidelity="hifi", data_dir=None):
    """The plant's local derivatives ``d target / d v`` by central differences.

    Parameters
    ----------
    target : str
        One of :data:`TARGETS`.
    data : pandas.DataFrame or mapping
        The states (as :func:`plant_coefficient`).
    variables : sequence of str
        Input columns to differentiate by (e.g. ``'elevator_deg'``, ``'qhat'``).
    steps : dict, optional
        Half-steps by column (default :data:`STEPS`), in the column's unit.

    Returns
    -------
    dict of str -> ndarray (n,)
        Per variable, the derivative in the target's units per unit of the column (per
        deg for a surface, per rad for alpha, per unit of a nondimensional rate).

    Notes
    -----
    Near the tables' edges the clamp makes a one-sided slope zero; rows within one step
    of :data:`f16_model.aero.HIFI_RANGE_DEG`'s limits are returned as NaN.
    """
    steps = steps or {}
    d = _central(lambda cols: plant_coefficient(target, cols, fidelity, data_dir), data,
                 variables, steps)
    cols = _columns(data, _INPUTS)
    edge = np.zeros(cols["alpha_rad"].shape, bool)
    for col, rng, scale in (("alpha_rad", HIFI_RANGE_DEG["alpha_deg"], RAD2DEG),
                            ("beta_rad", HIFI_RANGE_DEG["beta_deg"], RAD2DEG),
                            ("elevator_deg", HIFI_RANGE_DEG["elevator_deg"], 1.0)):
        h = float(steps.get(col, STEPS[col])) * scale if col in variables else 0.0
        x = cols[col] * scale
        edge |= (x - h < rng[0]) | (x + h > rng[1])
    return {v: np.where(edge, np.nan, g) for v, g in d.items()}


def model_derivatives(model, data, variables, steps=None):
    """A fitted model's local derivatives ``dC/dv`` by the same central differences.

    Parameters
    ----------
    model : object with ``predict(data) -> (n,)``
        Any fitted coefficient model (network, structured, ensemble, baseline) or its
        NumPy export.
    data, variables, steps
        As :func:`plant_derivatives`.

    Returns
    -------
    dict of str -> ndarray (n,)
    """
    return _central(model.predict, data, variables, steps or {})
