"""Weight-and-balance identification end to end: data, training, evaluation, report.

``python -m sysid.compare weight-balance --preset quick|paper`` runs it. The ``paper``
preset follows the paper's protocol on this aircraft (:func:`sysid.weight_balance.data.training_spec`,
:func:`sysid.weight_balance.data.evaluation_spec`); ``quick`` uses coarse grids. Both train the WNN
then the XNN by Levenberg–Marquardt (to the noise floor) and by Adam, and score them on
the noise-free evaluation trims. The paper's protocol is one WNN+XNN pair trained by LM
(:func:`sysid.weight_balance.models.fit_wb`); the mean of an ensemble of LM-trained pairs
(:func:`sysid.weight_balance.models.fit_wb_ensemble`, members from seeds derived from the
run seed) is this project's extension, not the paper's. Both are trained afresh at every
seed of the preset's ``seeds`` and the goal (:data:`GOAL`) is judged on the worst seed
(:func:`judge_goal`), a rule fixed before measuring; the other variants use the run seed
only. ``summary.json`` carries ``config["command"]`` and a ``provenance`` record
(:mod:`sysid.provenance`).
"""

import dataclasses
import time
from pathlib import Path

import numpy as np

from ..errors import CompareError
from ..io import write_json
from ..progress import StageTimer, say
from ..provenance import RunClock, command_line, provenance_line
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

__all__ = ["WB_PRESETS", "TARGETS", "GOAL", "GOAL_RULE", "LABELS", "PAPER_PROTOCOL",
           "EXTENSION", "judge_goal", "seed_rows", "goal_sentence", "run_wb"]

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
#: The paper's protocol: one WNN+XNN pair trained by LM to the noise floor (the paper
#: trains single networks). Its networks give the error and neutral-point figures.
PAPER_PROTOCOL = "lm"
#: This project's extension, not the paper's: the mean of an ensemble of LM-trained pairs
#: (it became the report's headline after the single network missed the goal; it is
#: labelled and judged as what it is).
EXTENSION = "lm_ensemble"
LABELS = {"lm": "WNN+XNN, LM, one network (paper's protocol)",
          "lm_ensemble": "WNN+XNN, LM, ensemble mean (project extension, not the paper's)",
          "adam": "WNN+XNN, Adam", "wxnn_lm": "one-part WXNN, LM",
          "lm_climb": "WNN+XNN, LM, + 10-deg climbs"}
#: The order of the variants in the report's tables (the paper's protocol first).
ORDER = (PAPER_PROTOCOL, EXTENSION, "adam", "wxnn_lm", "lm_climb")
#: The variants trained afresh at every seed of the preset's ``seeds``.
SEED_VARIANTS = (PAPER_PROTOCOL, EXTENSION)
#: The goal (issue 5, the paper's maxima scaled to this aircraft): maximum absolute error
#: on the evaluation set, weight in lbf, c.g. in fractions of cbar.
GOAL = {"weight_max_lbf": TARGETS["weight_max_lbf"], "xcg_max": TARGETS["xcg_max"]}
#: How the goal is judged, fixed before any measurement and printed in the report.
GOAL_RULE = ("the goal is met only if the worst run seed meets it: the largest maximum "
             "error over the seeds must be at most the limit, for the weight and for the "
             "c.g. alike; the mean over the seeds is shown but not judged, and no seed or "
             "row is chosen after measuring")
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
              "ensemble": 2, "seeds": (0, 1),
              "in_flight_sensors": ("flight_test_noise", "flight_test")},
    "paper": {"specs": lambda: (training_spec(), evaluation_spec()), "adam_epochs": 3000,
              "lm_iter": 300, "climb_n": 5, "ensemble": ENSEMBLE_MEMBERS, "seeds": (0, 1, 2),
              "in_flight_sensors": ("flight_test_noise", "flight_test",
                                    "flight_test_uncalibrated")},
}
#: Preset settings: ``specs`` (training and evaluation :class:`WBSpec`), ``adam_epochs``,
#: ``lm_iter`` (LM iteration limit), ``climb_n`` (weights and c.g. of the climb grid),
#: ``ensemble`` (members K), ``seeds`` (the run seeds of :data:`SEED_VARIANTS`, on whose
#: worst the goal is judged) and ``in_flight_sensors``.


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


#: Names of the error statistics in the report's sentences.
_STAT_NAMES = {"weight_p99_lbf": "weight p99", "weight_max_lbf": "weight max",
               "xcg_p99": "c.g. p99", "xcg_max": "c.g. max"}


def _fmt_stat(key, value):
    """An error statistic with its unit: lbf, or % cbar for a c.g. (a fraction of cbar)."""
    return f"{value * 100:.3f} % cbar" if "xcg" in key else f"{value:.1f} lbf"


def judge_goal(per_seed, goal=None):
    """Judge the goal on the worst of several run seeds (:data:`GOAL_RULE`).

    Parameters
    ----------
    per_seed : sequence of dict
        One entry per run seed, ``{"seed": int, "evaluation": stats}``; ``stats`` holds
        at least the keys of ``goal`` (absolute errors on the evaluation set: weight in
        lbf, c.g. in fractions of cbar).
    goal : dict, optional
        ``{statistic: limit}``, same units (default :data:`GOAL`: weight max 310 lbf,
        c.g. max 0.016 cbar).

    Returns
    -------
    dict
        ``met``: True only if, for every statistic, the worst seed is within its limit;
        ``rule``: :data:`GOAL_RULE`; ``seeds``; ``checks``: per statistic ``limit``,
        ``worst`` (the largest value over the seeds), ``worst_seed``, ``mean`` (shown,
        not judged) and ``met``.

    Raises
    ------
    CompareError
        ``per_seed`` is empty.
    """
    goal = GOAL if goal is None else goal
    if not per_seed:
        raise CompareError("judge_goal needs the errors of at least one run seed.")
    checks = {}
    for key, limit in goal.items():
        vals = [float(e["evaluation"][key]) for e in per_seed]
        k = int(np.argmax(vals))
        checks[key] = {"limit": float(limit), "worst": vals[k],
                       "worst_seed": per_seed[k]["seed"], "mean": float(np.mean(vals)),
                       "met": bool(vals[k] <= limit)}
    return {"met": all(c["met"] for c in checks.values()), "rule": GOAL_RULE,
            "seeds": [e["seed"] for e in per_seed], "checks": checks}


def seed_rows(per_seed, goal=None):
    """One variant over several run seeds: per-seed errors, mean, worst case, verdict.

    Parameters
    ----------
    per_seed : sequence of dict
        As :func:`judge_goal` (``stats`` with the keys of :data:`SPREAD_KEYS`).
    goal : dict, optional
        As :func:`judge_goal`.

    Returns
    -------
    dict
        ``seeds``, ``per_seed`` (as given), ``mean`` and ``worst`` (the largest value of
        each statistic of :data:`SPREAD_KEYS` over the seeds; the columns may come from
        different seeds), ``worst_seed`` (the seed of each) and ``goal``
        (:func:`judge_goal`).
    """
    per_seed = list(per_seed)
    goal_ = judge_goal(per_seed, goal)
    out = {"seeds": [e["seed"] for e in per_seed], "per_seed": per_seed, "mean": {},
           "worst": {}, "worst_seed": {}, "goal": goal_}
    for key in SPREAD_KEYS:
        vals = [float(e["evaluation"][key]) for e in per_seed]
        out["mean"][key] = float(np.mean(vals))
        out["worst"][key] = float(max(vals))
        out["worst_seed"][key] = per_seed[int(np.argmax(vals))]["seed"]
    return out


def goal_sentence(label, verdict):
    """The report's sentence of a :func:`judge_goal` verdict: ``"<label>: goal met ..."``
    or ``"<label>: goal missed ..."``, with the worst seed's numbers and the limits."""
    parts = []
    for key, c in verdict["checks"].items():
        rel = "<=" if c["met"] else ">"
        parts.append(f"{_STAT_NAMES.get(key, key)} {_fmt_stat(key, c['worst'])} at seed "
                     f"{c['worst_seed']} {rel} {_fmt_stat(key, c['limit'])} (mean over the "
                     f"seeds {_fmt_stat(key, c['mean'])})")
    seeds = ", ".join(str(s) for s in verdict["seeds"])
    state = "met" if verdict["met"] else "missed"
    return (f"{label}: goal {state} on the worst of run seeds {seeds}: "
            + "; ".join(parts) + ".")


@dataclasses.dataclass
class _Run:
    """One run of :func:`run_wb`: its settings, and what each stage adds.

    ``data``: ``train``, ``evald`` (evaluation), ``train_climb`` and ``climbd`` (climb
    evaluation) trims; ``models``, ``results`` and ``errors`` (evaluation and training
    errors of each variant) after the training; ``seed_results`` (:func:`seed_rows` of
    each of :data:`SEED_VARIANTS`) after the seeds stage; ``inflight`` and
    ``inflight_compat`` after the in-flight stage; ``np_results`` after the neutral
    points; ``provenance`` at the end. ``seeds`` are the preset's run seeds of
    :data:`SEED_VARIANTS`; ``clock`` started with the run.
    """

    preset: str
    cfg: dict
    out: Path
    seed: int
    show: bool
    command: str = None
    seeds: tuple = ()
    clock: RunClock = dataclasses.field(default_factory=RunClock)
    timer: StageTimer = dataclasses.field(default_factory=StageTimer)
    specs: tuple = None
    data: dict = None
    models: dict = dataclasses.field(default_factory=dict)
    results: dict = dataclasses.field(default_factory=dict)
    errors: dict = dataclasses.field(default_factory=dict)
    inflight: dict = None
    inflight_compat: dict = None
    np_results: dict = None
    seed_results: dict = None
    provenance: dict = None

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
    run.specs = (train_spec, eval_spec)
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


def _seeds_stage(run):
    """The paper's protocol and the extension at every run seed of ``run.seeds``, scored
    on the evaluation set, and the goal judged on the worst seed (:func:`seed_rows`).

    The run seed's networks are those of the training stage; every other seed ``s``
    draws its training labels with ``s`` and trains the single network (seed ``s``) and
    the ensemble's other members (seeds ``s + 1000 k``), in the stages
    ``seed<s>_training_data``, ``seed<s>_train_lm`` and ``seed<s>_train_lm_ensemble``;
    scoring them is stage ``seeds_evaluation``.
    """
    cfg, evald, timer, show = run.cfg, run.data["evald"], run.timer, run.show
    per = {m: [] for m in SEED_VARIANTS}
    for s in run.seeds:
        if s == run.seed:
            nets = {m: run.models[m] for m in SEED_VARIANTS}
            for m in SEED_VARIANTS:
                per[m].append({"seed": s, "evaluation": run.results[m]["evaluation"],
                               "training": nets[m].results})
            continue
        with timer.stage(f"seed{s}_training_data", f"seed {s}: generating the training "
                         "trims", show):
            train = wb_trims(run.specs[0], seed=s)
        with timer.stage(f"seed{s}_train_lm", f"seed {s}: training {LABELS['lm']}", show):
            single = fit_wb(train, method="lm", seed=s, max_iter=cfg["lm_iter"])
        with timer.stage(f"seed{s}_train_lm_ensemble", f"seed {s}: training the other "
                         f"{cfg['ensemble'] - 1} members of the ensemble", show):
            ens = _ensemble_from(single, train, cfg["ensemble"], s, method="lm",
                                 max_iter=cfg["lm_iter"])
        with timer.stage("seeds_evaluation", None, show):
            for m, nets in zip(SEED_VARIANTS, (single, ens)):
                per[m].append({"seed": s, "evaluation": _stats(*_errors(nets, evald)),
                               "training": nets.results})
    run.seed_results = {m: seed_rows(per[m]) for m in SEED_VARIANTS}
    for m in SEED_VARIANTS:
        say("  " + goal_sentence(m, run.seed_results[m]["goal"]), show)


def _in_flight_stage(run):
    """The in-flight records and estimates (stage ``in_flight``) and their figure."""
    with run.timer.stage("in_flight", "flying the in-flight records and estimating",
                         run.show):
        run.inflight, plots, run.inflight_compat = _inflight(
            run.models, run.seed, variants=(PAPER_PROTOCOL, EXTENSION, "lm_climb"),
            sensors=run.cfg["in_flight_sensors"])
    _inflight_figure(plots, run.out / "figures" / "wb_in_flight.png")


def _error_figures(run):
    """The paper protocol's error maps and histograms (run seed)."""
    train, evald = run.data["train"], run.data["evald"]
    ew, ex, tw, tx = run.errors[PAPER_PROTOCOL]
    noise = (train["weight_label_lbf"] - train["weight_lbf"]).to_numpy(), \
        (train["xcg_label"] - train["xcg"]).to_numpy()
    _maps(evald, ew, ex, run.out / "figures" / "wb_error_maps.png")
    _histograms((ew, ex), (tw, tx), noise, run.out / "figures" / "wb_error_histograms.png")


def _neutral_point_stage(run):
    """Neutral points on the evaluation set (stage ``neutral_points``) and figures."""
    evald, models = run.data["evald"], run.models
    with run.timer.stage("neutral_points", "neutral points", run.show):
        npd = neutral_points(models[PAPER_PROTOCOL], evald)
        run.np_results = {PAPER_PROTOCOL: _np_stats(npd),
                          EXTENSION: _np_stats(neutral_points(models[EXTENSION], evald)),
                          "wxnn_lm": _np_stats(neutral_points(models["wxnn_lm"], evald))}
    _np_figures(evald, npd, run.out / "figures" / "np_error_map.png",
                run.out / "figures" / "np_error_histogram.png")


def _regenerate(run):
    """The command that regenerates the report: the one given, else the CLI call."""
    return run.command or (f"python -m sysid.compare weight-balance --preset {run.preset} "
                           f"--out {run.out}" + (f" --seed {run.seed}" if run.seed else ""))


def _seed_list(seeds):
    return ", ".join(str(s) for s in seeds)


def _report_errors(rep, run):
    """Introduction, provenance, wall times, the goal over the run seeds, and the errors
    of every variant at the run seed."""
    train, evald, cfg, results = run.data["train"], run.data["evald"], run.cfg, run.results
    rep.p(f"Training set: {len(train)} trims ({train.attrs['conditions']} Mach/altitude "
          f"conditions, {train.attrs['failed']} of {train.attrs['requested']} grid points "
          "without a trim), label noise 200 lbf and 1.5 % cbar. Evaluation set: "
          f"{len(evald)} noise-free trims ({evald.attrs['conditions']} conditions). "
          "Networks: WNN and XNN, 7 tanh - 7 tanh - linear with fixed physics output "
          "layers, trained in sequence. The paper's protocol: one WNN+XNN pair trained by "
          "LM to the label-noise floor (the paper trains single networks). This project's "
          f"extension, not the paper's: the mean of an ensemble of {cfg['ensemble']} such "
          f"pairs (at the run seed {run.seed}: seeds {_seeds(run.models[EXTENSION])}, the "
          "number of members fixed in advance; member 0 is the single network). "
          "Regenerate with: " + _regenerate(run))
    rep.p(provenance_line(run.provenance))
    rep.p("Wall times (s): " + ", ".join(f"{k} {v:.1f}" for k, v in run.times.items()))
    _report_goal(rep, run)
    rows = []
    for method in ORDER:
        e = results[method]["evaluation"]
        rows.append([LABELS[method], e["weight_p99_lbf"], e["weight_max_lbf"],
                     e["xcg_p99"] * 100, e["xcg_max"] * 100])
    rows.append(["target (paper, scaled)", TARGETS["weight_p99_lbf"], TARGETS["weight_max_lbf"],
                 TARGETS["xcg_p99"] * 100, TARGETS["xcg_max"] * 100])
    rep.h(1, f"Errors on the evaluation set (run seed {run.seed})")
    rep.p(f"Every variant at the run seed {run.seed} only; the sections below (the "
          "ensemble's members, climbs, in flight, training, neutral point) use this seed "
          "as well. The goal is judged in the previous section, over the run seeds.")
    rep.table(["training", "weight p99 [lbf]", "weight max [lbf]", "c.g. p99 [% cbar]",
               "c.g. max [% cbar]"], rows)


def _report_goal(rep, run):
    """The paper's protocol and the extension over the run seeds; the goal verdicts."""
    seeds = _seed_list(run.seeds)
    rep.h(1, "The goal over run seeds: the paper's protocol and this project's extension")
    rep.p(f"Goal (the paper's maxima scaled to this aircraft): on the evaluation set a "
          f"maximum absolute error of at most {GOAL['weight_max_lbf']:.0f} lbf in weight "
          f"and {GOAL['xcg_max'] * 100:.1f} % cbar in c.g. Rule, fixed before measuring: "
          f"{GOAL_RULE}. Both rows are trained afresh at each of the run seeds {seeds} "
          "(the preset's `seeds`; a seed draws the training labels' noise and the initial "
          "weights). Only these two rows run at every seed; Adam, the one-part WXNN, the "
          "+ 10-deg climbs, the in-flight estimates and the neutral points use the run "
          f"seed {run.seed} only.")
    rows = []
    for m in SEED_VARIANTS:
        sr = run.seed_results[m]
        rows += [[f"{LABELS[m]}: seed {e['seed']}"] + _row(e["evaluation"])
                 for e in sr["per_seed"]]
        rows.append([f"{LABELS[m]}: mean over seeds {seeds}"] + _row(sr["mean"]))
        rows.append([f"{LABELS[m]}: worst seed (per column)"] + _row(sr["worst"]))
    rows.append(["goal (maxima)", "", GOAL["weight_max_lbf"], "", GOAL["xcg_max"] * 100])
    rep.table(["training", "weight p99 [lbf]", "weight max [lbf]", "c.g. p99 [% cbar]",
               "c.g. max [% cbar]"], rows)
    for m in SEED_VARIANTS:
        rep.p(goal_sentence(LABELS[m], run.seed_results[m]["goal"]))


def _report_ensemble(rep, run):
    """The ensemble and its members; the climb evaluation set."""
    ens, cfg, results = run.results[EXTENSION], run.cfg, run.results
    rep.h(2, "The ensemble (project extension) and its members")
    rep.p(f"{cfg['ensemble']} WNN+XNN pairs trained by LM on the same training set and "
          f"labels from the seeds {_seeds(run.models[EXTENSION])} (run seed + 1000 k; all "
          "randomness follows from the run seed, no member is selected). The ensemble "
          "averages the members' implicit Cz and Cm_ref and applies the fixed layers to the "
          "means: its weight is the mean of the members' weights, its c.g. "
          "xcg_ref + mean(Cm_ref) / mean(Cz). Evaluation set:")
    rows = [[f"member {k} (seed {m['seed']})"] + _row(m["evaluation"])
            for k, m in enumerate(ens["members"])]
    for agg in ("min", "mean", "max"):
        rows.append([f"members: {agg}"] + [ens["spread"]["evaluation"][k][agg]
                                          * (100 if "xcg" in k else 1) for k in SPREAD_KEYS])
    rows.append([LABELS[EXTENSION]] + _row(ens["evaluation"]))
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
    _report_seed_training(rep, run)
    for method in ORDER:
        tt = run.results[method]["training_vs_truth"]
        rep.p(f"{LABELS[method]}: on the training set the RMSE against the truth is "
              f"{tt['weight_rmse_lbf']:.1f} lbf and {tt['xcg_rmse'] * 100:.3f} % cbar "
              "(injected label noise 200 lbf, 1.5 % cbar).")
    rep.img("figures/wb_error_maps.png", "Maximum absolute errors per Mach/altitude cell "
            f"({LABELS[PAPER_PROTOCOL]}, run seed {run.seed}), the paper's Figs. 7 and 8")
    rep.img("figures/wb_error_histograms.png", "Error distributions: evaluation set (top) and "
            "training set against the injected noise (bottom), the paper's Figs. 5, 6 and 9")


def _stops(results):
    """``"WNN: noise_floor x3, max_iter x2; XNN: ..."`` of one network's or an
    ensemble's training results."""
    members = results.get("members", [results])
    out = []
    for net in ("wnn", "xnn"):
        reasons = [r[net].get("reason", "epochs") for r in members]
        out.append(f"{net.upper()}: " + ", ".join(f"{why} x{reasons.count(why)}"
                                                  for why in sorted(set(reasons))))
    return "; ".join(out)


def _report_seed_training(rep, run):
    """How the networks of the other run seeds stopped, and their wall times."""
    rows = []
    for m in SEED_VARIANTS:
        for e in run.seed_results[m]["per_seed"]:
            if e["seed"] == run.seed:
                continue
            rows.append([e["seed"], LABELS[m], _stops(e["training"]),
                         run.times.get(f"seed{e['seed']}_train_{m}", "")])
    if rows:
        rep.p("The two rows at the other run seeds (the goal section): how their LM "
              "trainings stopped (noise_floor: at the label-noise floor; max_iter: at the "
              f"{run.cfg['lm_iter']}-iteration limit). The ensemble's wall time is that of "
              "its members 1 and up.")
        rep.table(["run seed", "variant", "stops", "wall [s]"], rows)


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
            if col == "xn_ref_small" and variant != PAPER_PROTOCOL:
                continue
            rows.append([label if col == "xn_ref_small" else f"{LABELS[variant]}: {label}",
                         st[col]["within_5pct_mac"] * 100, st[col]["p99"] * 100,
                         st[col]["max"] * 100])
    rep.table(["estimate", "within 5 % MAC [%]", "p99 abs. error [% MAC]",
               "max abs. error [% MAC]"], rows)
    g = run.np_results[PAPER_PROTOCOL]["gamma_term_per_rad"]
    rep.p("The paper's eq. (17) gamma term, (1/Cz) dCm/dgamma, is the distance of the "
          "neutral point from the thrust axis (eq. A18): zero in this plant, whose thrust "
          f"acts along body x through the c.g. The trained {LABELS[PAPER_PROTOCOL]} gives "
          f"|(1/Cz) dCm/dgamma| of {g['p50']:.2g} per rad at the median and {g['p99']:.2g} "
          "at the 99th percentile, so the term is left out.")
    rep.img("figures/np_error_map.png", "Maximum neutral-point error per Mach/altitude cell "
            f"({LABELS[PAPER_PROTOCOL]}, 1-deg differences), the paper's Fig. 10")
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
    results["over_seeds"] = {"seeds": list(run.seeds), "goal": GOAL, "rule": GOAL_RULE,
                             **run.seed_results}
    summary = {"config": {"preset": run.preset, "seed": run.seed, "seeds": list(run.seeds),
                          "ensemble_members": run.cfg["ensemble"],
                          "ensemble_seeds": list(run.models[EXTENSION].seeds),
                          "command": run.provenance["command"]},
               "provenance": run.provenance,
               "versions": versions(),
               "wall_times_s": run.times, "targets": TARGETS, "results": results,
               "data": {"training": dict(train.attrs), "evaluation": dict(evald.attrs)}}
    write_json(run.out / "summary.json", summary, indent=1, default=float)
    return summary


def run_wb(preset="quick", out="reports/weight_balance_quick", seed=0, quiet=True,
           command=None, seeds=None):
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
        in-flight sensor draws of every section.
    quiet : bool
        No stage lines on stderr.
    command : str, optional
        The command that runs this (the CLI passes ``python -m sysid.compare
        weight-balance ...``): ``config["command"]``, ``provenance["command"]`` and the
        report's "Regenerate with" (default: this process' command line,
        :func:`sysid.provenance.command_line`; the report then quotes the ``python -m
        sysid.compare weight-balance`` call of ``preset``, ``out`` and ``seed``).
    seeds : sequence of int, optional
        The run seeds of the paper's protocol and the extension, on whose worst the goal
        is judged (default: the preset's ``seeds``; ``seed`` is reused where it is one).

    Returns
    -------
    dict
        The summary (as ``summary.json``); ``wall_times_s`` holds each stage's wall
        time in seconds (:class:`~sysid.progress.StageTimer`); ``provenance`` the run's
        record (:func:`sysid.provenance.provenance`); ``results["over_seeds"]`` the two
        rows per seed, their mean, worst case and goal verdict (:func:`seed_rows`).

    Raises
    ------
    CompareError
        ``preset`` is not one of :data:`WB_PRESETS`.
    """
    if preset not in WB_PRESETS:
        raise CompareError(f"unknown weight-balance preset {preset!r}; valid: "
                           f"{sorted(WB_PRESETS)}.")
    clock = RunClock()
    cfg = WB_PRESETS[preset]
    seeds = tuple(int(s) for s in (cfg["seeds"] if seeds is None else seeds))
    if not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise CompareError(f"the weight-balance seeds must be distinct integers >= 0, got "
                           f"{seeds!r}.")
    run = _Run(preset, cfg, Path(out), seed, not quiet, command, seeds, clock)
    (run.out / "figures").mkdir(parents=True, exist_ok=True)
    _data_stage(run)
    _train_stage(run)
    _seeds_stage(run)
    _in_flight_stage(run)
    _error_figures(run)
    _neutral_point_stage(run)
    # The record closes before the report is written: the report prints it.
    run.provenance = clock.provenance(command or command_line())
    _write_report(run)
    return _write_summary(run)
