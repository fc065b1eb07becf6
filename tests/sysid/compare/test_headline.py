"""The headline choice: candidates on both training data, the lowest CV loss wins, the
validation manoeuvres are never read, headline specs share keys with equal models."""

import numpy as np
import pytest

from sysid.coefficients.preprocess import preprocess_logs
from sysid.compare import CompareError, RunConfig
from sysid.compare.epochs import cv_epochs
from sysid.compare.headline import candidate_jobs, choose, headline_specs
from sysid.compare.specs import model_specs
from sysid.flighttest.campaign import preset as campaign_preset


def _rec(cv_mse, epochs, fs):
    return {"cv_mse": cv_mse, "epochs": epochs, "feature_set": fs}


def test_the_lowest_cv_loss_is_the_headline():
    records = {"candidate Cm phys per_type": _rec(3e-6, 40, "long_phys"),
               "candidate Cm phys global": _rec(2e-6, 35, "long_phys"),
               "candidate Cm struct per_type": _rec(1e-6, 80, "long_struct"),
               "candidate Cm struct global": _rec(1.5e-6, 70, "long_struct"),
               "candidate Cn fs1 per_type": _rec(5e-7, 12, "lat_fs1")}
    got = choose(records, ("Cm", "Cn"))
    assert {k: got["Cm"][k] for k in ("choice", "feature_set", "training_data", "epochs",
                                      "cv_mse")} == {
        "choice": "struct", "feature_set": "long_struct", "training_data": "per_type",
        "epochs": 80, "cv_mse": 1e-6}
    assert set(got["Cm"]["candidates"]) == {"phys per_type", "phys global",
                                            "struct per_type", "struct global"}
    assert got["Cn"]["choice"] == "fs1"
    with pytest.raises(CompareError, match="no headline candidate was cross-validated for CL"):
        choose(records, ("CL",))


def test_candidates_cover_every_choice_on_both_training_data():
    jobs = candidate_jobs(("CD", "Cl"), ("fs2", "struct"), {})
    labels = [j[0][1] for j in jobs]
    assert labels == ["CD fs2 per_type", "CD fs2 global", "CD struct per_type",
                      "CD struct global", "Cl fs2 per_type", "Cl fs2 global",
                      "Cl struct per_type", "Cl struct global"]
    assert [j[2].name for j in jobs[:4]] == ["long_fs2", "long_fs2", "long_struct",
                                             "long_struct"]


def test_a_headline_equal_to_a_feature_set_model_shares_its_key():
    cfg = RunConfig.from_preset("thesis", feature_sets=("phys", "struct"),
                                checks=False)
    camp = campaign_preset("thesis")
    train = dict(cfg.training, seed=1)
    chosen = {("features", "Cm"): 30}
    plain = {s.feature_set: s for s in model_specs(camp, ("features",), {"d": 1}, train,
                                                   cfg.feature_sets, epochs_of=chosen,
                                                   coefficients=("Cm",), seed=1)}
    same = {"Cm": {"choice": "phys", "training_data": "per_type", "epochs": 30}}
    (h,) = headline_specs(same, {"d": 1}, train, {}, seed=1)
    assert h.kind == "headline" and h.key == plain["long_phys"].key
    other = {"Cm": {"choice": "struct", "training_data": "global", "epochs": 30}}
    (g,) = headline_specs(other, {"d": 1}, train, {}, seed=1)
    assert g.family == "structured" and g.training_data == "global"
    assert g.key != plain["long_struct"].key
    with pytest.raises(CompareError, match="seed 1 selected none"):
        headline_specs({"Cm": {"choice": "sel", "training_data": "per_type", "epochs": 3}},
                       {"d": 1}, train, {}, seed=1)


def test_headline_needs_the_grouped_cv():
    with pytest.raises(CompareError, match="--headline chooses among the candidates"):
        RunConfig.from_preset("quick", headline=True)
    with pytest.raises(CompareError, match="--headline chooses among the candidates"):
        RunConfig.from_preset("thesis", headline=True, epochs=3)
    cfg = RunConfig.from_preset("thesis", headline=True)
    assert cfg.headline_choices == ("phys:per_type", "struct", "struct_decay:global",
                                    "struct_relu:global")
    assert cfg.default_command().endswith("--headline")
    other = RunConfig.from_preset("thesis", headline=True, headline_choices=["phys", "fs1"])
    assert other.default_command().endswith("--headline --headline-choices phys fs1")
    assert RunConfig.from_preset("thesis", headline=True, ensemble=5).default_command(
    ).endswith("--headline --ensemble 5")
    with pytest.raises(CompareError, match="give --headline too"):
        RunConfig.from_preset("thesis", ensemble=5)
    with pytest.raises(CompareError, match="ensemble must be 0 \\(none\\) or a number of "
                                           "members >= 2, got 1"):
        RunConfig.from_preset("thesis", headline=True, ensemble=1)
    with pytest.raises(CompareError, match="headline choices must be distinct names"):
        RunConfig.from_preset("thesis", headline=True, feature_sets=("fs1",),
                              headline_choices=("sel",))
    for bad in (("phys:both",), ("phys", "phys:global"), ("phys:per_type:global",)):
        with pytest.raises(CompareError, match="headline choices must be distinct names"):
            RunConfig.from_preset("thesis", headline=True, headline_choices=bad)


def test_a_candidate_may_name_its_training_data():
    from sysid.compare.headline import candidate_jobs

    jobs = candidate_jobs(["Cm", "Cn"], ("phys:per_type", "struct"), {})
    assert [j[0][1] for j in jobs] == ["Cm phys per_type", "Cm struct per_type",
                                       "Cm struct global", "Cn phys per_type",
                                       "Cn struct per_type", "Cn struct global"]
    assert {j[3] for j in jobs} == {"phys", "struct"}
    assert [j[4] for j in jobs[:3]] == ["per_type", "per_type", "global"]


def test_the_default_candidates_include_the_structured_training_settings():
    from sysid.compare.config import HEADLINE_CHOICES

    jobs = candidate_jobs(["Cm"], HEADLINE_CHOICES, {})
    assert [j[0][1] for j in jobs] == ["Cm phys per_type", "Cm struct per_type",
                                       "Cm struct global", "Cm struct_decay global",
                                       "Cm struct_relu global"]
    assert [j[2].name for j in jobs] == ["long_phys", "long_struct", "long_struct",
                                         "long_struct_decay", "long_struct_relu"]
    # A variant wins as any candidate does, and its headline trains with its settings.
    records = {"candidate Cm struct global": _rec(2e-7, 40, "long_struct"),
               "candidate Cm struct_relu global": _rec(1e-7, 60, "long_struct_relu")}
    got = choose(records, ("Cm",))
    assert (got["Cm"]["choice"], got["Cm"]["feature_set"]) == ("struct_relu",
                                                               "long_struct_relu")
    train = dict(RunConfig.from_preset("thesis").training, seed=0)
    (h,) = headline_specs(got, {"d": 1}, train, {}, seed=0)
    assert h.family == "structured" and h.feature_set == "long_struct_relu"
    assert {k: h.train[k] for k in ("activation", "batch_size", "lr_decay", "epochs")} == {
        "activation": "relu", "batch_size": 256, "lr_decay": 0.95, "epochs": 60}


def test_the_choice_never_reads_a_validation_manoeuvre(ideal_logs, tmp_path):
    pytest.importorskip("keras")
    data = preprocess_logs(ideal_logs)
    # The quick campaign has one training manoeuvre per type: split each in two halves,
    # so that a 2-fold grouped CV has two groups on the per-type data.
    half = np.where(data["t_s"] < 12.0, "_a", "_b")
    train_rows = (data["role"] == "train").to_numpy()
    points = data["test_point"].astype(str).to_numpy().copy()
    points[train_rows] = np.char.add(points[train_rows].astype(str), half[train_rows])
    data["test_point"] = points
    poisoned = data.copy()
    val = poisoned["role"] == "validation"
    for col in ("cd", "clift", "cm_ref", "alpha_rad", "elevator_deg", "qhat"):
        poisoned.loc[val, col] = np.random.default_rng(0).normal(size=int(val.sum())) * 1e3
    train = {"epochs": 2, "patience": 1, "batch_size": 256, "validation_fraction": 0.0,
             "hidden_layers": 1, "units": 8, "seed": 0}
    cv = {"folds": 2, "max_epochs": 2, "patience": 1}
    cands = candidate_jobs(("Cm",), ("phys", "struct", "struct_relu:global"), {})
    camp = campaign_preset("quick")
    got = [cv_epochs(camp, (), d, {"d": 1}, train, cv, tmp_path / name, False,
                     ("Cm",), candidates=cands)
           for d, name in ((data, "clean"), (poisoned, "poisoned"))]
    assert len(got[0].candidates) == 5 and not got[0].records
    for label, rec in got[0].candidates.items():
        assert rec["curve"] == got[1].candidates[label]["curve"], label
    # Every candidate is scored on the same held-out manoeuvres, of every type.
    folds = {str(rec["folds"]) for rec in got[0].candidates.values()}
    assert len(folds) == 1 and {r["scored_on"] for r in got[0].candidates.values()} == {
        "global"}
    assert {p for f in got[0].candidates["candidate Cm phys per_type"]["folds"]
            for p in f} == set(data.loc[train_rows, "test_point"])
    assert choose(got[0].candidates, ("Cm",)) == choose(got[1].candidates, ("Cm",))


@pytest.mark.slow          # 150 s on a 2-core machine
def test_a_headline_run_end_to_end(tmp_path):
    """The thesis preset on the reduced campaign, Cn only: the candidates' CV, the
    headline trained and scored, its section in the report."""
    pytest.importorskip("keras")
    from sysid.compare import run

    cfg = RunConfig.from_preset("thesis", comparison="features", out=tmp_path / "h",
                                campaign=campaign_preset("reduced"), checks=False,
                                coefficients=("Cn",), feature_sets=("phys", "struct"),
                                headline=True, headline_choices=("phys", "struct"),
                                quiet=True)
    s = run(cfg)
    c = s["results"]["headline_choice"]["Cn"]
    assert set(c["candidates"]) == {"phys per_type", "phys global", "struct per_type",
                                    "struct global"}
    assert c["cv_mse"] == min(r["cv_mse"] for r in c["candidates"].values())
    h = s["results"]["headline"]["Cn"]
    assert (h["feature_set"], h["training_data"]) == (c["feature_set"], c["training_data"])
    assert h["epochs_run"] == c["epochs"] and np.isfinite(h["overall"]["mse"])
    assert s["config"]["headline"] is True
    assert "Headline models" in (tmp_path / "h" / "report.md").read_text()


class _Offset:
    """A stand-in member: the true coefficient plus a constant."""

    def __init__(self, target, offset):
        self.target, self.offset, self.epochs_run_ = target, offset, 3

    def predict(self, data):
        return data["true_" + self.target].to_numpy(float) + self.offset


def test_an_ensemble_is_scored_by_its_mean_with_its_spread(ideal_logs):
    from sysid.compare.headline import member_specs
    from sysid.compare.scores import aggregate_seeds, evaluate
    from sysid.identification.ensemble import member_seeds

    data = preprocess_logs(ideal_logs)
    cfg = RunConfig.from_preset("thesis")
    (h,) = headline_specs({"Cm": {"choice": "phys", "training_data": "per_type",
                                  "epochs": 3}}, {"d": 1}, dict(cfg.training, seed=2), {},
                          seed=2)
    members = member_specs([h], 3)
    assert [m.case for m in members] == ["m0", "m1", "m2"] and {m.kind for m in members} == {
        "member"}
    assert [m.train["seed"] for m in members] == member_seeds(2, 3)
    assert len({m.key for m in members}) == 3 and h.key not in {m.key for m in members}
    models = {m.key: _Offset("cm_ref", off) for m, off in zip(members, (-1e-3, 0.0, 2e-3))}
    scores, _ = evaluate(members, models, data)
    e = scores.ensemble["Cm"].to_dict()
    # The mean is the truth + 1/3e-3; sigma is the s.d. of the offsets, everywhere.
    assert e["vs_truth"]["mse"] == pytest.approx((1e-3 / 3) ** 2, rel=1e-9)
    u = e["uncertainty"]
    assert u["against"] == "true_cm_ref" and u["n_members"] == 3
    assert u["overall"]["mean_std"] == pytest.approx(np.std([-1e-3, 0, 2e-3], ddof=1))
    assert u["overall"]["coverage"] == 1.0
    agg = aggregate_seeds([scores], [2])
    assert agg["ensemble"]["Cm"]["uncertainty_per_seed"][0] == u
