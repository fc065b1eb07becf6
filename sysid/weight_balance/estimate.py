"""Command line: weight and c.g. from the steady segments of flight logs.

``python -m sysid.wb_estimate --models DIR LOG [LOG ...] [--csv FILE]``

``DIR`` holds networks saved by :func:`sysid.weight_balance.models.save_wb_models`; with
``--train`` and no networks in ``DIR`` yet, or networks whose saved code fingerprint
(:func:`sysid.weight_balance.models.saved_wb_record`) is not the running code's, the
networks are trained first (the paper-preset training set plus a 10-deg climb setting,
Levenberg–Marquardt, about 90 s) and saved there, with their provenance record; without
``--train`` such networks are used, with a warning. Every log is read and checked first (the channels of
:data:`sysid.weight_balance.inflight.ESTIMATOR_COLUMNS`, finite values, time base, at
least one steady segment: :func:`~sysid.weight_balance.inflight.check_estimator_log`),
so that a bad log stops the command before any training. Logs are the project's Parquet
or ``.mat`` files, or plain tables with those columns (units in the names, as the schema
of ``docs/flight-log.md``): CSV files, or Parquet files without the project's metadata
(``pandas.DataFrame.to_parquet``), whose metadata come from the options, as a CSV
file's do (:func:`read_any_log`). One row per steady segment is printed, and written to
``FILE`` (atomically) with ``--csv``. Stage lines and progress go to stderr.

With ``--compat`` the logs are first corrected by the data compatibility check
(:func:`sysid.reconstruction.reconstruct`), as the records of one flight (they share their
sensor errors): vane, gyro and accelerometer biases and the vane scale factors. The
check needs the channels of :data:`sysid.reconstruction.ESTIMATOR_COLUMNS` and the accelerometer
position (the log's ``meta['accel_pos_ft']``, or ``--accel-pos`` for CSV and plain
Parquet logs).
"""

import argparse
import sys
import time
from pathlib import Path

import pandas as pd

from f16_model.errors import F16Error
from f16_model.units import RAD2DEG

from ..errors import FlightLogError, SysidError
from ..flighttest.flightlog import MEASURED_COLUMNS, FlightLog
from ..flighttest.logfiles import META_KEY, read_mat, read_parquet
from ..io import atomic_write
from ..progress import Progress, say
from .inflight import ESTIMATOR_COLUMNS

__all__ = ["main", "read_any_log"]

#: The file :func:`~sysid.weight_balance.models.save_wb_models` writes last.
_MODELS_FILE = "wb_models.json"


#: The estimator's channels with their units, for the help and the error messages.
CHANNELS_HELP = ", ".join(f"{c} ({MEASURED_COLUMNS[c].split(' (')[0]})"
                          for c in ESTIMATOR_COLUMNS)


def _read_log(path):
    """``(log, plain)``: the log of a file, and whether it is a plain table (a CSV file,
    or a Parquet file without the project's metadata) whose metadata come from the
    command's options."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".parquet", ".mat", ".csv"):
        raise FlightLogError(f"{path}: unknown log format {suffix!r}; give .parquet, .mat "
                             "or .csv.")
    if not path.is_file():
        kind = {".parquet": "Parquet", ".mat": "MATLAB", ".csv": "CSV"}[suffix]
        raise FlightLogError(f"no such {kind} file: {path}")
    if suffix == ".mat":
        return read_mat(path), False
    if suffix == ".csv":
        return FlightLog(pd.read_csv(path), {"test_point": path.stem}), True
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        schema_meta = pq.read_schema(path).metadata or {}
        if META_KEY in schema_meta:              # written by sysid.flighttest.logfiles
            return read_parquet(path), False
        df = pq.read_table(path).to_pandas().reset_index(drop=True)
    except (OSError, pa.ArrowException, ValueError, TypeError) as err:
        raise FlightLogError(f"cannot read Parquet file {path}: {err}") from None
    return FlightLog(df, {"test_point": path.stem}), True


def read_any_log(path):
    """A :class:`FlightLog` from a ``.parquet``, ``.mat`` or ``.csv`` file.

    Parameters
    ----------
    path : str or path-like
        A log written by :mod:`sysid.flighttest.logfiles` (Parquet with its metadata, or
        ``.mat``), or a plain table: a CSV file, or a Parquet file without the
        project's metadata (``pandas.DataFrame.to_parquet``). Columns are named and
        scaled as ``docs/flight-log.md`` (units in the names).

    Returns
    -------
    FlightLog
        A plain table's metadata is only its name (``test_point``, the file's stem): the
        command's options give the rest (``--accel-pos``).

    Raises
    ------
    FlightLogError
        The file is missing or unreadable, or its suffix is not ``.parquet``, ``.mat``
        or ``.csv``.
    """
    return _read_log(path)[0]


def _parser():
    ap = argparse.ArgumentParser(
        prog="python -m sysid.wb_estimate",
        description="Estimate weight and c.g. from the steady, wings-level segments of "
                    "flight logs with trained weight-and-balance networks. Every log is "
                    "checked before the networks are trained or loaded; stage lines go "
                    "to stderr.")
    ap.add_argument("logs", nargs="+", metavar="LOG",
                    help="flight log: .parquet, .mat or .csv file with the channels "
                         f"{CHANNELS_HELP}, named and scaled as docs/flight-log.md "
                         "(further columns are ignored). A .csv file or a plain Parquet "
                         "file (pandas to_parquet, without the project's f16_sysid_meta "
                         "metadata) has no metadata: the options give it (--accel-pos)")
    ap.add_argument("--models", required=True, metavar="DIR",
                    help="folder of networks saved by "
                         "sysid.weight_balance.models.save_wb_models")
    ap.add_argument("--train", action="store_true",
                    help="if DIR holds no networks, or networks saved by other "
                         "weight-and-balance code (their code fingerprint differs), train "
                         "them into DIR first (about 90 s)")
    ap.add_argument("--csv", metavar="FILE", help="also write the segments to FILE")
    ap.add_argument("--outside", choices=("raise", "drop"), default="raise",
                    help="segments outside the training envelope: stop with an error "
                         "(default) or drop them")
    ap.add_argument("--load-factor", choices=("measured", "steady"), default="measured",
                    help="load factor n of the weight relation W = -qbar S Cz / n: "
                         "'measured' (default), n = -az/g from the accelerometer, exact "
                         "through slow normal accelerations (a climb at fixed thrust); "
                         "'steady', n = cos(theta) as the paper's eq. (13), exact only in "
                         "steady flight")
    ap.add_argument("--seed", type=int, default=0,
                    help="training seed (with --train; default: 0)")
    ap.add_argument("--compat", action="store_true",
                    help="correct the logs first by the data compatibility check "
                         "(sensor biases and vane scale factors), the logs taken as the "
                         "records of one flight")
    ap.add_argument("--accel-pos", type=float, nargs=3, metavar=("X", "Y", "Z"),
                    help="accelerometer position relative to the c.g., ft, body axes "
                         "(for --compat, where a log's metadata lacks accel_pos_ft)")
    return ap


def _corrected(logs, paths, accel_pos):
    """The logs corrected by the compatibility check of one flight; stage lines."""
    from ..reconstruction import ESTIMATOR_COLUMNS, reconstruct

    fixed = []
    for path, log in zip(paths, logs):
        missing = [c for c in ESTIMATOR_COLUMNS if c not in log.data.columns]
        if missing:
            raise FlightLogError(f"{path}: --compat needs the column(s) {missing} (the "
                                 "kinematic reconstruction reads them).")
        if "accel_pos_ft" not in log.meta:
            if accel_pos is None:
                raise FlightLogError(f"{path}: --compat needs the accelerometer position: "
                                     "the log's metadata has no accel_pos_ft (CSV and plain "
                                     "Parquet logs carry no metadata); pass --accel-pos "
                                     "X Y Z (ft from the c.g., body axes).")
            log = FlightLog(log.data, dict(log.meta, accel_pos_ft=list(accel_pos)))
        fixed.append(log)
    say(f"data compatibility: estimating the sensor errors of the {len(fixed)} log(s) as "
        "one flight")
    res = reconstruct(fixed)
    say("  alpha bias {:.4f} deg, scale {:.4f}; beta bias {:.4f} deg, scale {:.4f}".format(
        res.biases["alpha_rad"] * RAD2DEG, res.scale_factors["alpha_rad"],
        res.biases["beta_rad"] * RAD2DEG, res.scale_factors["beta_rad"]))
    if res.unidentifiable:
        say(f"  not identifiable from these logs (held at zero): "
            f"{', '.join(res.unidentifiable)}")
    return res.logs


def _checked_logs(paths):
    """Read every log and check it for the estimator; raise naming the file."""
    from .inflight import check_estimator_log

    logs = []
    for path in paths:
        log, plain_table = _read_log(path)
        missing = [c for c in ESTIMATOR_COLUMNS if c not in log.data.columns]
        if missing:
            raise FlightLogError(
                f"{path}: log {log.name!r} lacks the column(s) {missing}. The estimator "
                f"needs {CHANNELS_HELP}, named and scaled as docs/flight-log.md.")
        if plain_table:
            say(f"{path}: a plain table without the project's metadata: metadata from the "
                "options, as for a CSV log")
        try:
            seg = check_estimator_log(log)
        except F16Error as err:          # the same error, naming the file
            try:
                named = type(err)(f"{path}: {err}")
            except TypeError:            # an error class with other arguments
                named = SysidError(f"{path}: {err}")
            raise named from None
        say(f"{path}: {len(log.data)} samples, {len(seg)} steady segment(s)")
        logs.append(log)
    return logs


def _train(folder, seed, why="holds no networks"):
    """Train the networks (training trims, then WNN and XNN by LM) and save them;
    ``why`` says why, after the folder's name."""
    from .data import training_spec, wb_trims
    from .models import fit_wb, save_wb_models

    t0 = time.perf_counter()
    say(f"{folder} {why}: training them (paper training set plus a 10-deg "
        "climb setting)")
    bar = None

    def trimmed(done, total):
        nonlocal bar
        if bar is None:
            bar = Progress(total, "generating training trims", unit="trim")
        bar.update(done - bar.n)

    say("generating training trims: stall-limit search per altitude")
    try:
        train = wb_trims(training_spec(climb_gamma_deg=(10.0,)), seed=seed, chunk=2000,
                         progress=trimmed)
    finally:
        if bar is not None:
            bar.close()
    say(f"training WNN (weight), then XNN (c.g.) with the WNN frozen: Levenberg–Marquardt "
        f"on {len(train)} trims, up to 300 iterations each (about 90 s)")
    models = fit_wb(train, method="lm", seed=seed)
    w, x = models.results["wnn"], models.results["xnn"]
    say(f"trained in {time.perf_counter() - t0:.0f} s: WNN {w['iterations']} iterations "
        f"({w['reason']}), RMSE {w['rmse_lbf']:.0f} lbf; XNN {x['iterations']} iterations "
        f"({x['reason']}), RMSE {x['rmse_cbar']:.4f} cbar")
    save_wb_models(models, folder)
    say(f"networks saved into {folder}")
    return models


def _uncertainty_note(seg):
    """What the standard-error columns hold, and the scatter across the segments."""
    from .inflight import SE_BLOCK_S, segment_scatter

    sc = segment_scatter(seg)
    note = ("weight_se_lbf, xcg_se: standard errors of each segment mean from its own "
            f"samples (sensor noise and unsteadiness inside the segment; overlapping batch "
            f"means over {SE_BLOCK_S:g}-s blocks). "
            "They leave out the networks' own error at each flight condition, usually much "
            "larger (docs/weight-balance.md).")
    if sc["n_segments"] < 2:
        return note + (" With one segment there is no scatter across conditions to show "
                       "the networks' error.")
    return note + (f"\nAcross the {sc['n_segments']} segments, if flown at one weight and "
                   f"c.g.: weight {sc['weight_lbf']:.6g} lbf, scatter (std) "
                   f"{sc['weight_scatter_lbf']:.3g} lbf; c.g. {sc['xcg']:.6g} cbar, scatter "
                   f"{sc['xcg_scatter']:.3g} cbar (the networks' error varies with the "
                   "condition: this scatter measures it, not an error common to all).")


def main(argv=None):
    args = _parser().parse_args(argv)
    from .inflight import estimate_weight_balance
    from .models import WBModelError, load_wb_models, saved_wb_record

    try:
        folder = Path(args.models)
        # Everything that can be checked without the networks, before any training.
        logs = _checked_logs(args.logs)
        if args.compat:
            logs = _corrected(logs, args.logs, args.accel_pos)
        if args.csv and not Path(args.csv).resolve().parent.is_dir():
            raise SysidError(f"--csv {args.csv}: the folder {Path(args.csv).parent} does "
                             "not exist.")
        if not (folder / _MODELS_FILE).is_file():
            if not args.train:
                raise WBModelError(
                    f"cannot load weight-and-balance networks from {folder}: it holds no "
                    f"saved networks ({_MODELS_FILE}). Pass --train to train them into "
                    f"{folder} first (about 90 s), or give --models the folder of saved "
                    "networks.")
            models = _train(folder, args.seed)
        else:
            rec = saved_wb_record(folder)
            if rec["stale"]:
                old = rec["code_fingerprint"] or "none recorded"
                why = (f"holds networks saved by other weight-and-balance code (code "
                       f"fingerprint {old}, now {rec['current']})")
                if not args.train:
                    say(f"warning: {folder} {why}; using them (--train retrains them)")
            # --train makes the folder a cache keyed by the code: changed code retrains.
            models = (_train(folder, args.seed, why) if rec["stale"] and args.train
                      else load_wb_models(folder))
        frames = []
        for path, log in zip(args.logs, logs):
            est = estimate_weight_balance(log, models, outside=args.outside,
                                          load_factor=args.load_factor)
            frames.append(est.segments.assign(log=str(path)))
            for r in est.dropped.itertuples(index=False):
                print(f"{path}: dropped {r.t_start_s:.2f}-{r.t_end_s:.2f} s ({r.reason})",
                      file=sys.stderr)
    except F16Error as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    seg = pd.concat(frames, ignore_index=True)
    seg = seg[["log"] + [c for c in seg.columns if c != "log"]]
    print(seg.to_string(index=False, float_format=lambda v: f"{v:.6g}"))
    print(_uncertainty_note(seg))
    if args.csv:
        text = seg.to_csv(index=False).encode()
        atomic_write(args.csv, lambda f: f.write(text))
    return 0


if __name__ == "__main__":
    sys.exit(main())
