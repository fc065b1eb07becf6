"""Preprocessing of flight logs into total force and moment coefficients.

Conventions (stated once; ``docs/preprocessing.md`` derives them):

* Body axes x forward, y right, z down; positions relative to the c.g. in ft.
* Accelerometer at ``r_s`` (``meta['accel_pos_ft']``) measures the specific force
  ``a_s = a_cg + omega_dot x r_s + omega x (omega x r_s)``, hence (thesis eq. 3.1-3.3,
  corrected)::

      ax_cg = ax + x(q^2 + r^2) - y(pq - r_dot) - z(pr + q_dot)
      ay_cg = ay - x(pq + r_dot) + y(p^2 + r^2) - z(qr - p_dot)
      az_cg = az - x(pr - q_dot) - y(qr + p_dot) + z(p^2 + q^2)

  The thesis prints ``- z(qr + p_dot)`` in 3.2 and ``- z(p^2 + q^2)`` in 3.3: both
  signs contradict the rigid-body kinematics above and are typos.
* Forces (thesis eq. 3.4-3.6): ``C_i = (m a_i,cg - T_i - LG_i) / (qbar S)``, with the
  thrust vector ``T = thrust * meta['thrust_dir']``; landing-gear forces are taken
  from optional ``lg_fx_lbf``... columns, else 0. A log with the propulsion block
  (:data:`PROP_COLUMNS`, the engines' forces and moments about the c.g.) has those
  subtracted in place of the thrust line.
* Lift and drag (thesis eq. 3.7-3.8): ``CD = -CX cos(alpha) - CZ sin(alpha)``,
  ``CL = CX sin(alpha) - CZ cos(alpha)`` (the thesis numbers them 3.6-3.7).
* Moments about the c.g. (Euler's equations, thesis eq. 3.10-3.12, with the engine's
  angular momentum ``Heng`` along body x, 0 in this aircraft)::

      L = Ix p_dot - Ixz r_dot - Ixz pq - (Iy - Iz) qr
      M = Iy q_dot + Ixz (p^2 - r^2) - (Iz - Ix) pr + Heng r
      N = Iz r_dot - Ixz p_dot + Ixz qr - (Ix - Iy) pq - Heng q

  less the thrust moment ``r_T x T`` and gear moments, over ``qbar S b`` (roll, yaw)
  and ``qbar S cbar`` (pitch). With the optional ``ixy_slugft2``, ``iyz_slugft2`` the
  full tensor's terms are added (``L -= Ixy q_dot + Iyz q^2 - Ixy pr - Iyz r^2``,
  ``M -= Ixy p_dot + Iyz r_dot + Ixy qr - Iyz pq``,
  ``N -= Iyz q_dot + Ixy p^2 + Iyz pr - Ixy q^2``).
* Transfer to the aerodynamic reference point ``r_ref = (-(xcg_ref - xcg) cbar, 0, 0)``
  relative to the c.g. (thesis eq. 3.13-3.15 with ``x_ACCG = r_ref``; note that the
  reference point of this aircraft lies **aft** of the c.g., so ``x_ACCG`` is
  ``-(0.35 - 0.30) cbar``, not the positive value of the thesis' Table 3.1)::

      Cl_ref = Cl_cg - (y_r CZ - z_r CY) / b
      Cm_ref = Cm_cg - (z_r CX - x_r CZ) / cbar
      Cn_ref = Cn_cg - (x_r CY - y_r CX) / b
"""

from types import SimpleNamespace

import numpy as np
import pandas as pd

from f16_model.aero_model import nondimensional_rates

from ..differentiate import DEFAULT_METHOD, differentiate
from ..errors import PreprocessingError
from ..flighttest.flightlog import TRUTH_PREFIX, FlightLog, checked_columns
from ..kinematics import accel_to_cg, cross

__all__ = ["preprocess", "preprocess_logs", "STATE_COLUMNS", "RATE_COLUMNS",
           "ALPHADOT_COLUMN", "COEFFICIENT_COLUMNS", "PROP_COLUMNS", "PRODUCT_COLUMNS"]

#: States and controls carried into the modelling data set.
STATE_COLUMNS = ("t_s", "alpha_rad", "beta_rad", "vt_fps", "mach", "alt_ft", "qbar_psf",
                 "phi_rad", "theta_rad", "psi_rad", "p_rps", "q_rps", "r_rps",
                 "elevator_deg", "aileron_deg", "rudder_deg", "lef_deg", "thrust_lbf")
#: Nondimensional body rates ``p*b/(2V)``, ``q*cbar/(2V)``, ``r*b/(2V)`` of the measured
#: rates and airspeed, formed as the plant forms them (the aerodynamic models' inputs).
RATE_COLUMNS = ("phat", "qhat", "rhat")
#: Nondimensional rate of the angle of attack ``alpha_dot*cbar/(2V)``, alpha differentiated
#: along the record by the run's differentiator (the input of the ``alphadot`` effect's
#: term, e.g. JSBSim's ``CLadot`` and ``Cmadot``; flown with alpha-dot solved in the plant).
ALPHADOT_COLUMN = "alphadot_hat"
#: Reconstructed coefficients: body forces, lift/drag, moments at the c.g. and at the
#: reference point (``cl`` is the rolling moment, ``clift`` the lift coefficient).
COEFFICIENT_COLUMNS = ("cx", "cy", "cz", "cd", "clift", "cl_cg", "cm_cg", "cn_cg",
                       "cl_ref", "cm_ref", "cn_ref")
_LG_FORCES = ("lg_fx_lbf", "lg_fy_lbf", "lg_fz_lbf")
_LG_MOMENTS = ("lg_l_ftlbf", "lg_m_ftlbf", "lg_n_ftlbf")
#: The optional propulsion block: the engines' forces and moments about the c.g., body
#: axes, when the source knows them (a simulator's); it replaces the thrust line.
PROP_COLUMNS = ("prop_fx_lbf", "prop_fy_lbf", "prop_fz_lbf", "prop_l_ftlbf", "prop_m_ftlbf",
                "prop_n_ftlbf")
#: The optional products of inertia of an aircraft that is not symmetric about x-z.
PRODUCT_COLUMNS = ("ixy_slugft2", "iyz_slugft2")


_TRUTH_PASSTHROUGH = ("pdot_rps2", "qdot_rps2", "rdot_rps2", "ax_cg_fps2", "ay_cg_fps2",
                      "az_cg_fps2")
_TRUTH_COEFFS = ("cx", "cy", "cz", "cl", "cm", "cn", "cl_ref", "cm_ref", "cn_ref", "alpha_rad")
_LG = _LG_FORCES + _LG_MOMENTS + PROP_COLUMNS + PRODUCT_COLUMNS


def _meta_array(logs, key, size=None):
    vals = [log.meta.get(key, 0.0) for log in logs]
    arr = np.asarray(vals, dtype=float)
    if size is not None and arr.shape != (len(logs), size):
        raise PreprocessingError(f"meta {key!r} must have {size} entries in every log.")
    return arr


def _preprocess_batch(logs, method, angular_accel_rps2, diff_options):
    """Modelling columns of logs of equal length, processed as one array batch.

    Returns ``(names, matrix (k, L*T))`` with the logs one after the other, and the
    differentiator settings used. Arrays inside are (L, T) per channel, (L, T, 3) per
    vector, so that the output needs no transposing copy.
    """
    truth = TRUTH_PREFIX + "cx" in set(logs[0].data.columns)
    extra = list(_LG) + ([TRUTH_PREFIX + k for k in _TRUTH_COEFFS + _TRUTH_PASSTHROUGH]
                         if truth else [])
    cols = [checked_columns(log, extra) for log in logs]
    n, nl = len(logs[0].data), len(logs)

    def get(name, default=None):
        if default is not None and any(name not in c for c in cols):
            return np.stack([c.get(name, np.full(n, default)) for c in cols], axis=0)
        return np.stack([c[name] for c in cols], axis=0)          # (L, T)

    t = get("t_s")
    dt = (t[:, -1] - t[:, 0]) / (n - 1)
    if np.ptp(dt) > 1e-9 * dt.max():
        raise PreprocessingError("logs batched together must share their sample interval.")
    omega = np.stack([get("p_rps"), get("q_rps"), get("r_rps")], axis=-1)    # (L, T, 3)
    if angular_accel_rps2 is None:
        d = differentiate(omega, float(dt[0]), method=method, axis=1, **diff_options)
        omega_dot, omega_smooth = d.derivative, d.smoothed
        used = {"method": method, **diff_options}
    else:
        omega_dot = np.asarray(angular_accel_rps2, float).reshape(omega.shape)
        if not np.isfinite(omega_dot).all():
            raise PreprocessingError("angular_accel_rps2 must be finite.")
        omega_smooth, used = omega, {"method": "given"}
    # alpha-dot by the same differentiator; its own call, so that p, q, r are untouched.
    alpha_dot = differentiate(get("alpha_rad"), float(dt[0]), method=method, axis=1,
                              **diff_options).derivative
    p, q, r = np.moveaxis(omega, -1, 0)
    pd_, qd, rd = np.moveaxis(omega_dot, -1, 0)
    a_s = np.stack([get("ax_fps2"), get("ay_fps2"), get("az_fps2")], axis=-1)
    a_cg = accel_to_cg(a_s, omega, omega_dot, _meta_array(logs, "accel_pos_ft", 3)[:, None])

    m = get("mass_slug")
    ix, iy, iz, ixz = (get(c) for c in
                       ("ixx_slugft2", "iyy_slugft2", "izz_slugft2", "ixz_slugft2"))
    s, b, c = (_meta_array(logs, k)[:, None] for k in ("s_ft2", "b_ft", "cbar_ft"))
    heng = _meta_array(logs, "heng_slugft2ps")[:, None]
    thrust_vec = get("thrust_lbf")[..., None] * _meta_array(logs, "thrust_dir", 3)[:, None]
    r_thrust = _meta_array(logs, "thrust_pos_ft", 3)[:, None]
    lg_f = np.stack([get(k, 0.0) for k in _LG_FORCES], axis=-1)
    lg_m = np.stack([get(k, 0.0) for k in _LG_MOMENTS], axis=-1)
    has_prop = np.array([all(k in c for k in PROP_COLUMNS) for c in cols])
    if has_prop.any():
        # The propulsion block is the whole of the engines' forces and moments.
        thrust_vec = np.where(has_prop[:, None, None], 0.0, thrust_vec)
        lg_f = lg_f + np.stack([get(k, 0.0) for k in PROP_COLUMNS[:3]], axis=-1)
        lg_m = lg_m + np.stack([get(k, 0.0) for k in PROP_COLUMNS[3:]], axis=-1)

    qs = get("qbar_psf") * s
    c_force = (m[..., None] * a_cg - thrust_vec - lg_f) / qs[..., None]
    alpha = get("alpha_rad")
    ca, sa = np.cos(alpha), np.sin(alpha)
    cd = -c_force[..., 0] * ca - c_force[..., 2] * sa
    clift = c_force[..., 0] * sa - c_force[..., 2] * ca

    roll = ix * pd_ - ixz * rd - ixz * p * q - (iy - iz) * q * r
    pitch = iy * qd + ixz * (p * p - r * r) - (iz - ix) * p * r + heng * r
    yaw = iz * rd - ixz * pd_ + ixz * q * r - (ix - iy) * p * q - heng * q
    if any(k in c for c in cols for k in PRODUCT_COLUMNS):
        # The full tensor [[Ix, -Ixy, -Ixz], [-Ixy, Iy, -Iyz], [-Ixz, -Iyz, Iz]].
        ixy, iyz = get("ixy_slugft2", 0.0), get("iyz_slugft2", 0.0)
        roll = roll - ixy * qd - iyz * q * q + ixy * p * r + iyz * r * r
        pitch = pitch - ixy * pd_ - iyz * rd - ixy * q * r + iyz * p * q
        yaw = yaw - iyz * qd - ixy * p * p - iyz * p * r + ixy * q * q
    moments = np.stack([roll, pitch, yaw], axis=-1) - cross(r_thrust, thrust_vec) - lg_m
    scale = np.stack([b, c, b], axis=-1)                                      # (L, 1, 3)
    c_mom_cg = moments / (qs[..., None] * scale)
    r_ref = np.zeros(c_force.shape)
    r_ref[..., 0] = -(_meta_array(logs, "xcg_ref_cbar")[:, None] - get("xcg_cbar")) * c
    c_mom_ref = c_mom_cg - cross(r_ref, c_force) / scale

    names = list(STATE_COLUMNS)
    chans = list(STATE_COLUMNS)       # copied straight from the logs below
    rates = SimpleNamespace(p_rps=p, q_rps=q, r_rps=r, vt_fps=get("vt_fps"))
    names += list(RATE_COLUMNS)
    chans += list(nondimensional_rates(rates, {"b_ft": b, "cbar_ft": c}))
    names.append(ALPHADOT_COLUMN)
    chans.append(alpha_dot * (c * (0.5 / np.maximum(rates.vt_fps, 0.01))))
    names += ["p_smooth_rps", "q_smooth_rps", "r_smooth_rps",
              "pdot_rps2", "qdot_rps2", "rdot_rps2", "ax_cg_fps2", "ay_cg_fps2", "az_cg_fps2"]
    chans += list(np.moveaxis(omega_smooth, -1, 0)) + list(np.moveaxis(omega_dot, -1, 0))
    chans += list(np.moveaxis(a_cg, -1, 0))
    names += list(COEFFICIENT_COLUMNS)
    chans += [c_force[..., 0], c_force[..., 1], c_force[..., 2], cd, clift]
    chans += list(np.moveaxis(c_mom_cg, -1, 0)) + list(np.moveaxis(c_mom_ref, -1, 0))
    if truth:
        tg = {k: get(TRUTH_PREFIX + k) for k in _TRUTH_COEFFS}
        ta, tx, tz = tg["alpha_rad"], tg["cx"], tg["cz"]
        chans += [tx, tg["cy"], tz, -tx * np.cos(ta) - tz * np.sin(ta),
                  tx * np.sin(ta) - tz * np.cos(ta)]
        chans += [tg[k] for k in ("cl", "cm", "cn", "cl_ref", "cm_ref", "cn_ref")]
        names += [TRUTH_PREFIX + k for k in COEFFICIENT_COLUMNS]
        for k in _TRUTH_PASSTHROUGH:
            if all(TRUTH_PREFIX + k in cc for cc in cols):
                names.append(TRUTH_PREFIX + k)
                chans.append(get(TRUTH_PREFIX + k))
    # (k, L, T) -> (k, L*T): logs one after the other, columns contiguous for pandas.
    mat = np.empty((len(chans), nl, n))
    for j, ch in enumerate(chans):
        if isinstance(ch, str):
            for i, cc in enumerate(cols):
                mat[j, i] = cc[ch]
        else:
            mat[j] = ch
    return names, mat.reshape(len(chans), nl * n), used


def _compat_options(compat):
    if compat is True:
        return {}
    if isinstance(compat, dict):
        return dict(compat)
    raise PreprocessingError(f"compat must be False, True or a dict of options of "
                             f"sysid.reconstruction.reconstruct, got {compat!r}.")


def preprocess(log, method=DEFAULT_METHOD, angular_accel_rps2=None, compat=False,
               **diff_options):
    """Reconstruct the total coefficients of one flight log.

    Parameters
    ----------
    log : FlightLog
        Any log that follows the schema (``docs/flight-log.md``).
    method : str
        Differentiator for the angular accelerations and alpha-dot
        (:mod:`sysid.differentiate`).
    angular_accel_rps2 : array_like, shape (T, 3), optional
        Angular accelerations from another source (e.g. an angular accelerometer, or
        the simulator's truth in tests); the rates are then not differentiated.
    compat : bool or dict
        Correct the log first by the data compatibility check
        (:func:`sysid.reconstruction.reconstruct`; a dict gives its options). Off by default.
    **diff_options
        Passed to the differentiator (e.g. ``cutoff_hz``, ``window_s``).

    Returns
    -------
    pandas.DataFrame
        :data:`STATE_COLUMNS`, the nondimensional rates :data:`RATE_COLUMNS` and
        :data:`ALPHADOT_COLUMN`, the smoothed rates ``p_smooth_rps``..., the angular
        accelerations ``pdot_rps2``..., the c.g. accelerations ``ax_cg_fps2``..., the
        :data:`COEFFICIENT_COLUMNS`, and, when the log carries truth, the true
        coefficients as ``true_<name>`` (same names) and the true accelerations.
        ``attrs['meta']`` is the log's metadata plus the differentiator used.
    """
    if not isinstance(log, FlightLog):
        raise PreprocessingError(f"expected a FlightLog, got {type(log).__name__}.")
    if angular_accel_rps2 is not None and np.shape(angular_accel_rps2) != (len(log.data), 3):
        raise PreprocessingError(f"angular_accel_rps2 must have shape ({len(log.data)}, 3), "
                                 f"got {np.shape(angular_accel_rps2)}.")
    if compat is not False:
        from ..reconstruction import reconstruct
        log = reconstruct(log, **_compat_options(compat)).logs[0]
    names, mat, used = _preprocess_batch([log], method, angular_accel_rps2, diff_options)
    res = pd.DataFrame(mat.T, columns=names, copy=False)
    res.attrs["meta"] = dict(log.meta, differentiator=used)
    return res


def preprocess_logs(logs, method=DEFAULT_METHOD, compat=False, **diff_options):
    """Preprocess several logs into one modelling data set.

    Logs of equal length are processed together as one array batch. Adds the columns
    ``test_point``, ``manoeuvre``, ``region`` and ``role`` from each log's metadata, so
    that splits are made by manoeuvre, never by sample. Logs must agree on whether they
    carry truth. With ``compat`` (True or a dict of options), the logs are first
    corrected by the data compatibility check of their flights
    (:func:`sysid.reconstruction.correct_logs`).
    """
    logs = list(logs)
    if not logs:
        raise PreprocessingError("no flight logs to preprocess.")
    for log in logs:
        if not isinstance(log, FlightLog):
            raise PreprocessingError(f"expected FlightLog objects, got {type(log).__name__}.")
    if compat is not False:
        from ..reconstruction import correct_logs
        logs = correct_logs(logs, **_compat_options(compat))[0]
    groups = {}
    for i, log in enumerate(logs):
        groups.setdefault(len(log.data), []).append(i)
    names0, parts = None, [None] * len(logs)
    for idx in groups.values():
        names, mat, _ = _preprocess_batch([logs[i] for i in idx], method, None, diff_options)
        if names0 is not None and names != names0:
            raise PreprocessingError("logs differ in their columns (mixing logs with and "
                                     "without truth?); preprocess them separately.")
        names0 = names
        n = mat.shape[1] // len(idx)
        for j, i in enumerate(idx):
            parts[i] = mat[:, j * n:(j + 1) * n]
    lengths = [p.shape[1] for p in parts]
    out = pd.DataFrame(np.concatenate(parts, axis=1).T, columns=names0, copy=False)
    owner = np.repeat(np.arange(len(logs)), lengths)
    for k in ("test_point", "manoeuvre", "region", "role"):
        labels = [str(lg.meta.get(k, "")) for lg in logs]
        cats = sorted(set(labels))
        codes = np.array([cats.index(v) for v in labels])[owner]
        out[k] = pd.Categorical.from_codes(codes, categories=cats)
    return out
