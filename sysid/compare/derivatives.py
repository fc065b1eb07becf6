"""Identified local derivatives against the plant's own, on the validation manoeuvres.

For each feature-set model of the first seed (and the headline), the local derivative
``dC/dv`` of its prediction by every input ``v`` of :data:`VARIABLES` (central finite
differences, :func:`sysid.identification.derivatives.model_derivatives`) is compared
with the plant's (:func:`~sysid.identification.derivatives.plant_derivatives`: the same
differences of the aerodynamic build-up) at the same validation states. A structured
model's term linear in ``v`` gives its identified function ``g_v`` there; a plain
network's derivative is what it learned implicitly. The error is the RMS difference over
the rows where the plant's derivative exists (inside the tables).
"""

import numpy as np

from ..identification.datasets import COEFFICIENTS
from ..identification.derivatives import model_derivatives, plant_derivatives

__all__ = ["VARIABLES", "MAX_ROWS", "derivative_errors"]

#: Inputs differentiated by, per coefficient group (the derivatives a flight-dynamics
#: engineer reads: the angle, the surfaces, the flap, the rates).
VARIABLES = {"longitudinal": ("alpha_rad", "elevator_deg", "lef_deg", "qhat"),
             "lateral": ("beta_rad", "aileron_deg", "rudder_deg", "phat", "rhat")}
#: Validation rows used per coefficient (every k-th row beyond it): the derivatives vary
#: slowly along a record, and each costs two predictions per variable and model.
MAX_ROWS = 4000


def derivative_errors(specs, models, data, fidelity="hifi", data_dir=None):
    """Every feature-set and headline model's local derivatives against the plant's.

    Parameters
    ----------
    specs : list of ModelSpec
        One seed's specs (kinds ``features`` and ``headline`` are used).
    models : dict
        Cache key -> fitted model.
    data : pandas.DataFrame
        That seed's modelling data.
    fidelity : {'hifi', 'lofi'}
        The plant the data were flown with.

    Returns
    -------
    (dict, dict)
        ``errors[coef][name][variable] = {"rmse", "truth_rms", "n"}`` (``name``: the
        feature set, or ``"headline"``), and the curves for the figures:
        ``curves[coef] = {"alpha_deg": (n,), "truth": {variable: (n,)},
        "models": {name: {variable: (n,)}}}``.
    """
    errors, curves = {}, {}
    for coef in COEFFICIENTS:
        mine = [s for s in specs if s.coefficient == coef and s.kind in ("features",
                                                                          "headline")]
        if not mine:
            continue
        val = mine[0].data(data).validation
        step = max(1, len(val) // MAX_ROWS)
        rows = val.iloc[::step].reset_index(drop=True)
        variables = VARIABLES[COEFFICIENTS[coef][2]]
        truth = plant_derivatives(COEFFICIENTS[coef][0], rows, variables, fidelity=fidelity,
                                  data_dir=data_dir)
        ok = {v: np.isfinite(truth[v]) for v in variables}
        curves[coef] = {"alpha_deg": np.degrees(rows["alpha_rad"].to_numpy()),
                        "truth": truth, "models": {}}
        errors[coef] = {}
        for s in mine:
            name = "headline" if s.kind == "headline" else s.feature_set
            d = model_derivatives(models[s.key], rows, variables)
            curves[coef]["models"][name] = d
            errors[coef][name] = {
                v: {"rmse": float(np.sqrt(np.mean((d[v][ok[v]] - truth[v][ok[v]]) ** 2))),
                    "truth_rms": float(np.sqrt(np.mean(truth[v][ok[v]] ** 2))),
                    "n": int(ok[v].sum())}
                for v in variables if ok[v].any()}
    return errors, curves
