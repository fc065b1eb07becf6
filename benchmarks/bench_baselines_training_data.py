"""MOF on the thesis campaign, fitted on each training data: the per-type data of the
thesis (a coefficient's own manoeuvre types) and every training manoeuvre (``global``,
what the headline models of ``reports/thesis_headline`` were trained on).

The checks of ``python -m sysid.compare`` fit the baselines on the run's
``--training-data`` (per-type by default), also beside headline models trained on every
manoeuvre: this shows what that choice is worth. Prints, per training data, each
coefficient's validation MSE and how many of the 12 validation manoeuvres MOF flies in
free flight within Theil U 0.1 on the excited channels (and how many diverge). Ideal
sensors, seed 0; about 10 minutes on 2 cores (MOF's selection on the global data is most
of it).

Run: ``python benchmarks/bench_baselines_training_data.py``
"""

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

THEIL_U_GOAL = 0.1


def main():
    from sysid.coefficients.preprocess import preprocess_logs
    from sysid.compare.checks import baseline_models
    from sysid.flighttest.campaign import thesis_campaign
    from sysid.flighttest.flight import fly_campaign
    from sysid.identification.datasets import COEFFICIENTS, coefficient_data
    from sysid.identification.metrics import score
    from sysid.identification.simulation import IdentifiedAeroModel, fly_logs

    t0 = time.perf_counter()
    logs = fly_campaign(thesis_campaign(), sensors="ideal", seed=0)
    data = preprocess_logs(logs)
    val = [lg for lg in logs if lg.meta["role"] == "validation"]
    print(f"{'training data':14s} " + " ".join(f"{c:>9s}" for c in COEFFICIENTS)
          + "  flights within Theil U 0.1 (diverged)   wall s")
    for td in ("per_type", "global"):
        models, mse = {}, []
        for coef in COEFFICIENTS:
            cd = coefficient_data(data, coef, training_data=td)
            models[coef] = baseline_models(coef, cd.train)["mof"].fit(cd.train)
            pred = models[coef].predict(cd.validation)
            mse.append(score(cd.validation[cd.target].to_numpy(), pred)["mse"])
        recs = fly_logs(val, aero_model=IdentifiedAeroModel(models))
        ok = sum(not r.diverged and all(r.metrics[ch]["theil_u"] <= THEIL_U_GOAL
                                        for ch in r.goal_channels) for r in recs)
        div = sum(r.diverged for r in recs)
        print(f"{td:14s} " + " ".join(f"{m:9.2e}" for m in mse)
              + f"  {ok:>2d} of {len(recs)} ({div})"
              + f"{time.perf_counter() - t0:>27.0f}")


if __name__ == "__main__":
    main()
