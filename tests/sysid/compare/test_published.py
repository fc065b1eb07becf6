"""reports/README.md's table of published reports is written from their records only."""

import json

import pytest

from sysid.compare.published import BEGIN, END, PUBLISHED, index_text, main, table
from sysid.errors import CompareError
from sysid.provenance import REPO_ROOT


def test_the_committed_table_is_the_one_the_records_give():
    text = (REPO_ROOT / "reports" / "README.md").read_text()
    assert index_text(text) == text, "run python -m sysid.compare.published"
    assert main(["--check"]) == 0
    for name in PUBLISHED:
        assert f"| `{name}/` |" in text, name


def _reports(tmp_path, prov):
    folder = tmp_path / "reports" / "thesis"
    folder.mkdir(parents=True)
    (folder / "summary.json").write_text(json.dumps(
        {"config": {"command": "python -m sysid.compare all"}, "provenance": prov}))
    return tmp_path


def test_a_row_names_command_commit_and_wall_time_and_the_runs_behind_the_cache(tmp_path):
    prov = {"command": "python -m sysid.compare all --preset thesis", "commit": "c" * 40,
            "dirty": False, "wall_s": 61.4, "ended": "2026-12-17T15:00:00Z",
            "from_cache": {"count": 87, "computed_by": [
                {"commit": "a" * 40, "started": "2026-12-17T13:25:00Z", "training_s": 2029.0,
                 "count": 87}]}}
    row = table(_reports(tmp_path, prov), ("thesis",)).splitlines()[2]
    assert row == ("| `thesis/` | `python -m sysid.compare all --preset thesis` | "
                   "`cccccccccc` | 61 s; cached results computed by aaaaaaaaaa "
                   "(2026-12-17T13:25:00Z, 2029 s) | 2026-12-17T15:00:00Z |")
    row = table(_reports(tmp_path / "b", dict(prov, dirty=True, from_cache=None)),
                ("thesis",)).splitlines()[2]
    assert "(uncommitted changes)" in row and "cached" not in row


def test_a_stale_table_and_missing_markers_or_records_are_named(tmp_path):
    root = _reports(tmp_path, {"command": "x", "commit": "d" * 40, "wall_s": 1.0})
    text = f"# Reports\n{BEGIN}\n| old |\n{END}\n"
    new = index_text(text, root, ("thesis",))
    assert "| old |" not in new and "| `thesis/` | `x` | `dddddddddd` | 1 s |" in new
    with pytest.raises(CompareError, match="lacks the markers"):
        index_text("# Reports\n", root)
    with pytest.raises(CompareError, match="no summary.json or best.json"):
        table(root, ("gone",))
