"""A JSBSim aircraft as a plant: trim at a point, fly control inputs, log the schema.

JSBSim (``pip install jsbsim``, an optional extra: ``pip install -e '.[jsbsim]'``) bundles
about 60 aircraft (c172p, f16, 737, ...). It flies a rotating WGS-84 Earth, as the real
world does, so its logs carry what a real log carries (``docs/flight-log.md``): the
latitude and the local gravity in ``meta``, gyros that read the body's inertial rate,
per-sample mass and the full inertia tensor, and the propulsion's forces and moments.

The log, in the project's units and axes (body x forward, y right, z down; positions
from the c.g. in ft; JSBSim's structural frame is x aft, y right, z up, in inches):

* measured channels: air data and attitude from JSBSim; ``p_rps, q_rps, r_rps`` its
  inertial body rates (``velocities/pi-rad_sec``...); the specific force at the
  accelerometer (``JSBSimPlant.accel_pos_ft``) from JSBSim's non-gravitational forces
  over the mass, moved by the rigid-body lever arm of the inertial rates
  (:func:`sysid.kinematics.accelerometer_reading`); surfaces in the schema's signs
  (``aileron_deg`` positive rolls left, ``rudder_deg`` positive yaws left, ``elevator_deg``
  trailing edge down); ``lef_deg`` the leading-edge flap that the aircraft's FCS
  schedules (``fcs/lef-pos-rad``, JSBSim's F-16), else 0 (the aircraft has none);
* the mass block, with ``ixy_slugft2`` and ``iyz_slugft2``, and the propulsion block
  ``prop_fx_lbf``... ``prop_n_ftlbf`` (the engines' forces and moments about the c.g.,
  gyroscopic and torque terms included), which the preprocessing subtracts in place of
  the thrust line (``thrust_lbf`` is still logged, as a channel);
* truth: every channel, the specific force at the c.g., JSBSim's inertial angular
  accelerations, the commands, and the total aerodynamic coefficients from JSBSim's
  aerodynamic forces and moments about the c.g. (``true_cx``... ``true_cn``), with the
  reference-point moments by the project's transfer (``xcg_ref_cbar`` 0.25: the JSBSim
  aerodynamic reference point's station taken as the quarter chord).

Functions here return data and raise :class:`~sysid.errors.CampaignError`; they print
nothing.
"""

import functools
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..earth import WGS84, body_from_ned
from ..errors import CampaignError
from ..kinematics import accelerometer_reading
from .flightlog import TRUTH_PREFIX, FlightLog
from .jsbsim_fcs import bypass_fcs

__all__ = ["JSBSimPlant", "COMMANDS", "FCS_MODES", "jsbsim_available", "trim_point",
           "fly_record", "shaped_inputs"]

#: Control channels a record's inputs may drive: the schema's surface -> JSBSim command
#: (normalised, -1..1) and the sign that turns a positive command into the schema's
#: positive deflection.
COMMANDS = {"elevator": ("fcs/elevator-cmd-norm", 1.0),
            "aileron": ("fcs/aileron-cmd-norm", -1.0),
            "rudder": ("fcs/rudder-cmd-norm", 1.0)}

#: What a JSBSim plant does with the aircraft's flight control system.
FCS_MODES = ("kept", "bypassed")

_IN2FT = 1.0 / 12.0
_INTEGRATORS = ("simulation/integrator/rate/rotational",
                "simulation/integrator/rate/translational",
                "simulation/integrator/position/rotational",
                "simulation/integrator/position/translational")
_ADAMS_BASHFORTH_4 = 5                    # FGPropagate::eIntegrateType
# The body accelerations a trim may leave (translational ft/s^2, rotational rad/s^2),
# checked after JSBSim's full trim (FGTrim mode 1) and reported with it.
_TRIM_TOL = {"udot": 1e-3, "vdot": 1e-3, "wdot": 1e-3, "pdot": 1e-4, "qdot": 1e-4,
             "rdot": 1e-4}


def jsbsim_available():
    """True when the optional ``jsbsim`` package imports."""
    try:
        import jsbsim  # noqa: F401
    except ImportError:
        return False
    return True


def _jsbsim():
    try:
        import jsbsim
    except ImportError:
        raise CampaignError("the JSBSim plant needs the jsbsim package: pip install -e "
                            "'.[jsbsim]' (or pip install jsbsim).") from None
    return jsbsim


@dataclass(frozen=True)
class JSBSimPlant:
    """A JSBSim aircraft flown as a campaign's plant.

    Parameters
    ----------
    aircraft : str
        A model JSBSim bundles (``c172p``, ``f16``, ...) or one under ``root``.
    fcs : {'kept', 'bypassed'}
        The aircraft's flight control system. ``kept``: the inputs are its pilot
        commands, and the surfaces follow the FCS, augmentation included.
        ``bypassed``: the components of ``fcs_bypass`` read the pilot's commands in
        place of their inputs, so the surfaces follow the inputs through what lies
        downstream of them (actuators, scaling, mixing) and no feedback of the
        aircraft's response (:mod:`sysid.flighttest.jsbsim_fcs`).
    fcs_bypass : tuple of (str, str)
        With ``fcs='bypassed'``: ``(component property, control)`` pairs, the
        components to bypass and the control whose command each reads (``elevator``,
        ``aileron``, ``rudder``), or ``'off'`` for a component to disconnect. Empty:
        those writing JSBSim's standard surface positions
        (:func:`~sysid.flighttest.jsbsim_fcs.default_bypass`).
    latitude_deg, longitude_deg : float
        Geodetic position of every record's start (deg).
    heading_deg : float
        True heading at the start (deg).
    accel_pos_ft : tuple of float
        The accelerometer's position from the c.g., body axes (ft).
    dt_s : float
        JSBSim's integration step (s); a log's rate is a whole multiple of it.
    input_lag_s : float
        The time constant (s) of the input shaping: each command offset passes twice
        through a first-order lag of it (a critically damped second-order response,
        10-90 % rise in 3.4 ``input_lag_s``), the pilot's and the actuator's, which
        JSBSim's light aircraft do not model; 0 for none. Default 0.12 s: with it the
        coefficients reconstructed with the default differentiator are within 2e-4 RMS
        of the truth on every record of ``campaigns/jsbsim_c172p.toml`` (Cm, the worst,
        1.6e-4 on its worst record; 0.1 s gives 2.2e-4 there, a step input about 1e-2;
        ``docs/jsbsim.md``).
    root : str or None
        JSBSim's root folder (aircraft, engine, systems); default the package's own.
    """

    aircraft: str
    fcs: str = "kept"
    fcs_bypass: tuple = ()
    latitude_deg: float = 45.0
    longitude_deg: float = 0.0
    heading_deg: float = 0.0
    accel_pos_ft: tuple = (1.0, 0.0, -0.5)
    dt_s: float = 0.01
    input_lag_s: float = 0.12
    root: str = field(default=None)

    def __post_init__(self):
        if self.fcs not in FCS_MODES:
            raise CampaignError(f"JSBSim plant: fcs must be one of {FCS_MODES} (the "
                                f"aircraft's own control system, or bypassed), got "
                                f"{self.fcs!r}.")
        pairs = tuple(tuple(p) for p in self.fcs_bypass)
        if any(len(p) != 2 or not all(isinstance(x, str) for x in p) for p in pairs):
            raise CampaignError("JSBSim plant: fcs_bypass must be (component, control) "
                                f"pairs of strings, got {self.fcs_bypass!r}.")
        if pairs and self.fcs != "bypassed":
            raise CampaignError("JSBSim plant: fcs_bypass names components to bypass; it "
                                "needs fcs = 'bypassed'.")
        object.__setattr__(self, "fcs_bypass", pairs)
        if not -90.0 <= float(self.latitude_deg) <= 90.0:
            raise CampaignError(f"JSBSim plant: latitude_deg must be in [-90, 90], got "
                                f"{self.latitude_deg!r}.")
        if np.shape(self.accel_pos_ft) != (3,):
            raise CampaignError("JSBSim plant: accel_pos_ft must be 3 numbers (ft).")
        if not 0.0 < float(self.dt_s) <= 0.05:
            raise CampaignError(f"JSBSim plant: dt_s must be in (0, 0.05] s, got "
                                f"{self.dt_s!r}.")
        if not 0.0 <= float(self.input_lag_s) <= 1.0:
            raise CampaignError(f"JSBSim plant: input_lag_s must be in [0, 1] s, got "
                                f"{self.input_lag_s!r}.")

    @property
    def name(self):
        """``'jsbsim:<aircraft>'``, as a campaign and a report name the plant."""
        return f"jsbsim:{self.aircraft}"


def _aircraft_dir(jsbsim, plant):
    root = plant.root or jsbsim.get_default_root_dir()
    return Path(root), Path(root) / "aircraft" / plant.aircraft


@functools.lru_cache(maxsize=16)
def _bypassed_definition(root, aircraft, bypass):
    """The bypassed aircraft file's text, its changed system files and the bypass
    applied, for :func:`_load` (cached: every flight loads the aircraft afresh)."""
    folder = Path(root) / "aircraft" / aircraft
    path = folder / f"{aircraft}.xml"
    try:
        text = path.read_text()
    except OSError as err:
        raise CampaignError(f"JSBSim plant: cannot read the aircraft file {path}: {err}") \
            from None
    systems = {}
    for file in re.findall(r'<system\s+file="([^"]+)"', text):
        for cand in (folder / "Systems" / file, folder / "Systems" / f"{file}.xml",
                     Path(root) / "systems" / file, Path(root) / "systems" / f"{file}.xml"):
            if cand.is_file():
                systems[file] = cand.read_text()
                break
    return bypass_fcs(text, dict(bypass) if bypass else None, systems)


def _bypass_applied(plant):
    """``{component: control}``: the bypass a bypassed plant's definition applies."""
    root = _aircraft_dir(_jsbsim(), plant)[0]
    return dict(_bypassed_definition(str(root), plant.aircraft, plant.fcs_bypass)[2])


def _load_bypassed(fdm, plant):
    """Load the aircraft with its FCS bypassed: the rewritten definition in a temporary
    aircraft folder beside links to the original's other files."""
    jsbsim = _jsbsim()
    root, folder = _aircraft_dir(jsbsim, plant)
    text, systems, _ = _bypassed_definition(str(root), plant.aircraft, plant.fcs_bypass)
    with tempfile.TemporaryDirectory(prefix="sysid_jsbsim_") as tmp:
        dst = Path(tmp) / plant.aircraft
        dst.mkdir()
        for entry in folder.iterdir():
            if entry.name == f"{plant.aircraft}.xml" or (entry.name == "Systems" and systems):
                continue
            (dst / entry.name).symlink_to(entry)
        (dst / f"{plant.aircraft}.xml").write_text(text)
        if systems:
            (dst / "Systems").mkdir()
            if (folder / "Systems").is_dir():
                for entry in (folder / "Systems").iterdir():
                    (dst / "Systems" / entry.name).symlink_to(entry)
            for file, body in systems.items():
                target = dst / "Systems" / (file if file.endswith(".xml") else f"{file}.xml")
                target.unlink(missing_ok=True)
                target.write_text(body)
        fdm.set_aircraft_path(tmp)
        return fdm.load_model(plant.aircraft)


def _load(plant):
    jsbsim = _jsbsim()
    fdm = jsbsim.FGFDMExec(plant.root)
    fdm.set_debug_level(0)
    try:
        ok = (_load_bypassed(fdm, plant) if plant.fcs == "bypassed"
              else fdm.load_model(plant.aircraft))
    except CampaignError:
        raise
    except Exception as err:                      # JSBSim raises its own BaseException
        raise CampaignError(f"JSBSim cannot load the aircraft {plant.aircraft!r}: {err}") \
            from None
    if not ok:
        raise CampaignError(f"JSBSim cannot load the aircraft {plant.aircraft!r}; the "
                            f"bundled ones are under {jsbsim.get_default_root_dir()}/aircraft.")
    fdm.set_dt(float(plant.dt_s))
    # JSBSim's default integrators (rectangular Euler for the attitude and the body
    # rates) lag the states by half a step against their rates; a log that must obey
    # the kinematics to its sampling takes 4th-order Adams-Bashforth for all four.
    for prop in _INTEGRATORS:
        fdm[prop] = _ADAMS_BASHFORTH_4
    return fdm


def _initial(fdm, plant, mach, alt_ft):
    fdm["ic/h-sl-ft"] = float(alt_ft)
    fdm["ic/mach"] = float(mach)
    fdm["ic/gamma-deg"] = 0.0
    fdm["ic/psi-true-deg"] = float(plant.heading_deg)
    fdm["ic/lat-geod-deg"] = float(plant.latitude_deg)
    fdm["ic/long-gc-deg"] = float(plant.longitude_deg)
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1


def trim_point(plant, mach, alt_ft, fdm=None):
    """Trim ``plant`` in level flight at ``mach`` and ``alt_ft`` by JSBSim's full trim.

    Returns a dict: ``alpha_deg``, ``theta_deg``, ``elevator_deg``, ``throttle``, the
    commands (``fcs/...-cmd-norm``) and ``residual`` (the body accelerations left,
    ``udot``... in ft/s^2, ``pdot``... in rad/s^2), all within JSBSim's tolerances.

    Raises
    ------
    CampaignError
        JSBSim finds no trim (outside the aircraft's envelope, e.g. below its stall
        speed or above its ceiling), or leaves accelerations above its tolerances.
    """
    fdm = _load(plant) if fdm is None else fdm
    _initial(fdm, plant, mach, alt_ft)
    try:
        fdm.do_trim(1)
    except Exception as err:                      # TrimFailureException
        raise CampaignError(f"JSBSim finds no level trim of {plant.aircraft} at Mach "
                            f"{mach:g}, {alt_ft:g} ft ({str(err).strip() or 'trim failed'}): "
                            "the point is outside its envelope (e.g. below the stall "
                            "speed, above the ceiling or the thrust limit).") from None
    res = {k: float(fdm[f"accelerations/{k}-{'ft_sec2' if k[0] in 'uvw' else 'rad_sec2'}"])
           for k in _TRIM_TOL}
    bad = {k: v for k, v in res.items() if abs(v) > _TRIM_TOL[k]}
    if bad:
        raise CampaignError(f"JSBSim's trim of {plant.aircraft} at Mach {mach:g}, "
                            f"{alt_ft:g} ft leaves {bad} (tolerances {_TRIM_TOL}).")
    return {"alpha_deg": float(fdm["aero/alpha-deg"]), "theta_deg": float(fdm["attitude/theta-deg"]),
            "elevator_deg": float(fdm["fcs/elevator-pos-deg"]),
            "throttle": float(fdm["fcs/throttle-cmd-norm"]),
            "commands": {k: float(fdm[prop]) for k, (prop, _) in COMMANDS.items()},
            "residual": res}


# The leading-edge flap an aircraft's FCS schedules (JSBSim's F-16), in rad.
_LEF = "fcs/lef-pos-rad"
# What a record reads each sample: (column, property).
_READ = [
    ("alpha_rad", "aero/alpha-rad"), ("beta_rad", "aero/beta-rad"),
    ("vt_fps", "velocities/vt-fps"), ("mach", "velocities/mach"),
    ("alt_ft", "position/h-sl-ft"), ("qbar_psf", "aero/qbar-psf"),
    ("phi_rad", "attitude/phi-rad"), ("theta_rad", "attitude/theta-rad"),
    ("psi_rad", "attitude/psi-rad"),
    ("p_rps", "velocities/pi-rad_sec"), ("q_rps", "velocities/qi-rad_sec"),
    ("r_rps", "velocities/ri-rad_sec"),
    ("pdot", "accelerations/pidot-rad_sec2"), ("qdot", "accelerations/qidot-rad_sec2"),
    ("rdot", "accelerations/ridot-rad_sec2"),
    ("elevator_deg", "fcs/elevator-pos-deg"),
    ("left_aileron_deg", "fcs/left-aileron-pos-deg"),
    ("right_aileron_deg", "fcs/right-aileron-pos-deg"),
    ("rudder_deg", "fcs/rudder-pos-deg"),
    ("mass_slug", "inertia/mass-slugs"),
    ("ixx_slugft2", "inertia/ixx-slugs_ft2"), ("iyy_slugft2", "inertia/iyy-slugs_ft2"),
    ("izz_slugft2", "inertia/izz-slugs_ft2"), ("ixz_slugft2", "inertia/ixz-slugs_ft2"),
    ("ixy_slugft2", "inertia/ixy-slugs_ft2"), ("iyz_slugft2", "inertia/iyz-slugs_ft2"),
    ("cg_x_in", "inertia/cg-x-in"), ("cg_y_in", "inertia/cg-y-in"),
    ("cg_z_in", "inertia/cg-z-in"),
    ("ecef_x", "position/ecef-x-ft"), ("ecef_y", "position/ecef-y-ft"),
    ("lat_deg", "position/lat-geod-deg"), ("lon_deg", "position/long-gc-deg"),
] + [(f"f{a}_{kind}", f"forces/fb{a}-{kind}-lbs")
     for kind in ("total", "aero", "prop", "gear", "weight") for a in "xyz"] + [
    (f"m{a}_{kind}", f"moments/{a}-{kind}-lbsft") for kind in ("aero", "prop", "gear")
    for a in "lmn"]


def fly_record(plant, mach, alt_ft, t_s, inputs=None, name=None, fdm=None):
    """Trim ``plant`` at ``mach``/``alt_ft`` and fly ``inputs``; returns a :class:`FlightLog`.

    Parameters
    ----------
    plant : JSBSimPlant
    mach, alt_ft : float
        The trim point.
    t_s : array_like, shape (T,)
        Sample times from 0 (s), uniform, a whole multiple of ``plant.dt_s`` apart.
    inputs : dict, optional
        ``{'elevator' | 'aileron' | 'rudder': (T,) array}``: command offsets from trim
        in the aircraft's normalised units (-1..1), positive for the schema's positive
        deflection (:data:`COMMANDS`). They pass through the plant's input shaping
        (:func:`shaped_inputs`), and JSBSim's steps between two samples take the
        command interpolated linearly between them: the surfaces move continuously, as
        a real aircraft's do, and the integrator sees no jump.
    name : str, optional
        The record's ``test_point`` (default ``<aircraft>_m<mach>_h<alt>``).

    Raises
    ------
    CampaignError
        No trim, a bad time base or input, or a flight that leaves JSBSim's valid
        states (NaN).
    """
    t = np.asarray(t_s, float)
    if t.ndim != 1 or t.size < 2 or t[0] != 0.0:
        raise CampaignError("fly_record: t_s must be increasing sample times from 0.")
    dt = float(t[1] - t[0])
    steps = int(round(dt / plant.dt_s))
    if steps < 1 or not np.allclose(np.diff(t), steps * plant.dt_s, rtol=0, atol=1e-9):
        raise CampaignError(f"fly_record: the samples must be a uniform whole multiple of "
                            f"JSBSim's step {plant.dt_s:g} s apart.")
    inputs = dict(inputs or {})
    unknown = set(inputs) - set(COMMANDS)
    if unknown:
        raise CampaignError(f"fly_record: unknown input(s) {sorted(unknown)}; valid: "
                            f"{sorted(COMMANDS)}.")
    for k, v in inputs.items():
        if np.shape(v) != t.shape or not np.isfinite(v).all():
            raise CampaignError(f"fly_record: input {k!r} must be {t.size} finite values.")
    fdm = _load(plant) if fdm is None else fdm
    trim = trim_point(plant, mach, alt_ft, fdm)
    manager = fdm.get_property_manager()
    reads = _READ + ([("lef_rad", _LEF)] if manager.get_node(_LEF, False) is not None else [])
    props = [manager.get_node(p, False) for _, p in reads]
    if any(p is None for p in props):
        missing = [r[1] for r, p in zip(reads, props) if p is None]
        raise CampaignError(f"JSBSim aircraft {plant.aircraft!r} lacks the properties "
                            f"{missing}.")
    rows = np.empty((t.size, len(reads)))
    shaped = shaped_inputs(inputs, dt, plant.input_lag_s)
    cmd = np.stack([trim["commands"][k] + sign * shaped[k] if k in shaped else
                    np.full(t.size, trim["commands"][k])
                    for k, (_, sign) in COMMANDS.items()], -1)
    # The command of each JSBSim step: linear from the last sample's to this one's.
    frac = np.arange(1, steps + 1) / steps
    cmd_prev = np.vstack([cmd[:1], cmd[:-1]])
    names = [prop for prop, _ in COMMANDS.values()]
    # JSBSim integrates first in a step, then computes the forces, air data and
    # accelerations of the new state: after a step every property is of one state.
    for i in range(t.size):
        for f in frac:
            c = np.clip(cmd_prev[i] + f * (cmd[i] - cmd_prev[i]), -1.0, 1.0)
            for prop, value in zip(names, c):
                fdm[prop] = float(value)
            fdm.run()
        rows[i] = [p.get_double_value() for p in props]
    if not np.isfinite(rows).all():
        raise CampaignError(f"JSBSim's flight of {plant.aircraft} at Mach {mach:g}, "
                            f"{alt_ft:g} ft left the valid states (NaN).")
    return _log(plant, fdm, mach, alt_ft, t, dict(zip([k for k, _ in reads], rows.T)), cmd,
                trim, name)


def shaped_inputs(inputs, dt_s, lag_s):
    """Command offsets through the input shaping: two first-order lags of ``lag_s``.

    Parameters
    ----------
    inputs : dict of str to (T,) array
        Command offsets at the samples, from 0 (the records start in trim).
    dt_s : float
        The sampling interval (s).
    lag_s : float
        The lags' time constant (s); 0 returns the inputs unchanged.

    Returns
    -------
    dict of str to (T,) array
        Each lag is the exact discretisation of ``tau*y' + y = u`` for ``u`` held over
        a sample (``y[n] = a*y[n-1] + (1-a)*u[n]``, ``a = exp(-dt/tau)``), in float64.
    """
    from scipy.signal import lfilter

    out = {k: np.asarray(v, float) for k, v in inputs.items()}
    if lag_s <= 0.0:
        return out
    a = float(np.exp(-dt_s / lag_s))
    for _ in range(2):
        out = {k: lfilter([1.0 - a], [1.0, -a], v) for k, v in out.items()}
    return out


def _products(v, omega, omega_dot, plant):
    """The products of inertia ``(Ixy, Ixz, Iyz)`` in the schema's sign (the tensor is
    ``[[Ix, -Ixy, -Ixz], [-Ixy, Iy, -Iyz], [-Ixz, -Iyz, Iz]]``) from JSBSim's properties.

    JSBSim reports ``ixy`` and ``iyz`` as products and ``ixz`` as the tensor's element:
    measured on the c172p, where only that reading makes Euler's equations hold (to
    1e-6 of the moments) with JSBSim's own moments and angular accelerations. Each
    record is checked so; an aircraft with another convention raises rather than logs
    a wrong tensor."""
    ixy, ixz, iyz = v["ixy_slugft2"], -v["ixz_slugft2"], v["iyz_slugft2"]
    j = np.zeros(omega.shape + (3,))
    j[:, 0, 0], j[:, 1, 1], j[:, 2, 2] = v["ixx_slugft2"], v["iyy_slugft2"], v["izz_slugft2"]
    j[:, 0, 1] = j[:, 1, 0] = -ixy
    j[:, 0, 2] = j[:, 2, 0] = -ixz
    j[:, 1, 2] = j[:, 2, 1] = -iyz
    moment = np.einsum("tij,tj->ti", j, omega_dot) + np.cross(omega, np.einsum("tij,tj->ti", j, omega))
    total = np.stack([v[f"m{a}_aero"] + v[f"m{a}_prop"] + v[f"m{a}_gear"] for a in "lmn"], -1)
    err = np.abs(moment - total).max() / max(np.abs(total).max(), 1.0)
    if err > 1e-6:
        raise CampaignError(f"JSBSim aircraft {plant.aircraft!r}: its moments do not follow "
                            f"Euler's equations with the inertia it reports (relative "
                            f"error {err:.2g}); its products of inertia use another sign.")
    return ixy, ixz, iyz


def _local_gravity_fps2(v):
    """Per sample, the gravity JSBSim applies along the local geodetic down (ft/s^2):
    its gravitation (the weight over the mass, WGS-84 J2) plus the centrifugal term of
    the Earth's rotation. It differs from the WGS-84 normal gravity by about 1e-5 of
    itself (the normal field's higher harmonics)."""
    c = body_from_ned(v["phi_rad"], v["theta_rad"], v["psi_rad"])
    w_ned = np.einsum("tji,tj->ti", c, np.stack([v[f"f{a}_weight"] for a in "xyz"], -1))
    lat, lon = np.radians(v["lat_deg"]), np.radians(v["lon_deg"])
    down = -np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], -1)
    centrifugal = WGS84.omega_rps ** 2 * np.stack([v["ecef_x"], v["ecef_y"],
                                                  np.zeros_like(lat)], -1)
    return w_ned[:, 2] / v["mass_slug"] + np.sum(centrifugal * down, axis=-1)


def _log(plant, fdm, mach, alt_ft, t, v, cmd, trim, name):
    s, b, cbar = (float(fdm[p]) for p in ("metrics/Sw-sqft", "metrics/bw-ft", "metrics/cbarw-ft"))
    x_rp = float(fdm["metrics/aero-rp-x-in"])
    omega = np.stack([v["p_rps"], v["q_rps"], v["r_rps"]], -1)
    omega_dot = np.stack([v["pdot"], v["qdot"], v["rdot"]], -1)
    m = v["mass_slug"]
    f_cg = np.stack([v["fx_total"], v["fy_total"], v["fz_total"]], -1) / m[:, None]
    acc = accelerometer_reading(f_cg, omega, omega_dot, np.asarray(plant.accel_pos_ft, float))
    qs = v["qbar_psf"] * s
    d = {"t_s": t}
    for k in ("alpha_rad", "beta_rad", "vt_fps", "mach", "alt_ft", "qbar_psf", "phi_rad",
              "theta_rad", "psi_rad", "p_rps", "q_rps", "r_rps"):
        d[k] = v[k]
    d["ax_fps2"], d["ay_fps2"], d["az_fps2"] = acc.T
    d["elevator_deg"] = v["elevator_deg"]
    # JSBSim's positive aileron rolls right (left trailing edge down); the schema's left.
    d["aileron_deg"] = -0.5 * (v["left_aileron_deg"] - v["right_aileron_deg"])
    d["rudder_deg"] = v["rudder_deg"]
    d["lef_deg"] = np.degrees(v["lef_rad"]) if "lef_rad" in v else np.zeros_like(t)
    d["thrust_lbf"] = np.hypot(np.hypot(v["fx_prop"], v["fy_prop"]), v["fz_prop"])
    for k in ("mass_slug", "ixx_slugft2", "iyy_slugft2", "izz_slugft2"):
        d[k] = v[k]
    d["ixy_slugft2"], d["ixz_slugft2"], d["iyz_slugft2"] = _products(v, omega, omega_dot, plant)
    # A quarter-chord reference at the aerodynamic reference point's station.
    d["xcg_cbar"] = 0.25 + (v["cg_x_in"] - x_rp) * _IN2FT / cbar
    for a, col in zip("xyz", ("prop_fx_lbf", "prop_fy_lbf", "prop_fz_lbf")):
        d[col] = v[f"f{a}_prop"]
    for a, col in zip("lmn", ("prop_l_ftlbf", "prop_m_ftlbf", "prop_n_ftlbf")):
        d[col] = v[f"m{a}_prop"]
    for a, col in zip("xyz", ("lg_fx_lbf", "lg_fy_lbf", "lg_fz_lbf")):
        d[col] = v[f"f{a}_gear"]
    for a, col in zip("lmn", ("lg_l_ftlbf", "lg_m_ftlbf", "lg_n_ftlbf")):
        d[col] = v[f"m{a}_gear"]
    measured = [k for k in d if k != "t_s"]
    for k in measured[:measured.index("thrust_lbf") + 1]:
        d[TRUTH_PREFIX + k] = d[k]
    d[TRUTH_PREFIX + "ax_cg_fps2"], d[TRUTH_PREFIX + "ay_cg_fps2"], d[TRUTH_PREFIX + "az_cg_fps2"] = f_cg.T
    d[TRUTH_PREFIX + "pdot_rps2"], d[TRUTH_PREFIX + "qdot_rps2"], d[TRUTH_PREFIX + "rdot_rps2"] = omega_dot.T
    for j, k in enumerate(COMMANDS):
        d[TRUTH_PREFIX + f"{k}_cmd_norm"] = cmd[:, j]
    c_force = np.stack([v["fx_aero"], v["fy_aero"], v["fz_aero"]], -1) / qs[:, None]
    scale = np.array([b, cbar, b])
    c_mom = np.stack([v["ml_aero"], v["mm_aero"], v["mn_aero"]], -1) / (qs[:, None] * scale)
    r_ref = np.zeros_like(c_force)
    r_ref[:, 0] = -(0.25 - d["xcg_cbar"]) * cbar
    c_ref = c_mom - np.cross(r_ref, c_force) / scale
    for j, k in enumerate(("cx", "cy", "cz")):
        d[TRUTH_PREFIX + k] = c_force[:, j]
    for j, k in enumerate(("cl", "cm", "cn")):
        d[TRUTH_PREFIX + k] = c_mom[:, j]
        d[TRUTH_PREFIX + k + "_ref"] = c_ref[:, j]
    lat = float(plant.latitude_deg)
    meta = {"plant": plant.name, "aircraft": plant.aircraft, "fcs": plant.fcs,
            **({"fcs_bypass": _bypass_applied(plant)} if plant.fcs == "bypassed" else {}),
            # The flap property the log's lef_deg reads, or None (the aircraft has none).
            "lef_property": _LEF if "lef_rad" in v else None,
            "s_ft2": s, "b_ft": b, "cbar_ft": cbar, "xcg_ref_cbar": 0.25,
            "accel_pos_ft": [float(x) for x in plant.accel_pos_ft],
            # The propulsion block (prop_*) carries the engines' forces and moments.
            "thrust_pos_ft": [0.0, 0.0, 0.0], "thrust_dir": [1.0, 0.0, 0.0],
            "latitude_deg": lat, "longitude_deg": float(plant.longitude_deg),
            "gravity_fps2": float(np.mean(_local_gravity_fps2(v))),
            "test_point": name or f"{plant.aircraft}_m{mach:.3f}_h{alt_ft / 1000:g}k",
            "mach": float(mach), "alt_ft": float(alt_ft), "dt_s": float(t[1] - t[0]),
            "trim": {k: trim[k] for k in ("alpha_deg", "theta_deg", "elevator_deg",
                                          "throttle")},
            "trim_residual": trim["residual"]}
    return FlightLog(pd.DataFrame(d), meta)
