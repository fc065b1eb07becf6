"""Resumable campaign folders: one Parquet file per test point and a manifest.

:class:`CampaignStore` keeps one Parquet file per test point
(:mod:`sysid.flighttest.logfiles`) and a ``manifest.json`` (the campaign as TOML, the run
settings, and per test point its file, status, number of rows and SHA-256), rewritten
atomically after every saved log (:mod:`sysid.io`). :func:`export_mat` writes a folder's logs (or any logs) as ``.mat``
files. This module only reads and writes; flying a campaign into a folder, resuming
where it stopped, is :func:`sysid.flighttest.flight.fly_campaign`. One process at a time
may write to a campaign folder.
"""

import hashlib
import json
import os
import re
import tempfile
import tomllib
from dataclasses import fields
from pathlib import Path

import numpy as np

from f16_model import AircraftParams

from ..errors import FlightLogError, plain
from ..io import write_text
from .campaign import campaign_to_toml, load_campaign
from .flightlog import FlightLog
from .logfiles import read_parquet_bytes, write_mat, write_parquet
from .sensors import DEFAULT_ACCEL_POS_FT, sensor_preset, sensor_settings

__all__ = ["FORMAT_VERSION", "MANIFEST_NAME", "CampaignStore", "export_mat"]

#: Version of the campaign-folder layout written by this module.
FORMAT_VERSION = 1
#: File name of a campaign folder's manifest.
MANIFEST_NAME = "manifest.json"

_FIDELITIES = ("hifi", "lofi")
_SAFE_FILE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*\Z")
_CHUNK = 1 << 20


def _sha256_bytes(data):
    return hashlib.sha256(data).hexdigest()


def _sha256_file(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


#: How many names an error message lists before it counts the rest.
_SHOW_NAMES = 3


def _some(items, show=_SHOW_NAMES):
    """``'a, b, c, and 5 more'``: the first ``show`` items, then how many are left."""
    items = [str(i) for i in items]
    head = ", ".join(items[:show])
    rest = len(items) - show
    return head + (f", and {rest} more" if rest > 0 else "")


def _counted(n, one, many):
    return f"{n} {one if n == 1 else many}"


def _write_json(path, obj):
    """The manifest as indented JSON, atomically (a crash leaves the previous one)."""
    write_text(path, json.dumps(obj, indent=1) + "\n")


def _file_names(names):
    """Parquet file name per test point: the name itself when it is a safe file name,
    else a sanitised name with a hash; names equal but for case get a hash too."""
    stems = {}
    for n in names:
        s = n if _SAFE_FILE.match(n) else re.sub(r"[^A-Za-z0-9._-]", "_", n).lstrip(".")
        if s != n or not s:
            s = f"{s}_{hashlib.sha256(n.encode()).hexdigest()[:8]}"
        stems[n] = s
    lower = [s.lower() for s in stems.values()]
    for n, s in stems.items():
        if lower.count(s.lower()) > 1:
            stems[n] = f"{s}_{hashlib.sha256(n.encode()).hexdigest()[:8]}"
    return {n: s + ".parquet" for n, s in stems.items()}


def _params_dict(params):
    params = AircraftParams() if params is None else params
    if not isinstance(params, AircraftParams):
        raise FlightLogError(f"params must be AircraftParams, got {type(params).__name__}.")
    if params.batched_fields:
        raise FlightLogError(
            f"a campaign folder needs scalar aircraft parameters (the fields "
            f"{list(params.batched_fields)} hold per-row arrays, which would not follow the "
            "test points of a resumed campaign); fly without a folder instead.")
    return {f.name: float(getattr(params, f.name)) for f in fields(params)}


def _run_settings(fidelity, sensors, seed, accel_pos_ft, params):
    if fidelity not in _FIDELITIES:
        raise FlightLogError(f"fidelity must be one of {_FIDELITIES}, got {fidelity!r}.")
    preset = sensor_preset(sensors)
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise FlightLogError(f"seed must be an integer, got {plain(seed)}.")
    try:
        pos = [float(v) for v in accel_pos_ft]
    except (TypeError, ValueError):
        raise FlightLogError(f"accel_pos_ft must be three numbers, got "
                             f"{plain(accel_pos_ft)}.") \
            from None
    if len(pos) != 3 or not all(np.isfinite(pos)):
        raise FlightLogError(f"accel_pos_ft must be three finite numbers, got "
                             f"{plain(accel_pos_ft)}.")
    return {
        "format_version": FORMAT_VERSION,
        "fidelity": fidelity,
        "sensors": preset.name,
        "sensor_errors": sensor_settings(preset),
        "seed": int(seed),
        "accel_pos_ft": pos,
        "params": _params_dict(params),
    }


def _campaign_differences(old_toml, new_toml):
    """How the requested campaign differs from the folder's: full phrases, each a count
    and the first few names where many test points differ."""
    if old_toml == new_toml:
        return []
    try:
        old, new = tomllib.loads(old_toml), tomllib.loads(new_toml)
    except tomllib.TOMLDecodeError:
        return ["the folder's stored campaign definition cannot be parsed"]
    out = []
    oc, nc = old.get("campaign", {}), new.get("campaign", {})
    for k in sorted(set(oc) | set(nc)):
        if oc.get(k) != nc.get(k):
            out.append(f"campaign {k}: folder has {plain(oc.get(k))}, requested "
                       f"{plain(nc.get(k))}")
    op = {p.get("name"): p for p in old.get("points", [])}
    np_ = {p.get("name"): p for p in new.get("points", [])}
    added = [n for n in np_ if n not in op]
    removed = [n for n in op if n not in np_]
    changed = [n for n in np_ if n in op and np_[n] != op[n]]
    if added:
        out.append(f"{_counted(len(added), 'test point', 'test points')} not in the folder's "
                   f"campaign ({_some(added)})")
    if removed:
        out.append(f"{_counted(len(removed), 'test point', 'test points')} of the folder "
                   f"missing from the requested campaign ({_some(removed)})")
    if changed:
        out.append(f"{_counted(len(changed), 'test point', 'test points')} defined "
                   f"differently ({_some(changed)})")
    if not (added or removed or changed) and list(op) != list(np_):
        out.append("the test points are in another order")
    if old.get("cases", {}) != new.get("cases", {}):
        out.append("the cases differ")
    return out or ["the campaign definitions differ (TOML text)"]


def _settings_differences(old, new):
    out = []
    for k in sorted(set(old) | set(new)):
        a, b = old.get(k), new.get(k)
        if a == b:
            continue
        if k == "sensor_errors":
            if old.get("sensors") == new.get("sensors"):
                out.append(f"sensor preset {new.get('sensors')!r}: its noise, bias or delays "
                           "differ from those the folder was flown with")
        elif k == "params":
            a, b = a or {}, b or {}
            diff = [f"{f} {plain(a.get(f))} -> {plain(b.get(f))}"
                    for f in sorted(set(a) | set(b)) if a.get(f) != b.get(f)]
            what = _counted(len(diff), "aircraft parameter differs",
                            "aircraft parameters differ")
            out.append(f"{what} ({_some(diff)})")
        elif k == "sensors":
            out.append(f"sensor preset: folder has {plain(a)}, requested {plain(b)}")
        else:
            out.append(f"{k}: folder has {plain(a)}, requested {plain(b)}")
    return out


class CampaignStore:
    """A campaign folder: one Parquet file per test point and a ``manifest.json``.

    ``CampaignStore(folder)`` opens an existing folder; :meth:`open` creates one, or
    opens an existing one after checking that it holds the same campaign and settings.

    The manifest holds ``format_version``, ``campaign_toml`` (:func:`campaign_to_toml`),
    ``settings`` (fidelity, sensor preset name and its error levels, seed, accelerometer
    position, aircraft parameters and the format version) and ``points``: per test point,
    in campaign order, ``file``, ``status`` (``'pending'`` or ``'done'``), ``rows`` and
    ``sha256`` (of the file). It is rewritten atomically after every saved log.

    Parameters
    ----------
    folder : str or path-like
        A folder holding a ``manifest.json``.

    Raises
    ------
    FlightLogError
        No manifest, or an unreadable one.
    """

    def __init__(self, folder):
        self.folder = Path(folder)
        self._manifest = self._read_manifest()

    # -- creation --------------------------------------------------------------------

    @classmethod
    def open(cls, folder, campaign, fidelity="hifi", sensors="ideal", seed=0,
             accel_pos_ft=DEFAULT_ACCEL_POS_FT, params=None):
        """Create a campaign folder, or open an existing one with the same settings.

        Parameters
        ----------
        folder : str or path-like
            Created (with its parents) when absent.
        campaign : Campaign
        fidelity : {'hifi', 'lofi'}
        sensors : str or SensorPreset
        seed : int
        accel_pos_ft : (3,) sequence of float
        params : AircraftParams, optional
            Scalar fields only. ``None``: the reference aircraft.

        Returns
        -------
        CampaignStore

        Raises
        ------
        FlightLogError
            The folder holds a manifest of another campaign or other settings (the
            message lists the differences), an unreadable manifest, or an invalid setting.
        """
        folder = Path(folder)
        settings = _run_settings(fidelity, sensors, seed, accel_pos_ft, params)
        toml = campaign_to_toml(campaign)
        manifest_path = folder / MANIFEST_NAME
        if manifest_path.exists():
            store = cls(folder)
            diffs = _settings_differences(store.settings, settings)
            diffs += _campaign_differences(store._manifest.get("campaign_toml", ""), toml)
            if diffs:
                raise FlightLogError(
                    f"the campaign folder {folder} holds another campaign or was flown "
                    "with other settings: "
                    + "; ".join(diffs) + f". Use another folder, or delete {folder} to "
                    "start over.")
            return store
        if folder.exists() and not folder.is_dir():
            raise FlightLogError(f"{folder} exists and is not a folder.")
        folder.mkdir(parents=True, exist_ok=True)
        files = _file_names([p.name for p in campaign.points])
        manifest = {
            "format_version": FORMAT_VERSION,
            "campaign_toml": toml,
            "settings": settings,
            "points": {p.name: {"file": files[p.name], "status": "pending", "rows": None,
                                "sha256": None} for p in campaign.points},
        }
        _write_json(manifest_path, manifest)
        return cls(folder)

    def _read_manifest(self):
        path = self.folder / MANIFEST_NAME
        if not path.is_file():
            raise FlightLogError(f"{self.folder} is not a campaign folder: it has no "
                                 f"{MANIFEST_NAME}.")
        try:
            manifest = json.loads(path.read_text())
        except (OSError, ValueError) as err:
            raise FlightLogError(f"cannot read {path}: {err}. Delete {self.folder} to start "
                                 "over.") from None
        if (not isinstance(manifest, dict) or not isinstance(manifest.get("points"), dict)
                or not isinstance(manifest.get("settings"), dict)):
            raise FlightLogError(f"{path} is not a campaign manifest. Delete {self.folder} "
                                 "to start over.")
        version = manifest.get("format_version")
        if version != FORMAT_VERSION:
            raise FlightLogError(f"{path} has format_version {version!r}; this code reads "
                                 f"version {FORMAT_VERSION}. Use another folder, or delete "
                                 f"{self.folder} to start over.")
        return manifest

    # -- properties ------------------------------------------------------------------

    @property
    def manifest(self):
        """A copy of the manifest (dict)."""
        return json.loads(json.dumps(self._manifest))

    @property
    def settings(self):
        """The run settings (dict): fidelity, sensors, seed, accel_pos_ft, params..."""
        return json.loads(json.dumps(self._manifest["settings"]))

    @property
    def names(self):
        """Test-point names, in campaign order."""
        return list(self._manifest["points"])

    @property
    def campaign(self):
        """The stored campaign (:class:`Campaign`), read back from its TOML."""
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "campaign.toml"
            path.write_text(self._manifest["campaign_toml"])
            return load_campaign(path)

    def path(self, name):
        """The Parquet file of test point ``name``."""
        return self.folder / self._entry(name)["file"]

    def _entry(self, name):
        try:
            return self._manifest["points"][name]
        except KeyError:
            raise FlightLogError(f"campaign folder {self.folder} has no test point "
                                 f"{name!r}.") from None

    # -- state -----------------------------------------------------------------------

    def done(self):
        """Names of the finished test points.

        A test point is done when the manifest says so, its file exists and the file's
        SHA-256 matches the manifest: a missing or corrupt file counts as not done.

        Returns
        -------
        set of str
        """
        out = set()
        for name, entry in self._manifest["points"].items():
            if entry.get("status") != "done":
                continue
            path = self.folder / entry["file"]
            try:
                if _sha256_file(path) == entry.get("sha256"):
                    out.add(name)
            except OSError:
                continue
        return out

    def pending(self):
        """Names of the test points not done (see :meth:`done`), in campaign order."""
        done = self.done()
        return [n for n in self.names if n not in done]

    # -- saving and loading ----------------------------------------------------------

    def _check_log(self, log):
        s, m = self._manifest["settings"], log.meta
        checks = (("fidelity", "fidelity", s["fidelity"]),
                  ("sensor_preset", "sensor preset", s["sensors"]),
                  ("seed", "seed", s["seed"]),
                  ("accel_pos_ft", "accel_pos_ft", s["accel_pos_ft"]))
        for key, label, want in checks:
            if key in m:
                got = [float(v) for v in m[key]] if key == "accel_pos_ft" else m[key]
                if got != want:
                    raise FlightLogError(f"log {log.name!r} was flown with {label} "
                                         f"{plain(got)}; the campaign folder {self.folder} "
                                         f"holds {plain(want)}.")

    def save(self, log):
        """Store one log: its Parquet file atomically, then the manifest atomically.

        Parameters
        ----------
        log : FlightLog
            Its ``name`` (``meta['test_point']``) must be a test point of the campaign;
            its fidelity, sensor preset, seed and accelerometer position (where its meta
            has them) must match the folder's settings.

        Returns
        -------
        pathlib.Path
            The Parquet file.

        Raises
        ------
        FlightLogError
        """
        if not isinstance(log, FlightLog):
            raise FlightLogError(f"expected a FlightLog, got {type(log).__name__}.")
        entry = self._entry(log.name)
        self._check_log(log)
        path = write_parquet(log, self.folder / entry["file"])
        new = json.loads(json.dumps(self._manifest))
        new["points"][log.name].update(status="done", rows=len(log.data),
                                       sha256=_sha256_file(path))
        _write_json(self.folder / MANIFEST_NAME, new)
        self._manifest = new
        return path

    def load(self, name):
        """The stored log of test point ``name``, after checking its SHA-256.

        Raises
        ------
        FlightLogError
            Not done yet, file missing, or checksum mismatch (a corrupt file:
            :func:`fly_campaign` flies the point again).
        """
        entry = self._entry(name)
        if entry.get("status") != "done":
            raise FlightLogError(f"test point {name!r} of {self.folder} is not done yet.")
        path = self.folder / entry["file"]
        try:
            data = path.read_bytes()
        except OSError as err:
            raise FlightLogError(f"test point {name!r}: cannot read {path} ({err}); "
                                 "fly_campaign flies it again.") from None
        if _sha256_bytes(data) != entry.get("sha256"):
            raise FlightLogError(f"test point {name!r}: {path} does not match its checksum "
                                 "in the manifest (a corrupt file); fly_campaign flies it "
                                 "again.")
        return read_parquet_bytes(data, str(path))

    def load_all(self):
        """Every log, in campaign order.

        Raises
        ------
        FlightLogError
            Some test points are not done (or their files are missing or corrupt).
        """
        pending = self.pending()
        if pending:
            raise FlightLogError(f"campaign folder {self.folder}: {len(pending)} test "
                                 f"point(s) not done: {pending}. Run fly_campaign to fly "
                                 "them.")
        return [self.load(n) for n in self.names]

    def __repr__(self):
        return (f"CampaignStore({str(self.folder)!r}: {len(self.done())} of "
                f"{len(self.names)} done)")


def export_mat(folder_or_logs, out_folder):
    """Write one ``.mat`` file per log (:func:`write_mat`) into ``out_folder``.

    Parameters
    ----------
    folder_or_logs : str, path-like, CampaignStore or iterable of FlightLog
        A campaign folder (every test point must be done) or logs.
    out_folder : str or path-like
        Created when absent. Files are named after the logs (``<name>.mat``, the name
        made file-safe where needed).

    Returns
    -------
    list of pathlib.Path
        The files written, in the order of the logs.

    Raises
    ------
    FlightLogError
        Logs with the same name, invalid column names, or an incomplete campaign folder.
    """
    if isinstance(folder_or_logs, CampaignStore):
        logs = folder_or_logs.load_all()
    elif isinstance(folder_or_logs, (str, os.PathLike)):
        logs = CampaignStore(folder_or_logs).load_all()
    else:
        logs = list(folder_or_logs)
    bad = [type(x).__name__ for x in logs if not isinstance(x, FlightLog)]
    if bad:
        raise FlightLogError(f"export_mat expects FlightLogs, got {sorted(set(bad))}.")
    names = [str(log.name) for log in logs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise FlightLogError(f"several logs share the name(s) {dup}; one .mat file each "
                             "needs distinct names.")
    out = Path(out_folder)
    out.mkdir(parents=True, exist_ok=True)
    files = _file_names(names)
    return [write_mat(log, out / (files[n][:-len(".parquet")] + ".mat"))
            for log, n in zip(logs, names)]
