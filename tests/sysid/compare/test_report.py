"""Tests of :mod:`sysid.compare.report`: what a report may conclude and quote.

The report is written from hand-made results (no training), so each rule is checked on
exactly the case it is about: one envelope case, a region without validation
manoeuvres, the thesis protocol and the reduced one.
"""

import math

import numpy as np
import pandas as pd
import pytest

from sysid.compare.report import (
    conclusion_envelope,
    plot_envelope,
    thesis_inconsistencies,
    write_report,
)
from sysid.compare.thesis_results import FEATURE_SET_RESULTS

M = {"mse": 1e-5, "mae": 2e-3, "rmse": 3e-3, "r2": 0.9, "theil_u": 0.05, "nrmse": 0.1}


def _entry(mse, regions=("linear",)):
    return {"overall": dict(M, mse=mse), "per_region": {r: dict(M, mse=mse) for r in regions},
            "per_manoeuvre": {"sp_a": dict(M, mse=mse)}, "n_train_samples": 100,
            "n_validation_samples": 50, "epochs_run": 3, "model_key": f"k{mse}"}


def _cfg(protocol):
    return {"comparison": "all", "preset": "quick" if protocol == "reduced" else "thesis",
            "protocol": protocol, "fidelity": "hifi", "sensors": "ideal", "seed": 0,
            "differentiator": "filtered", "network": "10 x 128 ReLU",
            "training": {"epochs": 3, "patience": 2, "batch_size": 1024},
            "campaign": "reduced", "campaign_counts": "short period 8 training + 3 validation",
            "envelope_feature_set": "long_fs2", "command": "python -m sysid.compare"}


def _results(cases):
    feats = {"CL": {"long_fs1": _entry(2e-5), "long_fs2": _entry(1e-5)}}
    return {"features": feats, "envelope": {c: _entry(1e-5 * (i + 1))
                                             for i, c in enumerate(cases)}}


def _spec(case, key):
    """An envelope model's spec: the fields the figures read (kind, case, key)."""
    from types import SimpleNamespace

    return SimpleNamespace(kind="envelope", case=case, key=key)


def _predictions(specs):
    t = np.arange(10) * 0.01
    frame = pd.DataFrame({"t_s": t, "cm_ref": np.sin(t), "prediction": np.sin(t) + 1e-3,
                          "test_point": "sp_a", "region": "linear"})
    return {s.key: frame for s in specs}


def test_thesis_inconsistency_is_exactly_the_cl_fs2_mae():
    bad = thesis_inconsistencies()
    assert list(bad) == [("CL", 2)]
    loss, mae, rmse = bad[("CL", 2)]
    assert (loss, mae) == FEATURE_SET_RESULTS["CL"][2]
    np.testing.assert_allclose(rmse, math.sqrt(5.9862e-07), rtol=1e-12)
    assert mae > rmse


def test_no_conclusion_from_a_single_case():
    lines = conclusion_envelope(_results(["sp_train"]))
    assert lines == ["Only 1 case was trained, so no case is ranked."]
    assert not any("Lowest" in x for x in lines)
    two = conclusion_envelope(_results(["linear", "full"]))
    assert two[0] == ("Full envelope: linear has the lowest loss (full 2x); one seed, so "
                      "the spread is unknown and no difference is called.")


def test_envelope_figure_only_draws_regions_with_data(tmp_path):
    specs = [_spec("sp_train", "k1e-05")]
    figs = plot_envelope(specs, _results(["sp_train"]), _predictions(specs), tmp_path)
    (name, path, caption), _ = figs
    assert name == "bars" and path.is_file()
    assert "squares: thesis" not in caption
    assert "no validation manoeuvre in the nonlinear region" in caption


@pytest.mark.parametrize("protocol", ["reduced", "thesis"])
def test_thesis_figures_only_under_the_thesis_protocol(tmp_path, protocol):
    cases = ["1_nonlinear_sparse", "2_nonlinear_dense"]
    specs = [_spec(c, f"k{1e-5 * (i + 1)}") for i, c in enumerate(cases)]
    results = _results(cases)
    figs = {"envelope": plot_envelope(specs, results, _predictions(specs), tmp_path,
                                      with_thesis=protocol == "thesis")}
    md = write_report(tmp_path, _cfg(protocol), results, figs, {"training": 1.0}, specs,
                      0).read_text()
    quoted = "3.2122e-06" in md                       # thesis CL feature-set-1 loss
    assert quoted == (protocol == "thesis")
    assert ("| thesis" in md) == (protocol == "thesis")
    assert ("squares: thesis" in md) == (protocol == "thesis")
    assert ("(!) The thesis prints CL feature-set-2 MAE 0.005994" in md) == \
        (protocol == "thesis")
    assert ("Protocol: reduced" in md) == (protocol == "reduced")


def test_figures_leave_the_callers_matplotlib_alone(tmp_path):
    """A notebook keeps its backend and has no figure left open after a report."""
    import matplotlib
    import matplotlib.pyplot as plt

    before = matplotlib.get_backend()
    n_open = len(plt.get_fignums())
    specs = [_spec("sp_train", "k1e-05")]
    plot_envelope(specs, _results(["sp_train"]), _predictions(specs), tmp_path)
    assert matplotlib.get_backend() == before
    assert len(plt.get_fignums()) == n_open


def _sim_entry(u_alpha, u_q, diverged=False):
    e = {"diverged": diverged, "diverged_at_s": 3.5 if diverged else None,
         "reason": "alpha exceeded 45 deg" if diverged else None,
         "goal_channels": ["alpha_rad", "q_rps"], "prescribed": [],
         "goal_met": (not diverged) and max(u_alpha, u_q) <= 0.1}
    e["alpha_rad"] = {"theil_u": None if diverged else u_alpha, "rmse": None}
    e["q_rps"] = {"theil_u": None if diverged else u_q, "rmse": None}
    return e


def test_diagnosis_names_the_coefficient_that_breaks_the_match():
    from sysid.compare.report import conclusion_simulation, diagnosis_lines

    diag = {"CD": {"a": _sim_entry(0.01, 0.02), "b": _sim_entry(0.01, 0.03)},
            "Cm": {"a": _sim_entry(0.3, 0.5), "b": _sim_entry(0.02, 0.04)},
            "CL": {"a": _sim_entry(0.02, 0.2), "b": _sim_entry(0, 0, diverged=True)}}
    a, b = diagnosis_lines(diag, 0.1)
    assert a.startswith("a: alone, Cm 0.5, CL 0.2") and "each breaks the match alone" in a
    assert "no order among them is called" in a and "largest share" not in a
    assert b.startswith("b: alone, CL diverges") and "it breaks the match alone" in b
    ok = diagnosis_lines({"CD": {"a": _sim_entry(0.01, 0.02)}}, 0.1)[0]
    assert "every network alone keeps Theil U <= 0.1" in ok
    met = diagnosis_lines(diag, 0.1, {"a": _sim_entry(0.05, 0.06), "b": _sim_entry(0.5, 0.5)})
    assert met[0].startswith("a: met by the six networks together (alone, the worst is Cm, 0.5)")
    assert met[1] == b
    line = conclusion_simulation({"network": {"a": _sim_entry(0.05, 0.2),
                                              "b": _sim_entry(0.01, 0.01)}}, 0.1)[0]
    assert line.startswith("network: 1 of 2 validation manoeuvres") and "a (q 0.2)" in line


def test_part60_cells_and_conclusion_come_from_the_checks():
    from sysid.compare.report import conclusion_part60, part60_cells
    from sysid.identification.qualification import short_period_check

    t = np.arange(0, 5, 0.02)
    logged = {"theta_rad": 0.01 * np.sin(t), "q_rps": 0.01 * np.cos(t),
              "nz_g": 1 + 0.1 * np.sin(t)}
    off = dict(logged, nz_g=logged["nz_g"] + 0.12)
    good, bad = (short_period_check(logged, f).to_dict() for f in (logged, off))
    a = dict(_sim_entry(0.05, 0.05), part60=[good], part60_met=True, proof_met=True)
    b = dict(_sim_entry(0.05, 0.2), part60=[bad], part60_met=False, proof_met=False)
    c = dict(_sim_entry(0.01, 0.01), part60=[{"test": "dutch_roll", "met": False,
                                               "error": "too short"}],
             part60_met=False, proof_met=False)
    assert part60_cells(a) == ("met", "pitch angle 0/1.5 deg or pitch rate 0/2 deg/s; "
                                      "normal acceleration 0/0.1 g")
    status, detail = part60_cells(b)
    assert status == "missed" and "normal acceleration 0.12/0.1 g (out)" in detail
    assert part60_cells(c) == ("missed", "dutch roll: too short")
    assert part60_cells(_sim_entry(0.1, 0.1)) == ("-", "no test for this manoeuvre type")
    (line,) = conclusion_part60({"network": {"a": a, "b": b, "c": c}}, 0.1)
    assert line == ("network: 1 of 3 validation manoeuvres within the Part 60 tolerances; "
                    "1 within them and Theil U <= 0.1 together (a).")
