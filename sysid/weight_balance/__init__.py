"""In-flight weight and balance identification with structured networks (the paper).

Modules, in import order: :mod:`~sysid.weight_balance.physics` (weight from Cz, c.g.
from Cm_ref/Cz), :mod:`~sysid.weight_balance.data` (trim grids and envelopes),
:mod:`~sysid.weight_balance.lm` (Levenberg-Marquardt on Keras weights),
:mod:`~sysid.weight_balance.models` (WNN, XNN, WXNN),
:mod:`~sysid.weight_balance.neutral_point` (the neutral point from the models),
:mod:`~sysid.weight_balance.inflight` (steady segments of flight logs),
:mod:`~sysid.weight_balance.report` (``python -m sysid.compare weight-balance``) and
:mod:`~sysid.weight_balance.estimate` (``python -m sysid.wb_estimate``).
"""

from .data import WBSpec, evaluation_spec, training_spec, wb_trims
from .inflight import SteadyDetector, estimate_weight_balance, simulate_wb_flights
from .models import (
    WBEnsemble,
    WBModels,
    fit_wb,
    fit_wb_ensemble,
    fit_wxnn,
    load_wb_models,
    save_wb_models,
)
from .neutral_point import neutral_points
from .physics import weight_from_cz, xcg_from_cm

__all__ = ["WBSpec", "evaluation_spec", "training_spec", "wb_trims", "SteadyDetector",
           "estimate_weight_balance", "simulate_wb_flights", "WBModels", "WBEnsemble",
           "fit_wb", "fit_wb_ensemble", "fit_wxnn", "load_wb_models", "save_wb_models",
           "neutral_points", "weight_from_cz", "xcg_from_cm"]
