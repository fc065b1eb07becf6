"""What one run of ``python -m sysid.compare`` does: presets, network files, :class:`RunConfig`.

A run is described by one frozen :class:`RunConfig`, built from a preset plus overrides
(keyword arguments, a TOML file or the command line) and validated once, when it is
built. The command line (:mod:`sysid.compare.cli`) and the Python API
(:func:`sysid.compare.run`) take the same object::

    from sysid.compare import RunConfig, run

    cfg = RunConfig.from_preset("quick", seeds=(0, 1), feature_sets=("fs2", "phys"))
    cfg = RunConfig.from_toml("my_run.toml", quiet=True)     # keys: RunConfig's fields
    summary = run(cfg)
"""

import json
import shlex
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CompareError
from ..flighttest.sensors import SENSOR_PRESETS
from ..identification.datasets import COEFFICIENTS, TRAINING_DATA
from .specs import STRUCTURED_CHOICES

__all__ = ["PRESETS", "WB_PRESET_NAMES", "FEATURE_CHOICES", "HEADLINE_CHOICES",
           "COMPARISONS", "NETWORK_KEYS",
           "RunConfig", "load_network", "network_label", "protocol_differences",
           "protocol_label"]

#: Preset -> campaign, protocol and training settings (the network is the thesis'
#: 10 x 128 ReLU). Both presets train on every training manoeuvre (``validation_fraction``
#: 0, no early stopping), so that model selection takes no coverage away from training.
#:
#: ``quick`` follows a reduced protocol (campaign ``reduced``: 8 training and 3 validation
#: manoeuvres per type), so its report quotes no thesis figure; it trains a fixed 20
#: epochs, and its proof of match flies free flight only.
#:
#: ``thesis`` follows the thesis: its campaign, ideal sensors (the thesis models none),
#: and the epoch count of each coefficient (and envelope case) chosen by grouped
#: cross-validation over its training manoeuvres (``cv``: folds, the longest curve,
#: patience), then a refit on all of them. It adds the decoupled flights and the
#: one-coefficient-at-a-time diagnosis (``sysid.compare.checks``).
#:
#: ``feature_sets`` lists the sets per coefficient: the thesis' two, the physics-informed
#: one and ``sel`` (the stepwise selection, :mod:`sysid.identification.selection`).
PRESETS = {
    "quick": {"campaign": "reduced", "protocol": "reduced", "sensors": "flight_test",
              "epochs": 20, "patience": 8, "batch_size": 1024, "validation_fraction": 0.0,
              "decoupled": False, "feature_sets": ("fs1", "fs2", "phys", "sel")},
    "thesis": {"campaign": "thesis", "protocol": "thesis", "sensors": "ideal",
               "epochs": "cv", "cv": {"folds": 3, "max_epochs": 100, "patience": 8},
               "patience": 15, "batch_size": 1024, "validation_fraction": 0.0,
               "diagnose": True, "feature_sets": ("fs1", "fs2", "phys", "sel")},
}
#: Presets of ``python -m sysid.compare weight-balance`` (see sysid.weight_balance.report).
WB_PRESET_NAMES = ("quick", "paper")
#: Feature-set choices per coefficient: the thesis' two, the physics-informed set, the
#: stepwise selection and the structured network on its excitation terms
#: (:mod:`sysid.identification.structured`), with each of its training settings
#: (:data:`~sysid.compare.specs.STRUCTURED_VARIANTS`: ``struct``, ``struct_decay``,
#: ``struct_relu``).
FEATURE_CHOICES = ("fs1", "fs2", "phys", "sel") + STRUCTURED_CHOICES
#: The headline's default candidates (:mod:`sysid.compare.headline`): the
#: physics-informed plain network on the thesis' per-type data (the epoch choice's own
#: curve, drawn anyway), the structured network ``struct`` on both training data, and
#: its two other training settings on every training manoeuvre. A candidate is a
#: feature-set choice, tried on both training data, or ``choice:training_data``.
#: The plain network on every manoeuvre is left out by default: its curves cost about
#: as much as all the others together (3 times the rows at a quarter of the structured
#: network's speed; the thesis run's CV drew 25 epochs in 2,841 s with them), and on Cm
#: the structured network beat it 3 to 1 in CV (``reports/thesis_Cm_headline``). The
#: structured variants are tried on every manoeuvre only: on the thesis campaign and the
#: Cessna's, ``struct`` on its own types lost the CV to ``struct`` on every manoeuvre on
#: all 12 coefficients, by 1.1 (CY, Cessna) to 7,600 times (CD, F-16;
#: ``reports/thesis_headline`` and ``reports/jsbsim_c172p``,
#: ``results.headline_choice``), and a variant's epoch takes 4 times the gradient steps
#: of a ``struct`` epoch (batch 256 against 1024).
HEADLINE_CHOICES = ("phys:per_type", "struct", "struct_decay:global", "struct_relu:global")
#: Comparisons a :class:`RunConfig` runs (``all``: features and envelope).
COMPARISONS = ("features", "envelope", "all")
#: Network and optimiser settings a ``--network`` file may set (``sysid.tune`` writes one).
NETWORK_KEYS = {"hidden_layers": int, "units": int, "activation": str,
                "learning_rate": float, "batch_size": int, "lr_decay": float}
_ACTIVATIONS = ("relu", "tanh", "sigmoid", "elu", "linear")
_FIDELITIES = ("hifi", "lofi")
_ENGINES = ("local", "ray")


def load_network(network):
    """Network settings from a ``--network`` file (JSON with a ``network`` table) or dict.

    Returns ``(settings, source)``; raises :class:`CompareError` naming a bad key or value.
    """
    source = None
    if not isinstance(network, dict):
        source = str(network)
        try:
            doc = json.loads(Path(network).read_text())
        except (OSError, ValueError) as err:
            raise CompareError(f"cannot read the network file {network}: {err}. Give the "
                               "best.json that python -m sysid.tune writes.") from None
        network = doc.get("network", doc) if isinstance(doc, dict) else doc
    if not isinstance(network, dict):
        raise CompareError(f"the network settings must be a table of "
                           f"{', '.join(NETWORK_KEYS)}; got {type(network).__name__}.")
    unknown = set(network) - set(NETWORK_KEYS)
    if unknown:
        raise CompareError(f"unknown network settings {sorted(unknown)}; valid: "
                           f"{', '.join(NETWORK_KEYS)}.")
    out = {}
    for k, v in network.items():
        typ = NETWORK_KEYS[k]
        if typ is str:
            if v not in _ACTIVATIONS:
                raise CompareError(f"network activation {v!r} is not one of "
                                   f"{', '.join(_ACTIVATIONS)}.")
        elif isinstance(v, bool) or not isinstance(v, (int, float)) or v <= 0 or (
                typ is int and int(v) != v):
            raise CompareError(f"network setting {k} must be a positive "
                               f"{'integer' if typ is int else 'number'}, got {v!r}.")
        if k == "lr_decay" and v > 1:
            raise CompareError(f"network setting lr_decay (the step size's factor per "
                               f"epoch) must be in (0, 1], got {v!r}.")
        out[k] = typ(v)
    return out, source


def network_label(cfg):
    """``'10 x 128 ReLU'`` for training settings ``cfg`` (defaults: the thesis')."""
    act = cfg.get("activation", "relu")
    return (f"{cfg.get('hidden_layers', 10)} x {cfg.get('units', 128)} "
            f"{'ReLU' if act == 'relu' else act}")


def _seed_tuple(seeds):
    seeds = [seeds] if isinstance(seeds, (int, np.integer)) else list(seeds)
    if not seeds or any(isinstance(x, bool) or not isinstance(x, (int, np.integer))
                        or x < 0 for x in seeds):
        raise CompareError(f"seeds must be non-negative integers, got {seeds!r}.")
    if len(set(seeds)) != len(seeds):
        raise CompareError(f"seeds must differ from each other, got {seeds!r}.")
    return tuple(int(x) for x in seeds)


def _choice(name, value, valid):
    if value not in valid:
        raise CompareError(f"{name} must be one of {', '.join(valid)}, got {value!r}.")


@dataclass(frozen=True)
class RunConfig:
    """One run of the features/envelope comparisons, validated when built.

    Build it with :meth:`from_preset` or :meth:`from_toml` (or directly: the preset's
    defaults then fill what is left as ``None``). Every field is plain data.

    Attributes
    ----------
    comparison : {'features', 'envelope', 'all'}
    preset : {'quick', 'thesis'}
        ``quick``: the reduced protocol; ``thesis``: the thesis' (:data:`PRESETS`).
    out : str
        Report folder (default ``reports/<preset>``); its ``cache/`` keeps the
        campaigns, data, CV curves and models.
    seeds : tuple of int
        Seeds of the sensor noise and the training; several seeds report the mean and
        standard deviation over them, and the checks, figures, epoch and feature choices
        use the first seed's data.
    fidelity : {'hifi', 'lofi'}
    sensors : str
        Sensor preset (:data:`sysid.flighttest.sensors.SENSOR_PRESETS`); default: the
        preset's (``thesis``: ideal, as in the thesis; ``quick``: flight_test).
    jobs : int
        Parallel training processes (the local engine), or the CPUs of a Ray instance
        started here (``engine='ray'`` without ``address``).
    epochs : int or None
        A fixed epoch count, overriding the preset's (and its cross-validated choice).
    quiet : bool
        No progress output.
    command : str or None
        The command line recorded in the report (default: the equivalent command).
    checks : bool
        With the features comparison: the classical baselines and the proof-of-match
        simulation (:mod:`sysid.compare.checks`), on the first seed.
    compat : bool
        Correct the logs by the data compatibility check of their flights before
        preprocessing (:func:`sysid.reconstruction.correct_logs`).
    engine : {'local', 'ray'}
    address : str or None
        The Ray cluster to use (``engine='ray'``); default: start Ray here.
    network : str, path or dict, or None
        Network and optimiser settings replacing the thesis' 10 x 128 ReLU
        (:data:`NETWORK_KEYS`), e.g. the ``best.json`` of ``python -m sysid.tune``; read
        and checked when the config is built (``network_settings``, ``network_file``).
    campaign : str, path, Campaign or None
        A campaign TOML file (or a :class:`~sysid.flighttest.campaign.Campaign`) flown
        instead of the preset's.
    beside : str or None
        A variant's report folder whose feature-set results are tabulated beside.
    epochs_from : str or None
        Train for the epoch counts another run chose (its report folder or summary).
    coefficients : tuple of str or None
        Only these coefficients' feature-set models (default: all six; needs
        ``checks=False``).
    feature_sets : tuple of str
        Feature sets per coefficient, of :data:`FEATURE_CHOICES` (default: the
        preset's).
    training_data : {'per_type', 'global'}
        What the feature-set models (and the baselines, the selection and the CV beside
        them) train on: each coefficient's own manoeuvre types (the thesis') or every
        training manoeuvre (:func:`~sysid.identification.datasets.coefficient_data`).
        The envelope cases keep their own manoeuvres.
    headline : bool
        Choose one headline model per coefficient by grouped CV over the training
        manoeuvres, among ``headline_choices`` on both training data
        (:mod:`sysid.compare.headline`), and train it on every seed; needs the grouped
        CV (a preset that cross-validates, without ``epochs`` or ``epochs_from``) and
        the features comparison.
    headline_choices : tuple of str
        The headline's candidate feature-set choices (default :data:`HEADLINE_CHOICES`:
        the physics-informed plain network and the structured network in its three
        training settings; each candidate costs one CV curve per training data, so the
        list is short). ``sel`` needs ``sel`` among ``feature_sets``.
    ensemble : int
        With ``headline``: also train each seed's headline as a deep ensemble of this
        many members from independent seeds
        (:func:`~sysid.identification.ensemble.member_seeds`), scored by its mean with
        the members' spread against the error (0: none; at least 2).
    """

    comparison: str = "all"
    preset: str = "quick"
    out: str | None = None
    seeds: tuple = (0,)
    fidelity: str = "hifi"
    sensors: str | None = None
    jobs: int = 1
    epochs: int | None = None
    quiet: bool = False
    command: str | None = None
    checks: bool = True
    compat: bool = False
    engine: str = "local"
    address: str | None = None
    network: Any = None
    campaign: Any = None
    beside: str | None = None
    epochs_from: str | None = None
    coefficients: tuple | None = None
    feature_sets: tuple | None = None
    training_data: str = "per_type"
    headline: bool = False
    headline_choices: tuple | None = None
    ensemble: int = 0
    network_settings: dict = field(default=None, init=False, compare=False, repr=False)
    network_file: str | None = field(default=None, init=False, compare=False, repr=False)

    def __post_init__(self):
        put = object.__setattr__.__get__(self)
        if self.comparison not in COMPARISONS:
            raise CompareError(f"comparison must be features, envelope or all, got "
                               f"{self.comparison!r}.")
        if self.preset not in PRESETS:
            hint = (" ('paper' is a preset of the weight-balance comparison: "
                    "python -m sysid.compare weight-balance --preset paper)"
                    if self.preset in WB_PRESET_NAMES else "")
            raise CompareError(f"unknown preset {self.preset!r} for the {self.comparison} "
                               f"comparison; valid: {', '.join(sorted(PRESETS))}{hint}.")
        p = PRESETS[self.preset]
        if isinstance(self.jobs, bool) or not isinstance(self.jobs, int) or self.jobs < 1:
            raise CompareError(f"jobs must be a positive integer, got {self.jobs!r}.")
        put("seeds", _seed_tuple(self.seeds))
        _choice("fidelity", self.fidelity, _FIDELITIES)
        _choice("training_data", self.training_data, TRAINING_DATA)
        if self.engine not in _ENGINES:
            raise CompareError(f"unknown engine {self.engine!r}; valid: "
                               f"{', '.join(_ENGINES)}.")
        if self.engine == "local" and self.address is not None:
            raise CompareError("--address belongs to --engine ray.")
        if self.epochs is not None and (isinstance(self.epochs, bool) or not isinstance(
                self.epochs, (int, np.integer)) or self.epochs < 1):
            raise CompareError(f"epochs must be a positive integer, got {self.epochs!r}.")
        if self.epochs is not None and self.epochs_from is not None:
            raise CompareError("give --epochs or --epochs-from, not both.")
        if self.coefficients is not None:
            coefs = tuple(dict.fromkeys(self.coefficients))
            bad = [c for c in coefs if c not in COEFFICIENTS]
            if bad or not coefs:
                raise CompareError(f"unknown coefficients {bad or list(coefs)!r}; valid: "
                                   f"{', '.join(COEFFICIENTS)}.")
            if (self.checks and self.comparison != "envelope"
                    and len(coefs) < len(COEFFICIENTS)):
                raise CompareError("the checks fly the models of all six coefficients; "
                                   "give --no-checks with --coefficients.")
            put("coefficients", coefs)
        put("sensors", self.sensors or p["sensors"])
        if self.sensors not in SENSOR_PRESETS:
            raise CompareError(f"unknown sensor preset {self.sensors!r}; valid: "
                               f"{', '.join(sorted(SENSOR_PRESETS))}.")
        choices = tuple(self.feature_sets or p["feature_sets"])
        bad = [c for c in choices if c not in FEATURE_CHOICES]
        if bad or len(set(choices)) != len(choices):
            raise CompareError(f"feature sets must be distinct names of "
                               f"{', '.join(FEATURE_CHOICES)}; got {list(choices)}.")
        put("feature_sets", choices)
        heads = tuple(self.headline_choices or HEADLINE_CHOICES)
        parsed = [h.split(":") for h in heads]
        bad = [h for h, p in zip(heads, parsed)
               if p[0] not in FEATURE_CHOICES or len(p) > 2
               or (len(p) == 2 and p[1] not in TRAINING_DATA)]
        names = [p[0] for p in parsed]
        if bad or len(set(names)) != len(names) or ("sel" in names and "sel" not in choices):
            raise CompareError(f"headline choices must be distinct names of "
                               f"{', '.join(FEATURE_CHOICES)}, each optionally with one "
                               f"training data (':' and one of {', '.join(TRAINING_DATA)}; "
                               f"sel only with sel among the feature sets); got {list(heads)}.")
        put("headline_choices", heads)
        if (isinstance(self.ensemble, bool) or not isinstance(self.ensemble, (int, np.integer))
                or self.ensemble < 0 or self.ensemble == 1):
            raise CompareError(f"ensemble must be 0 (none) or a number of members >= 2, got "
                               f"{self.ensemble!r}.")
        if self.ensemble and not self.headline:
            raise CompareError("--ensemble makes deep ensembles of the headline models: give "
                               "--headline too.")
        if self.headline and not (self.cross_validates and self.comparison != "envelope"):
            raise CompareError("--headline chooses among the candidates by the grouped CV: "
                               "it needs a preset that cross-validates (thesis), without "
                               "--epochs or --epochs-from, and the features comparison.")
        if (self.checks and self.comparison != "envelope" and not self.headline
                and "fs2" not in choices):
            raise CompareError("the checks fly the feature-set-2 networks (or, with "
                               "--headline, the headline models): give fs2 among "
                               f"--feature-sets (got {', '.join(choices)}), --headline, or "
                               "--no-checks.")
        put("out", str(self.out) if self.out is not None else f"reports/{self.preset}")
        for name in ("beside", "epochs_from"):
            if getattr(self, name) is not None:
                put(name, str(getattr(self, name)))
        if self.network is not None:
            settings, source = load_network(self.network)
            put("network_settings", settings)
            put("network_file", source)

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_preset(cls, preset="quick", **overrides):
        """The preset's run with ``overrides`` (any field; ``seed=N`` for one seed).

        Raises :class:`CompareError` naming an unknown key and the valid ones.
        """
        return cls(preset=preset, **cls._overrides(overrides))

    @classmethod
    def from_toml(cls, path, **overrides):
        """A run described by a TOML file of :class:`RunConfig` fields (``preset`` among
        them, default ``quick``); ``overrides`` (e.g. the command line's) win."""
        path = Path(path)
        try:
            doc = tomllib.loads(path.read_text())
        except (OSError, tomllib.TOMLDecodeError) as err:
            raise CompareError(f"cannot read the run file {path}: {err}") from None
        doc.update(overrides)
        return cls.from_preset(doc.pop("preset", "quick"), **doc)

    @classmethod
    def _overrides(cls, overrides):
        overrides = dict(overrides)
        valid = [f.name for f in fields(cls) if f.init]
        if "seed" in overrides:
            seed = overrides.pop("seed")
            if overrides.get("seeds") is None:
                overrides["seeds"] = (seed,)
        if overrides.get("seeds", ()) is None:
            overrides.pop("seeds")
        unknown = sorted(set(overrides) - set(valid))
        if unknown:
            raise CompareError(f"unknown run settings {unknown}; valid: seed, "
                               f"{', '.join(valid)}.")
        for k in ("coefficients", "feature_sets", "seeds", "headline_choices"):
            v = overrides.get(k)
            if v is not None and not isinstance(v, (int, np.integer)):
                overrides[k] = tuple(v)
        return overrides

    def replace(self, **changes):
        """A copy with ``changes`` (validated again)."""
        return replace(self, **self._overrides(changes))

    # -- derived ------------------------------------------------------------------------
    @property
    def preset_settings(self):
        """The preset's settings (:data:`PRESETS`)."""
        return PRESETS[self.preset]

    @property
    def comparisons(self):
        """``('features', 'envelope')`` for ``all``, else ``(comparison,)``."""
        return ("features", "envelope") if self.comparison == "all" else (self.comparison,)

    @property
    def show(self):
        return not self.quiet

    @property
    def cross_validates(self):
        """True when the epoch counts are chosen by grouped CV (thesis preset, no
        ``epochs`` or ``epochs_from``)."""
        return (self.preset_settings["epochs"] == "cv" and self.epochs is None
                and self.epochs_from is None)

    @property
    def training(self):
        """The training settings every model starts from (a new dict; part of every
        model's cache key): epochs (the limit), patience, batch size, validation
        fraction and the network file's settings."""
        p = self.preset_settings
        limit = self.epochs or (p["cv"]["max_epochs"] if p["epochs"] == "cv" else p["epochs"])
        cfg = {"epochs": int(limit), "patience": p["patience"],
               "batch_size": p["batch_size"], "validation_fraction": p["validation_fraction"]}
        cfg.update(self.network_settings or {})
        return cfg

    def default_command(self):
        """The ``python -m sysid.compare`` command line of this run: every option that
        changes its numbers, so that it reproduces the run when a preset's defaults
        change."""
        args = ["python", "-m", "sysid.compare", self.comparison, "--preset", self.preset,
                "--out", str(Path(self.out))]
        args += (["--seeds", *map(str, self.seeds)] if len(self.seeds) > 1
                 else ["--seed", str(self.seeds[0])])
        args += ["--fidelity", self.fidelity, "--sensors", self.sensors]
        camp = self.campaign if isinstance(self.campaign, (str, Path)) else None
        if camp:
            args += ["--campaign", str(camp)]
        if self.compat:
            args.append("--compat")
        if self.epochs is not None:
            args += ["--epochs", str(self.epochs)]
        if self.epochs_from is not None:
            args += ["--epochs-from", str(self.epochs_from)]
        if self.network_file is not None:
            args += ["--network", str(self.network_file)]
        if self.coefficients is not None:
            args += ["--coefficients", *self.coefficients]
        if tuple(self.feature_sets) != tuple(PRESETS[self.preset]["feature_sets"]):
            args += ["--feature-sets", *self.feature_sets]
        if self.training_data != "per_type":
            args += ["--training-data", self.training_data]
        if self.headline:
            args.append("--headline")
            if self.headline_choices != HEADLINE_CHOICES:
                args += ["--headline-choices", *self.headline_choices]
        if self.ensemble:
            args += ["--ensemble", str(self.ensemble)]
        if not self.checks:
            args.append("--no-checks")
        if self.beside is not None:
            args += ["--beside", str(self.beside)]
        return shlex.join(args)

    def to_dict(self):
        """The fields as plain data (a campaign object by its name)."""
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.init}
        if d["campaign"] is not None and not isinstance(d["campaign"], (str, Path)):
            d["campaign"] = getattr(d["campaign"], "name", str(d["campaign"]))
        return {k: (list(v) if isinstance(v, tuple) else str(v) if isinstance(v, Path)
                    else v) for k, v in d.items()}


def _network_defaults():
    """The network and optimiser settings a model trains with when no ``--network`` file
    sets them: :class:`~sysid.identification.regressor.CoefficientRegressor`'s defaults
    (the thesis' 10 x 128 ReLU, Adam at 1e-3, no step decay)."""
    import inspect

    from ..identification.regressor import CoefficientRegressor

    params = inspect.signature(CoefficientRegressor).parameters
    return {k: params[k].default for k in NETWORK_KEYS}


def _protocol_settings(config):
    """The settings that decide what a run's numbers mean, as ``name -> text``.

    Only settings that change the trained models or their scores count (see
    :func:`protocol_differences`); the texts are what the report prints.
    """
    p = config.preset_settings
    if config.campaign is None:
        campaign = p["campaign"]
    elif isinstance(config.campaign, (str, Path)):
        campaign = f"file {config.campaign}"
    else:
        campaign = f"{getattr(config.campaign, 'name', config.campaign)} (given)"
    if config.cross_validates:
        cv = p["cv"]
        epochs = (f"{cv['folds']}-fold grouped CV (up to {cv['max_epochs']} epochs, "
                  f"patience {cv['patience']})")
    elif config.epochs_from is not None:
        epochs = f"--epochs-from {config.epochs_from}"
    else:
        epochs = f"fixed {config.epochs or p['epochs']} epochs"
    out = {"campaign": campaign, "sensors": config.sensors, "fidelity": config.fidelity,
           "epoch choice": epochs}
    # The epoch limit is part of the epoch choice above; the rest of the training
    # settings, a network file's included, each count once.
    training = dict(_network_defaults(), **config.training)
    out.update({k: str(v) for k, v in training.items() if k != "epochs"})
    out.update({"compat": "on" if config.compat else "off",
                "feature sets": ", ".join(config.feature_sets),
                "training data": ("each coefficient's manoeuvre types"
                                  if config.training_data == "per_type"
                                  else "every training manoeuvre"),
                "coefficients": ", ".join(config.coefficients or COEFFICIENTS)})
    return out


def protocol_differences(config):
    """Where a run leaves the thesis protocol: one text per differing setting.

    The thesis protocol is the ``thesis`` preset as it stands (:data:`PRESETS`,
    ``RunConfig.from_preset("thesis")``). The settings compared are those that change
    the trained models or their scores: the campaign (the preset's, no campaign file),
    the sensors, the fidelity, the epoch choice (grouped CV, not ``epochs`` or
    ``epochs_from``), every training setting but the epoch limit (patience, batch size,
    validation fraction, and the network and optimiser settings of a ``--network``
    file: layers, units, activation, learning rate, step decay), the compatibility
    correction, the feature sets, the training data and the coefficients. Left out, since they change no
    model and no score: the seeds (how many repeats the mean and spread are taken over;
    the thesis trains one network per setting, and one seed calls no difference
    anyway), the comparison, the checks, jobs, engine, output folder and the variant
    beside.

    Parameters
    ----------
    config : RunConfig

    Returns
    -------
    list of str
        ``'<setting>: <this run> (thesis protocol: <the thesis'>)'`` per differing
        setting, in a fixed order; empty for the thesis protocol.
    """
    mine = _protocol_settings(config)
    ref = _protocol_settings(RunConfig.from_preset("thesis"))
    return [f"{k}: {mine.get(k, '-')} (thesis protocol: {ref.get(k, '-')})"
            for k in dict.fromkeys([*ref, *mine]) if mine.get(k) != ref.get(k)]


def protocol_label(config):
    """The protocol a run follows, as the report and ``summary.json`` name it.

    Returns
    -------
    str
        ``'thesis'`` when :func:`protocol_differences` finds none; else
        ``'campaign file'`` for a run flying a campaign file, ``'thesis preset,
        modified'`` for another change of the thesis preset, and the preset's own
        protocol (``'reduced'``) for the quick preset.
    """
    if not protocol_differences(config):
        return "thesis"
    if isinstance(config.campaign, (str, Path)):
        return "campaign file"
    if config.preset == "thesis":
        return "thesis preset, modified"
    return config.preset_settings["protocol"]
