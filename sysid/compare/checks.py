"""The two acceptance checks of an identified model, as stages of ``python -m sysid.compare``.

**Baselines.** Per coefficient, three classical equation-error models fitted on the
same training manoeuvres as the networks and scored on the same validation manoeuvres
(:mod:`sysid.identification.baselines`):

``ols``
    least squares on the thesis' feature set 2 of the coefficient's group;
``stepwise``
    SIDPAC-style stepwise regression (PSE) over the terms of that set;
``mof``
    multivariate orthogonal functions: polynomials to degree 3 in the base variables
    (longitudinal: :data:`~sysid.identification.features.LONGITUDINAL_FS1`; lateral:
    alpha and :data:`~sysid.identification.features.LATERAL_FS1`) and linear splines in
    alpha with knots every 5 deg inside the training data's alpha range, selected by PSE.

The network of the comparison is the feature-set-2 network of the features comparison.
Every choice above is fixed before the run; no validation manoeuvre chooses anything.

**Simulation (proof of match).** Each model family -- ``network`` (the six feature-set-2
networks, exported to NumPy), ``ols``, ``stepwise``, ``mof`` -- becomes an aerodynamic
model (:class:`~sysid.identification.simulation.IdentifiedAeroModel`), and every
validation manoeuvre is flown again with it from its trimmed hold with the logged
surfaces and thrust (:func:`~sysid.identification.simulation.fly_logs`).

Each manoeuvre is flown twice: ``free`` (all six degrees of freedom flown: the
``simulation`` results) and ``decoupled`` (the axis the manoeuvre does not excite
follows the log: ``simulation_decoupled``), see
:func:`~sysid.identification.simulation.fly_logs`.

Both stages are cached under ``cache/checks/<key>`` (results JSON and the flown time
histories), keyed by the data, the network models and :data:`CHECKS_VERSION`.
"""

import hashlib
import json
import shutil
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ..identification.baselines import MOFRegressor, OLSRegressor, StepwiseRegressor
from ..identification.datasets import COEFFICIENTS, coefficient_data
from ..identification.features import (
    LATERAL_FS2,
    LONGITUDINAL_FS1,
    LONGITUDINAL_FS2,
    absent_surfaces,
    custom,
)
from ..identification.metrics import score
from ..identification.simulation import CHANNELS, IdentifiedAeroModel, fly_logs
from ..progress import say

__all__ = ["FAMILIES", "CLASSICAL", "CHECKS_VERSION", "SIMULATION_FEATURE_SETS",
           "MOF_LATERAL", "alpha_knots", "baseline_models", "run_checks", "training_data_of",
           "verdicts", "THEIL_U_GOAL"]

#: Model families flown in the simulation check, in report order.
FAMILIES = ("network", "ols", "stepwise", "mof")
#: The classical families.
CLASSICAL = ("ols", "stepwise", "mof")
#: Bump when a baseline's or the simulation's settings change (invalidates the cache).
CHECKS_VERSION = 3
#: The feature set of each group that the network, OLS and stepwise families use.
SIMULATION_FEATURE_SETS = {"longitudinal": LONGITUDINAL_FS2, "lateral": LATERAL_FS2}
#: MOF variables of the lateral-directional coefficients (their tables depend on alpha).
MOF_LATERAL = custom("mof_lat", ("alpha", "beta", "aileron", "rudder", "p", "r"))
_MOF_VARIABLES = {"longitudinal": LONGITUDINAL_FS1, "lateral": MOF_LATERAL}
_MOF_DEGREE = 3
_KNOT_STEP_DEG = 5.0
#: Theil U at or below which a flown channel counts as a match (issue 11's goal).
THEIL_U_GOAL = 0.1


def alpha_knots(alpha_rad, step_deg=_KNOT_STEP_DEG, margin_deg=1.0):
    """Spline knots (rad) on a ``step_deg`` grid, at least ``margin_deg`` inside the data.

    Parameters
    ----------
    alpha_rad : array_like
        Angles of attack of the training data (rad).

    Returns
    -------
    tuple of float
        Increasing knots in rad (may be empty).
    """
    a = np.degrees(np.asarray(alpha_rad, float))
    lo, hi = a.min() + margin_deg, a.max() - margin_deg
    grid = np.arange(np.ceil(lo / step_deg), np.floor(hi / step_deg) + 1) * step_deg
    return tuple(float(np.radians(k)) for k in grid if lo < k < hi)


def baseline_models(coefficient, train, absent=(), effects=()):
    """The unfitted classical models of one coefficient (method -> estimator), on an
    aircraft without the surfaces ``absent`` (:func:`~sysid.identification.features.
    absent_surfaces`) without the terms that read them, and with the terms of its
    declared aerodynamic ``effects`` (:data:`~sysid.identification.features.EFFECT_TERMS`)."""
    target, _, group = COEFFICIENTS[coefficient]
    fs = SIMULATION_FEATURE_SETS[group].for_aircraft(group, absent, effects)
    knots = alpha_knots(train["alpha_rad"])
    return {
        "ols": OLSRegressor(fs, target),
        "stepwise": StepwiseRegressor(fs, target, criterion="pse"),
        # No knot inside a narrow alpha range: polynomials only.
        "mof": MOFRegressor(_MOF_VARIABLES[group].for_aircraft(group, absent, effects), target,
                            max_degree=_MOF_DEGREE,
                            spline_variable="alpha" if knots else None, spline_knots=knots),
    }


def _feature_set_name(model):
    fs = model.features
    return fs if isinstance(fs, str) else fs.name


def _entry(model, val, target, n_params, fit_time_s, terms=None):
    pred = model.predict(val)
    per = {str(tp): score(g[target].to_numpy(), pred[g.index.to_numpy()])
           for tp, g in val.groupby("test_point", observed=True)}
    e = {"feature_set": _feature_set_name(model), "overall": score(val[target].to_numpy(), pred),
         "per_manoeuvre": per, "n_params": int(n_params),
         "fit_time_s": None if fit_time_s is None else float(fit_time_s)}
    if terms is not None:
        e["terms"] = list(terms)
    return e


def training_data_of(training_data, coefficient):
    """A coefficient's training data from one setting for all (``'per_type'`` or
    ``'global'``) or a mapping coefficient -> setting (each headline model's own)."""
    if isinstance(training_data, str):
        return training_data
    try:
        return training_data[coefficient]
    except KeyError:
        raise KeyError(f"no training data named for {coefficient}; the mapping names "
                       f"{sorted(training_data)}.") from None


def _fit_baselines(data, networks, show, training_data="per_type", effects=()):
    """Fit and score every classical model on its network's training data; returns
    (entries, fitted models). ``training_data``: see :func:`training_data_of`;
    ``effects``: the aircraft's declared aerodynamic effects."""
    entries, fitted = {}, {}
    absent = absent_surfaces(data)
    for coef in COEFFICIENTS:
        td = training_data_of(training_data, coef)
        cd = coefficient_data(data, coef, training_data=td)
        val = cd.validation
        net = networks[coef]
        entries[coef] = {"network": dict(_entry(net, val, cd.target, net.n_params_,
                                                net.fit_time_s_), training_data=td)}
        fitted[coef] = {}
        for method, est in baseline_models(coef, cd.train, absent, effects).items():
            est.fit(cd.train)
            terms = getattr(est, "selected_", None)
            entries[coef][method] = dict(_entry(est, val, cd.target, est.n_params_,
                                                est.fit_time_s_, terms), training_data=td)
            fitted[coef][method] = est
        o = entries[coef]
        say(f"  {coef}: validation loss network {o['network']['overall']['mse']:.3g}, "
            + ", ".join(f"{m} {o[m]['overall']['mse']:.3g}" for m in CLASSICAL), show)
    return entries, fitted


def verdicts(baselines):
    """Per coefficient: the best classical model and whether the network beats it.

    Judged on the validation loss (MSE). Returns coefficient -> dict with
    ``best_classical``, ``network_loss``, ``best_classical_loss``, ``loss_ratio``
    (network / best classical) and ``network_beats_classical``.
    """
    out = {}
    for coef, by in baselines.items():
        best = min(CLASSICAL, key=lambda m: by[m]["overall"]["mse"])
        net, cls = by["network"]["overall"]["mse"], by[best]["overall"]["mse"]
        out[coef] = {"best_classical": best, "network_loss": net, "best_classical_loss": cls,
                     "loss_ratio": float(net / cls) if cls > 0 else None,
                     "network_beats_classical": bool(net < cls)}
    return out


def over_seeds(per_seed):
    """The baselines and verdicts of several seeds' checks, with their spread.

    Parameters
    ----------
    per_seed : dict
        Seed -> the :func:`run_checks` results of that seed (its data and its models).

    Returns
    -------
    dict
        ``baselines[coef][method]``: ``mse`` (mean over seeds), ``mse_sd`` (sample s.d.,
        0 for one seed), ``per_seed``; ``verdicts[coef]``: ``best_classical`` (lowest
        mean), ``network_loss``/``_sd``, ``best_classical_loss``/``_sd``, ``loss_ratio``
        of the means and ``call``: ``'network'`` or ``'classical'`` when one is lower
        beyond the spread (the means differ by more than the sum of the two s.d.; a
        classical fit on data without noise has none, and its s.d. 0 over two seeds or
        more is known), else ``'within the spread'`` (always, for one seed); ``seeds``.
    """
    from .scores import mean_sd

    seeds = list(per_seed)
    first = per_seed[seeds[0]]["baselines"]
    base, verdict = {}, {}
    for coef, by in first.items():
        base[coef] = {}
        for m in FAMILIES:
            vals = [{"mse": per_seed[sd]["baselines"][coef][m]["overall"]["mse"]}
                    for sd in seeds]
            mean, sd = mean_sd(vals)
            base[coef][m] = {"mse": mean["mse"], "mse_sd": sd["mse"],
                             "per_seed": [v["mse"] for v in vals]}
        best = min(CLASSICAL, key=lambda m: base[coef][m]["mse"])
        net, cls = base[coef]["network"], base[coef][best]
        a, b = (net["mse"], net["mse_sd"]), (cls["mse"], cls["mse_sd"])
        beyond = len(seeds) >= 2 and abs(a[0] - b[0]) > a[1] + b[1]
        call = ("within the spread" if not beyond
                else "network" if a[0] < b[0] else "classical")
        verdict[coef] = {"best_classical": best, "network_loss": a[0],
                         "network_loss_sd": a[1], "best_classical_loss": b[0],
                         "best_classical_loss_sd": b[1],
                         "loss_ratio": float(a[0] / b[0]) if b[0] > 0 else None,
                         "call": call}
    return {"baselines": base, "verdicts": verdict, "seeds": seeds}


def fly_members(members, logs, show=True):
    """Fly every deep-ensemble member set free: member ``k`` of each coefficient together.

    Parameters
    ----------
    members : dict
        Coefficient -> list of fitted members (the same length for every coefficient).
    logs : sequence of FlightLog
        The validation logs.

    Returns
    -------
    (dict, list of pandas.DataFrame)
        ``{"member_<k>": {test_point: entry}}`` (entries as ``results["simulation"]``)
        and the flown traces (``family`` ``member_<k>``, ``mode`` ``free``): the band
        of the simulated responses.
    """
    n = min(len(v) for v in members.values())
    sets = {f"member_{k}": IdentifiedAeroModel({c: v[k].to_numpy() for c, v in
                                                members.items()}) for k in range(n)}
    return _fly(sets, logs, "free", show)


def proof_of_match(per_seed, family="network"):
    """How many validation manoeuvres ``family`` flies within Theil U 0.1 on the excited
    channels and within the Part 60 tolerances (free flight), over seeds.

    Returns
    -------
    dict
        ``met``: manoeuvres met on every seed; ``total``; ``met_per_seed``,
        ``goal_met_per_seed`` (Theil U alone), ``part60_met_per_seed``; ``seeds``;
        ``per_manoeuvre[test_point]``: ``manoeuvre_type``, ``met`` (every seed),
        ``met_in_seeds`` (how many), and per seed ``goal_met``, ``part60_met``,
        ``diverged``.
    """
    seeds = list(per_seed)
    sims = [per_seed[sd]["simulation"][family] for sd in seeds]
    per = {}
    for tp in sims[0]:
        rows = [s[tp] for s in sims]
        ok = [bool(r.get("proof_met")) for r in rows]
        per[tp] = {"manoeuvre_type": rows[0]["manoeuvre_type"], "met": all(ok),
                   "met_in_seeds": int(sum(ok)),
                   "goal_met": [bool(r["goal_met"]) for r in rows],
                   "part60_met": [bool(r.get("part60_met")) for r in rows],
                   "diverged": [bool(r["diverged"]) for r in rows]}
    return {"met": int(sum(p["met"] for p in per.values())), "total": len(per),
            "met_per_seed": [int(sum(bool(s[tp].get("proof_met")) for tp in s)) for s in sims],
            "goal_met_per_seed": [int(sum(bool(s[tp]["goal_met"]) for tp in s)) for s in sims],
            "part60_met_per_seed": [int(sum(bool(s[tp].get("part60_met")) for tp in s))
                                    for s in sims],
            "seeds": seeds, "per_manoeuvre": per}


def _simulation_entry(rec):
    e = {"manoeuvre_type": rec.manoeuvre, "diverged": rec.diverged,
         "diverged_at_s": rec.diverged_at_s, "reason": rec.reason,
         "goal_channels": list(rec.goal_channels), "prescribed": list(rec.prescribed)}
    for ch in CHANNELS:
        m = None if rec.metrics is None else rec.metrics[ch]
        e[ch] = m if m is not None else {"theil_u": None, "rmse": None}
    goal = [e[ch]["theil_u"] for ch in rec.goal_channels]
    e["goal_met"] = (not rec.diverged) and all(u is not None and u <= THEIL_U_GOAL
                                               for u in goal)
    if rec.part60 is not None:
        # Part 60 tolerances of the manoeuvre type (free flight), and both together.
        e["part60"] = rec.part60
        e["part60_met"] = rec.part60_met
        e["proof_met"] = bool(e["goal_met"] and rec.part60_met)
    return e


def _fly(families, logs, mode, show):
    results, traces = {}, []
    for fam, aero in families.items():
        t0 = time.perf_counter()
        recs = fly_logs(logs, aero, mode=mode)
        results[fam] = {r.name: _simulation_entry(r) for r in recs}
        for r in recs:
            traces.append(r.flown.assign(family=fam, mode=mode, test_point=r.name,
                                         t_s=r.t_s))
            if fam == FAMILIES[0] and mode == "free":
                traces.append(r.logged.assign(family="logged", mode="logged",
                                              test_point=r.name, t_s=r.t_s))
        n_ok = sum(e["goal_met"] for e in results[fam].values())
        n_div = sum(e["diverged"] for e in results[fam].values())
        n_60 = sum(bool(e.get("part60_met")) for e in results[fam].values())
        part60 = f", {n_60} within the Part 60 tolerances" if mode == "free" else ""
        say(f"  {fam} ({mode}): {n_ok} of {len(recs)} manoeuvres with Theil U <= "
            f"{THEIL_U_GOAL:g} on their excited channels{part60}, {n_div} diverged "
            f"({time.perf_counter() - t0:.1f} s)", show)
    return results, traces


def _diagnose(networks, logs, show):
    """Each network flown alone, the tables giving the other five coefficients (free)."""
    out = {}
    t0 = time.perf_counter()
    for coef, net in networks.items():
        recs = fly_logs(logs, IdentifiedAeroModel({coef: net.to_numpy()}, others="tables"))
        out[coef] = {r.name: _simulation_entry(r) for r in recs}
    say(f"  diagnosis: each network flown alone with the tables for the others "
        f"({time.perf_counter() - t0:.1f} s)", show)
    return {"network": out}


def run_checks(data, logs, networks, cache_dir, key_doc, show=True, diagnose=False,
               decoupled=True, training_data="per_type", effects=()):
    """Baselines and simulation of a comparison run (cached).

    Parameters
    ----------
    data : pandas.DataFrame
        The modelling data set.
    logs : sequence of FlightLog
        The campaign's logs; the validation ones are flown.
    networks : dict
        Coefficient -> the fitted feature-set-2 :class:`CoefficientRegressor`.
    cache_dir : path
        Folder of the cache entries (``<out>/cache/checks``).
    key_doc : dict
        JSON-able description of the inputs (data and model keys) for the cache key.
    show : bool
        Stage lines on stderr.
    decoupled : bool
        Also fly every manoeuvre decoupled (``simulation_decoupled``).
    diagnose : bool
        Also fly each network alone with the tables for the other five coefficients
        (``simulation_diagnosis``): which coefficient's model breaks the match.
    training_data : {'per_type', 'global'} or dict
        What the baselines train on: the networks' training data, one setting for all
        coefficients or coefficient -> setting (each headline model's own). Every
        baseline entry records its ``training_data``.
    effects : sequence of str
        The aircraft's declared aerodynamic effects (the data key's ``effects``): the
        baselines' sets gain their terms. Part of ``key_doc`` through the data key.

    Returns
    -------
    (dict, pandas.DataFrame)
        ``{"baselines", "baseline_verdicts", "simulation"}``, ``"simulation_decoupled"``
        with ``decoupled``, ``"simulation_diagnosis"`` with ``diagnose``,
        and the flown and logged time histories (columns ``family`` -- a family or
        ``"logged"`` --, ``mode`` -- ``free``, ``decoupled`` or ``logged`` --,
        ``test_point``, ``t_s``, :data:`CHANNELS` and ``nz_g``).
    """
    doc = dict(key_doc, version=CHECKS_VERSION, diagnose=bool(diagnose),
               decoupled=bool(decoupled))
    key = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]
    folder = Path(cache_dir) / key
    if (folder / "checks.json").exists():
        say(f"baselines and simulation: from the cache ({folder})", show)
        return (json.loads((folder / "checks.json").read_text()),
                pd.read_parquet(folder / "traces.parquet"))
    say("baselines: OLS, stepwise and MOF models of each coefficient", show)
    baselines, fitted = _fit_baselines(data, networks, show, training_data, effects)
    families = {"network": IdentifiedAeroModel({c: n.to_numpy() for c, n in networks.items()})}
    for method in CLASSICAL:
        families[method] = IdentifiedAeroModel({c: fitted[c][method] for c in COEFFICIENTS})
    val_logs = [log for log in logs if log.meta.get("role") == "validation"]
    say(f"simulation: flying the {len(val_logs)} validation manoeuvres with each of "
        f"{len(families)} identified models, free" + (" and decoupled" if decoupled else ""),
        show)
    simulation, traces = _fly(families, val_logs, "free", show)
    out = {"baselines": baselines, "baseline_verdicts": verdicts(baselines),
           "simulation": simulation}
    if decoupled:
        out["simulation_decoupled"], more = _fly(families, val_logs, "decoupled", show)
        traces += more
    traces = pd.concat(traces, ignore_index=True)
    if diagnose:
        out["simulation_diagnosis"] = _diagnose(networks, val_logs, show)
    tmp = folder.with_name(folder.name + ".partial")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    traces.to_parquet(tmp / "traces.parquet", index=False)
    (tmp / "checks.json").write_text(json.dumps(out, indent=1, default=float))
    if folder.exists():
        shutil.rmtree(folder)
    tmp.rename(folder)          # atomic: an entry is complete or absent
    return out, traces
