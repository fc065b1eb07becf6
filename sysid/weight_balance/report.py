"""Weight-and-balance identification end to end: data, training, evaluation, report.

``python -m sysid.compare weight-balance --preset quick|paper`` runs it. The ``paper``
preset follows the paper's protocol on this aircraft (:func:`sysid.weight_balance.data.training_spec`,
:func:`sysid.weight_balance.data.evaluation_spec`); ``quick`` uses coarse grids. Both train the WNN
then the XNN by Levenberg–Marquardt (to the noise floor) and by Adam, and score them on
the noise-free evaluation trims. The headline variant is the mean of an ensemble of
LM-trained pairs (:func:`sysid.weight_balance.models.fit_wb_ensemble`, members from seeds
derived from the run seed), reported with the spread over its members; the single
network of the run seed (the ensemble's first member) is kept beside it.
"""

import dataclasses
import time
from pathlib import Path

import numpy as np

from ..errors import CompareError
from ..io import write_json
from ..progress import StageTimer, say
from ..report import Report, subplots, versions
from .data import WBSpec, evaluation_spec, training_spec, wb_trims
from .inflight import estimate_weight_balance, fly_wb_phases, wb_flight_logs
from .models import (
    ENSEMBLE_MEMBERS,
    WBEnsemble,
    ensemble_seeds,
    fit_wb,
    fit_wb_ensemble,
    fit_wxnn,
)
from .neutral_point import SMALL_STEP_DEG, neutral_points

__all__ = ["WB_PRESETS", "TARGETS", "run_wb"]

#: The paper's results scaled to this aircraft (issue 5): 99th-percentile and maximum
#: absolute errors, weight in lbf and c.g. in fractions of cbar.
TARGETS = {"weight_p99_lbf": 180.0, "weight_max_lbf": 310.0, "xcg_p99": 0.010,
           "xcg_max": 0.016}
#: The paper's neutral-point result: within 5 % MAC for 99 % of the evaluation points.
NP_TOLERANCE = 0.05
#: Trained variants: (label, trainer, method, training set).
#: ``lm_ensemble`` comes after ``lm``: the single network of the run seed is the ensemble's
#: first member (``fit_wb_ensemble`` would train it again, identically), so only the
#: other members are trained.
VARIANTS = (("lm", fit_wb, "lm", "paper"), ("lm_ensemble", fit_wb_ensemble, "lm", "paper"),
            ("adam", fit_wb, "adam", "paper"), ("wxnn_lm", fit_wxnn, "lm", "paper"),
            ("lm_climb", fit_wb, "lm", "climb"))
LABELS = {"lm_ensemble": "WNN+XNN, LM, ensemble mean", "lm": "WNN+XNN, LM, one network",
          "adam": "WNN+XNN, Adam", "wxnn_lm": "one-part WXNN, LM",
          "lm_climb": "WNN+XNN, LM, + 10-deg climbs"}
#: The paper-protocol variant of the figures and the neutral-point text.
HEADLINE = "lm_ensemble"
#: The order of the variants in the report's tables (the headline first).
ORDER = (HEADLINE, "lm", "adam", "wxnn_lm", "lm_climb")
#: Error statistics whose spread over the ensemble members is reported.
SPREAD_KEYS = ("weight_p99_lbf", "weight_max_lbf", "xcg_p99", "xcg_max")
#: Extra training setting of the ``lm_climb`` variant, and the climb-evaluation settings.
CLIMB_TRAIN_GAMMA_DEG = (10.0,)
CLIMB_EVAL_SETTINGS = ("gamma:3", "gamma:6", "gamma:15")
#: The hidden weight and c.g. of the simulated in-flight records.
INFLIGHT_TRUTH = (25300.0, 0.31)


def _quick_specs():
    train = WBSpec(altitudes_ft=(0.0, 10000.0, 20000.0, 30000.0, 40000.0), mach_step=0.0,
                   n_mach=6, weights_lbf=tuple(np.linspace(18000.0, 30000.0, 4)),
                   xcgs=tuple(np.linspace(0.20, 0.40, 4)), noise_weight_lbf=200.0,
                   noise_xcg=0.015)
    ev = WBSpec(altitudes_ft=tuple(np.arange(0.0, 40001.0, 10000.0)), mach_step=0.05,
                weights_lbf=tuple(np.linspace(18000.0, 30000.0, 5)),
                xcgs=tuple(np.linspace(0.20, 0.40, 5)))
    return train, ev


def _climb_eval(ev, n=5):
    """The evaluation grid at fixed climb angles (thrust free), n weights x n c.g."""
    return dataclasses.replace(ev, weights_lbf=tuple(np.linspace(18000.0, 30000.0, n)),
                               xcgs=tuple(np.linspace(0.20, 0.40, n)),
                               thrusts=CLIMB_EVAL_SETTINGS)


WB_PRESETS = {
    "quick": {"specs": _quick_specs, "adam_epochs": 300, "lm_iter": 150, "climb_n": 3,
              "ensemble": 2, "in_flight_sensors": ("flight_test_noise", "flight_test")},
    "paper": {"specs": lambda: (training_spec(), evaluation_spec()), "adam_epochs": 3000,
              "lm_iter": 300, "climb_n": 5, "ensemble": ENSEMBLE_MEMBERS,
              "in_flight_sensors": ("flight_test_noise", "flight_test",
                                    "flight_test_uncalibrated")},
}


def _errors(models, data):
    w, x = models.predict(data)
    return w - data["weight_lbf"].to_numpy(), x - data["xcg"].to_numpy()


def _stats(ew, ex):
    aw, ax = np.abs(ew), np.abs(ex)
    return {"weight_p99_lbf": float(np.percentile(aw, 99)), "weight_max_lbf": float(aw.max()),
            "weight_rmse_lbf": float(np.sqrt(np.mean(ew ** 2))),
            "xcg_p99": float(np.percentile(ax, 99)), "xcg_max": float(ax.max()),
            "xcg_rmse": float(np.sqrt(np.mean(ex ** 2)))}


def _member_stats(ensemble, sets):
    """Per-member statistics on each data set of ``sets`` (name -> trims), and their
    min/mean/max over the members (``spread``, per set)."""
    per_set = {}
    for name, data in sets.items():
        mw, mx = ensemble.member_predictions(data)
        per_set[name] = [_stats(w - data["weight_lbf"].to_numpy(), x - data["xcg"].to_numpy())
                         for w, x in zip(mw, mx)]
    members = [{"seed": s, **{name: st[k] for name, st in per_set.items()}}
               for k, s in enumerate(ensemble.seeds)]

    def agg(st):
        return {k: {"min": float(min(e[k] for e in st)), "mean": float(np.mean([e[k] for e in st])),
                    "max": float(max(e[k] for e in st))} for k in SPREAD_KEYS}

    return members, {name: agg(st) for name, st in per_set.items()}


def _maps(data, ew, ex, path):

    d = data.assign(aw=np.abs(ew), ax=np.abs(ex) * 100)
    d["mach_r"] = d["mach"].round(3)
    fig, axes = subplots(1, 2, figsize=(12, 4.2))
    for ax, col, label in zip(axes, ("aw", "ax"), ("max |weight error| [lbf]",
                                                  "max |c.g. error| [% cbar]")):
        piv = d.pivot_table(index="alt_ft", columns="mach_r", values=col, aggfunc="max")
        im = ax.pcolormesh(piv.columns, piv.index, piv.to_numpy(), shading="nearest")
        fig.colorbar(im, ax=ax, label=label)
        ax.set_xlabel("Mach")
        ax.set_ylabel("altitude [ft]")
        ax.set_title(label + " per Mach/altitude cell", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def _inflight(models, seed, variants=("lm", "lm_climb"),
              sensors=("flight_test_noise", "flight_test", "flight_test_uncalibrated")):
    """Estimator on simulated climb/cruise/descent logs at the hidden truth.

    One simulation, logged through each sensor preset; with the first preset also the
    paper's steady load factor (``cos(theta)``) beside the measured one. The logs of
    every preset with sensor biases are also corrected by the data compatibility check
    (:func:`sysid.reconstruction.reconstruct`, the three records as one flight) and estimated
    again (key ``<preset>+compat``); ``compat`` holds its estimates against the drawn
    errors.
    """
    from ..reconstruction import correction_error_deg, reconstruct, sensor_error_table
    from ..flighttest.sensors import sensor_preset

    w_true, x_true = INFLIGHT_TRUTH
    out, plots, compat = {}, [], {}
    sim, params = fly_wb_phases(w_true, x_true)
    for sens in sensors:
        logs = wb_flight_logs(sim, params, sensors=sens, seed=seed)
        runs = [(sens, logs)]
        if sensor_preset(sens).bias:
            t0 = time.perf_counter()
            res = reconstruct(logs, seed=seed)
            tab = sensor_error_table(res, logs[0])
            vane = [correction_error_deg(res, lg, fx) for lg, fx in zip(logs, res.logs)]
            compat[sens] = {
                "wall_s": time.perf_counter() - t0, "unidentifiable": list(res.unidentifiable),
                # JSON: an unidentifiable parameter's std and error ratio are null.
                "parameters": [{k: None if isinstance(v, float) and not np.isfinite(v) else v
                                for k, v in r.items()} for r in tab.to_dict("records")],
                "vane_correction_error_deg": {c: max(v[c] for v in vane)
                                              for c in ("alpha_rad", "beta_rad")}}
            runs.append((f"{sens}+compat", res.logs))
        for name, run_logs in runs:
            for v in variants:
                for lf in ("measured", "steady") if sens == sensors[0] else ("measured",):
                    rows = []
                    for log in run_logs:
                        est = estimate_weight_balance(log, models[v], load_factor=lf)
                        if sens == sensors[0] and v == variants[-1] and lf == "measured":
                            plots.append((log, est))
                        for r in est.segments.itertuples(index=False):
                            rows.append({
                                "phase": log.name, "t_start_s": float(r.t_start_s),
                                "t_end_s": float(r.t_end_s), "weight_lbf": float(r.weight_lbf),
                                "weight_error_lbf": float(r.weight_lbf - w_true),
                                "xcg": float(r.xcg), "xcg_error": float(r.xcg - x_true)})
                    out[f"{name}/{v}/{lf}"] = rows
    return out, plots, compat


def _inflight_figure(plots, path):

    w_true, x_true = INFLIGHT_TRUTH
    fig, axes = subplots(3, len(plots), figsize=(4.2 * len(plots), 7.5), sharex=True,
                             squeeze=False)
    for k, (log, est) in enumerate(plots):
        ax = axes[:, k]
        d = log.data
        ax[0].plot(d["t_s"], np.degrees(d["alpha_rad"]), lw=0.6, color="C0")
        ax[0].set_title(f"{log.name}: alpha [deg], steady segments shaded", fontsize=9)
        s = est.samples
        ax[1].plot(s["t_s"], s["weight_lbf"], ".", ms=0.8, color="C7")
        ax[1].axhline(w_true, color="k", lw=0.8)
        ax[1].set_title("weight [lbf]: samples, segment means, truth", fontsize=9)
        ax[2].plot(s["t_s"], s["xcg"] * 100, ".", ms=0.8, color="C7")
        ax[2].axhline(x_true * 100, color="k", lw=0.8)
        ax[2].set_title("c.g. [% cbar]", fontsize=9)
        for r in est.segments.itertuples(index=False):
            ax[0].axvspan(r.t_start_s, r.t_end_s, color="C2", alpha=0.15)
            ax[1].plot([r.t_start_s, r.t_end_s], [r.weight_lbf] * 2, color="C3", lw=2)
            ax[2].plot([r.t_start_s, r.t_end_s], [r.xcg * 100] * 2, color="C3", lw=2)
        ax[1].set_ylim(w_true - 1500, w_true + 1500)
        ax[2].set_ylim(x_true * 100 - 6, x_true * 100 + 6)
        ax[2].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=80)


def _np_stats(npd):
    out = {}
    for col in ("xn_ref_small", "xn_nn_fd_1deg", "xn_nn_autodiff"):
        e = np.abs(npd[col] - npd["xn_ref_1deg"]).to_numpy()
        out[col] = {"within_5pct_mac": float(np.mean(e < NP_TOLERANCE)),
                    "p99": float(np.percentile(e, 99)), "max": float(e.max())}
    g = np.abs(npd["gamma_term_per_rad"]).to_numpy()
    out["gamma_term_per_rad"] = {"p50": float(np.median(g)), "p99": float(np.percentile(g, 99))}
    return out


def _np_figures(data, npd, map_path, hist_path):

    e = (npd["xn_nn_fd_1deg"] - npd["xn_ref_1deg"]).to_numpy() * 100
    d = data.assign(ae=np.abs(e), mach_r=data["mach"].round(3))
    piv = d.pivot_table(index="alt_ft", columns="mach_r", values="ae", aggfunc="max")
    fig, ax = subplots(figsize=(6.5, 4.2))
    im = ax.pcolormesh(piv.columns, piv.index, piv.to_numpy(), shading="nearest")
    fig.colorbar(im, ax=ax, label="max |x_n error| [% MAC]")
    ax.set_xlabel("Mach")
    ax.set_ylabel("altitude [ft]")
    ax.set_title("neutral point (networks, 1-deg differences) vs plant reference", fontsize=9)
    fig.tight_layout()
    fig.savefig(map_path, dpi=90)
    fig, ax = subplots(figsize=(6.5, 3.8))
    ax.hist(e, bins=100, color="C0", label="networks, 1-deg differences")
    ax.hist((npd["xn_ref_small"] - npd["xn_ref_1deg"]).to_numpy() * 100, bins=100,
            histtype="step", color="C3", label=f"plant, {SMALL_STEP_DEG}-deg step")
    ax.axvline(-NP_TOLERANCE * 100, color="k", lw=0.8, ls="--")
    ax.axvline(NP_TOLERANCE * 100, color="k", lw=0.8, ls="--")
    ax.set_xlabel("x_n - x_n(plant, 1-deg) [% MAC]")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(hist_path, dpi=90)


def _histograms(ev_errors, tr_errors, noise, path):

    fig, axes = subplots(2, 2, figsize=(11, 6.5))
    (ew, ex), (tw, tx), (nw, nx) = ev_errors, tr_errors, noise
    axes[0, 0].hist(ew, bins=80, color="C0")
    axes[0, 0].set_title("evaluation: weight error [lbf]", fontsize=9)
    axes[0, 1].hist(ex * 100, bins=80, color="C0")
    axes[0, 1].set_title("evaluation: c.g. error [% cbar]", fontsize=9)
    axes[1, 0].hist(nw, bins=60, alpha=0.5, label="injected label noise")
    axes[1, 0].hist(tw, bins=60, alpha=0.7, label="network error vs truth")
    axes[1, 0].set_title("training set: weight [lbf]", fontsize=9)
    axes[1, 0].legend(fontsize=8)
    axes[1, 1].hist(nx * 100, bins=60, alpha=0.5, label="injected label noise")
    axes[1, 1].hist(tx * 100, bins=60, alpha=0.7, label="network error vs truth")
    axes[1, 1].set_title("training set: c.g. [% cbar]", fontsize=9)
    axes[1, 1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def _ensemble_from(single, train, members, seed, **kwargs):
    """The ensemble of ``fit_wb_ensemble(train, members, seed, **kwargs)``, reusing its
    first member ``single`` (``fit_wb(train, seed=seed, **kwargs)``, already trained)."""
    seeds = ensemble_seeds(seed, members)
    return WBEnsemble([single] + [fit_wb(train, seed=s, **kwargs) for s in seeds[1:]], seeds)


def _seeds(ensemble):
    return ", ".join(str(s) for s in ensemble.seeds)


def _row(stats):
    """p99 and max weight (lbf) and c.g. (% cbar) errors, as a table row."""
    return [stats[k] * (100 if "xcg" in k else 1) for k in SPREAD_KEYS]


@dataclasses.dataclass
class _Run:
    """One run of :func:`run_wb`: its settings, and what each stage adds.

    ``data``: ``train``, ``evald`` (evaluation), ``train_climb`` and ``climbd`` (climb
    evaluation) trims; ``models``, ``results`` and ``errors`` (evaluation and training
    errors of each variant) after the training; ``inflight`` and ``inflight_compat``
    after the in-flight stage; ``np_results`` after the neutral points.
    """

    preset: str
    cfg: dict
    out: Path
    seed: int
    show: bool
    command: str = None
    timer: StageTimer = dataclasses.field(default_factory=StageTimer)
    data: dict = None
    models: dict = dataclasses.field(default_factory=dict)
    results: dict = dataclasses.field(default_factory=dict)
    errors: dict = dataclasses.field(default_factory=dict)
    inflight: dict = None
    inflight_compat: dict = None
    np_results: dict = None

    @property
    def times(self):
        """Wall time of each stage, s (in the order the stages ran)."""
        return self.timer.times


def _data_stage(run):
    """Training, evaluation and climb trims (stages ``training_data``,
    ``evaluation_data``, ``climb_data``)."""
    timer, show, seed = run.timer, run.show, run.seed
    with timer.stage("training_data", "generating the training trims", show):
        train_spec, eval_spec = run.cfg["specs"]()
        train = wb_trims(train_spec, seed=seed)
    with timer.stage("evaluation_data", "generating the evaluation trims", show):
        evald = wb_trims(eval_spec, seed=seed)
    with timer.stage("climb_data", "generating the climb trims", show):
        train_climb = wb_trims(train_spec.with_climbs(CLIMB_TRAIN_GAMMA_DEG), seed=seed)
        climbd = wb_trims(_climb_eval(eval_spec, run.cfg["climb_n"]), seed=seed)
    say(f"data: {len(train)} training trims, {len(evald)} evaluation trims", show)
    run.data = {"train": train, "evald": evald, "train_climb": train_climb,
                "climbd": climbd}


def _train_stage(run):
    """Train and score every variant of :data:`VARIANTS` (stages ``train_<variant>``)."""
    cfg, models, d = run.cfg, run.models, run.data
    sets = {"paper": d["train"], "climb": d["train_climb"]}
    for method, trainer, how, which in VARIANTS:
        extra = {"members": cfg["ensemble"]} if trainer is fit_wb_ensemble else {}
        msg = f"training {LABELS[method]}" + (f" ({cfg['ensemble']} members)" if extra
                                               else "")
        with run.timer.stage(f"train_{method}", msg, run.show):
            if extra:
                models[method] = _ensemble_from(models["lm"], sets[which], cfg["ensemble"],
                                                run.seed, method=how, max_iter=cfg["lm_iter"])
            else:
                models[method] = trainer(sets[which], method=how, seed=run.seed,
                                         max_iter=cfg["lm_iter"], epochs=cfg["adam_epochs"])
        ew, ex = _errors(models[method], d["evald"])
        tw, tx = _errors(models[method], sets[which])
        run.errors[method] = (ew, ex, tw, tx)
        cw, cx = _errors(models[method], d["climbd"])
        res = run.results[method] = {
            "training": models[method].results, "evaluation": _stats(ew, ex),
            "training_vs_truth": _stats(tw, tx), "climb_evaluation": _stats(cw, cx)}
        if extra:
            res["members"], res["spread"] = _member_stats(
                models[method], {"evaluation": d["evald"], "training_vs_truth": sets[which],
                                 "climb_evaluation": d["climbd"]})
        ev = res["evaluation"]
        say(f"  {method}: weight p99 {ev['weight_p99_lbf']:.0f} lbf, max "
            f"{ev['weight_max_lbf']:.0f} lbf, c.g. p99 {ev['xcg_p99'] * 100:.2f} % cbar "
            f"({run.times[f'train_{method}']:.1f} s)", run.show)


def _in_flight_stage(run):
    """The in-flight records and estimates (stage ``in_flight``) and their figure."""
    with run.timer.stage("in_flight", "flying the in-flight records and estimating",
                         run.show):
        run.inflight, plots, run.inflight_compat = _inflight(
            run.models, run.seed, variants=(HEADLINE, "lm", "lm_climb"),
            sensors=run.cfg["in_flight_sensors"])
    _inflight_figure(plots, run.out / "figures" / "wb_in_flight.png")


def _error_figures(run):
    """The headline variant's error maps and histograms."""
    train, evald = run.data["train"], run.data["evald"]
    ew, ex, tw, tx = run.errors[HEADLINE]
    noise = (train["weight_label_lbf"] - train["weight_lbf"]).to_numpy(), \
        (train["xcg_label"] - train["xcg"]).to_numpy()
    _maps(evald, ew, ex, run.out / "figures" / "wb_error_maps.png")
    _histograms((ew, ex), (tw, tx), noise, run.out / "figures" / "wb_error_histograms.png")


def _neutral_point_stage(run):
    """Neutral points on the evaluation set (stage ``neutral_points``) and figures."""
    evald, models = run.data["evald"], run.models
    with run.timer.stage("neutral_points", "neutral points", run.show):
        npd = neutral_points(models[HEADLINE], evald)
        run.np_results = {HEADLINE: _np_stats(npd),
                          "lm": _np_stats(neutral_points(models["lm"], evald)),
                          "wxnn_lm": _np_stats(neutral_points(models["wxnn_lm"], evald))}
    _np_figures(evald, npd, run.out / "figures" / "np_error_map.png",
                run.out / "figures" / "np_error_histogram.png")


def _report_errors(rep, run):
    """Introduction, wall times, and the errors on the evaluation set."""
    train, evald, cfg, results = run.data["train"], run.data["evald"], run.cfg, run.results
    rep.p(f"Training set: {len(train)} trims ({train.attrs['conditions']} Mach/altitude "
          f"conditions, {train.attrs['failed']} of {train.attrs['requested']} grid points "
          "without a trim), label noise 200 lbf and 1.5 % cbar. Evaluation set: "
          f"{len(evald)} noise-free trims ({evald.attrs['conditions']} conditions). "
          "Networks: WNN and XNN, 7 tanh - 7 tanh - linear with fixed physics output "
          "layers, trained in sequence. Paper protocol (headline): the mean of an ensemble "
          f"of {cfg['ensemble']} LM-trained pairs (seeds {_seeds(run.models[HEADLINE])}, the "
          "number of members fixed in advance), beside the single network of the run seed "
          "(the ensemble's first member). Regenerate with: "
          + (run.command or f"python -m sysid.compare weight-balance --preset {run.preset} "
                            f"--out {run.out}"))
    rep.p("Wall times (s): " + ", ".join(f"{k} {v:.1f}" for k, v in run.times.items()))
    rows = []
    for method in ORDER:
        e = results[method]["evaluation"]
        rows.append([LABELS[method], e["weight_p99_lbf"], e["weight_max_lbf"],
                     e["xcg_p99"] * 100, e["xcg_max"] * 100])
    rows.append(["target (paper, scaled)", TARGETS["weight_p99_lbf"], TARGETS["weight_max_lbf"],
                 TARGETS["xcg_p99"] * 100, TARGETS["xcg_max"] * 100])
    rep.h(1, "Errors on the evaluation set")
    rep.table(["training", "weight p99 [lbf]", "weight max [lbf]", "c.g. p99 [% cbar]",
               "c.g. max [% cbar]"], rows)


def _report_ensemble(rep, run):
    """The ensemble and its members; the climb evaluation set."""
    ens, cfg, results = run.results[HEADLINE], run.cfg, run.results
    rep.h(2, "The ensemble and its members")
    rep.p(f"{cfg['ensemble']} WNN+XNN pairs trained by LM on the same training set and "
          f"labels from the seeds {_seeds(run.models[HEADLINE])} (run seed + 1000 k; all "
          "randomness follows from the run seed, no member is selected). The ensemble "
          "averages the members' implicit Cz and Cm_ref and applies the fixed layers to the "
          "means: its weight is the mean of the members' weights, its c.g. "
          "xcg_ref + mean(Cm_ref) / mean(Cz). Evaluation set:")
    rows = [[f"member {k} (seed {m['seed']})"] + _row(m["evaluation"])
            for k, m in enumerate(ens["members"])]
    for agg in ("min", "mean", "max"):
        rows.append([f"members: {agg}"] + [ens["spread"]["evaluation"][k][agg]
                                          * (100 if "xcg" in k else 1) for k in SPREAD_KEYS])
    rows.append([LABELS[HEADLINE]] + _row(ens["evaluation"]))
    rep.table(["network", "weight p99 [lbf]", "weight max [lbf]", "c.g. p99 [% cbar]",
               "c.g. max [% cbar]"], rows)
    rep.p("Climb evaluation set: the evaluation grid at fixed flight-path angles "
          f"{', '.join(c[6:] for c in CLIMB_EVAL_SETTINGS)} deg (thrust free; "
          f"{len(run.data['climbd'])} trims), none of which is a training setting. The "
          "paper's idle/maximum/level settings give this aircraft (thrust above its weight) "
          "no trims between level flight and the near-30-deg maximum-thrust climbs; the "
          f"'+ 10-deg climbs' variant adds a fixed {CLIMB_TRAIN_GAMMA_DEG[0]:g}-deg climb "
          f"setting to the training set ({len(run.data['train_climb'])} trims).")
    rows = [[LABELS[m]] + [results[m]["climb_evaluation"][k] * (100 if "xcg" in k else 1)
                           for k in ("weight_p99_lbf", "weight_max_lbf", "xcg_p99", "xcg_max")]
            for m in ORDER]
    rep.table(["training (climb evaluation)", "weight p99 [lbf]", "weight max [lbf]",
               "c.g. p99 [% cbar]", "c.g. max [% cbar]"], rows)
    sp = ens["spread"]["climb_evaluation"]
    rep.p(f"Between the training settings the ensemble's members disagree: on the climb "
          f"evaluation set their weight p99 ranges from {sp['weight_p99_lbf']['min']:.0f} to "
          f"{sp['weight_p99_lbf']['max']:.0f} lbf and their c.g. p99 from "
          f"{sp['xcg_p99']['min'] * 100:.2f} to {sp['xcg_p99']['max'] * 100:.2f} % cbar "
          "(summary.json: results.lm_ensemble.members and .spread).")


def _report_in_flight(rep, run):
    """The in-flight estimates: largest errors per sensor preset and networks."""
    rep.h(1, "In flight: estimates from simulated flight logs")
    rep.p(f"Climb (Mach 0.6, 10,000 ft, +5 deg), cruise (Mach 0.75, 25,000 ft) and descent "
          f"(Mach 0.5, 15,000 ft, -3 deg), 90 s each, at {INFLIGHT_TRUTH[0]:.0f} lbf and c.g. "
          f"{INFLIGHT_TRUTH[1]:.2f} cbar (not told to the estimator), thrust and elevator "
          "held from trim, with a 1-deg elevator doublet at 25 s and a 2-deg aileron doublet "
          "at 55 s. `sysid.weight_balance.inflight.estimate_weight_balance` finds the steady, wings-level "
          "segments (default `SteadyDetector`) and averages the networks over each, with "
          "the measured load factor n = -az/g or, as the paper's eq. (13), cos(theta). "
          "Largest absolute segment errors:")
    rows = []
    for key, segs in run.inflight.items():
        sens, v, lf = key.split("/")
        rows.append([sens, LABELS[v], lf, len(segs),
                     max(abs(r["weight_error_lbf"]) for r in segs),
                     max(abs(r["xcg_error"]) for r in segs) * 100])
    rep.table(["sensors", "networks", "load factor", "segments",
               "max abs. weight error [lbf]", "max abs. c.g. error [% cbar]"], rows)
    rep.p("`flight_test_noise` is the flight-test sensor noise without biases; "
          "`flight_test` adds constant biases drawn per flight (alpha and beta vanes 0.05 "
          "deg, gyros 0.01 deg/s, accelerometers 0.01 ft/s^2, 1-sigma), which enter the "
          "weight directly through Cz(alpha); `flight_test_uncalibrated` has vane scale "
          "factors of 5-15 % (alpha) and 0-10 % (beta) and biases of 0.3 deg, 0.05 deg/s "
          "and 0.05 ft/s^2. '+compat': the same logs corrected first by the data "
          "compatibility check (`sysid.reconstruction.reconstruct`, the three records as one "
          "flight; docs/compatibility.md).")
    _report_compat(rep, run)


def _report_compat(rep, run):
    """The sensor errors the compatibility check estimated; the segments of one run."""
    rows = []
    for sens, c in run.inflight_compat.items():
        for r in c["parameters"]:
            if r["parameter"] in ("alpha_rad", "beta_rad", "alpha_scale", "beta_scale",
                                  "q_rps", "az_fps2"):
                scale = 180 / np.pi if r["parameter"] in ("alpha_rad", "beta_rad", "q_rps") \
                    else 1.0
                unit = {"alpha_rad": "deg", "beta_rad": "deg", "q_rps": "deg/s"}.get(
                    r["parameter"], r["unit"])
                rows.append([sens, f"{r['parameter']} [{unit}]", r["true"] * scale,
                             r["estimate"] * scale,
                             r["std"] * scale if r["identified"] else "unidentifiable",
                             r["error_in_std"] if r["identified"] else ""])
    rep.p("Sensor errors estimated from the three in-flight records against the drawn "
          "ones (a selection; summary.json has all of them):")
    rep.table(["sensors", "parameter", "true", "estimated", "std", "|error| / std"], rows)
    rep.p("Largest systematic error left in the corrected vanes: " + "; ".join(
        f"{sens}: alpha {c['vane_correction_error_deg']['alpha_rad']:.4f} deg, beta "
        f"{c['vane_correction_error_deg']['beta_rad']:.4f} deg ({c['wall_s']:.0f} s)"
        for sens, c in run.inflight_compat.items()) + ". Segments (flight_test_noise, "
        "+ 10-deg climbs):")
    rep.table(["phase", "t start [s]", "t end [s]", "weight [lbf]", "error [lbf]",
               "c.g. [cbar]", "error [% cbar]"],
              [[r["phase"], r["t_start_s"], r["t_end_s"], r["weight_lbf"],
                r["weight_error_lbf"], r["xcg"], r["xcg_error"] * 100]
               for r in run.inflight["flight_test_noise/lm_climb/measured"]])
    rep.img("figures/wb_in_flight.png", "In-flight estimates (flight_test_noise, + 10-deg "
            "climbs): alpha with the detected steady segments, per-sample and segment-mean "
            "weight and c.g. against the hidden truth")


def _report_training(rep, run):
    """Iterations, stopping reasons, RMSEs and wall times of every trained network."""
    rep.h(1, "Training")
    rows = []
    for method in ORDER:
        training = run.results[method]["training"]
        if "members" in training:            # an ensemble: one block per member
            nets = [(f"{LABELS[method]}, member {k} (seed {s})", net, tr)
                    for k, (s, res) in enumerate(zip(training["seeds"], training["members"]))
                    for net, tr in res.items()]
        else:
            nets = [(LABELS[method], net, tr) for net, tr in training.items()]
        for label, net, tr in nets:
            rows.append([label, net.upper(),
                         str(tr.get("iterations", tr.get("epochs"))), tr.get("reason", "epochs"),
                         tr["rmse_lbf"] if "rmse_lbf" in tr else "",
                         tr["rmse_cbar"] * 100 if "rmse_cbar" in tr else "",
                         run.times[f"train_{method}"]])
    rep.table(["variant", "network", "iterations/epochs", "stop", "RMSE vs labels [lbf]",
               "RMSE vs labels [% cbar]", "variant wall [s]"], rows)
    rep.p(f"The ensemble's member 0 is the '{LABELS['lm']}' variant (trained once); the "
          "ensemble's wall time is that of its other members.")
    for method in ORDER:
        tt = run.results[method]["training_vs_truth"]
        rep.p(f"{LABELS[method]}: on the training set the RMSE against the truth is "
              f"{tt['weight_rmse_lbf']:.1f} lbf and {tt['xcg_rmse'] * 100:.3f} % cbar "
              "(injected label noise 200 lbf, 1.5 % cbar).")
    rep.img("figures/wb_error_maps.png", "Maximum absolute errors per Mach/altitude cell "
            f"({LABELS[HEADLINE]}, LM), the paper's Figs. 7 and 8")
    rep.img("figures/wb_error_histograms.png", "Error distributions: evaluation set (top) and "
            "training set against the injected noise (bottom), the paper's Figs. 5, 6 and 9")


def _report_neutral_point(rep, run):
    """Neutral points against the plant reference; the gamma term."""
    rep.h(1, "Neutral point on the evaluation set")
    rep.p("Reference: the plant's Cz and Cm_ref differentiated by central differences in "
          "alpha at constant Mach, altitude and elevator, leading-edge flap on its static "
          f"schedule, with a 1-deg step (as the paper) and a {SMALL_STEP_DEG}-deg step. "
          "Networks: the implicit Cz and Cm_ref, differentiated at constant Mach, elevator "
          "and gamma by 1-deg central differences and by automatic differentiation. Errors "
          "are against the 1-deg plant reference; the paper reports 5 % MAC for 99 % of "
          "its evaluation points.")
    rows = []
    names = {"xn_ref_small": f"plant, {SMALL_STEP_DEG}-deg step",
             "xn_nn_fd_1deg": "networks, 1-deg differences",
             "xn_nn_autodiff": "networks, autodiff"}
    for variant, st in run.np_results.items():
        for col, label in names.items():
            if col == "xn_ref_small" and variant != HEADLINE:
                continue
            rows.append([label if col == "xn_ref_small" else f"{LABELS[variant]}: {label}",
                         st[col]["within_5pct_mac"] * 100, st[col]["p99"] * 100,
                         st[col]["max"] * 100])
    rep.table(["estimate", "within 5 % MAC [%]", "p99 abs. error [% MAC]",
               "max abs. error [% MAC]"], rows)
    g = run.np_results[HEADLINE]["gamma_term_per_rad"]
    rep.p("The paper's eq. (17) gamma term, (1/Cz) dCm/dgamma, is the distance of the "
          "neutral point from the thrust axis (eq. A18): zero in this plant, whose thrust "
          f"acts along body x through the c.g. The trained {LABELS[HEADLINE]} gives "
          f"|(1/Cz) dCm/dgamma| of {g['p50']:.2g} per rad at the median and {g['p99']:.2g} "
          "at the 99th percentile, so the term is left out.")
    rep.img("figures/np_error_map.png", "Maximum neutral-point error per Mach/altitude cell "
            f"({LABELS[HEADLINE]}, 1-deg differences), the paper's Fig. 10")
    rep.img("figures/np_error_histogram.png", "Distribution of the neutral-point error, "
            "the paper's Fig. 11")


def _write_report(run):
    """``report.md`` and ``report.html`` (:class:`~sysid.report.Report`)."""
    rep = Report(f"Weight and balance identification ({run.preset} preset)")
    for section in (_report_errors, _report_ensemble, _report_in_flight, _report_training,
                    _report_neutral_point):
        section(rep, run)
    rep.write(run.out)


def _write_summary(run):
    """``summary.json`` (atomically); returns the summary."""
    results = run.results
    results["neutral_point"] = run.np_results
    results["in_flight"] = run.inflight
    results["in_flight_compat"] = run.inflight_compat
    train, evald = run.data["train"], run.data["evald"]
    summary = {"config": {"preset": run.preset, "seed": run.seed,
                          "ensemble_members": run.cfg["ensemble"],
                          "ensemble_seeds": list(run.models[HEADLINE].seeds)},
               "versions": versions(),
               "wall_times_s": run.times, "targets": TARGETS, "results": results,
               "data": {"training": dict(train.attrs), "evaluation": dict(evald.attrs)}}
    write_json(run.out / "summary.json", summary, indent=1, default=float)
    return summary


def run_wb(preset="quick", out="reports/weight_balance_quick", seed=0, quiet=True,
           command=None):
    """Generate the data, train (LM and Adam), evaluate and write the report folder.

    Parameters
    ----------
    preset : {'quick', 'paper'}
        :data:`WB_PRESETS`.
    out : str or path-like
        The report folder (created): ``report.md``, ``report.html``, ``figures/``,
        ``summary.json``.
    seed : int
        Run seed: training labels, networks (the ensemble's members from it) and the
        in-flight sensor draws.
    quiet : bool
        No stage lines on stderr.
    command : str, optional
        The command line quoted in the report (default: the ``python -m sysid.compare
        weight-balance`` call of ``preset`` and ``out``).

    Returns
    -------
    dict
        The summary (as ``summary.json``); ``wall_times_s`` holds each stage's wall
        time in seconds (:class:`~sysid.progress.StageTimer`).

    Raises
    ------
    CompareError
        ``preset`` is not one of :data:`WB_PRESETS`.
    """
    if preset not in WB_PRESETS:
        raise CompareError(f"unknown weight-balance preset {preset!r}; valid: "
                           f"{sorted(WB_PRESETS)}.")
    run = _Run(preset, WB_PRESETS[preset], Path(out), seed, not quiet, command)
    (run.out / "figures").mkdir(parents=True, exist_ok=True)
    _data_stage(run)
    _train_stage(run)
    _in_flight_stage(run)
    _error_figures(run)
    _neutral_point_stage(run)
    _write_report(run)
    return _write_summary(run)
