"""Leading-edge flap laws and surface actuators (README section 7).

These live outside the plant, as in the reference model's Simulink layer.
"""

from dataclasses import dataclass

import numpy as np

__all__ = [
    "lef_static_deg", "ActuatorSpec", "ActuatorSet", "DEFAULT_ACTUATORS", "LefSpec",
    "DEFAULT_LEF", "actuator_rate", "lef_dynamics",
]


def lef_static_deg(alpha_deg, qbar_psf, ps_psf):
    """Static (trim) leading-edge-flap schedule, deg: ``1.38*alpha - 9.05*qbar/ps + 1.45`` in [0, 25]."""
    return np.clip(1.38 * alpha_deg - 9.05 * qbar_psf / ps_psf + 1.45, 0.0, 25.0)


@dataclass(frozen=True)
class ActuatorSpec:
    """First-order lag actuator with position and rate limits.

    ``rate = clip(gain*(clip(cmd, -pos, pos) - x), -rate_limit, rate_limit)``.
    """

    gain_per_s: float = 20.2
    position_limit_deg: float = 25.0
    rate_limit_dps: float = 60.0

    @property
    def time_constant_s(self):
        return 1.0 / self.gain_per_s


@dataclass(frozen=True)
class LefSpec:
    """Dynamic leading-edge flap: lead-lag on alpha, then a rate-limited first-order lag.

    Lead-lag ``(2s + a)/(s + a)`` with ``a = leadlag_pole_per_s``, realised as
    ``y = 2*alpha - z`` with ``z' = a*(alpha - z)``.
    """

    leadlag_pole_per_s: float = 7.25
    time_constant_s: float = 0.136
    rate_limit_dps: float = 25.0
    position_limits_deg: tuple = (0.0, 25.0)


@dataclass(frozen=True)
class ActuatorSet:
    """The three surface actuators of the reference Simulink library."""

    elevator: ActuatorSpec = ActuatorSpec(20.2, 25.0, 60.0)
    aileron: ActuatorSpec = ActuatorSpec(20.2, 21.5, 80.0)
    rudder: ActuatorSpec = ActuatorSpec(20.2, 30.0, 120.0)

    def as_arrays(self):
        """(gain, position limit, rate limit), each an array (3,) in elevator, aileron, rudder order."""
        specs = (self.elevator, self.aileron, self.rudder)
        return (np.array([s.gain_per_s for s in specs]),
                np.array([s.position_limit_deg for s in specs]),
                np.array([s.rate_limit_dps for s in specs]))


DEFAULT_ACTUATORS = ActuatorSet()
DEFAULT_LEF = LefSpec()


def actuator_rate(position, command, gain, pos_limit, rate_limit):
    """Rate of first-order lag actuators (arrays broadcast), deg/s."""
    cmd = np.clip(command, -pos_limit, pos_limit)
    return np.clip(gain * (cmd - position), -rate_limit, rate_limit)


def lef_dynamics(lef_deg, z_deg, alpha_deg, qbar_psf, ps_psf, spec=DEFAULT_LEF):
    """Derivatives of the flap deflection and the lead-lag state, and the flap command.

    Returns
    -------
    lef_dot_dps, z_dot_dps, command_deg : ndarray
    """
    a = spec.leadlag_pole_per_s
    z_dot = a * (alpha_deg - z_deg)
    alpha_filt = 2.0 * alpha_deg - z_deg
    lo, hi = spec.position_limits_deg
    cmd = np.clip(1.38 * alpha_filt - 9.05 * qbar_psf / ps_psf + 1.45, lo, hi)
    lef_dot = np.clip((cmd - lef_deg) / spec.time_constant_s, -spec.rate_limit_dps,
                      spec.rate_limit_dps)
    return lef_dot, z_dot, cmd
