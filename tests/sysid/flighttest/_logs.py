"""Helpers of the flight-log file tests: the settings of the flown folder, bit-level log
comparison, a synthetic log with awkward values, a folder listing and a stand-in crash."""

import json
import os

import numpy as np
import pandas as pd

from sysid.flighttest.flightlog import FlightLog

__all__ = ["KW", "Interrupted", "bits_equal", "synthetic_log", "listing"]

#: Settings of the ``flown`` campaign folder (tests/sysid/flighttest/conftest.py).
KW = dict(sensors="flight_test", seed=3)


class Interrupted(Exception):
    """Stands for a crash (Ctrl-C, a killed job) in the middle of a campaign."""


def bits_equal(a, b):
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


def synthetic_log():
    """A log of awkward columns (signed zeros, infinities, subnormals, int, bool, float32)
    and awkward metadata (unicode, nesting, empty containers), on a non-default index."""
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


def listing(folder):
    """The sorted names in ``folder``."""
    return sorted(os.listdir(folder))
