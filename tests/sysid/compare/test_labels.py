"""Labels, rankings and figure captions of :mod:`sysid.compare` that follow from the run.

* the protocol label comes from the settings (:func:`sysid.compare.config.
  protocol_differences`), so a changed thesis preset quotes no thesis verdict and names
  what differs;
* every ranking names a winner only beyond the spread over seeds, and one seed calls no
  difference;
* the envelope bars carry the seed spread, the seed text follows the sensors, and the
  simulation figures end a diverged flight at its divergence and mention decoupled
  flights only when there are some.

Everything is built from small hand-made inputs: no campaign is flown, nothing trained.
"""

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from matplotlib.container import BarContainer
from numpy.testing import assert_allclose

import sysid.compare.report as report
from sysid.compare.config import RunConfig, protocol_differences, protocol_label
from sysid.compare.pipeline import _thesis, config_record
from sysid.compare.report import (
    conclusion_baselines,
    conclusion_envelope,
    conclusion_features,
    plot_envelope,
    plot_simulation,
    ranking,
    write_report,
)
from sysid.identification.simulation import CHANNELS

M = {"mse": 1e-5, "mae": 2e-3, "rmse": 3e-3, "r2": 0.9, "theil_u": 0.05, "nrmse": 0.1}
SEEDS = [0, 1, 2]


# ------------------------------------------------------------------ protocol labels


def test_the_thesis_presets_own_config_has_no_differences():
    for cfg in (RunConfig.from_preset("thesis"),
                RunConfig.from_preset("thesis", seeds=(0, 1, 2), checks=False, jobs=2),
                RunConfig.from_preset("thesis", network={"units": 128,
                                                         "learning_rate": 1e-3})):
        assert protocol_differences(cfg) == []
        assert protocol_label(cfg) == "thesis"


def test_each_changed_protocol_setting_is_named_with_both_values():
    def diffs(**kw):
        return protocol_differences(RunConfig.from_preset("thesis", **kw))

    cv = "3-fold grouped CV (up to 100 epochs, patience 8)"
    assert diffs(sensors="flight_test") == ["sensors: flight_test (thesis protocol: ideal)"]
    assert diffs(epochs_from="reports/thesis") == [
        f"epoch choice: --epochs-from reports/thesis (thesis protocol: {cv})"]
    assert diffs(epochs=30) == [f"epoch choice: fixed 30 epochs (thesis protocol: {cv})"]
    assert diffs(sensors="flight_test_uncalibrated", compat=True) == [
        "sensors: flight_test_uncalibrated (thesis protocol: ideal)",
        "compat: on (thesis protocol: off)"]
    assert diffs(fidelity="lofi") == ["fidelity: lofi (thesis protocol: hifi)"]
    assert diffs(network={"units": 64}) == ["units: 64 (thesis protocol: 128)"]
    assert diffs(feature_sets=("fs1", "fs2")) == [
        "feature sets: fs1, fs2 (thesis protocol: fs1, fs2, phys, sel)"]
    near = RunConfig.from_preset("thesis", campaign="campaigns/thesis_near_stall.toml",
                                 coefficients=("CD", "CL", "Cm"), checks=False)
    assert protocol_differences(near) == [
        "campaign: file campaigns/thesis_near_stall.toml (thesis protocol: thesis)",
        "coefficients: CD, CL, Cm (thesis protocol: CD, CL, Cm, CY, Cl, Cn)"]
    assert protocol_label(near) == "campaign file"
    assert protocol_label(RunConfig.from_preset("thesis", epochs=30)) == \
        "thesis preset, modified"
    quick = RunConfig.from_preset("quick")
    assert protocol_label(quick) == "reduced"
    assert "campaign: reduced (thesis protocol: thesis)" in protocol_differences(quick)


def _campaign():
    return SimpleNamespace(name="thesis", plant="f16", counts=lambda: {
        "short_period": {"train": 22, "validation": 4}})


def _record(**kw):
    return config_record(RunConfig.from_preset("thesis", **kw), _campaign(), None, {})


def test_config_record_carries_the_label_and_the_differences():
    rec = _record(seeds=(0, 1, 2))
    assert rec["protocol"] == "thesis" and rec["protocol_differences"] == []
    assert _thesis(rec) is not None
    rec = _record(seeds=(0, 1, 2), sensors="flight_test", epochs_from="reports/thesis")
    assert rec["protocol"] == "thesis preset, modified"
    assert rec["protocol_differences"][0] == "sensors: flight_test (thesis protocol: ideal)"
    assert rec["protocol_differences"][1].startswith("epoch choice: --epochs-from")
    assert _thesis(rec) is None


def _entry(mse, sd=0.0, seeds=SEEDS, regions=("linear", "nonlinear")):
    e = {"overall": dict(M, mse=mse), "overall_sd": dict(M, mse=sd),
         "per_region": {r: dict(M, mse=mse) for r in regions},
         "per_region_sd": {r: dict(M, mse=sd) for r in regions},
         "per_manoeuvre": {"sp_a": dict(M, mse=mse)}, "n_train_samples": 100,
         "n_validation_samples": 50, "epochs_run": 3, "model_key": f"k{mse}",
         "seeds": list(seeds)}
    return e


def _results():
    return {"features": {"CL": {"long_fs1": _entry(4e-4, 1e-5),
                                "long_fs2": _entry(1e-4, 1e-5)}},
            "envelope": {"1_nonlinear_sparse": _entry(2e-5, 1e-6),
                         "2_nonlinear_dense": _entry(1e-5, 1e-6)}}


def _md(tmp_path, rec):
    specs = [SimpleNamespace(kind="envelope", case=c, key=f"k{c}")
             for c in _results()["envelope"]]
    return write_report(tmp_path, rec, _results(), {}, {"training": 1.0}, specs,
                        0).read_text()


@pytest.mark.parametrize("changes", [{"sensors": "flight_test"},
                                     {"epochs_from": "reports/thesis"}])
def test_a_changed_thesis_preset_quotes_no_thesis_verdict(tmp_path, changes):
    thesis = _md(tmp_path / "t", _record(seeds=(0, 1, 2)))
    assert "Protocol: the thesis protocol" in thesis
    assert "Against the thesis' losses" in thesis and "not met" in thesis
    assert "3.2122e-06" in thesis and "| thesis" in thesis       # thesis CL fs1 loss
    md = _md(tmp_path / "m", _record(seeds=(0, 1, 2), **changes))
    assert "Protocol: the thesis preset, modified, so not the thesis protocol" in md
    assert "Protocol: the thesis protocol" not in md
    for quoted in ("Against the thesis' losses", " met (", "not met", "3.2122e-06",
                   "| thesis", "thesis Tables 6.1-6.6"):
        assert quoted not in md, quoted
    for diff in _record(**changes)["protocol_differences"]:
        assert diff in md


def test_the_seed_text_follows_the_sensors(tmp_path):
    ideal = _md(tmp_path / "i", _record(seeds=(0, 1, 2)))
    assert "ideal sensors draw no error, so every seed flies the same data" in ideal
    assert "sensor noise" not in ideal and "sensor errors" not in ideal
    noisy = _md(tmp_path / "n", _record(seeds=(0, 1, 2), sensors="flight_test"))
    assert "each seed draws the sensor errors (noise, biases)" in noisy
    assert "draw no error" not in noisy


# ------------------------------------------------------------------------ rankings


def test_a_ranking_within_the_spread_names_no_winner():
    line = ranking({"a": (1.0, 0.6), "b": (2.0, 0.5), "c": (9.0, 0.1)}, 3)
    assert line.startswith("a has the lowest mean validation loss over 3 seeds but is "
                           "within the spread of b (2x)")
    assert "no winner is named" in line and "ranked first" not in line
    assert line.endswith("a is lower beyond the spread than c (9x).")


def test_a_ranking_beyond_the_spread_names_the_winner():
    line = ranking({"a": (1.0, 0.1), "b": (2.0, 0.5)}, 3)
    assert line == ("a has the lowest mean validation loss over 3 seeds, lower beyond the "
                    "spread than b (2x), so it is ranked first.")


def test_one_seed_calls_no_difference_anywhere():
    one = [0]
    res = {"features": {"Cm": {"fs1": _entry(2e-5, seeds=one), "fs2": _entry(1e-5, seeds=one)}},
           "envelope": {"a": _entry(2e-5, seeds=one), "b": _entry(1e-5, seeds=one)}}
    lines = (conclusion_features(res) + conclusion_envelope(res) + conclusion_baselines(
        {"Cm": {"best_classical": "mof", "network_loss": 0.99e-5,
                "best_classical_loss": 1e-5, "loss_ratio": 0.99,
                "network_beats_classical": True}}))
    assert len(lines) == 5
    for line in lines:
        assert "one seed, so the spread is unknown and no difference is called" in line
        assert "beats" not in line and "ranked first" not in line
    assert lines[-1].startswith("Cm: the network (loss 9.9e-06) against the best "
                                "classical model, mof (1e-05), on the first seed")


def test_region_rankings_use_the_regions_spread():
    """reports/thesis: 6_full_dense 1.96e-7 +- 1.03e-7 vs 4_linear_dense 3.25e-7 +-
    1.88e-7 in the linear region: tied; full envelope: beyond the spread."""
    def case(lin, lin_sd, full, full_sd):
        e = _entry(full, full_sd, regions=("linear",))
        e["per_region"]["linear"]["mse"], e["per_region_sd"]["linear"]["mse"] = lin, lin_sd
        return e

    res = {"envelope": {"4_linear_dense": case(3.25e-7, 1.88e-7, 5e-6, 1e-7),
                        "6_full_dense": case(1.96e-7, 1.03e-7, 1e-6, 1e-7)}}
    full, linear = conclusion_envelope(res)
    assert full.startswith("Full envelope: 6_full_dense has the lowest mean loss over 3 "
                           "seeds, lower beyond the spread than 4_linear_dense")
    assert linear.startswith("Linear region: 6_full_dense has the lowest mean loss over 3 "
                             "seeds but is within the spread of 4_linear_dense (1.7x)")
    assert "no winner is named" in linear and "ranked first" not in linear


# ------------------------------------------------------------------------- figures


@pytest.fixture
def captured(monkeypatch):
    """The figures the report module makes, kept for inspection (fig, axes)."""
    made = []

    def keep(*args, **kwargs):
        fig, axes = orig(*args, **kwargs)
        made.append((fig, axes))
        return fig, axes

    orig = report.subplots
    monkeypatch.setattr(report, "subplots", keep)
    return made


def _env_predictions(specs):
    t = np.arange(10) * 0.01
    frame = pd.DataFrame({"t_s": t, "cm_ref": np.sin(t), "prediction": np.sin(t),
                          "test_point": "sp_a", "region": "linear"})
    return {s.key: frame for s in specs}


@pytest.mark.parametrize("seeds", [[0], SEEDS])
def test_envelope_bars_carry_the_seed_spread(tmp_path, captured, seeds):
    res = {"envelope": {"a": _entry(2e-5, 4e-6, seeds), "b": _entry(1e-5, 3e-6, seeds)}}
    specs = [SimpleNamespace(kind="envelope", case=c, key=f"k{c}") for c in res["envelope"]]
    (_, _, caption), _ = plot_envelope(specs, res, _env_predictions(specs), tmp_path)
    axes = captured[0][1][0]
    assert len(axes) == 3                       # linear, nonlinear, full
    for ax in axes:
        (bars,) = [c for c in ax.containers if isinstance(c, BarContainer)]
        if len(seeds) == 1:
            assert bars.errorbar is None
        else:
            segs = bars.errorbar.lines[2][0].get_segments()
            assert_allclose([s[:, 1] for s in segs], [[1.6e-5, 2.4e-5], [7e-6, 1.3e-5]],
                            rtol=1e-12)
    if len(seeds) == 1:
        assert "one seed" in caption and "error bars" not in caption
    else:
        assert "the mean over 3 seeds, error bars one standard deviation" in caption


def _traces(decoupled=False):
    t = np.arange(301) * 0.01                    # 3 s at 100 Hz
    logged = {ch: 0.1 * np.sin(t) for ch in CHANNELS} | {"vt_fps": 500.0 + np.sin(t)}
    blow = np.where(t > 1.0, 1e46 * np.exp(t), 0.1 * np.sin(t))   # diverges after 1 s
    rows = [pd.DataFrame(logged).assign(family="logged", mode="logged"),
            pd.DataFrame({ch: blow for ch in CHANNELS}).assign(family="network", mode="free"),
            pd.DataFrame(logged).assign(family="ols", mode="free")]
    if decoupled:
        rows.append(pd.DataFrame(logged).assign(family="ols", mode="decoupled"))
    return pd.concat([r.assign(test_point="sp_a", t_s=t) for r in rows], ignore_index=True)


def _sim(diverged):
    return {"manoeuvre_type": "short_period", "diverged": diverged,
            "diverged_at_s": 1.0 if diverged else None,
            "reason": "alpha exceeded 45 deg" if diverged else None,
            "goal_channels": ["alpha_rad", "q_rps"], "prescribed": []}


def test_a_diverged_trace_ends_at_its_divergence_inside_the_logged_axes(tmp_path, captured):
    sim = {"network": {"sp_a": _sim(True)}, "ols": {"sp_a": _sim(False)}}
    ((tp, path, caption),) = plot_simulation(_traces(), sim, tmp_path)
    assert path.is_file()
    fig, axes = captured[0]
    for ax, ch in zip(axes.ravel(), report._PLOT_CHANNELS):
        net = [ln for ln in ax.get_lines() if ln.get_label().startswith("network (free)")]
        assert len(net) == 1 and net[0].get_label() == "network (free), diverged at 1.00 s"
        assert net[0].get_xdata().max() <= 1.0 + 1e-9          # cut at the divergence
        marks = [ln for ln in ax.get_lines() if ln.get_marker() == "x"]
        assert len(marks) == 1 and marks[0].get_xdata()[0] == pytest.approx(1.0)
        lo, hi = ax.get_ylim()
        k = report._PLOT_CHANNELS[ch][1]
        logged = _traces().query("family == 'logged'")[ch].to_numpy() * k
        assert (lo, hi) == report._logged_limits(logged)
        assert lo < logged.min() and hi > logged.max() and hi < 1e3   # not the 1e46
        ols = [ln for ln in ax.get_lines() if ln.get_label() == "ols (free)"]
        assert ols[0].get_xdata().max() == pytest.approx(3.0)  # not diverged: whole
    assert "decoupled" not in fig.get_suptitle() and "decoupled" not in caption
    assert "(free flight)" in fig.get_suptitle()
    assert "diverged flight ends at its divergence time (x)" in caption


def test_decoupled_flights_are_named_only_when_flown(tmp_path, captured):
    sim = {"network": {"sp_a": _sim(False)}, "ols": {"sp_a": _sim(False)}}
    ((_, _, caption),) = plot_simulation(_traces(decoupled=True), sim, tmp_path)
    assert "(solid: free, dashed: decoupled)" in captured[0][0].get_suptitle()
    assert "free (solid) and decoupled (dashed)" in caption


def test_the_ensemble_members_are_drawn_as_a_band(tmp_path, captured):
    t = np.arange(301) * 0.01
    base = _traces()
    members = [pd.DataFrame({ch: 0.1 * np.sin(t) + d for ch in CHANNELS}).assign(
        family=f"member_{k}", mode="free", test_point="sp_a", t_s=t)
        for k, d in enumerate((-0.01, 0.02, 0.005))]
    sim = {"network": {"sp_a": _sim(True)}, "ols": {"sp_a": _sim(False)}}
    ((_, _, caption),) = plot_simulation(pd.concat([base, *members], ignore_index=True),
                                         sim, tmp_path)
    _, axes = captured[0]
    ax = axes.ravel()[0]                                   # alpha, deg
    (band,) = [c for c in ax.collections if c.get_label() == "ensemble members (3)"]
    y = band.get_paths()[0].vertices[:, 1]
    k = report._PLOT_CHANNELS["alpha_rad"][1]
    assert y.min() == pytest.approx((0.1 * np.sin(t) - 0.01).min() * k)
    assert y.max() == pytest.approx((0.1 * np.sin(t) + 0.02).max() * k)
    assert "shaded band spans the 3 ensemble members" in caption
    assert report._member_band(base) is None
