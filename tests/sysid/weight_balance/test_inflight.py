"""In-flight weight and balance: steady-segment detector and estimator on simulated logs."""

import numpy as np
import pytest

pytest.importorskip("keras")

from sysid.errors import FlightLogError  # noqa: E402
from sysid.flighttest.flightlog import FlightLog  # noqa: E402
from sysid.weight_balance.data import (  # noqa: E402
    WBDataError,
    WBEnvelopeError,
    WBSpec,
    training_spec,
    wb_trims,
)
from sysid.weight_balance.inflight import (  # noqa: E402
    NoSteadySegmentError,
    SteadyDetector,
    WBFlightPhase,
    estimate_weight_balance,
    simulate_wb_flights,
)
from sysid.weight_balance.models import fit_wb  # noqa: E402
from sysid.weight_balance.report import TARGETS  # noqa: E402

#: The truth the estimator is not told (off the training grid of weights and c.g.).
WEIGHT_LBF, XCG = 25300.0, 0.31


@pytest.fixture(scope="module")
def models():
    return fit_wb(wb_trims(training_spec(climb_gamma_deg=(10.0,)), seed=0), method="lm", seed=0)


@pytest.fixture(scope="module")
def flights():
    """Climb (+5 deg), cruise, descent (-3 deg), each with an elevator and an aileron
    doublet, through the flight-test sensor noise (no biases)."""
    return simulate_wb_flights(WEIGHT_LBF, XCG, sensors="flight_test_noise", seed=3)


def _manoeuvre_windows(phase_log):
    # doublet inputs last 2 s; allow 3 s for the short-period and roll transients
    return [(25.0, 30.0), (55.0, 60.0)]


@pytest.mark.slow          # uses the trained networks (143 s fixture)
def test_estimates_agree_with_the_hidden_truth(models, flights):
    """Every segment within the paper-derived p99 figures (180 lbf, 1 % cbar)."""
    for log in flights:
        est = estimate_weight_balance(log, models)
        seg = est.segments
        assert len(seg) >= 2, log.name
        for a, b in _manoeuvre_windows(log):
            assert not ((seg.t_start_s < b) & (seg.t_end_s > a)).any(), (log.name, seg)
        assert np.all(np.abs(seg.weight_lbf - WEIGHT_LBF) < TARGETS["weight_p99_lbf"]), seg
        assert np.all(np.abs(seg.xcg - XCG) < TARGETS["xcg_p99"]), seg
        # time stamps: every sample estimate lies inside its segment
        s = est.samples.merge(seg.reset_index(names="segment"), on="segment")
        assert ((s.t_s >= s.t_start_s) & (s.t_s <= s.t_end_s)).all()
        assert seg.n_samples.sum() == len(est.samples)


@pytest.mark.slow          # uses the trained networks (143 s fixture)
def test_steady_formula_is_worse_in_a_fixed_thrust_climb(models, flights):
    """The paper's cos(theta) load factor is exact only in steady flight; the climb at
    fixed thrust drifts (phugoid), which the measured load factor absorbs."""
    climb = flights[0]
    meas = estimate_weight_balance(climb, models).segments
    steady = estimate_weight_balance(climb, models, load_factor="steady").segments
    assert (np.abs(meas.weight_lbf - WEIGHT_LBF).max()
            < np.abs(steady.weight_lbf - WEIGHT_LBF).max())
    np.testing.assert_allclose(meas.xcg, steady.xcg, rtol=0, atol=0)   # c.g. unaffected


def _replace(log, **cols):
    d = log.data.copy()
    for k, v in cols.items():
        d[k] = v(d) if callable(v) else v
    return FlightLog(d, dict(log.meta))


def test_detector_drops_a_bank_excursion(flights):
    """A 5-deg bank held over 30-40 s in an otherwise steady record: no segment may
    include it, the steady parts on either side are found."""
    cruise = simulate_wb_flights(WEIGHT_LBF, XCG, phases=(
        WBFlightPhase("cruise", 0.75, 25000.0, 0.0, 70.0, -1.0, -1.0),), sensors="ideal")[0]
    banked = _replace(cruise, phi_rad=lambda d: np.where((d.t_s >= 30) & (d.t_s < 40),
                                                         np.radians(5.0), d.phi_rad))
    det = SteadyDetector()
    col = {c: banked.data[c].to_numpy() for c in banked.data.columns}
    seg, crit, _ = det.segments(col, 0.01)
    assert len(seg) == 2
    # window 4 s (2 s each side) and a 2-deg limit on the mean |phi|: 40 % of the window
    h, allowed = 2.0, 0.4 * 4.0
    np.testing.assert_allclose(seg.t_end_s.iloc[0], 30.0 - h + allowed - 0.01, atol=0.011)
    np.testing.assert_allclose(seg.t_start_s.iloc[1], 40.0 + h - allowed, atol=0.011)
    np.testing.assert_allclose(seg.t_start_s.iloc[0], h, atol=1e-9)   # window edge


@pytest.mark.slow          # uses the trained networks (143 s fixture)
def test_no_steady_segment_is_a_clear_error(models, flights):
    turning = _replace(flights[1], phi_rad=np.radians(30.0))
    with pytest.raises(NoSteadySegmentError, match=r"phi\| <= 2.0 deg: fails on 100 %"):
        estimate_weight_balance(turning, models)
    with pytest.raises(WBDataError, match="window_s must be a positive number"):
        SteadyDetector(window_s=0.0)


@pytest.mark.slow          # uses the trained networks (143 s fixture)
def test_nan_and_missing_channels_are_clear_errors(models, flights):
    log = flights[1]
    bad = log.data.copy()
    bad.loc[500, "alpha_rad"] = np.nan
    with pytest.raises(FlightLogError, match=r"'alpha_rad' has 1 NaN/inf sample.*row 500"
                       ) as info:
        estimate_weight_balance(FlightLog(bad, log.meta), models)
    t500 = float(log.data["t_s"].iloc[500])
    assert f"(t = {t500!r} s)" in str(info.value) and "np." not in str(info.value)
    with pytest.raises(FlightLogError, match="az_fps2"):
        estimate_weight_balance(FlightLog(log.data.drop(columns="az_fps2"), log.meta), models)
    # no mass columns are needed: they are the unknowns
    est = estimate_weight_balance(FlightLog(log.data.drop(columns=["mass_slug", "xcg_cbar"]),
                                            log.meta), models)
    assert len(est.segments) >= 1


@pytest.mark.slow          # uses the trained networks (143 s fixture)
def test_outside_the_training_envelope(models, flights):
    high = _replace(flights[1], alt_ft=lambda d: d.alt_ft + 20000.0)      # 45,000 ft
    with pytest.raises(WBEnvelopeError, match=r"altitude 45\d+ ft outside 0-40000 ft"):
        estimate_weight_balance(high, models)
    est = estimate_weight_balance(high, models, outside="drop")
    assert est.segments.empty and len(est.dropped) >= 1
    assert est.dropped.reason.str.contains("altitude").all()
    with pytest.raises(WBDataError, match=r"outside the weight-and-balance envelope 0-40000"):
        WBSpec(altitudes_ft=(45000.0,), mach_step=0.05, weights_lbf=(2e4,), xcgs=(0.3,))
    with pytest.raises(WBDataError, match="thrust setting"):
        WBSpec(altitudes_ft=(0.0,), mach_step=0.05, weights_lbf=(2e4,), xcgs=(0.3,),
               thrusts=("full",))


def test_same_seed_same_result():
    spec = WBSpec(altitudes_ft=(0.0, 20000.0), mach_step=0.0, n_mach=3,
                  weights_lbf=(20000.0, 28000.0), xcgs=(0.25, 0.35), noise_weight_lbf=200.0,
                  noise_xcg=0.015)
    a, b, c = wb_trims(spec, seed=5), wb_trims(spec, seed=5), wb_trims(spec, seed=6)
    assert a.equals(b) and not np.array_equal(a.weight_label_lbf, c.weight_label_lbf)
    m1 = fit_wb(a, seed=1, max_iter=20)
    m2 = fit_wb(b, seed=1, max_iter=20)
    w1, x1 = m1.predict(a)
    w2, x2 = m2.predict(a)
    assert np.array_equal(w1, w2) and np.array_equal(x1, x2)
    l1 = simulate_wb_flights(WEIGHT_LBF, XCG, phases=(WBFlightPhase("c", 0.6, 10000.0, 0.0,
                                                                    3.0),), seed=2)
    l2 = simulate_wb_flights(WEIGHT_LBF, XCG, phases=(WBFlightPhase("c", 0.6, 10000.0, 0.0,
                                                                    3.0),), seed=2)
    assert l1[0].equals(l2[0])


@pytest.mark.slow          # uses the trained networks (143 s fixture)
def test_command_line_estimates_from_files(models, flights, tmp_path, capsys):
    import pandas as pd

    from sysid.flighttest.logfiles import write_parquet
    from sysid.weight_balance.estimate import main
    from sysid.weight_balance.inflight import ESTIMATOR_COLUMNS
    from sysid.weight_balance.models import save_wb_models

    save_wb_models(models, tmp_path / "nets")
    cruise = flights[1]
    write_parquet(cruise, tmp_path / "cruise.parquet")
    cruise.data[list(ESTIMATOR_COLUMNS)].to_csv(tmp_path / "cruise.csv", index=False)
    out = tmp_path / "segments.csv"
    assert main([str(tmp_path / "cruise.parquet"), str(tmp_path / "cruise.csv"),
                 "--models", str(tmp_path / "nets"), "--csv", str(out)]) == 0
    got = pd.read_csv(out)
    ref = estimate_weight_balance(cruise, models).segments
    for name in ("cruise.parquet", "cruise.csv"):
        part = got[got.log.str.endswith(name)]
        np.testing.assert_allclose(part.weight_lbf, ref.weight_lbf, rtol=1e-9)   # CSV text
        np.testing.assert_allclose(part.xcg, ref.xcg, rtol=1e-9)
    assert "weight_lbf" in capsys.readouterr().out
    # bad input: exit code 2 and the reason
    assert main([str(tmp_path / "missing.parquet"), "--models", str(tmp_path / "nets")]) == 2
    assert "no such Parquet file" in capsys.readouterr().err
    assert main([str(tmp_path / "cruise.csv"), "--models", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err
    assert "cannot load" in err and "--train" in err


@pytest.mark.slow          # uses the trained networks (143 s fixture)
def test_command_line_train_announces_each_phase(models, flights, tmp_path, monkeypatch,
                                                 capsys):
    """``--train`` with the training itself replaced by the module's trained networks:
    each phase writes its stage line (plain lines: stderr is not a terminal here), the
    networks are saved, then used."""
    from sysid.flighttest.logfiles import write_parquet
    from sysid.weight_balance import data, estimate
    from sysid.weight_balance import models as models_module

    seen = {}

    def fake_trims(spec, seed=0, chunk=20000, progress=None):
        seen.update(seed=seed, chunk=chunk)
        for done in (2000, 4000, 6000, 7488):
            progress(done, 7488)
        return wb_trims(WBSpec(altitudes_ft=(0.0,), mach_step=0.0, n_mach=2,
                               weights_lbf=(20000.0,), xcgs=(0.3,)))

    monkeypatch.setattr(data, "wb_trims", fake_trims)
    monkeypatch.setattr(models_module, "fit_wb", lambda train, **kw: models)
    write_parquet(flights[1], tmp_path / "cruise.parquet")
    nets = tmp_path / "nets"
    assert estimate.main([str(tmp_path / "cruise.parquet"), "--models", str(nets), "--train",
                          "--seed", "4"]) == 0
    err = capsys.readouterr().err
    stages = [f"cruise.parquet: {len(flights[1].data)} samples",
              "holds no networks: training them",
              "generating training trims: done: 7488/7488 trims",
              "training WNN (weight), then XNN (c.g.)",
              f"WNN {models.results['wnn']['iterations']} iterations",
              f"networks saved into {nets}"]
    at = [err.find(s) for s in stages]
    assert all(i >= 0 for i in at) and at == sorted(at), err
    assert "\r" not in err and seen == {"seed": 4, "chunk": 2000}
    assert (nets / "wb_models.json").is_file()
