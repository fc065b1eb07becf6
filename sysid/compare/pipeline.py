"""``python -m sysid.compare``: campaign, preprocessing, training, evaluation, report.

Two comparisons of the thesis:

``features`` (chapter 5)
    For each of CD, CL, Cm, CY, Cl, Cn a model per feature set (Tables 5.1 / 5.2),
    scored on the validation manoeuvres of the coefficient's manoeuvre types.
``envelope`` (chapter 6)
    Cm models trained on the campaign's cases (thesis: six envelope-coverage cases) with
    the complex longitudinal feature set, scored on the linear-region, nonlinear-region
    and all validation short-period manoeuvres.

:func:`run` takes a :class:`~sysid.compare.config.RunConfig` and calls the stages of
:mod:`sysid.compare.stages` in order. Every stage is cached under the output folder: the
campaign (a resumable campaign folder), the modelling data set, and each trained model
under its :attr:`~sysid.compare.specs.ModelSpec.key`, so a re-run or a run after an
interruption trains only what is missing.
"""

from pathlib import Path

from ..differentiate import DEFAULT_METHOD
from ..identification.datasets import COEFFICIENTS
from ..progress import StageTimer, say
from ..provenance import RunClock, run_stamp
from ..report import versions
from .config import RunConfig, network_label
from .derivatives import derivative_errors
from .diagnosis import diagnose_run, plot_coverage
from .engine import make_engine
from .epochs import epochs_from
from .headline import choose as choose_headline
from .report import (
    plot_cv_curves,
    plot_derivatives,
    plot_envelope,
    plot_features,
    plot_simulation,
    write_report,
)
from .scores import Summary, aggregate_seeds, evaluate
from .specs import ENVELOPE_FEATURE_SET, unique_specs
from .stages import (
    campaign_of,
    check_models,
    choose_epochs,
    flown_by_the_f16,
    load_beside,
    modelling_data,
    run_specs,
    select_features,
    train_models,
    training_data_path,
)
from .thesis_results import ENVELOPE_RESULTS, FEATURE_SET_RESULTS

__all__ = ["run", "config_record"]


def config_record(config, campaign, campaign_file, chosen):
    """The ``config`` table of ``summary.json`` (schema: ``docs/modelling.md``).

    ``protocol`` and ``protocol_differences`` come from the run's settings
    (:func:`~sysid.compare.config.protocol_label`,
    :func:`~sysid.compare.config.protocol_differences`), not from the preset's name."""
    from .config import protocol_differences, protocol_label

    counts = campaign.counts()
    p = config.preset_settings
    cv = config.cross_validates
    return {"comparison": config.comparison, "preset": config.preset,
            "protocol": protocol_label(config),
            "protocol_differences": protocol_differences(config),
            "fidelity": config.fidelity, "sensors": config.sensors,
            "seed": config.seeds[0], "seeds": list(config.seeds), "jobs": config.jobs,
            "engine": config.engine, "training": config.training,
            "epoch_choice": (f"{p['cv']['folds']}-fold grouped CV" if cv
                             else f"from {config.epochs_from}" if config.epochs_from
                             else "fixed"),
            "cv": p["cv"] if cv else None,
            "epochs_chosen": {" ".join(k): v for k, v in chosen.items()},
            "feature_sets": list(config.feature_sets),
            "training_data": config.training_data, "headline": bool(config.headline),
            "headline_choices": list(config.headline_choices) if config.headline else None,
            "ensemble": int(config.ensemble),
            "coefficients": list(config.coefficients or COEFFICIENTS),
            "network": network_label(config.training), "network_file": config.network_file,
            "campaign": campaign.name, "campaign_file": campaign_file,
            "plant": campaign.plant,
            "campaign_counts": "; ".join(f"{m.replace('_', ' ')} {c['train']} training + "
                                         f"{c['validation']} validation"
                                         for m, c in counts.items()),
            "envelope_feature_set": ENVELOPE_FEATURE_SET.name,
            "differentiator": DEFAULT_METHOD,
            "command": config.command or config.default_command(),
            "compat": bool(config.compat)}


def _as_config(config, preset, out, overrides):
    if isinstance(config, RunConfig):
        if preset is not None or out is not None or overrides:
            return config.replace(**{k: v for k, v in dict(overrides, preset=preset,
                                                            out=out).items()
                                     if v is not None})
        return config
    return RunConfig.from_preset(preset or "quick", comparison=config, out=out, **overrides)


def run(config="all", preset=None, out=None, **overrides):
    """Run the comparison and write the report folder; returns the summary dict.

    Parameters
    ----------
    config : RunConfig or {'features', 'envelope', 'all'}
        The run (:class:`~sysid.compare.config.RunConfig`), or the comparison of a
        run built from ``preset`` and ``overrides``.
    preset : {'quick', 'thesis'}, optional
        With a comparison name: the preset (default ``quick``).
    out : str or path-like, optional
        Report folder (default ``reports/<preset>``).
    **overrides
        Any :class:`RunConfig` field (``seed``, ``seeds``, ``epochs``, ``checks``,
        ``network``, ``campaign``...).

    Returns
    -------
    dict
        The content of ``summary.json``.
    """
    cfg = _as_config(config, preset, out, overrides)
    clock = RunClock()
    command = cfg.command or cfg.default_command()
    show = cfg.show
    camp, camp_source = campaign_of(cfg)
    variant = load_beside(cfg.beside) if cfg.beside is not None else None
    borrowed = epochs_from(cfg.epochs_from) if cfg.epochs_from is not None else None
    engine = make_engine(cfg.engine, cfg.jobs, cfg.address)
    out = Path(cfg.out)
    cache = out / "cache"
    cache.mkdir(parents=True, exist_ok=True)
    timer = StageTimer()
    mds = {sd: modelling_data(camp, cache, sd, cfg.fidelity, cfg.sensors, cfg.compat,
                              show, timer) for sd in cfg.seeds}
    md0 = mds[cfg.seeds[0]]
    with timer.stage("selection"):
        selections = {sd: select_features(cfg, mds[sd].data, sd) for sd in cfg.seeds}
    stamp = run_stamp(clock.provenance(command))
    first_sel = {c: r.feature_set for c, r in selections[cfg.seeds[0]].items()}
    chosen = choose_epochs(cfg, camp, md0, cache, timer, borrowed, stamp, first_sel)
    headlines = (choose_headline(chosen.candidates, cfg.coefficients or COEFFICIENTS)
                 if cfg.headline else None)

    with timer.stage("training"):
        specs_of = run_specs(cfg, camp, mds, selections, chosen, headlines)
        every = [s for sd in cfg.seeds for s in specs_of[sd]]
        unique = unique_specs(every)
        data_path = training_data_path(mds, cfg.seeds, cache)
        shared = len(every) - len(unique)
        where = (f"{cfg.jobs} job(s)" if cfg.engine == "local" else
                 f"Ray at {cfg.address}" if cfg.address else f"Ray, {cfg.jobs} CPU(s)")
        say(f"training {len(unique)} models ({len(cfg.seeds)} seed(s), {where})"
            + (f", {shared} shared by two comparisons" if shared else "")
            + f"; cache {cache / 'models'}", show)
        try:
            trained = train_models(unique, data_path, cache / "models", cfg.training,
                                   engine, show, run=stamp)
        finally:
            engine.close()

    with timer.stage("evaluation", "evaluating on the validation manoeuvres and plotting",
                     show):
        results, predictions = _results(cfg, specs_of, trained.models, mds, selections,
                                        chosen, variant)
        if headlines:
            results["headline_choice"] = headlines
        derivs = None
        # The plant's own derivatives are differences of the built-in F-16's build-up;
        # another plant's aerodynamics are not open to the same differences here.
        if "features" in cfg.comparisons and flown_by_the_f16(md0.logs):
            results["derivatives"], derivs = derivative_errors(
                specs_of[cfg.seeds[0]], trained.models, md0.data, cfg.fidelity)
        record = config_record(cfg, camp, camp_source, chosen)
        figures = _figures(record, results, specs_of[cfg.seeds[0]], predictions, md0,
                           chosen, out / "figures")
        results["diagnosis"] = diagnose_run(md0.data, results, specs_of[cfg.seeds[0]])
        if derivs:
            figures["derivatives"] = plot_derivatives(derivs, out / "figures")
    record["checks"] = bool(cfg.checks and "features" in cfg.comparisons)
    if record["checks"]:
        with timer.stage("checks"):
            found, traces = check_models(cfg, mds, specs_of, trained.models, cache)
            results.update(found)
            figures["simulation"] = plot_simulation(
                traces, results["simulation"], out / "figures",
                decoupled=results.get("simulation_decoupled"))
    prov = clock.provenance(command, from_cache={"count": trained.from_cache,
                                                 "computed_by": trained.computed_by},
                            cv_from_cache={"count": chosen.from_cache,
                                           "computed_by": chosen.computed_by})
    report_path = write_report(out, record, results, figures, timer.times, trained.specs,
                               trained.from_cache, provenance=prov)
    summary = Summary(record, versions(), timer.times,
                      {"total": len(unique), "from_cache": trained.from_cache,
                       "shared": shared}, results, _thesis(record), prov)
    summary.write(out)
    say(f"report: {report_path}", show)
    return summary.to_dict()


def _results(cfg, specs_of, models, mds, selections, chosen, variant):
    """Scores over the seeds, with the selections, CV records, compatibility results and
    the variant beside."""
    first = cfg.seeds[0]
    per_seed, predictions = [], {}
    for sd in cfg.seeds:
        scores, pred = evaluate(specs_of[sd], models, mds[sd].data)
        per_seed.append(scores)
        predictions.update(pred)
    results = aggregate_seeds(per_seed, cfg.seeds)
    if selections[first]:
        results["selection"] = {c: {"per_seed": {str(sd): selections[sd][c].to_dict()
                                                 for sd in cfg.seeds}}
                                for c in selections[first]}
    if chosen.records:
        results["epoch_choice"] = chosen.records
    if mds[first].compat is not None:
        results["compat"] = mds[first].compat
    if variant is not None:
        results["beside"] = variant
    return results, predictions


def _figures(record, results, specs, predictions, md, chosen, figdir):
    """The run's figures (thesis squares only for the thesis protocol)."""
    from .report import follows_thesis

    figdir.mkdir(exist_ok=True)
    figures = {"features": plot_features(specs, predictions, figdir),
               "envelope": plot_envelope(specs, results, predictions, figdir,
                                         with_thesis=follows_thesis(record)),
               "coverage": plot_coverage(md.data, figdir)}
    if chosen.records:
        figures["epoch_choice"] = plot_cv_curves(chosen.records, figdir)
    return figures


def _thesis(record):
    """The thesis' printed figures, for the thesis protocol (else None): a run with any
    :func:`~sysid.compare.config.protocol_differences` gets none."""
    from .report import follows_thesis

    if not follows_thesis(record):
        return None
    return {"features": {k: {str(i): list(v) for i, v in d.items()}
                         for k, d in FEATURE_SET_RESULTS.items()},
            "envelope": ENVELOPE_RESULTS}

