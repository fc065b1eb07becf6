"""The `python -m sysid.fly` command line."""


import pytest

from sysid.flighttest import fly
from sysid.flighttest.campaign import Campaign, TestPoint, campaign_to_toml
from sysid.flighttest.flight import DEFAULT_BATCH_SIZE
from sysid.flighttest.fly import main


def test_fly_cli_resumes_and_reports_mismatch(tmp_path, capsys):
    camp = Campaign("one", (TestPoint("sp", "short_period", 0.5, 20000.0, 4.0, "linear",
                                      "train"),), record_s=8.0)
    toml = tmp_path / "one.toml"
    toml.write_text(campaign_to_toml(camp))
    folder = tmp_path / "run"
    assert main(["--campaign", str(toml), "--folder", str(folder), "--seed", "1",
                 "--mat", str(tmp_path / "mat")]) == 0
    out = capsys.readouterr()
    assert "requirement met by 1" in out.out and "flying 1" in out.err
    # every phase announces itself, in complete lines (stderr is not a terminal here)
    for stage in ("campaign one: 1 test points", "trimming 1 test point and sizing their "
                  "inputs", "flying 1 manoeuvre: done", "saved 1 manoeuvre (1 of 1 done",
                  "exporting 1 .mat files"):
        assert stage in out.err, (stage, out.err)
    assert "\r" not in out.err
    assert (folder / "manifest.json").is_file() and list((tmp_path / "mat").glob("*.mat"))
    assert main(["--campaign", str(toml), "--folder", str(folder), "--seed", "1"]) == 0
    assert "1 of 1 manoeuvres already done, flying 0" in capsys.readouterr().err
    assert main(["--campaign", str(toml), "--folder", str(folder), "--seed", "2"]) == 2
    assert "seed" in capsys.readouterr().err


def test_every_argument_has_help():
    for action in fly._parser()._actions:
        assert action.help, action.dest
    text = " ".join(fly._parser().format_help().split())
    assert "hifi" in text and "lofi" in text
    assert f"(default: {DEFAULT_BATCH_SIZE})" in text


@pytest.mark.parametrize("given, expected", [([], DEFAULT_BATCH_SIZE), (["--batch-size", "8"], 8),
                                             (["--batch-size", "all"], "all")])
def test_batch_size_option(tmp_path, monkeypatch, capsys, given, expected):
    seen = {}

    def fake(campaign, folder, **kw):
        seen.update(kw)
        return []

    monkeypatch.setattr(fly, "fly_campaign", fake)
    assert main(["--folder", str(tmp_path / "x")] + given) == 0
    assert seen["batch_size"] == expected and seen["progress"] is True
    capsys.readouterr()


@pytest.mark.parametrize("bad", ["0", "-2", "1.5", "some"])
def test_bad_batch_size_is_a_usage_error(tmp_path, capsys, bad):
    with pytest.raises(SystemExit) as info:
        main(["--folder", str(tmp_path / "x"), "--batch-size", bad])
    assert info.value.code == 2
    assert "positive integer or 'all'" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
