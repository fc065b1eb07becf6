"""Data compatibility check on the thesis campaign: accuracy against the drawn sensor
errors, and speed (batched against one flight at a time).

    python benchmarks/bench_compat.py [--campaign thesis|quick] [--seed 0] [--sensors ...]

For each sensor preset (default: ``flight_test``, errors drawn per record, so each record
is a flight; ``flight_test_uncalibrated``, errors drawn per flight of one altitude) it
flies the campaign (hi-fi), estimates every flight's sensor errors in one batch, and
prints:

* the share of identified parameters within 3 standard errors of the truth, the count
  beyond 3 against the count a normal distribution expects, and the largest
  ``|error| / std``;
* the largest systematic error left in the corrected alpha and beta vanes (deg; the
  goal is 0.01) and how many records exceed 0.01 deg;
* per coefficient, the systematic error (RMS against the logs corrected with the true
  errors) before and after the correction;
* the wall time of the batch and, on the first 8 flights, batched against one flight at
  a time (the ratio measured in the same run).
"""

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sysid.coefficients.preprocess import preprocess_logs  # noqa: E402
from sysid.reconstruction import (  # noqa: E402
    correct_logs,
    correction_error_deg,
    group_by_flight,
    reconstruct,
    reconstruct_flights,
    remove_true_errors,
    sensor_error_table,
)
from sysid.flighttest.campaign import preset  # noqa: E402
from sysid.flighttest.flight import fly_campaign  # noqa: E402

COEFS = ("cd", "clift", "cm_ref", "cy", "cl_ref", "cn_ref")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--campaign", default="thesis")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sensors", nargs="+", default=["flight_test", "flight_test_uncalibrated"])
    args = ap.parse_args(argv)
    camp = preset(args.campaign)
    for sens in args.sensors:
        t0 = time.perf_counter()
        logs = fly_campaign(camp, None, sensors=sens, seed=args.seed)
        t_fly = time.perf_counter() - t0
        flights = group_by_flight(logs)
        t0 = time.perf_counter()
        corrected, results = correct_logs(logs, seed=args.seed)
        t_batch = time.perf_counter() - t0
        errs, n_flag, vane = [], 0, []
        for flight, res in zip(flights, results):
            tab = sensor_error_table(res, flight[0])
            ok = tab[tab.identified]
            errs += list(ok.error_in_std)
            n_flag += int((~tab.identified).sum())
            vane += [correction_error_deg(res, lg, fx) for lg, fx in zip(flight, res.logs)]
        errs = np.asarray(errs)
        expected = len(errs) * math.erfc(3 / math.sqrt(2))
        va = np.array([v["alpha_rad"] for v in vane])
        vb = np.array([v["beta_rad"] for v in vane])
        print(f"\n{sens}: {len(logs)} records, {len(flights)} flights "
              f"(fly {t_fly:.1f} s, compatibility batch {t_batch:.1f} s)")
        print(f"  identified parameters: {len(errs)} ({n_flag} flagged unidentifiable); "
              f"within 3 std: {np.mean(errs <= 3):.4f}; beyond 3: {int(np.sum(errs > 3))} "
              f"(normal: {expected:.1f}); largest |error|/std {errs.max():.2f}; "
              f"median {np.median(errs):.2f} (normal: 0.67)")
        print(f"  vane correction error [deg]: alpha max {va.max():.4f} (median "
              f"{np.median(va):.4f}, {int(np.sum(va > 0.01))} records > 0.01), beta max "
              f"{vb.max():.4f} (median {np.median(vb):.4f}, {int(np.sum(vb > 0.01))} "
              "records > 0.01)")
        raw, fixed = preprocess_logs(logs), preprocess_logs(corrected)
        ref = preprocess_logs([remove_true_errors(lg) for lg in logs])
        rms = lambda a, b: float(np.sqrt(np.mean((a - b) ** 2)))  # noqa: E731
        print("  systematic coefficient error (RMS vs truly corrected logs), uncorrected -> "
              "corrected; RMSE vs truth, uncorrected -> corrected:")
        for c in COEFS:
            print(f"    {c:7s} {rms(raw[c], ref[c]):.3e} -> {rms(fixed[c], ref[c]):.3e};  "
                  f"{rms(raw[c], raw['true_' + c]):.3e} -> {rms(fixed[c], raw['true_' + c]):.3e}")
        sub = flights[:8]
        t0 = time.perf_counter()
        reconstruct_flights(sub, seed=args.seed)
        t_b = time.perf_counter() - t0
        t0 = time.perf_counter()
        for f in sub:
            reconstruct(f, seed=args.seed)
        t_1 = time.perf_counter() - t0
        print(f"  {len(sub)} flights: batched {t_b:.2f} s, one at a time {t_1:.2f} s "
              f"(batched {t_1 / t_b:.2f}x faster)")


if __name__ == "__main__":
    main()
