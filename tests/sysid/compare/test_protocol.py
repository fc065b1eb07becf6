"""The thesis protocol's pieces: epochs by grouped CV, truth metrics, seeds, campaign files."""

import json

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from sysid.coefficients.preprocess import preprocess
from sysid.compare import PRESETS, main, run
from sysid.compare.epochs import cv_epochs as choose_cv_epochs
from sysid.compare.scores import aggregate_seeds, evaluate
from sysid.compare.specs import model_specs
from sysid.compare.stages import load_beside
from sysid.compare.report import beyond_spread, conclusion_features
from sysid.errors import CampaignError, CompareError
from sysid.flighttest.campaign import campaign_to_toml, quick_campaign
from sysid.identification.crossval import cv_epochs, grouped_folds
from sysid.identification.datasets import COEFFICIENTS
from sysid.identification.features import LONGITUDINAL_PHYS
from sysid.identification.regressor import CoefficientRegressor, ModelError

TINY = {"hidden_layers": 1, "units": 8, "batch_size": 256, "learning_rate": 3e-3}


def _synthetic(n_train=6, n_val=2, n=120, seed=0):
    """Whole manoeuvres of every type with a smooth target per coefficient."""
    rng = np.random.default_rng(seed)
    rows = []
    for man in ("short_period", "bank_to_bank", "dutch_roll"):
        for k in range(n_train + n_val):
            role = "train" if k < n_train else "validation"
            t = np.linspace(0, 1, n)
            d = {"test_point": f"{man}_{k}", "manoeuvre": man, "role": role,
                 "region": "linear", "t_s": t,
                 "alpha_rad": 0.05 + 0.1 * k / (n_train + n_val) + 0.02 * np.sin(6 * t),
                 "beta_rad": 0.02 * np.sin(5 * t + k), "elevator_deg": -2 + np.cos(4 * t),
                 "aileron_deg": np.sin(3 * t), "rudder_deg": np.cos(2 * t + k),
                 "lef_deg": 5 + 0 * t, "mach": 0.3 + 0.05 * k + 0 * t,
                 "alt_ft": 1e4 + 0 * t, "p_rps": 0.1 * np.sin(7 * t),
                 "q_rps": 0.05 * np.cos(7 * t), "r_rps": 0.02 * np.sin(3 * t),
                 "phat": 0.01 * np.sin(7 * t), "qhat": 0.002 * np.cos(7 * t),
                 "rhat": 0.001 * np.sin(3 * t)}
            for target in ("cd", "clift", "cm_ref", "cy", "cl_ref", "cn_ref"):
                truth = (0.02 + d["alpha_rad"] ** 2 + 0.001 * d["elevator_deg"]
                         + 0.01 * d["beta_rad"] + 0.001 * d["aileron_deg"])
                d["true_" + target] = truth
                d[target] = truth + 1e-4 * rng.standard_normal(n)
            rows.append(pd.DataFrame(d))
    return pd.concat(rows, ignore_index=True)


def test_grouped_cv_never_puts_a_manoeuvre_on_both_sides():
    data = _synthetic()
    train = data[(data.manoeuvre == "short_period") & (data.role == "train")]
    est = CoefficientRegressor(LONGITUDINAL_PHYS, "cd", epochs=3, seed=1, **TINY)
    rec = cv_epochs([est], [train], n_folds=3, fold_seed=4, patience=2)[0]
    names = set(train.test_point)
    held = [set(f) for f in rec["folds"]]
    assert sorted(n for f in held for n in f) == sorted(names)   # each held out once
    for i, f in enumerate(held):
        rest = set().union(*(h for j, h in enumerate(held) if j != i))
        assert not f & rest
    assert rec["folds"] == grouped_folds(train.test_point, 3, 4)
    assert 1 <= rec["epochs"] <= len(rec["curve"]) <= 3
    assert rec["cv_mse"] == min(rec["curve"])
    assert rec["epochs"] == int(np.argmin(rec["curve"])) + 1


def test_cv_curve_ends_patience_epochs_after_its_best():
    data = _synthetic()
    train = data[(data.manoeuvre == "short_period") & (data.role == "train")]
    # A learning rate this large makes the curve rise early: it must stop short of 40.
    est = CoefficientRegressor(LONGITUDINAL_PHYS, "cd", epochs=40, seed=0,
                               **dict(TINY, learning_rate=0.3))
    rec = cv_epochs([est], [train], n_folds=3, fold_seed=0, patience=2)[0]
    curve = rec["curve"]
    assert len(curve) == 40 or len(curve) - rec["epochs"] == 2
    assert min(curve[rec["epochs"]:] or [np.inf]) >= rec["cv_mse"]


def test_cv_curves_drawn_together_equal_each_drawn_alone():
    """A curve that ends early leaves the stack (its folds stop, the stack compacts); the
    curves that go on, and their epochs, are those each draws alone."""
    data = _synthetic()
    train = data[(data.manoeuvre == "short_period") & (data.role == "train")]

    def ests():
        # The large step makes the first curve end after a few epochs; the others run on.
        return [CoefficientRegressor(LONGITUDINAL_PHYS, "cd", epochs=30, seed=0,
                                     **dict(TINY, learning_rate=0.3)),
                CoefficientRegressor(LONGITUDINAL_PHYS, "cm_ref", epochs=30, seed=1, **TINY),
                CoefficientRegressor(LONGITUDINAL_PHYS, "clift", epochs=30, seed=2, **TINY)]

    together = cv_epochs(ests(), [train] * 3, n_folds=3, fold_seed=0, patience=2)
    alone = [cv_epochs([e], [train], n_folds=3, fold_seed=0, patience=2)[0]
             for e in ests()]
    lengths = [len(r["curve"]) for r in together]
    assert lengths[0] < max(lengths), lengths        # one curve ended while others ran
    for t, a in zip(together, alone):
        assert t["epochs"] == a["epochs"]
        assert len(t["curve"]) == len(a["curve"])
        # Measured bit-identical on TensorFlow's CPU kernels (the stack's towers are
        # independent); the tolerance allows for another backend's operation order.
        assert_allclose(t["curve"], a["curve"], rtol=2e-4)


def test_models_of_other_training_rows_are_scored_on_the_same_held_out_rows():
    """score_data: a per-type model is scored on the held-out manoeuvres of every type,
    the rows a model trained on every type is scored on (issue 22's headline choice)."""
    data = _synthetic()
    train = data[data.role == "train"]
    own = train[train.manoeuvre == "short_period"]
    est = lambda: CoefficientRegressor(LONGITUDINAL_PHYS, "cd", epochs=4, patience=100,
                                       seed=1, **TINY)
    # Scored on its own rows, a model's curve is the one it draws without score_data.
    plain = cv_epochs([est()], [train], n_folds=3, fold_seed=0, patience=100)[0]
    same = cv_epochs([est()], [train], n_folds=3, fold_seed=0, patience=100,
                     score_data=[train])[0]
    assert same["folds"] == plain["folds"]
    assert_allclose(same["curve"], plain["curve"], rtol=2e-4)
    rec = cv_epochs([est()], [own], n_folds=3, fold_seed=0, patience=100,
                    score_data=[train])[0]
    assert rec["folds"] == plain["folds"] == grouped_folds(train.test_point, 3, 0)
    # Each fold: a model trained alone on the own rows outside it, scored on every
    # type's rows inside it.
    fold_mse = []
    for fold in rec["folds"]:
        m = CoefficientRegressor(LONGITUDINAL_PHYS, "cd", epochs=4, patience=100, seed=1,
                                 validation_fraction=0.0, **TINY)
        m.fit(own[~own.test_point.isin(fold)])
        held = train[train.test_point.isin(fold)]
        fold_mse.append(np.mean((m.predict(held) - held["cd"].to_numpy()) ** 2))
    assert_allclose(rec["curve"][-1], np.mean(fold_mse), rtol=1e-3)
    alone = cv_epochs([est()], [own], n_folds=3, fold_seed=0, patience=100)[0]
    assert alone["folds"] != rec["folds"]
    with pytest.raises(ModelError, match="score_data lacks the training manoeuvres"):
        cv_epochs([est()], [train], n_folds=3, score_data=[own])


def test_epoch_choice_never_reads_a_validation_manoeuvre(tmp_path):
    """Poison every validation row: the CV curves and chosen epochs are unchanged."""
    data = _synthetic()
    bad = data.copy()
    val = bad.role == "validation"
    for c in ("cd", "clift", "cm_ref", "cy", "cl_ref", "cn_ref", "alpha_rad", "qhat"):
        bad.loc[val, c] = np.where(np.arange(val.sum()) % 2, np.nan, 1e30)
    cfg = dict(TINY, epochs=3, patience=1, validation_fraction=0.0, seed=0)
    cv = {"folds": 3, "max_epochs": 3, "patience": 1}
    camp = quick_campaign()
    a = choose_cv_epochs(camp, ("features",), data, {"d": 1}, cfg, cv, tmp_path / "a", False)
    b = choose_cv_epochs(camp, ("features",), bad, {"d": 1}, cfg, cv, tmp_path / "b", False)
    assert a == b and set(a) == {("features", c) for c in COEFFICIENTS}
    for k in a.records:
        assert a.records[k]["curve"] == b.records[k]["curve"]
    # and the curves are cached: a second call reads them back
    again = choose_cv_epochs(camp, ("features",), data, {"d": 1}, cfg, cv, tmp_path / "a",
                             False)
    assert again == a and again.records == a.records


def test_chosen_epochs_reach_every_model_and_their_cache_keys():
    camp = quick_campaign()
    cfg = {"epochs": 100, "patience": 8, "batch_size": 1024, "validation_fraction": 0.0,
           "seed": 0}
    chosen = {("features", c): 10 + i for i, c in enumerate(COEFFICIENTS)}
    specs = model_specs(camp, ("features", "envelope"), {"d": 1}, cfg,
                        ("fs1", "fs2", "phys"), {}, chosen)
    for s in specs:
        assert s.train["epochs"] == chosen[("features", s.coefficient)]
    plain = model_specs(camp, ("features",), {"d": 1}, cfg, ("fs1", "fs2", "phys"))
    assert {s.train["epochs"] for s in plain} == {100}
    assert not {s.key for s in plain} & {s.key for s in specs}


class _Echo:
    """A fitted-model stand-in: predicts the reconstructed coefficient plus an offset."""

    epochs_run_ = 1

    def __init__(self, target, offset):
        self.target, self.offset = target, offset

    def predict(self, frame):
        return frame[self.target].to_numpy() + self.offset * np.sin(frame["t_s"].to_numpy())


def test_truth_metrics_equal_reconstructed_with_ideal_sensors_and_no_differentiator(
        ideal_logs):
    """Ideal sensors and the true angular accelerations (differentiator bypassed): the
    reconstructed coefficients are the truth to rounding, so every metric against the
    truth equals the one against the reconstruction (rtol 1e-8)."""
    parts = []
    for log in ideal_logs:
        d = preprocess(log, angular_accel_rps2=log.data[
            ["true_pdot_rps2", "true_qdot_rps2", "true_rdot_rps2"]].to_numpy())
        for k in ("test_point", "manoeuvre", "region", "role"):
            d[k] = log.meta[k]
        parts.append(d)
    data = pd.concat(parts, ignore_index=True)
    camp = quick_campaign()
    cfg = {"epochs": 1, "patience": 1, "batch_size": 1024, "seed": 0}
    specs = model_specs(camp, ("features",), {"d": 1}, cfg, ("fs1",))
    models = {s.key: _Echo(COEFFICIENTS[s.coefficient][0], 1e-3) for s in specs}
    scores, _ = evaluate(specs, models, data)
    results = scores.to_dict()
    for coef, by_fs in results["features"].items():
        e = by_fs["lat_fs1" if COEFFICIENTS[coef][2] == "lateral" else "long_fs1"]
        assert e["overall"]["mse"] > 1e-8          # the offset is seen
        for m in ("mse", "mae", "rmse", "r2", "theil_u"):
            assert_allclose(e["vs_truth"][m], e["overall"][m], rtol=1e-8, err_msg=(coef, m))
        for tp, got in e["per_manoeuvre_vs_truth"].items():
            assert_allclose(got["mse"], e["per_manoeuvre"][tp]["mse"], rtol=1e-8)
        assert e["target_vs_truth"]["mse"] < 1e-20
    # With the differentiator, the reconstruction differs from the truth: the metrics
    # part (the floor is the measure of it).
    from sysid.coefficients.preprocess import preprocess_logs
    diffd = preprocess_logs(ideal_logs)
    res2 = evaluate(specs, models, diffd)[0].to_dict()
    assert res2["features"]["Cl"]["lat_fs1"]["target_vs_truth"]["mse"] > 1e-12


def _entry(mse, mae, tp_mse):
    m = {"mse": mse, "mae": mae, "rmse": mse ** 0.5, "r2": 0.9, "theil_u": 0.1,
         "nrmse": 0.01}
    return {"overall": m, "vs_truth": dict(m, mse=mse / 2),
            "per_region": {"linear": m}, "per_manoeuvre": {"a": dict(m, mse=tp_mse)},
            "n_train_samples": 10, "n_validation_samples": 5, "epochs_run": 7,
            "model_key": f"k{mse}", "features": ["alpha"]}


def test_seeds_aggregate_to_mean_and_sample_sd():
    mses, maes, tps = [1e-4, 3e-4, 8e-4], [0.01, 0.02, 0.04], [1.0, 2.0, 6.0]
    per_seed = [{"features": {"CD": {"long_fs1": _entry(a, b, c)}},
                 "envelope": {"case": _entry(2 * a, b, c)}}
                for a, b, c in zip(mses, maes, tps)]
    agg = aggregate_seeds(per_seed, [0, 1, 2])
    e = agg["features"]["CD"]["long_fs1"]
    assert_allclose(e["overall"]["mse"], np.mean(mses), rtol=1e-15)
    assert_allclose(e["overall_sd"]["mse"], np.std(mses, ddof=1), rtol=1e-14)
    assert_allclose(e["overall_sd"]["mae"], np.std(maes, ddof=1), rtol=1e-14)
    assert_allclose(e["vs_truth"]["mse"], np.mean(mses) / 2, rtol=1e-15)
    assert_allclose(e["per_manoeuvre"]["a"]["mse"], 3.0, rtol=1e-15)
    assert_allclose(e["per_manoeuvre_sd"]["a"]["mse"], np.std(tps, ddof=1), rtol=1e-14)
    assert e["overall_sd"]["r2"] == 0.0
    assert [p["overall"]["mse"] for p in e["per_seed"]] == mses
    assert e["seeds"] == [0, 1, 2] and e["model_keys"] == [f"k{m}" for m in mses]
    assert_allclose(agg["envelope"]["case"]["overall"]["mse"], 2 * np.mean(mses))
    one = aggregate_seeds(per_seed[:1], [5])["features"]["CD"]["long_fs1"]
    assert one["overall"] == per_seed[0]["features"]["CD"]["long_fs1"]["overall"]
    assert one["overall_sd"]["mse"] == 0.0
    del per_seed[2]["features"]["CD"]["long_fs1"]
    per_seed[2]["features"]["CD"]["long_fs2"] = _entry(1.0, 1.0, 1.0)
    with pytest.raises(CompareError, match="differ"):
        aggregate_seeds(per_seed, [0, 1, 2])
    with pytest.raises(CompareError, match="2 result sets for 3 seeds"):
        aggregate_seeds(per_seed[:2], [0, 1, 2])


def test_a_difference_is_called_only_beyond_the_spread():
    assert beyond_spread((1.0, 0.1), (2.0, 0.2))
    assert not beyond_spread((1.0, 0.5), (2.0, 0.6))
    assert not beyond_spread((1.0, 0.0), (2.0, 0.0))       # one seed: spread unknown

    def res(a, sa, b, sb, seeds):
        def e(m, s):
            return {"overall": {"mse": m}, "overall_sd": {"mse": s}, "seeds": seeds}
        return {"features": {"CD": {"x": e(a, sa), "y": e(b, sb)}}}

    line = conclusion_features(res(1.0, 0.1, 3.0, 0.2, [0, 1, 2]))[0]
    assert "lower beyond the spread than y (3x)" in line
    line = conclusion_features(res(1.0, 0.9, 3.0, 1.5, [0, 1, 2]))[0]
    assert "within the spread of y" in line and "beyond" not in line
    line = conclusion_features(res(1.0, 0.0, 3.0, 0.0, [0]))[0]
    assert "no difference is called" in line


def test_seed_feature_set_and_coefficient_options_are_checked():
    for bad in ([], [0, 0], [-1], [1.5]):
        with pytest.raises(CompareError, match="seeds"):
            run("all", "quick", seeds=bad)
    for bad in (("fs3",), ("fs1", "fs1")):
        with pytest.raises(CompareError, match="feature sets must be distinct names"):
            run("all", "quick", feature_sets=bad)
    with pytest.raises(CompareError, match="unknown coefficients"):
        run("all", "quick", coefficients=["CX"])
    with pytest.raises(CompareError, match="give --no-checks with --coefficients"):
        run("all", "quick", coefficients=["CD"])
    # The checks fly the feature-set-2 networks: a run without them must say so before
    # it trains anything.
    with pytest.raises(CompareError, match="give fs2 among --feature-sets"):
        run("features", "quick", feature_sets=("phys", "struct"))


def test_thesis_preset_follows_the_thesis_protocol():
    p = PRESETS["thesis"]
    assert p["sensors"] == "ideal" and p["validation_fraction"] == 0.0
    assert p["epochs"] == "cv" and p["cv"]["folds"] >= 3
    assert {"fs1", "fs2", "phys", "sel"} <= set(p["feature_sets"])


def test_a_bad_campaign_file_is_a_clear_error(tmp_path, capsys):
    with pytest.raises(CompareError, match="no campaign file"):
        run("all", "quick", tmp_path / "o", campaign=tmp_path / "missing.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("[campaign\nname = 'x'")
    with pytest.raises(CampaignError, match="cannot read campaign file"):
        run("all", "quick", tmp_path / "o", campaign=broken)
    wrong = tmp_path / "wrong.toml"
    wrong.write_text("[campaign]\nname = 'x'\n[[points]]\nname = 'a'\nmach = 0.5\n")
    with pytest.raises(CampaignError, match=r"#1 \('a'\): missing key\(s\) 'manoeuvre'"):
        run("all", "quick", tmp_path / "o", campaign=wrong)
    camp = quick_campaign()
    no_val = tmp_path / "noval.toml"
    no_val.write_text("\n".join(line for line in campaign_to_toml(camp).splitlines()
                                if "validation" not in line).replace(
        'role = "validation"', 'role = "train"'))
    text = campaign_to_toml(camp).replace('role = "validation"', 'role = "train"')
    no_val.write_text(text)
    with pytest.raises(CompareError, match="no validation manoeuvres"):
        run("all", "quick", tmp_path / "o", campaign=no_val)
    assert main(["features", "--campaign", str(broken), "--out", str(tmp_path / "o")]) == 2
    assert "cannot read campaign file" in capsys.readouterr().err


def test_epochs_from_a_foreign_file_or_with_epochs_is_refused(tmp_path):
    (tmp_path / "summary.json").write_text(json.dumps({"config": {}}))
    with pytest.raises(CompareError, match="not the summary.json of a run that chose"):
        run("features", "quick", tmp_path / "o", epochs_from=tmp_path)
    (tmp_path / "summary.json").write_text(json.dumps(
        {"config": {"epochs_chosen": {"features CD": 0}}}))
    with pytest.raises(CompareError, match="no epoch counts"):
        run("features", "quick", tmp_path / "o", epochs_from=tmp_path)
    (tmp_path / "summary.json").write_text(json.dumps(
        {"config": {"epochs_chosen": {"features CD": 3}}}))
    with pytest.raises(CompareError, match="not both"):
        run("features", "quick", tmp_path / "o", epochs=2, epochs_from=tmp_path)


def test_a_variant_is_loaded_beside_and_a_foreign_file_refused(tmp_path):
    with pytest.raises(CompareError, match="not the summary.json"):
        load_beside(tmp_path)
    (tmp_path / "summary.json").write_text(json.dumps({"results": {}}))
    with pytest.raises(CompareError, match="not the summary.json"):
        load_beside(tmp_path / "summary.json")


@pytest.mark.slow          # 29 s; the default run keeps the bad-file errors
def test_a_campaign_file_is_flown_and_named(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(campaign_to_toml(quick_campaign()))
    variant = {"config": {"preset": "quick", "sensors": "ideal", "seeds": [3, 4],
                          "campaign": "quick", "command": "python -m sysid.compare x"},
               "results": {"features": {"CD": {"long_fs1": {
                   "overall": {"mse": 0.125}, "overall_sd": {"mse": 0.0625},
                   "vs_truth": {"mse": 0.25}, "vs_truth_sd": {"mse": 0.5}}}}}}
    (tmp_path / "variant").mkdir()
    (tmp_path / "variant" / "summary.json").write_text(json.dumps(variant))
    chosen = {f"features {c}": 1 + i % 2 for i, c in enumerate(COEFFICIENTS)}
    (tmp_path / "ideal.json").write_text(json.dumps({"config": {"epochs_chosen": chosen}}))
    s = run("features", "quick", tmp_path / "out", seeds=[0], checks=False, quiet=True,
            campaign=path, beside=tmp_path / "variant", epochs_from=tmp_path / "ideal.json")
    for coef, by_fs in s["results"]["features"].items():
        assert {e["epochs_run"] for e in by_fs.values()} == {chosen[f"features {coef}"]}
    assert s["config"]["epoch_choice"] == f"from {tmp_path / 'ideal.json'}"
    assert s["results"]["beside"]["features"]["CD"]["long_fs1"]["overall"]["mse"] == 0.125
    assert "Variant: ideal sensors" in (tmp_path / "out" / "report.md").read_text()
    assert "0.125 ± 0.0625" in (tmp_path / "out" / "report.md").read_text()
    assert s["config"]["campaign"] == "quick" and s["config"]["campaign_file"] == str(path)
    assert s["config"]["protocol"] == "campaign file"
    assert f"--campaign {path}" in s["config"]["command"]
    report = (tmp_path / "out" / "report.md").read_text()
    assert f"file {path}" in report and "thesis loss" not in report
    saved = json.loads((tmp_path / "out" / "summary.json").read_text())
    cd = saved["results"]["features"]["CD"]["long_fs1"]
    assert {"overall", "overall_sd", "vs_truth", "vs_truth_sd", "per_seed"} <= set(cd)


def test_the_near_stall_campaign_file_is_the_thesis_campaign_plus_two_points():
    from pathlib import Path

    from sysid.flighttest.campaign import load_campaign, thesis_campaign

    path = Path(__file__).resolve().parents[3] / "campaigns" / "thesis_near_stall.toml"
    camp, thesis = load_campaign(path), thesis_campaign()
    assert camp.points[:len(thesis.points)] == thesis.points
    extra = camp.points[len(thesis.points):]
    assert [(p.manoeuvre, p.mach, p.alt_ft, p.role) for p in extra] == [
        ("short_period", 0.31, 25000.0, "train"), ("short_period", 0.39, 35000.0, "train")]
    assert {k: v for k, v in camp.cases.items() if k in thesis.cases} == thesis.cases
    assert set(camp.cases["7_full_dense_near_stall"]) == (
        set(thesis.cases["6_full_dense"]) | {p.name for p in extra})


def test_envelope_cases_train_the_full_models_gradient_steps():
    from types import SimpleNamespace

    from sysid.compare.epochs import envelope_epochs

    data = _synthetic(n_train=6, n=300)          # 6 training manoeuvres of 300 rows
    pts = [SimpleNamespace(name=f"short_period_{k}", role="train",
                           manoeuvre="short_period") for k in range(6)]
    camp = SimpleNamespace(name="s", points=pts, cases={
        "two": ("short_period_0", "short_period_1"), "all": tuple(p.name for p in pts)})
    got = envelope_epochs(camp, data, {("features", "Cm"): 10}, batch_size=256)
    # full: 1800 rows = 8 batches of 256; "two": 600 rows = 3 batches -> 10 * 8 / 3
    assert got == {("envelope", "two"): 27}
    assert envelope_epochs(camp, data, {}, 256) == {}


def test_the_new_validation_campaign_has_the_thesis_training_and_its_own_validation():
    from pathlib import Path

    from f16_model import trim
    from sysid.flighttest.campaign import THESIS_VALIDATION, load_campaign, thesis_campaign

    path = Path(__file__).resolve().parents[3] / "campaigns" / "thesis_new_validation.toml"
    camp, thesis = load_campaign(path), thesis_campaign()
    assert [p for p in camp.points if p.role == "train"] == [
        p for p in thesis.points if p.role == "train"]
    val = [p for p in camp.points if p.role == "validation"]
    conditions = {(p.mach, p.alt_ft) for p in val}
    assert conditions == {(0.45, 15000.0), (0.60, 25000.0), (0.75, 20000.0),
                          (0.35, 15000.0)}
    assert not conditions & set(THESIS_VALIDATION)
    assert {p.manoeuvre for p in val} == {"short_period", "bank_to_bank", "dutch_roll"}
    train = [p for p in camp.points if p.role == "train"]
    lo, hi = min(p.mach for p in train), max(p.mach for p in train)
    assert all(lo <= m <= hi and 10000 <= h <= 30000 for m, h in conditions)
    # Every new condition trims (straight and level flight exists there; trim raises
    # where none does).
    m, h = (np.array(v) for v in zip(*sorted(conditions)))
    assert np.isfinite(trim.trim(mach=m, alt_ft=h).residual).all()
