"""Ensembles of WNN+XNN pairs (fit_wb_ensemble): the mean of the members, seeds, saving."""

import dataclasses

import numpy as np
import pytest

pytest.importorskip("keras")

from sysid.weight_balance.data import WBSpec, wb_trims  # noqa: E402
from sysid.weight_balance.models import (  # noqa: E402
    ENSEMBLE_SEED_STRIDE,
    XCG_REF,
    WBEnsemble,
    WBModelError,
    WBModels,
    ensemble_seeds,
    fit_wb_ensemble,
    load_wb_models,
    save_wb_models,
)

#: A few LM iterations on a small grid: members that differ, in seconds.
ITER = 5


@pytest.fixture(scope="module")
def small():
    spec = WBSpec(altitudes_ft=(0.0, 20000.0), mach_step=0.0, n_mach=3,
                  weights_lbf=(20000.0, 28000.0), xcgs=(0.25, 0.35), noise_weight_lbf=200.0,
                  noise_xcg=0.015)
    return wb_trims(spec, seed=5)


@pytest.fixture(scope="module")
def ensemble(small):
    return fit_wb_ensemble(small, members=2, seed=2, max_iter=ITER)


def test_seeds_follow_from_the_run_seed():
    assert ensemble_seeds(2, 3) == (2, 2 + ENSEMBLE_SEED_STRIDE, 2 + 2 * ENSEMBLE_SEED_STRIDE)
    assert ensemble_seeds(0, 1) == (0,)


def test_ensemble_is_the_mean_of_its_members(small, ensemble):
    assert len(ensemble) == 2 and ensemble.seeds == ensemble_seeds(2, 2)
    assert ensemble.results["seeds"] == list(ensemble.seeds)
    assert ensemble.envelope == ensemble.members[0].envelope is not None
    mw, mx = ensemble.member_predictions(small)
    assert mw.shape == mx.shape == (2, len(small))
    assert np.ptp(mw, axis=0).max() > 1.0             # the members do differ
    w, x = ensemble.predict(small)
    assert w.shape == x.shape == (len(small),)
    np.testing.assert_allclose(w, mw.mean(axis=0), rtol=1e-12, atol=0)
    # the c.g. from the mean coefficients (not the mean of the members' c.g.)
    cz_k = np.stack([m.implicit(small)[0] for m in ensemble.members])
    cm_k = np.stack([m.implicit(small)[1] for m in ensemble.members])
    cz, cm = ensemble.implicit(small)
    np.testing.assert_allclose(cz, cz_k.mean(axis=0), rtol=1e-12, atol=0)
    np.testing.assert_allclose(cm, cm_k.mean(axis=0), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(x, XCG_REF + cm / cz, rtol=1e-12, atol=0)
    # the fixed weight layer holds for the ensemble's own Cz
    np.testing.assert_allclose(w, -small.qbar_psf * 300.0 * cz / np.cos(small.theta_rad),
                               rtol=1e-12)
    # the Keras mean models (neutral point) give the same coefficients
    from sysid.weight_balance.models import _inputs
    xin, _, _ = _inputs(small)
    np.testing.assert_allclose(np.asarray(ensemble.cz_model(xin))[:, 0], cz, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(ensemble.cm_model(xin))[:, 0], cm, rtol=1e-12,
                               atol=1e-15)


def test_same_seed_same_ensemble(small, ensemble):
    again = fit_wb_ensemble(small, members=2, seed=2, max_iter=ITER)
    for a, b in zip(ensemble.predict(small), again.predict(small)):
        assert np.array_equal(a, b)
    assert again.results == ensemble.results


def test_one_member_is_the_single_network(small, ensemble):
    """K=1 with seed 2 is fit_wb(seed=2): the first member of the seed-2 ensemble."""
    one = fit_wb_ensemble(small, members=1, seed=2, max_iter=ITER)
    single = ensemble.members[0]
    for a, b in zip(one.predict(small), single.predict(small)):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=0)
    for a, b in zip(one.implicit(small), single.implicit(small)):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=0)
    assert one.results["members"] == [single.results] and one.seeds == (2,)


@pytest.mark.parametrize("k", [0, -1, 2.0, True, "5", None])
def test_bad_number_of_members(small, k):
    with pytest.raises(WBModelError, match="members >= 1"):
        fit_wb_ensemble(small, members=k)


def test_bad_members_and_seed(small, ensemble):
    with pytest.raises(WBModelError, match="at least one member"):
        WBEnsemble([])
    with pytest.raises(WBModelError, match="must be WBModels"):
        WBEnsemble([ensemble.members[0], object()])
    with pytest.raises(WBModelError, match="3 seeds for 2 members"):
        WBEnsemble(ensemble.members, seeds=(0, 1, 2))
    with pytest.raises(WBModelError, match="seed must be an integer >= 0"):
        ensemble_seeds(-1, 2)
    m = ensemble.members[0]
    other = WBModels(m.wnn, m.cz_model, m.xnn, m.cm_model, m.results,
                     dataclasses.replace(m.envelope, alpha_deg=(0.0, 1.0)), m.norm)
    with pytest.raises(WBModelError, match="different training sets"):
        WBEnsemble([m, other])


def test_save_and_load_predict_identically(small, ensemble, tmp_path):
    save_wb_models(ensemble, tmp_path / "ens")
    back = load_wb_models(tmp_path / "ens")
    assert isinstance(back, WBEnsemble) and len(back) == 2
    for a, b in zip(ensemble.predict(small), back.predict(small)):
        assert np.array_equal(a, b)
    for a, b in zip(ensemble.implicit(small), back.implicit(small)):
        assert np.array_equal(a, b)
    assert back.envelope == ensemble.envelope and back.results == ensemble.results
    assert back.seeds == ensemble.seeds


def test_saved_networks_carry_the_code_fingerprint_and_provenance(ensemble, tmp_path):
    import json

    from sysid.provenance import code_fingerprint
    from sysid.weight_balance.models import saved_wb_record

    save_wb_models(ensemble, tmp_path / "ens")
    meta = json.loads((tmp_path / "ens" / "wb_models.json").read_text())
    assert meta["code_fingerprint"] == code_fingerprint("weight_balance")
    for key in ("commit", "versions", "command", "cpu_count", "started", "ended"):
        assert key in meta["provenance"], key
    rec = saved_wb_record(tmp_path / "ens")
    assert rec["stale"] is False and rec["provenance"] == meta["provenance"]
    # other code (or a save from before fingerprints): stale
    meta["code_fingerprint"] = "0" * 16
    (tmp_path / "ens" / "wb_models.json").write_text(json.dumps(meta))
    assert saved_wb_record(tmp_path / "ens")["stale"] is True
    (tmp_path / "ens" / "wb_models.json").write_text("{}")
    assert saved_wb_record(tmp_path / "ens") == {
        "code_fingerprint": None, "current": code_fingerprint("weight_balance"),
        "stale": True, "provenance": None}


def test_estimator_and_neutral_point_accept_an_ensemble(small, ensemble):
    """The consumers of WBModels take the ensemble: neutral points from its mean Cz and
    Cm_ref, in-flight estimates through its predict."""
    import pandas as pd

    from f16_model.units import G_DYNAMICS_FPS2
    from sysid.flighttest.flightlog import FlightLog
    from sysid.weight_balance.inflight import estimate_weight_balance
    from sysid.weight_balance.neutral_point import network_neutral_point

    sub = small.iloc[::5]
    auto = network_neutral_point(ensemble, sub, "autodiff")
    fd = network_neutral_point(ensemble, sub, "fd", step_deg=1e-4)
    np.testing.assert_allclose(auto, fd, atol=1e-6)
    # a level trim held for 20 s as a flight log, inside the training envelope
    r = small.iloc[int(np.argmin(np.abs(small.gamma_rad.to_numpy())))]
    t = np.arange(2001) * 0.01
    cols = {"t_s": t, "alpha_rad": r.alpha_rad, "mach": r.mach, "alt_ft": r.alt_ft,
            "qbar_psf": r.qbar_psf, "phi_rad": 0.0, "theta_rad": r.theta_rad, "p_rps": 0.0,
            "q_rps": 0.0, "r_rps": 0.0, "az_fps2": -G_DYNAMICS_FPS2 * np.cos(r.theta_rad),
            "elevator_deg": r.elevator_deg}
    log = FlightLog(pd.DataFrame({c: np.broadcast_to(v, t.shape) for c, v in cols.items()}),
                    {"test_point": "held"})
    est = estimate_weight_balance(log, ensemble, load_factor="steady")
    # the estimator's inputs: gamma = theta - alpha (wings level, no sideslip)
    cond = pd.DataFrame({"mach": [r.mach], "alpha_deg": [np.degrees(r.alpha_rad)],
                         "elevator_deg": [r.elevator_deg],
                         "gamma_deg": [np.degrees(r.theta_rad - r.alpha_rad)],
                         "qbar_psf": [r.qbar_psf], "theta_rad": [r.theta_rad]})
    w, x = ensemble.predict(cond)
    assert len(est.segments) == 1
    np.testing.assert_allclose(est.segments.weight_lbf, w, rtol=1e-9)
    np.testing.assert_allclose(est.segments.xcg, x, rtol=1e-9)
