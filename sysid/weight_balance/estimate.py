"""Command line: weight and c.g. from the steady segments of flight logs.

``python -m sysid.wb_estimate --models DIR LOG [LOG ...] [--csv FILE]``

``DIR`` holds networks saved by :func:`sysid.weight_balance.models.save_wb_models`; with ``--train``
and no ``DIR`` yet, the networks are trained first (the paper-preset training set plus
a 10-deg climb setting, Levenberg–Marquardt, about a minute) and saved there. Logs are
the project's Parquet or ``.mat`` files, or CSV files with the columns of
:data:`sysid.weight_balance.inflight.ESTIMATOR_COLUMNS` (units in the names, as the schema of
``docs/flight-log.md``). One row per steady segment is printed, and written to ``FILE``
(atomically) with ``--csv``.
"""

import argparse
import sys
from pathlib import Path

import pandas as pd

from f16_model.errors import F16Error

from ..errors import FlightLogError
from ..flighttest.flightlog import FlightLog
from ..flighttest.storage import atomic_write, read_mat, read_parquet

__all__ = ["main", "read_any_log"]


def read_any_log(path):
    """A :class:`FlightLog` from a ``.parquet``, ``.mat`` or ``.csv`` file."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".parquet":
        return read_parquet(path)
    if suffix == ".mat":
        return read_mat(path)
    if suffix == ".csv":
        if not path.is_file():
            raise FlightLogError(f"no such CSV file: {path}")
        return FlightLog(pd.read_csv(path), {"test_point": path.stem})
    raise FlightLogError(f"{path}: unknown log format {suffix!r}; give .parquet, .mat or .csv.")


def main(argv=None):
    ap = argparse.ArgumentParser(
        prog="python -m sysid.wb_estimate",
        description="Estimate weight and c.g. from the steady, wings-level segments of "
                    "flight logs with trained weight-and-balance networks.")
    ap.add_argument("logs", nargs="+", metavar="LOG", help=".parquet, .mat or .csv log")
    ap.add_argument("--models", required=True, metavar="DIR",
                    help="folder of networks saved by sysid.weight_balance.models.save_wb_models")
    ap.add_argument("--train", action="store_true",
                    help="train the networks into DIR first if DIR holds none")
    ap.add_argument("--csv", metavar="FILE", help="also write the segments to FILE")
    ap.add_argument("--outside", choices=("raise", "drop"), default="raise",
                    help="segments outside the training envelope: stop with an error "
                         "(default) or drop them")
    ap.add_argument("--load-factor", choices=("measured", "steady"), default="measured")
    ap.add_argument("--seed", type=int, default=0, help="training seed (with --train)")
    args = ap.parse_args(argv)
    from .inflight import estimate_weight_balance
    from .models import load_wb_models

    try:
        folder = Path(args.models)
        if args.train and not (folder / "wb_models.json").is_file():
            from .data import training_spec, wb_trims
            from .models import fit_wb, save_wb_models

            print(f"training the networks into {folder} ...", file=sys.stderr)
            train = wb_trims(training_spec(climb_gamma_deg=(10.0,)), seed=args.seed)
            save_wb_models(fit_wb(train, method="lm", seed=args.seed), folder)
        models = load_wb_models(folder)
        frames = []
        for path in args.logs:
            log = read_any_log(path)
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
    if args.csv:
        text = seg.to_csv(index=False).encode()
        atomic_write(args.csv, lambda f: f.write(text))
    return 0


if __name__ == "__main__":
    sys.exit(main())
