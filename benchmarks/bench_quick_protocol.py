"""The quick preset's training choice: early stopping on held-out manoeuvres or not.

The ``quick`` preset of ``python -m sysid.compare`` flies the ``reduced`` campaign (8
training manoeuvres per type). With the regressor's default early stopping, 20 % of the
training manoeuvres (2 of 8) are held out, and that removes envelope coverage the
validation manoeuvres need. This trains CD, CL and Cm (long_fs2) on the preset's data
(hi-fi, ``flight_test`` sensors, seed 0) both ways and prints the validation R^2, MSE and
wall time of each:

* ``hold-out``: 20 % of the training manoeuvres held out, up to 30 epochs, patience 8;
* ``all``: every training manoeuvre, a fixed 20 epochs (the preset's setting).

The validation manoeuvres only score; nothing is chosen on them here: the preset's
setting was fixed before this was run, and the script reports both.

Run: ``python benchmarks/bench_quick_protocol.py`` (about 1.5 minutes on 2 cores).
"""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sysid.coefficients.preprocess import preprocess_logs  # noqa: E402
from sysid.compare.config import PRESETS  # noqa: E402
from sysid.flighttest.campaign import preset  # noqa: E402
from sysid.flighttest.flight import fly_campaign  # noqa: E402
from sysid.identification.datasets import coefficient_data  # noqa: E402
from sysid.identification.features import FEATURE_SETS  # noqa: E402
from sysid.identification.metrics import score  # noqa: E402
from sysid.identification.regressor import CoefficientRegressor  # noqa: E402

SETTINGS = {"hold-out": dict(validation_fraction=0.2, epochs=30, patience=8),
            "all": dict(validation_fraction=0.0, epochs=PRESETS["quick"]["epochs"])}


def main():
    cfg = PRESETS["quick"]
    camp = preset(cfg["campaign"])
    data = preprocess_logs(fly_campaign(camp, fidelity="hifi", sensors="flight_test", seed=0))
    print(f"campaign {camp.name}: {len(camp.points)} manoeuvres; network 10 x 128, batch "
          f"{cfg['batch_size']}, seed 0")
    print(f"{'coefficient':11s} {'setting':9s} {'epochs':>6s} {'R2':>8s} {'MSE':>10s} "
          f"{'time [s]':>8s}  held out")
    for coef in ("CD", "CL", "Cm"):
        cd = coefficient_data(data, coef)
        for name, kw in SETTINGS.items():
            t0 = time.perf_counter()
            est = CoefficientRegressor(FEATURE_SETS["long_fs2"], cd.target, seed=0,
                                       batch_size=cfg["batch_size"], **kw).fit(cd.train)
            wall = time.perf_counter() - t0
            m = score(cd.validation[cd.target].to_numpy(), est.predict(cd.validation))
            print(f"{coef:11s} {name:9s} {est.epochs_run_:6d} {m['r2']:8.3f} {m['mse']:10.3e} "
                  f"{wall:8.1f}  {', '.join(est.held_out_points_) or '-'}", flush=True)


if __name__ == "__main__":
    main()
