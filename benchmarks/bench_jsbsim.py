"""Flying a JSBSim campaign: 50 manoeuvres against the goal of 2 minutes, beside the
built-in F-16 plant on the same points (issue 23).

The points: the first 50 of ``campaigns/jsbsim_f16.toml`` (the thesis' test points that
JSBSim's F-16 trims: short periods, bank-to-banks and Dutch rolls), flown with ideal
sensors, each trimmed, sized and flown: by JSBSim's ``f16`` (one aircraft at a time, its
fly-by-wire as the campaign says: kept in pitch and roll, bypassed in yaw) and by the
built-in F-16 plant (one vectorised batch). Also the 42 manoeuvres of
``campaigns/jsbsim_c172p.toml``. Every flight is timed from an empty start (no
campaign folder), in this process; JSBSim's first load is included.

With ``--reconstruction``: instead, the c172p campaign flown with ideal sensors at
three input shapings (``input_lag_s`` 0.12 s, the default; 0.10 s; 0, a step held over
each sample), and the RMS error against JSBSim's truth of the coefficients reconstructed
with the default differentiator, over all records and on the worst one (the issue's
goal: 2e-4).

With ``--fcs``: instead, all of ``campaigns/jsbsim_f16.toml`` flown with JSBSim's F-16
control system kept, bypassed in the yaw channel (the campaign's setting), in the roll
and yaw channels, and at every actuator's input, and, per manoeuvre type, how many
manoeuvres reach their target within 0.9 of the command's travel (and how many
diverge: a peak response above 90 deg).

Run: ``python benchmarks/bench_jsbsim.py [--reconstruction | --fcs]``
"""

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

GOAL_S = 120.0


COEFFICIENTS = ("cd", "clift", "cm_cg", "cy", "cl_cg", "cn_cg")
RECONSTRUCTION_GOAL = 2e-4


def reconstruction():
    import numpy as np

    from sysid.coefficients.preprocess import preprocess_logs
    from sysid.flighttest.campaign import load_campaign
    from sysid.flighttest.flight import fly_campaign

    c172 = load_campaign(ROOT / "campaigns" / "jsbsim_c172p.toml")
    print(f"{'input_lag_s':>11s} {'':6s} " + " ".join(f"{c:>9s}" for c in COEFFICIENTS))
    for lag in (None, 0.10, 0.0):
        camp = c172 if lag is None else c172.replace(input_lag_s=lag)
        df = preprocess_logs(fly_campaign(camp, sensors="ideal", seed=0))
        err = {c: (df[c] - df["true_" + c]) ** 2 for c in COEFFICIENTS}
        every = [float(np.sqrt(e.mean())) for e in err.values()]
        worst = [float(np.sqrt(e.groupby(df["test_point"], observed=True).mean().max()))
                 for e in err.values()]
        label = "0.12 (def.)" if lag is None else f"{lag:.2f}"
        print(f"{label:>11s} {'all':6s} " + " ".join(f"{v:9.2e}" for v in every))
        print(f"{'':11s} {'worst':6s} " + " ".join(f"{v:9.2e}" for v in worst)
              + ("  (goal met)" if max(worst) <= RECONSTRUCTION_GOAL else ""))


def main():
    if "--reconstruction" in sys.argv[1:]:
        return reconstruction()
    from sysid.flighttest.campaign import load_campaign, thesis_campaign
    from sysid.flighttest.flight import fly_campaign

    jsb = load_campaign(ROOT / "campaigns" / "jsbsim_f16.toml")
    jsb_f16 = jsb.replace(name="jsbsim_f16_first_50", points=jsb.points[:50])
    thesis = thesis_campaign()
    fifty = thesis.replace(name="thesis_first_50", points=jsb_f16.points, cases={})
    c172 = load_campaign(ROOT / "campaigns" / "jsbsim_c172p.toml")
    rows = []
    for label, camp in (("built-in F-16, 50 thesis points", fifty),
                        ("JSBSim f16, the same 50 points", jsb_f16),
                        ("JSBSim c172p, campaigns/jsbsim_c172p.toml", c172)):
        t0 = time.perf_counter()
        logs = fly_campaign(camp, sensors="ideal", seed=0)
        wall = time.perf_counter() - t0
        met = sum(lg.meta["requirement_met"] for lg in logs)
        rows.append((label, len(logs), wall, met))
    base = rows[0][2]
    print(f"{'campaign':45s} {'manoeuvres':>10s} {'wall s':>8s} {'s each':>7s} "
          f"{'x F-16':>7s} {'target met':>10s}")
    for label, n, wall, met in rows:
        print(f"{label:45s} {n:10d} {wall:8.1f} {wall / n:7.2f} {wall / base:7.2f} "
              f"{met:>6d}/{n}")
    jsb = rows[1]
    print(f"\nJSBSim, 50 manoeuvres: {jsb[2]:.1f} s (goal < {GOAL_S:.0f} s): "
          f"{'met' if jsb[2] < GOAL_S else 'NOT met'}")


#: The F-16's FCS settings that ``--fcs`` compares: (label, fcs, fcs_bypass).
_YAW = {"fcs/rudder-position": "rudder", "fcs/yaw-load-pid": "off"}
_ROLL = {"fcs/aileron-position": "aileron", "fcs/aileron-control": "aileron"}
FCS_SETTINGS = (("kept", None, None),
                ("yaw bypassed (the campaign's)", "bypassed", _YAW),
                ("roll and yaw bypassed", "bypassed", _YAW | _ROLL),
                ("every actuator bypassed", "bypassed",
                 _YAW | _ROLL | {"fcs/elevator-position-normalized": "elevator"}))


def fcs_settings():
    import collections

    from sysid.flighttest.campaign import load_campaign
    from sysid.flighttest.flight import fly_campaign

    jsb = load_campaign(ROOT / "campaigns" / "jsbsim_f16.toml")
    kinds = ("short_period", "bank_to_bank", "dutch_roll")
    print(f"{'JSBSim f16 FCS':32s} " + " ".join(f"{k:>14s}" for k in kinds)
          + f" {'all':>9s} {'diverged':>9s} {'wall s':>7s}")
    for label, fcs, bypass in FCS_SETTINGS:
        camp = jsb.replace(fcs=fcs, fcs_bypass=bypass)
        t0 = time.perf_counter()
        logs = fly_campaign(camp, sensors="ideal", seed=0)
        wall = time.perf_counter() - t0
        met, n = collections.Counter(), collections.Counter()
        for lg in logs:
            n[lg.meta["manoeuvre"]] += 1
            met[lg.meta["manoeuvre"]] += bool(lg.meta["requirement_met"])
        diverged = sum(lg.meta["peak_response_deg"] > 90.0 for lg in logs)
        print(f"{label:32s} " + " ".join(f"{f'{met[k]}/{n[k]}':>14s}" for k in kinds)
              + f" {f'{sum(met.values())}/{len(logs)}':>9s} {diverged:9d} {wall:7.1f}")


if __name__ == "__main__":
    if "--fcs" in sys.argv[1:]:
        fcs_settings()
    else:
        main()
