"""Proof of match: fly identified aerodynamic models again and compare with the logs.

An identified model is accepted when, flown from the logged flight's initial state with
the logged surfaces and thrust, it reproduces the logged response. This module

* turns six coefficient models (networks, regression models: anything with
  ``predict(columns) -> (n,)``) into an aerodynamic model of :mod:`f16_model`
  (:class:`IdentifiedAeroModel`, the pluggable ``aero_model=`` of
  :func:`f16_model.simulate.simulate`);
* flies logs again (:func:`fly_logs`): one vectorised batch per record length, from the
  mean of the logged channels over the record's first ``init_window_s`` (the trimmed
  hold that starts every flight-test record), with the logged thrust, elevator, aileron
  and rudder fed straight to the plant (no actuator model) and interpolated linearly
  between samples (``hold='linear'``); the leading-edge flap follows its law on the
  flown state (or the log, ``flap='logged'``). The plant is the project's equations of
  motion with the log's mass, inertia and geometry: a log of another aircraft (its
  propulsion block, ``docs/flight-log.md``, e.g. JSBSim's) flies with its engines'
  logged forces and moments (``simulate(external=...)``), its whole inertia tensor
  (``inertia_products``) and its logged flap, over the plant's flat Earth;
* scores each flown channel against the logged one: Theil's U and the RMSE
  (:mod:`sysid.identification.metrics`), and against the simulator's truth where the
  log carries it;
* checks each record against the FAA Part 60 tolerances of its manoeuvre type
  (:mod:`sysid.identification.qualification`), with the normal acceleration at the
  accelerometer (:data:`NZ_CHANNEL`, flown: the plant's specific force carried to the
  accelerometer's position by :func:`sysid.kinematics.accelerometer_reading`; logged:
  the accelerometer's ``az_fps2``).

A flight that diverges (non-finite state, alpha or beta outside the hi-fi tables'
range, airspeed below half its initial value: :class:`DivergenceLimits`) is a result:
its :class:`FlownRecord` says when and why, and its metrics are ``None``.

No I/O. Shapes: samples first; batches as leading axes.
"""

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from f16_model import AircraftParams
from f16_model.aero import HIFI_RANGE_DEG
from f16_model.aero_model import nondimensional_rates
from f16_model.errors import F16Error
from f16_model.simulate import COMMAND_NAMES, simulate
from f16_model.state import CONTROL_NAMES, StateIndex
from f16_model.units import G_DYNAMICS_FPS2, RAD2DEG

from ..coefficients.preprocess import (ALPHADOT_COLUMN, PRODUCT_COLUMNS, PROP_COLUMNS,
                                      RATE_COLUMNS)
from ..errors import SysidError
from ..flighttest.flightlog import TRUTH_PREFIX, checked_columns
from ..kinematics import accelerometer_reading
from .features import FeatureSet, custom, feature_set
from .metrics import rmse, theil_u
from .qualification import TESTS as PART60_TESTS
from .qualification import QualificationError, part60_check

__all__ = ["SimulationError", "CHANNELS", "NZ_CHANNEL", "GOAL_CHANNELS",
           "PRESCRIBED_CHANNELS", "MODES", "FLAP_SOURCES", "DivergenceLimits",
           "IdentifiedAeroModel", "FlownRecord", "fly_logs"]

#: Channels compared, as log columns, in the order of the report's tables.
CHANNELS = ("alpha_rad", "beta_rad", "p_rps", "q_rps", "r_rps", "phi_rad", "theta_rad",
            "vt_fps")
#: Normal acceleration at the accelerometer, g (``-az / g``), flown and logged beside
#: :data:`CHANNELS` for the Part 60 short-period test.
NZ_CHANNEL = "nz_g"
#: The channels a manoeuvre excites, on which a match is judged (Theil U of a channel
#: that stays near zero, e.g. beta in a short period, is about 1 whatever the model).
GOAL_CHANNELS = {"short_period": ("alpha_rad", "q_rps"),
                 "bank_to_bank": ("beta_rad", "p_rps", "r_rps"),
                 "dutch_roll": ("beta_rad", "p_rps", "r_rps")}
#: Decoupled validation: the other axis' states, taken from the log (pseudo-inputs).
PRESCRIBED_CHANNELS = {
    "short_period": ("beta_rad", "phi_rad", "psi_rad", "p_rps", "r_rps"),
    "bank_to_bank": ("vt_fps", "alpha_rad", "theta_rad", "q_rps", "alt_ft"),
    "dutch_roll": ("vt_fps", "alpha_rad", "theta_rad", "q_rps", "alt_ft"),
}
#: Where the flap of a re-flown record comes from: the flight control system's flap law
#: applied to the flown state (``'law'``), or the logged deflection (``'logged'``).
FLAP_SOURCES = ("law", "logged")
#: ``fly_logs`` modes: all six degrees of freedom flown, or one axis with the other's
#: logged states as inputs.
MODES = ("free", "decoupled")
#: State vector index of each compared or prescribed channel (f16_model.state).
_STATE_INDEX = {name: int(StateIndex[name]) for name in
                ("alt_ft", "phi_rad", "theta_rad", "psi_rad", "vt_fps", "alpha_rad",
                 "beta_rad", "p_rps", "q_rps", "r_rps")}
_ALPHA, _BETA, _VT = (int(StateIndex.alpha_rad), int(StateIndex.beta_rad),
                      int(StateIndex.vt_fps))
#: Inputs fed to the plant: the commands (thrust and the surfaces), and the flap.
_INPUTS = CONTROL_NAMES
#: The landing-gear terms that go with the propulsion block's (0 when a log has none).
_GEAR = ("lg_fx_lbf", "lg_fy_lbf", "lg_fz_lbf", "lg_l_ftlbf", "lg_m_ftlbf", "lg_n_ftlbf")
_MASS = (("mass_slug", "mass_slug"), ("ixx_slugft2", "jx_slugft2"),
         ("iyy_slugft2", "jy_slugft2"), ("izz_slugft2", "jz_slugft2"),
         ("ixz_slugft2", "jxz_slugft2"), ("xcg_cbar", "xcg"))
#: Coefficient models an IdentifiedAeroModel needs, with the target each predicts.
_MODEL_TARGETS = {"CD": "cd", "CL": "clift", "Cm": "cm_ref", "CY": "cy", "Cl": "cl_ref",
                  "Cn": "cn_ref"}


#: Inputs given to the models for the rows of an already-diverged flight.
_STAND_IN = {"vt_fps": 500.0, "mach": 0.5, "qbar_psf": 300.0, "alt_ft": 10000.0}


class SimulationError(SysidError, ValueError):
    """Logs or models cannot be flown as asked (missing model, bad option...)."""


@dataclass(frozen=True)
class DivergenceLimits:
    """When a re-flown record counts as diverged.

    Attributes
    ----------
    alpha_deg : (float, float)
        Angle-of-attack range (deg); default the hi-fi tables' (-20, 45).
    beta_abs_deg : float
        Largest |sideslip| (deg); default the tables' 30.
    min_vt_fraction : float
        Smallest airspeed as a fraction of the initial one.
    """

    alpha_deg: tuple = HIFI_RANGE_DEG["alpha_deg"]
    beta_abs_deg: float = HIFI_RANGE_DEG["beta_deg"][1]
    min_vt_fraction: float = 0.5

    def first_violation(self, x, vt0):
        """Index of the first sample outside the limits and the reason, per flight.

        Parameters
        ----------
        x : ndarray, shape (B, T, 12)
            Flown states.
        vt0 : ndarray, shape (B,)
            Initial airspeeds (ft/s).

        Returns
        -------
        list of (int or None, str or None)
        """
        alpha = x[..., _ALPHA] * RAD2DEG
        beta = x[..., _BETA] * RAD2DEG
        tests = (
            (~np.isfinite(x).all(axis=-1), "the state became non-finite"),
            (alpha < self.alpha_deg[0], f"alpha fell below {self.alpha_deg[0]:g} deg"),
            (alpha > self.alpha_deg[1], f"alpha exceeded {self.alpha_deg[1]:g} deg"),
            (np.abs(beta) > self.beta_abs_deg, f"|beta| exceeded {self.beta_abs_deg:g} deg"),
            (x[..., _VT] < self.min_vt_fraction * vt0[:, None],
             f"the airspeed fell below {self.min_vt_fraction:g} of its initial value"),
        )
        out = []
        for i in range(x.shape[0]):
            hits = [(int(np.argmax(bad[i])), why) for bad, why in tests if bad[i].any()]
            out.append(min(hits) if hits else (None, None))
        return out


class IdentifiedAeroModel:
    """Six coefficient models as a pluggable aerodynamic model of :mod:`f16_model`.

    Parameters
    ----------
    models : dict
        ``'CD', 'CL', 'Cm', 'CY', 'Cl', 'Cn'`` -> a fitted model whose
        ``predict(columns)`` takes a mapping of modelling-data-set columns (1-D arrays:
        ``alpha_rad``, ``q_rps``, ``elevator_deg``, ``mach``...) and returns the
        coefficient, shape ``(n,)``: drag and lift in stability axes (``cd``,
        ``clift``), ``cy``, and the moments about the reference point in body axes
        (``cl_ref``, ``cm_ref``, ``cn_ref``), as the modelling data set defines them.
        A :class:`~sysid.identification.regressor.NumpyNetwork` or any baseline of
        :mod:`sysid.identification.baselines` qualifies.
    others : {None, 'tables'}
        ``'tables'``: coefficients without a model come from the simulator's tables
        (the truth), so that one identified coefficient can be flown at a time -- the
        diagnosis of a mismatch; ``None``: all six are required.

    Notes
    -----
    Drag and lift turn into body axes by ``CX = -CD cos(alpha) + CL sin(alpha)``,
    ``CZ = -CD sin(alpha) - CL cos(alpha)`` (``docs/aero-model.md``). Rows of a flight
    that has already diverged (a non-finite state, |alpha| or |beta| beyond 90 deg or
    an airspeed below 1 ft/s, far past :class:`DivergenceLimits`) get zero coefficients, so that one diverging
    flight does not stop the batch; :func:`fly_logs` reports it from the state.
    """

    def __init__(self, models, others=None):
        self.models = models
        self.others = others

    def _checked(self):
        if self.others not in (None, "tables"):
            raise SimulationError(f"others must be None or 'tables', got {self.others!r}.")
        missing = [c for c in _MODEL_TARGETS if c not in self.models]
        if missing and self.others is None:
            raise SimulationError(f"IdentifiedAeroModel needs a model for each of "
                                  f"{', '.join(_MODEL_TARGETS)}; missing {missing}.")
        return self.models

    @property
    def uses_alpha_dot(self):
        """True when a model reads :data:`~sysid.coefficients.preprocess.ALPHADOT_COLUMN`
        (its features or its schedule): the plant then solves for alpha-dot
        (:func:`f16_model.aero_model.solve_alpha_dot`)."""
        return any(ALPHADOT_COLUMN in _columns_read(m) for m in self.models.values())

    def columns(self, state, controls, ctx):
        """The modelling-data-set columns of flat plant arrays (a dict of (n,) arrays);
        ``alphadot_hat`` too when the plant gives alpha-dot (``ctx.alpha_dot_rps``)."""
        cols = {"alpha_rad": state.alpha_rad, "beta_rad": state.beta_rad,
                "vt_fps": state.vt_fps, "alt_ft": state.alt_ft, "phi_rad": state.phi_rad,
                "theta_rad": state.theta_rad, "psi_rad": state.psi_rad,
                "p_rps": state.p_rps, "q_rps": state.q_rps, "r_rps": state.r_rps,
                "mach": ctx.mach, "qbar_psf": ctx.qbar_psf}
        cols.update(zip(RATE_COLUMNS, nondimensional_rates(state, ctx.params)))
        cols.update({k: getattr(controls, k) for k in _INPUTS})
        if ctx.alpha_dot_rps is not None:
            # As nondimensional_rates forms q*cbar/(2V), and preprocessing alphadot_hat.
            half_v = 0.5 / np.maximum(state.vt_fps, 0.01)
            cols[ALPHADOT_COLUMN] = ctx.alpha_dot_rps * (ctx.params["cbar_ft"] * half_v)
        return cols

    def __call__(self, state, controls, ctx):
        models = self._checked()
        cols = self.columns(state, controls, ctx)
        n = np.asarray(state.alpha_rad).shape[0]
        ok = np.ones(n, bool)
        for v in cols.values():
            ok &= np.isfinite(np.broadcast_to(v, (n,)))
        with np.errstate(invalid="ignore"):
            ok &= ((np.abs(cols["alpha_rad"]) <= np.pi / 2)
                   & (np.abs(cols["beta_rad"]) <= np.pi / 2) & (cols["vt_fps"] >= 1.0))
        if not ok.all():
            # A benign stand-in row (no division by a zero airspeed), output zeroed below.
            cols = {k: np.where(ok, v, _STAND_IN.get(k, 0.0)) for k, v in cols.items()}
        pred, matrices = {}, {}
        for c, m in models.items():
            if c not in _MODEL_TARGETS:
                continue
            if hasattr(m, "predict_matrix"):
                # Models on one feature set (e.g. CD, CL, Cm on long_fs2) share its matrix.
                key = tuple(m.features.expressions)
                if key not in matrices:
                    matrices[key] = m.features.evaluate(cols)
                pred[c] = np.asarray(m.predict_matrix(matrices[key]), float)
            else:
                pred[c] = np.asarray(m.predict(cols), float)
        alpha = np.asarray(cols["alpha_rad"], float)
        ca, sa = np.cos(alpha), np.sin(alpha)
        if len(pred) < len(_MODEL_TARGETS):
            from f16_model.aero_model import table_aero_model

            with np.errstate(all="ignore"):
                t = table_aero_model(out_of_range="clamp")(state, controls, ctx)
            truth = {"CD": -t[:, 0] * ca - t[:, 2] * sa, "CL": t[:, 0] * sa - t[:, 2] * ca,
                     "CY": t[:, 1], "Cl": t[:, 3], "Cm": t[:, 4], "Cn": t[:, 5]}
            pred = {c: pred.get(c, truth[c]) for c in _MODEL_TARGETS}
        cx = -pred["CD"] * ca + pred["CL"] * sa
        cz = -pred["CD"] * sa - pred["CL"] * ca
        out = np.stack([cx, pred["CY"], cz, pred["Cl"], pred["Cm"], pred["Cn"]], axis=-1)
        out[~ok] = 0.0
        return out


def _columns_read(model):
    """The data columns a coefficient model reads: those of its ``features`` and its
    ``schedule`` (a structured model's), as far as it names them."""
    out = set()
    for attr in ("features", "schedule"):
        v = getattr(model, attr, None)
        if v is None:
            continue
        fs = feature_set(v) if isinstance(v, (str, FeatureSet)) else custom("_", tuple(v))
        out |= fs.required_columns()
    return out


@dataclass(frozen=True, eq=False)
class FlownRecord:
    """One log flown again with an aerodynamic model.

    Attributes
    ----------
    name : str
        The log's test point (or its index).
    manoeuvre : str or None
    t_s : ndarray (T,)
    flown, logged : pandas.DataFrame
        The :data:`CHANNELS` flown and as logged, and :data:`NZ_CHANNEL`, shape
        (T, channels).
    metrics : dict or None
        Channel -> ``{'theil_u', 'rmse'}`` against the logged channel (rmse in the
        channel's unit), plus ``'theil_u_vs_truth'`` and ``'rmse_vs_truth'`` against the
        simulator's truth when the log has it; ``None`` for a prescribed channel, and
        ``None`` as a whole when the flight diverged.
    diverged : bool
    diverged_at_s : float or None
    reason : str or None
        Why it counts as diverged.
    goal_channels : tuple of str
        The channels the manoeuvre excites (:data:`GOAL_CHANNELS`; all channels for an
        unknown manoeuvre type).
    prescribed : tuple of str
        States taken from the log instead of flown (``mode='decoupled'``).
    part60 : list of dict or None
        The Part 60 tests of the manoeuvre type
        (:meth:`~sysid.identification.qualification.ToleranceCheck.to_dict`); a diverged
        flight meets none. None for a type without a test, or a decoupled flight.
    """

    name: str
    manoeuvre: object
    t_s: np.ndarray
    flown: pd.DataFrame
    logged: pd.DataFrame
    metrics: object
    diverged: bool = False
    diverged_at_s: object = None
    reason: object = None
    goal_channels: tuple = field(default=CHANNELS)
    prescribed: tuple = ()
    part60: object = None

    @property
    def part60_met(self):
        """True when every Part 60 test of the record is met (None: no test)."""
        return None if self.part60 is None else all(c["met"] for c in self.part60)

    def to_dict(self):
        """JSON-ready summary (no time histories)."""
        return {"manoeuvre": self.manoeuvre, "diverged": self.diverged,
                "diverged_at_s": self.diverged_at_s, "reason": self.reason,
                "goal_channels": list(self.goal_channels),
                "prescribed": list(self.prescribed), "channels": self.metrics,
                "part60": self.part60, "part60_met": self.part60_met}


def _params_of(logs, cols):
    """AircraftParams of a batch of logs (mass block of the first sample, meta geometry)."""
    geometry = {"s_ft2": "s_ft2", "b_ft": "b_ft", "cbar_ft": "cbar_ft",
                "xcg_ref": "xcg_ref_cbar"}
    kw = {}
    for col, name in _MASS:
        kw[name] = np.array([float(c[col][0]) for c in cols])
    for name, key in geometry.items():
        kw[name] = np.array([float(log.meta[key]) for log in logs])
    kw["heng_slugft2ps"] = np.array([float(log.meta.get("heng_slugft2ps", 0.0))
                                     for log in logs])
    return AircraftParams(**kw)


def _products_of(cols):
    """``(B, 2)`` products of inertia ``(Ixy, Iyz)`` of a batch (first sample), or None
    when no log has them (the F-16's plant formulas)."""
    if not any(k in c for c in cols for k in PRODUCT_COLUMNS):
        return None
    return np.array([[float(c[k][0]) if k in c else 0.0 for k in PRODUCT_COLUMNS]
                     for c in cols])


def _initial_state(cols, init_window_s):
    """Mean of the logged channels over the first ``init_window_s`` (at least 1 sample)."""
    t = cols["t_s"]
    k = max(1, int(np.count_nonzero(t - t[0] < init_window_s - 1e-12)))
    x0 = np.zeros(12)
    for col, i in _STATE_INDEX.items():
        x0[i] = float(np.mean(cols[col][:k]))
    return x0


def _metrics(flown, logged, truth, prescribed):
    out = {}
    for ch in CHANNELS:
        if ch in prescribed:
            out[ch] = None
            continue
        entry = {"theil_u": theil_u(logged[ch], flown[ch]), "rmse": rmse(logged[ch], flown[ch])}
        if truth is not None:
            entry["theil_u_vs_truth"] = theil_u(truth[ch], flown[ch])
            entry["rmse_vs_truth"] = rmse(truth[ch], flown[ch])
        out[ch] = {k: (None if not np.isfinite(v) else float(v)) for k, v in entry.items()}
    return out


def fly_logs(logs, aero_model=None, init_window_s=1.0, substeps=2, fidelity=None,
             limits=DivergenceLimits(), out_of_range="clamp", mode="free", flap="law"):
    """Fly logged records again with an aerodynamic model and score the match.

    Parameters
    ----------
    logs : sequence of FlightLog
        Records following ``docs/flight-log.md`` (uniform sample rate; any rate). Each
        must start in steady flight over ``init_window_s`` (the trimmed hold of a
        flight-test record).
    aero_model : callable, optional
        An :mod:`f16_model` aerodynamic model (e.g. :class:`IdentifiedAeroModel`);
        ``None`` flies the tables (the simulator's own aerodynamics).
    init_window_s : float
        The initial state is the mean of the logged channels over the record's first
        ``init_window_s`` seconds (0: the first sample).
    substeps : int
        RK4 steps per log interval.
    fidelity : {'hifi', 'lofi'}, optional
        The plant's fidelity (flap on or off, and the tables when ``aero_model`` is
        None); default each log's ``meta['fidelity']``, else ``'hifi'``.
    limits : DivergenceLimits
    out_of_range : {'clamp', 'raise'}
        For the tables (``aero_model=None``) only.
    flap : {'law', 'logged'}
        ``'law'`` (default): the leading-edge flap follows the flight control system's
        law (:func:`f16_model.actuators.lef_dynamics`) on the flown state, as on the
        aircraft, where the flap is scheduled on alpha and qbar/ps, not a pilot input;
        ``'logged'``: the logged deflection is fed like the other surfaces (for logs
        of an aircraft whose flap law is not this model's). Models identified from
        data in which the flap follows alpha split the alpha effect between the two;
        flying them with the logged flap breaks that relation once the flown alpha
        departs from the logged one.
    mode : {'free', 'decoupled'}
        ``'free'``: all six degrees of freedom are flown. ``'decoupled'``: the axis the
        manoeuvre does not excite follows the log (:data:`PRESCRIBED_CHANNELS`: the
        lateral states in a short period; airspeed, alpha, pitch and altitude in the
        lateral manoeuvres), the usual way of validating one axis' model (Klein &
        Morelli 2006, ch. 12; Jategaonkar 2015, ch. 12) so that the other axis' model
        errors do not enter.

    Returns
    -------
    list of FlownRecord
        In the order of ``logs``.
    """
    logs = list(logs)
    if not logs:
        raise SimulationError("fly_logs needs at least one log.")
    if isinstance(aero_model, IdentifiedAeroModel):
        aero_model._checked()
    if not np.isfinite(init_window_s) or init_window_s < 0:
        raise SimulationError(f"init_window_s must be >= 0 s, got {init_window_s!r}.")
    if mode not in MODES:
        raise SimulationError(f"mode must be one of {', '.join(MODES)}, got {mode!r}.")
    if flap not in FLAP_SOURCES:
        raise SimulationError(f"flap must be one of {', '.join(FLAP_SOURCES)}, got {flap!r}.")
    # The schema's checks (missing column, NaN, units) before anything is flown.
    cols = [checked_columns(log, PROP_COLUMNS + _GEAR + PRODUCT_COLUMNS) for log in logs]
    groups = {}
    for i, (log, c) in enumerate(zip(logs, cols)):
        fid = fidelity or log.meta.get("fidelity", "hifi")
        dt = float(c["t_s"][1] - c["t_s"][0])
        pres = PRESCRIBED_CHANNELS.get(log.meta.get("manoeuvre"), ()) \
            if mode == "decoupled" else ()
        prop = all(k in log.data.columns for k in PROP_COLUMNS)
        groups.setdefault((c["t_s"].size, round(dt, 12), fid, pres, prop), []).append(i)
    out = [None] * len(logs)
    for (_, dt, fid, pres, prop), idx in groups.items():
        x0 = np.stack([_initial_state(cols[i], init_window_s) for i in idx])
        # Another aircraft's log (its propulsion block): its flap is logged, not the
        # F-16's law, and its engines act through their logged forces and moments.
        logged_flap = flap == "logged" or prop
        inputs = _INPUTS if logged_flap else COMMAND_NAMES
        cmd = np.stack([np.stack([cols[i][c] for c in inputs], -1) for i in idx])
        external = None
        if prop:
            external = np.stack([np.stack([cols[i][c] + cols[i].get(g, 0.0)
                                           for c, g in zip(PROP_COLUMNS, _GEAR)], -1)
                                 for i in idx])
            # The plant adds the thrust channel along x (a model may read it as an
            # input): the block's x force less it makes the engines' whole force.
            external[:, :, 0] -= cmd[:, :, 0]
        params = _params_of([logs[i] for i in idx], [cols[i] for i in idx])
        products = _products_of([cols[i] for i in idx])
        kw = dict(dt_s=dt, substeps=substeps, fidelity=fid, actuators=None,
                  lef="commanded" if logged_flap else "dynamic", hold="linear",
                  out_of_range=out_of_range, aero_model=aero_model, external=external)
        given = {ch: np.stack([cols[i][ch] for i in idx]) for ch in pres}
        for ch in pres:             # the prescribed states start on the log too
            x0[:, _STATE_INDEX[ch]] = given[ch][:, 0]
        try:
            with np.errstate(all="ignore"):
                sims = [(simulate(x0, cmd, params=params, prescribed=given,
                                  inertia_products=products, **kw), None)]
            rows = [(0, j) for j in range(len(idx))]
        except F16Error:
            # One flight stopped the batch (e.g. a model that returns NaN): fly each
            # alone, so that only that flight is reported as diverged.
            sims, rows = [], []
            for j in range(len(idx)):
                try:
                    with np.errstate(all="ignore"):
                        sims.append((simulate(
                            x0[j:j + 1], cmd[j:j + 1],
                            params=_params_of([logs[idx[j]]], [cols[idx[j]]]),
                            prescribed={ch: v[j:j + 1] for ch, v in given.items()},
                            inertia_products=None if products is None else products[j:j + 1],
                            **dict(kw, external=None if external is None
                                   else external[j:j + 1])), None))
                except F16Error as err:
                    sims.append((None, str(err)))
                rows.append((j, 0))
        for j, i in enumerate(idx):
            sim, err = sims[rows[j][0]]
            out[i] = _record(logs[i], cols[i], i, sim, rows[j][1], err, x0[j], limits, pres)
    return out


def _flown_nz(sim, row, log):
    """Normal acceleration (g) the accelerometer of ``log`` would read on the flown path."""
    a_cg = np.stack([sim.outputs[k][row] for k in ("ax_fps2", "ay_fps2", "az_fps2")], -1)
    pqr = [int(StateIndex[k]) for k in ("p_rps", "q_rps", "r_rps")]
    a = accelerometer_reading(a_cg, sim.x[row][:, pqr], sim.xdot[row][:, pqr],
                              np.asarray(log.meta["accel_pos_ft"], float))
    return -a[:, 2] / G_DYNAMICS_FPS2


def _part60(manoeuvre, t, logged, flown, cols, diverged):
    """The record's Part 60 checks as dicts (None without a test for its type)."""
    if manoeuvre not in PART60_TESTS:
        return None
    frame = dict(logged)
    frame["rudder_deg"] = cols["rudder_deg"]
    try:
        checks = part60_check(manoeuvre, t, frame, flown)
    except QualificationError as err:
        return [{"test": PART60_TESTS[manoeuvre][0], "met": False, "error": str(err)}]
    out = [c.to_dict() for c in checks]
    if diverged:
        for c in out:
            c["met"] = False
    return out


def _record(log, cols, i, sim, row, err, x0, limits, pres):
    t = cols["t_s"]
    logged = pd.DataFrame({ch: cols[ch] for ch in CHANNELS})
    logged[NZ_CHANNEL] = -cols["az_fps2"] / G_DYNAMICS_FPS2
    truth = None
    if all(TRUTH_PREFIX + ch in log.data.columns for ch in CHANNELS):
        truth = pd.DataFrame({ch: log.data[TRUTH_PREFIX + ch].to_numpy(float)
                              for ch in CHANNELS})
    manoeuvre = log.meta.get("manoeuvre")
    goal = GOAL_CHANNELS.get(manoeuvre, CHANNELS)
    name = str(log.meta.get("test_point", i))
    # Part 60 judges a whole flight: decoupled flights (half of it prescribed) get none.
    test = manoeuvre if not pres else None
    if sim is None:
        flown = pd.DataFrame({ch: np.full(t.size, np.nan)
                              for ch in (*CHANNELS, NZ_CHANNEL)})
        return FlownRecord(name, manoeuvre, t, flown, logged, None, True, None,
                           f"the model failed: {err}", goal, pres,
                           _part60(test, t, logged, flown, cols, True))
    flown = pd.DataFrame({ch: sim.x[row, :, _STATE_INDEX[ch]] for ch in CHANNELS})
    with np.errstate(all="ignore"):
        flown[NZ_CHANNEL] = _flown_nz(sim, row, log)
    at, why = limits.first_violation(sim.x[row:row + 1], x0[None, _VT])[0]
    if at is not None:
        return FlownRecord(name, manoeuvre, t, flown, logged, None, True,
                           float(t[at] - t[0]), why, goal, pres,
                           _part60(test, t, logged, flown, cols, True))
    return FlownRecord(name, manoeuvre, t, flown, logged,
                       _metrics(flown, logged, truth, pres), goal_channels=goal,
                       prescribed=pres, part60=_part60(test, t, logged, flown, cols, False))
