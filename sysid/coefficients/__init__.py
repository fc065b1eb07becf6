"""Total aerodynamic coefficients from flight logs.

:mod:`~sysid.coefficients.preprocess` (specific forces and angular accelerations to CD,
CL, Cm, CY, Cl, Cn about the reference point); the differentiator of the measured rates,
:mod:`sysid.differentiate`, is re-exported here.
"""

from ..differentiate import DEFAULT_METHOD, METHODS, differentiate
from .preprocess import COEFFICIENT_COLUMNS, STATE_COLUMNS, preprocess, preprocess_logs

__all__ = ["DEFAULT_METHOD", "METHODS", "differentiate", "COEFFICIENT_COLUMNS",
           "STATE_COLUMNS", "preprocess", "preprocess_logs"]
