"""The checks over seeds: baselines with their spread, verdicts called only beyond it,
and the proof of match counted on every seed."""

import pandas as pd
import pytest

from sysid.compare.checks import FAMILIES, over_seeds, proof_of_match


def _seed(losses, flights):
    base = {"Cm": {m: {"overall": {"mse": losses[m]}} for m in FAMILIES}}
    sim = {"network": {tp: {"manoeuvre_type": "short_period", "goal_met": g,
                            "part60_met": p, "proof_met": g and p, "diverged": False}
                       for tp, (g, p) in flights.items()}}
    return {"baselines": base, "simulation": sim}


def test_a_verdict_is_called_only_beyond_the_spread():
    tight = {0: _seed({"network": 1.0, "ols": 3.0, "stepwise": 2.0, "mof": 2.5}, {}),
             1: _seed({"network": 1.2, "ols": 3.1, "stepwise": 2.2, "mof": 2.6}, {})}
    v = over_seeds(tight)["verdicts"]["Cm"]
    assert v["best_classical"] == "stepwise" and v["call"] == "network"
    assert v["network_loss"] == pytest.approx(1.1)
    assert v["network_loss_sd"] == pytest.approx(0.1414213562373095)
    assert v["loss_ratio"] == pytest.approx(1.1 / 2.1)
    loose = {0: _seed({"network": 1.0, "ols": 3.0, "stepwise": 2.0, "mof": 2.5}, {}),
             1: _seed({"network": 3.0, "ols": 3.1, "stepwise": 2.2, "mof": 2.6}, {})}
    assert over_seeds(loose)["verdicts"]["Cm"]["call"] == "within the spread"
    worse = {0: _seed({"network": 5.0, "ols": 3.0, "stepwise": 2.0, "mof": 2.5}, {}),
             1: _seed({"network": 5.2, "ols": 3.1, "stepwise": 2.2, "mof": 2.6}, {})}
    assert over_seeds(worse)["verdicts"]["Cm"]["call"] == "classical"
    # Classical fits of noise-free data do not move with the seed: their s.d. 0 is known.
    fixed = {0: _seed({"network": 1.0, "ols": 3.0, "stepwise": 2.0, "mof": 2.5}, {}),
             1: _seed({"network": 1.4, "ols": 3.0, "stepwise": 2.0, "mof": 2.5}, {})}
    assert over_seeds(fixed)["verdicts"]["Cm"]["call"] == "network"
    one = over_seeds({0: tight[0]})
    assert one["verdicts"]["Cm"]["call"] == "within the spread"     # one seed calls none
    assert one["baselines"]["Cm"]["mof"] == {"mse": 2.5, "mse_sd": 0.0, "per_seed": [2.5]}


def test_the_proof_of_match_counts_manoeuvres_met_on_every_seed():
    per = {0: _seed({m: 1.0 for m in FAMILIES}, {"a": (True, True), "b": (True, False),
                                                 "c": (True, True)}),
           1: _seed({m: 1.0 for m in FAMILIES}, {"a": (True, True), "b": (True, True),
                                                 "c": (False, True)})}
    pom = proof_of_match(per)
    assert (pom["met"], pom["total"]) == (1, 3)
    assert pom["met_per_seed"] == [2, 2]
    assert pom["goal_met_per_seed"] == [3, 2] and pom["part60_met_per_seed"] == [2, 3]
    assert pom["per_manoeuvre"]["a"]["met"] and pom["per_manoeuvre"]["b"]["met_in_seeds"] == 1
    assert pom["seeds"] == [0, 1]


def test_the_diagnosis_flies_the_f16_tables_only_beside_f16_logs():
    # Each network flown with the simulator's tables for the others: meaningless for
    # another aircraft, whose run therefore has no diagnosis (issue 23).
    from sysid.compare.stages import flown_by_the_f16
    from sysid.flighttest.flightlog import FlightLog

    def log(meta):
        return FlightLog(pd.DataFrame({"t_s": [0.0, 0.01]}), meta)

    assert flown_by_the_f16([log({}), log({"plant": "f16"})])
    assert not flown_by_the_f16([log({}), log({"plant": "jsbsim:c172p"})])
