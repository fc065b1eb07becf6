"""`python -m sysid.tune` on a tiny space, and its best configuration in `compare`."""

import json

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("keras")
pytest.importorskip("ray")

from sysid.compare import CompareError, run  # noqa: E402
from sysid.compare.config import load_network  # noqa: E402
from sysid.compare.tune import THESIS_CONFIG, main, run_tune  # noqa: E402
from sysid.identification.crossval import grouped_folds  # noqa: E402


def test_grouped_folds_hold_out_each_manoeuvre_once():
    points = np.repeat([f"m{i}" for i in range(7)], 5)
    folds = grouped_folds(points, 3, seed=4)
    flat = [p for f in folds for p in f]
    assert sorted(flat) == sorted(set(points)) and len(flat) == 7
    assert sorted(len(f) for f in folds) == [2, 2, 3]
    assert folds == grouped_folds(points, 3, seed=4)
    with pytest.raises(Exception, match="at least 3 manoeuvres"):
        grouped_folds(["a", "b"], 3)


@pytest.mark.slow          # 76 s on Ray
def test_tiny_tune_run_and_its_best_configuration_in_compare(tmp_path, ray_local):
    out = tmp_path / "tune"
    table, best = run_tune("Cm", "quick", out, "tiny", samples=3, folds=2, epochs=2,
                           grace=1, jobs=2, quiet=True)
    csv = pd.read_csv(out / "results.csv")
    assert len(csv) == 3 and list(csv["rank"]) == [1, 2, 3]
    assert np.all(np.diff(csv["cv_mse"]) >= 0) and np.isfinite(csv["cv_mse"]).all()
    assert csv["thesis_config"].sum() == 1                 # the thesis' point is a trial
    saved = json.loads((out / "best.json").read_text())
    assert saved["network"] == best["network"] and set(saved["network"]) == set(THESIS_CONFIG)
    assert "ranks" in (out / "report.md").read_text()
    # The stated command spells out every setting (sensors included) and the record says
    # where it came from.
    for opt in ("--sensors flight_test", "--preset quick", "--space tiny", "--epochs 2",
                "--grace 1", "--folds 2", "--samples 3", "--seed 0", "--fidelity hifi"):
        assert opt in saved["command"], opt
    for k in ("commit", "dirty", "versions", "command", "cpu_count", "started", "ended",
              "code"):
        assert saved["provenance"][k] is not None, k
    assert saved["provenance"]["commit"][:10] in (out / "report.md").read_text()
    # The best configuration trains compare's models (same cache folder: no new flight).
    s = run("envelope", "quick", out, seed=0, epochs=1, quiet=True,
            network=out / "best.json")
    assert s["config"]["network_file"] == str(out / "best.json")
    for k, v in best["network"].items():
        assert s["config"]["training"][k] == v
    assert s["results"]["envelope"]


def test_bad_space_and_network_files_are_clear_errors(tmp_path, capsys):
    bad = tmp_path / "space.toml"
    bad.write_text('units = [8]\nwidth = [3]\n')
    assert main(["--space", str(bad), "--out", str(tmp_path / "t"), "--quiet"]) == 2
    assert "unknown search-space keys ['width']" in capsys.readouterr().err
    with pytest.raises(CompareError, match="valid: hidden_layers"):
        load_network({"layers": 3})
    with pytest.raises(CompareError, match="positive integer"):
        load_network({"units": 0})
    with pytest.raises(CompareError, match="cannot read the network file"):
        load_network(tmp_path / "missing.json")
    with pytest.raises(CompareError, match=r"lr_decay .* must be in \(0, 1\]"):
        load_network({"lr_decay": 1.5})
    assert load_network({"lr_decay": 0.95})[0] == {"lr_decay": 0.95}


def test_a_structured_term_set_makes_a_structured_trial():
    from sysid.compare.tune import STRUCTURED_SETS, _load_space, family_of_set

    assert STRUCTURED_SETS == ("long_struct", "lat_struct")
    assert family_of_set("long_struct") == "structured"
    assert family_of_set("long_fs2") == "network"
    doc = _load_space({"feature_set": ["long_fs2", "long_struct"]}, "Cm")
    assert doc["feature_set"] == ["long_fs2", "long_struct"]
