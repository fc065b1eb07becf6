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

__all__ = ["write_report", "plot_features", "plot_envelope", "conclusion_features",
           "conclusion_envelope", "thesis_inconsistencies", "REGIONS"]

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
          f"{cfg['differentiator']}, network {net}, Adam, MSE, {_stopping(cfg['training'])}, "
          f"batch {cfg['training']['batch_size']}. "
          f"{len(specs)} models, {cached} from the cache. Regenerate with: {cfg['command']}")
    rep.p("Wall times (s): " + ", ".join(f"{k} {v:.1f}" for k, v in timings.items()))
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
