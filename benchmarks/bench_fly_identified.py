"""Flying identified models: cost of the aerodynamic model inside the RK4 loop.

Re-flies the 9 validation manoeuvres of the ``reduced`` campaign (ideal sensors, cut to their first
``--seconds``) with :func:`sysid.identification.simulation.fly_logs`, in one batch, with:

* the tables (``aero_model=None``): the baseline, measured in the same run;
* six OLS models on the thesis' feature set 2 (:class:`OLSRegressor`);
* six thesis networks (10 x 128 ReLU) exported to NumPy (:meth:`CoefficientRegressor.to_numpy`);
* the same six networks called through Keras at every RK4 stage (what the export avoids);
* the OLS models and the exported networks with the ``alphadot`` effect (the longitudinal
  sets gain ``adothat``), so the plant solves each call's alpha-dot by secant iteration
  (:func:`f16_model.aero_model.solve_alpha_dot`: three model evaluations for a model
  affine in alpha-dot, the OLS one; up to eight for the networks).

Prints the wall time of each and its ratio to the tables. The networks are trained
for one epoch only: the cost does not depend on the weights.

Run: ``python benchmarks/bench_fly_identified.py [--seconds 3]``
"""

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sysid.coefficients.preprocess import preprocess_logs  # noqa: E402
from sysid.flighttest.campaign import reduced_campaign  # noqa: E402
from sysid.flighttest.flight import fly_points  # noqa: E402
from sysid.flighttest.flightlog import FlightLog  # noqa: E402
from sysid.identification.baselines import OLSRegressor  # noqa: E402
from sysid.identification.datasets import COEFFICIENTS, coefficient_data  # noqa: E402
from sysid.identification.features import LATERAL_FS2, LONGITUDINAL_FS2  # noqa: E402
from sysid.identification.regressor import CoefficientRegressor  # noqa: E402
from sysid.identification.simulation import IdentifiedAeroModel, fly_logs  # noqa: E402

_FS = {"longitudinal": LONGITUDINAL_FS2, "lateral": LATERAL_FS2}


def main(seconds=3.0):
    camp = reduced_campaign()
    logs = fly_points(camp.points, camp, sensors="ideal", seed=0)
    data = preprocess_logs(logs)
    ols, nets, ols_ad, nets_ad = {}, {}, {}, {}
    for coef, (target, _, group) in COEFFICIENTS.items():
        cd = coefficient_data(data, coef)
        fs_ad = _FS[group].with_effects(("alphadot",), group)
        ols[coef] = OLSRegressor(_FS[group], target).fit(cd.train)
        ols_ad[coef] = OLSRegressor(fs_ad, target).fit(cd.train)
        nets[coef] = CoefficientRegressor(_FS[group], target, epochs=1,
                                          validation_fraction=0).fit(cd.train)
        nets_ad[coef] = CoefficientRegressor(fs_ad, target, epochs=1,
                                             validation_fraction=0).fit(cd.train)
    n = int(round(seconds * camp.log_rate_hz)) + 1
    short = [FlightLog(log.data.iloc[:n].reset_index(drop=True), log.meta) for log in logs
             if log.meta["role"] == "validation"]
    cases = {
        "tables": None,
        "OLS (fs2)": IdentifiedAeroModel(ols),
        "networks, NumPy": IdentifiedAeroModel({c: m.to_numpy() for c, m in nets.items()}),
        "networks, Keras": IdentifiedAeroModel(nets),
        "OLS (fs2+adothat)": IdentifiedAeroModel(ols_ad),
        "networks+adothat": IdentifiedAeroModel({c: m.to_numpy() for c, m in nets_ad.items()}),
    }
    steps = (n - 1) * 2 * 4
    print(f"{len(short)} flights x {seconds:g} s at {camp.log_rate_hz:g} Hz, RK4 with 2 "
          f"substeps: {steps} model calls per batch")
    base = None
    for name, aero in cases.items():
        t0 = time.perf_counter()
        fly_logs(short, aero)
        dt = time.perf_counter() - t0
        base = dt if base is None else base
        print(f"{name:18s} {dt:7.2f} s  {dt / steps * 1e3:6.3f} ms per call  "
              f"{dt / base:6.2f} x tables")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0)
    main(ap.parse_args().seconds)
