"""Command line: fly a campaign into a folder and summarise it.

``python -m sysid.fly --preset thesis --folder campaigns/thesis --sensors flight_test``
"""

import argparse
import sys

from f16_model.errors import F16Error

from .campaign import load_campaign, preset
from .flight import fly_campaign
from .sensors import SENSOR_PRESETS
from .storage import export_mat

__all__ = ["main"]


def main(argv=None):
    ap = argparse.ArgumentParser(
        prog="python -m sysid.fly",
        description="Trim, size and fly a flight-test campaign through the F-16 model; "
                    "write one Parquet file per manoeuvre and a manifest into FOLDER "
                    "(an interrupted run resumes where it stopped).")
    src = ap.add_mutually_exclusive_group()
    src.add_argument("--preset", choices=("quick", "thesis"), default="quick",
                     help="campaign preset (default: quick)")
    src.add_argument("--campaign", metavar="TOML", help="campaign file instead of a preset")
    ap.add_argument("--folder", required=True, help="campaign folder (created if needed)")
    ap.add_argument("--fidelity", choices=("hifi", "lofi"), default="hifi")
    ap.add_argument("--sensors", choices=sorted(SENSOR_PRESETS), default="flight_test",
                    help="sensor preset (default: flight_test)")
    ap.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    ap.add_argument("--batch-size", type=int, default=None,
                    help="fly and save this many manoeuvres at a time (default: all)")
    ap.add_argument("--mat", metavar="DIR", help="also export every log as a .mat file")
    args = ap.parse_args(argv)
    try:
        camp = load_campaign(args.campaign) if args.campaign else preset(args.preset)
        logs = fly_campaign(camp, args.folder, fidelity=args.fidelity, sensors=args.sensors,
                            seed=args.seed, progress=True, batch_size=args.batch_size)
        if args.mat:
            export_mat(logs, args.mat)
    except F16Error as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"{'test point':28s} {'role':10s} {'region':9s} {'amp [deg]':>9s} "
          f"{'peak [deg]':>10s}  requirement")
    for lg in logs:
        m = lg.meta
        verdict = ("desired" if m["requirement_desired"] else "met") if m["requirement_met"] \
            else "NOT MET"
        print(f"{m['test_point']:28s} {m['role']:10s} {m['region']:9s} "
              f"{m['amplitude_deg']:9.3f} {m['peak_response_deg']:10.3f}  {verdict}")
    met = sum(lg.meta["requirement_met"] for lg in logs)
    print(f"\n{len(logs)} manoeuvres in {args.folder}; requirement met by {met}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
