"""The weight-and-balance report: the goal judged on the worst run seed, the labels of the
paper's protocol and of the project's extension, and the provenance of summary.json.

The rule and the labels are checked on synthetic numbers; one tiny end-to-end run (coarse
grids, 3 LM iterations, the in-flight stage replaced by a stand-in: it only flies and
estimates) checks what the report and the summary hold (about 25 s on the idle 2-core
machine, most of it building and tracing the 13 networks).
"""

import json

import numpy as np
import pytest

from sysid.errors import CompareError
from sysid.weight_balance import report as R
from sysid.weight_balance.report import (
    EXTENSION,
    GOAL,
    LABELS,
    PAPER_PROTOCOL,
    goal_sentence,
    judge_goal,
    seed_rows,
)


def _per_seed(weight_max_lbf, xcg_max):
    """Per-seed evaluation statistics (seeds 0, 1, ...) with the given maxima."""
    return [{"seed": s, "evaluation": {"weight_p99_lbf": w / 2, "weight_max_lbf": w,
                                       "xcg_p99": x / 2, "xcg_max": x}}
            for s, (w, x) in enumerate(zip(weight_max_lbf, xcg_max))]


def test_the_mean_passes_but_the_worst_seed_fails_so_the_goal_is_missed():
    # the ensemble's run seeds 0-2 of docs/weight-balance.md: mean 284 lbf, worst 316 lbf
    per = _per_seed((297.0, 239.0, 316.0), (0.0116, 0.0125, 0.0110))
    v = judge_goal(per)
    w = v["checks"]["weight_max_lbf"]
    assert w["mean"] <= GOAL["weight_max_lbf"] < w["worst"]
    assert (w["worst"], w["worst_seed"], w["met"]) == (316.0, 2, False)
    assert v["checks"]["xcg_max"]["met"] and v["met"] is False
    text = goal_sentence(LABELS[EXTENSION], v)
    assert "goal missed" in text and "goal met" not in text
    assert "316.0 lbf at seed 2 > 310.0 lbf" in text and "run seeds 0, 1, 2" in text
    # a c.g. maximum over the limit at one seed misses it too
    v = judge_goal(_per_seed((250.0, 260.0), (0.012, 0.0183)))
    assert not v["met"] and v["checks"]["xcg_max"]["worst_seed"] == 1
    assert "1.830 % cbar at seed 1 > 1.600 % cbar" in goal_sentence("x", v)


def test_every_seed_within_the_limits_meets_the_goal():
    v = judge_goal(_per_seed((297.0, 239.0, 310.0), (0.0116, 0.016, 0.0110)))
    assert v["met"] is True and all(c["met"] for c in v["checks"].values())
    assert v["checks"]["weight_max_lbf"]["worst_seed"] == 2      # the limit itself passes
    assert goal_sentence("x", v).startswith("x: goal met on the worst of run seeds 0, 1, 2")
    assert v["rule"] == R.GOAL_RULE and "worst run seed" in R.GOAL_RULE
    with pytest.raises(CompareError, match="at least one run seed"):
        judge_goal([])


def test_seed_rows_give_the_mean_and_the_worst_per_column():
    per = _per_seed((297.0, 239.0, 316.0), (0.0116, 0.0183, 0.0110))
    rows = seed_rows(per)
    assert rows["seeds"] == [0, 1, 2] and rows["per_seed"] == per
    np.testing.assert_allclose(rows["mean"]["weight_max_lbf"], 284.0)
    assert rows["worst"]["weight_max_lbf"] == 316.0 and rows["worst_seed"]["weight_max_lbf"] == 2
    assert rows["worst"]["xcg_max"] == 0.0183 and rows["worst_seed"]["xcg_max"] == 1
    assert rows["goal"]["met"] is False


def test_labels_say_whose_protocol_each_row_is():
    assert "paper's protocol" in LABELS[PAPER_PROTOCOL]
    assert "project extension" in LABELS[EXTENSION] and "not the paper's" in LABELS[EXTENSION]
    assert "paper's protocol" not in LABELS[EXTENSION]
    assert R.SEED_VARIANTS == (PAPER_PROTOCOL, EXTENSION) and R.ORDER[0] == PAPER_PROTOCOL
    assert R.WB_PRESETS["paper"]["seeds"] == (0, 1, 2)
    assert 1 <= len(R.WB_PRESETS["quick"]["seeds"]) <= 2


def test_the_command_line_passes_its_command(monkeypatch):
    from sysid.compare import main

    seen = {}
    monkeypatch.setattr(R, "run_wb", lambda *a, **kw: seen.update(args=a, **kw))
    assert main(["weight-balance", "--preset", "paper", "--out", "out/wb", "--quiet"]) == 0
    assert seen["command"] == ("python -m sysid.compare weight-balance --preset paper "
                               "--out out/wb --quiet")


def _tiny_specs():
    from sysid.weight_balance.data import WBSpec

    train = WBSpec(altitudes_ft=(0.0, 20000.0, 40000.0), mach_step=0.0, n_mach=3,
                   weights_lbf=(20000.0, 28000.0), xcgs=(0.25, 0.35), noise_weight_lbf=200.0,
                   noise_xcg=0.015)
    ev = WBSpec(altitudes_ft=(0.0, 20000.0, 40000.0), mach_step=0.1,
                weights_lbf=(18000.0, 30000.0), xcgs=(0.2, 0.4))
    return train, ev


def _no_flight(run):
    """The in-flight stage's output without flying: one segment per variant."""
    row = {"phase": "cruise", "t_start_s": 2.0, "t_end_s": 23.0, "weight_lbf": 25300.0,
           "weight_error_lbf": 0.0, "xcg": 0.31, "xcg_error": 0.0}
    run.inflight = {f"flight_test_noise/{v}/{lf}": [row] for v in (PAPER_PROTOCOL, EXTENSION,
                                                                   "lm_climb")
                    for lf in ("measured", "steady")}
    run.inflight_compat = {}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    pytest.importorskip("keras")
    mp = pytest.MonkeyPatch()
    mp.setitem(R.WB_PRESETS, "tiny", {"specs": _tiny_specs, "adam_epochs": 2, "lm_iter": 3,
                                      "climb_n": 2, "ensemble": 2, "seeds": (0, 1),
                                      "in_flight_sensors": ("flight_test_noise",)})
    mp.setattr(R, "_in_flight_stage", _no_flight)
    out = tmp_path_factory.mktemp("wb")
    try:
        summary = R.run_wb("tiny", out=out)
    finally:
        mp.undo()
    return out, summary


def test_summary_has_provenance_and_the_command(tiny):
    from sysid.provenance import command_line

    out, summary = tiny
    on_disk = json.loads((out / "summary.json").read_text())
    prov = on_disk["provenance"]
    for key in ("commit", "dirty", "versions", "command", "cpu_count", "started", "ended",
                "wall_s"):
        assert key in prov, key
    assert prov["versions"]["python"] and "numpy" in prov["versions"]
    assert prov["cpu_count"] >= 1 and prov["started"] <= prov["ended"]
    # run from Python without a command: this process' command line
    assert on_disk["config"]["command"] == prov["command"] == command_line()
    assert on_disk["config"]["seeds"] == [0, 1]
    md = (out / "report.md").read_text()
    assert "Provenance: " in md and f"command `{prov['command']}`" in md


def test_both_rows_run_at_every_seed_and_are_judged_on_the_worst(tiny):
    out, summary = tiny
    over = summary["results"]["over_seeds"]
    assert over["seeds"] == [0, 1] and over["goal"] == GOAL
    for m in (PAPER_PROTOCOL, EXTENSION):
        rows = over[m]
        assert [e["seed"] for e in rows["per_seed"]] == [0, 1]
        # the run seed's networks are the training stage's, the other seed's are new
        assert rows["per_seed"][0]["evaluation"] == summary["results"][m]["evaluation"]
        assert rows["per_seed"][1]["evaluation"] != rows["per_seed"][0]["evaluation"]
        vals = [e["evaluation"]["weight_max_lbf"] for e in rows["per_seed"]]
        assert rows["goal"]["checks"]["weight_max_lbf"]["worst"] == max(vals)
        assert rows["goal"]["met"] is False               # 3 LM iterations: far off
    assert len(over[EXTENSION]["per_seed"][1]["training"]["members"]) == 2
    times = summary["wall_times_s"]
    for stage in ("train_lm", "train_lm_ensemble", "seed1_training_data", "seed1_train_lm",
                  "seed1_train_lm_ensemble"):
        assert times[stage] > 0.0, stage
    assert not any(k.startswith("seed0_") for k in times)     # the run seed is reused
    md = (out / "report.md").read_text()
    assert f"| {LABELS[PAPER_PROTOCOL]}: seed 1 |" in md
    assert f"| {LABELS[EXTENSION]}: worst seed (per column) |" in md
    assert f"{LABELS[PAPER_PROTOCOL]}: goal missed on the worst of run seeds 0, 1" in md
    assert f"{LABELS[EXTENSION]}: goal missed on the worst of run seeds 0, 1" in md
    assert "Paper protocol (headline)" not in md and "worst run seed" in md


def test_bad_seeds_are_refused(tmp_path):
    with pytest.raises(CompareError, match="distinct integers"):
        R.run_wb("quick", out=tmp_path, seeds=(0, 0))
