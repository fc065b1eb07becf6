"""The `python -m sysid.fly` command line."""

from sysid.flighttest.campaign import Campaign, TestPoint, campaign_to_toml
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
    assert (folder / "manifest.json").is_file() and list((tmp_path / "mat").glob("*.mat"))
    assert main(["--campaign", str(toml), "--folder", str(folder), "--seed", "1"]) == 0
    assert "1 of 1 manoeuvres already done, flying 0" in capsys.readouterr().err
    assert main(["--campaign", str(toml), "--folder", str(folder), "--seed", "2"]) == 2
    assert "seed" in capsys.readouterr().err
