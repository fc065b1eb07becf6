"""The estimated quantities of the compatibility check: channels, parameters, limits.

A flight's parameter vector is ``[free flight parameters, 7 initial states per record]``
(:class:`sysid.reconstruction.problem.Problem`); the flight parameters are, in order, the
input biases (:data:`INPUT_BIASES`), the vane biases and scale factors
(:data:`OUTPUT_PARAMS`), optionally the wind (:data:`WIND`) and the air-data delay
(``delay_s``): :func:`flight_names`.
"""

from f16_model.units import DEG2RAD

__all__ = ["COMPAT_VERSION", "INPUT_BIASES", "OBSERVED", "STATES", "OUTPUT_PARAMS", "WIND",
           "ESTIMATOR_COLUMNS", "IDENTIFIABLE_STD", "flight_names"]

#: Version of the estimator's results (part of the cache keys of corrected data).
COMPAT_VERSION = 1
#: Input channels with an estimated additive bias, in parameter order.
INPUT_BIASES = ("p_rps", "q_rps", "r_rps", "ax_fps2", "ay_fps2", "az_fps2")
#: Observed channels, in residual order.
OBSERVED = ("vt_fps", "alpha_rad", "beta_rad", "phi_rad", "theta_rad", "psi_rad", "alt_ft")
#: Initial states of a record, in parameter order (body-axis velocity, Euler angles,
#: altitude).
STATES = ("u_fps", "v_fps", "w_fps", "phi_rad", "theta_rad", "psi_rad", "alt_ft")
#: Output parameters of the vanes, in parameter order.
OUTPUT_PARAMS = ("alpha_rad", "alpha_scale", "beta_rad", "beta_scale")
#: Constant wind (earth axes), in parameter order.
WIND = ("wind_north_fps", "wind_east_fps", "wind_down_fps")
#: Columns the estimator reads (plus the accelerometer position in the meta).
ESTIMATOR_COLUMNS = ("t_s",) + OBSERVED + INPUT_BIASES
#: Largest standard error at which a flight parameter counts as identified (units of
#: the parameter). For the vanes it bounds the correction ``bias + scale * angle`` over
#: the flight's angles: below a calibrated vane's bias (0.05 deg), so that an applied
#: correction does not add more error than it removes. A scale factor is held only when
#: it is meaningless (standard error beyond 25 %): holding a true 10 % at zero would
#: bias everything else.
IDENTIFIABLE_STD = {
    "p_rps": 0.05 * DEG2RAD, "q_rps": 0.05 * DEG2RAD, "r_rps": 0.05 * DEG2RAD,
    "ax_fps2": 0.1, "ay_fps2": 0.1, "az_fps2": 0.1,
    "alpha_rad": 0.03 * DEG2RAD, "alpha_scale": 0.25,
    "beta_rad": 0.03 * DEG2RAD, "beta_scale": 0.25,
    "wind_north_fps": 5.0, "wind_east_fps": 5.0, "wind_down_fps": 5.0, "delay_s": 0.02,
}


def flight_names(wind, delay):
    """Names of the flight parameters, in parameter order (list of str); ``wind`` and
    ``delay`` (bool) add the wind and the air-data delay."""
    return list(INPUT_BIASES) + list(OUTPUT_PARAMS) + (list(WIND) if wind else []) \
        + (["delay_s"] if delay else [])
