"""The files of one flight log: Parquet and MATLAB ``.mat``, with their metadata checks.

* :func:`write_parquet` / :func:`read_parquet`: one Parquet file per manoeuvre (pyarrow);
  the metadata dict travels as JSON under the schema-metadata key :data:`META_KEY`.
  :func:`read_parquet_bytes` reads the same format from bytes already in memory (a
  campaign folder checks a file's SHA-256 on the very bytes it then parses).
* :func:`write_mat` / :func:`read_mat`: one MATLAB ``.mat`` file (v5, :mod:`scipy.io`)
  per manoeuvre, one column vector per log column, named after the column, plus
  ``columns`` (cell array: the column order), ``dtypes`` (cell array of NumPy dtype
  names) and ``meta_json`` (the metadata as a JSON string). In MATLAB,
  ``S = load('file.mat')`` gives a struct with one field per column;
  ``jsondecode(S.meta_json)`` the metadata.

Both round trips are lossless: :meth:`FlightLog.equals` holds between the log written and
the log read back (bit-identical columns, same column order, same metadata). The index of
the DataFrame is not stored: logs read back have a default ``RangeIndex``.

Every write is atomic (:func:`sysid.io.atomic_write`): a crash mid-write leaves either
the previous target or none, never a half-written one. Folders of many logs (resumable
campaigns) are :mod:`sysid.flighttest.campaign_store`.
"""

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import scipy.io as sio

from ..errors import FlightLogError
from ..io import atomic_write
from .flightlog import FlightLog

__all__ = ["META_KEY", "MAT_RESERVED", "write_parquet", "read_parquet", "read_parquet_bytes",
           "write_mat", "read_mat", "check_mat_names"]

#: Parquet schema-metadata key under which the log's metadata (JSON) is stored.
META_KEY = b"f16_sysid_meta"
#: Variable names of a ``.mat`` file that are not columns.
MAT_RESERVED = ("columns", "dtypes", "meta_json")

_MATLAB_KEYWORDS = frozenset(
    "break case catch classdef continue else elseif end for function global if "
    "otherwise parfor persistent return spmd switch try while".split())
_MATLAB_NAMELENGTHMAX = 63
_MATLAB_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")


# --------------------------------------------------------------------------------------
# Metadata and column checks
# --------------------------------------------------------------------------------------

def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"{type(obj).__name__} is not JSON-serialisable")


def _meta_json(log):
    if not isinstance(log, FlightLog):
        raise FlightLogError(f"expected a FlightLog, got {type(log).__name__}.")
    if not isinstance(log.meta, dict):
        raise FlightLogError(f"log {log.name!r}: meta must be a dict, got "
                             f"{type(log.meta).__name__}.")
    try:
        return json.dumps(log.meta, default=_json_default)
    except (TypeError, ValueError) as err:
        raise FlightLogError(f"log {log.name!r}: meta is not JSON-serialisable ({err}).") \
            from None


def _parse_meta(text, source):
    try:
        meta = json.loads(text)
    except (ValueError, UnicodeDecodeError) as err:
        raise FlightLogError(f"{source}: the stored metadata is not valid JSON ({err}).") \
            from None
    if not isinstance(meta, dict):
        raise FlightLogError(f"{source}: the stored metadata is not a JSON object.")
    return meta


def _check_columns(log):
    cols = list(log.data.columns)
    bad = [c for c in cols if not isinstance(c, str)]
    if bad:
        raise FlightLogError(f"log {log.name!r}: column names must be strings, got {bad!r}.")
    if len(set(cols)) != len(cols):
        dup = sorted({c for c in cols if cols.count(c) > 1})
        raise FlightLogError(f"log {log.name!r}: duplicate column names {dup}.")
    return cols


# --------------------------------------------------------------------------------------
# Parquet
# --------------------------------------------------------------------------------------

def _arrow_table(log):
    _check_columns(log)
    meta = _meta_json(log)
    try:
        table = pa.Table.from_pandas(log.data, preserve_index=False)
    except (pa.ArrowException, TypeError, ValueError) as err:
        raise FlightLogError(f"log {log.name!r} cannot be converted to Arrow: {err}") \
            from None
    return table.replace_schema_metadata({**(table.schema.metadata or {}),
                                          META_KEY: meta.encode()})


def write_parquet(log, path):
    """Write one log to a Parquet file, atomically.

    Parameters
    ----------
    log : FlightLog
    path : str or path-like
        Target file (its folder must exist); replaced if it exists.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    FlightLogError
        The log cannot be stored (non-string or duplicate column names, metadata not
        JSON-serialisable, a column type Arrow does not know).
    """
    table = _arrow_table(log)
    return atomic_write(path, lambda f: pq.write_table(table, f))


def _read_parquet_source(source, label):
    try:
        table = pq.read_table(source)
    except (OSError, pa.ArrowException, ValueError) as err:
        raise FlightLogError(f"cannot read Parquet file {label}: {err}") from None
    raw = (table.schema.metadata or {}).get(META_KEY)
    if raw is None:
        raise FlightLogError(f"{label} is not a flight log: its Parquet schema has no "
                             f"{META_KEY.decode()!r} metadata.")
    meta = _parse_meta(raw, label)
    try:
        df = table.to_pandas()
    except (pa.ArrowException, TypeError, ValueError) as err:
        raise FlightLogError(f"cannot convert {label} to pandas: {err}") from None
    df = df.reset_index(drop=True)
    return FlightLog(df, meta)


def read_parquet(path):
    """Read a log written by :func:`write_parquet`.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    FlightLog
        Equal (:meth:`FlightLog.equals`) to the log written.

    Raises
    ------
    FlightLogError
        The file is missing, unreadable, or not a flight log.
    """
    path = Path(path)
    if not path.is_file():
        raise FlightLogError(f"no such Parquet file: {path}")
    return _read_parquet_source(str(path), str(path))


def read_parquet_bytes(data, label):
    """Read a log from the bytes of a file written by :func:`write_parquet`.

    Parameters
    ----------
    data : bytes
        The whole file.
    label : str
        Names the source in error messages (usually the file's path).

    Returns
    -------
    FlightLog

    Raises
    ------
    FlightLogError
        The bytes are not a Parquet file, or not a flight log.
    """
    return _read_parquet_source(pa.BufferReader(data), label)


# --------------------------------------------------------------------------------------
# MATLAB
# --------------------------------------------------------------------------------------

def check_mat_names(columns):
    """Raise :class:`FlightLogError` unless every column name is a valid MATLAB variable.

    A valid name starts with a letter, holds only letters, digits and underscores, is at
    most 63 characters long (``namelengthmax``), is not a MATLAB keyword, and is not one
    of :data:`MAT_RESERVED`.

    Parameters
    ----------
    columns : iterable of str
    """
    problems = []
    for c in columns:
        if not isinstance(c, str) or not _MATLAB_NAME.match(c):
            problems.append(f"{c!r} is not a MATLAB identifier (a letter, then letters, "
                            "digits or underscores)")
        elif len(c) > _MATLAB_NAMELENGTHMAX:
            problems.append(f"{c!r} is longer than {_MATLAB_NAMELENGTHMAX} characters")
        elif c in _MATLAB_KEYWORDS:
            problems.append(f"{c!r} is a MATLAB keyword")
        elif c in MAT_RESERVED:
            problems.append(f"{c!r} is reserved for the file's own variables {MAT_RESERVED}")
    if problems:
        raise FlightLogError("cannot write a .mat file: " + "; ".join(problems)
                             + ". Rename the column(s) first.")


def _cell(strings):
    arr = np.empty((len(strings), 1), dtype=object)
    for i, s in enumerate(strings):
        arr[i, 0] = s
    return arr


def write_mat(log, path):
    """Write one log to a MATLAB ``.mat`` file (v5), atomically.

    Layout: one column vector per log column, named after it; ``columns``, a cell array
    of the column names in order; ``dtypes``, a cell array of their NumPy dtype names
    (so that integer and boolean columns come back with their type); ``meta_json``, the
    metadata as a JSON string.

    Parameters
    ----------
    log : FlightLog
    path : str or path-like
        Target file (its folder must exist); replaced if it exists.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    FlightLogError
        A column name is not a valid MATLAB variable name (see :func:`check_mat_names`),
        a column is not numeric or boolean, or the metadata is not JSON-serialisable.
    """
    cols = _check_columns(log)
    check_mat_names(cols)
    meta = _meta_json(log)
    mdict, dtypes = {}, []
    for c in cols:
        arr = log.data[c].to_numpy()
        if arr.dtype.kind not in "biufc":
            raise FlightLogError(f"log {log.name!r}: column {c!r} has dtype {arr.dtype}; a "
                                 ".mat file holds numeric and boolean columns only.")
        mdict[c] = np.ascontiguousarray(arr).reshape(-1, 1)
        dtypes.append(arr.dtype.name)
    mdict["columns"] = _cell(cols)
    mdict["dtypes"] = _cell(dtypes)
    mdict["meta_json"] = meta

    def write(f):
        sio.savemat(f, mdict, format="5", oned_as="column", do_compression=False)

    return atomic_write(path, write)


def _mat_strings(value, name, label):
    try:
        return [str(np.asarray(e).ravel()[0]) if np.size(e) else ""
                for e in np.asarray(value, dtype=object).ravel()]
    except (TypeError, ValueError, IndexError):
        raise FlightLogError(f"{label}: variable {name!r} is not a cell array of strings.") \
            from None


def read_mat(path):
    """Read a log written by :func:`write_mat`.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    FlightLog
        Equal (:meth:`FlightLog.equals`) to the log written. Files written elsewhere
        (MATLAB) need the ``columns`` and ``meta_json`` variables; without ``dtypes`` the
        columns keep the type MATLAB stored.

    Raises
    ------
    FlightLogError
        The file is missing, unreadable, or lacks the layout of :func:`write_mat`.
    """
    path = Path(path)
    label = str(path)
    if not path.is_file():
        raise FlightLogError(f"no such .mat file: {path}")
    try:
        d = sio.loadmat(str(path), squeeze_me=False, chars_as_strings=True)
    except Exception as err:   # scipy's reader raises assorted errors on damaged files
        raise FlightLogError(f"cannot read .mat file {label}: {type(err).__name__}: "
                             f"{err}") from None
    for key in ("columns", "meta_json"):
        if key not in d:
            raise FlightLogError(f"{label} is not a flight log written by write_mat: it "
                                 f"lacks the variable {key!r}.")
    cols = _mat_strings(d["columns"], "columns", label)
    dtypes = _mat_strings(d["dtypes"], "dtypes", label) if "dtypes" in d else None
    if dtypes is not None and len(dtypes) != len(cols):
        raise FlightLogError(f"{label}: 'dtypes' lists {len(dtypes)} entries for "
                             f"{len(cols)} columns.")
    meta_raw = np.asarray(d["meta_json"]).ravel()
    meta = _parse_meta(str(meta_raw[0]) if meta_raw.size else "", label)
    missing = [c for c in cols if c not in d]
    if missing:
        raise FlightLogError(f"{label}: the column(s) {missing} listed in 'columns' are "
                             "not in the file.")
    data, n = {}, None
    for i, c in enumerate(cols):
        arr = np.asarray(d[c])
        if arr.ndim > 2 or (arr.ndim == 2 and min(arr.shape) > 1):
            raise FlightLogError(f"{label}: variable {c!r} has shape {arr.shape}; a column "
                                 "vector was expected.")
        arr = arr.reshape(-1)
        arr = arr.astype(arr.dtype.newbyteorder("="), copy=False)
        if dtypes is not None:
            try:
                arr = arr.astype(np.dtype(dtypes[i]), copy=False)
            except TypeError:
                raise FlightLogError(f"{label}: unknown dtype {dtypes[i]!r} for column "
                                     f"{c!r}.") from None
        if n is None:
            n = arr.size
        elif arr.size != n:
            raise FlightLogError(f"{label}: column {c!r} has {arr.size} samples, the first "
                                 f"column {n}.")
        data[c] = arr
    return FlightLog(pd.DataFrame(data, columns=cols), meta)
