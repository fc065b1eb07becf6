"""Command line: fly a campaign into a folder and summarise it.

``python -m sysid.fly --preset thesis --folder campaigns/thesis --sensors flight_test``
"""

import argparse
import sys

from f16_model.errors import F16Error

from ..progress import say
from .campaign import load_campaign, preset
from .flight import DEFAULT_BATCH_SIZE, fly_campaign
from .sensors import SENSOR_PRESETS
from .campaign_store import export_mat

__all__ = ["main"]


def _batch_size(text):
    """``--batch-size``: a positive integer or ``all``."""
    if text == "all":
        return text
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer or 'all', got {text!r}")
    return value


def _parser():
    ap = argparse.ArgumentParser(
        prog="python -m sysid.fly",
        description="Trim, size and fly a flight-test campaign through its plant (the F-16 "
                    "model, or a JSBSim aircraft the campaign file names); "
                    "write one Parquet file per manoeuvre and a manifest into FOLDER "
                    "(an interrupted run resumes where it stopped, losing at most one "
                    "chunk of --batch-size manoeuvres). Progress goes to stderr.")
    src = ap.add_mutually_exclusive_group()
    src.add_argument("--preset", choices=("quick", "thesis"), default="quick",
                     help="campaign preset (default: quick)")
    src.add_argument("--campaign", metavar="TOML", help="campaign file instead of a preset")
    ap.add_argument("--folder", required=True, help="campaign folder (created if needed)")
    ap.add_argument("--fidelity", choices=("hifi", "lofi"), default="hifi",
                    help="aerodynamic model: hifi, the NASA TP-1538 tables (clamped at "
                         "their alpha, beta and elevator limits, which each log records "
                         "in meta['left_tables']), or lofi, the Stevens & Lewis tables "
                         "(default: hifi)")
    ap.add_argument("--sensors", choices=sorted(SENSOR_PRESETS), default="flight_test",
                    help="sensor preset (default: flight_test)")
    ap.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    ap.add_argument("--batch-size", type=_batch_size, default=DEFAULT_BATCH_SIZE,
                    metavar="N",
                    help="fly and save this many manoeuvres at a time, so that an "
                         "interruption loses at most one chunk (all pending manoeuvres "
                         "are trimmed and sized once; each extra chunk costs about 3 s of "
                         "simulation overhead); 'all': every missing manoeuvre in one "
                         f"batch, nothing saved until the end (default: {DEFAULT_BATCH_SIZE})")
    ap.add_argument("--mat", metavar="DIR", help="also export every log as a .mat file")
    return ap


def main(argv=None):
    args = _parser().parse_args(argv)
    try:
        camp = load_campaign(args.campaign) if args.campaign else preset(args.preset)
        say(f"campaign {camp.name}: {len(camp.points)} test points, {args.fidelity}, "
            f"{args.sensors} sensors, seed {args.seed}, into {args.folder}")
        logs = fly_campaign(camp, args.folder, fidelity=args.fidelity, sensors=args.sensors,
                            seed=args.seed, progress=True, batch_size=args.batch_size)
        if args.mat:
            say(f"exporting {len(logs)} .mat files into {args.mat}")
            export_mat(logs, args.mat)
    except F16Error as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    # A JSBSim plant's inputs are its normalised pilot commands.
    unit = "deg" if camp.plant == "f16" else "cmd"
    print(f"{'test point':28s} {'role':10s} {'region':9s} {f'amp [{unit}]':>9s} "
          f"{'peak [deg]':>10s}  requirement")
    for lg in logs:
        m = lg.meta
        verdict = ("desired" if m["requirement_desired"] else "met") if m["requirement_met"] \
            else "NOT MET"
        amp = m["amplitude_deg"] if unit == "deg" else m["amplitude_norm"]
        print(f"{m['test_point']:28s} {m['role']:10s} {m['region']:9s} "
              f"{amp:9.3f} {m['peak_response_deg']:10.3f}  {verdict}")
    met = sum(lg.meta["requirement_met"] for lg in logs)
    print(f"\n{len(logs)} manoeuvres in {args.folder}; requirement met by {met}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
