"""End-to-end `python -m sysid.compare` on the quick preset (tiny epoch limit)."""

import json
import shutil

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("keras")

from sysid.compare import CompareError, main, run  # noqa: E402


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """The whole quick preset at 2 epochs, checks included (280 s on a 2-core machine:
    the tests that use it are slow; the default run has test_a_small_run_end_to_end)."""
    out = tmp_path_factory.mktemp("cmp") / "quick"
    summary = run("all", "quick", out, seed=0, fidelity="hifi", epochs=2, quiet=True)
    return out, summary


@pytest.mark.slow          # uses quick_run (280 s)
def test_quick_run_writes_a_complete_report(quick_run):
    out, summary = quick_run
    for name in ("report.md", "report.html", "summary.json"):
        assert (out / name).is_file()
    figs = {p.name for p in (out / "figures").glob("*.png")}
    assert {f"features_{c}.png" for c in ("CD", "CL", "Cm", "CY", "Cl", "Cn")} <= figs
    assert {"envelope_losses.png", "envelope_time_histories.png"} <= figs
    saved = json.loads((out / "summary.json").read_text())
    assert set(saved["results"]["features"]) == {"CD", "CL", "Cm", "CY", "Cl", "Cn"}
    for by_fs in saved["results"]["features"].values():
        for entry in by_fs.values():
            assert set(entry["overall"]) == {"mse", "mae", "rmse", "r2", "theil_u", "nrmse"}
    # 6 x 4 feature sets (fs1, fs2, phys, sel) + 3 envelope cases, of which 'full' is
    # the long_fs2 Cm model
    assert saved["models"]["total"] == 26 and saved["models"]["shared"] == 1
    for coef, by_fs in saved["results"]["features"].items():
        assert len(by_fs) == 4 and f"sel_{coef}" in by_fs
        for entry in by_fs.values():
            assert set(entry["vs_truth"]) == set(entry["overall"])
            assert entry["overall_sd"]["mse"] == 0.0          # one seed
    assert saved["config"]["seeds"] == [0] and saved["config"]["sensors"] == "flight_test"
    assert "Stepwise feature selection" in (out / "report.md").read_text()
    assert {"coverage_longitudinal.png", "coverage_lateral.png"} <= figs
    env_full = saved["results"]["envelope"]["full"]
    assert env_full == saved["results"]["features"]["Cm"]["long_fs2"]
    assert {"campaign", "preprocessing", "training", "evaluation"} <= set(saved["wall_times_s"])
    assert "keras" in saved["versions"]
    md = (out / "report.md").read_text()
    # every number in the report comes from the summary of this run
    cd1 = saved["results"]["features"]["CD"]["long_fs1"]["overall"]["mse"]
    assert f"{cd1:.4e}" in md or f"{cd1:.5g}" in md
    # a reduced protocol: said so, and no thesis figure or column anywhere
    assert saved["config"]["protocol"] == "reduced" and "thesis" not in saved
    assert "Protocol: reduced" in md
    assert "1.7749e-06" not in md and "| thesis" not in md
    assert "squares: thesis" not in md


@pytest.mark.slow          # uses quick_run
def test_quick_run_has_baselines_and_simulation(quick_run):
    """Every coefficient has the four methods with parameters and seconds; every
    validation manoeuvre is flown by every family (free; decoupled is the thesis
    preset's, tested in tests/sysid/identification/test_simulation.py), each channel
    scored (or null when diverged or prescribed); the report carries both tables and
    one overlay figure per validation manoeuvre."""
    out, summary = quick_run
    res = json.loads((out / "summary.json").read_text())["results"]
    families = ("network", "ols", "stepwise", "mof")
    for coef, by in res["baselines"].items():
        assert set(by) == set(families)
        for m in families:
            assert by[m]["n_params"] > 1
            assert set(by[m]["overall"]) == {"mse", "mae", "rmse", "r2", "theil_u", "nrmse"}
        assert by["network"]["overall"] == res["features"][coef][by["network"]["feature_set"]]["overall"]
        v = res["baseline_verdicts"][coef]
        best = min(("ols", "stepwise", "mof"), key=lambda m: by[m]["overall"]["mse"])
        assert v["best_classical"] == best
        assert v["network_beats_classical"] == (by["network"]["overall"]["mse"]
                                                < by[best]["overall"]["mse"])
    channels = ("alpha_rad", "beta_rad", "p_rps", "q_rps", "r_rps", "phi_rad", "theta_rad",
                "vt_fps")
    n_val = 9                                 # the reduced campaign: 3 per type
    assert "simulation_decoupled" not in res and "simulation_diagnosis" not in res
    for key in ("simulation",):
        assert set(res[key]) == set(families)
        for fam, by_tp in res[key].items():
            assert len(by_tp) == n_val
            for tp, e in by_tp.items():
                for ch in channels:
                    u = e[ch]["theil_u"]
                    if e["diverged"] or ch in e["prescribed"]:
                        assert u is None
                    else:
                        assert 0 <= u <= 1
                if e["diverged"]:
                    assert e["reason"] and not e["goal_met"]
    md = (out / "report.md").read_text()
    assert "# Classical baselines" in md and "# Simulation: flying the identified models" in md
    assert "The network against regression" in md
    # Every free flight is judged against its Part 60 tolerances too.
    for by_tp in res["simulation"].values():
        for e in by_tp.values():
            assert isinstance(e["part60_met"], bool) and e["part60"]
            assert e["proof_met"] == (e["goal_met"] and e["part60_met"])
    assert "Simulator-qualification tolerances (FAA 14 CFR Part 60" in md
    assert res["checks_models"] == "fs2"
    figs = {p.name for p in (out / "figures").glob("simulation_*.png")}
    assert len(figs) == n_val
    assert {"baselines", "checks"} & set(summary["wall_times_s"]) == {"checks"}


@pytest.mark.slow          # uses quick_run, 56 s more
def test_rerun_uses_the_cache_and_gives_the_same_metrics(quick_run):
    out, summary = quick_run
    again = run("all", "quick", out, seed=0, fidelity="hifi", epochs=2, quiet=True)
    assert again["models"]["from_cache"] == again["models"]["total"]
    assert again["results"] == summary["results"]


@pytest.mark.slow          # 42 s; the default run tests aggregation in test_protocol.py
def test_a_run_over_seeds_keeps_each_seed_and_reuses_the_cache(quick_run, tmp_path):
    """--seeds 0 1 with the seed-0 run's cache: seed 0's models come from the cache and
    its per-seed metrics are the single-seed run's; the mean lies between the seeds."""
    src, summary = quick_run
    out = tmp_path / "seeds"
    shutil.copytree(src / "cache", out / "cache")
    both = run("features", "quick", out, seeds=[0, 1], fidelity="hifi", epochs=2,
               quiet=True, checks=False, feature_sets=("fs1", "fs2"))
    assert both["config"]["seeds"] == [0, 1]
    assert both["models"]["from_cache"] == 12 and both["models"]["total"] == 24
    for coef, by_fs in both["results"]["features"].items():
        for fs, e in by_fs.items():
            one = summary["results"]["features"][coef][fs]
            assert e["per_seed"][0]["overall"] == one["overall"]
            a, b = (p["overall"]["mse"] for p in e["per_seed"])
            assert min(a, b) <= e["overall"]["mse"] <= max(a, b)
            assert_allclose(e["overall_sd"]["mse"], abs(a - b) / np.sqrt(2), rtol=1e-12)
    md = (out / "report.md").read_text()
    assert "over 2 seeds" in md and " ± " in md


@pytest.mark.slow          # 87 s
def test_lofi_quick_run(tmp_path):
    s = run("all", "quick", tmp_path / "lofi", seed=1, fidelity="lofi", epochs=2, checks=False,
            feature_sets=("fs1", "fs2"), quiet=True)
    assert s["config"]["fidelity"] == "lofi" and s["results"]["envelope"]
    assert set(s["results"]["features"]) == {"CD", "CL", "Cm", "CY", "Cl", "Cn"}
    assert (tmp_path / "lofi" / "report.html").is_file()


@pytest.mark.slow          # uses quick_run
def test_corrupt_cache_entry_is_a_clear_error(quick_run, capsys):
    out, summary = quick_run
    key = summary["results"]["features"]["CD"]["long_fs1"]["model_key"]
    entry = out / "cache" / "models" / key
    good = (entry / "model.json").read_text()
    (entry / "model.json").write_text("{broken")
    try:
        assert main(["features", "--preset", "quick", "--out", str(out), "--epochs", "2",
                     "--quiet"]) == 2
    finally:
        (entry / "model.json").write_text(good)        # the module's later tests read it
    err = capsys.readouterr().err
    assert "corrupt cache entry" in err and "Delete the folder" in err


def test_a_small_run_end_to_end(tmp_path, monkeypatch):
    """One coefficient, one feature set, one epoch, no checks: every stage of the
    pipeline runs (campaign, preprocessing, epochs, training, evaluation, report), from
    a RunConfig; a re-run takes its model from the cache with the same metrics and names
    the run that trained it; one changed line of a training module trains anew."""
    from sysid import provenance as pv
    from sysid.compare import RunConfig
    from tests.sysid.test_provenance import change_a_line, copy_tree

    cfg = RunConfig.from_preset("quick", comparison="features", out=tmp_path / "s",
                                epochs=1, checks=False, feature_sets=("fs2",),
                                coefficients=("Cm",), quiet=True)
    first = run(cfg)
    for name in ("report.md", "report.html", "summary.json"):
        assert (tmp_path / "s" / name).is_file(), name
    entry = first["results"]["features"]["Cm"]["long_fs2"]
    assert entry["epochs_run"] == 1 and entry["n_validation_samples"] > 0
    assert np.isfinite(entry["overall"]["mse"]) and entry["overall"]["mse"] > 0
    assert first["models"] == {"total": 1, "from_cache": 0, "shared": 0}
    assert first["config"]["coefficients"] == ["Cm"] and not first["config"]["checks"]
    prov = first["provenance"]
    for k in ("commit", "dirty", "versions", "command", "cpu_count", "started", "ended"):
        assert prov[k] is not None, k
    assert {"numpy", "keras", "python"} <= set(prov["versions"])
    assert prov["from_cache"] == {"count": 0, "computed_by": []}
    assert prov["commit"][:10] in (tmp_path / "s" / "report.md").read_text()
    stamp = json.loads((tmp_path / "s" / "cache" / "models" / entry["model_key"]
                        / "provenance.json").read_text())
    assert stamp["started"] == prov["started"] and stamp["commit"] == prov["commit"]
    again = run(cfg)
    assert again["models"]["from_cache"] == 1
    assert again["results"]["features"] == first["results"]["features"]
    (by,) = again["provenance"]["from_cache"]["computed_by"]
    assert by["started"] == prov["started"] and by["count"] == 1 and by["training_s"] > 0
    # The same settings with one line of the regressor changed: a cache miss.
    root = copy_tree(tmp_path / "tree")
    change_a_line(root / "sysid" / "identification" / "regressor.py")
    monkeypatch.setattr(pv, "REPO_ROOT", root)
    changed = run(cfg)
    assert changed["models"]["from_cache"] == 0
    key = changed["results"]["features"]["Cm"]["long_fs2"]
    assert key["model_key"] != entry["model_key"]
    assert key["model_config_key"] == entry["model_config_key"]


def test_bad_options():
    with pytest.raises(CompareError, match="comparison"):
        run("both")
    with pytest.raises(CompareError, match="preset"):
        run("all", "huge")
    with pytest.raises(SystemExit):
        main(["--help"])


@pytest.mark.slow          # uses quick_run, 57 s more
def test_parallel_jobs_give_the_same_models(quick_run, tmp_path):
    _, summary = quick_run
    par = run("envelope", "quick", tmp_path / "par", seed=0, fidelity="hifi", epochs=2,
              jobs=2, quiet=True)
    assert par["results"]["envelope"] == summary["results"]["envelope"]


@pytest.mark.slow          # uses quick_run, 137 s more
def test_ray_engine_gives_the_same_models_and_fills_the_cache(quick_run, tmp_path, ray_local):
    from sysid.identification.regressor import CoefficientRegressor

    out, summary = quick_run
    # Same seed in a fresh folder: the campaign is flown again and Ray trains every model;
    # the metrics equal the local run's.
    ray_run = run("all", "quick", tmp_path / "ray", seed=0, fidelity="hifi", epochs=2,
                  quiet=True, checks=False, engine="ray", jobs=2)
    assert ray_run["config"]["engine"] == "ray" and ray_run["config"]["checks"] is False
    assert "baselines" not in ray_run["results"]
    assert ray_run["models"]["from_cache"] == 0
    for part in ("features", "envelope"):
        assert ray_run["results"][part] == summary["results"][part]
    # The workers' models, written by the driver, are complete cache entries that equal
    # the local engine's weight for weight.
    for coef, by_fs in summary["results"]["features"].items():
        for fs, entry in by_fs.items():
            key = entry["model_key"]
            a = CoefficientRegressor.load(tmp_path / "ray" / "cache" / "models" / key)
            b = CoefficientRegressor.load(out / "cache" / "models" / key)
            assert all(np.array_equal(x, y) for x, y in
                       zip(a.model_.get_weights(), b.model_.get_weights())), (coef, fs)


def test_engine_options_are_checked(capsys):
    with pytest.raises(CompareError, match="unknown engine"):
        run("all", "quick", engine="spark")
    assert main(["all", "--address", "10.0.0.1:6379", "--quiet"]) == 2
    assert "--address belongs to --engine ray" in capsys.readouterr().err


def test_paper_preset_belongs_to_weight_balance(capsys):
    assert main(["all", "--preset", "paper", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "weight-balance" in err and "paper" in err
    assert main(["weight-balance", "--preset", "thesis", "--quiet"]) == 2
    assert "weight-balance takes quick or paper" in capsys.readouterr().err


@pytest.mark.slow          # ~45 s beyond the quick run; the default run stays under 14 min
def test_compat_run_scores_the_estimates_and_corrects_the_data(quick_run, tmp_path, capsys):
    out, summary = quick_run
    (tmp_path / "c" / "cache").mkdir(parents=True)
    for camp in (out / "cache").glob("campaign_*"):       # the flown campaign, reused
        shutil.copytree(camp, tmp_path / "c" / "cache" / camp.name)
    s = run("features", "quick", tmp_path / "c", seed=0, fidelity="hifi", epochs=2,
            quiet=True, checks=False, compat=True, feature_sets=("fs1",))
    c = s["results"]["compat"]
    assert s["config"]["compat"] is True and "--compat" in s["config"]["command"]
    # The quick preset flies the reduced campaign: 33 records at 3 altitudes, one
    # flight each (flight_test errors are drawn per flight).
    assert c["flights"] == 3 and c["records"] == 33 and c["truth_known"]
    # Every identified parameter of both flights within 3 standard errors of its draw.
    assert all(p["max_error_in_std"] < 3.0 for p in c["parameters"].values()), c
    for coef in ("cd", "clift", "cy"):
        sy = c["coefficients"][coef]["systematic"]
        assert sy["corrected"] < 0.5 * sy["uncorrected"], coef
    text = (tmp_path / "c" / "report.md").read_text()
    assert "Data compatibility" in text and "largest |error| / std" in text
    # Corrected data train other models than the uncorrected ones.
    key = s["results"]["features"]["CD"]["long_fs1"]["model_key"]
    assert key != summary["results"]["features"]["CD"]["long_fs1"]["model_key"]
    assert main(["weight-balance", "--compat", "--quiet"]) == 2
    assert "--compat belongs to" in capsys.readouterr().err


def test_a_structured_model_on_global_training_data_runs_through_the_pipeline(tmp_path):
    """The ``struct`` choice: trained as a structured network, scored, cached, reloaded;
    ``training_data='global'``: on every training manoeuvre, said so in the config."""
    import pandas as pd

    from sysid.compare import RunConfig
    from sysid.identification.datasets import coefficient_data

    cfg = RunConfig.from_preset("quick", comparison="features", out=tmp_path / "st",
                                epochs=1, checks=False, feature_sets=("struct",),
                                coefficients=("Cn",), quiet=True, training_data="global")
    first = run(cfg)
    entry = first["results"]["features"]["Cn"]["lat_struct"]
    assert entry["family"] == "structured" and entry["epochs_run"] == 1
    assert first["config"]["training_data"] == "global"
    assert any(d.startswith("training data: every training manoeuvre")
               for d in first["config"]["protocol_differences"])
    assert "--training-data global" in first["config"]["command"]
    (path,) = (tmp_path / "st" / "cache").glob("data_*.parquet")
    data = pd.read_parquet(path)
    assert entry["n_train_samples"] == len(data[data.role == "train"]) > len(
        coefficient_data(data, "Cn").train)
    # Its local derivatives against the plant's, in the summary and a figure.
    d = first["results"]["derivatives"]["Cn"]["lat_struct"]
    assert set(d) == {"beta_rad", "aileron_deg", "rudder_deg", "phat", "rhat"}
    assert all(np.isfinite(e["rmse"]) and e["n"] > 0 and e["truth_rms"] > 0
               for e in d.values())
    assert (tmp_path / "st" / "figures" / "derivatives_Cn.png").is_file()
    assert "Identified derivatives against the plant's" in (tmp_path / "st" / "report.md"
                                                             ).read_text()
    assert entry["features"] == ["aileron", "rudder", "lef", "phat", "rhat"]
    assert np.isfinite(entry["overall"]["mse"]) and entry["n_validation_samples"] > 0
    meta = json.loads((tmp_path / "st" / "cache" / "models" / entry["model_key"]
                       / "model.json").read_text())
    assert meta["params"]["schedule"] == ["alpha", "beta"]
    again = run(cfg)
    assert again["models"]["from_cache"] == 1
    assert again["results"]["features"] == first["results"]["features"]
