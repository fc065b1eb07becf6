"""Structured weight-and-balance networks trained by Levenberg–Marquardt."""

import numpy as np
import pytest

pytest.importorskip("keras")

from sysid.weight_balance.data import training_spec, wb_trims  # noqa: E402
from sysid.weight_balance.models import WBModelError, fit_wb  # noqa: E402


@pytest.fixture(scope="module")
def trained():
    train = wb_trims(training_spec(), seed=0)
    return train, fit_wb(train, method="lm", seed=0, max_iter=200)


def test_lm_stops_at_the_noise_floor(trained):
    _, m = trained
    assert m.results["wnn"]["reason"] == "noise_floor"
    assert m.results["xnn"]["reason"] == "noise_floor"
    assert m.results["wnn"]["rmse_lbf"] <= 200.0 and m.results["xnn"]["rmse_cbar"] <= 0.015


def test_errors_against_the_truth_of_the_training_trims(trained):
    """Measured (seed 0): weight RMSE 47 lbf, 99th percentile 149 lbf; c.g. 99th
    percentile 0.81 % cbar, all below the label noise (200 lbf, 1.5 % cbar) and the
    paper-derived targets (180 lbf, 1 % cbar)."""
    train, m = trained
    w, x = m.predict(train)
    assert np.percentile(np.abs(w - train.weight_lbf), 99) < 180.0
    assert np.percentile(np.abs(x - train.xcg), 99) < 0.010
    assert np.sqrt(np.mean((w - train.weight_lbf) ** 2)) < 100.0


def test_fixed_layers_are_real_and_implicit_coefficients_readable(trained):
    train, m = trained
    n_trainable = sum(int(np.prod(v.shape)) for v in m.xnn.trainable_variables)
    assert n_trainable == (4 * 7 + 7) + (7 * 7 + 7) + (7 + 1)     # XNN's own part only
    assert not m.cz_model.trainable
    cz, cm = m.implicit(train)
    # the implicit Cz and Cm_ref approximate the plant's (measured max error ~0.0105)
    assert np.abs(cz - train.cz).max() < 0.03 and np.abs(cm - train.cm_ref).max() < 0.03
    # the fixed layer is the physics: W from the implicit Cz
    w, _ = m.predict(train)
    np.testing.assert_allclose(w, -train.qbar_psf * 300.0 * cz / np.cos(train.theta_rad),
                               rtol=1e-12)


def test_bad_method(trained):
    train, _ = trained
    with pytest.raises(WBModelError, match="method"):
        fit_wb(train, method="sgd")


@pytest.mark.slow          # 200 s; the wb stages have their own tests
def test_quick_weight_balance_report(tmp_path):
    from sysid.compare import main
    from sysid.weight_balance.report import TARGETS

    out = tmp_path / "wb"
    assert main(["weight-balance", "--preset", "quick", "--out", str(out), "--quiet"]) == 0
    import json
    s = json.loads((out / "summary.json").read_text())
    for f in ("report.md", "report.html", "figures/wb_error_maps.png",
              "figures/wb_error_histograms.png"):
        assert (out / f).is_file()
    for f in ("figures/np_error_map.png", "figures/np_error_histogram.png",
              "figures/wb_in_flight.png"):
        assert (out / f).is_file()
    lm, adam = s["results"]["lm"]["evaluation"], s["results"]["adam"]["evaluation"]
    assert lm["weight_p99_lbf"] < adam["weight_p99_lbf"]      # LM beats 300 Adam epochs
    assert lm["weight_p99_lbf"] < 400.0 and lm["xcg_p99"] < 0.025
    # the headline ensemble: member 0 is the single network, the spread over its members
    ens = s["results"]["lm_ensemble"]
    assert s["config"]["ensemble_seeds"] == [0, 1000] and len(ens["members"]) == 2
    assert ens["members"][0]["evaluation"] == lm
    assert set(ens["spread"]) == {"evaluation", "training_vs_truth", "climb_evaluation"}
    for k, sp in ens["spread"]["evaluation"].items():
        vals = [m["evaluation"][k] for m in ens["members"]]
        assert sp["min"] == min(vals) and sp["max"] == max(vals)
        np.testing.assert_allclose(sp["mean"], np.mean(vals), rtol=1e-12)
    assert ens["evaluation"]["weight_p99_lbf"] < 400.0
    # the one-part WXNN (measured on quick: 217 lbf, 1.06 % cbar at p99)
    wx = s["results"]["wxnn_lm"]["evaluation"]
    assert wx["weight_p99_lbf"] < 400.0 and wx["xcg_p99"] < 0.025
    # neutral point on the evaluation set (measured on quick: 96.5 % within 5 % MAC)
    npr = s["results"]["neutral_point"]["lm"]
    assert npr["xn_nn_fd_1deg"]["within_5pct_mac"] > 0.9
    assert npr["xn_ref_small"]["within_5pct_mac"] > 0.95
    md = (out / "report.md").read_text()
    assert f"{TARGETS['weight_p99_lbf']:.5g}" in md
    # In flight with biased sensors, corrected by the compatibility check first: within
    # the p99 targets (measured on quick, seed 0: 29 lbf, 0.14 % cbar).
    segs = s["results"]["in_flight"]["flight_test+compat/lm_climb/measured"]
    assert max(abs(r["weight_error_lbf"]) for r in segs) < TARGETS["weight_p99_lbf"]
    assert max(abs(r["xcg_error"]) for r in segs) < TARGETS["xcg_p99"]
    comp = s["results"]["in_flight_compat"]["flight_test"]
    assert comp["vane_correction_error_deg"]["alpha_rad"] < 0.01
    assert "+compat" in md
    # both rows at the quick preset's run seeds, judged on the worst; provenance
    over = s["results"]["over_seeds"]
    assert over["seeds"] == [0, 1] and over["lm"]["per_seed"][0]["evaluation"] == lm
    assert s["config"]["command"] == s["provenance"]["command"] == (
        f"python -m sysid.compare weight-balance --preset quick --out {out} --quiet")
    assert "goal m" in md and "Provenance: " in md
    assert main(["weight-balance", "--preset", "thesis", "--out", str(out), "--quiet"]) == 2


def test_neutral_point_reference_and_estimate(trained):
    from sysid.weight_balance.neutral_point import (
        network_neutral_point,
        reference_neutral_point,
    )

    train, m = trained
    sub = train.iloc[::7]
    xn = reference_neutral_point(sub, 1.0)
    # definition: with the c.g. at x_n the central difference of Cm about the c.g. vanishes
    from sysid.weight_balance.neutral_point import _plant_cz_cm
    czp, cmp_ = _plant_cz_cm(sub, 1.0)
    czm, cmm = _plant_cz_cm(sub, -1.0)
    np.testing.assert_allclose((cmp_ + czp * (0.35 - xn)) - (cmm + czm * (0.35 - xn)), 0.0,
                               atol=1e-12)
    auto = network_neutral_point(m, sub, "autodiff")
    fd = network_neutral_point(m, sub, "fd", step_deg=1e-4)
    np.testing.assert_allclose(auto, fd, atol=1e-6)
    # measured on the training set: 98 % within 5 % MAC of the 1-deg reference (paper: 99 %)
    assert np.mean(np.abs(auto - xn) < 0.05) > 0.95


def test_wxnn_fixed_layers_are_the_physics(trained):
    """Untrained one-part WXNN: outputs follow from its implicit (Cz, Cm_ref) exactly."""
    from sysid.weight_balance.models import WXNNModel, build_wxnn

    train, _ = trained
    sub = train.iloc[::50]
    net, coef = build_wxnn(np.zeros(4), np.ones(4))
    m = WXNNModel(net, coef, {})
    n_trainable = sum(int(np.prod(v.shape)) for v in net.trainable_variables)
    assert n_trainable == (4 * 7 + 7) + (7 * 7 + 7) + (7 * 2 + 2)
    w, xcg = m.predict(sub)
    cz, cm = m.implicit(sub)
    assert w.shape == xcg.shape == (len(sub),)
    np.testing.assert_allclose(w, -sub.qbar_psf * 300.0 * cz / np.cos(sub.theta_rad),
                               rtol=1e-12)
    np.testing.assert_allclose(xcg, 0.35 + cm / cz, rtol=1e-12)


def test_nan_in_training_data_is_a_clear_error(trained):
    train, _ = trained
    bad = train.copy()
    bad.loc[7, "elevator_deg"] = np.nan
    with pytest.raises(WBModelError, match=r"'elevator_deg' has 1 NaN/inf value.*row 7"):
        fit_wb(bad)
    bad = train.copy()
    bad.loc[3, "xcg_label"] = np.inf
    with pytest.raises(WBModelError, match=r"'xcg_label' has 1 NaN/inf.*row 3"):
        fit_wb(bad)
    with pytest.raises(WBModelError, match="weight_label_lbf"):
        fit_wb(train.drop(columns="weight_label_lbf"))


def test_save_and_load_predict_identically(trained, tmp_path):
    from sysid.weight_balance.models import fit_wxnn, load_wb_models, save_wb_models

    train, m = trained
    sub = train.iloc[::11]
    wx = fit_wxnn(sub, seed=0, max_iter=3)
    for models, name in ((m, "two"), (wx, "one")):
        save_wb_models(models, tmp_path / name)
        back = load_wb_models(tmp_path / name)
        for a, b in zip(models.predict(train), back.predict(train)):
            assert np.array_equal(a, b)
        for a, b in zip(models.implicit(train), back.implicit(train)):
            assert np.array_equal(a, b)
        assert back.envelope == models.envelope and back.results == models.results
    (tmp_path / "two" / "wb_weights.npz").write_bytes(b"broken")
    with pytest.raises(WBModelError, match="cannot load"):
        load_wb_models(tmp_path / "two")
