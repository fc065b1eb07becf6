"""The compatibility check over a round, rotating Earth: local gravity from the log,
and the Earth's rotation in the gyros.

The records are the quick campaign's ideal flights, moved to a rotating Earth at 10 deg
north: the same Earth-relative flight (body velocity, Euler angles against the local
NED frame, altitude), with the gyros reading the inertial rate (the Earth's and the
transport rate added) and the accelerometers the specific force of that Earth
(Coriolis and the transport rate, and the latitude's normal gravity in place of the
plant's 32.17 ft/s^2). The change is computed on the logged truth, by the textbook
equations, not by the estimator's integration.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from f16_model.units import G_DYNAMICS_FPS2
from sysid.earth import body_from_ned, earth_rate_ned_rps, normal_gravity_fps2, radii_of_curvature_ft
from sysid.errors import CompatError
from sysid.flighttest.flightlog import FlightLog
from sysid.kinematics import accel_to_cg, accelerometer_reading, cross
from sysid.reconstruction import reconstruct
from sysid.reconstruction.records import GRAVITY_RANGE_FPS2, local_gravity

from .test_estimator import KNOWN, _with_errors

LAT_DEG = 10.0
DEG = np.pi / 180.0
GYROS, ACCELS = ("p_rps", "q_rps", "r_rps"), ("ax_fps2", "ay_fps2", "az_fps2")


def _rotating(log, lat_deg=LAT_DEG):
    """``(log, mean gyro change (3,), mean accelerometer change (3,), g)``: ``log`` flown
    over a rotating Earth at ``lat_deg`` (its meta gives the latitude)."""
    d = log.data.copy()
    vt, a, b = (d[c].to_numpy() for c in ("vt_fps", "alpha_rad", "beta_rad"))
    vb = np.stack([vt * np.cos(a) * np.cos(b), vt * np.sin(b), vt * np.sin(a) * np.cos(b)], -1)
    c = body_from_ned(*(d[k].to_numpy() for k in ("phi_rad", "theta_rad", "psi_rad")))
    vn = np.einsum("tji,tj->ti", c, vb)
    h = d["alt_ft"].to_numpy()
    r_m, r_n = radii_of_curvature_ft(lat_deg)
    w_en = np.stack([vn[:, 1] / (r_n + h), -vn[:, 0] / (r_m + h),
                     -vn[:, 1] * np.tan(lat_deg * DEG) / (r_n + h)], -1)
    w_ie = c @ earth_rate_ned_rps(lat_deg)
    w_in = w_ie + np.einsum("tij,tj->ti", c, w_en)
    g = float(normal_gravity_fps2(lat_deg, h.mean()))
    # f = v' + (w_ib + w_ie) x v - g_b at the c.g., against the flat Earth's
    # v' + w x v - g0 g_hat (w_ib = w + w_in); the accelerometer, at r from the c.g.,
    # adds the lever-arm terms of the inertial rate (up to 3e-4 ft/s^2 more in a roll).
    d_acc = cross(w_in + w_ie, vb) + (G_DYNAMICS_FPS2 - g) * c[:, :, 2]
    t, r = d["t_s"].to_numpy(), log.meta["accel_pos_ft"]
    w = d[list(GYROS)].to_numpy()
    w_dot = np.gradient(w, t, axis=0)
    f_cg = accel_to_cg(d[list(ACCELS)].to_numpy(), w, w_dot, r)
    acc = accelerometer_reading(f_cg + d_acc, w + w_in, w_dot + np.gradient(w_in, t, axis=0), r)
    d[list(GYROS)] = w + w_in
    d[list(ACCELS)] = acc
    return FlightLog(d, dict(log.meta, latitude_deg=lat_deg)), w_in.mean(0), d_acc.mean(0), g


@pytest.fixture(scope="module")
def records(ideal_logs):
    # A short period and a bank-to-bank, with known sensor errors on top.
    picked = [next(lg for lg in ideal_logs if lg.meta["manoeuvre"] == m)
              for m in ("short_period", "bank_to_bank")]
    out = []
    for lg in picked:
        rot, d_gyro, d_acc, g = _rotating(lg)           # the truth moves, then the errors
        out.append((_with_errors(lg, KNOWN), _with_errors(rot, KNOWN), d_gyro, d_acc, g))
    return out


def test_biases_recovered_with_the_rotating_earth_modelled(records):
    for flat_log, log, _, _, _ in records:
        res = reconstruct(log, n_draws=0)               # the latitude turns it on
        assert res.earth["gravity_source"].tolist() == ["latitude"]
        assert res.earth["rotating_latitude_deg"].tolist() == [LAT_DEG]
        ref = reconstruct(flat_log, n_draws=0)          # the same errors on a flat Earth
        assert ref.earth["gravity_source"].tolist() == ["flat"]
        for c, b in KNOWN.items():
            # The errors (0.3 deg, 0.04 deg/s, 0.05 ft/s^2) to the integration's
            # accuracy on the flat Earth: vanes 6e-4 deg, gyros 2e-4 deg/s,
            # accelerometers 2e-4 ft/s^2 ...
            vane, gyro = c in ("alpha_rad", "beta_rad"), c in GYROS
            tol = 1e-5 if vane else 2e-4 * DEG if gyro else 2e-4
            assert_allclose(res.biases[c], b, atol=tol, err_msg=c)
            # ... and the flat Earth's own estimate to measured 1e-8 rad, 2e-10 rad/s
            # and 4e-7 ft/s^2.
            assert_allclose(res.biases[c], ref.biases[c],
                            atol=1e-7 if vane else 2e-9 if gyro else 2e-6, err_msg=c)


def test_ignoring_the_earth_biases_the_estimates_by_what_the_physics_predicts(records):
    # The wings-level short period, over which the errors are nearly constant in body
    # axes (in a bank-to-bank they turn with the body and are no bias).
    for _, log, d_gyro, d_acc, g in records[:1]:
        flat = FlightLog(log.data, {k: v for k, v in log.meta.items() if k != "latitude_deg"})
        res = reconstruct(flat, n_draws=0)              # 32.17 ft/s^2, at rest
        # The gyros take the Earth's and the transport rate (7e-5 rad/s) as biases, the
        # accelerometers Coriolis and the gravity error (0.15 ft/s^2 in az): their means
        # over the record.
        assert_allclose([res.biases[c] - KNOWN[c] for c in GYROS], d_gyro, atol=5e-7)
        assert_allclose([res.biases[c] - KNOWN[c] for c in ACCELS], d_acc, atol=3e-3)
        assert abs(d_acc[2]) > 0.1 and np.abs(d_gyro).max() > 5e-5
        # With the latitude's gravity but no rotation, the gravity error leaves az.
        still = reconstruct(log, n_draws=0, earth_rotation=False)
        assert_allclose(res.biases["az_fps2"] - still.biases["az_fps2"],
                        G_DYNAMICS_FPS2 - g, rtol=0.03)
        assert_allclose(still.biases["p_rps"], res.biases["p_rps"], atol=1e-7)


def test_local_gravity_sources_and_bad_values(ideal_logs):
    log = ideal_logs[0]
    assert local_gravity(log) == (G_DYNAMICS_FPS2, "flat")
    g, src = local_gravity(FlightLog(log.data, dict(log.meta, latitude_deg=45.0)))
    assert src == "latitude"
    assert_allclose(g, normal_gravity_fps2(45.0, log.data["alt_ft"].mean()), rtol=1e-15)
    assert local_gravity(FlightLog(log.data, dict(log.meta, gravity_fps2=32.1,
                                                  latitude_deg=45.0))) == (32.1, "log")
    for meta, match in (({"gravity_fps2": 9.81}, "ft/s\\^2"), ({"gravity_fps2": "x"}, "finite"),
                        ({"latitude_deg": 95.0}, r"\[-90, 90\]")):
        with pytest.raises(CompatError, match=match):
            local_gravity(FlightLog(log.data, dict(log.meta, **meta)))
    assert GRAVITY_RANGE_FPS2[0] < normal_gravity_fps2(0.0, 3e5) < GRAVITY_RANGE_FPS2[1]
    with pytest.raises(CompatError, match="latitude_deg"):
        reconstruct(log, n_draws=0, earth_rotation=True)
    with pytest.raises(CompatError, match="earth_rotation"):
        reconstruct(log, n_draws=0, earth_rotation="yes")


def test_flat_earth_logs_give_what_they_gave_before_the_earth():
    """The F-16 plant's logs (no latitude, no gravity) are checked as before: the estimates
    of ``tests/data/compat_flat_reference.json`` (written by the code before this
    module's Earth, its ``source`` says how) to 1e-12 relative, which leaves room for
    NumPy's CPU-dependent kernels."""
    import json
    from pathlib import Path

    from sysid.flighttest.campaign import quick_campaign
    from sysid.flighttest.flight import fly_points

    from .test_estimator import KNOWN_SCALE

    ref = json.loads((Path(__file__).parents[2] / "data" / "compat_flat_reference.json")
                     .read_text())
    camp = quick_campaign()
    logs = fly_points(camp.points[:6], camp, sensors="flight_test", seed=3)
    res = reconstruct([_with_errors(lg, KNOWN, KNOWN_SCALE) for lg in logs], n_draws=16)
    assert res.iterations == ref["iterations"]
    assert (res.earth["gravity_source"] == "flat").all()
    for key in ("biases", "scale_factors", "std", "std_white"):
        got = getattr(res, key)
        assert sorted(got) == sorted(ref[key])
        for name, value in ref[key].items():
            assert_allclose(got[name], value, rtol=1e-12, atol=0, err_msg=f"{key} {name}")
    assert_allclose(res.initial_states.drop(columns="record").to_numpy(), ref["initial_states"],
                    rtol=1e-12)
