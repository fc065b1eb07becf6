"""Tests of :mod:`sysid.io`: a write either completes or leaves the old target, never a
half-written file or a stray temporary file, and writes to one target do not collide."""

import json
import os
import threading

import pandas as pd
import pytest

from sysid import io as sysid_io
from sysid.io import atomic_write, write_json, write_parquet, write_text


class Interrupted(Exception):
    """Stands for a crash (Ctrl-C, a killed job, a full disk) in the middle of a write."""


def _listing(folder):
    return sorted(os.listdir(folder))


def test_write_replaces_the_target(tmp_path):
    target = tmp_path / "a.txt"
    assert write_text(target, "first ✈") == target
    write_text(target, "second")
    assert target.read_text(encoding="utf-8") == "second"
    assert _listing(tmp_path) == ["a.txt"]


def test_failing_write_leaves_old_target_and_no_temporary_file(tmp_path):
    target = tmp_path / "a.bin"

    def half_then_crash(f):
        f.write(b"half a fi")
        raise Interrupted("crash mid-write")

    # No previous file: none afterwards.
    with pytest.raises(Interrupted):
        atomic_write(target, half_then_crash)
    assert _listing(tmp_path) == []
    # A previous file: unchanged.
    target.write_bytes(b"old")
    with pytest.raises(Interrupted):
        atomic_write(target, half_then_crash)
    assert target.read_bytes() == b"old"
    assert _listing(tmp_path) == ["a.bin"]


def test_replace_failure_leaves_old_target(tmp_path, monkeypatch):
    target = tmp_path / "a.bin"
    target.write_bytes(b"old")

    def no_replace(src, dst):
        raise OSError("replace failed")

    monkeypatch.setattr(sysid_io.os, "replace", no_replace)
    with pytest.raises(OSError, match="replace failed"):
        atomic_write(target, lambda f: f.write(b"new content"))
    monkeypatch.undo()
    assert target.read_bytes() == b"old"
    assert _listing(tmp_path) == ["a.bin"]
    atomic_write(target, lambda f: f.write(b"new content"))
    assert target.read_bytes() == b"new content"
    assert _listing(tmp_path) == ["a.bin"]


def test_unserialisable_json_leaves_no_trace(tmp_path):
    target = tmp_path / "doc.json"
    write_json(target, {"a": 1})
    with pytest.raises(TypeError):
        write_json(target, {"a": object()})
    assert json.loads(target.read_text()) == {"a": 1}
    assert _listing(tmp_path) == ["doc.json"]


def test_two_writes_to_one_target_do_not_collide(tmp_path):
    """A write that starts while another one to the same target is open gets its own
    temporary file (a fixed ``.name.tmp`` would be shared and truncated): both complete,
    the target holds the one that finished last, and no temporary file is left."""
    target = tmp_path / "a.txt"

    def outer(f):
        f.write(b"outer")
        assert len(_listing(tmp_path)) == 1          # the outer temporary file
        write_text(target, "inner")                  # a second writer, meanwhile
        assert target.read_text() == "inner"
        f.write(b" done")

    atomic_write(target, outer)
    assert target.read_bytes() == b"outer done"
    assert _listing(tmp_path) == ["a.txt"]


def test_concurrent_writers_each_leave_a_whole_file(tmp_path):
    target = tmp_path / "a.txt"
    texts = [f"writer {k} " * 2000 for k in range(8)]
    errors = []

    def write(text):
        try:
            for _ in range(5):
                write_text(target, text)
        except Exception as err:   # noqa: BLE001 - collected for the assertion below
            errors.append(err)

    threads = [threading.Thread(target=write, args=(t,)) for t in texts]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert target.read_text() in texts
    assert _listing(tmp_path) == ["a.txt"]


def test_write_parquet_frame(tmp_path):
    frame = pd.DataFrame({"a": [1.0, 2.0], "b": [3, 4]}, index=[10, 11])
    path = write_parquet(tmp_path / "f.parquet", frame)
    back = pd.read_parquet(path)
    pd.testing.assert_frame_equal(back, frame.reset_index(drop=True))
    assert _listing(tmp_path) == ["f.parquet"]
