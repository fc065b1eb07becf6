"""RunConfig and ModelSpec: the presets' models keep their cache keys (no numbers move).

A model's settings key (``ModelSpec.config_key``) hashes everything its training is told
(data definition, coefficient, target, features, training manoeuvres, training settings
with the seed), so equal keys mean the same models trained the same way; its cache key
adds the code fingerprint (tested in ``tests/sysid/test_provenance.py``). Two references:

* ``reports/thesis/summary.json``, the published thesis run (seeds 0-2): every one of
  its 90 settings keys (``model_config_keys``; ``model_keys`` in a summary written
  before the code fingerprint) is rebuilt from the thesis preset's :class:`RunConfig`, the
  run's selected feature sets and its chosen epochs;
* ``tests/data/compare_model_keys.json``: the keys the code before the typed-stages
  refactor (commit b34b466) gave the quick preset's models and the thesis preset's
  grouped-CV curves.
"""

import hashlib
import json
from pathlib import Path

import pytest

from sysid.compare import ModelSpec, RunConfig
from sysid.compare.epochs import cv_cache_key, cv_config_key, cv_jobs
from sysid.compare.specs import model_specs
from sysid.differentiate import DEFAULT_METHOD
from sysid.errors import CompareError
from sysid.flighttest.campaign import campaign_to_toml
from sysid.flighttest.campaign import preset as campaign_preset
from sysid.flighttest.sensors import sensor_settings
from sysid.identification.features import FeatureSet

ROOT = Path(__file__).resolve().parents[3]
GOLDEN = json.loads((ROOT / "tests" / "data" / "compare_model_keys.json").read_text())


def _data_key(campaign, cfg, seed):
    """The data key :func:`sysid.compare.stages.modelling_data` builds (no flying)."""
    return {"campaign": hashlib.sha256(campaign_to_toml(campaign).encode()).hexdigest(),
            "fidelity": cfg.fidelity, "sensors": cfg.sensors, "seed": seed,
            "sensor_model": sensor_settings(cfg.sensors), "differentiator": DEFAULT_METHOD}


def test_the_published_thesis_runs_model_keys_are_rebuilt():
    doc = json.loads((ROOT / "reports" / "thesis" / "summary.json").read_text())
    res, conf = doc["results"], doc["config"]
    cfg = RunConfig.from_preset("thesis", seeds=conf["seeds"])
    assert cfg.training == conf["training"]
    camp = campaign_preset(cfg.preset_settings["campaign"])
    chosen = {tuple(k.split(" ", 1)): v for k, v in conf["epochs_chosen"].items()}
    n = 0
    for i, sd in enumerate(cfg.seeds):
        selected = {c: FeatureSet.from_dict(v["per_seed"][str(sd)]["feature_set"])
                    for c, v in res["selection"].items()}
        specs = model_specs(camp, cfg.comparisons, _data_key(camp, cfg, sd),
                            dict(cfg.training, seed=sd), cfg.feature_sets, selected,
                            chosen, seed=sd)
        for s in specs:
            entry = (res["features"][s.coefficient][s.feature_set] if s.kind == "features"
                     else res["envelope"][s.case])
            # Summaries written before the code fingerprint keyed models by settings only.
            published = entry.get("model_config_keys", entry["model_keys"])
            assert s.config_key == published[i], s.label
            n += 1
    assert n == 90


@pytest.mark.parametrize("seed", [0, 1])
def test_the_quick_presets_model_keys_are_unchanged(seed):
    cfg = RunConfig.from_preset("quick", seed=seed, feature_sets=("fs1", "fs2", "phys"))
    camp = campaign_preset(cfg.preset_settings["campaign"])
    specs = model_specs(camp, cfg.comparisons, _data_key(camp, cfg, seed),
                        dict(cfg.training, seed=seed), cfg.feature_sets)
    got = {f"{s.kind} {s.coefficient} {s.name}": s.config_key for s in specs}
    assert got == GOLDEN["quick"][str(seed)]


@pytest.mark.parametrize("seed", [0, 1])
def test_the_thesis_presets_cv_keys_are_unchanged(seed):
    cfg = RunConfig.from_preset("thesis", seed=seed)
    camp = campaign_preset(cfg.preset_settings["campaign"])
    train = dict(cfg.training, seed=seed, epochs=cfg.preset_settings["cv"]["max_epochs"])
    got = {" ".join(label): cv_config_key(_data_key(camp, cfg, seed), coef, fs, points,
                                          train, cfg.preset_settings["cv"])
           for label, coef, fs, points in cv_jobs(camp, cfg.comparisons)}
    assert got == GOLDEN["thesis_cv"][str(seed)]


def test_a_spec_owns_its_key_and_a_seed_label_does_not_change_it():
    cfg = RunConfig.from_preset("quick")
    camp = campaign_preset("reduced")
    (s,) = [x for x in model_specs(camp, ("features",), {"d": 1}, dict(cfg.training, seed=0),
                                   ("fs1",)) if x.coefficient == "CD"]
    assert isinstance(s, ModelSpec) and len(s.key) == 16
    assert s.with_seed(3).key == s.key and s.with_seed(3).label == "features CD long_fs1 s3"
    other = model_specs(camp, ("features",), {"d": 2}, dict(cfg.training, seed=0), ("fs1",))
    assert s.key not in {x.key for x in other}


def test_run_config_validates_once_and_names_the_bad_setting(tmp_path):
    with pytest.raises(CompareError, match="unknown run settings \\['foo'\\]"):
        RunConfig.from_preset("quick", foo=1)
    with pytest.raises(CompareError, match="unknown preset 'huge'"):
        RunConfig.from_preset("huge")
    with pytest.raises(CompareError, match="fidelity must be one of hifi, lofi"):
        RunConfig.from_preset("quick", fidelity="medium")
    with pytest.raises(CompareError, match="epochs must be a positive integer"):
        RunConfig.from_preset("quick", epochs=0)
    with pytest.raises(CompareError, match="--address belongs to --engine ray"):
        RunConfig.from_preset("quick", address="10.0.0.1:6379")
    cfg = RunConfig.from_preset("quick", seeds=[2, 3], epochs=5)
    assert cfg.seeds == (2, 3) and cfg.training["epochs"] == 5 and cfg.sensors == "flight_test"
    assert cfg.replace(quiet=True).quiet and not cfg.quiet
    with pytest.raises(Exception):
        cfg.seeds = (1,)                      # frozen
    path = tmp_path / "run.toml"
    path.write_text('preset = "thesis"\nseeds = [0, 1]\nfeature_sets = ["fs2", "phys"]\n')
    got = RunConfig.from_toml(path, quiet=True)
    assert (got.preset, got.seeds, got.feature_sets, got.quiet, got.sensors) == (
        "thesis", (0, 1), ("fs2", "phys"), True, "ideal")
    path.write_text('preset = "thesis"\nsensor = "ideal"\n')
    with pytest.raises(CompareError, match="unknown run settings \\['sensor'\\]"):
        RunConfig.from_toml(path)


def test_the_command_line_and_the_api_build_the_same_config(tmp_path):
    from sysid.compare.cli import config_from_args, parser

    args = parser().parse_args(["features", "--preset", "thesis", "--seeds", "0", "1",
                                "--no-checks", "--epochs", "3", "--quiet"])
    assert config_from_args(args) == RunConfig.from_preset(
        "thesis", comparison="features", seeds=(0, 1), checks=False, epochs=3, quiet=True)
    path = tmp_path / "run.toml"
    path.write_text('preset = "thesis"\nseeds = [4]\nepochs = 2\n')
    args = parser().parse_args(["--config", str(path), "--epochs", "7"])
    cfg = config_from_args(args)
    assert (cfg.preset, cfg.seeds, cfg.epochs) == ("thesis", (4,), 7)


def test_the_structured_choice_trains_structured_networks_with_their_own_epochs():
    cfg = RunConfig.from_preset("thesis", feature_sets=("phys", "struct"),
                                checks=False)
    camp = campaign_preset(cfg.preset_settings["campaign"])
    train = dict(cfg.training, seed=0)
    chosen = {("features", "Cm"): 30, ("structured", "Cm"): 55, ("features", "Cl"): 20}
    specs = {(s.coefficient, s.feature_set): s for s in
             model_specs(camp, ("features",), {"d": 1}, train, cfg.feature_sets,
                         epochs_of=chosen, coefficients=("Cm", "Cl"))}
    sm, sl, pm = specs["Cm", "long_struct"], specs["Cl", "lat_struct"], specs["Cm", "long_phys"]
    assert sm.family == sl.family == "structured" and pm.family == "network"
    assert "family" not in pm.train                     # plain settings stay what they were
    assert sm.train["schedule"] == ["alpha", "beta"]
    assert (sm.train["hidden_layers"], sm.train["units"], sm.train["activation"]) == (
        3, 64, "tanh")
    # Its own CV count, else the coefficient's.
    assert (sm.train["epochs"], sl.train["epochs"], pm.train["epochs"]) == (55, 20, 30)
    assert sm.key != pm.key
    labels = [label for label, *_ in cv_jobs(camp, ("features",), ("Cm",), cfg.feature_sets)]
    assert labels == [("features", "Cm"), ("structured", "Cm")]
    assert [label for label, *_ in cv_jobs(camp, ("features",), ("Cm",))] == [
        ("features", "Cm")]


def test_the_structured_variants_train_the_same_terms_with_their_own_settings(tmp_path):
    from sysid.compare.epochs import epochs_from
    from sysid.compare.specs import STRUCTURED_VARIANTS, training_of
    from sysid.identification.families import make

    cfg = RunConfig.from_preset("thesis", feature_sets=("phys", "struct", "struct_decay",
                                                        "struct_relu"), checks=False)
    camp = campaign_preset(cfg.preset_settings["campaign"])
    train = dict(cfg.training, seed=0)
    chosen = {("features", "Cn"): 20, ("structured", "Cn"): 30, ("struct_relu", "Cn"): 40}
    specs = {s.choice: s for s in model_specs(camp, ("features",), {"d": 1}, train,
                                              cfg.feature_sets, epochs_of=chosen,
                                              coefficients=("Cn",))}
    base, decay, relu = specs["struct"], specs["struct_decay"], specs["struct_relu"]
    assert (base.feature_set, decay.feature_set, relu.feature_set) == (
        "lat_struct", "lat_struct_decay", "lat_struct_relu")
    # The same terms; its results have their own name and its model its own key.
    assert base.features["expressions"] == relu.features["expressions"]
    assert len({base.key, decay.key, relu.key}) == 3
    for s, (act, batch, decay_rate) in ((base, ("tanh", 1024, 1.0)),
                                        (decay, ("tanh", 256, 0.95)),
                                        (relu, ("relu", 256, 0.95))):
        assert s.family == "structured"
        est = make(s.feature_set_obj(), s.target, s.train)
        assert (est.activation, est.batch_size, est.lr_decay) == (act, batch, decay_rate)
    # Each structured choice draws its own epoch curve (struct: the label of earlier runs).
    assert (base.train["epochs"], decay.train["epochs"], relu.train["epochs"]) == (30, 20, 40)
    labels = [label for label, *_ in cv_jobs(camp, ("features",), ("Cn",), cfg.feature_sets)]
    assert labels == [("features", "Cn"), ("structured", "Cn"), ("struct_decay", "Cn"),
                      ("struct_relu", "Cn")]
    assert training_of("phys", train) == train
    assert set(STRUCTURED_VARIANTS) == {"struct", "struct_decay", "struct_relu"}
    # Another run's counts name the variants' curves by the same labels.
    summary = {"config": {"epochs_chosen": {"features Cn": 20, "structured Cn": 30,
                                            "struct_relu Cn": 40}}}
    path = tmp_path / "summary.json"
    path.write_text(json.dumps(summary))
    assert epochs_from(path) == chosen
    summary["config"]["epochs_chosen"]["struct_bogus Cn"] = 5
    path.write_text(json.dumps(summary))
    with pytest.raises(CompareError, match="no epoch counts to use"):
        epochs_from(path)


def test_an_aircraft_without_a_flap_trains_every_set_without_it():
    from sysid.compare.headline import candidate_jobs, headline_specs
    from sysid.compare.specs import absent_of

    cfg = RunConfig.from_preset("thesis", feature_sets=("fs2", "phys", "struct"))
    camp = campaign_preset("reduced")
    train = dict(cfg.training, seed=0)
    flapless = {"d": 1, "absent": ["lef"]}
    assert absent_of(flapless) == ("lef",) and absent_of({"d": 1}) == ()
    specs = model_specs(camp, ("features",), flapless, train, cfg.feature_sets)
    f16 = model_specs(camp, ("features",), {"d": 1}, train, cfg.feature_sets)
    assert len(specs) == len(f16) == 18
    for s in specs:
        assert not any("lef" in e for e in s.features["expressions"]), s.label
    names = {s.feature_set for s in specs}
    assert {"long_fs2_no_lef", "long_phys_no_lef", "long_struct_no_lef",
            "lat_phys_no_lef", "lat_struct_no_lef", "lat_fs2"} == names
    jobs = cv_jobs(camp, ("features",), None, cfg.feature_sets, absent_of(flapless))
    assert {fs.name for *_, fs, _ in jobs} == {"long_phys_no_lef", "lat_phys_no_lef",
                                              "long_struct_no_lef", "lat_struct_no_lef"}
    cands = candidate_jobs(("Cm",), ("phys:per_type", "struct"), {}, absent=("lef",))
    assert [(j[2].name, j[4]) for j in cands] == [
        ("long_phys_no_lef", "per_type"), ("long_struct_no_lef", "per_type"),
        ("long_struct_no_lef", "global")]
    chosen = {"Cm": {"choice": "struct", "training_data": "global", "epochs": 7}}
    (h,) = headline_specs(chosen, flapless, train, {}, seed=0)
    assert h.feature_set == "long_struct_no_lef" and h.train["epochs"] == 7


def test_an_aircraft_with_a_declared_effect_trains_every_set_with_its_terms():
    from types import SimpleNamespace

    import pandas as pd

    from sysid.compare.checks import baseline_models
    from sysid.compare.headline import candidate_jobs, headline_specs
    from sysid.compare.stages import declared_effects
    from sysid.compare.specs import effects_of

    cfg = RunConfig.from_preset("thesis", feature_sets=("fs2", "phys", "struct"))
    camp = campaign_preset("reduced")
    train = dict(cfg.training, seed=0)
    cessna = {"d": 1, "absent": ["lef"], "effects": ["propwash"]}
    assert effects_of(cessna) == ("propwash",) and effects_of({"d": 1}) == ()
    specs = model_specs(camp, ("features",), cessna, train, cfg.feature_sets)
    assert {s.feature_set for s in specs} == {
        "long_fs2_no_lef_propwash", "long_phys_no_lef_propwash", "long_struct_no_lef_propwash",
        "lat_phys_no_lef_propwash", "lat_struct_no_lef_propwash", "lat_fs2_propwash"}
    for s in specs:
        assert any("thrust/qbar" in e for e in s.features["expressions"]), s.label
    jobs = cv_jobs(camp, ("features",), None, cfg.feature_sets, ("lef",), ("propwash",))
    assert all(fs.name.endswith("_propwash") for *_, fs, _ in jobs)
    cands = candidate_jobs(("Cn",), ("struct",), {}, absent=("lef",), effects=("propwash",))
    assert {j[2].name for j in cands} == {"lat_struct_no_lef_propwash"}
    chosen = {"Cm": {"choice": "phys", "training_data": "global", "epochs": 7}}
    (h,) = headline_specs(chosen, cessna, train, {}, seed=0)
    assert h.feature_set == "long_phys_no_lef_propwash"
    models = baseline_models("Cm", pd.DataFrame({"alpha_rad": [0.0, 0.1]}), ("lef",),
                             ("propwash",))
    assert "elevator*thrust/qbar" in models["ols"].features.expressions
    assert "elevator*thrust/qbar" in models["mof"].features.expressions
    # the F-16's logs declare none; one run identifies one aircraft
    log = lambda meta: SimpleNamespace(meta=meta)  # noqa: E731
    assert declared_effects([log({}), log({"aero_effects": None})]) == ()
    assert declared_effects([log({"aero_effects": ["propwash"]})] * 2) == ("propwash",)
    with pytest.raises(CompareError, match="different aerodynamic effects"):
        declared_effects([log({}), log({"aero_effects": ["propwash"]})])
