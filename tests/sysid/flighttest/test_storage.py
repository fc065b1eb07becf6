"""Tests of :mod:`sysid.flighttest.storage` (Parquet/.mat files, atomic writes, campaign
folders), and of :func:`sysid.flighttest.flight.fly_campaign` flying into those folders.

The quick campaign is flown once per module (``flown``, about 10 s); the resume test flies
it again in two parts. Everything else reuses those logs (a stand-in for ``fly_points``
returns them where a test only needs to know *which* points would be flown).
"""

import json
import os
import shutil
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
import scipy.io as sio

from f16_model import AircraftParams
from sysid.errors import FlightLogError
from sysid.flighttest import flight, storage
from sysid.flighttest.campaign import campaign_to_toml, preset, quick_campaign
from sysid.flighttest.flight import fly_campaign
from sysid.flighttest.flightlog import FlightLog
from sysid.flighttest.storage import (
    FORMAT_VERSION,
    MANIFEST_NAME,
    META_KEY,
    CampaignStore,
    atomic_write,
    export_mat,
    read_mat,
    read_parquet,
    write_mat,
    write_parquet,
)

KW = dict(sensors="flight_test", seed=3)


class Interrupted(Exception):
    """Stands for a crash (Ctrl-C, a killed job) in the middle of a campaign."""


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """The quick campaign flown once into a folder; ``raw`` are the logs ``fly_points``
    returned, ``logs`` those read back from the folder."""
    camp = quick_campaign()
    folder = tmp_path_factory.mktemp("campaign_a")
    raw, calls = [], []
    real = flight.fly_points

    def recording(points, *args, **kwargs):
        calls.append([p.name for p in points])
        out = real(points, *args, **kwargs)
        raw.extend(out)
        return out

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(flight, "fly_points", recording)
        logs = fly_campaign(camp, folder, **KW)
    return SimpleNamespace(campaign=camp, folder=folder, logs=logs, raw=raw, calls=calls)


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


def _bits_equal(a, b):
    """Columns, order, dtypes and every float bit pattern equal; meta equal."""
    assert list(a.data.columns) == list(b.data.columns)
    for c in a.data.columns:
        x, y = a.data[c].to_numpy(), b.data[c].to_numpy()
        assert x.dtype == y.dtype, c
        if x.dtype.kind == "f":
            assert np.array_equal(x.view(f"u{x.itemsize}"), y.view(f"u{y.itemsize}")), c
        else:
            assert np.array_equal(x, y), c
    assert json.dumps(a.meta, sort_keys=True) == json.dumps(b.meta, sort_keys=True)
    assert a.equals(b) and b.equals(a)


def _synthetic():
    n = 40
    x = np.linspace(-1.0, 1.0, n)
    x[:6] = [-0.0, 0.0, np.inf, -np.inf, 5e-324, 1.7976931348623157e308]
    df = pd.DataFrame({
        "t_s": np.arange(n) * 0.01,
        "x_val": x,
        "z_third": np.arange(n) / 3.0,
        "count": np.arange(n, dtype=np.int64) - 7,
        "flag": np.arange(n) % 3 == 0,
        "single": np.linspace(0, 1, n, dtype=np.float32),
    }, index=np.arange(100, 100 + n))
    meta = {"test_point": "synthetic", "seed": 3, "ratio": 0.1 + 0.2, "ok": True,
            "bad": False, "nothing": None, "name": "ünïcödé ✈",
            "nested": {"list": [1.0, -2.5e-300, [True, {"deep": "x"}]], "empty": {},
                       "also_empty": []},
            "accel_pos_ft": [4.0, 0.5, -0.8]}
    return FlightLog(df, meta)


def _listing(folder):
    return sorted(os.listdir(folder))


# --------------------------------------------------------------------------------------
# The flown folder
# --------------------------------------------------------------------------------------

def test_flown_folder_manifest(flown):
    camp = flown.campaign
    names = [p.name for p in camp.points]
    assert flown.calls == [names]                      # one batch, every point
    assert [log.name for log in flown.logs] == names
    for raw, loaded in zip(flown.raw, flown.logs):
        _bits_equal(raw, loaded)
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
        assert e["sha256"] == storage._sha256_file(flown.folder / e["file"])
    store = CampaignStore(flown.folder)
    assert store.done() == set(names) and store.pending() == []
    assert store.campaign == camp
    assert _listing(flown.folder) == sorted([MANIFEST_NAME] + [e["file"] for e in
                                                               m["points"].values()])


# --------------------------------------------------------------------------------------
# Round trips
# --------------------------------------------------------------------------------------

def test_parquet_round_trip_flown(flown, tmp_path):
    for log in flown.raw:
        path = write_parquet(log, tmp_path / f"{log.name}.parquet")
        back = read_parquet(path)
        _bits_equal(log, back)
        assert all(back.data[c].dtype == np.float64 for c in back.data.columns)
        assert not back.data.isna().to_numpy().any()


def test_parquet_round_trip_synthetic(tmp_path):
    log = _synthetic()
    back = read_parquet(write_parquet(log, tmp_path / "s.parquet"))
    _bits_equal(log, back)
    assert back.meta["nested"]["list"][2] == [True, {"deep": "x"}]
    assert back.meta["ok"] is True and back.meta["nothing"] is None
    assert back.meta["name"] == "ünïcödé ✈"
    assert isinstance(back.data.index, pd.RangeIndex)       # the index is not stored
    import pyarrow.parquet as pq
    md = pq.read_schema(tmp_path / "s.parquet").metadata
    assert json.loads(md[META_KEY]) == json.loads(json.dumps(log.meta))


def test_mat_round_trip_flown(flown, tmp_path):
    for log in flown.raw:
        path = write_mat(log, tmp_path / f"{log.name}.mat")
        _bits_equal(log, read_mat(path))
    # The MATLAB view: one double column vector per column, plus columns and meta_json.
    log = flown.raw[0]
    d = sio.loadmat(tmp_path / f"{log.name}.mat")
    for c in log.data.columns:
        assert d[c].shape == (len(log.data), 1) and d[c].dtype == np.float64
    assert [str(e[0]) for e in d["columns"].ravel()] == list(log.data.columns)
    assert json.loads(str(d["meta_json"][0])) == log.meta


def test_mat_round_trip_synthetic(tmp_path):
    log = _synthetic()
    back = read_mat(write_mat(log, tmp_path / "s.mat"))
    _bits_equal(log, back)
    assert back.data["flag"].dtype == bool and back.data["count"].dtype == np.int64
    assert back.meta["name"] == "ünïcödé ✈"


@pytest.mark.parametrize("bad", ["1st", "alpha rad", "a-b", "_x", "end", "function",
                                 "columns", "meta_json", "dtypes", "x" * 64, "ä"])
def test_mat_invalid_column_names(tmp_path, bad):
    log = FlightLog(pd.DataFrame({"t_s": [0.0, 1.0], bad: [1.0, 2.0]}), {"test_point": "b"})
    with pytest.raises(FlightLogError, match="MATLAB|reserved|longer"):
        write_mat(log, tmp_path / "b.mat")
    assert _listing(tmp_path) == []


def test_mat_non_numeric_column(tmp_path):
    log = FlightLog(pd.DataFrame({"t_s": [0.0, 1.0], "label": ["a", "b"]}), {})
    with pytest.raises(FlightLogError, match="numeric"):
        write_mat(log, tmp_path / "b.mat")
    assert _listing(tmp_path) == []


def test_read_bad_files(tmp_path):
    (tmp_path / "junk.parquet").write_bytes(b"not parquet at all")
    (tmp_path / "junk.mat").write_bytes(b"not a mat file either")
    for fn, name in ((read_parquet, "junk.parquet"), (read_mat, "junk.mat"),
                     (read_parquet, "missing.parquet"), (read_mat, "missing.mat")):
        with pytest.raises(FlightLogError):
            fn(tmp_path / name)
    # A Parquet file without the log metadata, a .mat file without the layout.
    import pyarrow as pa
    import pyarrow.parquet as pq
    pq.write_table(pa.table({"a": [1.0]}), tmp_path / "plain.parquet")
    with pytest.raises(FlightLogError, match="f16_sysid_meta"):
        read_parquet(tmp_path / "plain.parquet")
    sio.savemat(tmp_path / "plain.mat", {"a": np.ones((3, 1))})
    with pytest.raises(FlightLogError, match="columns"):
        read_mat(tmp_path / "plain.mat")
    with pytest.raises(FlightLogError, match="JSON"):
        write_parquet(FlightLog(pd.DataFrame({"a": [1.0]}), {"x": object()}),
                      tmp_path / "x.parquet")


# --------------------------------------------------------------------------------------
# Atomic writes
# --------------------------------------------------------------------------------------

def _failing_after_partial(*args, **kwargs):
    f = args[1] if len(args) > 1 else kwargs.get("where")
    f.write(b"PAR1" + b"\0" * 1000)        # half a file...
    raise Interrupted("disk pulled mid-write")


@pytest.mark.parametrize("fmt", ["parquet", "mat"])
def test_atomic_write_failure_keeps_old_file(tmp_path, monkeypatch, fmt):
    log, other = _synthetic(), FlightLog(pd.DataFrame({"t_s": [0.0, 1.0]}), {"v": 1})
    write, read = (write_parquet, read_parquet) if fmt == "parquet" else (write_mat, read_mat)
    target = tmp_path / f"log.{fmt}"
    with monkeypatch.context() as mp:
        if fmt == "parquet":
            mp.setattr(storage.pq, "write_table", _failing_after_partial)
        else:
            mp.setattr(storage.sio, "savemat", lambda f, *a, **k: _failing_after_partial(None, f))
        # No previous file: none afterwards, no temporary file left.
        with pytest.raises(Interrupted):
            write(log, target)
        assert _listing(tmp_path) == []
    write(other, target)
    before = target.read_bytes()
    with monkeypatch.context() as mp:
        if fmt == "parquet":
            mp.setattr(storage.pq, "write_table", _failing_after_partial)
        else:
            mp.setattr(storage.sio, "savemat", lambda f, *a, **k: _failing_after_partial(None, f))
        with pytest.raises(Interrupted):
            write(log, target)
    # A previous file: unchanged, and still readable.
    assert target.read_bytes() == before
    assert _listing(tmp_path) == [target.name]
    _bits_equal(read(target), other)


def test_atomic_write_replace_failure(tmp_path, monkeypatch):
    target = tmp_path / "a.bin"
    target.write_bytes(b"old")

    def no_replace(src, dst):
        raise OSError("replace failed")

    monkeypatch.setattr(storage.os, "replace", no_replace)
    with pytest.raises(OSError, match="replace failed"):
        atomic_write(target, lambda f: f.write(b"new content"))
    monkeypatch.undo()
    assert target.read_bytes() == b"old"
    assert _listing(tmp_path) == ["a.bin"]
    atomic_write(target, lambda f: f.write(b"new content"))
    assert target.read_bytes() == b"new content"
    assert _listing(tmp_path) == ["a.bin"]


def test_manifest_failure_keeps_store_consistent(flown, tmp_path, monkeypatch):
    """A crash while the manifest is rewritten leaves the old manifest: the point counts
    as not done (its file does not match the old checksum) and is flown again."""
    folder = tmp_path / "c"
    store = CampaignStore.open(folder, flown.campaign, **KW)
    store.save(flown.logs[0])
    before = (folder / MANIFEST_NAME).read_bytes()
    real = storage._write_json

    def crash(path, obj):
        raise Interrupted("crash before the manifest")

    monkeypatch.setattr(storage, "_write_json", crash)
    with pytest.raises(Interrupted):
        store.save(flown.logs[1])
    monkeypatch.setattr(storage, "_write_json", real)
    assert (folder / MANIFEST_NAME).read_bytes() == before
    assert CampaignStore(folder).done() == {flown.logs[0].name}


# --------------------------------------------------------------------------------------
# Resuming
# --------------------------------------------------------------------------------------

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
        _bits_equal(a, b)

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
        _bits_equal(a, b)
    assert CampaignStore(folder).done() == set(store.names)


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
        _bits_equal(a, b)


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
        _bits_equal(read_mat(f), log)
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
