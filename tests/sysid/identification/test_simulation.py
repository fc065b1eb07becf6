"""Proof of match: flying logs again with the tables and with identified models."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from f16_model import Controls, State, aero_coefficients
from sysid.errors import FlightLogError
from sysid.flighttest.flightlog import FlightLog
from sysid.identification.simulation import (
    CHANNELS,
    DivergenceLimits,
    IdentifiedAeroModel,
    SimulationError,
    fly_logs,
)


class _TableCoefficient:
    """An 'identified' model that is the truth: the tables' coefficient of one target,
    from the modelling columns (default geometry, as the quick campaign flies)."""

    _memo = {}      # the six models see one columns dict per call: one table pass

    def __init__(self, target, nan_above_mach=None):
        self.target = target
        self.nan_above_mach = nan_above_mach

    def predict(self, cols):
        key, value = self._memo.get("last", (None, None))
        if key is not cols:
            value = self._coefficients(cols)
            self._memo["last"] = (cols, value)
        out = np.asarray(value[self.target], float)
        if self.nan_above_mach is not None:
            out = np.where(np.asarray(cols["mach"]) > self.nan_above_mach, np.nan, out)
        return out

    @staticmethod
    def _coefficients(cols):
        n = np.asarray(cols["alpha_rad"]).shape[0]
        z = np.zeros(n)
        state = State(z, z, cols["alt_ft"], cols["phi_rad"], cols["theta_rad"],
                      cols["psi_rad"], cols["vt_fps"], cols["alpha_rad"], cols["beta_rad"],
                      cols["p_rps"], cols["q_rps"], cols["r_rps"])
        controls = Controls(cols["thrust_lbf"], cols["elevator_deg"], cols["aileron_deg"],
                            cols["rudder_deg"], cols["lef_deg"])
        c = aero_coefficients(state, controls, out_of_range="clamp")
        a = np.asarray(cols["alpha_rad"])
        return {"cd": -c.cx * np.cos(a) - c.cz * np.sin(a),
                "clift": c.cx * np.sin(a) - c.cz * np.cos(a),
                "cy": c.cy, "cl_ref": c.cl, "cm_ref": c.cm_ref, "cn_ref": c.cn_ref}


class _Unstable(_TableCoefficient):
    """The tables' Cm plus a destabilising 2.0 per rad of alpha above 0.05 rad."""

    def predict(self, cols):
        return super().predict(cols) + 2.0 * (np.asarray(cols["alpha_rad"]) - 0.05)


_TARGETS = {"CD": "cd", "CL": "clift", "Cm": "cm_ref", "CY": "cy", "Cl": "cl_ref",
            "Cn": "cn_ref"}


def _truth_models(**kw):
    return {c: _TableCoefficient(t, **kw) for c, t in _TARGETS.items()}


@pytest.fixture(scope="module")
def short_logs(ideal_logs):
    """The quick campaign's ideal-sensor logs cut to 8 s: the 5 s trimmed hold and the
    input (the tests' cost is the RK4 loop, proportional to the record length)."""
    return [FlightLog(log.data[log.data["t_s"] <= 8.0].reset_index(drop=True), log.meta)
            for log in ideal_logs]


def test_flying_the_tables_reproduces_ideal_logs(short_logs):
    """From the logged trimmed hold, with the logged surfaces, thrust and flap, the tables
    give the logged flight back to integration accuracy: Theil U <= 1e-3 on every
    channel, alpha RMSE <= 2e-5 rad (measured on the full 20 s records with the flap law:
    Theil U at most 2.1e-4, alpha RMSE at most 4.9e-6 rad)."""
    recs = fly_logs(short_logs)
    assert [r.name for r in recs] == [log.meta["test_point"] for log in short_logs]
    for r in recs:
        assert not r.diverged and r.metrics is not None
        for ch in CHANNELS:
            assert r.metrics[ch]["theil_u"] <= 1e-3, (r.name, ch, r.metrics[ch])
            # ideal sensors: the logged channel is the truth
            assert r.metrics[ch]["rmse_vs_truth"] == pytest.approx(r.metrics[ch]["rmse"],
                                                                   rel=1e-9, abs=1e-15)
        assert r.metrics["alpha_rad"]["rmse"] <= 2e-5
    short = [r for r in recs if r.manoeuvre == "short_period"]
    assert short and all(r.goal_channels == ("alpha_rad", "q_rps") for r in short)


def test_identified_model_of_the_truth_flies_as_the_tables(short_logs):
    """Six coefficient models that return the tables' CD, CL, CY, Cl, Cm_ref, Cn_ref fly
    the same flight as the tables: the stability-to-body conversion is exact (1e-9 rad)."""
    logs = short_logs[:3]
    tables = fly_logs(logs)
    ident = fly_logs(logs, IdentifiedAeroModel(_truth_models()))
    for a, b in zip(tables, ident):
        assert_allclose(b.flown.to_numpy(), a.flown.to_numpy(), rtol=0, atol=1e-9)


def test_a_failing_or_diverging_model_is_a_result(short_logs):
    """A model that returns NaN above Mach 0.6 marks those flights diverged; the others
    are flown as with the truth. A destabilising Cm diverges and says when and why."""
    logs = short_logs[:2]          # short periods at Mach 0.5 and 0.65
    recs = fly_logs(logs, IdentifiedAeroModel(_truth_models(nan_above_mach=0.6)))
    fast = [log.meta["mach"] > 0.6 for log in logs]
    assert any(fast) and not all(fast)
    for r, f in zip(recs, fast):
        assert r.diverged is f
        if f:
            assert r.metrics is None and "the model failed" in r.reason
            assert "returned NaN" in r.reason
        else:
            assert r.metrics["alpha_rad"]["theil_u"] <= 1e-3

    models = _truth_models()

    models["Cm"] = _Unstable("cm_ref")
    recs = fly_logs(logs[:1], IdentifiedAeroModel(models))
    r = recs[0]
    assert r.diverged and r.metrics is None and 0 < r.diverged_at_s < 15
    assert "alpha" in r.reason
    assert r.to_dict()["diverged_at_s"] == r.diverged_at_s
    # the limits are data: a tighter alpha range flags the tables' own flight
    tight = DivergenceLimits(alpha_deg=(-20.0, np.degrees(logs[0].data["alpha_rad"].iloc[0])))
    r = fly_logs(logs[:1], limits=tight)[0]
    assert r.diverged and "exceeded" in r.reason


def test_bad_input(short_logs):
    models = _truth_models()
    del models["Cn"]
    with pytest.raises(SimulationError, match="missing \\['Cn'\\]"):
        fly_logs(short_logs[:1], IdentifiedAeroModel(models))
    with pytest.raises(SimulationError, match="at least one log"):
        fly_logs([])
    with pytest.raises(SimulationError, match="init_window_s"):
        fly_logs(short_logs[:1], init_window_s=-1)
    log = short_logs[0]
    data = log.data.copy()
    data.loc[10, "q_rps"] = np.nan
    with pytest.raises(FlightLogError, match="q_rps"):
        fly_logs([FlightLog(data, log.meta)])


def test_decoupled_mode_takes_the_other_axis_from_the_log(short_logs):
    """Decoupled: a lateral manoeuvre flies only the lateral axis (the longitudinal
    states follow the log), so a destabilising Cm that wrecks the free flight leaves it
    untouched; prescribed channels carry no metric; the tables still match."""
    lateral = [log for log in short_logs if log.meta["manoeuvre"] == "bank_to_bank"][:1]
    short = [log for log in short_logs if log.meta["manoeuvre"] == "short_period"][:1]
    recs = fly_logs(lateral + short, mode="decoupled")
    lat, sp = recs
    assert lat.prescribed == ("vt_fps", "alpha_rad", "theta_rad", "q_rps", "alt_ft")
    assert lat.metrics["alpha_rad"] is None and lat.metrics["q_rps"] is None
    assert lat.metrics["p_rps"]["theil_u"] <= 1e-3
    assert np.array_equal(lat.flown["alpha_rad"].to_numpy(),
                          lateral[0].data["alpha_rad"].to_numpy())
    assert sp.prescribed == ("beta_rad", "phi_rad", "psi_rad", "p_rps", "r_rps")
    assert sp.metrics["q_rps"]["theil_u"] <= 1e-3
    models = _truth_models()

    models["Cm"] = _Unstable("cm_ref")
    aero = IdentifiedAeroModel(models)
    assert fly_logs(lateral, aero)[0].diverged
    dec = fly_logs(lateral, aero, mode="decoupled")[0]
    assert not dec.diverged and dec.metrics["p_rps"]["theil_u"] <= 1e-3
    with pytest.raises(SimulationError, match="mode must be"):
        fly_logs(lateral, mode="both")


def test_flap_from_the_law_or_the_log(short_logs):
    """Both flap sources give the tables' flight back (the law reproduces the logged
    flap when the state matches); anything else is an error."""
    log = short_logs[:1]
    for flap in ("law", "logged"):
        r = fly_logs(log, flap=flap)[0]
        assert max(m["theil_u"] for m in r.metrics.values()) <= 1e-3, flap
    with pytest.raises(SimulationError, match="flap must be"):
        fly_logs(log, flap="dynamic")


def test_one_coefficient_at_a_time_with_the_tables_for_the_others(short_logs):
    """others='tables': the missing coefficients are the truth, so a model of one
    coefficient alone is flown (the diagnosis of a mismatch). With the truth's own Cm
    as that model, the flight equals the tables' (1e-9 rad); with a biased Cm it does not."""
    logs = short_logs[:1]
    tables = fly_logs(logs)[0]
    one = fly_logs(logs, IdentifiedAeroModel({"Cm": _TableCoefficient("cm_ref")},
                                             others="tables"))[0]
    assert_allclose(one.flown.to_numpy(), tables.flown.to_numpy(), rtol=0, atol=1e-9)

    class _Biased(_TableCoefficient):
        def predict(self, cols):
            return super().predict(cols) + 0.002

    off = fly_logs(logs, IdentifiedAeroModel({"Cm": _Biased("cm_ref")}, others="tables"))[0]
    assert off.metrics["alpha_rad"]["theil_u"] > 10 * one.metrics["alpha_rad"]["theil_u"]
    with pytest.raises(SimulationError, match="others must be"):
        fly_logs(logs, IdentifiedAeroModel({}, others="truth"))


def test_the_tables_meet_the_part60_tolerances_and_the_accelerometer_is_flown(short_logs,
                                                                            ideal_logs):
    """Flown with its own tables, every record meets its Part 60 test; the flown normal
    acceleration at the accelerometer is the logged one (ideal sensors) to 5e-4 g,
    integration accuracy (measured 1.6e-4 g; the Part 60 tolerance is 0.1 g)."""
    from sysid.identification.simulation import NZ_CHANNEL

    recs = fly_logs(short_logs)
    for r in recs:
        assert_allclose(r.flown[NZ_CHANNEL], r.logged[NZ_CHANNEL], rtol=0, atol=5e-4)
        if r.manoeuvre in ("short_period", "bank_to_bank"):
            assert r.part60_met, (r.name, r.part60)
            assert r.to_dict()["part60"][0]["test"] in ("short_period", "roll_response")
        else:
            # Cut at 8 s, a Dutch roll has no free response to measure: not met, said why.
            assert r.part60_met is False and "samples after its input" in r.part60[0]["error"]
    dutch = next(log for log in ideal_logs if log.meta["manoeuvre"] == "dutch_roll")
    (r,) = fly_logs([dutch])
    (check,) = r.part60
    assert check["met"] and check["test"] == "dutch_roll"
    flown, logged = check["details"]["flown"], check["details"]["logged"]
    assert_allclose(flown["period_s"], logged["period_s"], rtol=1e-3)
    assert_allclose(flown["damping_ratio"], logged["damping_ratio"], atol=1e-3)
    assert 1.0 < logged["period_s"] < 6.0 and 0 < logged["damping_ratio"] < 0.5
    # Decoupled flights are half prescribed: no Part 60 test.
    (dec,) = fly_logs([dutch], mode="decoupled")
    assert dec.part60 is None and dec.part60_met is None


class _LagCm(_TableCoefficient):
    """The tables' Cm plus ``k * alphadot_hat`` (a downwash-lag term); it names its
    columns as a fitted model does, and keeps the last ones it saw."""

    def __init__(self, k):
        super().__init__("cm_ref")
        from sysid.identification.features import custom
        self.k = k
        self.features = custom("cm_adot", ("alpha", "adothat"))
        self.seen = None

    def predict(self, cols):
        self.seen = cols
        return super().predict(cols) + self.k * np.asarray(cols["alphadot_hat"])


def test_a_model_with_alpha_dot_is_flown_at_the_plant_s_alpha_dot(short_logs):
    """A model that reads ``alphadot_hat`` makes the plant solve for alpha-dot: it sees
    ``alpha_dot cbar/(2V)`` of the plant's own alpha-dot (1e-12); with a zero term it
    flies as the tables (1e-9), and a damping term (-20 per unit alphadot_hat) lowers
    the pitch-rate excursion of a short period without diverging it."""
    from f16_model import AircraftParams, plant

    assert IdentifiedAeroModel({"Cm": _LagCm(0.0)}, others="tables").uses_alpha_dot
    assert not IdentifiedAeroModel(_truth_models()).uses_alpha_dot
    logs = [lg for lg in short_logs if lg.meta["manoeuvre"] == "short_period"][:1]
    tables = fly_logs(logs)[0]
    zero = fly_logs(logs, IdentifiedAeroModel({"Cm": _LagCm(0.0)}, others="tables"))[0]
    assert_allclose(zero.flown.to_numpy(), tables.flown.to_numpy(), rtol=0, atol=1e-9)
    lag = _LagCm(-20.0)
    flown = fly_logs(logs, IdentifiedAeroModel({"Cm": lag}, others="tables"))[0]
    assert not flown.diverged
    q_lag, q_tab = np.ptp(flown.flown["q_rps"]), np.ptp(tables.flown["q_rps"])
    assert q_lag < 0.98 * q_tab, (q_lag, q_tab)
    # the plant's alpha-dot is what the model saw
    d = logs[0].data.iloc[::100]
    col = {k: d[k].to_numpy(float) for k in d.columns}
    z = np.zeros(len(d))
    s = State(z, z, col["alt_ft"], col["phi_rad"], col["theta_rad"], col["psi_rad"],
              col["vt_fps"], col["alpha_rad"], col["beta_rad"], col["p_rps"],
              col["q_rps"] + 0.05, col["r_rps"])
    c = Controls(col["thrust_lbf"], col["elevator_deg"], col["aileron_deg"],
                 col["rudder_deg"], col["lef_deg"])
    out = plant(s, c, AircraftParams(), aero_model=IdentifiedAeroModel({"Cm": lag},
                                                                        others="tables"))
    cbar = AircraftParams().cbar_ft
    assert_allclose(lag.seen["alphadot_hat"], out.xdot[:, 7] * cbar / (2 * s.vt_fps),
                    rtol=1e-12, atol=1e-15)
