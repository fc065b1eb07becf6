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


class _Truth:
    """A stand-in network: the true coefficient."""

    n_params_, fit_time_s_, features = 1, None, "truth"

    def __init__(self, target):
        self.target = target

    def predict(self, data):
        return data["true_" + self.target].to_numpy(float)


def test_each_baseline_trains_on_its_network_s_training_data(ideal_logs):
    # A headline model chosen on every training manoeuvre is compared with classical
    # models fitted to the same rows, not to its coefficient's own types (issue 22).
    from sysid.coefficients.preprocess import preprocess_logs
    from sysid.compare.checks import _fit_baselines, baseline_models
    from sysid.identification.datasets import COEFFICIENTS, coefficient_data
    from sysid.identification.metrics import score

    data = preprocess_logs(ideal_logs)
    nets = {c: _Truth(t) for c, (t, _, _) in COEFFICIENTS.items()}
    # The quick campaign has one manoeuvre per type: OLS on a coefficient's own type is
    # rank-deficient but for CY (two types).
    mixed = {c: "per_type" if c == "CY" else "global" for c in COEFFICIENTS}
    got, _ = _fit_baselines(data, nets, False, mixed)
    every, _ = _fit_baselines(data, nets, False, "global")
    for coef, td in mixed.items():
        for m in FAMILIES:
            assert got[coef][m]["training_data"] == td
    for coef in set(COEFFICIENTS) - {"CY"}:
        for m in FAMILIES:
            assert got[coef][m]["overall"] == every[coef][m]["overall"], (coef, m)
    cd = coefficient_data(data, "CY", training_data="per_type")
    own = baseline_models("CY", cd.train, ())["mof"].fit(cd.train)
    want = score(cd.validation[cd.target].to_numpy(), own.predict(cd.validation))
    assert got["CY"]["mof"]["overall"] == want
    # The two data give other fits: the test can tell which one was used.
    assert want["mse"] != every["CY"]["mof"]["overall"]["mse"]


def test_the_checks_of_a_headline_run_name_each_headline_s_training_data(monkeypatch):
    from types import SimpleNamespace

    import sysid.compare.checks as checks
    from sysid.compare.stages import check_models

    seen = {}

    def fake_run_checks(data, logs, networks, cache_dir, key_doc, show, diagnose, decoupled,
                        training_data, effects):
        assert effects == ()                    # the F-16's data declare none
        seen[key_doc["data"]["seed"]] = (key_doc.get("training_data"), training_data)
        return {"baselines": {}, "simulation": {}}, pd.DataFrame()

    monkeypatch.setattr(checks, "run_checks", fake_run_checks)
    monkeypatch.setattr(checks, "over_seeds", lambda found: {})
    monkeypatch.setattr(checks, "proof_of_match", lambda found: {})
    spec = lambda coef, kind, td: SimpleNamespace(coefficient=coef, kind=kind, key=coef + kind,
                                                  training_data=td, feature_set="x")
    specs = [spec("Cm", "headline", "global"), spec("CD", "headline", "per_type"),
             spec("Cm", "features", "per_type")]
    mds = {sd: SimpleNamespace(data_key={"seed": sd}, data=None, logs=[]) for sd in (0, 1)}
    models = {s.key: None for s in specs}
    cfg = SimpleNamespace(headline=True, seeds=(0, 1), preset_settings={}, show=False,
                          training_data="per_type", ensemble=0)
    check_models(cfg, mds, {0: specs, 1: specs}, models, "unused")
    want = {"Cm": "global", "CD": "per_type"}
    assert seen == {0: (want, want), 1: (want, want)}
    # Without headline models the run's one setting holds, and a per-type key is unchanged.
    seen.clear()
    check_models(SimpleNamespace(**(vars(cfg) | {"headline": False, "seeds": (0,)})), mds,
                 {0: [spec("Cm", "features", "per_type")]}, models, "unused")
    assert seen == {0: (None, "per_type")}
