"""Figures and the Markdown/HTML report of :mod:`sysid.compare.pipeline`.

Everything here is computed from the results of the run it is given. The thesis' printed
figures (:mod:`~sysid.compare.thesis_results`) appear only where the run followed the
thesis' protocol (``protocol == "thesis"``), and a conclusion ranking envelope cases is
drawn only when there are at least two cases to rank.
"""

from pathlib import Path

import numpy as np

from ..identification.datasets import COEFFICIENTS
from ..report import Report, fmt, subplots
from .thesis_results import ENVELOPE_RESULTS, FEATURE_SET_RESULTS

__all__ = ["write_report", "plot_features", "plot_envelope", "plot_simulation",
           "conclusion_features", "conclusion_envelope", "conclusion_baselines",
           "conclusion_simulation", "diagnosis_lines", "thesis_inconsistencies", "REGIONS"]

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
        sp = [s for s in specs if s["kind"] == "features" and s["coefficient"] == coef]
        if not sp:
            continue
        target = COEFFICIENTS[coef][0]
        first = predictions[sp[0]["key"]]
        points = list(dict.fromkeys(first["test_point"].astype(str)))
        fig, axes = subplots(len(points), 1, figsize=(9, 2.4 * len(points)), squeeze=False)
        for ax, tp in zip(axes[:, 0], points):
            ref = first[first["test_point"] == tp]
            ax.plot(ref["t_s"], ref[target], "k", lw=1.2, label="reconstructed (measured)")
            for s in sp:
                pr = predictions[s["key"]]
                pr = pr[pr["test_point"] == tp]
                ax.plot(pr["t_s"], pr["prediction"], lw=0.9, label=s["feature_set"])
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


def plot_simulation(traces, simulation, figdir):
    """One figure per validation manoeuvre: the logged flight and each family flown.

    Parameters
    ----------
    traces : pandas.DataFrame
        From :func:`sysid.compare.checks.run_checks` (``family`` is a model family or
        ``"logged"``).
    simulation : dict
        ``results["simulation"]`` (family -> manoeuvre -> entry).

    Returns
    -------
    list of (str, Path, str)
        Manoeuvre, figure path, caption.
    """
    out = []
    families = list(simulation)
    for tp in dict.fromkeys(traces["test_point"].astype(str)):
        sub = traces[traces["test_point"] == tp]
        fig, axes = subplots(4, 2, figsize=(10, 8.5), squeeze=False)
        goal = simulation[families[0]][tp]["goal_channels"]
        for ax, (ch, (label, k)) in zip(axes.ravel(), _PLOT_CHANNELS.items()):
            logged = sub[sub["family"] == "logged"]
            ax.plot(logged["t_s"], logged[ch] * k, "k", lw=1.4, label="logged")
            for n, fam in enumerate(families):
                for mode, style in (("free", "-"), ("decoupled", "--")):
                    f = sub[(sub["family"] == fam) & (sub["mode"] == mode)]
                    if ch in simulation[fam][tp].get("prescribed", []) and mode == "decoupled":
                        continue
                    if not f.empty:
                        ax.plot(f["t_s"], f[ch] * k, style, color=f"C{n}", lw=0.9,
                                label=f"{fam} ({mode})")
            ax.set_ylabel(label + (" *" if ch in goal else ""), fontsize=8)
        for ax in axes[-1]:
            ax.set_xlabel("time [s]")
        axes[0, 0].legend(fontsize=7, ncol=2)
        kind = simulation[families[0]][tp]["manoeuvre_type"]
        fig.suptitle(f"{tp} ({kind}): logged flight and the identified models flown "
                     "(solid: free, dashed: decoupled)", fontsize=10)
        fig.tight_layout()
        path = figdir / f"simulation_{tp}.png"
        fig.savefig(path, dpi=80)
        status = "; ".join(_flight_status(fam, simulation[fam][tp]) for fam in families)
        out.append((tp, path, f"{tp}: logged flight (black) and each identified model "
                              f"flown from the trimmed hold with the logged surfaces and "
                              f"thrust, free (solid) and decoupled (dashed); * marks the "
                              f"channels the manoeuvre excites. Free flight: {status}."))
    return out


def plot_envelope(specs, results, predictions, figdir, with_thesis=False):
    """Loss bars per case and region, and the validation time histories per case.

    Only the regions that hold a validation manoeuvre get a panel; the tick labels are
    the case names as in the table; thesis squares only with ``with_thesis``.

    Returns
    -------
    list of (str, pathlib.Path, str)
        ``(name, path, caption)`` of each figure.
    """
    env = [s for s in specs if s["kind"] == "envelope"]
    if not env:
        return []
    cases = [s["case"] for s in env]
    regions = [(rg, title) for rg, title in REGIONS
               if rg is None or any(rg in results["envelope"][c]["per_region"] for c in cases)]
    fig, axes = subplots(1, len(regions), figsize=(4.4 * len(regions), 3.8),
                             squeeze=False)
    drew_thesis = False
    for ax, (region, title) in zip(axes[0], regions):
        vals = np.array([(results["envelope"][c]["per_region"].get(region, {}) if region else
                          results["envelope"][c]["overall"]).get("mse", np.nan)
                         for c in cases], float)
        ax.set_title(f"Cm loss (MSE), {title}", fontsize=9)
        ax.bar(range(len(cases)), np.nan_to_num(vals), color="C0", label="this run")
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
    caption = ("Cm loss per case (bars: this run" + ("; squares: thesis" if drew_thesis else "")
               + ")" + (f"; no validation manoeuvre in the {', '.join(missing)}"
                        if missing else ""))
    out = [("bars", bars, caption)]
    first = predictions[env[0]["key"]]
    points = list(dict.fromkeys(first["test_point"].astype(str)))
    fig, axes = subplots(len(env), len(points), figsize=(3.2 * len(points), 2.2 * len(env)),
                             squeeze=False)
    for i, s in enumerate(env):
        pr = predictions[s["key"]]
        for j, tp in enumerate(points):
            g = pr[pr["test_point"] == tp]
            ax = axes[i, j]
            ax.plot(g["t_s"], g["cm_ref"], "k", lw=1.1)
            ax.plot(g["t_s"], g["prediction"], "C1", lw=0.9)
            if i == 0:
                ax.set_title(f"{tp} ({g['region'].iloc[0]})", fontsize=8)
            if j == 0:
                ax.set_ylabel(s["case"], fontsize=8)
    fig.tight_layout()
    hist = figdir / "envelope_time_histories.png"
    fig.savefig(hist, dpi=80)
    out.append(("histories", hist, "Cm time histories of the validation flights (black: "
                "reconstructed, orange: model), one row per case"))
    return out


def conclusion_features(results):
    """Per coefficient: which feature set has the lower validation loss, and by how much."""
    lines = []
    for coef, by_fs in results["features"].items():
        names = sorted(by_fs)
        if len(names) != 2:
            continue
        a, b = (by_fs[n]["overall"]["mse"] for n in names)
        better = names[1] if b < a else names[0]
        ratio = max(a, b) / max(min(a, b), 1e-300)
        regions = []
        for rg in ("linear", "nonlinear"):
            ra = by_fs[names[0]]["per_region"].get(rg, {}).get("mse")
            rb = by_fs[names[1]]["per_region"].get(rg, {}).get("mse")
            if ra is not None and rb is not None:
                win = names[1] if rb < ra else names[0]
                regions.append(f"{rg}: {win} ({max(ra, rb) / max(min(ra, rb), 1e-300):.2g}x)")
        lines.append(f"{coef}: {better} has the lower validation loss, by {ratio:.2g}x"
                     + (f"; per region, {'; '.join(regions)}" if regions else "") + ".")
    return lines


def conclusion_baselines(verdicts):
    """Per coefficient: does the network beat the best classical model (validation loss)?"""
    lines = []
    for coef, v in verdicts.items():
        ratio = v["loss_ratio"]
        how = (f"network loss {v['network_loss']:.3g} vs {v['best_classical']} "
               f"{v['best_classical_loss']:.3g}" + (f", ratio {ratio:.2g}" if ratio else ""))
        lines.append(f"{coef}: the network {'beats' if v['network_beats_classical'] else 'does not beat'} "
                     f"the best classical model, {v['best_classical']} ({how}).")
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


def conclusion_envelope(results):
    """Which case has the lowest loss per region; nothing is ranked with fewer than 2 cases."""
    env = results["envelope"]
    if len(env) < 2:
        return [f"Only {len(env)} case was trained, so no case is ranked."] if env else []
    best_full = min(env, key=lambda c: env[c]["overall"]["mse"])
    out = [f"Lowest full-envelope loss: case {best_full}."]
    for rg in ("linear", "nonlinear"):
        have = {c: env[c]["per_region"][rg]["mse"] for c in env if rg in env[c]["per_region"]}
        if len(have) >= 2:
            out.append(f"Lowest {rg}-region loss: case {min(have, key=have.get)}.")
    return out


def _stopping(train):
    if train.get("validation_fraction", 0.2) <= 0:
        return (f"{train['epochs']} epochs on all training manoeuvres (no hold-out, no early "
                "stopping)")
    return (f"up to {train['epochs']} epochs (early stopping on "
            f"{train.get('validation_fraction', 0.2):.0%} of the training manoeuvres, "
            f"patience {train['patience']})")


def _protocol_note(cfg):
    if cfg["protocol"] == "thesis":
        return ("Protocol: the thesis' (its campaign and its validation manoeuvres); the "
                "thesis' printed figures are quoted beside this run's.")
    return (f"Protocol: reduced ({cfg['campaign']} campaign: {cfg['campaign_counts']}). "
            "This is a short check of the pipeline, not the thesis' protocol, so the "
            "thesis' figures are not quoted: compare them only with "
            "`python -m sysid.compare all --preset thesis`.")


def write_report(out, cfg, results, figures, timings, specs, cached):
    """Write ``report.md`` and ``report.html`` into ``out``; returns the Markdown path."""
    thesis = cfg["protocol"] == "thesis"
    net = cfg["network"]
    rep = Report(f"f16-sysid comparison report ({cfg['preset']} preset)")
    rep.p(_protocol_note(cfg))
    rep.p(f"Configuration: comparison {cfg['comparison']}, fidelity {cfg['fidelity']}, "
          f"sensors {cfg['sensors']}, seed {cfg['seed']}, differentiator "
          f"{cfg['differentiator']}, network {net}"
          + (f" (from {cfg['network_file']})" if cfg.get("network_file") else "")
          + f", Adam {cfg['training'].get('learning_rate', 1e-3):g}, MSE, "
          f"{_stopping(cfg['training'])}, batch {cfg['training']['batch_size']}, "
          f"training engine {cfg.get('engine', 'local')}. "
          f"{len(specs)} models, {cached} from the cache. Regenerate with: {cfg['command']}")
    rep.p("Wall times (s): " + ", ".join(f"{k} {v:.1f}" for k, v in timings.items()))
    if results.get("compat"):
        from .compat import write_compat
        write_compat(rep, results["compat"])
    if results["features"]:
        rep.h(1, "Feature sets (thesis chapter 5)")
        rows = []
        for coef, by_fs in results["features"].items():
            for fs_name, e in sorted(by_fs.items()):
                o = e["overall"]
                row = [coef, fs_name, o["mse"], o["mae"], o["rmse"], o["r2"], o["theil_u"]]
                if thesis:
                    idx = 1 if fs_name.endswith("1") else 2
                    th = FEATURE_SET_RESULTS.get(coef, {}).get(idx, (None, None))
                    flag = " (!)" if (coef, idx) in thesis_inconsistencies() else ""
                    row += [th[0], fmt(th[1]) + flag]
                rows.append(row)
        header = ["coefficient", "feature set", "loss (MSE)", "MAE", "RMSE", "R2", "Theil U"]
        if thesis:
            rep.p("Loss (MSE) and MAE of each model on the validation manoeuvres of its "
                  "coefficient, beside the thesis' figures (sections 5.3.1.1-5.3.2.3).")
            header += ["thesis loss", "thesis MAE"]
        else:
            rep.p("Loss (MSE) and MAE of each model on the validation manoeuvres of its "
                  "coefficient.")
        rep.table(header, rows)
        if thesis:
            for (coef, idx), (loss, mae, rmse) in sorted(thesis_inconsistencies().items()):
                rep.p(f"(!) The thesis prints {coef} feature-set-{idx} MAE {mae:.4g} beside "
                      f"its loss {loss:.4g}: an MAE cannot exceed the RMSE, here "
                      f"sqrt({loss:.4g}) = {rmse:.2g}, so the printed MAE is inconsistent "
                      "(probably a typo; it is quoted as printed).")
        rep.h(2, "Per validation manoeuvre")
        rows = []
        for coef, by_fs in results["features"].items():
            for fs_name, e in sorted(by_fs.items()):
                for tp, m in e["per_manoeuvre"].items():
                    rows.append([coef, fs_name, tp, m["mse"], m["mae"], m["nrmse"]])
        rep.table(["coefficient", "feature set", "manoeuvre", "loss", "MAE", "NRMSE"], rows)
        rep.h(2, "Conclusion (computed from the numbers above)")
        for line in conclusion_features(results):
            rep.p(line)
        for coef, path in figures.get("features", []):
            rep.img(Path(path).relative_to(out), f"{coef}: reconstructed coefficient and "
                                                 "each feature set's prediction")
    if results.get("baselines"):
        _write_checks(rep, out, cfg, results, figures)
    if results["envelope"]:
        rep.h(1, "Envelope coverage (thesis chapter 6)")
        cases = list(results["envelope"])
        rep.p(f"Cm models with feature set {cfg['envelope_feature_set']}, trained on each "
              f"of {len(cases)} case(s), scored on the validation short-period manoeuvres "
              "by region" + ("; thesis Tables 6.1-6.6 beside." if thesis else "."))
        rows = []
        for case, e in results["envelope"].items():
            th = ENVELOPE_RESULTS.get(case, {})
            row = [case, str(e["n_train_samples"])]
            for rg in ("linear", "nonlinear"):
                m = e["per_region"].get(rg, {})
                row += [m.get("mse"), m.get("mae")] + ([th.get(rg, (None,))[0]] if thesis
                                                       else [])
            row += [e["overall"]["mse"], e["overall"]["mae"]] + (
                [th.get("full", (None,))[0]] if thesis else [])
            rows.append(row)
        header = ["case", "train samples"]
        for name in ("linear", "nonlinear", "full"):
            header += [f"{name} loss", f"{name} MAE"] + (["thesis"] if thesis else [])
        rep.table(header, rows)
        rep.h(2, "Conclusion (computed from the numbers above)")
        for line in conclusion_envelope(results):
            rep.p(line)
        for _, path, caption in figures.get("envelope", []):
            rep.img(Path(path).relative_to(out), caption)
    return rep.write(out)


def _write_checks(rep, out, cfg, results, figures):
    """The baselines and simulation sections (see :mod:`sysid.compare.checks`)."""
    from .checks import FAMILIES, THEIL_U_GOAL

    rep.h(1, "Classical baselines")
    rep.p("Each coefficient's feature-set-2 network beside three classical equation-error "
          "models fitted on the same training manoeuvres and scored on the same validation "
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
            rows.append([coef, m, e["feature_set"], o["mse"], o["mae"], o["r2"], o["theil_u"],
                         str(e["n_params"]), e["fit_time_s"]])
    rep.table(["coefficient", "method", "features", "loss (MSE)", "MAE", "R2", "Theil U",
               "parameters", "seconds"], rows)
    rep.h(2, "Does the network beat regression? (computed from the numbers above)")
    for line in conclusion_baselines(results["baseline_verdicts"]):
        rep.p(line)
    rep.h(1, "Simulation: flying the identified models")
    rep.p("Each family's six coefficient models replace the tables in the simulator, and "
          "every validation manoeuvre is flown again from the mean of its first second "
          "(the trimmed hold) with the logged thrust, surfaces and flap (no actuator "
          "model, linear interpolation between samples). Theil U of each flown channel "
          "against the logged one; * marks the channels the manoeuvre excites, on which "
          f"the goal Theil U <= {THEIL_U_GOAL:g} is judged. A flight that leaves the "
          "tables' alpha/beta range or loses half its airspeed is reported as diverged.")
    from ..identification.simulation import CHANNELS

    rep.p("Free: all six degrees of freedom flown. Decoupled: the axis the manoeuvre does "
          "not excite follows the log (the lateral states in a short period; airspeed, "
          "alpha, pitch and altitude in the lateral manoeuvres; 'given' in the tables), "
          "the usual way to validate one axis' model without the other's errors.")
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
    rep.h(2, "Proof of match (computed from the numbers above)")
    for key, title in (("simulation", "Free"), ("simulation_decoupled", "Decoupled")):
        for line in conclusion_simulation(results.get(key, {}), THEIL_U_GOAL):
            rep.p(f"{title}, {line}")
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
    """Per manoeuvre: which coefficient's network, flown alone, breaks the match most.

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
            lines.append(f"{tp}: alone, {how} (worst excited-channel Theil U); the largest "
                         f"share of the mismatch is {culprit}'s.")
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
