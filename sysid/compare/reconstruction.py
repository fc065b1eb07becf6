"""The data compatibility stage of ``python -m sysid.compare --compat``: the sensor errors
estimated per flight, scored against the simulator's draws, and the coefficients of the
corrected logs against the uncorrected ones (both against the truth)."""

import numpy as np

from ..coefficients.preprocess import preprocess_logs
from ..reconstruction import (
    correction_error_deg,
    group_by_flight,
    remove_true_errors,
    sensor_error_table,
)
from ..flighttest.flightlog import TRUTH_PREFIX
from ..report import fmt

__all__ = ["compat_results", "write_compat", "SCORED_COEFFICIENTS"]

#: Reconstructed coefficients scored against the truth, before and after correction.
SCORED_COEFFICIENTS = ("cd", "clift", "cm_ref", "cy", "cl_ref", "cn_ref")
_LABELS = {"cd": "CD", "clift": "CL", "cm_ref": "Cm", "cy": "CY", "cl_ref": "Cl",
           "cn_ref": "Cn"}


def _rms(a, b):
    e = a.to_numpy() - b.to_numpy()
    return float(np.sqrt(np.mean(e * e)))


def compat_results(logs, results, data_raw, data_corrected):
    """Summary of a campaign's compatibility check.

    Parameters
    ----------
    logs : sequence of FlightLog
        The measured records (as flown).
    results : sequence of CompatResult
        One per flight of :func:`sysid.reconstruction.group_by_flight` ``(logs)``, in its order.
    data_raw, data_corrected : pandas.DataFrame
        :func:`~sysid.coefficients.preprocess.preprocess_logs` of the measured and of the
        corrected records.

    Returns
    -------
    dict
        ``flights`` (count), ``records``, ``parameters`` (per parameter: ``unit``,
        ``identified`` flights, ``max_error_in_std``, ``max_abs_error``, ``max_abs_true``),
        ``vane_correction_error_deg`` (largest systematic error left in alpha and beta
        over every record), ``coefficient_rmse_vs_truth`` (per coefficient: ``uncorrected``
        and ``corrected``), ``unidentifiable`` (flight -> flagged parameters) and
        ``truth_known`` (whether the logs carry their drawn sensor errors).
    """
    flights = group_by_flight(logs)
    params, unident = {}, {}
    vane = {"alpha_rad": 0.0, "beta_rad": 0.0}
    truth_known = all("sensor_errors" in log.meta for log in logs)
    for flight, res in zip(flights, results):
        name = str(flight[0].meta.get("flight", flight[0].name))
        if res.unidentifiable:
            unident[name] = list(res.unidentifiable)
        if not truth_known:
            continue
        tab = sensor_error_table(res, flight[0])
        for row in tab.itertuples():
            p = params.setdefault(row.parameter, {"unit": row.unit, "identified": 0,
                                                  "max_error_in_std": 0.0,
                                                  "max_abs_error": 0.0, "max_abs_true": 0.0})
            p["max_abs_true"] = max(p["max_abs_true"], abs(row.true))
            if row.identified:
                p["identified"] += 1
                p["max_error_in_std"] = max(p["max_error_in_std"], float(row.error_in_std))
                p["max_abs_error"] = max(p["max_abs_error"], abs(row.error))
        for log, fixed in zip(flight, res.logs):
            for c, v in correction_error_deg(res, log, fixed).items():
                vane[c] = max(vane[c], v)
    coefs = {}
    if TRUTH_PREFIX + "cd" in data_raw.columns:
        ref = preprocess_logs([remove_true_errors(lg) for lg in logs]) if truth_known else None
        for c in SCORED_COEFFICIENTS:
            truth = data_raw[TRUTH_PREFIX + c]
            coefs[c] = {"rmse_vs_truth": {"uncorrected": _rms(data_raw[c], truth),
                                          "corrected": _rms(data_corrected[c], truth)}}
            if ref is not None:
                coefs[c]["systematic"] = {"uncorrected": _rms(data_raw[c], ref[c]),
                                          "corrected": _rms(data_corrected[c], ref[c])}
    return {"flights": len(flights), "records": len(logs), "truth_known": truth_known,
            "parameters": params, "vane_correction_error_deg": vane if truth_known else None,
            "coefficients": coefs, "unidentifiable": unident}


def write_compat(rep, res):
    """The report section of :func:`compat_results`."""
    rep.h(1, "Data compatibility (flight-path reconstruction)")
    rep.p(f"Before preprocessing, `sysid.reconstruction.reconstruct` estimated the sensor "
          f"errors of each of the {res['flights']} flights ({res['records']} records) by "
          "output error on the kinematic equations (docs/compatibility.md), and the "
          "coefficients were reconstructed from the corrected logs.")
    if res["truth_known"]:
        rows = [[name, p["unit"], p["identified"], fmt(p["max_abs_true"]),
                 fmt(p["max_abs_error"]), fmt(p["max_error_in_std"])]
                for name, p in res["parameters"].items()]
        rep.p("Estimated against the drawn (true) sensor errors: over the flights where the "
              "parameter is identified, the largest absolute error and the largest error in "
              "standard errors (goal: within 3).")
        rep.table(["parameter", "unit", "flights identified", "largest true value",
                   "largest abs. error", "largest |error| / std"], rows)
        v = res["vane_correction_error_deg"]
        rep.p(f"Largest systematic error left in the corrected vanes over every sample: alpha "
              f"{v['alpha_rad']:.4f} deg, beta {v['beta_rad']:.4f} deg (goal 0.01 deg; the "
              "noise cancels in this measure).")
    if res["unidentifiable"]:
        items = "; ".join(f"{k}: {', '.join(v)}" for k, v in res["unidentifiable"].items())
        rep.p(f"Flagged unidentifiable (not excited by the flight's manoeuvres; held at zero "
              f"and left uncorrected): {items}.")
    if res["coefficients"]:
        rows = []
        for c, e in res["coefficients"].items():
            t, sy = e["rmse_vs_truth"], e.get("systematic")
            rows.append([_LABELS[c], t["uncorrected"], t["corrected"]]
                        + ([sy["uncorrected"], sy["corrected"]] if sy else ["", ""]))
        rep.p("Reconstructed coefficients, every sample of every record: RMSE against the "
              "simulator's truth (the noise and the differentiator's error included), and "
              "the systematic error, the RMS difference from the coefficients of the same "
              "logs corrected with the true sensor errors (the noise cancels; what the "
              "sensor errors and their correction contribute).")
        rep.table(["coefficient", "RMSE uncorrected", "RMSE corrected",
                   "systematic uncorrected", "systematic corrected"], rows)
