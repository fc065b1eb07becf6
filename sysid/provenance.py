"""Where a result came from: the code, the libraries, the command, the machine and the time.

Two things live here.

:func:`code_fingerprint`
    A hash of the source of the packages that produce one kind of cached item, with the
    versions of the libraries that change its numbers. Every cache key of
    ``sysid.compare`` holds the fingerprint of its kind, so changed code, or a changed
    NumPy, TensorFlow or Keras, recomputes instead of silently reusing old results.
:func:`provenance` / :class:`RunClock`
    The ``provenance`` record of every ``summary.json``, ``best.json`` and saved model:
    git commit and dirty flag, Python and library versions, the exact command line, CPU
    count, and start and end time (UTC, ISO 8601). :func:`provenance_line` renders it
    as the one line each report prints.

The fingerprint reads files, so it is computed once per process and scope
(:func:`functools.lru_cache`); the scopes are named in :data:`CODE_SCOPES`.
"""

import hashlib
import os
import platform
import shlex
import subprocess
import sys
import time
from datetime import datetime, timezone
from functools import lru_cache
from importlib import metadata
from pathlib import Path

__all__ = ["CODE_SCOPES", "LIBRARY_SCOPES", "REPO_ROOT", "code_fingerprint", "git_state",
           "library_versions", "command_line", "provenance", "provenance_line",
           "RunClock", "utc_now", "run_stamp", "computed_by"]

#: The repository (or installed tree) root: the folder holding ``sysid/`` and
#: ``f16_model/``.
REPO_ROOT = Path(__file__).resolve().parents[1]

_DATA = ("f16_model", "sysid/flighttest", "sysid/coefficients", "sysid/reconstruction",
         "sysid/differentiate.py", "sysid/kinematics.py", "sysid/earth.py", "sysid/errors.py")
_MODEL = _DATA + ("sysid/identification", "sysid/backend.py", "sysid/compare/engine.py")

#: Scope -> the source paths (relative to :data:`REPO_ROOT`) whose code produces a cached
#: item of that kind. ``data``: flown logs and the modelling data; ``model``: trained
#: networks and cross-validation curves (the data's code, the estimators and the
#: training engine); ``checks``: baselines and proof-of-match flights; ``tune``: a
#: hyper-parameter search; ``weight_balance``: the weight-and-balance networks.
CODE_SCOPES = {
    "data": _DATA,
    "model": _MODEL,
    "checks": _MODEL + ("sysid/compare/checks.py",),
    "tune": _MODEL + ("sysid/compare/tune.py",),
    "weight_balance": _DATA + ("sysid/weight_balance", "sysid/backend.py"),
}

#: Scope -> the libraries whose version changes that kind's numbers.
LIBRARY_SCOPES = {
    "data": ("numpy", "scipy", "jsbsim"),
    "model": ("numpy", "scipy", "jsbsim", "pandas", "keras", "tensorflow", "tensorflow-cpu",
              "jax", "scikit-learn", "statsmodels"),
}
LIBRARY_SCOPES.update(checks=LIBRARY_SCOPES["model"], tune=LIBRARY_SCOPES["model"],
                      weight_balance=LIBRARY_SCOPES["model"])

#: Libraries listed in every provenance record (those installed).
_REPORTED = ("numpy", "scipy", "pandas", "matplotlib", "pyarrow", "keras", "tensorflow",
             "tensorflow-cpu", "jax", "scikit-learn", "statsmodels", "ray", "jsbsim",
             "f16-sysid")


def _dist_version(name):
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def library_versions(names=_REPORTED):
    """``{distribution: version}`` of the installed ones among ``names``, with
    ``python`` and the Keras backend (``KERAS_BACKEND``, default tensorflow)."""
    out = {"python": platform.python_version()}
    for name in names:
        v = _dist_version(name)
        if v is not None:
            out[name] = v
    if "keras" in out:
        keras = sys.modules.get("keras")
        try:            # the backend Keras runs on, once imported; else the one it will
            out["keras_backend"] = keras.backend.backend()
        except AttributeError:
            out["keras_backend"] = os.environ.get("KERAS_BACKEND", "tensorflow")
    return out


def _source_files(root, paths):
    for rel in paths:
        p = root / rel
        if p.is_file():
            yield p
        elif p.is_dir():
            yield from sorted(p.rglob("*.py"))


@lru_cache(maxsize=None)
def _fingerprint(scope, root):
    root = Path(root)
    h = hashlib.sha256()
    for f in _source_files(root, CODE_SCOPES[scope]):
        h.update(f.relative_to(root).as_posix().encode() + b"\0")
        h.update(f.read_bytes() + b"\0")
    libs = library_versions(LIBRARY_SCOPES[scope])
    h.update(repr(sorted(libs.items())).encode())
    return h.hexdigest()[:16]


def code_fingerprint(scope="model", root=None):
    """The fingerprint (16 hex digits) of the code and libraries behind a cached item.

    Parameters
    ----------
    scope : str
        A key of :data:`CODE_SCOPES` (``data``, ``model``, ``checks``, ``tune``,
        ``weight_balance``).
    root : path-like, optional
        The tree to read (default :data:`REPO_ROOT`).

    Returns
    -------
    str
        SHA-256 (first 16 hex digits) of every source file of the scope (path and bytes,
        in sorted order) and the versions of the scope's libraries
        (:data:`LIBRARY_SCOPES`). A one-character change of one file changes it.
    """
    if scope not in CODE_SCOPES:
        raise ValueError(f"code_fingerprint: unknown scope {scope!r}; the scopes are "
                         f"{sorted(CODE_SCOPES)}.")
    return _fingerprint(scope, str(Path(root or REPO_ROOT).resolve()))


def _git(args, root):
    """Git's output (unstripped: porcelain lines begin with a status column), or None."""
    try:
        done = subprocess.run(["git", *args], cwd=root, capture_output=True, text=True,
                              timeout=20, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None


def git_state(root=None):
    """``{"commit", "dirty", "dirty_paths"}`` of the tree at ``root`` (default
    :data:`REPO_ROOT`).

    ``dirty`` is true when a tracked file other than the published reports differs from
    the commit: ``reports/`` is what a run writes, so regenerating a report does not make
    its own provenance dirty. ``commit`` is None outside a git checkout (an installed
    package), and ``dirty`` is then None too.
    """
    root = Path(root or REPO_ROOT)
    commit = _git(["rev-parse", "HEAD"], root)
    commit = None if commit is None else commit.strip()
    if not commit:
        return {"commit": None, "dirty": None, "dirty_paths": []}
    status = _git(["status", "--porcelain", "--untracked-files=no", "--", ".",
                   ":(exclude)reports"], root) or ""
    paths = [line[3:] for line in status.splitlines() if len(line) > 3]
    return {"commit": commit, "dirty": bool(paths), "dirty_paths": paths[:20]}


def command_line(argv=None):
    """The command line of this process, as a shell would take it
    (``python -m sysid.compare all --preset quick``); ``argv`` default ``sys.argv``."""
    from_sys = argv is None
    argv = list(sys.argv if from_sys else argv)
    if not argv:
        return None
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    if from_sys and spec is not None and spec.name:
        return shlex.join(["python", "-m", spec.name.removesuffix(".__main__"), *argv[1:]])
    head = argv[0]
    if head.endswith(".py"):
        return shlex.join(["python", head, *argv[1:]])
    return shlex.join([Path(head).name, *argv[1:]])


def utc_now():
    """The time now, UTC, ISO 8601 to the second (``2026-12-17T13:20:05Z``)."""
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


class RunClock:
    """The start of a run: ``started`` (UTC, ISO 8601) and the wall clock since then.

    Made when a run starts; :meth:`provenance` closes the record at its end.
    """

    def __init__(self):
        self.started = utc_now()
        self._t0 = time.perf_counter()

    @property
    def wall_s(self):
        """Seconds since the run started."""
        return time.perf_counter() - self._t0

    def provenance(self, command=None, **extra):
        """:func:`provenance` of the run started at :attr:`started`, ending now."""
        return provenance(command, started=self.started, wall_s=self.wall_s, **extra)


def provenance(command=None, started=None, wall_s=None, root=None, **extra):
    """The ``provenance`` record of a result.

    Parameters
    ----------
    command : str, optional
        The command that produced it (default: this process' :func:`command_line`).
    started : str, optional
        Start time (UTC, ISO 8601); the end time is now.
    wall_s : float, optional
        The run's wall time, in seconds.
    root : path-like, optional
        The checkout (default :data:`REPO_ROOT`).
    **extra
        More entries (``from_cache``: what was reused and the runs that computed it).

    Returns
    -------
    dict
        ``commit``, ``dirty``, ``dirty_paths``, ``versions``, ``command``, ``cpu_count``,
        ``platform``, ``started``, ``ended``, ``wall_s`` and ``extra``'s entries.
    """
    out = dict(git_state(root))
    out.update(versions=library_versions(), command=command or command_line(),
               cpu_count=os.cpu_count(), platform=platform.platform(),
               machine=platform.machine(), started=started, ended=utc_now(),
               wall_s=None if wall_s is None else round(float(wall_s), 1))
    out.update(extra)
    return out


def provenance_line(prov):
    """One line for a report: ``Provenance: commit 1a2b3c4d (clean), Python 3.11.7,
    NumPy 2.4.6, Keras 3.16.0 (tensorflow) ...; 2 CPUs; 2026-12-17T13:20:05Z to ...;
    command `...`.``"""
    if not prov:
        return "Provenance: not recorded (a summary written before provenance existed)."
    commit = prov.get("commit")
    state = ("uncommitted changes" if prov.get("dirty") else "clean") if commit else None
    where = (f"commit {commit[:10]} ({state})" if commit
             else "no git commit (not run from a checkout)")
    v = prov.get("versions", {})
    libs = [f"Python {v['python']}"] if "python" in v else []
    for name, label in (("numpy", "NumPy"), ("scipy", "SciPy"), ("pandas", "pandas"),
                        ("keras", "Keras"), ("tensorflow", "TensorFlow"),
                        ("tensorflow-cpu", "TensorFlow"), ("jax", "JAX"),
                        ("jsbsim", "JSBSim")):
        if name in v:
            libs.append(f"{label} {v[name]}"
                        + (f" ({v['keras_backend']} backend)" if name == "keras"
                           and "keras_backend" in v else ""))
    parts = [where, ", ".join(libs), f"{prov.get('cpu_count')} CPU(s)",
             f"{prov.get('started')} to {prov.get('ended')} UTC"
             + (f" ({prov['wall_s']:.0f} s)" if prov.get("wall_s") is not None else "")]
    for key, what in (("from_cache", "result(s)"), ("cv_from_cache", "CV curve(s)")):
        cached = prov.get(key)
        if not cached or not cached.get("count"):
            continue
        runs = "; ".join(
            (f"{r['count']} by commit {r['commit'][:10]}, started {r.get('started')}"
             + (f", training {r['training_s']:.0f} s" if r.get("training_s") is not None
                else "") if r.get("commit") else
             f"{r['count']} cached before provenance was recorded")
            for r in cached.get("computed_by", []))
        parts.append(f"{cached['count']} {what} from the cache, computed by: "
                     f"{runs or 'runs that recorded no provenance'}")
    parts.append(f"command `{prov.get('command')}`")
    return "Provenance: " + "; ".join(parts) + "."


def run_stamp(prov):
    """The part of a run's provenance that a cached item keeps of the run that computed
    it: ``commit``, ``dirty``, ``started``, ``command``."""
    return {k: prov.get(k) for k in ("commit", "dirty", "started", "command")}


def computed_by(stamps):
    """The runs behind cached items: ``stamps`` (each a :func:`run_stamp` with the
    run's ``training_s``, or None for an item cached before provenance existed) ->
    ``[{"commit", "dirty", "started", "command", "training_s", "count"}]``, one per run,
    in order of first appearance (``commit`` None: no provenance recorded)."""
    runs = {}
    for st in stamps:
        st = st or {}
        key = (st.get("commit"), st.get("started"))
        if key not in runs:
            runs[key] = dict(run_stamp(st), training_s=st.get("training_s"), count=0)
        runs[key]["count"] += 1
    return list(runs.values())
