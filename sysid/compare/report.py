"""Figures and the Markdown/HTML report of :mod:`sysid.compare.pipeline`.

Everything here is computed from the results of the run it is given. The thesis' printed
figures (:mod:`~sysid.compare.thesis_results`) appear only where the run followed the
thesis protocol (:func:`follows_thesis`: no
:func:`~sysid.compare.config.protocol_differences`); otherwise the report names what
differs and judges nothing against the thesis. Every ranking (:func:`ranking`) names a
winner only beyond the spread over seeds (:func:`beyond_spread`); one seed calls no
difference, and envelope cases are ranked only when there are at least two.
"""

from pathlib import Path

import numpy as np

from ..identification.datasets import COEFFICIENTS
from ..provenance import provenance_line
from ..report import Report, fmt, subplots
from .scores import beyond_spread
from .thesis_results import ENVELOPE_RESULTS, FEATURE_SET_RESULTS

__all__ = ["write_report", "plot_features", "plot_envelope", "plot_simulation",
           "plot_cv_curves", "pm", "beyond_spread", "ranking", "follows_thesis",
           "seed_role", "thesis_feature_index", "conclusion_features",
           "conclusion_envelope", "conclusion_baselines", "conclusion_simulation",
           "conclusion_part60", "part60_cells", "write_headline", "write_ensemble", "plot_derivatives",
           "write_derivatives",
           "diagnosis_lines", "thesis_inconsistencies", "REGIONS"]

#: Channels of the simulation figures: log column -> (label, factor to the plotted unit).
_PLOT_CHANNELS = {"alpha_rad": ("alpha [deg]", 180 / np.pi), "beta_rad": ("beta [deg]", 180 / np.pi),
                  "p_rps": ("p [deg/s]", 180 / np.pi), "q_rps": ("q [deg/s]", 180 / np.pi),
                  "r_rps": ("r [deg/s]", 180 / np.pi), "phi_rad": ("phi [deg]", 180 / np.pi),
                  "theta_rad": ("theta [deg]", 180 / np.pi), "vt_fps": ("V [ft/s]", 1.0)}
_SHORT = {"alpha_rad": "alpha", "beta_rad": "beta", "p_rps": "p", "q_rps": "q",
          "r_rps": "r", "phi_rad": "phi", "theta_rad": "theta", "vt_fps": "V"}

#: Validation regions of the envelope comparison, with their panel titles.
REGIONS = (("linear", "linear region"), ("nonlinear", "nonlinear region"),
           (None, "full envelope"))


def thesis_inconsistencies():
    """Thesis feature-set figures that contradict themselves: an MAE above the RMSE.

    Returns
    -------
    dict
        ``(coefficient, feature-set index) -> (loss, mae, rmse)`` for every printed
        pair with ``MAE > sqrt(loss)`` (an MAE can never exceed the RMSE).
    """
    out = {}
    for coef, by_idx in FEATURE_SET_RESULTS.items():
        for idx, (loss, mae) in by_idx.items():
            rmse = float(np.sqrt(loss))
            if mae > rmse:
                out[(coef, idx)] = (loss, mae, rmse)
    return out


def plot_features(specs, predictions, figdir):
    """One figure per coefficient: reconstructed coefficient and each model's prediction."""
    paths = []
    for coef in COEFFICIENTS:
        sp = [s for s in specs if s.kind == "features" and s.coefficient == coef]
        if not sp:
            continue
        target = COEFFICIENTS[coef][0]
        first = predictions[sp[0].key]
        points = list(dict.fromkeys(first["test_point"].astype(str)))
        fig, axes = subplots(len(points), 1, figsize=(9, 2.4 * len(points)), squeeze=False)
        for ax, tp in zip(axes[:, 0], points):
            ref = first[first["test_point"] == tp]
            ax.plot(ref["t_s"], ref[target], "k", lw=1.2, label="reconstructed (measured)")
            for s in sp:
                pr = predictions[s.key]
                pr = pr[pr["test_point"] == tp]
                ax.plot(pr["t_s"], pr["prediction"], lw=0.9, label=s.feature_set)
            reg = str(ref["region"].iloc[0])
            ax.set_title(f"{coef}: {tp} ({reg})", fontsize=9)
            ax.set_ylabel(coef)
        axes[0, 0].legend(fontsize=8)
        axes[-1, 0].set_xlabel("time [s]")
        fig.tight_layout()
        path = figdir / f"features_{coef}.png"
        fig.savefig(path, dpi=90)
        paths.append((coef, path))
    return paths


def _flight_status(fam, e):
    if not e["diverged"]:
        return f"{fam} flown to the end"
    if e["diverged_at_s"] is None:
        return f"{fam} failed ({e['reason']})"
    return f"{fam} diverged at {e['diverged_at_s']:.2f} s"


#: Smallest margin of a simulation panel around the logged range, in the plotted unit
#: (deg, deg/s, ft/s): a channel the manoeuvre leaves flat still gets a readable axis.
_MIN_MARGIN = 1.0


def _logged_limits(values):
    """y-limits of a simulation panel: the logged range widened by half its span (at
    least 5 % of its magnitude and :data:`_MIN_MARGIN`), so that a diverged flight
    cannot stretch the axis; ``None`` without a finite logged value."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if not v.size:
        return None
    lo, hi = float(v.min()), float(v.max())
    pad = max(0.5 * (hi - lo), 0.05 * max(abs(lo), abs(hi)), _MIN_MARGIN)
    return lo - pad, hi + pad


def _until_divergence(frame, entry):
    """The rows of a flown trace up to its divergence (all rows when it did not
    diverge), and the divergence time in the trace's clock (s) or None.

    ``entry`` is the flight's simulation result; its ``diverged_at_s`` counts from the
    trace's first sample (:func:`sysid.identification.simulation.fly_logs`)."""
    at = entry.get("diverged_at_s") if entry and entry.get("diverged") else None
    if at is None or frame.empty:
        return frame, None
    t_end = float(frame["t_s"].iloc[0]) + float(at)
    return frame[frame["t_s"] <= t_end + 1e-9], t_end


def plot_simulation(traces, simulation, figdir, decoupled=None):
    """One figure per validation manoeuvre: the logged flight and each family flown.

    Each panel's y-axis spans the logged range with a margin (:func:`_logged_limits`),
    so a diverged flight leaves the axis instead of flattening the others; a diverged
    flight is drawn up to its divergence time and marked there (``x``, at the axis edge
    when its value lies beyond it). The titles and captions name the decoupled flights
    only when ``traces`` hold some.

    Parameters
    ----------
    traces : pandas.DataFrame
        From :func:`sysid.compare.checks.run_checks` (``family`` is a model family or
        ``"logged"``; ``mode`` is ``free``, ``decoupled`` or ``logged``; ``t_s`` in s).
    simulation : dict
        ``results["simulation"]`` (family -> manoeuvre -> entry, free flights).
    figdir : pathlib.Path
        Folder of the PNG files (``simulation_<manoeuvre>.png``).
    decoupled : dict, optional
        ``results["simulation_decoupled"]``: cuts the decoupled traces at their
        divergence too (without it they are drawn whole, still inside the axis limits).

    Returns
    -------
    list of (str, Path, str)
        Manoeuvre, figure path, caption.
    """
    out = []
    families = list(simulation)
    by_mode = {"free": simulation, "decoupled": decoupled or {}}
    for tp in dict.fromkeys(traces["test_point"].astype(str)):
        sub = traces[traces["test_point"] == tp]
        modes = ("free", "decoupled") if (sub["mode"] == "decoupled").any() else ("free",)
        fig, axes = subplots(4, 2, figsize=(10, 8.5), squeeze=False)
        goal = simulation[families[0]][tp]["goal_channels"]
        logged = sub[sub["family"] == "logged"]
        band = _member_band(sub)
        for ax, (ch, (label, k)) in zip(axes.ravel(), _PLOT_CHANNELS.items()):
            ax.plot(logged["t_s"], logged[ch] * k, "k", lw=1.4, label="logged")
            lim = _logged_limits(logged[ch] * k)
            if band is not None:
                with np.errstate(all="ignore"):
                    ax.fill_between(band[0], band[1][ch] * k, band[2][ch] * k, color="C0",
                                    alpha=0.2, lw=0, label=f"ensemble members ({band[3]})")
            for n, fam in enumerate(families):
                for mode, style in zip(modes, ("-", "--")):
                    entry = by_mode[mode].get(fam, {}).get(tp)
                    if mode == "decoupled" and ch in (entry or simulation[fam][tp]).get(
                            "prescribed", []):
                        continue
                    f, t_end = _until_divergence(
                        sub[(sub["family"] == fam) & (sub["mode"] == mode)], entry)
                    if f.empty:
                        continue
                    y = f[ch].to_numpy(float) * k
                    cut = (f", diverged at {entry['diverged_at_s']:.2f} s"
                           if t_end is not None else "")
                    ax.plot(f["t_s"], y, style, color=f"C{n}", lw=0.9,
                            label=f"{fam} ({mode}){cut}")
                    ok = np.isfinite(y)
                    if t_end is not None and ok.any():
                        last = y[ok][-1]
                        ax.plot([t_end], [np.clip(last, *lim) if lim else last], "x",
                                color=f"C{n}", ms=7, mew=1.5)
            if lim:
                ax.set_ylim(*lim)
            ax.set_ylabel(label + (" *" if ch in goal else ""), fontsize=8)
        for ax in axes[-1]:
            ax.set_xlabel("time [s]")
        axes[0, 0].legend(fontsize=7, ncol=2)
        kind = simulation[families[0]][tp]["manoeuvre_type"]
        styles = "solid: free, dashed: decoupled" if len(modes) > 1 else "free flight"
        fig.suptitle(f"{tp} ({kind}): logged flight and the identified models flown "
                     f"({styles})", fontsize=10)
        fig.tight_layout()
        path = figdir / f"simulation_{tp}.png"
        fig.savefig(path, dpi=80)
        status = "; ".join(_flight_status(fam, simulation[fam][tp]) for fam in families)
        flown = ("free (solid) and decoupled (dashed)" if len(modes) > 1
                 else "free (all six degrees of freedom)")
        if band is not None:
            flown += (f"; the shaded band spans the {band[3]} ensemble members of the "
                      "headline models flown free (each ended at its divergence)")
        out.append((tp, path, f"{tp}: logged flight (black) and each identified model "
                              f"flown from the trimmed hold with the logged surfaces and "
                              f"thrust, {flown}; * marks the channels the manoeuvre "
                              "excites. Each axis spans the logged range with a margin; a "
                              "diverged flight ends at its divergence time (x). Free "
                              f"flight: {status}."))
    return out


def _member_band(sub):
    """``(t_s, low, high, n)`` over the deep-ensemble members flown free in one
    manoeuvre's traces (``family`` ``member_<k>``), or None without them; non-finite
    samples (a member that failed) are left out."""
    members = sub[sub["family"].astype(str).str.startswith("member_")]
    if members.empty:
        return None
    chans = list(_PLOT_CHANNELS)
    stack = []
    for _, g in members.groupby("family", sort=True):
        stack.append(g.sort_values("t_s")[chans].to_numpy(float))
    arr = np.stack(stack)                              # (members, T, channels)
    t = members[members["family"] == members["family"].iloc[0]].sort_values("t_s")["t_s"]
    with np.errstate(all="ignore"):
        lo, hi = np.nanmin(arr, axis=0), np.nanmax(arr, axis=0)
    return (t.to_numpy(float), dict(zip(chans, lo.T)), dict(zip(chans, hi.T)), len(stack))


#: Units of the derivatives' variables, for the axis labels.
_DERIVATIVE_UNITS = {"alpha_rad": "rad", "beta_rad": "rad", "elevator_deg": "deg",
                     "aileron_deg": "deg", "rudder_deg": "deg", "lef_deg": "deg",
                     "phat": "-", "qhat": "-", "rhat": "-"}


def plot_derivatives(curves, figdir, names=None):
    """Identified local derivatives against the plant's, over alpha, one figure per
    coefficient (:func:`sysid.compare.derivatives.derivative_errors`' curves).

    ``names``: the models drawn (default: the structured ones and the headline, else
    every model). Returns ``[(coefficient, path, caption)]``.
    """
    out = []
    for coef, c in curves.items():
        models = c["models"]
        drawn = names or [n for n in models if n == "headline" or "struct" in n] \
            or list(models)
        variables = list(c["truth"])
        fig, axes = subplots(1, len(variables), figsize=(3.1 * len(variables), 3.2),
                             squeeze=False)
        for ax, v in zip(axes[0], variables):
            ax.plot(c["alpha_deg"], c["truth"][v], ".", color="k", ms=2, label="plant")
            for i, n in enumerate(drawn):
                ax.plot(c["alpha_deg"], models[n][v], ".", color=f"C{i % 10}", ms=1.5,
                        alpha=0.6, label=n)
            ax.set_xlabel("alpha (deg)")
            ax.set_title(f"d{coef}/d {v} (per {_DERIVATIVE_UNITS.get(v, '-')})", fontsize=8)
        axes[0][0].legend(fontsize=7, markerscale=4)
        fig.tight_layout()
        path = Path(figdir) / f"derivatives_{coef}.png"
        fig.savefig(path, dpi=80)
        out.append((coef, path, f"{coef}: local derivatives on the validation manoeuvres, "
                                f"identified ({', '.join(drawn)}) and the plant's own "
                                "(black; central differences of the aerodynamic build-up)"))
    return out


def write_ensemble(rep, results, n_seeds):
    """The deep ensembles of the headline models: loss of the mean, and the members'
    spread against the error (first seed's per-manoeuvre spread, largest first)."""
    rep.h(1, "Deep ensembles of the headline models")
    rep.p("Each seed's headline, trained again as members from independent seeds; the "
          "prediction is their mean, sigma the members' sample s.d. Coverage: the share of "
          "validation samples whose truth (the true coefficient where the data carry it) "
          "lies within mean ± 2 sigma; Spearman: the rank correlation of sigma with the "
          "error of the mean. Mean over seeds (± s.d.).")
    rows = []
    for coef, e in results["ensemble"].items():
        per = [u["overall"] for u in e.get("uncertainty_per_seed", [e["uncertainty"]])]
        cov = [u["coverage"] for u in per]
        rho = [u["spearman"] for u in per]
        rows.append([coef, str(e["uncertainty"]["n_members"]),
                     pm(e["overall"]["mse"], e.get("overall_sd", {}).get("mse"), n_seeds),
                     pm(float(np.mean(cov)), float(np.std(cov, ddof=1)) if len(cov) > 1
                        else 0.0, n_seeds),
                     pm(float(np.nanmean(rho)), float(np.nanstd(rho, ddof=1))
                        if len(rho) > 1 else 0.0, n_seeds)])
    rep.table(["coefficient", "members", "loss of the mean", "coverage (±2 sigma)",
               "Spearman (sigma, |error|)"], rows)
    rep.h(2, "Spread per validation manoeuvre (first seed, largest first)")
    for coef, e in results["ensemble"].items():
        per = e["uncertainty"]["per_manoeuvre"]
        order = sorted(per, key=lambda tp: -per[tp]["mean_std"])
        rep.p(f"{coef}: " + "; ".join(
            f"{tp} sigma {fmt(per[tp]['mean_std'])}, RMSE {fmt(per[tp]['rmse'])}, "
            f"coverage {fmt(per[tp]['coverage'])}" for tp in order))


def write_derivatives(rep, out, errors, figures):
    """The derivatives section: RMS error of each model's local derivatives against the
    plant's, relative to the plant's RMS, and the figures."""
    rep.h(1, "Identified derivatives against the plant's")
    rep.p("Local derivatives dC/dv of each first-seed model at the validation states "
          "(central differences of its prediction) against the plant's own at the same "
          "states (central differences of the aerodynamic build-up; rows at the tables' "
          "edges left out). Each cell: RMS error / RMS of the plant's derivative.")
    for coef, by in errors.items():
        variables = list(next(iter(by.values())))
        rows = [[name] + [fmt(e[v]["rmse"] / e[v]["truth_rms"]) if e.get(v) and
                          e[v]["truth_rms"] > 0 else "-" for v in variables]
                for name, e in by.items()]
        rep.h(2, coef)
        rep.table(["model"] + variables, rows)
    for _, path, caption in figures or []:
        rep.img(Path(path).relative_to(out), caption)


def plot_cv_curves(records, figdir):
    """The grouped-CV curves that chose the epoch counts (one line each, best marked).

    Returns ``[(name, path, caption)]``.
    """
    fig, ax = subplots(1, 1, figsize=(8, 4.2))
    for i, (label, rec) in enumerate(records.items()):
        curve = np.asarray(rec["curve"], float)
        rel = curve / curve[int(rec["epochs"]) - 1]
        ax.plot(np.arange(1, curve.size + 1), rel, color=f"C{i % 10}", lw=1, label=label)
        ax.plot([rec["epochs"]], [1.0], "o", color=f"C{i % 10}", ms=4)
    ax.set_yscale("log")
    ax.set_xlabel("epoch")
    ax.set_ylabel("CV MSE / CV MSE at the chosen epoch")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    path = Path(figdir) / "epoch_choice_cv.png"
    fig.savefig(path, dpi=90)
    return [("cv", path, "Grouped-CV curves over the training manoeuvres (each relative "
             "to its value at the chosen epoch, dots)")]


def _region_mse(entry, region, part=""):
    """An envelope entry's mean MSE (``part=''``) or its s.d. over seeds (``'_sd'``) in
    ``region`` (None: the full envelope); NaN where the entry has none."""
    table = (entry.get(f"per_region{part}", {}).get(region, {}) if region
             else entry.get(f"overall{part}", {}))
    return float(table.get("mse", np.nan))


def plot_envelope(specs, results, predictions, figdir, with_thesis=False):
    """Loss bars per case and region, and the validation time histories per case.

    Only the regions that hold a validation manoeuvre get a panel; the tick labels are
    the case names as in the table; thesis squares only with ``with_thesis``. The bars
    are the means over the seeds, with error bars of one standard deviation when there
    are two seeds or more.

    Returns
    -------
    list of (str, pathlib.Path, str)
        ``(name, path, caption)`` of each figure.
    """
    env = [s for s in specs if s.kind == "envelope"]
    if not env:
        return []
    cases = [s.case for s in env]
    regions = [(rg, title) for rg, title in REGIONS
               if rg is None or any(rg in results["envelope"][c]["per_region"] for c in cases)]
    fig, axes = subplots(1, len(regions), figsize=(4.4 * len(regions), 3.8),
                             squeeze=False)
    drew_thesis = False
    n = len(results["envelope"][cases[0]].get("seeds", [0]))
    for ax, (region, title) in zip(axes[0], regions):
        vals = np.array([_region_mse(results["envelope"][c], region) for c in cases])
        sds = np.array([_region_mse(results["envelope"][c], region, "_sd") for c in cases])
        ax.set_title(f"Cm loss (MSE), {title}", fontsize=9)
        ax.bar(range(len(cases)), np.nan_to_num(vals), color="C0", label="this run",
               yerr=np.nan_to_num(sds) if n > 1 else None, capsize=3 if n > 1 else 0,
               error_kw={"ecolor": "k", "lw": 0.8})
        if with_thesis:
            thesis = np.array([ENVELOPE_RESULTS.get(c, {}).get(region or "full", (np.nan,))[0]
                               for c in cases], float)
            if np.isfinite(thesis).any():
                ax.plot(range(len(cases)), thesis, "rs", label="thesis")
                drew_thesis = True
        ax.set_xticks(range(len(cases)))
        ax.set_xticklabels(cases, rotation=30 if len(cases) > 3 else 0, ha="right"
                           if len(cases) > 3 else "center", fontsize=8)
        ax.set_xlabel("case")
        if (vals > 0).all():
            ax.set_yscale("log")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    bars = figdir / "envelope_losses.png"
    fig.savefig(bars, dpi=90)
    missing = [t for rg, t in REGIONS if (rg, t) not in regions]
    caption = ("Cm loss per case (bars: this run, "
               + (f"the mean over {n} seeds, error bars one standard deviation" if n > 1
                  else "one seed")
               + ("; squares: thesis" if drew_thesis else "") + ")"
               + (f"; no validation manoeuvre in the {', '.join(missing)}"
                  if missing else ""))
    out = [("bars", bars, caption)]
    first = predictions[env[0].key]
    points = list(dict.fromkeys(first["test_point"].astype(str)))
    fig, axes = subplots(len(env), len(points), figsize=(3.2 * len(points), 2.2 * len(env)),
                             squeeze=False)
    for i, s in enumerate(env):
        pr = predictions[s.key]
        for j, tp in enumerate(points):
            g = pr[pr["test_point"] == tp]
            ax = axes[i, j]
            ax.plot(g["t_s"], g["cm_ref"], "k", lw=1.1)
            ax.plot(g["t_s"], g["prediction"], "C1", lw=0.9)
            if i == 0:
                ax.set_title(f"{tp} ({g['region'].iloc[0]})", fontsize=8)
            if j == 0:
                ax.set_ylabel(s.case, fontsize=8)
    fig.tight_layout()
    hist = figdir / "envelope_time_histories.png"
    fig.savefig(hist, dpi=80)
    out.append(("histories", hist, "Cm time histories of the validation flights (black: "
                "reconstructed, orange: model), one row per case"))
    return out


def pm(mean, sd, n):
    """``'mean ± sd'`` for a table (``fmt`` of the mean alone for one seed)."""
    return fmt(mean) if n < 2 else f"{fmt(mean)} ± {fmt(sd)}"


def ranking(stat, n, what="validation loss"):
    """One sentence on the lowest of several losses; a winner only beyond the spread.

    The lowest mean is ranked first only when it is lower beyond the spread
    (:func:`beyond_spread`) than every other entry; the entries within its spread are
    named as tied with it. With one seed the spread is unknown and no difference is
    called.

    Parameters
    ----------
    stat : dict
        Name -> ``(mean, s.d.)`` of a loss over the seeds (s.d. 0 for one seed), at
        least two entries.
    n : int
        Number of seeds the means are taken over.
    what : str
        What is ranked, e.g. ``'validation loss'``.

    Returns
    -------
    str
        The sentence, without a leading label; ratios are each mean over the lowest.
    """
    best = min(stat, key=lambda k: stat[k][0])
    low = stat[best][0]

    def times(k):
        return f"{stat[k][0] / low:.2g}x" if low > 0 else "-"

    others = [k for k in stat if k != best]
    if n < 2:
        return (f"{best} has the lowest {what} ("
                + ", ".join(f"{k} {times(k)}" for k in others)
                + "); one seed, so the spread is unknown and no difference is called.")
    beyond = [k for k in others if beyond_spread(stat[best], stat[k])]
    tied = [k for k in others if k not in beyond]
    named = ", ".join(f"{k} ({times(k)})" for k in beyond)
    if not tied:
        return (f"{best} has the lowest mean {what} over {n} seeds, lower beyond the "
                f"spread than {named}, so it is ranked first.")
    line = (f"{best} has the lowest mean {what} over {n} seeds but is within the spread "
            "of " + ", ".join(f"{k} ({times(k)})" for k in tied) + ", so they are tied "
            "within the spread and no winner is named")
    if beyond:
        line += f"; {best} is lower beyond the spread than {named}"
    return line + "."


def conclusion_features(results):
    """Per coefficient: the feature sets ranked by mean validation loss (:func:`ranking`:
    a difference is called only beyond the spread over seeds)."""
    lines = []
    for coef, by_fs in results["features"].items():
        if len(by_fs) < 2:
            continue
        stat = {fs: (e["overall"]["mse"], e.get("overall_sd", {}).get("mse", 0.0))
                for fs, e in by_fs.items()}
        n = len(next(iter(by_fs.values())).get("seeds", [0]))
        lines.append(f"{coef}: " + ranking(stat, n))
    return lines


def conclusion_baselines(verdicts):
    """Per coefficient: the network against the best classical model (validation loss).

    The checks fit and fly the first seed's models only, so this is a one-seed
    :func:`ranking`: the losses are stated and no difference is called.
    """
    lines = []
    for coef, v in verdicts.items():
        best = v["best_classical"]
        stat = {"network": (v["network_loss"], 0.0), best: (v["best_classical_loss"], 0.0)}
        lines.append(f"{coef}: the network (loss {v['network_loss']:.3g}) against the best "
                     f"classical model, {best} ({v['best_classical_loss']:.3g}), on the "
                     "first seed: " + ranking(stat, 1))
    return lines


def conclusion_simulation(simulation, goal):
    """Per family: how many validation manoeuvres it flies within the Theil U goal."""
    lines = []
    for fam, by_tp in simulation.items():
        n = len(by_tp)
        met = [tp for tp, e in by_tp.items() if e["goal_met"]]
        div = [f"{tp} (at {e['diverged_at_s']:.2f} s: {e['reason']})" if e["diverged_at_s"]
               is not None else f"{tp} ({e['reason']})"
               for tp, e in by_tp.items() if e["diverged"]]
        miss = []
        for tp, e in by_tp.items():
            if e["goal_met"] or e["diverged"]:
                continue
            bad = [f"{_SHORT[ch]} {e[ch]['theil_u']:.2g}" for ch in e["goal_channels"]
                   if e[ch]["theil_u"] is None or e[ch]["theil_u"] > goal]
            miss.append(f"{tp} ({', '.join(bad)})")
        line = (f"{fam}: {len(met)} of {n} validation manoeuvres flown with Theil U <= "
                f"{goal:g} on every excited channel.")
        if miss:
            line += " Missed: " + "; ".join(miss) + "."
        if div:
            line += " Diverged: " + "; ".join(div) + "."
        lines.append(line)
    return lines


def part60_cells(entry):
    """``(status, detail)`` of a flight's Part 60 checks: ``'met'``/``'missed'`` and
    each tolerance's worst excursion against it (``'pitch angle 0.8/1.5 deg'``), the
    items of one "or" group joined by "or"."""
    checks = entry.get("part60") or []
    if not checks:
        return "-", "no test for this manoeuvre type"
    parts = []
    for c in checks:
        if "error" in c:
            parts.append(f"{c['test'].replace('_', ' ')}: {c['error']}")
            continue
        for group in c["groups"]:
            parts.append(" or ".join(
                f"{i['quantity']} {fmt(abs(i['worst']))}/{fmt(i['tolerance'])} {i['unit']}"
                + ("" if i["met"] else " (out)") for i in group))
    return ("met" if entry.get("part60_met") else "missed"), "; ".join(parts)


def conclusion_part60(simulation, goal):
    """Per family: the free flights within the Part 60 tolerances, and within them and
    the Theil U goal together (the proof of match)."""
    lines = []
    for fam, by_tp in simulation.items():
        tested = {tp: e for tp, e in by_tp.items() if "part60_met" in e}
        if not tested:
            continue
        n60 = sum(bool(e["part60_met"]) for e in tested.values())
        both = [tp for tp, e in tested.items() if e["proof_met"]]
        lines.append(f"{fam}: {n60} of {len(tested)} validation manoeuvres within the "
                     f"Part 60 tolerances; {len(both)} within them and Theil U <= {goal:g} "
                     "together" + (f" ({', '.join(both)})." if both else "."))
    return lines


def conclusion_envelope(results):
    """The cases ranked by loss in the full envelope and in each region with two cases or
    more (:func:`ranking`: a difference only beyond the spread over seeds); nothing is
    ranked with fewer than 2 cases."""
    env = results["envelope"]
    if len(env) < 2:
        return [f"Only {len(env)} case was trained, so no case is ranked."] if env else []
    n = len(next(iter(env.values())).get("seeds", [0]))
    stat = {c: (_region_mse(e, None), _region_mse(e, None, "_sd")) for c, e in env.items()}
    out = ["Full envelope: " + ranking(stat, n, "loss")]
    for rg in ("linear", "nonlinear"):
        have = {c: (_region_mse(e, rg), _region_mse(e, rg, "_sd"))
                for c, e in env.items() if rg in e["per_region"]}
        if len(have) >= 2:
            out.append(f"{rg.capitalize()} region: " + ranking(have, n, "loss"))
    return out


def _stopping(train, cfg=None):
    if cfg and str(cfg.get("epoch_choice", "")).startswith("from "):
        return ("on all training manoeuvres (no hold-out, no early stopping) for the epoch "
                f"counts chosen by the run in {cfg['epoch_choice'][5:]} (the 'epochs' "
                "column)")
    if cfg and cfg.get("cv"):
        return ("on all training manoeuvres (no hold-out, no early stopping) for the epoch "
                "count chosen by grouped cross-validation (below)")
    if train.get("validation_fraction", 0.2) <= 0:
        return (f"{train['epochs']} epochs on all training manoeuvres (no hold-out, no early "
                "stopping)")
    return (f"up to {train['epochs']} epochs (early stopping on "
            f"{train.get('validation_fraction', 0.2):.0%} of the training manoeuvres, "
            f"patience {train['patience']})")


def follows_thesis(cfg):
    """True when a run's ``config`` record follows the thesis protocol: labelled
    ``'thesis'`` with no :func:`~sysid.compare.config.protocol_differences`. Only then
    are the thesis' printed figures quoted and judged against."""
    return cfg["protocol"] == "thesis" and not cfg.get("protocol_differences")


def _differences(cfg):
    diffs = cfg.get("protocol_differences") or []
    return (" It differs from the thesis protocol in: " + "; ".join(diffs) + "."
            if diffs else "")


def _protocol_note(cfg):
    if follows_thesis(cfg):
        return ("Protocol: the thesis protocol (every protocol setting is the thesis "
                f"preset's: its campaign and its validation manoeuvres, {cfg['sensors']} "
                "sensors, training on all training manoeuvres); the thesis' printed "
                "figures are quoted beside this run's.")
    if cfg["protocol"] == "campaign file":
        return (f"Protocol: the campaign file {cfg.get('campaign_file')} (campaign "
                f"{cfg['campaign']}: {cfg['campaign_counts']}), not the thesis protocol, "
                "so the thesis' figures are not quoted and nothing is judged against "
                "them." + _differences(cfg))
    if cfg["preset"] == "thesis":
        return ("Protocol: the thesis preset, modified, so not the thesis protocol: the "
                "thesis' figures are not quoted and nothing is judged against them."
                + _differences(cfg))
    return (f"Protocol: reduced ({cfg['campaign']} campaign: {cfg['campaign_counts']}). "
            "This is a short check of the pipeline, not the thesis' protocol, so the "
            "thesis' figures are not quoted: compare them only with "
            "`python -m sysid.compare all --preset thesis`." + _differences(cfg))


def seed_role(cfg):
    """What a seed changes in a run, for the report: the sensor errors only where the
    sensor preset draws any (``ideal`` draws none, so every seed flies the same data);
    always the networks' initial weights and the order of their training rows
    (:mod:`sysid.identification.stacked`); the stepwise selection's folds with ``sel``."""
    from ..flighttest.sensors import sensor_preset

    sp = sensor_preset(cfg["sensors"])
    drawn = [w for w, d in (("noise", sp.noise), ("biases", sp.bias),
                            ("scale factors", sp.scale)) if d]
    sel = "sel" in cfg.get("feature_sets", ())
    nets = ("the networks' initial weights" + (", " if sel else " and ")
            + "the order of their training rows"
            + (" and the stepwise selection's folds" if sel else ""))
    if drawn:
        return f"each seed draws the sensor errors ({', '.join(drawn)}) and {nets}"
    return (f"{cfg['sensors']} sensors draw no error, so every seed flies the same data; "
            f"a seed draws {nets}")


def write_report(out, cfg, results, figures, timings, specs, cached, provenance=None):
    """Write ``report.md`` and ``report.html`` into ``out``; returns the Markdown path.

    ``provenance``: the run's record (:func:`sysid.provenance.provenance`), printed as one
    line under the configuration."""
    thesis = follows_thesis(cfg)
    net = cfg["network"]
    rep = Report(f"f16-sysid comparison report ({cfg['preset']} preset)")
    rep.p(_protocol_note(cfg))
    seeds = cfg.get("seeds", [cfg["seed"]])
    rep.p(f"Configuration: comparison {cfg['comparison']}, campaign {cfg.get('campaign')}"
          + (f" (file {cfg['campaign_file']})" if cfg.get("campaign_file") else "")
          + (f", plant {cfg['plant']}" if cfg.get("plant", "f16") != "f16"
             else f", fidelity {cfg['fidelity']}")
          + f", sensors {cfg['sensors']}, "
          f"seed{'s' if len(seeds) > 1 else ''} {', '.join(map(str, seeds))}, differentiator "
          f"{cfg['differentiator']}, network {net}"
          + (f" (from {cfg['network_file']})" if cfg.get("network_file") else "")
          + f", Adam {cfg['training'].get('learning_rate', 1e-3):g}, MSE, "
          f"{_stopping(cfg['training'], cfg)}, batch {cfg['training']['batch_size']}, "
          f"training engine {cfg.get('engine', 'local')}. "
          f"{len(specs)} models, {cached} from the cache. Regenerate with: {cfg['command']}")
    rep.p(provenance_line(provenance))
    rep.p("Wall times (s): " + ", ".join(f"{k} {v:.1f}" for k, v in timings.items()))
    if results.get("compat"):
        from .reconstruction import write_compat
        write_compat(rep, results["compat"])
    if results["features"]:
        _write_features(rep, out, cfg, results, figures)
    if results.get("headline"):
        write_headline(rep, results, len(seeds))
    if results.get("ensemble"):
        write_ensemble(rep, results, len(seeds))
    if results.get("derivatives"):
        write_derivatives(rep, out, results["derivatives"], figures.get("derivatives"))
    if results.get("baselines"):
        _write_checks(rep, out, cfg, results, figures)
    if results["envelope"]:
        rep.h(1, "Envelope coverage (thesis chapter 6)")
        cases = list(results["envelope"])
        rep.p(f"Cm models with feature set {cfg['envelope_feature_set']}, trained on each "
              f"of {len(cases)} case(s), scored on the validation short-period manoeuvres "
              "by region" + ("; thesis Tables 6.1-6.6 beside." if thesis else "."))
        n = len(cfg.get("seeds", [0]))
        rows = []
        for case, e in results["envelope"].items():
            th = ENVELOPE_RESULTS.get(case, {})
            row = [case, str(e["n_train_samples"]), str(e["epochs_run"])]
            for rg in ("linear", "nonlinear"):
                m = e["per_region"].get(rg, {})
                msd = e.get("per_region_sd", {}).get(rg, {})
                row += [pm(m.get("mse"), msd.get("mse"), n) if m else "-", m.get("mae")] + (
                    [th.get(rg, (None,))[0]] if thesis else [])
            row += [pm(e["overall"]["mse"], e.get("overall_sd", {}).get("mse"), n),
                    e["overall"]["mae"]] + ([th.get("full", (None,))[0]] if thesis else [])
            vt = e.get("vs_truth")
            row += [pm(vt["mse"], e.get("vs_truth_sd", {}).get("mse"), n) if vt else "-"]
            rows.append(row)
        if n > 1:
            rep.p(f"Losses are the mean ± standard deviation over {n} seeds; 'epochs' is the "
                  "count each case trained (grouped CV over its own training manoeuvres "
                  "when the preset chooses it).")
        header = ["case", "train samples", "epochs"]
        for name in ("linear", "nonlinear", "full"):
            header += [f"{name} loss", f"{name} MAE"] + (["thesis"] if thesis else [])
        rep.table(header + ["full loss vs truth"], rows)
        rep.h(2, "Conclusion (computed from the numbers above)")
        for line in conclusion_envelope(results):
            rep.p(line)
        for _, path, caption in figures.get("envelope", []):
            rep.img(Path(path).relative_to(out), caption)
    return rep.write(out)


def thesis_feature_index(fs_name):
    """1 or 2 for the thesis' feature sets (``long_fs1``...), else None."""
    for idx in (1, 2):
        if fs_name.endswith(f"_fs{idx}"):
            return idx
    return None


def write_headline(rep, results, n_seeds):
    """The headline models: the choice by grouped CV and their validation losses."""
    choice = results["headline_choice"]
    rep.h(1, "Headline models (chosen by grouped CV on the training manoeuvres)")
    rep.p("One model per coefficient, chosen without the validation manoeuvres: every "
          "candidate feature-set choice (struct: the structured network; struct_decay and "
          "struct_relu: the same network trained at batch 256 with the learning rate "
          "decaying 5 % an epoch, with tanh or ReLU), on the coefficient's own manoeuvre types (per_type) and on every training manoeuvre "
          "(global), draws a grouped cross-validation curve over the first seed's "
          "training manoeuvres"
          + ("; every candidate is scored on the held-out manoeuvres of every type, "
             "whatever it trains on (the column 'scored on')"
             if all(r.get("scored_on") == "global" for c in choice.values()
                    for r in c["candidates"].values()) else
             ", each scored on the held-out manoeuvres of its own training data "
             "(the column 'scored on')")
          + "; the lowest cross-validated loss is the headline, trained "
          "for its curve's best epoch on every seed and scored on the validation "
          "manoeuvres (mean over seeds, ± the sample s.d.).")
    rows = []
    for coef, e in results["headline"].items():
        c = choice[coef]
        vt = e.get("vs_truth")
        rows.append([coef, e["family"], c["feature_set"], c["training_data"],
                     str(c["epochs"]), c["cv_mse"],
                     pm(e["overall"]["mse"], e.get("overall_sd", {}).get("mse"), n_seeds),
                     pm(vt["mse"], e.get("vs_truth_sd", {}).get("mse"), n_seeds) if vt
                     else "-"])
    rep.table(["coefficient", "family", "feature set", "training data", "epochs",
               "CV loss", "validation loss", "vs truth"], rows)
    rows = [[coef, cand + (" (chosen)" if cand == f"{c['choice']} {c['training_data']}"
                           else ""), r.get("scored_on", cand.split(" ")[-1]), r["cv_mse"],
             str(r["epochs"])]
            for coef, c in choice.items() for cand, r in c["candidates"].items()]
    rep.h(2, "The candidates' cross-validated losses")
    rep.table(["coefficient", "candidate (choice, training data)", "scored on", "CV loss",
               "best epoch"], rows)


def _write_features(rep, out, cfg, results, figures):
    """The feature-set section: mean ± s.d. over seeds, truth, thesis, selection, diagnosis."""
    thesis = follows_thesis(cfg)
    seeds = cfg.get("seeds", [cfg.get("seed", 0)])
    n = len(seeds)
    rep.h(1, "Feature sets (thesis chapter 5)")
    rep.p("Each model scored on the validation manoeuvres of its coefficient: loss (MSE) "
          "against the reconstructed coefficient (what the thesis scores) and against the "
          "simulator's true coefficient, "
          + (f"mean ± standard deviation over {n} seeds ({', '.join(map(str, seeds))}; "
             f"{seed_role(cfg)})" if n > 1 else f"one seed ({seeds[0]})")
          + ". 'floor' is the loss of the reconstructed coefficient itself against the "
          "truth: what a model that learnt the true coefficient exactly would score against "
          "the reconstructed one. Feature sets: the thesis' fs1/fs2 (Tables 5.1/5.2), the "
          "physics-informed `phys` sets and the stepwise-selected `sel_*` sets."
          + (" Thesis: its printed loss and MAE (sections 5.3.1.1-5.3.2.3); 'ratio' is "
             "the mean loss over the thesis' loss." if thesis else ""))
    rows = []
    for coef, by_fs in results["features"].items():
        for fs_name, e in by_fs.items():
            o, sd = e["overall"], e.get("overall_sd", {})
            vt, vts = e.get("vs_truth"), e.get("vs_truth_sd", {})
            floor = e.get("target_vs_truth")
            row = [coef, fs_name, str(len(e["features"])) if "features" in e else "-", pm(o["mse"], sd.get("mse"), n),
                   pm(o["mae"], sd.get("mae"), n),
                   pm(vt["mse"], vts.get("mse"), n) if vt else "-",
                   floor["mse"] if floor else None, str(e["epochs_run"])]
            if thesis:
                idx = thesis_feature_index(fs_name)
                th = FEATURE_SET_RESULTS.get(coef, {}).get(idx, (None, None))
                best = FEATURE_SET_RESULTS.get(coef, {})
                th_best = min(v[0] for v in best.values()) if best else None
                flag = " (!)" if (coef, idx) in thesis_inconsistencies() else ""
                row += [th[0], fmt(th[1]) + flag,
                        fmt(o["mse"] / th_best) + "x" if th_best else "-"]
            rows.append(row)
    header = ["coefficient", "feature set", "inputs", "loss (MSE)", "MAE",
              "loss vs truth", "floor", "epochs"]
    if thesis:
        header += ["thesis loss", "thesis MAE", "ratio to the thesis' best"]
    rep.table(header, rows)
    if thesis:
        for (coef, idx), (loss, mae, rmse) in sorted(thesis_inconsistencies().items()):
            rep.p(f"(!) The thesis prints {coef} feature-set-{idx} MAE {mae:.4g} beside "
                  f"its loss {loss:.4g}: an MAE cannot exceed the RMSE, here "
                  f"sqrt({loss:.4g}) = {rmse:.2g}, so the printed MAE is inconsistent "
                  "(probably a typo; it is quoted as printed).")
        goal_lines = []
        for coef, by_fs in results["features"].items():
            best = min(by_fs, key=lambda f: by_fs[f]["overall"]["mse"])
            th = FEATURE_SET_RESULTS.get(coef)
            if not th:
                continue
            th_best = min(v[0] for v in th.values())
            e = by_fs[best]
            floor = (e.get("target_vs_truth") or {}).get("mse")
            met = e["overall"]["mse"] <= th_best
            per = {tp: m["mse"] for tp, m in e["per_manoeuvre"].items()}
            worst = max(per, key=per.get)
            rest = [v for tp, v in per.items() if tp != worst]
            goal_lines.append(
                f"{coef}: the set with the lowest mean loss, {best}, "
                f"{fmt(e['overall']['mse'])} against the "
                f"thesis' best {fmt(th_best)}: {'met' if met else 'not met'} "
                f"({e['overall']['mse'] / th_best:.2g}x)"
                + (f"; the reconstruction floor is {fmt(floor)} "
                   f"({floor / th_best:.2g}x the thesis' loss)" if floor else "")
                + (f"; its worst validation manoeuvre, {worst}, has loss {fmt(per[worst])}, "
                   f"the other {len(rest)} {fmt(float(np.mean(rest)))} on average "
                   f"({float(np.mean(rest)) / th_best:.2g}x the thesis' loss)"
                   if rest else "") + ".")
        rep.h(2, "Against the thesis' losses (computed from the table above)")
        for line in goal_lines:
            rep.p(line)
    rep.h(2, "Conclusion (computed from the numbers above)")
    for line in conclusion_features(results):
        rep.p(line)
    if results.get("beside"):
        _write_beside(rep, cfg, results)
    if results.get("epoch_choice"):
        rep.h(2, "Epoch counts by grouped cross-validation")
        rep.p(f"Every model trains on all of its training manoeuvres (no hold-out, no early "
              f"stopping) for an epoch count chosen by {cfg.get('epoch_choice')} over the "
              f"training manoeuvres of the first seed (whole manoeuvres per fold; up to "
              f"{cfg['cv']['max_epochs']} epochs, a curve ends {cfg['cv']['patience']} epochs "
              "after its best). A coefficient's count is chosen on its physics-informed set "
              "and used by all its feature sets. The validation manoeuvres choose "
              "nothing.")
        rows = []
        for label, rec in results["epoch_choice"].items():
            c = np.asarray(rec["curve"], float)
            half = c[max(int(rec["epochs"]) // 2 - 1, 0)]
            rows.append([label, rec["feature_set"], str(rec["epochs"]),
                         str(rec.get("epochs_used", rec["epochs"])), str(c.size),
                         rec["cv_mse"], half / rec["cv_mse"], c[-1] / rec["cv_mse"]])
        rep.table(["model", "CV set", "CV best epoch", "epochs trained", "curve length",
                   "CV MSE", "CV MSE at half / at best", "at the end / at best"], rows)
        if any(k.startswith("envelope") for k in results["epoch_choice"]):
            rep.p("Envelope cases train as many gradient steps as the full-envelope Cm "
                  "model (its CV-chosen epochs times its batches per epoch): a case's own "
                  "curve holds out one of a few corner manoeuvres at a time, so it scores "
                  "extrapolation to a corner rather than the interpolation the case is "
                  "judged on, and its best epoch (shown) is no training length to use.")
        for _, path, caption in figures.get("epoch_choice", []):
            rep.img(Path(path).relative_to(out), caption)
    if results.get("selection"):
        _write_selection(rep, results["selection"])
    rep.h(2, "Per validation manoeuvre")
    rep.p("Loss of each model on each validation manoeuvre" + (" (mean over seeds)" if n > 1
                                                              else "")
          + ", against the reconstructed coefficient and against the truth.")
    rows = []
    for coef, by_fs in results["features"].items():
        for fs_name, e in by_fs.items():
            for tp, m in e["per_manoeuvre"].items():
                vt = e.get("per_manoeuvre_vs_truth", {}).get(tp)
                rows.append([coef, fs_name, tp, m["mse"], m["mae"], m["nrmse"],
                             vt["mse"] if vt else None])
    rep.table(["coefficient", "feature set", "manoeuvre", "loss", "MAE", "NRMSE",
               "loss vs truth"], rows)
    if results.get("diagnosis"):
        _write_coverage(rep, out, results["diagnosis"], figures)
    for coef, path in figures.get("features", []):
        rep.img(Path(path).relative_to(out), f"{coef}: reconstructed coefficient and "
                                             "each feature set's prediction (first seed)")


def _write_beside(rep, cfg, results):
    var = results["beside"]
    vc = var["config"]
    vn = len(vc.get("seeds") or [0])
    n = len(cfg.get("seeds", [0]))
    rep.h(2, f"Variant: {vc.get('sensors')} sensors")
    rep.p(f"The same models from the run in {var['path']} ({vc.get('preset')} preset, "
          f"campaign {vc.get('campaign')}, {vc.get('sensors')} sensors, seeds "
          f"{', '.join(map(str, vc.get('seeds') or []))}; regenerated by: "
          f"{vc.get('command')}), beside this run's ({cfg['sensors']} sensors). Losses "
          "against the reconstructed coefficient and against the truth.")
    rows = []
    for coef, by_fs in results["features"].items():
        for fs, e in by_fs.items():
            v = var["features"].get(coef, {}).get(fs)
            if v is None:
                continue
            vt = v.get("vs_truth")
            rows.append([coef, fs, pm(e["overall"]["mse"], e.get("overall_sd", {}).get("mse"),
                                      n),
                         pm(v["overall"]["mse"], v.get("overall_sd", {}).get("mse"), vn),
                         pm(vt["mse"], v.get("vs_truth_sd", {}).get("mse"), vn) if vt
                         else "-", v["overall"]["mse"] / e["overall"]["mse"]])
    rep.table(["coefficient", "feature set", f"loss, {cfg['sensors']}",
               f"loss, {vc.get('sensors')}", f"loss vs truth, {vc.get('sensors')}",
               "ratio"], rows)


def _write_selection(rep, selection):
    rep.h(2, "Stepwise feature selection")
    rep.p("Forward stepwise selection over a candidate library (which includes Mach, "
          "altitude and the dimensional rates, on which this aircraft's aerodynamics do "
          "not depend), scored by leave-manoeuvres-out cross-validation on the training "
          "manoeuvres only, with least squares as the fast proxy for the network. A step "
          "adds the candidate that lowers the CV MSE most; selection stops when the best "
          "relative improvement is under 1 %. The selected terms are the `sel_*` "
          "network's inputs. Steps of the first seed:")
    for coef, by_seed in selection.items():
        seeds = list(by_seed["per_seed"])
        first = by_seed["per_seed"][seeds[0]]
        rows = [[str(st["step"]), st["added"] or "(intercept)", str(st["n_terms"]),
                 st["cv_mse"], st["improvement"]] for st in first["steps"]]
        rep.p(f"**{coef}** (seed {seeds[0]}; stop: {first.get('stop_reason', '-')}):")
        rep.table(["step", "added", "terms", "CV MSE", "relative improvement"], rows)
        others = [sd for sd in seeds[1:] if by_seed["per_seed"][sd]["feature_set"]
                  ["expressions"] != first["feature_set"]["expressions"]]
        if len(seeds) > 1:
            rep.p(f"{coef}: the other seeds' selections "
                  + ("are the same." if not others else
                     "differ for seed(s) " + ", ".join(others) + ": " + "; ".join(
                         ", ".join(by_seed["per_seed"][sd]["feature_set"]["expressions"])
                         for sd in others) + "."))


def _write_coverage(rep, out, diag, figures):
    rep.h(2, "Envelope coverage and the worst validation point")
    rep.p("Training (grey) against validation manoeuvres in alpha-elevator, alpha-Mach and "
          "Mach-altitude (first seed's data):")
    for _, path, caption in figures.get("coverage", []):
        rep.img(Path(path).relative_to(out), caption)
    rep.p("Distance of each validation manoeuvre's samples to the nearest training sample "
          "in each feature set's input space (standardised by the training rows), beside "
          "the same distance of each training manoeuvre to the other training manoeuvres "
          "(leave one manoeuvre out: the scale of 'inside the data'). A feature set that "
          "places a validation point far outside its training data must extrapolate "
          "there.")
    from .diagnosis import distance_table
    for coef, d in diag.items():
        if "skipped" in d:
            rep.p(f"**{coef}**: no coverage distances ({d['skipped']}).")
            continue
        rows = distance_table(d["distances"])
        rep.p(f"**{coef}**: worst validation point of the set with the lowest mean loss "
              f"({d['best_feature_set']}): {d['worst_point']}.")
        rep.table(["feature set", "validation point", "median distance", "90th percentile",
                   "training reference (median)"], rows)
        for line in d["explanation"]:
            rep.p(line)


def _write_checks(rep, out, cfg, results, figures):
    """The baselines and simulation sections (see :mod:`sysid.compare.checks`)."""
    from .checks import FAMILIES, THEIL_U_GOAL

    rep.h(1, "Classical baselines")
    headline = results.get("checks_models") == "headline"
    which = ("headline model (the network column; first seed here, every seed below)"
             if headline else "feature-set-2 network (first seed)")
    rep.p(f"Each coefficient's {which} beside three classical equation-error "
          "models fitted on the network's training data (the column 'training data': "
          "per_type, the coefficient's own manoeuvre types; global, every training "
          "manoeuvre) and scored on the same validation "
          "manoeuvres: OLS on feature set 2, stepwise regression (PSE) over its terms, and "
          "multivariate orthogonal functions (polynomials to degree 3 in the base "
          "variables and linear splines in alpha, selected by PSE). Every setting is fixed "
          "before the run; parameters count the constant; seconds are fit wall times "
          "(- for a network loaded from a cache that predates the timing).")
    rows = []
    for coef, by in results["baselines"].items():
        for m in FAMILIES:
            e = by[m]
            o = e["overall"]
            # A checks entry from before the field trained on config.training_data.
            td = e.get("training_data", cfg.get("training_data", "per_type"))
            rows.append([coef, m, e["feature_set"], td, o["mse"], o["mae"], o["r2"],
                         o["theil_u"], str(e["n_params"]), e["fit_time_s"]])
    rep.table(["coefficient", "method", "features", "training data", "loss (MSE)", "MAE", "R2",
               "Theil U", "parameters", "seconds"], rows)
    rep.h(2, "The network against regression (computed from the numbers above)")
    for line in conclusion_baselines(results["baseline_verdicts"]):
        rep.p(line)
    if results.get("checks_over_seeds"):
        over = results["checks_over_seeds"]
        n = len(over["seeds"])
        seeds = ", ".join(map(str, over["seeds"]))
        rep.h(2, f"The headline models against regression over seeds {seeds}")
        rep.p("Validation loss (MSE), mean ± s.d. over the seeds (each seed: its own data "
              "and models); a side is called only when it is lower beyond the spread.")
        rows = []
        for coef, v in over["verdicts"].items():
            b = over["baselines"][coef]
            rows.append([coef] + [pm(b[m]["mse"], b[m]["mse_sd"], n) for m in FAMILIES]
                        + [v["best_classical"], fmt(v["loss_ratio"]), v["call"]])
        rep.table(["coefficient"] + [("headline" if m == "network" else m) for m in FAMILIES]
                  + ["best classical", "headline / best", "lower beyond the spread"], rows)
    rep.h(1, "Simulation: flying the identified models")
    plant = cfg.get("plant", "f16")
    where = ("replace the tables in the simulator" if plant == "f16" else
             f"replace the aerodynamics of the project's equations of motion (the plant "
             f"of the logs is {plant}: each flight takes its log's mass, inertia tensor, "
             "reference geometry and logged propulsion forces and moments, over a flat "
             "Earth)")
    rep.p(f"Each family's six coefficient models {where}, and "
          "every validation manoeuvre is flown again from the mean of its first second "
          "(the trimmed hold) with the logged thrust, surfaces and flap (no actuator "
          "model, linear interpolation between samples). Theil U of each flown channel "
          "against the logged one; * marks the channels the manoeuvre excites, on which "
          f"the goal Theil U <= {THEIL_U_GOAL:g} is judged. A flight that leaves the "
          "F-16 tables' alpha/beta range (the divergence limits, for every plant) or "
          "loses half its airspeed is reported as diverged.")
    from ..identification.simulation import CHANNELS

    rep.p("Free: all six degrees of freedom flown." + (
        " Decoupled: the axis the manoeuvre does not excite follows the log (the lateral "
        "states in a short period; airspeed, alpha, pitch and altitude in the lateral "
        "manoeuvres; 'given' in the tables), the usual way to validate one axis' model "
        "without the other's errors." if results.get("simulation_decoupled") else
        " This run flies no decoupled flights."))
    for key, title in (("simulation", "free"), ("simulation_decoupled", "decoupled")):
        for fam, by_tp in results.get(key, {}).items():
            rep.h(2, f"{fam}, {title}")
            rows = []
            for tp, e in by_tp.items():
                if e["diverged"]:
                    status = (f"diverged at {e['diverged_at_s']:.2f} s"
                              if e["diverged_at_s"] is not None else "diverged")
                else:
                    status = "met" if e["goal_met"] else "missed"
                rows.append([tp, status] + [
                    "given" if ch in e.get("prescribed", []) else
                    fmt(e[ch]["theil_u"]) + (" *" if ch in e["goal_channels"] else "")
                    for ch in CHANNELS])
            rep.table(["manoeuvre", "goal"] + [f"U {_SHORT[ch]}" for ch in CHANNELS], rows)
    if any("part60_met" in e for by_tp in results.get("simulation", {}).values()
           for e in by_tp.values()):
        rep.h(2, "Simulator-qualification tolerances (FAA 14 CFR Part 60, Appendix A)")
        rep.p("Each free flight against the objective-test tolerances of its manoeuvre "
              "type (sysid.identification.qualification): short period, pitch angle "
              "within 1.5 deg or pitch rate within 2 deg/s, and normal acceleration at "
              "the accelerometer within 0.10 g; bank to bank, the roll response: roll "
              "rate within 10 % of the logged peak or 2 deg/s; Dutch roll, period within "
              "10 % and damping ratio within 0.02, both estimated from the free response "
              "after the rudder input. Each cell: the worst excursion / the tolerance; "
              "(out) marks one beyond it.")
        for fam, by_tp in results["simulation"].items():
            rows = [[tp, *part60_cells(e)] for tp, e in by_tp.items()]
            rep.h(3, fam)
            rep.table(["manoeuvre", "Part 60", "worst excursion / tolerance"], rows)
    rep.h(2, "Proof of match (computed from the numbers above)")
    for key, title in (("simulation", "Free"), ("simulation_decoupled", "Decoupled")):
        for line in conclusion_simulation(results.get(key, {}), THEIL_U_GOAL):
            rep.p(f"{title}, {line}")
    for line in conclusion_part60(results.get("simulation", {}), THEIL_U_GOAL):
        rep.p(f"Free, {line}")
    pom = results.get("proof_of_match")
    if pom:
        rep.p(f"Proof of match of the headline models over seeds "
              f"{', '.join(map(str, pom['seeds']))}: {pom['met']} of {pom['total']} "
              f"validation manoeuvres flown within Theil U <= {THEIL_U_GOAL:g} and the "
              f"Part 60 tolerances on every seed (per seed: "
              f"{', '.join(map(str, pom['met_per_seed']))}; Theil U alone: "
              f"{', '.join(map(str, pom['goal_met_per_seed']))}; Part 60 alone: "
              f"{', '.join(map(str, pom['part60_met_per_seed']))}).")
    if results.get("simulation_diagnosis"):
        _write_diagnosis(rep, results["simulation_diagnosis"]["network"], THEIL_U_GOAL,
                         results["simulation"].get("network"))
    for _, path, caption in figures.get("simulation", []):
        rep.img(Path(path).relative_to(out), caption)


def _worst_goal(e):
    """Largest Theil U over the excited channels (inf when diverged)."""
    if e["diverged"]:
        return float("inf")
    return max(e[ch]["theil_u"] for ch in e["goal_channels"])


def diagnosis_lines(diag, goal, combined=None):
    """Per manoeuvre: which coefficients' networks, flown alone, break the match (their
    worst excited-channel Theil U above ``goal``, worst first; no order among them is
    called, since the checks fly one seed).

    ``combined``: the free flights of all six networks (``results["simulation"]
    ["network"]``); a manoeuvre they fly within the goal is said to be met.
    """
    lines = []
    tps = list(next(iter(diag.values())))
    for tp in tps:
        worst = {c: _worst_goal(d[tp]) for c, d in diag.items()}
        culprit = max(worst, key=worst.get)
        bad = [c for c, u in worst.items() if u > goal]
        if combined is not None and combined[tp]["goal_met"]:
            lines.append(f"{tp}: met by the six networks together (alone, the worst is "
                         f"{culprit}, {worst[culprit]:.2g}).")
        elif not bad:
            lines.append(f"{tp}: every network alone keeps Theil U <= {goal:g} "
                         f"(the worst, {culprit}, {worst[culprit]:.2g}); the miss comes from "
                         "their combination.")
        else:
            how = ", ".join(f"{c} {'diverges' if worst[c] == float('inf') else f'{worst[c]:.2g}'}"
                            for c in sorted(bad, key=lambda c: -worst[c]))
            # Which of them matters most is a ranking, and the checks fly one seed.
            lines.append(f"{tp}: alone, {how} (worst excited-channel Theil U, above the "
                         f"goal {goal:g}): "
                         + ("it breaks the match alone." if len(bad) == 1 else
                            "each breaks the match alone; the checks fly one seed, so "
                            "no order among them is called."))
    return lines


def _write_diagnosis(rep, diag, goal, combined=None):
    rep.h(2, "Why the networks miss: one coefficient at a time")
    rep.p("Each coefficient's network flown alone in free flight, the simulator's tables "
          "giving the other five coefficients: the worst Theil U over the manoeuvre's "
          "excited channels. A coefficient whose network alone breaks the match is a cause "
          "of the miss.")
    coefs = list(diag)
    rows = []
    for tp in next(iter(diag.values())):
        row = [tp]
        for c in coefs:
            e = diag[c][tp]
            row.append(f"diverged at {e['diverged_at_s']:.2f} s" if e["diverged"]
                       and e["diverged_at_s"] is not None else
                       "diverged" if e["diverged"] else fmt(_worst_goal(e)))
        rows.append(row)
    rep.table(["manoeuvre"] + coefs, rows)
    for line in diagnosis_lines(diag, goal, combined):
        rep.p(line)
