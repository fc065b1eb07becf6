"""sysid.provenance: the code fingerprint behind every cache key, and the provenance record.

References: the fingerprint of a byte-identical copy of the tree equals the checkout's
(an unchanged tree hits the cache); one changed line in a training module changes the
``model`` fingerprint and leaves the ``data`` one (whose scope does not hold it) alone.
"""

import re
import shutil
from dataclasses import replace

import pytest

from sysid import provenance as pv
from sysid.compare.config import RunConfig
from sysid.compare.epochs import cv_cache_key, cv_config_key
from sysid.compare.specs import model_specs
from sysid.flighttest.campaign import preset as campaign_preset
from sysid.identification.features import FEATURE_SETS


def copy_tree(dst):
    """The Python sources of ``f16_model`` and ``sysid`` copied under ``dst``."""
    for pkg in ("f16_model", "sysid"):
        shutil.copytree(pv.REPO_ROOT / pkg, dst / pkg,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return dst


def change_a_line(path):
    """Append a comment to the first line of ``path`` (a change that runs the same)."""
    lines = path.read_text().splitlines(keepends=True)
    lines[0] = lines[0].rstrip("\n") + "  # changed\n"
    path.write_text("".join(lines))


def test_an_unchanged_copy_has_the_checkouts_fingerprint_and_a_changed_line_does_not(
        tmp_path):
    root = copy_tree(tmp_path)
    for scope in pv.CODE_SCOPES:
        assert pv.code_fingerprint(scope, root) == pv.code_fingerprint(scope), scope
    change_a_line(root / "sysid" / "identification" / "regressor.py")
    pv._fingerprint.cache_clear()
    assert pv.code_fingerprint("model", root) != pv.code_fingerprint("model")
    assert pv.code_fingerprint("data", root) == pv.code_fingerprint("data")
    change_a_line(root / "f16_model" / "aero.py")
    pv._fingerprint.cache_clear()
    assert pv.code_fingerprint("data", root) != pv.code_fingerprint("data")
    with pytest.raises(ValueError, match="unknown scope 'plots'"):
        pv.code_fingerprint("plots")


def test_every_scope_reads_files_and_the_library_versions_enter_the_fingerprint(
        monkeypatch):
    for scope, paths in pv.CODE_SCOPES.items():
        assert sum(1 for _ in pv._source_files(pv.REPO_ROOT, paths)) > 10, scope
    before = pv.code_fingerprint("model")
    real = pv.library_versions
    monkeypatch.setattr(pv, "library_versions",
                        lambda names=(): dict(real(names), keras="0.0.1"))
    pv._fingerprint.cache_clear()
    assert pv.code_fingerprint("model") != before
    monkeypatch.undo()
    pv._fingerprint.cache_clear()
    assert pv.code_fingerprint("model") == before


def test_a_models_cache_key_holds_the_code_and_its_settings_key_does_not():
    cfg = RunConfig.from_preset("quick")
    camp = campaign_preset("reduced")
    a, b = (model_specs(camp, ("features",), {"d": 1}, dict(cfg.training, seed=0),
                        ("fs1",)) for _ in range(2))
    changed = [replace(s, code="0123456789abcdef") for s in b]
    assert [s.key for s in a] == [s.key for s in b]               # same code: a hit
    for x, y in zip(a, changed):
        assert x.config_key == y.config_key and x.key != y.key     # changed code: a miss
    assert all(s.code == "" for s in a)
    assert a[0].key == replace(a[0], code=pv.code_fingerprint("model")).key
    fs = FEATURE_SETS["long_fs1"]
    args = ({"d": 1}, "Cm", fs, None, {"epochs": 3}, {"folds": 4})
    assert cv_cache_key(*args) != cv_cache_key(*args, code="0" * 16)
    assert cv_cache_key(*args) == cv_cache_key(*args, code=pv.code_fingerprint("model"))
    assert len(cv_config_key(*args)) == 16


def test_provenance_is_complete_and_its_line_names_commit_versions_and_command():
    clock = pv.RunClock()
    prov = clock.provenance("python -m sysid.compare all --preset quick",
                            from_cache={"count": 2, "computed_by": pv.computed_by(
                                [dict(pv.run_stamp({"commit": "a" * 40, "started": "t0"}),
                                      training_s=12.0), None])})
    for k in ("commit", "dirty", "versions", "command", "cpu_count", "started", "ended",
              "wall_s"):
        assert k in prov, k
    assert re.fullmatch(r"[0-9a-f]{40}", prov["commit"])       # the tests run in a checkout
    assert isinstance(prov["dirty"], bool) and prov["cpu_count"] >= 1
    assert {"python", "numpy", "pandas"} <= set(prov["versions"])
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", prov["started"])
    assert prov["started"] <= prov["ended"]
    line = pv.provenance_line(prov)
    assert prov["commit"][:10] in line and "NumPy" in line
    assert "`python -m sysid.compare all --preset quick`" in line
    assert "1 by commit aaaaaaaaaa, started t0, training 12 s" in line
    assert "1 cached before provenance was recorded" in line
    assert "not recorded" in pv.provenance_line(None)


def test_a_tree_outside_git_has_no_commit(tmp_path):
    state = pv.git_state(tmp_path)
    assert state == {"commit": None, "dirty": None, "dirty_paths": []}


def test_the_command_line_is_shell_quoted():
    assert pv.command_line(["bench.py", "--out", "a b"]) == "python bench.py --out 'a b'"
    assert pv.command_line(["/usr/bin/f16-compare", "all"]) == "f16-compare all"


def test_a_changed_tracked_file_makes_the_tree_dirty_and_is_named_whole(tmp_path):
    import subprocess

    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "docs").mkdir()
    (tmp_path / "reports").mkdir()
    (tmp_path / "docs" / "a.md").write_text("a\n")
    (tmp_path / "reports" / "r.md").write_text("r\n")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "x")
    assert pv.git_state(tmp_path)["dirty"] is False
    (tmp_path / "reports" / "r.md").write_text("regenerated\n")    # what a run writes
    assert pv.git_state(tmp_path)["dirty"] is False
    (tmp_path / "docs" / "a.md").write_text("b\n")
    state = pv.git_state(tmp_path)
    assert state["dirty"] is True and state["dirty_paths"] == ["docs/a.md"]
