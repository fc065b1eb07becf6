"""Sensor model: what a flight-test instrumentation system records, with its errors.

Presets (:data:`SENSOR_PRESETS`):

``ideal``
    Noise-free, bias-free, no delay: the measured channels equal the truth (the
    accelerometer still sits away from the c.g.).
``flight_test``
    A realistic flight-test grade: white Gaussian noise per channel, a constant bias
    per channel drawn once per flight (``per_flight``: the records of one sortie share
    one instrumentation state), and no delay. ``flight_test_delayed`` adds a
    20 ms delay to the air-data channels (alpha, beta, airspeed, Mach, altitude, qbar).
``flight_test_noise``
    The ``flight_test`` noise without biases: a calibrated system (the in-flight
    weight-and-balance estimator needs it, since a vane bias of 0.05 deg alone moves
    the weight estimate by a few hundred lbf; see ``docs/weight-balance.md``).
``flight_test_uncalibrated``
    Uncalibrated air-data vanes: upwash and sidewash scale factors
    (measured alpha = (1 + k) alpha + bias with k uniform in 0.05-0.15; beta with k
    in 0.0-0.1), vane biases of 0.3 deg (1 sigma), gyro biases of 0.05 deg/s and
    accelerometer biases of 0.05 ft/s^2, and the ``flight_test`` noise. These errors
    are drawn once per flight (``per_flight``: one instrumentation state for the
    records of a sortie), the noise per record. The data compatibility check
    (:mod:`sysid.reconstruction`) estimates them.

Every record's drawn errors are returned by :func:`apply_sensors` (``errors``) and
stored in the log's ``meta['sensor_errors']``, so that estimates can be scored.

Noise and bias figures (1 sigma) are typical of a flight-test data-acquisition
system with a vane air-data boom, an inertial measurement unit and surface
potentiometers (after Jategaonkar, *Flight Vehicle System Identification*, ch. 3).
All randomness comes from the ``numpy.random.Generator`` passed in.
"""

from dataclasses import dataclass, field

import numpy as np

from ..errors import FlightLogError

__all__ = ["SensorPreset", "SENSOR_PRESETS", "sensor_preset", "apply_sensors", "sensor_settings",
           "DEFAULT_ACCEL_POS_FT"]

_DEG = np.pi / 180.0

#: Accelerometer position relative to the c.g. (ft, body axes x fwd, y right, z down):
#: an instrumentation pallet ahead of, right of and above the c.g.
DEFAULT_ACCEL_POS_FT = (4.0, 0.5, -0.8)


@dataclass(frozen=True)
class SensorPreset:
    """Sensor errors per channel, in the channel's own units.

    Attributes
    ----------
    name : str
    noise : dict
        Channel -> white-noise standard deviation.
    bias : dict
        Channel -> standard deviation of a constant bias drawn once per record (once
        per flight with ``per_flight``).
    delay_s : dict
        Channel -> pure time delay (s), applied by linear interpolation.
    scale : dict
        Channel -> ``(low, high)``: a scale-factor error ``k`` drawn uniformly once per
        record (per flight with ``per_flight``), ``measured = (1 + k) true + bias +
        noise``.
    per_flight : bool
        Biases and scale factors are drawn once per flight (the records flown with one
        instrumentation state share them; the simulated campaigns name the flight in
        ``meta['flight']``), not once per record. Noise is always per record.
    """

    name: str
    noise: dict = field(default_factory=dict)
    bias: dict = field(default_factory=dict)
    delay_s: dict = field(default_factory=dict)
    scale: dict = field(default_factory=dict)
    per_flight: bool = False


_NOISE = {
    "alpha_rad": 0.05 * _DEG, "beta_rad": 0.05 * _DEG, "vt_fps": 0.5, "mach": 0.0005,
    "alt_ft": 3.0, "qbar_psf": 0.3,
    "phi_rad": 0.03 * _DEG, "theta_rad": 0.03 * _DEG, "psi_rad": 0.03 * _DEG,
    "p_rps": 0.05 * _DEG, "q_rps": 0.05 * _DEG, "r_rps": 0.05 * _DEG,
    "ax_fps2": 0.03, "ay_fps2": 0.03, "az_fps2": 0.03,
    "elevator_deg": 0.02, "aileron_deg": 0.02, "rudder_deg": 0.02, "lef_deg": 0.02,
    "thrust_lbf": 10.0,
}
_BIAS = {
    "alpha_rad": 0.05 * _DEG, "beta_rad": 0.05 * _DEG,
    "p_rps": 0.01 * _DEG, "q_rps": 0.01 * _DEG, "r_rps": 0.01 * _DEG,
    "ax_fps2": 0.01, "ay_fps2": 0.01, "az_fps2": 0.01,
}
_AIR_DATA = ("alpha_rad", "beta_rad", "vt_fps", "mach", "alt_ft", "qbar_psf")
_BIAS_UNCALIBRATED = {
    "alpha_rad": 0.3 * _DEG, "beta_rad": 0.3 * _DEG,
    "p_rps": 0.05 * _DEG, "q_rps": 0.05 * _DEG, "r_rps": 0.05 * _DEG,
    "ax_fps2": 0.05, "ay_fps2": 0.05, "az_fps2": 0.05,
}

SENSOR_PRESETS = {
    "ideal": SensorPreset("ideal"),
    "flight_test": SensorPreset("flight_test", dict(_NOISE), dict(_BIAS), per_flight=True),
    "flight_test_noise": SensorPreset("flight_test_noise", dict(_NOISE)),
    "flight_test_delayed": SensorPreset("flight_test_delayed", dict(_NOISE), dict(_BIAS),
                                        {c: 0.02 for c in _AIR_DATA}, per_flight=True),
    "flight_test_uncalibrated": SensorPreset(
        "flight_test_uncalibrated", dict(_NOISE), dict(_BIAS_UNCALIBRATED),
        scale={"alpha_rad": (0.05, 0.15), "beta_rad": (0.0, 0.1)}, per_flight=True),
}


def sensor_preset(name):
    """A preset by name, or a :class:`SensorPreset` passed through."""
    if isinstance(name, SensorPreset):
        return name
    if name not in SENSOR_PRESETS:
        raise FlightLogError(f"unknown sensor preset {name!r}; valid: {sorted(SENSOR_PRESETS)}.")
    return SENSOR_PRESETS[name]


def sensor_settings(preset):
    """A preset's error model as a JSON-serialisable dict (noise, bias, delay; scale and
    ``per_flight`` when set): what a campaign folder and a cache key record of it."""
    preset = sensor_preset(preset)
    out = {"noise": {k: float(v) for k, v in preset.noise.items()},
           "bias": {k: float(v) for k, v in preset.bias.items()},
           "delay_s": {k: float(v) for k, v in preset.delay_s.items()}}
    if preset.scale:
        out["scale"] = {k: [float(v) for v in lim] for k, lim in preset.scale.items()}
    if preset.per_flight:
        out["per_flight"] = True
    return out


def apply_sensors(truth, preset, rng, t_s, errors=None, error_rng=None):
    """Measured channels from true ones.

    Parameters
    ----------
    truth : dict of str -> ndarray (T,)
        True channel values (the :data:`~sysid.flighttest.flightlog.MEASURED_COLUMNS`, less t_s).
    preset : SensorPreset or str
    rng : numpy.random.Generator
    t_s : ndarray (T,)
    errors : dict, optional
        Filled with the drawn errors: ``{"bias": {channel: value}, "scale": {channel:
        k}, "delay_s": {channel: tau}}`` (the channels' units; only channels with the
        error).
    error_rng : numpy.random.Generator, optional
        Source of the bias and scale-factor draws (a generator of the flight, for
        ``per_flight`` presets); by default ``rng``, the draws interleaved with the
        noise channel by channel.

    Returns
    -------
    dict of str -> ndarray (T,)
    """
    preset = sensor_preset(preset)
    out = {}
    drawn = {"bias": {}, "scale": {}, "delay_s": {}}
    erng = rng if error_rng is None else error_rng
    for name in truth:          # fixed order: the draws do not depend on dict contents
        v = np.asarray(truth[name], float)
        tau = preset.delay_s.get(name, 0.0)
        if tau:
            v = np.interp(t_s - tau, t_s, v)      # holds the first value before t = tau
            drawn["delay_s"][name] = float(tau)
        if name in preset.scale:
            lo, hi = preset.scale[name]
            k = float(erng.uniform(lo, hi))
            v = (1.0 + k) * v
            drawn["scale"][name] = k
        sb = preset.bias.get(name, 0.0)
        sn = preset.noise.get(name, 0.0)
        if sb:
            b = float(sb * erng.standard_normal())
            v = v + b
            drawn["bias"][name] = b
        if sn:
            v = v + sn * rng.standard_normal(v.shape)
        out[name] = v
    if errors is not None:
        errors.update(drawn)
    return out
