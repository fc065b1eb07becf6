"""Data compatibility: sensor biases and scale factors by flight-path reconstruction.

``from sysid.reconstruction import reconstruct``; the method is in ``docs/compatibility.md``
and :mod:`~sysid.reconstruction.estimator`. Modules, in import order:
:mod:`~sysid.reconstruction.parameters` (channels, parameters, identifiability limits),
:mod:`~sysid.reconstruction.records` (one log as the estimator's arrays, checked),
:mod:`~sysid.reconstruction.model` (kinematic model: inputs at the c.g., RK4, outputs),
:mod:`~sysid.reconstruction.problem` (parameter layout, batched residuals and
sensitivities), :mod:`~sysid.reconstruction.solver` (output error by relaxation and
Levenberg-Marquardt), :mod:`~sysid.reconstruction.uncertainty` (standard errors with the
input noise's share, undetermined parameters), :mod:`~sysid.reconstruction.correction`
(a log corrected by sensor errors), :mod:`~sysid.reconstruction.result`
(:class:`CompatResult` and its assembly), :mod:`~sysid.reconstruction.estimator`
(:func:`reconstruct`, :func:`reconstruct_flights`, :func:`correct_logs`) and
:mod:`~sysid.reconstruction.scoring` (estimates against a simulation's drawn errors).
"""

from .estimator import correct_logs, group_by_flight, reconstruct, reconstruct_flights
from .parameters import (
    COMPAT_VERSION,
    ESTIMATOR_COLUMNS,
    IDENTIFIABLE_STD,
    INPUT_BIASES,
    OBSERVED,
)
from .result import CompatResult
from .scoring import correction_error_deg, remove_true_errors, sensor_error_table

__all__ = ["reconstruct", "reconstruct_flights", "correct_logs", "CompatResult",
           "group_by_flight", "sensor_error_table", "correction_error_deg", "INPUT_BIASES",
           "OBSERVED", "IDENTIFIABLE_STD", "ESTIMATOR_COLUMNS", "COMPAT_VERSION",
           "remove_true_errors"]
