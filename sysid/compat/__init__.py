"""Data compatibility: sensor biases and scale factors by flight-path reconstruction.

``from sysid.compat import reconstruct``; see :mod:`sysid.compat.estimator` and
``docs/compatibility.md``.
"""

from .estimator import (
    COMPAT_VERSION,
    ESTIMATOR_COLUMNS,
    IDENTIFIABLE_STD,
    INPUT_BIASES,
    OBSERVED,
    CompatResult,
    correct_logs,
    correction_error_deg,
    group_by_flight,
    reconstruct,
    reconstruct_flights,
    remove_true_errors,
    sensor_error_table,
)

__all__ = ["reconstruct", "reconstruct_flights", "correct_logs", "CompatResult",
           "group_by_flight", "sensor_error_table", "correction_error_deg", "INPUT_BIASES",
           "OBSERVED", "IDENTIFIABLE_STD", "ESTIMATOR_COLUMNS", "COMPAT_VERSION",
           "remove_true_errors"]
