"""Tests of :mod:`sysid.flighttest.logfiles`: lossless Parquet and .mat round trips, bad
names and files, and writes that a crash cannot leave half done."""

import json

import numpy as np
import pandas as pd
import pytest
import scipy.io as sio

from sysid.errors import FlightLogError
from sysid.flighttest import logfiles
from sysid.flighttest.flightlog import FlightLog
from sysid.flighttest.logfiles import (
    META_KEY,
    read_mat,
    read_parquet,
    read_parquet_bytes,
    write_mat,
    write_parquet,
)

from ._logs import Interrupted, bits_equal, listing, synthetic_log


def test_parquet_round_trip_flown(flown, tmp_path):
    for log in flown.raw:
        path = write_parquet(log, tmp_path / f"{log.name}.parquet")
        back = read_parquet(path)
        bits_equal(log, back)
        assert all(back.data[c].dtype == np.float64 for c in back.data.columns)
        assert not back.data.isna().to_numpy().any()


def test_parquet_round_trip_synthetic(tmp_path):
    log = synthetic_log()
    back = read_parquet(write_parquet(log, tmp_path / "s.parquet"))
    bits_equal(log, back)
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
        bits_equal(log, read_mat(path))
    # The MATLAB view: one double column vector per column, plus columns and meta_json.
    log = flown.raw[0]
    d = sio.loadmat(tmp_path / f"{log.name}.mat")
    for c in log.data.columns:
        assert d[c].shape == (len(log.data), 1) and d[c].dtype == np.float64
    assert [str(e[0]) for e in d["columns"].ravel()] == list(log.data.columns)
    assert json.loads(str(d["meta_json"][0])) == log.meta


def test_mat_round_trip_synthetic(tmp_path):
    log = synthetic_log()
    back = read_mat(write_mat(log, tmp_path / "s.mat"))
    bits_equal(log, back)
    assert back.data["flag"].dtype == bool and back.data["count"].dtype == np.int64
    assert back.meta["name"] == "ünïcödé ✈"


@pytest.mark.parametrize("bad", ["1st", "alpha rad", "a-b", "_x", "end", "function",
                                 "columns", "meta_json", "dtypes", "x" * 64, "ä"])
def test_mat_invalid_column_names(tmp_path, bad):
    log = FlightLog(pd.DataFrame({"t_s": [0.0, 1.0], bad: [1.0, 2.0]}), {"test_point": "b"})
    with pytest.raises(FlightLogError, match="MATLAB|reserved|longer"):
        write_mat(log, tmp_path / "b.mat")
    assert listing(tmp_path) == []


def test_mat_non_numeric_column(tmp_path):
    log = FlightLog(pd.DataFrame({"t_s": [0.0, 1.0], "label": ["a", "b"]}), {})
    with pytest.raises(FlightLogError, match="numeric"):
        write_mat(log, tmp_path / "b.mat")
    assert listing(tmp_path) == []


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


def test_parquet_from_bytes(tmp_path):
    log = synthetic_log()
    path = write_parquet(log, tmp_path / "s.parquet")
    bits_equal(log, read_parquet_bytes(path.read_bytes(), str(path)))
    with pytest.raises(FlightLogError, match="here.parquet"):
        read_parquet_bytes(b"not parquet", "here.parquet")


# --------------------------------------------------------------------------------------
# Atomic writes (the mechanism itself: tests/sysid/test_io.py)
# --------------------------------------------------------------------------------------

def _failing_after_partial(*args, **kwargs):
    f = args[1] if len(args) > 1 else kwargs.get("where")
    f.write(b"PAR1" + b"\0" * 1000)        # half a file...
    raise Interrupted("disk pulled mid-write")


@pytest.mark.parametrize("fmt", ["parquet", "mat"])
def test_atomic_write_failure_keeps_old_file(tmp_path, monkeypatch, fmt):
    log, other = synthetic_log(), FlightLog(pd.DataFrame({"t_s": [0.0, 1.0]}), {"v": 1})
    write, read = (write_parquet, read_parquet) if fmt == "parquet" else (write_mat, read_mat)
    target = tmp_path / f"log.{fmt}"
    with monkeypatch.context() as mp:
        if fmt == "parquet":
            mp.setattr(logfiles.pq, "write_table", _failing_after_partial)
        else:
            mp.setattr(logfiles.sio, "savemat", lambda f, *a, **k: _failing_after_partial(None, f))
        # No previous file: none afterwards, no temporary file left.
        with pytest.raises(Interrupted):
            write(log, target)
        assert listing(tmp_path) == []
    write(other, target)
    before = target.read_bytes()
    with monkeypatch.context() as mp:
        if fmt == "parquet":
            mp.setattr(logfiles.pq, "write_table", _failing_after_partial)
        else:
            mp.setattr(logfiles.sio, "savemat", lambda f, *a, **k: _failing_after_partial(None, f))
        with pytest.raises(Interrupted):
            write(log, target)
    # A previous file: unchanged, and still readable.
    assert target.read_bytes() == before
    assert listing(tmp_path) == [target.name]
    bits_equal(read(target), other)
