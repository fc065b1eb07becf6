"""``python -m sysid.compare``: campaign, preprocessing, training, evaluation, report.

Two comparisons of the thesis:

``features`` (chapter 5)
    For each of CD, CL, Cm, CY, Cl, Cn a model per feature set (Tables 5.1 / 5.2),
    scored on the validation manoeuvres of the coefficient's manoeuvre types.
``envelope`` (chapter 6)
    Cm models trained on the campaign's cases (thesis: six envelope-coverage cases) with
    the complex longitudinal feature set, scored on the linear-region, nonlinear-region
    and all validation short-period manoeuvres.

Every stage is cached under the output folder: the campaign (a resumable campaign
folder), the modelling data set, and each trained model under a hash of its whole
configuration (data, feature set, target, training points, network and training
settings), so a re-run or a run after an interruption trains only what is missing.
"""

import argparse
import hashlib
import json
import platform
import shutil
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import pandas as pd

from f16_model.errors import F16Error

from .campaign import campaign_to_toml
from .campaign import preset as campaign_preset
from .datasets import COEFFICIENTS, coefficient_data
from .differentiate import DEFAULT_METHOD
from .errors import SysidError
from .features import FEATURE_SETS, LONGITUDINAL_FS2
from .metrics import score
from .preprocess import preprocess_logs
from .report import Report
from .sensors import SENSOR_PRESETS
from .storage import fly_campaign
from .thesis_results import ENVELOPE_RESULTS, FEATURE_SET_RESULTS

__all__ = ["PRESETS", "CompareError", "run", "main"]

#: Preset -> campaign and training settings (the network is the thesis' 10 x 128 ReLU).
PRESETS = {
    "quick": {"campaign": "quick", "epochs": 40, "patience": 8, "batch_size": 512},
    "thesis": {"campaign": "thesis", "epochs": 200, "patience": 15, "batch_size": 1024},
}
_FS_BY_GROUP = {"longitudinal": ("long_fs1", "long_fs2"), "lateral": ("lat_fs1", "lat_fs2")}
_ENVELOPE_FS = LONGITUDINAL_FS2


class CompareError(SysidError, ValueError):
    """The comparison cannot run as configured."""


class _Progress:
    def __init__(self, quiet):
        self.quiet = quiet

    def __call__(self, msg):
        if not self.quiet:
            print(msg, file=sys.stderr, flush=True)


def _versions():
    out = {"python": platform.python_version(), "numpy": np.__version__,
           "pandas": pd.__version__}
    try:
        import keras
        out["keras"] = keras.__version__
        out["keras_backend"] = keras.backend.backend()
    except ImportError:           # pragma: no cover - the ml extra is required to train
        pass
    try:
        from importlib.metadata import version
        out["f16-sysid"] = version("f16-sysid")
    except Exception:             # noqa: BLE001 - not installed as a distribution
        out["f16-sysid"] = "source"
    return out


def _config_hash(doc, n):
    """The first ``n`` hex digits of the SHA-256 of a JSON document (keys sorted)."""
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:n]


def _model_specs(campaign, comparisons, data_key, train_cfg):
    specs = []
    if "features" in comparisons:
        for coef, (_, _, group) in COEFFICIENTS.items():
            for i, fs in enumerate(_FS_BY_GROUP[group], start=1):
                specs.append({"kind": "features", "coefficient": coef, "feature_set": fs,
                              "fs_index": i, "train_points": None})
    if "envelope" in comparisons:
        if not campaign.cases:
            raise CompareError(f"campaign {campaign.name!r} defines no cases for the "
                               "envelope comparison; add [cases] to its definition.")
        for case, members in campaign.cases.items():
            specs.append({"kind": "envelope", "coefficient": "Cm",
                          "feature_set": _ENVELOPE_FS.name, "case": case,
                          "train_points": sorted(members)})
    for s in specs:
        fs = FEATURE_SETS[s["feature_set"]]
        key_doc = {"data": data_key, "coefficient": s["coefficient"],
                   "target": COEFFICIENTS[s["coefficient"]][0], "features": fs.to_dict(),
                   "train_points": s["train_points"], "training": train_cfg}
        s["key"] = _config_hash(key_doc, 16)
    return specs


def _train(spec, data_path, cache_dir, train_cfg):
    """Train one model into the cache unless it is there; returns True if it was cached.

    Runs in worker processes too (``--jobs``), so it returns nothing heavier than a flag.
    """
    from .models import CoefficientRegressor

    folder = Path(cache_dir) / spec["key"]
    if (folder / "model.json").exists():
        return True
    data = pd.read_parquet(data_path)
    cd = coefficient_data(data, spec["coefficient"], spec["train_points"])
    est = CoefficientRegressor(FEATURE_SETS[spec["feature_set"]], cd.target, **train_cfg)
    est.fit(cd.train)
    tmp = folder.with_name(folder.name + ".partial")
    if tmp.exists():
        shutil.rmtree(tmp)
    est.save(tmp)
    tmp.rename(folder)          # atomic: a cache entry is complete or absent
    return False


def _load(spec, cache_dir):
    from .models import CoefficientRegressor, ModelError

    folder = Path(cache_dir) / spec["key"]
    try:
        return CoefficientRegressor.load(folder)
    except ModelError as err:
        raise CompareError(f"corrupt cache entry {folder}: {err}") from None


def _train_all(specs, data_path, cache_dir, train_cfg, jobs, say):
    def label(k, s, was_cached):
        return (f"  [{k}/{len(specs)}] {s['kind']} {s['coefficient']} "
                f"{s.get('case', s['feature_set'])}" + (" (cached)" if was_cached else ""))

    flags = []
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
            futs = [pool.submit(_train, s, data_path, cache_dir, train_cfg) for s in specs]
            for k, (s, f) in enumerate(zip(specs, futs), start=1):
                flags.append(f.result())
                say(label(k, s, flags[-1]))
    else:
        for k, s in enumerate(specs, start=1):
            if (Path(cache_dir) / s["key"] / "model.json").exists():
                _load(s, cache_dir)          # a corrupt entry stops the run here
            flags.append(_train(s, data_path, cache_dir, train_cfg))
            say(label(k, s, flags[-1]))
    return {s["key"]: _load(s, cache_dir) for s in specs}, sum(flags)


def _metrics_table(frame, target, pred_col):
    return score(frame[target].to_numpy(), frame[pred_col].to_numpy())


def _evaluate(specs, models, data):
    results = {"features": {}, "envelope": {}}
    predictions = {}
    for s in specs:
        cd = coefficient_data(data, s["coefficient"], s["train_points"])
        val = cd.validation.copy()
        val["prediction"] = models[s["key"]].predict(val)
        predictions[s["key"]] = val
        per_point = {str(tp): score(g[cd.target].to_numpy(), g["prediction"].to_numpy())
                     for tp, g in val.groupby("test_point", observed=True)}
        per_region = {str(rg): score(g[cd.target].to_numpy(), g["prediction"].to_numpy())
                      for rg, g in val.groupby("region", observed=True)}
        entry = {"overall": _metrics_table(val, cd.target, "prediction"),
                 "per_region": per_region, "per_manoeuvre": per_point,
                 "n_train_samples": int(len(cd.train)), "n_validation_samples": int(len(val)),
                 "epochs_run": int(models[s["key"]].epochs_run_), "model_key": s["key"]}
        if s["kind"] == "features":
            results["features"].setdefault(s["coefficient"], {})[s["feature_set"]] = entry
        else:
            results["envelope"][s["case"]] = entry
    return results, predictions


def _plot_features(specs, predictions, figdir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for coef in COEFFICIENTS:
        sp = [s for s in specs if s["kind"] == "features" and s["coefficient"] == coef]
        if not sp:
            continue
        target = COEFFICIENTS[coef][0]
        first = predictions[sp[0]["key"]]
        points = list(dict.fromkeys(first["test_point"].astype(str)))
        fig, axes = plt.subplots(len(points), 1, figsize=(9, 2.4 * len(points)), squeeze=False)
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
        plt.close(fig)
        paths.append((coef, path))
    return paths


def _plot_envelope(specs, results, predictions, figdir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    env = [s for s in specs if s["kind"] == "envelope"]
    if not env:
        return []
    cases = [s["case"] for s in env]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for ax, region, title in zip(axes, ("linear", "nonlinear", None),
                                 ("linear region", "nonlinear region", "full envelope")):
        vals = [(results["envelope"][c]["per_region"].get(region, {}) if region else
                 results["envelope"][c]["overall"]).get("mse", np.nan) for c in cases]
        vals = np.array(vals, float)
        thesis = np.array([ENVELOPE_RESULTS.get(c, {}).get(region or "full", (np.nan,))[0]
                           for c in cases], float)
        ax.set_title(f"Cm loss (MSE), {title}", fontsize=9)
        ax.set_xticks(range(len(cases)))
        ax.set_xticklabels([c.split("_")[0] for c in cases])
        ax.set_xlabel("case")
        if not (np.isfinite(vals) & (vals > 0)).any():
            ax.text(0.5, 0.5, "no validation manoeuvre\nin this region", ha="center",
                    transform=ax.transAxes)
            continue
        ax.bar(range(len(cases)), np.nan_to_num(vals), color="C0", label="this run")
        if np.isfinite(thesis).any():
            ax.plot(range(len(cases)), thesis, "rs", label="thesis")
        ax.set_yscale("log")
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
            break
    fig.tight_layout()
    bars = figdir / "envelope_losses.png"
    fig.savefig(bars, dpi=90)
    plt.close(fig)
    first = predictions[env[0]["key"]]
    points = list(dict.fromkeys(first["test_point"].astype(str)))
    fig, axes = plt.subplots(len(env), len(points), figsize=(3.2 * len(points), 2.2 * len(env)),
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
    plt.close(fig)
    return [("bars", bars), ("histories", hist)]


def _conclusion_features(results):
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


def _conclusion_envelope(results):
    env = results["envelope"]
    if not env:
        return []
    best_full = min(env, key=lambda c: env[c]["overall"]["mse"])
    out = [f"Lowest full-envelope loss: case {best_full}."]
    for rg in ("linear", "nonlinear"):
        have = {c: env[c]["per_region"][rg]["mse"] for c in env if rg in env[c]["per_region"]}
        if have:
            out.append(f"Lowest {rg}-region loss: case {min(have, key=have.get)}.")
    return out


def _write_report(out, cfg, results, figures, timings, specs, cached):
    rep = Report(f"f16-sysid comparison report ({cfg['preset']} preset)")
    rep.p(f"Configuration: comparison {cfg['comparison']}, fidelity {cfg['fidelity']}, "
          f"sensors {cfg['sensors']}, seed {cfg['seed']}, differentiator {DEFAULT_METHOD}, "
          f"network 10 x 128 ReLU, Adam, MSE, up to {cfg['training']['epochs']} epochs "
          f"(early stopping, patience {cfg['training']['patience']}), batch "
          f"{cfg['training']['batch_size']}. {len(specs)} models, {cached} from the cache. "
          f"Regenerate with: {cfg['command']}")
    rep.p("Wall times (s): " + ", ".join(f"{k} {v:.1f}" for k, v in timings.items()))
    if results["features"]:
        rep.h(1, "Feature sets (thesis chapter 5)")
        rep.p("Loss (MSE) and MAE of each model on the validation manoeuvres of its "
              "coefficient, beside the thesis' figures (sections 5.3.1.1-5.3.2.3).")
        rows = []
        for coef, by_fs in results["features"].items():
            for fs_name, e in sorted(by_fs.items()):
                idx = 1 if fs_name.endswith("1") else 2
                th = FEATURE_SET_RESULTS.get(coef, {}).get(idx, (None, None))
                o = e["overall"]
                rows.append([coef, fs_name, o["mse"], o["mae"], o["rmse"], o["r2"],
                             o["theil_u"], th[0], th[1]])
        rep.table(["coefficient", "feature set", "loss (MSE)", "MAE", "RMSE", "R2",
                   "Theil U", "thesis loss", "thesis MAE"], rows)
        rep.h(2, "Per validation manoeuvre")
        rows = []
        for coef, by_fs in results["features"].items():
            for fs_name, e in sorted(by_fs.items()):
                for tp, m in e["per_manoeuvre"].items():
                    rows.append([coef, fs_name, tp, m["mse"], m["mae"], m["nrmse"]])
        rep.table(["coefficient", "feature set", "manoeuvre", "loss", "MAE", "NRMSE"], rows)
        rep.h(2, "Conclusion (computed from the numbers above)")
        for line in _conclusion_features(results):
            rep.p(line)
        for coef, path in figures.get("features", []):
            rep.img(Path(path).relative_to(out), f"{coef}: reconstructed coefficient and "
                                                 "each feature set's prediction")
    if results["envelope"]:
        rep.h(1, "Envelope coverage (thesis chapter 6)")
        rep.p(f"Cm models with feature set {_ENVELOPE_FS.name}, trained on each case, scored on "
              "the validation short-period manoeuvres by region; thesis Tables 6.1-6.6 beside.")
        rows = []
        for case, e in results["envelope"].items():
            th = ENVELOPE_RESULTS.get(case, {})
            row = [case, str(e["n_train_samples"])]
            for rg in ("linear", "nonlinear"):
                m = e["per_region"].get(rg, {})
                row += [m.get("mse"), m.get("mae"), th.get(rg, (None, None))[0]]
            row += [e["overall"]["mse"], e["overall"]["mae"], th.get("full", (None, None))[0]]
            rows.append(row)
        rep.table(["case", "train samples", "linear loss", "linear MAE", "thesis",
                   "nonlinear loss", "nonlinear MAE", "thesis", "full loss", "full MAE",
                   "thesis"], rows)
        rep.h(2, "Conclusion (computed from the numbers above)")
        for line in _conclusion_envelope(results):
            rep.p(line)
        for name, path in figures.get("envelope", []):
            rep.img(Path(path).relative_to(out), "Cm loss per case (bars: this run; squares: "
                    "thesis)" if name == "bars" else "Cm time histories of the test flights "
                    "(black: reconstructed, orange: model), one row per case")
    return rep.write(out)


def run(comparison="all", preset="quick", out="reports/quick", seed=0, fidelity="hifi",
        sensors="flight_test", jobs=1, epochs=None, quiet=False, command=None):
    """Run the pipeline and write the report folder; returns the summary dict."""
    if comparison not in ("features", "envelope", "all"):
        raise CompareError(f"comparison must be features, envelope or all, got {comparison!r}.")
    if preset not in PRESETS:
        raise CompareError(f"unknown preset {preset!r}; valid: {sorted(PRESETS)}.")
    if jobs < 1:
        raise CompareError("jobs must be at least 1.")
    say = _Progress(quiet)
    out = Path(out)
    cache = out / "cache"
    cache.mkdir(parents=True, exist_ok=True)
    cfg_p = PRESETS[preset]
    train_cfg = {"epochs": int(epochs or cfg_p["epochs"]), "patience": cfg_p["patience"],
                 "batch_size": cfg_p["batch_size"], "seed": int(seed)}
    campaign = campaign_preset(cfg_p["campaign"])
    comparisons = ("features", "envelope") if comparison == "all" else (comparison,)
    timings = {}

    t0 = time.perf_counter()
    say(f"campaign {campaign.name}: {len(campaign.points)} manoeuvres ({fidelity}, {sensors})")
    logs = fly_campaign(campaign, cache / f"campaign_{fidelity}_{sensors}_{seed}",
                        fidelity=fidelity, sensors=sensors, seed=seed, progress=not quiet)
    timings["campaign"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    data = preprocess_logs(logs)
    data_key = {"campaign": hashlib.sha256(campaign_to_toml(campaign).encode()).hexdigest(),
                "fidelity": fidelity, "sensors": sensors, "seed": int(seed),
                "differentiator": DEFAULT_METHOD}
    data_path = cache / f"data_{_config_hash(data_key, 12)}.parquet"
    if not data_path.exists():
        tmp = data_path.with_suffix(".tmp")
        data.to_parquet(tmp, index=False)
        tmp.replace(data_path)
    timings["preprocessing"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    specs = _model_specs(campaign, comparisons, data_key, train_cfg)
    say(f"training {len(specs)} models ({jobs} job(s)); cache {cache / 'models'}")
    models, cached = _train_all(specs, data_path, cache / "models", train_cfg, jobs, say)
    timings["training"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    results, predictions = _evaluate(specs, models, data)
    figdir = out / "figures"
    figdir.mkdir(exist_ok=True)
    figures = {"features": _plot_features(specs, predictions, figdir),
               "envelope": _plot_envelope(specs, results, predictions, figdir)}
    timings["evaluation"] = time.perf_counter() - t0
    cfg = {"comparison": comparison, "preset": preset, "fidelity": fidelity,
           "sensors": sensors, "seed": int(seed), "jobs": jobs, "training": train_cfg,
           "campaign": campaign.name, "differentiator": DEFAULT_METHOD,
           "command": command or f"python -m sysid.compare {comparison} --preset {preset} "
                                 f"--out {out} --seed {seed} --fidelity {fidelity} "
                                 f"--sensors {sensors}"}
    report_path = _write_report(out, cfg, results, figures, timings, specs, cached)
    summary = {"config": cfg, "versions": _versions(), "wall_times_s": timings,
               "models": {"total": len(specs), "from_cache": cached},
               "results": results,
               "thesis": {"features": {k: {str(i): list(v) for i, v in d.items()}
                                       for k, d in FEATURE_SET_RESULTS.items()},
                          "envelope": ENVELOPE_RESULTS}}
    tmp = out / ".summary.json.tmp"
    tmp.write_text(json.dumps(summary, indent=1, default=float))
    tmp.replace(out / "summary.json")
    say(f"report: {report_path}")
    return summary


def main(argv=None):
    ap = argparse.ArgumentParser(
        prog="python -m sysid.compare",
        description="Fly the campaign, preprocess it into total coefficients, train the "
                    "Keras models, evaluate them on the validation manoeuvres and write a "
                    "report folder (report.md, report.html, figures/, summary.json). "
                    "Every stage is cached in OUT/cache: re-running trains only what is "
                    "missing.")
    ap.add_argument("comparison", nargs="?", default="all",
                    choices=("features", "envelope", "all", "weight-balance"),
                    help="which comparison to run (default: all); weight-balance runs the "
                         "in-flight weight and balance identification instead")
    ap.add_argument("--preset", default="quick", choices=("quick", "thesis", "paper"),
                    help="quick: minutes; thesis: the thesis' 128-manoeuvre protocol "
                         "(features/envelope); paper: the weight-and-balance paper's "
                         "protocol (weight-balance) (default: quick)")
    ap.add_argument("--out", default=None, help="report folder (default: reports/<preset>)")
    ap.add_argument("--seed", type=int, default=0, help="seed of sensors and training (0)")
    ap.add_argument("--fidelity", default="hifi", choices=("hifi", "lofi"))
    ap.add_argument("--sensors", default="flight_test", choices=sorted(SENSOR_PRESETS),
                    help="sensor preset (default: flight_test)")
    ap.add_argument("--jobs", type=int, default=1,
                    help="parallel training processes (default: 1; this machine has 2 cores)")
    ap.add_argument("--epochs", type=int, default=None,
                    help="override the preset's epoch limit (e.g. for a smoke test)")
    ap.add_argument("--quiet", action="store_true", help="no progress output")
    args = ap.parse_args(argv)
    try:
        if args.comparison == "weight-balance":
            from .wb_report import run_wb
            run_wb(args.preset, args.out or f"reports/weight_balance_{args.preset}", args.seed,
                   args.quiet, command="python -m sysid.compare " + " ".join(
                       argv if argv is not None else sys.argv[1:]))
            return 0
        out = args.out or f"reports/{args.preset}"
        run(args.comparison, args.preset, out, args.seed, args.fidelity, args.sensors,
            args.jobs, args.epochs, args.quiet,
            command="python -m sysid.compare " + " ".join(argv if argv is not None
                                                          else sys.argv[1:]))
    except (F16Error, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
