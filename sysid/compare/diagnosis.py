"""Envelope-coverage diagnosis: how far a validation manoeuvre lies from the training data.

A model that fails on a validation manoeuvre (the thesis' near-stall point, Mach 0.35 at
30,000 ft and alpha 14-21 deg, is the example) may simply be asked to extrapolate. This
module measures that, for the reports of ``python -m sysid.compare``:

* :func:`plot_coverage` draws the training and validation samples in the planes
  alpha-elevator, alpha-Mach and Mach-altitude, one figure per manoeuvre group;
* :func:`coverage_distances` gives each validation manoeuvre's distance to the nearest
  training sample in a feature set's standardised space, beside the same distance of the
  training manoeuvres to one another (leave one manoeuvre out) as the scale;
* :func:`distance_table` and :func:`explain_point` turn those numbers into a table and
  into sentences that state numbers and comparisons only.

Distances
---------
For a feature set with features :math:`x_j` the training rows of the coefficient
(:func:`sysid.identification.datasets.coefficient_data`) define the standardisation
:math:`z_j = (x_j - \\mu_j) / \\sigma_j`, with the mean and the population standard
deviation (``ddof=0``) of *all* training rows; a feature whose training values are all
equal (zero spread, e.g. a constant flap) is dropped. The distance of a sample is the
Euclidean distance in :math:`z` to the nearest reference sample (dimensionless, in
training standard deviations), found with :class:`scipy.spatial.cKDTree`.

For speed, both sides are thinned with a fixed stride (no randomness, so results are
reproducible): a tree holds at most ``max_reference`` (default 20,000) points, every
``ceil(n / max_reference)``-th of its ``n`` rows in data-set order, and each queried
manoeuvre contributes at most ``max_query`` (default 2,000) samples, every
``ceil(m / max_query)``-th of its ``m`` rows.

The reference scale is the leave-one-manoeuvre-out distance of the training manoeuvres:
each training manoeuvre's samples to the nearest sample of the *other* training
manoeuvres (same standardisation, same thinning), summarised over the training
manoeuvres. No printing, no files except the figures of :func:`plot_coverage`.
"""

import math
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from ..errors import SysidError, plain
from ..identification.datasets import COEFFICIENTS, DatasetError, coefficient_data
from ..identification.features import feature_set
from ..report import subplots

__all__ = ["DiagnosisError", "REFERENCE_KEY", "GROUPS", "plot_coverage",
           "coverage_distances", "distance_table", "explain_point", "label_inputs",
           "LABEL_RATIO", "diagnose_run"]

#: Within- over between-manoeuvre standard deviation under which an input labels the
#: manoeuvre (its trim condition) rather than describing the motion.
LABEL_RATIO = 0.1

#: Key of :func:`coverage_distances`' result holding the training reference per set.
REFERENCE_KEY = "_reference"

def _groups():
    out = {}
    for _, manoeuvres, group in COEFFICIENTS.values():
        out.setdefault(group, [])
        out[group] += [m for m in manoeuvres if m not in out[group]]
    return MappingProxyType({g: tuple(m) for g, m in out.items()})


#: Manoeuvre group -> manoeuvre types, from :data:`COEFFICIENTS` (``longitudinal``:
#: short period; ``lateral``: bank to bank and Dutch roll; read-only mapping).
GROUPS = _groups()

_PLOT_COLUMNS = ("test_point", "manoeuvre", "role", "alpha_rad", "elevator_deg", "mach",
                 "alt_ft")
_SPLIT_COLUMNS = ("test_point", "manoeuvre", "role")


class DiagnosisError(SysidError, ValueError):
    """An envelope-coverage diagnosis cannot run on the given data or arguments."""


def _require(data, columns, what):
    missing = [c for c in columns if c not in getattr(data, "columns", ())]
    if missing:
        raise DiagnosisError(f"{what} needs the columns {missing}, which the modelling data "
                             "set lacks; build it with "
                             "sysid.coefficients.preprocess.preprocess_logs.")


def _stride(n, limit):
    """Stride that keeps at most ``limit`` of ``n`` rows (``rows[::stride]``)."""
    return max(1, math.ceil(n / limit))


def _stats(d):
    """Median, 90th percentile (linear interpolation) and max of distances, as floats."""
    return {"median": float(np.median(d)), "p90": float(np.percentile(d, 90.0)),
            "max": float(np.max(d))}


def _count(n, word):
    """``"1 manoeuvre"``, ``"2 manoeuvres"``."""
    return f"{n} {word}" + ("" if n == 1 else "s")


def _colours(n):
    """``n`` distinct colours: tab10, tab20, then samples of turbo."""
    import matplotlib

    if n <= 10:
        return [matplotlib.colormaps["tab10"](i) for i in range(n)]
    if n <= 20:
        return [matplotlib.colormaps["tab20"](i) for i in range(n)]
    cmap = matplotlib.colormaps["turbo"]
    return [cmap(x) for x in np.linspace(0.05, 0.95, n)]


def _values(frame, col):
    """A column for plotting: alpha in deg, anything else as logged."""
    v = frame[col].to_numpy(dtype=np.float64)
    return np.degrees(v) if col == "alpha_rad" else v


def plot_coverage(data, figdir, max_train_points=5000, max_validation_points=1000):
    """Training and validation samples in the flight envelope, one figure per group.

    Groups are those of :data:`GROUPS`: ``longitudinal`` (short-period manoeuvres) and
    ``lateral`` (bank-to-bank and Dutch-roll manoeuvres). Each figure has three panels:
    alpha [deg] against elevator [deg], alpha [deg] against Mach, and Mach against
    altitude [ft]. Training samples are small grey points, every
    ``ceil(n / max_train_points)``-th of the ``n`` training rows; each validation
    manoeuvre has its own colour and its name in the legend (every
    ``ceil(m / max_validation_points)``-th of its ``m`` rows). A group without rows in
    ``data`` is skipped.

    Parameters
    ----------
    data : pandas.DataFrame
        Modelling data set (:func:`sysid.coefficients.preprocess.preprocess_logs`), one
        row per sample, with ``test_point``, ``manoeuvre``, ``role``, ``alpha_rad``
        [rad], ``elevator_deg`` [deg], ``mach`` [-] and ``alt_ft`` [ft].
    figdir : str or pathlib.Path
        Folder for the PNG files (created if missing); files are
        ``coverage_<group>.png`` at 90 dpi.
    max_train_points, max_validation_points : int, optional
        Upper bounds of the plotted training samples per figure and validation samples
        per manoeuvre.

    Returns
    -------
    list of (str, pathlib.Path, str)
        ``(group, path, caption)`` of each figure written, in the order of
        :data:`GROUPS`; empty when the data hold no manoeuvre of any group.

    Raises
    ------
    DiagnosisError
        A missing column or a non-positive point limit.
    """
    _require(data, _PLOT_COLUMNS, "plot_coverage")
    for name, value in (("max_train_points", max_train_points),
                        ("max_validation_points", max_validation_points)):
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise DiagnosisError(f"{name} must be a positive integer, got {plain(value)}.")
    figdir = Path(figdir)
    out = []
    for group, manoeuvres in GROUPS.items():
        rows = data[data["manoeuvre"].isin(manoeuvres)]
        train = rows[rows["role"] == "train"]
        val = rows[rows["role"] == "validation"]
        if train.empty and val.empty:
            continue
        figdir.mkdir(parents=True, exist_ok=True)
        fig, axes = subplots(1, 3, figsize=(13.5, 4.0), squeeze=False)
        axes = axes[0]
        panels = (("alpha_rad", "elevator_deg", "alpha [deg]", "elevator [deg]"),
                  ("alpha_rad", "mach", "alpha [deg]", "Mach"),
                  ("mach", "alt_ft", "Mach", "altitude [ft]"))

        step = _stride(len(train), max_train_points) if len(train) else 1
        thin = train.iloc[::step]
        points = list(dict.fromkeys(val["test_point"].astype(str)))
        colours = _colours(len(points))
        for ax, (xc, yc, xl, yl) in zip(axes, panels):
            if len(thin):
                ax.plot(_values(thin, xc), _values(thin, yc), ".", color="0.6", ms=1.5,
                        label=f"training ({_count(train['test_point'].nunique(), 'manoeuvre')})",
                        rasterized=True)
            for tp, colour in zip(points, colours):
                g = val[val["test_point"].astype(str) == tp]
                g = g.iloc[::_stride(len(g), max_validation_points)]
                ax.plot(_values(g, xc), _values(g, yc), ".", color=colour, ms=2.5, label=tp)
            ax.set_xlabel(xl)
            ax.set_ylabel(yl)
            ax.grid(True, lw=0.3)
        axes[0].set_title(f"{group}: alpha vs elevator", fontsize=9)
        axes[1].set_title(f"{group}: alpha vs Mach", fontsize=9)
        axes[2].set_title(f"{group}: Mach vs altitude", fontsize=9)
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="center left", bbox_to_anchor=(1.0, 0.5),
                   fontsize=7, markerscale=4, frameon=False)
        fig.tight_layout()
        path = figdir / f"coverage_{group}.png"
        fig.savefig(path, dpi=90, bbox_inches="tight")
        kinds = "/".join(manoeuvres)
        if len(train):
            used = (f"1 in {step} of {len(train)} samples" if step > 1
                    else f"all {len(train)} samples")
            how = ("training samples grey ("
                   + _count(train["test_point"].nunique(), f"{kinds} manoeuvre")
                   + f", {used})")
        else:
            how = f"no training {kinds} manoeuvre"
        vtext = (_count(len(points), "validation manoeuvre") + " in colour" if points
                 else f"no validation {kinds} manoeuvre")
        out.append((group, path, f"Envelope coverage, {group} manoeuvres: {how}; {vtext}."))
    return out


def _features(fs, frame, part, coefficient):
    x = fs.evaluate(frame)
    bad = ~np.isfinite(x)
    if bad.any():
        cols = [fs.expressions[j] for j in np.flatnonzero(bad.any(axis=0))]
        raise DiagnosisError(f"{coefficient}, feature set {fs.name!r}: non-finite values "
                             f"of {cols} in {int(bad.any(axis=1).sum())} {part} rows.")
    return x


def _shares(diff, names):
    """Each feature's share of the mean squared distance to the nearest training sample
    (sorted, largest first): which inputs place a point outside the training data."""
    sq = diff ** 2
    total = float(sq.sum(axis=1).mean())
    shares = sq.mean(axis=0) / total if total > 0 else np.zeros(len(names))
    order = np.argsort(-shares, kind="stable")
    return {names[j]: float(shares[j]) for j in order}


def _reference_tree(z, max_reference):
    return cKDTree(z[::_stride(len(z), max_reference)])


def _query(tree, z, max_query):
    d, _ = tree.query(z[::_stride(len(z), max_query)], k=1)
    return d


def coverage_distances(data, coefficient, feature_sets, max_reference=20000,
                       max_query=2000):
    """Distance of each validation manoeuvre to the training data, per feature set.

    Parameters
    ----------
    data : pandas.DataFrame
        Modelling data set (:func:`sysid.coefficients.preprocess.preprocess_logs`), one
        row per sample, with ``test_point``, ``manoeuvre``, ``role`` and the columns the
        feature sets read.
    coefficient : {'CD', 'CL', 'Cm', 'CY', 'Cl', 'Cn'}
        Selects the manoeuvre types (:data:`COEFFICIENTS`) and so the training and
        validation rows (:func:`~sysid.identification.datasets.coefficient_data`).
    feature_sets : str, FeatureSet or sequence of them
        Names of :data:`~sysid.identification.features.FEATURE_SETS` or
        :class:`~sysid.identification.features.FeatureSet` objects; names must be unique.
    max_reference : int, optional
        Most points of one KD-tree (default 20,000): the reference rows are thinned to
        every ``ceil(n / max_reference)``-th row.
    max_query : int, optional
        Most queried samples per manoeuvre (default 2,000), thinned the same way.

    Returns
    -------
    dict
        ``{feature_set_name: {validation_point: {"median", "p90", "max", "shares"}}}``
        with the median, 90th percentile and maximum of the distances, and ``shares``
        (``{feature: share}``, largest first: each feature's share of the mean squared
        distance to the nearest training sample) (dimensionless, in training
        standard deviations; see the module docstring) of the validation manoeuvre's
        samples to the nearest training sample, points in order of appearance; plus
        ``"_reference"`` (:data:`REFERENCE_KEY`): ``{feature_set_name: {"median",
        "p90", "max", "worst_median"}}``, the leave-one-manoeuvre-out distances of the
        training manoeuvres: ``median`` and ``p90`` are the medians over the training
        manoeuvres of their own median and 90th percentile, ``max`` the largest
        distance of any of them, ``worst_median`` the largest of their medians. All
        values are Python floats.

    Raises
    ------
    DiagnosisError
        Unknown coefficient, missing ``test_point``/``manoeuvre``/``role`` columns, no
        training or no validation manoeuvres, fewer than two training manoeuvres (no
        reference), no feature set, duplicate or reserved feature-set names, a feature
        set whose features are all constant over the training rows, non-finite
        features, or non-positive limits.
    FeatureError
        Unknown feature-set name or a column a feature set reads is missing.
    """
    if coefficient not in COEFFICIENTS:
        raise DiagnosisError(f"unknown coefficient {coefficient!r}; valid: "
                             f"{list(COEFFICIENTS)}.")
    _require(data, _SPLIT_COLUMNS, "coverage_distances")
    for name, value in (("max_reference", max_reference), ("max_query", max_query)):
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise DiagnosisError(f"{name} must be a positive integer, got {plain(value)}.")
    if isinstance(feature_sets, str) or not hasattr(feature_sets, "__iter__"):
        feature_sets = [feature_sets]
    sets = [feature_set(f) for f in feature_sets]
    if not sets:
        raise DiagnosisError("coverage_distances needs at least one feature set.")
    names = [fs.name for fs in sets]
    if len(set(names)) != len(names) or REFERENCE_KEY in names:
        raise DiagnosisError(f"feature-set names must be unique and not "
                             f"{REFERENCE_KEY!r}, got {names}.")
    try:
        cd = coefficient_data(data, coefficient)
    except DatasetError as exc:
        raise DiagnosisError(str(exc)) from None
    train_tp = cd.train["test_point"].astype(str).to_numpy()
    val_tp = cd.validation["test_point"].astype(str).to_numpy()
    train_points = list(dict.fromkeys(train_tp))
    val_points = list(dict.fromkeys(val_tp))
    if len(train_points) < 2:
        raise DiagnosisError(f"{coefficient}: the leave-one-manoeuvre-out reference needs "
                             f"at least two training manoeuvres, got {train_points}.")
    out, reference = {}, {}
    for fs in sets:
        xt = _features(fs, cd.train, "training", coefficient)
        xv = _features(fs, cd.validation, "validation", coefficient)
        keep = xt.max(axis=0) > xt.min(axis=0)          # zero spread: dropped
        if not keep.any():
            raise DiagnosisError(f"{coefficient}, feature set {fs.name!r}: every feature "
                                 "is constant over the training rows; no distance.")
        mu = xt[:, keep].mean(axis=0)
        sd = xt[:, keep].std(axis=0)
        zt = (xt[:, keep] - mu) / sd
        zv = (xv[:, keep] - mu) / sd
        tree = _reference_tree(zt, max_reference)
        ref_rows = zt[::_stride(len(zt), max_reference)]
        kept = [e for e, k in zip(fs.expressions, keep) if k]
        out[fs.name] = {}
        for tp in val_points:
            zq = zv[val_tp == tp][::_stride(int((val_tp == tp).sum()), max_query)]
            d, idx = tree.query(zq, k=1)
            out[fs.name][tp] = _stats(d)
            out[fs.name][tp]["shares"] = _shares(zq - ref_rows[idx], kept)
        per = []
        for tp in train_points:
            own = train_tp == tp
            per.append(_stats(_query(_reference_tree(zt[~own], max_reference), zt[own],
                                     max_query)))
        medians = np.array([s["median"] for s in per])
        reference[fs.name] = {"median": float(np.median(medians)),
                              "p90": float(np.median([s["p90"] for s in per])),
                              "max": float(max(s["max"] for s in per)),
                              "worst_median": float(medians.max())}
    out[REFERENCE_KEY] = reference
    return out


def _sets(distances):
    if not isinstance(distances, dict) or REFERENCE_KEY not in distances:
        raise DiagnosisError("expected the result of coverage_distances (a dict with a "
                             f"{REFERENCE_KEY!r} key).")
    return [k for k in distances if k != REFERENCE_KEY]


def distance_table(distances):
    """Rows of a Markdown table of :func:`coverage_distances`' result.

    Parameters
    ----------
    distances : dict
        Result of :func:`coverage_distances`.

    Returns
    -------
    list of list
        ``[feature_set, point, median, p90, reference_median]`` per feature set and
        validation point, in the result's order: names as str, distances as Python
        floats (dimensionless), ``reference_median`` being the feature set's
        ``"_reference"`` ``"median"``.

    Raises
    ------
    DiagnosisError
        ``distances`` is not such a result.
    """
    rows = []
    for name in _sets(distances):
        ref = float(distances[REFERENCE_KEY][name]["median"])
        for point, s in distances[name].items():
            rows.append([str(name), str(point), float(s["median"]), float(s["p90"]), ref])
    return rows


def _ratio(d, ref):
    if ref > 0:
        return d / ref
    return math.inf if d > 0 else math.nan


def explain_point(distances, errors, point, spread=None, n_seeds=1):
    """Sentences on one validation point: its distance ratios and errors, per feature set.

    Parameters
    ----------
    distances : dict
        Result of :func:`coverage_distances`.
    errors : dict
        ``{feature_set: {point: mse}}``, the validation mean squared error of each
        feature set's model (in the coefficient's units squared); a missing entry is
        reported as not given.
    point : str
        A validation point of ``distances``.
    spread : dict, optional
        ``{feature_set: {point: sd}}``, the standard deviation of each MSE over the
        seeds (same units as ``errors``).
    n_seeds : int, optional
        Number of seeds the MSE are the mean over (default 1).

    Returns
    -------
    list of str
        One sentence per feature set (median distance, its ratio to the training
        manoeuvres' leave-one-out median, the MSE), then, with two or more feature sets,
        which one places the point farthest outside the training data and which nearest,
        and, when every MSE is given, which has the largest MSE and whether it is the
        farthest one, followed by whether that MSE is larger beyond the spread over the
        seeds than every other (:func:`sysid.compare.scores.beyond_spread`; with one
        seed, or no ``spread``, no difference is called). Numbers and comparisons only.

    Raises
    ------
    DiagnosisError
        ``distances`` is not a result of :func:`coverage_distances`, or ``point`` is not
        one of its validation points.
    """
    names = _sets(distances)
    known = list(dict.fromkeys(p for n in names for p in distances[n]))
    point = str(point)
    if point not in known:
        raise DiagnosisError(f"unknown validation point {point!r}; valid: {known}.")
    errors = errors or {}
    ratios, mses, lines = {}, {}, []
    for name in names:
        if point not in distances[name]:
            lines.append(f"{name}: no distance for {point}.")
            continue
        s = distances[name][point]
        ref = float(distances[REFERENCE_KEY][name]["median"])
        r = _ratio(float(s["median"]), ref)
        ratios[name] = r
        mse = errors.get(name, {}).get(point)
        if mse is not None:
            mses[name] = float(mse)
        err = f"validation MSE {float(mse):.3g}" if mse is not None else "no MSE given"
        top = list((s.get("shares") or {}).items())[:3]
        why = ("; the inputs that contribute most to that distance: " + ", ".join(
            f"{e} {v:.0%}" for e, v in top)) if top else ""
        lines.append(f"{name}: {point}'s median distance to the training data is "
                     f"{float(s['median']):.3g} (90th percentile {float(s['p90']):.3g}), "
                     f"{r:.3g} times the training manoeuvres' leave-one-out median "
                     f"({ref:.3g}){why}; {err}.")
    finite = {n: r for n, r in ratios.items() if not math.isnan(r)}
    if len(finite) >= 2:
        far = max(finite, key=finite.get)
        near = min(finite, key=finite.get)
        lines.append(f"{far} places {point} farthest outside the training data (ratio "
                     f"{finite[far]:.3g}); {near} nearest (ratio {finite[near]:.3g}).")
        if len(mses) == len(ratios) == len(names):
            worst = max(mses, key=mses.get)
            tail = ("which is also the feature set farthest outside the training data"
                    if worst == far else f"while {far} places it farthest outside the "
                    "training data")
            lines.append(f"The largest MSE on {point} is {worst}'s ({mses[worst]:.3g}), "
                         f"{tail}. " + _called(mses, worst, point, spread, n_seeds))
    return lines


def _called(mses, worst, point, spread, n_seeds):
    """Whether the largest MSE on ``point`` is called: beyond the spread over the seeds
    of every other feature set's (the report's rule, ``beyond_spread``)."""
    from .scores import beyond_spread

    if n_seeds < 2 or not spread:
        return "With one seed the spread is unknown, so no difference in MSE is called."
    sd = {fs: float((spread.get(fs) or {}).get(point, 0.0)) for fs in mses}
    tied = [fs for fs in mses if fs != worst
            and not beyond_spread((mses[worst], sd[worst]), (mses[fs], sd[fs]))]
    if not tied:
        return (f"Over {n_seeds} seeds it is larger beyond the spread than every other "
                "set's.")
    return (f"Over {n_seeds} seeds it is within the spread of {', '.join(tied)}, so no "
            f"feature set is called the worst on {point}.")


def label_inputs(data, coefficient, features, ratio=LABEL_RATIO):
    """Inputs that label a training manoeuvre instead of describing its motion.

    For each feature of ``feature_set`` on the coefficient's training manoeuvres: the
    root-mean within-manoeuvre variance over the standard deviation of the manoeuvres'
    means. An input nearly constant within every manoeuvre but different between them
    (the trim's Mach, altitude, aileron and rudder in the short periods) tells a network
    which manoeuvre it is in; a network can then learn the trim condition from it and
    fails on a new combination.

    Returns
    -------
    dict
        ``{expression: within/between ratio}`` of the features under ``ratio``, smallest
        first (0 for an input constant within every manoeuvre).
    """
    if coefficient not in COEFFICIENTS:
        raise DiagnosisError(f"unknown coefficient {coefficient!r}; valid: "
                             f"{list(COEFFICIENTS)}.")
    fs = feature_set(features)
    train = coefficient_data(data, coefficient).train
    x = pd.DataFrame(_features(fs, train, "training", coefficient), columns=fs.expressions)
    g = x.groupby(train["test_point"].astype(str).to_numpy())
    within = np.sqrt(g.var(ddof=0).mean())
    between = g.mean().std(ddof=0)
    out = {}
    for e in fs.expressions:
        if between[e] > 0:
            r = float(within[e] / between[e])
            if r < ratio:
                out[e] = r
    return dict(sorted(out.items(), key=lambda kv: kv[1]))


def diagnose_run(data, results, specs):
    """Per coefficient of a run: the coverage distances of the validation points in each
    feature set's space, and the worst validation point explained.

    Parameters
    ----------
    data : pandas.DataFrame
        The modelling data (first seed).
    results : dict
        The run's results (``results["features"][coef][set]``, as aggregated).
    specs : list of ModelSpec
        The run's models (their feature sets).
    """
    from ..identification.features import FeatureSet

    out = {}
    for coef, by_fs in results["features"].items():
        sets = {s.feature_set: FeatureSet.from_dict(s.features) for s in specs
                if s.kind == "features" and s.coefficient == coef}
        try:
            dist = coverage_distances(data, coef, list(sets.values()))
        except DiagnosisError as err:          # e.g. one training manoeuvre: no reference
            out[coef] = {"skipped": str(err)}
            continue
        errors = {fs: {tp: m["mse"] for tp, m in e["per_manoeuvre"].items()}
                  for fs, e in by_fs.items()}
        spread = {fs: {tp: m["mse"] for tp, m in e.get("per_manoeuvre_sd", {}).items()}
                  for fs, e in by_fs.items()}
        n_seeds = len(next(iter(by_fs.values())).get("seeds", [0]))
        # The set explained is the one with the lowest mean loss (no winner is claimed).
        best = min(by_fs, key=lambda fs: by_fs[fs]["overall"]["mse"])
        worst = max(errors[best], key=errors[best].get)
        labels = {fs: label_inputs(data, coef, f) for fs, f in sets.items()}
        lines = explain_point(dist, errors, worst, spread, n_seeds)
        for fs, lab in labels.items():
            if not lab:
                continue
            share = sum(v for k, v in dist[fs][worst]["shares"].items() if k in lab)
            lines.append(
                f"{fs}: {', '.join(f'{k} ({v:.2g})' for k, v in lab.items())} "
                f"{'is' if len(lab) == 1 else 'are'} nearly constant within every training "
                "manoeuvre (in brackets: its within-manoeuvre s.d. over its "
                "between-manoeuvre s.d.), so "
                f"{'it labels' if len(lab) == 1 else 'they label'} the manoeuvre's trim "
                f"condition rather than describing the motion; {share:.0%} of {worst}'s "
                "distance to the training data comes from "
                f"{'it' if len(lab) == 1 else 'them'}.")
        out[coef] = {"distances": dist, "best_feature_set": best, "worst_point": worst,
                     "labels": labels, "explanation": lines}
    return out
