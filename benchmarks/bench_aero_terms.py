"""How far the feature sets' terms are from another aircraft's aerodynamics: JSBSim's
Cessna 172P, least squares on its true coefficients (issue 23's floor goal).

The c172p campaign (``campaigns/jsbsim_c172p.toml``) is flown with ideal sensors (seed
0) and preprocessed as a run does. For each coefficient, an OLS model is fitted to
JSBSim's *true* coefficient over every training manoeuvre and scored on the validation
manoeuvres, so the error is the terms' alone (no differentiator, no network). Its MSE
is set beside the reconstruction floor: the MSE of the reconstructed coefficient
against the truth on the same rows (``target_vs_truth``), which no model of the
reconstructed data can beat by much. The terms:

* ``phys``: the physics-informed set the run trains on this aircraft
  (``long_phys_no_lef``, ``lat_phys_no_lef``);
* ``+propwash``: with the slipstream terms the campaign declares (``EFFECT_TERMS``:
  ``thrust/qbar``, ``elevator*thrust/qbar``; ``rudder*thrust/qbar``), as the run has them;
* ``+alphadot``: with the ``alphadot`` effect's term ``adothat`` (``alphadot*cbar/(2V)``,
  alpha differentiated by the run's differentiator), the term of JSBSim's ``CLadot`` and
  ``Cmadot``; a flown model solves for alpha-dot in the plant;
* ``+both``: the two effects the campaign declares, as the run has them.

Run: ``python benchmarks/bench_aero_terms.py [--folder DIR]`` (``--folder``: a campaign
folder to fly into or resume from).
"""

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None):
    import numpy as np

    from sysid.coefficients.preprocess import preprocess_logs
    from sysid.flighttest.campaign import load_campaign
    from sysid.flighttest.flight import fly_campaign
    from sysid.identification.baselines import OLSRegressor
    from sysid.identification.datasets import COEFFICIENTS, coefficient_data
    from sysid.identification.features import (LATERAL_PHYS, LONGITUDINAL_PHYS,
                                               absent_surfaces)

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--folder", default=None, help="campaign folder (fly or resume)")
    args = ap.parse_args(argv)
    camp = load_campaign(ROOT / "campaigns" / "jsbsim_c172p.toml")
    t0 = time.perf_counter()
    logs = fly_campaign(camp, args.folder, sensors="ideal", seed=0)
    data = preprocess_logs(logs)
    flown_s = time.perf_counter() - t0
    absent = absent_surfaces(data)
    base = {"longitudinal": LONGITUDINAL_PHYS, "lateral": LATERAL_PHYS}
    variants = ("phys", "+propwash", "+alphadot", "+both")
    print(f"c172p campaign: {len(logs)} manoeuvres, flown and preprocessed in {flown_s:.0f} s; "
          f"absent {absent}, declared {camp.aero_effects}")
    print(f"{'coef':5s} {'floor':>9s} " + " ".join(f"{v:>18s}" for v in variants))
    for coef, (target, _, group) in COEFFICIENTS.items():
        cd = coefficient_data(data, coef, training_data="global")
        truth = "true_" + target
        val = cd.validation
        floor = float(np.mean((val[target] - val[truth]) ** 2))
        sets = {v: base[group].for_aircraft(group, absent, effects) for v, effects in
                (("phys", ()), ("+propwash", ("propwash",)), ("+alphadot", ("alphadot",)),
                 ("+both", ("propwash", "alphadot")))}
        cells = []
        for v in variants:
            m = OLSRegressor(sets[v], truth).fit(cd.train)
            mse = float(np.mean((m.predict(val) - val[truth]) ** 2))
            cells.append(f"{mse:9.2e} ({mse / floor:5.0f}x)")
        print(f"{coef:5s} {floor:9.2e} " + " ".join(f"{c:>18s}" for c in cells))


if __name__ == "__main__":
    main()
