"""The JSBSim plant (sysid.flighttest.jsbsim_plant): trim, a flown record in the
flight-log schema, and its coefficients reconstructed to JSBSim's truth."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("jsbsim")

from sysid.coefficients.preprocess import preprocess  # noqa: E402
from sysid.earth import normal_gravity_fps2  # noqa: E402
from sysid.errors import CampaignError  # noqa: E402
from sysid.flighttest.flightlog import validate_log  # noqa: E402
from sysid.flighttest.jsbsim_plant import (JSBSimPlant, fly_record,  # noqa: E402
                                           trim_point)

PLANT = JSBSimPlant("c172p", latitude_deg=37.6, longitude_deg=-122.4)
T = np.arange(0.0, 16.0, 0.02)


def _pulse(t, start, width, amp):
    """A doublet of ``amp`` from ``start``, each half ``width`` s."""
    return np.where((t >= start) & (t < start + width), amp,
                    np.where((t >= start + width) & (t < start + 2 * width), -amp, 0.0))


@pytest.fixture(scope="module")
def record():
    inputs = {"elevator": _pulse(T, 1.0, 1.0, 0.1), "aileron": _pulse(T, 5.0, 1.5, 0.1),
              "rudder": _pulse(T, 10.0, 1.5, 0.1)}
    return fly_record(PLANT, 0.16, 5000.0, T, inputs)


def test_trim_leaves_a_residual_below_jsbsims_tolerance():
    trim = trim_point(PLANT, 0.16, 5000.0)
    res = trim["residual"]
    assert max(abs(res[k]) for k in ("udot", "vdot", "wdot")) < 1e-3       # ft/s^2
    assert max(abs(res[k]) for k in ("pdot", "qdot", "rdot")) < 1e-4       # rad/s^2
    assert 0.0 < trim["throttle"] <= 1.0 and -5.0 < trim["alpha_deg"] < 10.0
    with pytest.raises(CampaignError, match="no level trim|leaves"):
        trim_point(PLANT, 0.05, 5000.0)                 # 33 kn: below the stall speed


def test_a_record_is_a_valid_log_with_the_metadata_of_a_real_one(record):
    validate_log(record)
    meta = record.meta
    assert meta["plant"] == "jsbsim:c172p" and meta["latitude_deg"] == 37.6
    # JSBSim's own gravity (J2 gravitation and the centrifugal term) along the local
    # down, within 1e-5 of WGS-84's normal gravity (measured 5.6e-6 here).
    assert_allclose(meta["gravity_fps2"], normal_gravity_fps2(37.6, 5000.0), rtol=1e-5)
    assert meta["s_ft2"] == 174.0 and meta["b_ft"] == 35.8 and meta["cbar_ft"] == 4.9
    d = record.data
    assert len(d) == T.size and np.isfinite(d.select_dtypes("number").to_numpy()).all()
    # The inputs excite every axis; the schema's signs: a positive aileron rolls left.
    assert d["q_rps"].abs().max() > 0.05 and d["p_rps"].abs().max() > 0.05
    # (the input shaping's 0.12 s lags: the aileron is past 0.5 deg from 5.3 s)
    first = d["t_s"].between(5.3, 5.6)
    assert (d.loc[first, "aileron_deg"] > 0.5).all() and d.loc[first, "p_rps"].iloc[-1] < 0
    # The gyros read the inertial rate: at trim, the Earth's rate (7.3e-5 rad/s) shows.
    w0 = d.loc[0, ["p_rps", "q_rps", "r_rps"]].to_numpy(float)
    assert 5e-5 < np.linalg.norm(w0) < 1e-4


def test_coefficients_reconstruct_to_jsbsims_truth(record):
    d = record.data
    omega_dot = d[["true_pdot_rps2", "true_qdot_rps2", "true_rdot_rps2"]].to_numpy()
    exact = preprocess(record, angular_accel_rps2=omega_dot)
    # With JSBSim's own angular accelerations the reconstruction is the truth (the
    # issue's goal: 1e-8; measured 1e-16).
    for c in ("cx", "cy", "cz", "cd", "clift", "cl_cg", "cm_cg", "cn_cg", "cm_ref"):
        assert_allclose(exact[c], exact["true_" + c], rtol=0, atol=1e-8, err_msg=c)
    # The truth is JSBSim's aerodynamics, not a copy of the reconstruction: the
    # products of inertia and the propulsion moments are in it.
    assert np.abs(d["ixy_slugft2"]).max() > 1.0 and np.abs(d["prop_m_ftlbf"]).max() > 10.0
    no_products = record.data.drop(columns=["ixy_slugft2", "iyz_slugft2"])
    from sysid.flighttest.flightlog import FlightLog
    rough = preprocess(FlightLog(no_products, record.meta), angular_accel_rps2=omega_dot)
    assert np.abs(rough["cn_cg"] - rough["true_cn_cg"]).max() > 1e-6


COEFS = ("cx", "cy", "cz", "cd", "clift", "cl_cg", "cm_cg", "cn_cg")


def _rms_errors(log):
    got = preprocess(log)                       # the default differentiator
    return {c: float(np.sqrt(np.mean((got[c] - got["true_" + c]) ** 2))) for c in COEFS}


def test_with_the_default_differentiator_the_coefficients_are_within_2e4(record):
    # The goal, on a 50 Hz record with three doublets through the plant's input
    # shaping; measured 5.5e-5 on Cm, the worst (benchmarks/bench_jsbsim.py
    # --reconstruction gives the campaign's 42 records).
    errors = _rms_errors(record)
    assert max(errors.values()) <= 2e-4, errors
    assert errors["cm_cg"] > 1e-6             # the differentiator's error, not a copy
    # A step on the command, unshaped: the pitch acceleration steps, which no smoothing
    # differentiator follows: 2.6e-3 on Cm measured.
    step = fly_record(JSBSimPlant("c172p", latitude_deg=37.6, longitude_deg=-122.4,
                                  input_lag_s=0.0), 0.16, 5000.0, T,
                      {"elevator": _pulse(T, 1.0, 1.0, 0.1)})
    assert _rms_errors(step)["cm_cg"] > 2e-3


def test_the_input_shaping_is_two_first_order_lags():
    from sysid.flighttest.jsbsim_plant import shaped_inputs

    dt, tau = 0.001, 0.12
    t = np.arange(0.0, 2.0, dt)
    got = shaped_inputs({"elevator": np.ones_like(t)}, dt, tau)["elevator"]
    # the critically damped step response, to the discretisation's sample or two
    assert_allclose(got, 1.0 - (1.0 + t / tau) * np.exp(-t / tau), rtol=0,
                    atol=2 * dt / tau)
    assert np.all(np.diff(got) >= 0) and got[-1] > 0.999
    raw = {"rudder": np.r_[0.0, np.ones(9)]}
    assert_allclose(shaped_inputs(raw, 0.01, 0.0)["rudder"], raw["rudder"], rtol=0, atol=0)
    with pytest.raises(CampaignError, match="input_lag_s"):
        JSBSimPlant("c172p", input_lag_s=-0.1)


def test_a_jsbsim_campaign_flies_into_a_folder_and_resumes(tmp_path):
    from pathlib import Path

    from sysid.flighttest.campaign import campaign_to_toml, load_campaign
    from sysid.flighttest.flight import fly_campaign

    camp = load_campaign(Path(__file__).parents[2] / "data" / "c172p_tiny.toml")
    assert camp.plant == "jsbsim:c172p" and camp.latitude_deg == 37.6
    assert camp.aero_effects == ("propwash", "alphadot")
    assert load_campaign_text(tmp_path, campaign_to_toml(camp)) == camp   # round trip
    logs = fly_campaign(camp, tmp_path / "c172", sensors="flight_test", seed=0)
    assert [lg.name for lg in logs] == [p.name for p in camp.points]
    for lg in logs:
        validate_log(lg)
        # Sized to the targets (alpha 4 deg, bank 30 deg, sideslip 4 deg: within 20 %).
        assert lg.meta["requirement_met"], (lg.name, lg.meta["peak_response_deg"])
        assert lg.meta["plant"] == "jsbsim:c172p" and lg.meta["sensor_preset"] == "flight_test"
        assert lg.meta["aero_effects"] == ["propwash", "alphadot"]
        # The sensors measure the truth with their errors.
        err = lg.data["alpha_rad"] - lg.data["true_alpha_rad"]
        assert 0 < err.abs().max() < 0.01
        # No flap, so no flap sensor: its channel is the plant's 0, not noise.
        assert (lg.data["lef_deg"] == 0.0).all()
    from sysid.coefficients.preprocess import preprocess_logs
    from sysid.identification.features import absent_surfaces

    from sysid.compare.stages import declared_effects

    assert absent_surfaces(preprocess_logs(logs)) == ("lef",)
    assert declared_effects(logs) == ("alphadot", "propwash")
    again = fly_campaign(camp, tmp_path / "c172", sensors="flight_test", seed=0)
    for a, b in zip(logs, again):
        assert a.data.equals(b.data)


def load_campaign_text(tmp_path, text):
    from sysid.flighttest.campaign import load_campaign

    path = tmp_path / "round_trip.toml"
    path.write_text(text)
    return load_campaign(path)


def test_plant_settings_are_checked_and_leave_f16_campaigns_as_they_were():
    from sysid.flighttest.campaign import campaign_to_toml, thesis_campaign

    thesis = thesis_campaign()
    assert thesis.plant == "f16" and "plant" not in campaign_to_toml(thesis)
    with pytest.raises(CampaignError, match="plant"):
        thesis.replace(plant="xplane:c172")
    with pytest.raises(CampaignError, match="JSBSim plant's"):
        thesis.replace(latitude_deg=10.0)
    with pytest.raises(CampaignError, match="latitude"):
        thesis.replace(plant="jsbsim:c172p", latitude_deg=100.0)


def test_the_compatibility_check_on_jsbsim_logs_recovers_injected_errors():
    """JSBSim flies a rotating WGS-84 Earth: with the log's latitude and gravity, the
    check recovers known vane, gyro and accelerometer errors under flight-test noise
    within 3 standard errors (measured: 2.4 at most); ignoring the Earth's rotation
    puts ay 19 and p 3.4 standard errors off. The corrected coefficients are closer to
    JSBSim's truth than the uncorrected ones on every record."""
    from pathlib import Path

    from sysid.coefficients.preprocess import preprocess_logs
    from sysid.flighttest.campaign import load_campaign
    from sysid.flighttest.flight import fly_campaign
    from sysid.reconstruction import reconstruct, sensor_error_table

    from ..reconstruction.test_estimator import KNOWN, KNOWN_SCALE, _with_errors

    camp = load_campaign(Path(__file__).parents[2] / "data" / "c172p_tiny.toml")
    logs = [_with_errors(lg, KNOWN, KNOWN_SCALE, noise="flight_test_noise", seed=i)
            for i, lg in enumerate(fly_campaign(camp, sensors="ideal", seed=0))]
    res = reconstruct(logs)
    assert (res.earth["gravity_source"] == "log").all()
    tab = sensor_error_table(res, logs[0])
    assert tab.identified.all() and (tab.error_in_std < 3.0).all(), tab
    flat = sensor_error_table(reconstruct(logs, earth_rotation=False), logs[0])
    assert flat.error_in_std.max() > 10.0, flat
    raw, fixed = preprocess_logs(logs), preprocess_logs(res.logs)
    for name in raw["test_point"].unique():
        r, f = raw[raw.test_point == name], fixed[fixed.test_point == name]
        for c in ("cd", "clift", "cy"):
            err = lambda d: np.sqrt(np.mean((d[c] - d["true_" + c]) ** 2))  # noqa: E731
            assert err(f) < err(r), (name, c, err(f), err(r))


def test_the_plant_with_the_logged_propulsion_reproduces_jsbsims_accelerations(record):
    """The project's equations of motion with the log's mass, whole inertia tensor,
    geometry and propulsion block (``simulate(external=..., inertia_products=...)``, as
    ``fly_logs`` flies another aircraft), evaluated at the logged states with JSBSim's
    true coefficients, give JSBSim's angular accelerations to 1.3e-4 rad/s^2 (measured:
    the plant's own atmosphere, whose dynamic pressure is 0.074 % above JSBSim's at
    5,000 ft). Without the products of inertia the error is 3.7 times that (4.8e-4);
    without the propulsion's moments the pitch acceleration is off by 0.1 rad/s^2."""
    from f16_model.dynamics import plant_flat

    from sysid.coefficients.preprocess import PROP_COLUMNS
    from sysid.flighttest.flightlog import checked_columns
    from sysid.identification.simulation import _STATE_INDEX, _params_of

    d, n = record.data, len(record.data)
    p = _params_of([record], [checked_columns(record)]).broadcast_flat((1,))
    p = {k: (np.repeat(v, n) if np.ndim(v) else v) for k, v in p.items()}
    x = [np.zeros(n)] * 12
    for col, i in _STATE_INDEX.items():
        x[i] = d[col].to_numpy()
    coeffs = np.stack([d["true_" + k].to_numpy()
                       for k in ("cx", "cy", "cz", "cl_ref", "cm_ref", "cn_ref")], 1)
    u = (np.zeros(n), *(d[k].to_numpy() for k in ("elevator_deg", "aileron_deg",
                                                   "rudder_deg", "lef_deg")))
    truth = d[["true_pdot_rps2", "true_qdot_rps2", "true_rdot_rps2"]].to_numpy()

    products = (d["ixy_slugft2"].to_numpy(), d["iyz_slugft2"].to_numpy())

    def rates_dot(external, products):
        q = dict(p)
        if external is not None:
            q["external"] = external
        if products is not None:
            q["products"] = products
        out = plant_flat(tuple(x), u, True, q, "clamp", None, full=False,
                         aero_model=lambda s, c, ctx: coeffs)
        return np.asarray(out["xdot"])[9:12].T

    def rms(err):
        return np.sqrt(np.mean(err ** 2, axis=0))

    prop = d[list(PROP_COLUMNS)].to_numpy().T
    whole = rms(rates_dot(prop, products) - truth).max()
    assert whole < 3e-4
    assert rms(rates_dot(prop, None) - truth).max() > 2 * whole
    assert rms(rates_dot(None, products) - truth)[1] > 0.05


def test_an_identified_cessna_flies_its_jsbsim_logs_in_the_projects_plant():
    """Another aircraft's proof of match: least-squares coefficient models of the
    c172p (5 and 6 terms, fitted to JSBSim's true coefficients of the same records)
    flown by ``fly_logs`` in the project's equations of motion with the logs' mass,
    inertia tensor, geometry and propulsion reproduce JSBSim's responses on the excited
    channels (Theil U measured 0.007 to 0.015; asserted below 0.05)."""
    from pathlib import Path

    from sysid.coefficients.preprocess import preprocess_logs
    from sysid.flighttest.campaign import load_campaign
    from sysid.flighttest.flight import fly_campaign
    from sysid.identification.baselines import OLSRegressor
    from sysid.identification.features import custom
    from sysid.identification.simulation import IdentifiedAeroModel, fly_logs

    camp = load_campaign(Path(__file__).parents[2] / "data" / "c172p_tiny.toml")
    logs = fly_campaign(camp, sensors="ideal", seed=0)
    data = preprocess_logs(logs)
    lon = custom("lon", ("alpha", "alpha**2", "elevator", "qhat", "thrust"))
    lat = custom("lat", ("beta", "aileron", "rudder", "phat", "rhat", "alpha*beta"))
    excited = {"short_period": ("alpha_rad", "q_rps"), "bank_to_bank": ("p_rps", "phi_rad"),
               "dutch_roll": ("beta_rad", "r_rps")}
    # Also with the terms of the effects the campaign declares: the slipstream's
    # (thrust/qbar...), which the flown model evaluates from the flown dynamic pressure
    # and the logged thrust, and alpha-dot's (adothat), for which the plant solves
    # (Theil U measured 0.0065 to 0.012; the short period's alpha 0.0071 against 0.0097
    # and q 0.011 against 0.015 without them).
    for lon_fs, lat_fs in ((lon, lat), (lon.with_effects(camp.aero_effects, "longitudinal"),
                                        lat.with_effects(camp.aero_effects, "lateral"))):
        models = {coef: OLSRegressor(fs, "true_" + target).fit(data) for coef, target, fs in (
            ("CD", "cd", lon_fs), ("CL", "clift", lon_fs), ("Cm", "cm_ref", lon_fs),
            ("CY", "cy", lat_fs), ("Cl", "cl_ref", lat_fs), ("Cn", "cn_ref", lat_fs))}
        model = IdentifiedAeroModel(models)
        assert model.uses_alpha_dot == ("adothat" in lon_fs.expressions)
        for log, rec in zip(logs, fly_logs(logs, aero_model=model)):
            assert not rec.diverged, (lon_fs.name, log.name, rec.reason)
            for ch in excited[log.meta["manoeuvre"]]:
                assert rec.metrics[ch]["theil_u"] < 0.05, (lon_fs.name, log.name, ch,
                                                           rec.metrics[ch])
