"""Tests of :mod:`sysid.flighttest.campaign_store` (campaign folders, their manifest and
export), and of :func:`sysid.flighttest.flight.fly_campaign` flying into those folders.

The quick campaign is flown once per session (``flown``, tests/sysid/flighttest/conftest.py,
about 10 s); the resume test flies it again in two parts. Everything else reuses those
logs (a stand-in for ``fly_points`` returns them where a test only needs to know *which*
points would be flown).
"""

import json
import shutil

import numpy as np
import pytest

from f16_model import AircraftParams
from sysid.errors import FlightLogError
from sysid.flighttest import campaign_store, flight
from sysid.flighttest.campaign import campaign_to_toml, preset
from sysid.flighttest.campaign_store import (
    FORMAT_VERSION,
    MANIFEST_NAME,
    CampaignStore,
    export_mat,
)
from sysid.flighttest.flight import fly_campaign
from sysid.flighttest.flightlog import FlightLog
from sysid.flighttest.logfiles import read_mat

from ._logs import KW, Interrupted, bits_equal, listing


def _spy(monkeypatch, logs=None):
    """Replace ``sysid.flighttest.flight.fly_points``; record the names asked for in each call.

    With ``logs`` the stand-in returns those logs (by name) instead of flying; without,
    it flies for real."""
    calls = []
    real = flight.fly_points
    by_name = {log.name: log for log in logs} if logs is not None else None

    def spy(points, *args, **kwargs):
        names = [p.name for p in points]
        calls.append(names)
        if by_name is None:
            return real(points, *args, **kwargs)
        return [by_name[n] for n in names]

    monkeypatch.setattr(flight, "fly_points", spy)
    return calls


# --------------------------------------------------------------------------------------
# The flown folder
# --------------------------------------------------------------------------------------

def test_flown_folder_manifest(flown):
    camp = flown.campaign
    names = [p.name for p in camp.points]
    assert flown.calls == [names]                      # one batch, every point
    assert [log.name for log in flown.logs] == names
    for raw, loaded in zip(flown.raw, flown.logs):
        bits_equal(raw, loaded)
    m = json.loads((flown.folder / MANIFEST_NAME).read_text())
    assert m["format_version"] == FORMAT_VERSION
    assert m["campaign_toml"] == campaign_to_toml(camp)
    s = m["settings"]
    assert (s["fidelity"], s["sensors"], s["seed"]) == ("hifi", "flight_test", 3)
    assert s["accel_pos_ft"] == [4.0, 0.5, -0.8]
    assert s["format_version"] == FORMAT_VERSION
    assert list(m["points"]) == names
    for log in flown.logs:
        e = m["points"][log.name]
        assert e["status"] == "done" and e["rows"] == len(log.data)
        assert e["sha256"] == campaign_store._sha256_file(flown.folder / e["file"])
    store = CampaignStore(flown.folder)
    assert store.done() == set(names) and store.pending() == []
    assert store.campaign == camp
    assert listing(flown.folder) == sorted([MANIFEST_NAME] + [e["file"] for e in
                                                               m["points"].values()])


def test_manifest_failure_keeps_store_consistent(flown, tmp_path, monkeypatch):
    """A crash while the manifest is rewritten leaves the old manifest: the point counts
    as not done (its file does not match the old checksum) and is flown again."""
    folder = tmp_path / "c"
    store = CampaignStore.open(folder, flown.campaign, **KW)
    store.save(flown.logs[0])
    before = (folder / MANIFEST_NAME).read_bytes()
    real = campaign_store._write_json

    def crash(path, obj):
        raise Interrupted("crash before the manifest")

    monkeypatch.setattr(campaign_store, "_write_json", crash)
    with pytest.raises(Interrupted):
        store.save(flown.logs[1])
    monkeypatch.setattr(campaign_store, "_write_json", real)
    assert (folder / MANIFEST_NAME).read_bytes() == before
    assert CampaignStore(folder).done() == {flown.logs[0].name}


# --------------------------------------------------------------------------------------
# Resuming
# --------------------------------------------------------------------------------------

@pytest.mark.slow          # 47-65 s
def test_resumed_campaign_equals_uninterrupted(flown, tmp_path, monkeypatch, capsys):
    camp = flown.campaign
    names = [p.name for p in camp.points]
    folder = tmp_path / "campaign_b"
    calls = []
    real = flight.fly_points

    def killed_in_second_chunk(points, *args, **kwargs):
        calls.append([p.name for p in points])
        if len(calls) == 2:                      # the first chunk is saved, then a crash
            raise Interrupted("killed while flying the second chunk")
        return real(points, *args, **kwargs)

    with monkeypatch.context() as mp:
        mp.setattr(flight, "fly_points", killed_in_second_chunk)
        with pytest.raises(Interrupted):
            fly_campaign(camp, folder, batch_size=2, **KW)
    assert calls == [names[:2], names[2:4]]
    assert CampaignStore(folder).done() == set(names[:2])
    assert capsys.readouterr().err == ""           # quiet without progress

    calls = _spy(monkeypatch)                      # flies for real
    logs = fly_campaign(camp, folder, progress=True, **KW)
    assert calls == [names[2:]]                    # only the missing points, one batch
    err = capsys.readouterr().err
    assert "2 of 6 manoeuvres already done, flying 4" in err
    # the stage lines and the flight's progress: complete lines, no terminal here
    assert "trimming 4 test points and sizing their inputs" in err
    assert "flying 4 manoeuvres: done: 1500/1500 steps" in err
    assert "saved 4 manoeuvres (6 of 6 done" in err and "\r" not in err
    assert [log.name for log in logs] == names
    for a, b in zip(flown.logs, logs):
        bits_equal(a, b)

    calls.clear()
    again = fly_campaign(camp, folder, **KW)       # complete: nothing to fly
    assert calls == []
    assert all(a.equals(b) for a, b in zip(flown.logs, again))


def test_corrupt_and_missing_files_are_reflown(flown, tmp_path, monkeypatch):
    folder = tmp_path / "copy"
    shutil.copytree(flown.folder, folder)
    store = CampaignStore(folder)
    corrupt, missing = store.names[1], store.names[4]
    p = store.path(corrupt)
    raw = bytearray(p.read_bytes())
    raw[len(raw) // 2] ^= 0xFF                      # one flipped byte
    p.write_bytes(bytes(raw))
    store.path(missing).unlink()
    assert store.done() == set(store.names) - {corrupt, missing}
    with pytest.raises(FlightLogError, match="checksum"):
        store.load(corrupt)
    with pytest.raises(FlightLogError, match="not done"):
        store.load_all()

    calls = _spy(monkeypatch, flown.raw)
    logs = fly_campaign(flown.campaign, folder, **KW)
    assert calls == [[corrupt, missing]]
    for a, b in zip(flown.logs, logs):
        bits_equal(a, b)
    assert CampaignStore(folder).done() == set(store.names)


@pytest.mark.slow          # 47-65 s
def test_chunks_share_one_trim_and_sizing(flown, tmp_path, monkeypatch):
    """Chunked flying trims and sizes every pending point once, then flies chunk by
    chunk; the logs are bit for bit those of one batch."""
    prepared = []
    real = flight._prepare

    def counting(points, *args, **kwargs):
        prepared.append([p.name for p in points])
        return real(points, *args, **kwargs)

    monkeypatch.setattr(flight, "_prepare", counting)
    logs = fly_campaign(flown.campaign, tmp_path / "c", batch_size=4, **KW)
    assert prepared == [[p.name for p in flown.campaign.points]]
    for a, b in zip(flown.raw, logs):
        bits_equal(a, b)


def test_batch_size_chunks(flown, tmp_path, monkeypatch):
    calls = _spy(monkeypatch, flown.raw)
    names = [p.name for p in flown.campaign.points]
    logs = fly_campaign(flown.campaign, tmp_path / "d", batch_size=4, **KW)
    assert calls == [names[:4], names[4:]]
    assert all(a.equals(b) for a, b in zip(flown.logs, logs))
    for bad in (0, -1, 1.5, True, "some", np.float64(2.5)):
        with pytest.raises(FlightLogError, match="batch_size") as info:
            fly_campaign(flown.campaign, tmp_path / "e", batch_size=bad, **KW)
        assert "np." not in str(info.value)
    assert "got 2.5." in str(info.value)               # a plain number


def test_default_chunk_and_all(flown, tmp_path, monkeypatch):
    """``batch_size=None`` flies chunks of ``DEFAULT_BATCH_SIZE``; ``'all'`` one batch."""
    calls = _spy(monkeypatch, flown.raw)
    names = [p.name for p in flown.campaign.points]
    assert flight.DEFAULT_BATCH_SIZE >= len(names)     # the quick preset: one batch
    fly_campaign(flown.campaign, tmp_path / "a", **KW)
    assert calls == [names]
    calls.clear()
    monkeypatch.setattr(flight, "DEFAULT_BATCH_SIZE", 4)
    logs = fly_campaign(flown.campaign, tmp_path / "b", **KW)
    assert calls == [names[:4], names[4:]]
    assert all(a.equals(b) for a, b in zip(flown.logs, logs))
    calls.clear()
    fly_campaign(flown.campaign, tmp_path / "c", batch_size="all", **KW)
    assert calls == [names]


def test_no_folder_flies_everything(flown, monkeypatch, capsys):
    calls = _spy(monkeypatch, flown.raw)
    logs = fly_campaign(flown.campaign, **KW)
    assert calls == [[p.name for p in flown.campaign.points]]
    assert all(a.equals(b) for a, b in zip(flown.raw, logs))
    assert capsys.readouterr() == ("", "")


# --------------------------------------------------------------------------------------
# Mismatched settings and misuse
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("change, match", [
    (dict(seed=4), "seed: folder has 3, requested 4"),
    (dict(sensors="ideal"), "sensor preset: folder has 'flight_test', requested 'ideal'"),
    (dict(fidelity="lofi"), "fidelity: folder has 'hifi', requested 'lofi'"),
    (dict(accel_pos_ft=(0.0, 0.0, 0.0)), "accel_pos_ft"),
])
def test_mismatched_settings_raise(flown, monkeypatch, change, match):
    calls = _spy(monkeypatch, flown.raw)
    before = (flown.folder / MANIFEST_NAME).read_bytes()
    kw = {**KW, **change}
    with pytest.raises(FlightLogError, match=match) as info:
        fly_campaign(flown.campaign, flown.folder, **kw)
    assert "another folder" in str(info.value) and "delete" in str(info.value)
    with pytest.raises(FlightLogError, match=match):
        CampaignStore.open(flown.folder, flown.campaign, **kw)
    assert calls == []
    assert (flown.folder / MANIFEST_NAME).read_bytes() == before


def test_mismatched_campaign_raises(flown):
    camp = flown.campaign
    fewer = camp.replace(points=camp.points[:5], cases={})
    with pytest.raises(FlightLogError, match="missing from the requested campaign"):
        CampaignStore.open(flown.folder, fewer, **KW)
    longer = camp.replace(record_s=16.0)
    with pytest.raises(FlightLogError, match="record_s: folder has 15.0, requested 16.0"):
        CampaignStore.open(flown.folder, longer, **KW)
    # Same campaign and settings: opens.
    assert CampaignStore.open(flown.folder, camp, **KW).done() == {p.name for p in
                                                                   camp.points}


def test_very_different_campaign_is_summarised(flown):
    """The thesis campaign against a quick folder: counts and a few names, full phrases."""
    thesis = preset("thesis")
    quick = {p.name for p in flown.campaign.points}
    added = [p.name for p in thesis.points if p.name not in quick]
    removed = sorted(quick - {p.name for p in thesis.points})
    assert len(added) > 100 and len(removed) == 1
    with pytest.raises(FlightLogError) as info:
        CampaignStore.open(flown.folder, thesis, **KW)
    msg = str(info.value)
    assert (f"{len(added)} test points not in the folder's campaign ({', '.join(added[:3])}, "
            f"and {len(added) - 3} more)") in msg
    assert ("1 test point of the folder missing from the requested campaign "
            f"({removed[0]})") in msg
    assert "campaign name: folder has 'quick', requested 'thesis'" in msg
    assert "campaign record_s: folder has 15.0, requested 20.0" in msg
    assert "the cases differ" in msg and "campaign cases." not in msg
    assert msg.endswith(f". Use another folder, or delete {flown.folder} to start over.")
    assert sum(name in msg for name in added) == 3   # not every name on one line
    assert len(msg) < 600 + 2 * len(str(flown.folder)), msg


def test_setting_errors_read_as_plain_numbers(flown, tmp_path):
    with pytest.raises(FlightLogError, match=r"seed must be an integer, got 1\.5\.$"):
        CampaignStore.open(tmp_path / "s", flown.campaign, seed=np.float64(1.5))
    with pytest.raises(FlightLogError, match=r"finite numbers, got \[4\.0, nan, 0\.0\]"):
        CampaignStore.open(tmp_path / "s", flown.campaign,
                           accel_pos_ft=np.array([4.0, np.nan, 0.0]))
    params = AircraftParams(xcg=np.float64(0.25))
    with pytest.raises(FlightLogError, match=r"1 aircraft parameter differs \(xcg 0\.3 -> "
                                             r"0\.25\)") as info:
        CampaignStore.open(flown.folder, flown.campaign, params=params, **KW)
    assert "np." not in str(info.value)
    assert not (tmp_path / "s").exists()


def test_store_misuse(flown, tmp_path):
    with pytest.raises(FlightLogError, match="no manifest.json"):
        CampaignStore(tmp_path)
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / MANIFEST_NAME).write_text("{ not json")
    with pytest.raises(FlightLogError, match="(?i)delete"):
        CampaignStore.open(tmp_path / "bad", flown.campaign, **KW)
    with pytest.raises(FlightLogError, match="sensor preset"):
        CampaignStore.open(tmp_path / "x", flown.campaign, sensors="nope")
    with pytest.raises(FlightLogError, match="fidelity"):
        CampaignStore.open(tmp_path / "x", flown.campaign, fidelity="medium")
    assert not (tmp_path / "x").exists()
    store = CampaignStore.open(tmp_path / "s", flown.campaign, sensors="ideal", seed=3)
    with pytest.raises(FlightLogError, match="sensor preset"):
        store.save(flown.logs[0])                  # flown with another preset
    with pytest.raises(FlightLogError, match="no test point"):
        store.save(FlightLog(flown.logs[0].data, {"test_point": "elsewhere"}))
    with pytest.raises(FlightLogError, match="not done"):
        store.load(flown.logs[0].name)
    assert store.done() == set()


def test_export_mat(flown, tmp_path):
    files = export_mat(flown.folder, tmp_path / "mat")
    assert [f.name for f in files] == [f"{log.name}.mat" for log in flown.logs]
    for f, log in zip(files, flown.logs):
        bits_equal(read_mat(f), log)
    files2 = export_mat(flown.logs[:2], tmp_path / "mat2")
    assert len(files2) == 2
    with pytest.raises(FlightLogError, match="share the name"):
        export_mat([flown.logs[0], flown.logs[0]], tmp_path / "mat3")


def test_crash_while_saving_loses_at_most_one_chunk(flown, tmp_path, monkeypatch):
    names = [p.name for p in flown.campaign.points]
    folder = tmp_path / "f"
    calls = _spy(monkeypatch, flown.raw)
    real_save = CampaignStore.save
    saved = []

    def save_then_crash(self, log):
        if len(saved) == 3:                        # crash inside the second chunk
            raise Interrupted("killed while saving")
        saved.append(log.name)
        return real_save(self, log)

    with monkeypatch.context() as mp:
        mp.setattr(CampaignStore, "save", save_then_crash)
        with pytest.raises(Interrupted):
            fly_campaign(flown.campaign, folder, batch_size=2, **KW)
    assert CampaignStore(folder).done() == set(names[:3])
    calls.clear()
    logs = fly_campaign(flown.campaign, folder, batch_size=2, **KW)
    assert calls == [names[3:5], names[5:]]
    assert all(a.equals(b) for a, b in zip(flown.logs, logs))
