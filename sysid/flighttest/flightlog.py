"""The flight-log schema: the contract between data sources and the preprocessing.

A :class:`FlightLog` is a pandas DataFrame of per-sample columns whose names carry their
units, plus a metadata dict. ``docs/flight-log.md`` documents every column; this module
is its machine-readable form (:data:`MEASURED_COLUMNS`, :data:`MASS_COLUMNS`,
:data:`TRUTH_PREFIX`) and its validator (:func:`validate_log`).

Axes: body axes, x forward, y right wing, z down; angles in rad, rates in rad/s,
accelerations in ft/s^2 (specific force, as an accelerometer measures it: no gravity).
"""

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..errors import FlightLogError, plain

__all__ = [
    "MEASURED_COLUMNS", "MASS_COLUMNS", "TRUTH_PREFIX", "REQUIRED_META", "FlightLog",
    "validate_log", "checked_columns", "ANGLE_COLUMNS",
]

#: Measured channels (what the flight-test instrumentation records), name -> description.
MEASURED_COLUMNS = {
    "t_s": "time since the start of the record, s (strictly increasing, uniform)",
    "alpha_rad": "angle of attack, rad",
    "beta_rad": "sideslip angle, rad",
    "vt_fps": "true airspeed, ft/s",
    "mach": "Mach number",
    "alt_ft": "pressure altitude, ft",
    "qbar_psf": "dynamic pressure, lbf/ft^2",
    "phi_rad": "bank angle, rad",
    "theta_rad": "pitch angle, rad",
    "psi_rad": "heading, rad",
    "p_rps": "roll rate, rad/s",
    "q_rps": "pitch rate, rad/s",
    "r_rps": "yaw rate, rad/s",
    "ax_fps2": "specific force along body x at the accelerometer, ft/s^2",
    "ay_fps2": "specific force along body y at the accelerometer, ft/s^2",
    "az_fps2": "specific force along body z at the accelerometer, ft/s^2",
    "elevator_deg": "elevator deflection, deg (trailing edge down positive)",
    "aileron_deg": "aileron deflection, deg (positive rolls left: negative Cl)",
    "rudder_deg": "rudder deflection, deg (trailing edge left positive: negative Cn)",
    "lef_deg": "leading-edge flap deflection, deg (down positive)",
    "thrust_lbf": "thrust, lbf (thrust block: magnitude along the line of action in meta)",
}
#: Mass block, per sample (the thesis feeds it at every time frame).
MASS_COLUMNS = {
    "mass_slug": "aircraft mass, slug",
    "ixx_slugft2": "roll moment of inertia, slug ft^2",
    "iyy_slugft2": "pitch moment of inertia, slug ft^2",
    "izz_slugft2": "yaw moment of inertia, slug ft^2",
    "ixz_slugft2": "product of inertia, slug ft^2",
    "xcg_cbar": "c.g. position, fraction of cbar aft of the leading edge of the MAC",
}
ANGLE_COLUMNS = ("alpha_rad", "beta_rad", "phi_rad", "theta_rad")
#: Simulator truth travels under this prefix, for scoring only.
TRUTH_PREFIX = "true_"
#: Metadata every log must carry (geometry, reference point, sensor position, thrust axis).
REQUIRED_META = ("s_ft2", "b_ft", "cbar_ft", "xcg_ref_cbar", "accel_pos_ft",
                 "thrust_pos_ft", "thrust_dir")


@dataclass(frozen=True, eq=False)
class FlightLog:
    """One manoeuvre's record: per-sample ``data`` and ``meta`` (dict, JSON-serialisable).

    ``meta`` holds at least :data:`REQUIRED_META`:

    * ``s_ft2``, ``b_ft``, ``cbar_ft``: reference area, span, chord;
    * ``xcg_ref_cbar``: aerodynamic reference point (fraction of cbar, aft positive);
    * ``accel_pos_ft``: accelerometer position relative to the c.g., body axes (x fwd,
      y right, z down), ft;
    * ``thrust_pos_ft``, ``thrust_dir``: a point on the thrust line relative to the c.g.
      (ft) and its unit direction in body axes.

    and, for simulated logs, the test point, manoeuvre, region, role, sensor preset,
    seed, fidelity and trim.
    """

    data: pd.DataFrame
    meta: dict = field(default_factory=dict)

    @property
    def name(self):
        return self.meta.get("test_point", "log")

    @property
    def measured(self):
        """The columns a flight-test system records (no truth)."""
        return self.data[[c for c in self.data.columns if not c.startswith(TRUTH_PREFIX)]]

    @property
    def truth(self):
        """The simulator's truth columns (prefix removed); empty for real flight data."""
        cols = [c for c in self.data.columns if c.startswith(TRUTH_PREFIX)]
        return self.data[cols].rename(columns=lambda c: c[len(TRUTH_PREFIX):])

    def equals(self, other):
        """True when data (bit for bit, with column order) and meta are equal."""
        return (list(self.data.columns) == list(other.data.columns)
                and self.data.shape == other.data.shape
                and all(np.array_equal(self.data[c].to_numpy(), other.data[c].to_numpy())
                        for c in self.data.columns)
                and _json_equal(self.meta, other.meta))


def _json_equal(a, b):
    import json
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def validate_log(log, min_samples=3):
    """Check a log against the schema; raise :class:`FlightLogError` naming the problem.

    Checks: required columns and metadata present; no NaN or inf in measured or mass
    columns; time strictly increasing and uniformly sampled (within 1e-6 relative);
    at least ``min_samples`` samples; ``qbar_psf > 0``; angle columns plausibly in
    radians (``|alpha|, |beta|, |theta| <= pi/2`` and ``|phi| <= pi``); positive mass
    and inertias. Returns the log.
    """
    checked_columns(log, min_samples=min_samples)
    return log


def checked_columns(log, extra=(), min_samples=3, required=None, required_meta=REQUIRED_META):
    """Validate a log and return its schema columns (and ``extra`` ones) as 1-D arrays.

    One pandas selection serves the checks and the caller (the preprocessing).
    ``required`` (default: every measured and mass column) and ``required_meta`` let a
    consumer that needs fewer channels (e.g. the in-flight weight-and-balance
    estimator, which has no mass columns to read) check just those; the checks on a
    column apply when it is required.
    """
    if not isinstance(log, FlightLog):
        raise FlightLogError(f"expected a FlightLog, got {type(log).__name__}.")
    df, name = log.data, log.name
    schema = (list(MEASURED_COLUMNS) + list(MASS_COLUMNS) if required is None
              else list(dict.fromkeys(["t_s"] + list(required))))
    present = set(df.columns)
    missing = [c for c in schema if c not in present]
    if missing:
        raise FlightLogError(f"log {name!r} lacks the column(s) {missing}; see "
                             "docs/flight-log.md for the schema.")
    missing_meta = [k for k in required_meta if k not in log.meta]
    if missing_meta:
        raise FlightLogError(f"log {name!r} lacks the metadata {missing_meta}; see "
                             "docs/flight-log.md.")
    n = len(df)
    if n < min_samples:
        raise FlightLogError(f"log {name!r} has {n} samples; at least {min_samples} are needed.")
    names = schema + [c for c in extra if c in present and c not in schema]
    try:
        # The whole frame as one array is a view when it is a single float block (its
        # columns are then contiguous): much cheaper than selecting through pandas.
        full = df.to_numpy(dtype=float, copy=False)
        col = {c: full[:, j] for c, j in zip(names, df.columns.get_indexer(names))}
    except (TypeError, ValueError):
        try:
            arr = df[names].to_numpy(dtype=float)
        except (TypeError, ValueError) as err:
            raise FlightLogError(f"log {name!r}: a schema column is not numeric ({err}).") \
                from None
        col = {c: arr[:, i] for i, c in enumerate(names)}
    for c in schema:
        bad = ~np.isfinite(col[c])
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise FlightLogError(f"log {name!r}: column {c!r} has {int(bad.sum())} NaN/inf "
                                 f"sample(s), the first at row {i} (t = {plain(col['t_s'][i])} s). "
                                 "Nothing was dropped: clean or cut the record first.")
    t = col["t_s"]
    dt = np.diff(t)
    if (dt <= 0).any():
        i = int(np.flatnonzero(dt <= 0)[0])
        raise FlightLogError(f"log {name!r}: time is not strictly increasing at row {i + 1} "
                             f"(t = {t[i]:.6g} then {t[i + 1]:.6g} s).")
    if n > 1 and np.abs(dt - dt.mean()).max() > 1e-6 * dt.mean():
        raise FlightLogError(f"log {name!r}: time is not uniformly sampled (intervals from "
                             f"{dt.min():.6g} to {dt.max():.6g} s); resample it first.")
    qbar = col.get("qbar_psf")
    if qbar is not None and (qbar <= 0).any():
        i = int(np.flatnonzero(qbar <= 0)[0])
        raise FlightLogError(f"log {name!r}: qbar_psf = {qbar[i]:.6g} <= 0 at row {i}; the "
                             "coefficients need a positive dynamic pressure.")
    limits = {"alpha_rad": np.pi / 2, "beta_rad": np.pi / 2, "theta_rad": np.pi / 2,
              "phi_rad": np.pi}
    for c, lim in limits.items():
        if c not in col:
            continue
        v = np.abs(col[c]).max()
        if v > lim:
            raise FlightLogError(f"log {name!r}: column {c!r} reaches {v:.4g}, beyond "
                                 f"{lim:.4g} rad: it looks like degrees. Convert to radians "
                                 "(the column name declares rad).")
    for c in MASS_COLUMNS:
        if c != "xcg_cbar" and c in col and col[c].min() <= 0:
            raise FlightLogError(f"log {name!r}: {c} must be positive, found {col[c].min():.6g}.")
    return col
