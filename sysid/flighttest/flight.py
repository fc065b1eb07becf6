"""Flying a campaign: trim, size the inputs, fly all manoeuvres in one batch, log them.

The whole campaign is one vectorised batch through :func:`f16_model.simulate.simulate`.
Input amplitudes not given by the campaign are sized per test point to meet the
thesis' Table 2.1 requirements (see :data:`sysid.flighttest.campaign.REQUIREMENTS`) by a few
batched secant iterations on short simulations; every manoeuvre records its achieved
peak response and whether the requirement was met.
"""

import sys
import zlib
from dataclasses import dataclass

import numpy as np
import pandas as pd

from f16_model import AircraftParams
from f16_model.actuators import DEFAULT_ACTUATORS
from f16_model.aero import HIFI_RANGE_DEG
from f16_model.errors import TrimError
from f16_model.manoeuvres import manoeuvre_duration_s, one_two_one, three_two_one_one
from f16_model.simulate import COMMAND_NAMES, simulate
from f16_model.state import SURFACES, ControlIndex, StateIndex
from f16_model.trim import trim
from f16_model.units import RAD2DEG

from ..errors import CampaignError, FlightLogError
from ..kinematics import accelerometer_reading
from .campaign import MANOEUVRE_TYPES, REQUIREMENTS
from .campaign_store import CampaignStore
from .flightlog import MEASURED_COLUMNS, TRUTH_PREFIX, FlightLog
from .sensors import DEFAULT_ACCEL_POS_FT, apply_sensors, sensor_preset

__all__ = ["fly_points", "fly_campaign", "logs_from_simulation", "point_rng", "flight_of",
           "jsbsim_plant_of", "SizingResult", "size_inputs",
           "requirement_met", "INPUT_START_S", "RESPONSE_WINDOW_S", "DEFAULT_BATCH_SIZE"]

#: Control array position of each surface a manoeuvre excites (f16_model.state).
_CONTROL_INDEX = {name: int(ControlIndex[name])
                  for name in ("elevator_deg", "aileron_deg", "rudder_deg")}
#: State array position of each response a manoeuvre's requirement is judged on.
_RESPONSE_INDEX = {"alpha": int(StateIndex.alpha_rad), "phi": int(StateIndex.phi_rad),
                   "beta": int(StateIndex.beta_rad)}
_S, _C = StateIndex, ControlIndex
_RATES = slice(int(StateIndex.p_rps), int(StateIndex.r_rps) + 1)
_FIRST_GUESS_DEG = {"short_period": 1.0, "bank_to_bank": 3.0, "dutch_roll": 3.0}
#: In sizing runs the input starts this long after the (trimmed) start.
INPUT_START_S = 0.5
#: The response requirement is judged from the input start to this long after its end
#: (the thesis: the bank angle is reached "in 1 second"; later drift, e.g. the spiral
#: mode at low speed, is not part of the manoeuvre).
RESPONSE_WINDOW_S = 3.0


def point_rng(seed, name):
    """The random generator of one test point: depends on the seed and the name only,
    so a resumed or re-ordered campaign draws the same noise."""
    return np.random.default_rng([int(seed), zlib.crc32(name.encode())])


def _input_shape(point, t_s, amplitude, start_s):
    shape = MANOEUVRE_TYPES[point.manoeuvre][1]
    fn = three_two_one_one if shape == "3211" else one_two_one
    return fn(t_s, amplitude, point.pulse_width_s, start_s=start_s)


def _commands(points, tr, amplitudes, t_s, start_s):
    cmd = np.repeat(tr.controls.to_array()[:, None, :len(COMMAND_NAMES)], t_s.size, axis=1)
    for i, p in enumerate(points):
        cmd[i, :, _CONTROL_INDEX[p.control]] += _input_shape(p, t_s, amplitudes[i], start_s)
    return cmd


def _input_duration_s(point):
    return manoeuvre_duration_s(MANOEUVRE_TYPES[point.manoeuvre][1], point.pulse_width_s)


def _peak_response_deg(points, sim, trim_x, start_s):
    """Peak excursion from trim of each manoeuvre's response (deg), measured from the
    input start to :data:`RESPONSE_WINDOW_S` after the input ends."""
    idx = np.array([_RESPONSE_INDEX[MANOEUVRE_TYPES[p.manoeuvre][2]] for p in points])
    rows = np.arange(len(points))
    resp = np.abs(sim.x[rows, :, idx] - trim_x[rows, idx][:, None])
    end = np.array([start_s + _input_duration_s(p) + RESPONSE_WINDOW_S for p in points])
    inside = (sim.t_s[None, :] >= start_s) & (sim.t_s[None, :] <= end[:, None] + 1e-9)
    return np.where(inside, resp, 0.0).max(axis=1) * RAD2DEG


def requirement_met(point, peak_deg):
    """(met, desired) for a manoeuvre's achieved peak response (deg)."""
    req = REQUIREMENTS[point.manoeuvre]
    if point.manoeuvre == "short_period":
        lo, hi = req["acceptable_deg"]
        dlo, dhi = req["desired_deg"]
        return bool(lo <= peak_deg <= hi), bool(dlo <= peak_deg <= dhi)
    ok = abs(peak_deg - point.target) <= req["band"] * point.target
    return bool(ok), bool(ok)


def _aim(point):
    return REQUIREMENTS["short_period"]["aim_deg"] if point.manoeuvre == "short_period" \
        else point.target


@dataclass(frozen=True)
class SizingResult:
    """Sized amplitudes (deg) and the peak responses of the last sizing run (deg)."""

    amplitude_deg: np.ndarray
    peak_deg: np.ndarray


def size_inputs(points, tr, fidelity, params, iterations=6, dt_s=0.01):
    """Batched secant search of the input amplitude that meets each point's target.

    Each iteration simulates every point for the input length plus
    :data:`RESPONSE_WINDOW_S` with the current amplitude (tables clamped). Amplitudes are
    limited to the surface travel left by the trim deflection. Points with a given
    amplitude keep it.
    """
    dur = max(_input_duration_s(p) for p in points)
    t = np.arange(int(round((INPUT_START_S + dur + RESPONSE_WINDOW_S) / dt_s)) + 1) * dt_s
    aim = np.array([_aim(p) for p in points])
    fixed = np.array([p.amplitude is not None for p in points])
    lims = DEFAULT_ACTUATORS.as_arrays()[1]
    trim_u = tr.controls.to_array()
    # the actuator limits are listed per surface, from the elevator on
    travel = np.array([lims[_CONTROL_INDEX[p.control] - SURFACES.start]
                       - abs(trim_u[i, _CONTROL_INDEX[p.control]]) for i, p in enumerate(points)])
    amp = np.array([p.amplitude if p.amplitude is not None else _FIRST_GUESS_DEG[p.manoeuvre]
                    for p in points], float)
    x0 = tr.state.to_array()
    prev_a = prev_y = None
    peak = None
    for _ in range(iterations):
        sim = simulate(x0, _commands(points, tr, amp, t, INPUT_START_S), dt_s=dt_s,
                       params=params, fidelity=fidelity, out_of_range="clamp")
        peak = _peak_response_deg(points, sim, x0, INPUT_START_S)
        if prev_a is None:
            new = amp * aim / np.maximum(peak, 1e-6)
        else:
            slope = (peak - prev_y) / np.where(amp != prev_a, amp - prev_a, 1.0)
            new = np.where((amp != prev_a) & (slope > 0), amp + (aim - peak) / np.where(
                slope > 0, slope, 1.0), amp * aim / np.maximum(peak, 1e-6))
        prev_a, prev_y = amp, peak
        new = np.clip(new, 0.05, np.maximum(travel, 0.05))
        amp = np.where(fixed, amp, new)
    return SizingResult(amp, peak)


def fly_points(points, campaign, fidelity="hifi", sensors="ideal", seed=0, params=None,
               accel_pos_ft=DEFAULT_ACCEL_POS_FT, progress=False, prepared=None):
    """Trim, size and fly test points as one batch; return one :class:`FlightLog` each.

    Parameters
    ----------
    points : sequence of TestPoint
    campaign : Campaign
        Record settings (hold, length, log rate, RK4 substeps).
    fidelity : {'hifi', 'lofi'}
    sensors : str or SensorPreset
    seed : int
        With the test-point name, fixes every random draw of a record.
    params : AircraftParams, optional
    accel_pos_ft : (3,) accelerometer position relative to the c.g. (ft, body axes)
    progress : bool or callable
        Progress of the main simulation (as for :func:`f16_model.simulate.simulate`).
    prepared : callable, optional
        Returns the trims and sized inputs of exactly these points; :func:`fly_campaign`
        uses it to trim and size every pending point in one batch and then fly them in
        chunks. ``None``: trim and size here.
    """
    points = list(points)
    if not points:
        return []
    if campaign.plant != "f16":
        return _fly_jsbsim(points, campaign, fidelity, sensors, seed, accel_pos_ft)
    params = AircraftParams() if params is None else params
    prepared = _prepare(points, campaign, fidelity, params) if prepared is None \
        else prepared()
    return _fly_prepared(points, campaign, prepared, fidelity, sensors, seed, params,
                         accel_pos_ft, progress)


@dataclass(frozen=True)
class _Prepared:
    """Trims and sized amplitudes of a list of test points (row i: point i)."""

    state: object
    controls: object
    amplitude_deg: np.ndarray

    def rows(self, start, stop):
        return _Prepared(self.state[start:stop], self.controls[start:stop],
                         self.amplitude_deg[start:stop])


def _prepare(points, campaign, fidelity, params):
    """Trim every point and size its input, in one batch (every row independent)."""
    mach = np.array([p.mach for p in points])
    alt = np.array([p.alt_ft for p in points])
    try:
        tr = trim(mach=mach, alt_ft=alt, params=params, fidelity=fidelity)
    except TrimError as err:
        names = [points[i].name for i in err.failed]
        raise CampaignError(f"test point(s) {names} cannot be trimmed: {err}") from None
    sizing = size_inputs(points, tr, fidelity, params, dt_s=1.0 / campaign.log_rate_hz)
    return _Prepared(tr.state, tr.controls, sizing.amplitude_deg)


def _fly_prepared(points, campaign, tr, fidelity, sensors, seed, params, accel_pos_ft,
                  progress):
    """Fly prepared points (:func:`_prepare`) as one batch and log them."""
    preset = sensor_preset(sensors)
    dt = 1.0 / campaign.log_rate_hz
    t = np.arange(int(round(campaign.record_s / dt)) + 1) * dt
    sim = simulate(tr.state, _commands(points, tr, tr.amplitude_deg, t, campaign.hold_s),
                   dt_s=dt, substeps=campaign.substeps, params=params, fidelity=fidelity,
                   out_of_range="clamp", progress=progress)
    peak = _peak_response_deg(points, sim, tr.state.to_array(), campaign.hold_s)
    (a_lo, a_hi), (_, b_hi), (_, e_hi) = (HIFI_RANGE_DEG[k] for k in
                                          ("alpha_deg", "beta_deg", "elevator_deg"))
    metas = []
    for i, p in enumerate(points):
        x, u = sim.x[i], sim.u[i]
        met, desired = requirement_met(p, float(peak[i]))
        # The flight was clamped at the table edges somewhere (hi-fi only).
        alpha_deg = x[:, _S.alpha_rad] * RAD2DEG
        ranges_left = fidelity == "hifi" and bool(
            (alpha_deg < a_lo).any() or (alpha_deg > a_hi).any()
            or (np.abs(x[:, _S.beta_rad] * RAD2DEG) > b_hi).any()
            or (np.abs(u[:, _C.elevator_deg]) > e_hi).any())
        meta = {
            "campaign": campaign.name, "test_point": p.name, "manoeuvre": p.manoeuvre,
            "region": p.region, "role": p.role, "mach": p.mach, "alt_ft": p.alt_ft,
            "target_deg": p.target, "pulse_width_s": p.pulse_width_s,
            "amplitude_deg": float(tr.amplitude_deg[i]),
            "amplitude_sized": p.amplitude is None,
            "control": p.control, "peak_response_deg": float(peak[i]),
            "requirement_met": met, "requirement_desired": desired,
            "left_tables": ranges_left,
            "fidelity": fidelity, "seed": int(seed), "hold_s": campaign.hold_s,
            "trim": {k: float(v) for k, v in zip(
                ("thrust_lbf", "elevator_deg", "aileron_deg", "rudder_deg", "lef_deg"),
                tr.controls.to_array()[i])} | {
                "alpha_rad": float(tr.state.alpha_rad[i]), "phi_rad": float(tr.state.phi_rad[i]),
                "vt_fps": float(tr.state.vt_fps[i])},
        }
        if preset.per_flight:
            meta["flight"] = flight_of(p)
        metas.append(meta)
    # Per-flight errors: a fresh generator of the flight for each of its records.
    erngs = [point_rng(seed, flight_of(p)) for p in points] if preset.per_flight else None
    return logs_from_simulation(sim, params, preset,
                                [point_rng(seed, p.name) for p in points], accel_pos_ft, metas,
                                erngs)


def logs_from_simulation(sim, params, sensors, rngs, accel_pos_ft=DEFAULT_ACCEL_POS_FT,
                         metas=None, error_rngs=None):
    """One :class:`FlightLog` per flight of a simulation, through a sensor model.

    Parameters
    ----------
    sim : SimResult
        A batch of B flights from :func:`f16_model.simulate.simulate`.
    params : AircraftParams
        The parameters it was flown with (per-flight array fields allowed).
    sensors : str or SensorPreset
    rngs : sequence of numpy.random.Generator, length B
        The source of every sensor-error draw of each record, used in flight order (the
        same generator may be given for several flights).
    accel_pos_ft : (3,) accelerometer position relative to the c.g. (ft, body axes)
    metas : sequence of dict, optional
        Extra metadata per flight; the geometry, sensor and thrust-line entries are added.
    error_rngs : sequence of numpy.random.Generator, optional
        Sources of the bias and scale-factor draws per record (``per_flight`` presets:
        equal generators for the records of one flight); by default ``rngs``.
    """
    preset = sensor_preset(sensors)
    nb = sim.x.shape[0]
    metas = [{}] * nb if metas is None else list(metas)
    # Mass block per flight (any AircraftParams field may be a per-flight array).
    pf = params.broadcast_flat((nb,))
    mass_block = {c: np.broadcast_to(pf[k], (nb,)) for c, k in (
        ("mass_slug", "mass_slug"), ("ixx_slugft2", "jx_slugft2"), ("iyy_slugft2", "jy_slugft2"),
        ("izz_slugft2", "jz_slugft2"), ("ixz_slugft2", "jxz_slugft2"), ("xcg_cbar", "xcg"))}
    geometry = {
        "s_ft2": float(params.s_ft2), "b_ft": float(params.b_ft),
        "cbar_ft": float(params.cbar_ft), "xcg_ref_cbar": float(params.xcg_ref),
        "accel_pos_ft": [float(v) for v in accel_pos_ft],
        "thrust_pos_ft": [0.0, 0.0, 0.0], "thrust_dir": [1.0, 0.0, 0.0],
        "heng_slugft2ps": float(params.heng_slugft2ps)}
    erngs = [None] * nb if error_rngs is None else list(error_rngs)
    return [_log(sim, i, preset, rng, accel_pos_ft,
                 {c: float(v[i]) for c, v in mass_block.items()}, dict(meta) | geometry, erng)
            for i, (rng, meta, erng) in enumerate(zip(rngs, metas, erngs))]


#: A JSBSim manoeuvre's first guess of its input amplitude (normalised command).
_FIRST_GUESS_NORM = {"short_period": 0.05, "bank_to_bank": 0.1, "dutch_roll": 0.1}


def jsbsim_plant_of(campaign, accel_pos_ft=None):
    """The :class:`~sysid.flighttest.jsbsim_plant.JSBSimPlant` a campaign names."""
    from .jsbsim_plant import JSBSimPlant

    kw = {k: getattr(campaign, k) for k in ("latitude_deg", "longitude_deg", "heading_deg",
                                            "input_lag_s", "fcs")
          if getattr(campaign, k) is not None}
    if campaign.fcs_bypass is not None:
        kw["fcs_bypass"] = tuple(campaign.fcs_bypass.items())
    if accel_pos_ft is not None:
        kw["accel_pos_ft"] = tuple(float(v) for v in accel_pos_ft)
    return JSBSimPlant(campaign.plant.removeprefix("jsbsim:"),
                       dt_s=1.0 / (campaign.log_rate_hz * campaign.substeps), **kw)


def _jsbsim_peak_deg(point, log, start_s):
    """Peak excursion from trim of a JSBSim record's response (deg), as
    :func:`_peak_response_deg` judges it."""
    col = {"alpha": "alpha_rad", "phi": "phi_rad", "beta": "beta_rad"}[
        MANOEUVRE_TYPES[point.manoeuvre][2]]
    t = log.data["t_s"].to_numpy()
    v = log.data[TRUTH_PREFIX + col].to_numpy()
    window = (t >= start_s) & (t <= start_s + _input_duration_s(point) + RESPONSE_WINDOW_S)
    return float(np.max(np.abs(v[window] - v[0])) * RAD2DEG)


def _size_jsbsim(plant, point, dt_s, iterations=6):
    """``(amplitude, peak_deg)``: the secant search of :func:`size_inputs` for one
    JSBSim point, on its normalised command (at most 0.9 of the travel)."""
    from .jsbsim_plant import fly_record

    t = np.arange(int(round((INPUT_START_S + _input_duration_s(point) + RESPONSE_WINDOW_S)
                            / dt_s)) + 1) * dt_s
    control = point.control.removesuffix("_deg")
    amp = point.amplitude if point.amplitude is not None else _FIRST_GUESS_NORM[point.manoeuvre]
    aim, prev = _aim(point), None
    peak = None
    for _ in range(1 if point.amplitude is not None else iterations):
        log = fly_record(plant, point.mach, point.alt_ft, t,
                         {control: _input_shape(point, t, amp, INPUT_START_S)})
        peak = _jsbsim_peak_deg(point, log, INPUT_START_S)
        if point.amplitude is not None:
            break
        if prev is not None and amp != prev[0] and peak > prev[1]:
            new = amp + (aim - peak) * (amp - prev[0]) / (peak - prev[1])
        else:
            new = amp * aim / max(peak, 1e-6)
        prev = (amp, peak)
        amp = float(np.clip(new, 1e-3, 0.9))
    return amp, peak


def _fly_jsbsim(points, campaign, fidelity, sensors, seed, accel_pos_ft):
    """:func:`fly_points` on a JSBSim plant: each point trimmed by JSBSim, its input
    sized and flown, one at a time (JSBSim flies one aircraft per instance; each flight
    loads it afresh, so that a record depends on its own point only), then through the
    sensor model as the F-16's. ``fidelity`` is recorded, not used (the F-16 tables')."""
    from .jsbsim_plant import fly_record

    plant = jsbsim_plant_of(campaign, accel_pos_ft)
    preset = sensor_preset(sensors)
    dt = 1.0 / campaign.log_rate_hz
    t = np.arange(int(round(campaign.record_s / dt)) + 1) * dt
    logs = []
    for p in points:
        amp, _ = _size_jsbsim(plant, p, dt)
        control = p.control.removesuffix("_deg")
        rec = fly_record(plant, p.mach, p.alt_ft, t,
                         {control: _input_shape(p, t, amp, campaign.hold_s)}, name=p.name)
        peak = _jsbsim_peak_deg(p, rec, campaign.hold_s)
        met, desired = requirement_met(p, peak)
        d = rec.data.copy()
        true = {k: d[TRUTH_PREFIX + k].to_numpy() for k in MEASURED_COLUMNS if k != "t_s"}
        drawn = {}
        erng = point_rng(seed, flight_of(p)) if preset.per_flight else None
        meas = apply_sensors(true, preset, point_rng(seed, p.name), t, errors=drawn,
                             error_rng=erng)
        for k, v in meas.items():
            d[k] = v
        # An aircraft without a leading-edge flap has no sensor of it: its log carries
        # the plant's 0, unmeasured (a converted real log would too), which the feature
        # sets then read as absent (sysid.identification.features.absent_surfaces).
        if rec.meta.get("lef_property") is None:
            d["lef_deg"] = d[TRUTH_PREFIX + "lef_deg"]
        meta = dict(rec.meta)
        meta.update({
            "campaign": campaign.name, "test_point": p.name, "manoeuvre": p.manoeuvre,
            "region": p.region, "role": p.role, "target_deg": p.target,
            "pulse_width_s": p.pulse_width_s, "amplitude_norm": amp,
            "amplitude_sized": p.amplitude is None, "control": p.control,
            "peak_response_deg": peak, "requirement_met": met, "requirement_desired": desired,
            "left_tables": False, "fidelity": fidelity, "seed": int(seed),
            "hold_s": campaign.hold_s, "sensor_preset": preset.name, "sensor_errors": drawn})
        if campaign.aero_effects:
            meta["aero_effects"] = list(campaign.aero_effects)
        if preset.per_flight:
            meta["flight"] = flight_of(p)
        logs.append(FlightLog(d, meta))
    return logs


def flight_of(point):
    """The flight (sortie) a campaign test point is flown in: one per altitude, so that
    each flight holds longitudinal and lateral manoeuvres at several Mach numbers."""
    return f"flight_h{point.alt_ft / 1000:g}k"


def _log(sim, i, preset, rng, accel_pos_ft, mass, meta, error_rng=None):
    t = np.asarray(sim.t_s, float)
    x, u, xd = sim.x[i], sim.u[i], sim.xdot[i]
    a_cg = np.stack([sim.outputs[k][i] for k in ("ax_fps2", "ay_fps2", "az_fps2")], -1)
    a_s = accelerometer_reading(a_cg, x[:, _RATES], xd[:, _RATES], accel_pos_ft)

    def st(*names):
        return {n: x[:, StateIndex[n]] for n in names}

    # (the order of the keys is the order of the log's columns)
    true = {
        **st("alpha_rad", "beta_rad", "vt_fps"),
        "mach": sim.outputs["mach"][i], **st("alt_ft"),
        "qbar_psf": sim.outputs["qbar_psf"][i],
        **st("phi_rad", "theta_rad", "psi_rad", "p_rps", "q_rps", "r_rps"),
        "ax_fps2": a_s[:, 0], "ay_fps2": a_s[:, 1], "az_fps2": a_s[:, 2],
        **{n: u[:, ControlIndex[n]] for n in ("elevator_deg", "aileron_deg", "rudder_deg",
                                               "lef_deg", "thrust_lbf")},
    }
    drawn = {}
    meas = apply_sensors(true, preset, rng, t, errors=drawn, error_rng=error_rng)
    cols = {"t_s": t}
    cols.update({k: meas[k] for k in MEASURED_COLUMNS if k != "t_s"})
    cols.update({c: np.full(t.size, v) for c, v in mass.items()})
    truth = dict(true)
    truth.update({
        "ax_cg_fps2": a_cg[:, 0], "ay_cg_fps2": a_cg[:, 1], "az_cg_fps2": a_cg[:, 2],
        "pdot_rps2": xd[:, _S.p_rps], "qdot_rps2": xd[:, _S.q_rps],
        "rdot_rps2": xd[:, _S.r_rps],
        **{n.replace("_deg", "_cmd_deg"): sim.u_cmd[i, :, ControlIndex[n]]
           for n in ("elevator_deg", "aileron_deg", "rudder_deg", "lef_deg")},
    })
    for name in ("cx", "cy", "cz", "cl", "cm", "cn", "cm_ref", "cn_ref"):
        truth[name] = getattr(sim.coefficients, name)[i]
    truth["cl_ref"] = truth["cl"]     # the reference point lies on the x axis
    cols.update({TRUTH_PREFIX + k: v for k, v in truth.items()})
    meta.update({"sensor_preset": preset.name, "sensor_errors": drawn,
                 "dt_s": float(t[1] - t[0]) if t.size > 1 else 0.0})
    return FlightLog(pd.DataFrame(cols), meta)


#: Manoeuvres :func:`fly_campaign` flies and saves at a time into a campaign folder by
#: default (``batch_size=None``): an interruption loses at most this many. The measured
#: choice of ``benchmarks/bench_fly_chunks.py`` (Notes of :func:`fly_campaign`): the
#: ``thesis`` preset is saved in two chunks at 86 % of the single batch's speed.
DEFAULT_BATCH_SIZE = 64


def _plural(n, noun):
    return f"{n} {noun}{'s' * (n != 1)}"


def fly_campaign(campaign, folder=None, fidelity="hifi", sensors="ideal", seed=0,
                 params=None, accel_pos_ft=DEFAULT_ACCEL_POS_FT, progress=False,
                 batch_size=None):
    """Fly a campaign, optionally into a resumable campaign folder.

    Parameters
    ----------
    campaign : Campaign
    folder : str or path-like, optional
        ``None``: fly every test point in one batch and return the logs. Otherwise a
        campaign folder (:class:`~sysid.flighttest.campaign_store.CampaignStore`): only the
        test points not done yet are flown, in chunks of ``batch_size``, each chunk saved
        as soon as it is flown, and the logs are read back from the folder.
    fidelity, sensors, seed, params, accel_pos_ft
        As for :func:`fly_points`. With a folder, they must match the
        folder's settings, and ``params`` must have scalar fields.
    progress : bool
        False (default): silent. True: on stderr, a summary of what is done and left
        (with a folder), then per chunk a stage line before it is trimmed and its inputs
        sized, a bar (plain lines when stderr is not a terminal) while it is flown, and
        a line when it is saved (:mod:`sysid.progress`).
    batch_size : int, 'all' or None
        With a folder: fly and save the missing points in chunks of this many, so that
        an interruption loses at most one chunk. ``None`` (default):
        :data:`DEFAULT_BATCH_SIZE` (128, so the ``quick`` and ``thesis`` presets fly in
        one batch); ``'all'``: every missing point in one batch, however many. Without a
        folder everything is one batch and ``batch_size`` is not used.

    Returns
    -------
    list of FlightLog
        One per test point, in campaign order. The logs do not depend on the chunking
        (every random draw depends on the seed and the test-point name only):
        ``bench_fly_chunks.py`` checks them bit for bit.

    Raises
    ------
    FlightLogError
        The folder holds another campaign or other settings, or a bad ``batch_size``.
    CampaignError
        A test point cannot be trimmed.

    Notes
    -----
    All pending points are trimmed and their inputs sized in one batch first (about
    12 s for the 128 ``thesis`` manoeuvres, 8 s for 32 of them: that phase costs nearly
    the same whatever the batch), then flown and saved chunk by chunk; only the main
    simulation's time loop is paid again per chunk. ``python
    benchmarks/bench_fly_chunks.py`` flies the ``thesis`` preset (128 manoeuvres, hi-fi,
    ``flight_test`` sensors, seed 0) into a fresh folder per chunk size (2-core machine;
    the single batch flown again at the end drifted +10 % and +7 % in the two runs):

    =========  ======  ================  ================
    chunk      chunks  run 1: s (ratio)  run 2: s (ratio)
    =========  ======  ================  ================
    all (128)  1       20.1 (1.00)       20.9 (1.00)
    64         2       23.3 (1.16)       24.3 (1.16)
    32         4       31.1 (1.55)
    16         8       45.1 (2.25)
    =========  ======  ================  ================

    That is about 3 s per extra chunk. The default, 64, keeps 86 % of the single batch's
    speed and saves the ``thesis`` preset halfway; 32 would cost half as much again.
    Before the trim and sizing were shared, every chunk paid 9 to 12 s (64: 1.38-1.51).
    """
    import time

    from ..progress import Progress, say

    kw = dict(fidelity=fidelity, sensors=sensors, seed=seed, params=params,
              accel_pos_ft=accel_pos_ft)

    def fly_chunk(points, label, prepared=None):
        """``fly_points`` on one chunk; with ``progress``, its bar."""
        if not progress:
            return fly_points(points, campaign, progress=False, prepared=prepared, **kw)
        n = len(points)
        bar = None

        def step(k, total):          # simulate's callback: the trim and sizing are over
            nonlocal bar
            if bar is None:
                bar = Progress(total, f"{label}flying {n} manoeuvre{'s' * (n != 1)}",
                               unit="step", stream=sys.stderr, plain_every=0.5,
                               leave=False)
            bar.update(k - bar.n)

        try:
            return fly_points(points, campaign, progress=step, prepared=prepared, **kw)
        finally:
            if bar is not None:
                bar.close()

    if folder is None:
        say(f"trimming {_plural(len(campaign.points), 'test point')} and sizing their "
            "inputs", progress, stream=sys.stderr)
        return fly_chunk(list(campaign.points), "")
    one_batch = isinstance(batch_size, str) and batch_size == "all"
    if not (batch_size is None or one_batch or (
            isinstance(batch_size, (int, np.integer)) and not isinstance(batch_size, bool)
            and batch_size >= 1)):
        shown = (f"{batch_size:g}" if isinstance(batch_size, (float, np.floating))
                 else repr(batch_size))
        raise FlightLogError(f"batch_size must be a positive integer, 'all' or None, got "
                             f"{shown}.")
    store = CampaignStore.open(folder, campaign, fidelity=fidelity, sensors=sensors,
                               seed=seed, accel_pos_ft=accel_pos_ft, params=params)
    done = store.done()
    todo = [p for p in campaign.points if p.name not in done]
    total = len(campaign.points)
    say(f"{total - len(todo)} of {total} manoeuvres already done, flying {len(todo)}",
        progress, stream=sys.stderr)
    size = (DEFAULT_BATCH_SIZE if batch_size is None
            else max(len(todo), 1) if one_batch else int(batch_size))
    starts = list(range(0, len(todo), size))
    n_done, t0 = total - len(todo), time.perf_counter()
    every = {}

    def rows(start):
        def get():
            # Trim and size every pending point once: that phase costs nearly the same
            # for 32 points as for 128, so it is never repeated per chunk.
            if "all" not in every:
                say(f"trimming {_plural(len(todo), 'test point')} and sizing their "
                    "inputs", progress, stream=sys.stderr)
                every["all"] = _prepare(todo, campaign, fidelity,
                                        AircraftParams() if params is None else params)
            return every["all"].rows(start, start + size)
        return get

    for k, start in enumerate(starts, 1):
        chunk = todo[start:start + size]
        label = f"chunk {k}/{len(starts)}: " if len(starts) > 1 else ""
        for log in fly_chunk(chunk, label, rows(start)):
            store.save(log)
        n_done += len(chunk)
        say(f"{label}saved {len(chunk)} manoeuvre{'s' * (len(chunk) != 1)} ({n_done} of "
            f"{total} done, {time.perf_counter() - t0:.1f} s)", progress, stream=sys.stderr)
    return store.load_all()
