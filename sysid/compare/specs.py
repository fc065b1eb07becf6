"""The models of a run: :class:`ModelSpec`, which owns its cache key, and how a run's
specs are built from its campaign, feature sets and epoch choices.

A model's settings key (:attr:`ModelSpec.config_key`) is the first 16 hex digits of the
SHA-256 of a JSON document of everything its training is told: the data (campaign,
fidelity, sensors, seed, sensor model, differentiator, compatibility correction), the
coefficient and its target column, the feature set, the training manoeuvres and the
training settings. Its cache key (:attr:`ModelSpec.key`) adds the code fingerprint
(:func:`sysid.provenance.code_fingerprint`, scope ``model``): the source of the packages
that fly, preprocess and train, and the versions of NumPy, TensorFlow, Keras... Two specs
with the same key are the same model, trained once; changed code trains anew.
"""

import hashlib
import json
from dataclasses import dataclass, field, replace
from functools import cached_property

from ..errors import CompareError
from ..identification.datasets import COEFFICIENTS
from ..identification.features import FEATURE_SETS, LONGITUDINAL_FS2, FeatureSet
from ..identification.structured import SCHEDULE, STRUCTURED_NETWORK
from ..provenance import code_fingerprint

__all__ = ["ModelSpec", "config_hash", "feature_sets_of", "absent_of", "effects_of", "envelope_cases", "model_specs",
           "unique_specs", "CV_FEATURE_SET", "ENVELOPE_FEATURE_SET", "FS_BY_GROUP",
           "STRUCTURED_CHOICE", "STRUCTURED_CHOICES", "STRUCTURED_TRAINING",
           "STRUCTURED_VARIANTS", "curve_label", "choice_of_curve", "training_of"]

#: The choice trained as a structured network
#: (:class:`~sysid.identification.structured.StructuredRegressor`), with today's settings.
STRUCTURED_CHOICE = "struct"
#: The structured choices, each a training setting of the same network on the same terms:
#: what it adds to (and replaces in) :data:`STRUCTURED_TRAINING`. ``struct``: the run's
#: batch size (1024 in the presets) and a constant learning rate; ``struct_decay``: batch
#: 256, learning rate ``1e-3 * 0.95**epoch``; ``struct_relu``: the same with ReLU,
#: piecewise linear like the aircraft's tables. ``benchmarks/bench_structured_training.py``
#: measured them on both aircraft (``docs/modelling.md``, ``docs/jsbsim.md``); the grouped
#: CV of the headline chooses among them (:mod:`sysid.compare.headline`).
STRUCTURED_VARIANTS = {
    "struct": {},
    "struct_decay": {"batch_size": 256, "lr_decay": 0.95},
    "struct_relu": {"batch_size": 256, "lr_decay": 0.95, "activation": "relu"},
}
STRUCTURED_CHOICES = tuple(STRUCTURED_VARIANTS)
#: Feature-set choice -> feature set, per coefficient group (the structured choices: the
#: excitation terms of the structured models; a variant's set is renamed
#: ``<set><suffix>``, e.g. ``long_struct_relu``, so that its results have their own key).
FS_BY_GROUP = {"longitudinal": {"fs1": "long_fs1", "fs2": "long_fs2", "phys": "long_phys",
                                **{c: "long_struct" for c in STRUCTURED_CHOICES}},
               "lateral": {"fs1": "lat_fs1", "fs2": "lat_fs2", "phys": "lat_phys",
                           **{c: "lat_struct" for c in STRUCTURED_CHOICES}}}
#: What a structured model's training settings add to (and replace in) the run's: its
#: family, scheduling variables and network (the plain network's ``--network`` settings
#: are not its own).
STRUCTURED_TRAINING = {"family": "structured", "schedule": list(SCHEDULE),
                       **STRUCTURED_NETWORK}


def training_of(choice, train_cfg):
    """The training settings of a model of feature-set ``choice``: the run's, with
    :data:`STRUCTURED_TRAINING` and the variant's own (:data:`STRUCTURED_VARIANTS`) for a
    structured choice."""
    if choice in STRUCTURED_VARIANTS:
        return {**train_cfg, **STRUCTURED_TRAINING, **STRUCTURED_VARIANTS[choice]}
    return dict(train_cfg)


def curve_label(choice):
    """First part of the label of a structured choice's own epoch curve:
    ``'structured'`` for ``struct`` (the label of earlier runs, which ``--epochs-from``
    reads), the choice's name for a variant."""
    return "structured" if choice == STRUCTURED_CHOICE else choice


def choice_of_curve(label):
    """The structured choice of an epoch curve's label's first part (None: not one)."""
    if label == "structured":
        return STRUCTURED_CHOICE
    return label if label in STRUCTURED_VARIANTS else None


def _registered_set(group, choice):
    fs = FEATURE_SETS[FS_BY_GROUP[group][choice]]
    if choice in STRUCTURED_VARIANTS and choice != STRUCTURED_CHOICE:
        fs = replace(fs, name=fs.name + choice[len(STRUCTURED_CHOICE):])
    return fs


#: The feature-set choice whose cross-validation curve sets a coefficient's epoch count.
CV_FEATURE_SET = "phys"
#: The envelope comparison's feature set (the thesis' complex longitudinal set).
ENVELOPE_FEATURE_SET = LONGITUDINAL_FS2


def config_hash(doc, n):
    """The first ``n`` hex digits of the SHA-256 of a JSON document (keys sorted)."""
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:n]


@dataclass(frozen=True, eq=False)
class ModelSpec:
    """One model to train: what it learns, from what, and how.

    Attributes
    ----------
    kind : {'features', 'envelope'}
        The comparison it belongs to.
    coefficient : str
        ``CD``, ``CL``, ``Cm``, ``CY``, ``Cl`` or ``Cn``.
    feature_set : str
        The feature set's name (``long_fs2``, ``sel_CD``...).
    choice : str
        The feature-set choice it was built from (``fs1``, ``fs2``, ``phys``, ``sel``).
    features : dict
        The feature set as plain data (:meth:`FeatureSet.to_dict`): specs travel to
        worker processes and Ray tasks.
    train_points : tuple of str or None
        The training manoeuvres (None: every training manoeuvre of the coefficient).
    train : dict
        Training settings (epochs, patience, batch size, seed, network...).
    data_key : dict
        What the modelling data depend on (:class:`sysid.compare.stages.ModellingData`).
    case : str or None
        The envelope case (``kind == 'envelope'``).
    training_data : {'per_type', 'global'}
        The coefficient's own manoeuvre types or every training manoeuvre
        (:func:`~sysid.identification.datasets.coefficient_data`).
    seed : int or None
        The seed whose data it trains on (a run over several seeds).
    code : str
        The code fingerprint its key holds (:func:`sysid.provenance.code_fingerprint`,
        scope ``model``); empty: the fingerprint of the code running now.
    """

    kind: str
    coefficient: str
    feature_set: str
    choice: str
    features: dict
    train_points: tuple | None
    train: dict
    data_key: dict = field(repr=False)
    case: str | None = None
    seed: int | None = None
    code: str = ""
    training_data: str = "per_type"

    @cached_property
    def config_key(self):
        """The settings key (16 hex digits): what the training is told, without the code."""
        doc = {"data": self.data_key, "coefficient": self.coefficient,
               "target": COEFFICIENTS[self.coefficient][0], "features": self.features,
               "train_points": (None if self.train_points is None
                                else list(self.train_points)),
               "training": self.train}
        if self.training_data != "per_type":     # the thesis' keys stay what they were
            doc["training_data"] = self.training_data
        return config_hash(doc, 16)

    @cached_property
    def key(self):
        """The cache key (16 hex digits): :attr:`config_key` and the code fingerprint."""
        return config_hash({"config": self.config_key,
                            "code": self.code or code_fingerprint("model")}, 16)

    @property
    def family(self):
        """``'network'`` or ``'structured'`` (:mod:`sysid.identification.families`)."""
        return self.train.get("family", "network")

    @property
    def target(self):
        """The target column of the coefficient (``cd``, ``cm_ref``...)."""
        return COEFFICIENTS[self.coefficient][0]

    @property
    def name(self):
        """The model's name within its comparison: the case or the feature set."""
        return self.case if self.kind == "envelope" else self.feature_set

    @property
    def label(self):
        """``'features CD long_fs2 s0'``: short, for progress lines."""
        seed = f" s{self.seed}" if self.seed is not None else ""
        return f"{self.kind} {self.coefficient} {self.name}{seed}"

    def feature_set_obj(self):
        """The :class:`FeatureSet` of ``features``."""
        return FeatureSet.from_dict(self.features)

    def with_seed(self, seed):
        """The same spec, labelled with the seed whose data it trains on (same key)."""
        return ModelSpec(self.kind, self.coefficient, self.feature_set, self.choice,
                         self.features, self.train_points, self.train, self.data_key,
                         self.case, seed, self.code, self.training_data)

    def data(self, data):
        """The :class:`~sysid.identification.datasets.CoefficientData` it trains and is
        scored on, from a modelling data set."""
        from ..identification.datasets import coefficient_data

        return coefficient_data(data, self.coefficient, self.train_points, self.training_data)


def feature_sets_of(coef, choices, selected, absent=(), effects=()):
    """``(choice, FeatureSet)`` of coefficient ``coef`` for the run's ``choices``;
    ``selected`` maps a coefficient to its stepwise-selected set (choice ``sel``).
    ``absent``: surfaces the aircraft lacks (the data key's ``absent``,
    :func:`~sysid.identification.features.absent_surfaces`); a set drops the features
    that read them. ``effects``: the aircraft's declared aerodynamic effects (the data
    key's ``effects``); a set gains their terms
    (:meth:`~sysid.identification.features.FeatureSet.with_effects`)."""
    group = COEFFICIENTS[coef][2]
    out = []
    for c in choices:
        if c == "sel":
            if coef in selected:
                out.append((c, selected[coef].for_aircraft(group, absent, effects)))
        else:
            out.append((c, _registered_set(group, c).for_aircraft(group, absent, effects)))
    return out


def absent_of(data_key):
    """The surfaces the aircraft of a seed's data lacks: its key's ``absent`` (none for
    the F-16, whose keys carry no such entry)."""
    return tuple(data_key.get("absent", ()))


def effects_of(data_key):
    """The aerodynamic effects the data of a seed declare: its key's ``effects`` (none
    for the F-16, whose keys carry no such entry)."""
    return tuple(data_key.get("effects", ()))


def envelope_cases(campaign):
    """``{case: training points or None (every training manoeuvre)}`` of the campaign."""
    if not campaign.cases:
        raise CompareError(f"campaign {campaign.name!r} defines no cases for the "
                           "envelope comparison; add [cases] to its definition.")
    every = {p.name for p in campaign.points
             if p.role == "train" and p.manoeuvre in COEFFICIENTS["Cm"][1]}
    # A case of every training manoeuvre is the feature-set model itself: the same key,
    # so it is trained once.
    return {case: None if set(members) == every else tuple(sorted(members))
            for case, members in campaign.cases.items()}


def model_specs(campaign, comparisons, data_key, train_cfg, choices=("fs1", "fs2"),
                selected=None, epochs_of=None, coefficients=None, seed=None,
                training_data="per_type"):
    """The models of one seed's run, as :class:`ModelSpec` (in report order).

    Parameters
    ----------
    campaign : Campaign
    comparisons : sequence of {'features', 'envelope'}
    data_key : dict
        What the seed's modelling data depend on.
    train_cfg : dict
        Training settings, with the seed.
    choices : sequence of str
        Feature-set choices per coefficient.
    selected : dict, optional
        Coefficient -> stepwise-selected :class:`FeatureSet`.
    epochs_of : dict, optional
        ``("features", coefficient)`` / ``(curve_label(structured choice), coefficient)``
        / ``("envelope", case)`` -> the epoch count chosen for it (default:
        ``train_cfg['epochs']``; a structured model without its own count takes the
        coefficient's).
    coefficients : sequence of str, optional
        Only these coefficients' feature-set models.
    seed : int, optional
        Label of the specs (:attr:`ModelSpec.seed`); not part of the key.
    training_data : {'per_type', 'global'}
        The feature-set models' training data (the envelope cases keep theirs).
    """
    selected = selected or {}
    epochs_of = epochs_of or {}
    rows = []
    if "features" in comparisons:
        for coef in coefficients or COEFFICIENTS:
            for choice, fs in feature_sets_of(coef, choices, selected, absent_of(data_key),
                                              effects_of(data_key)):
                own = (curve_label(choice), coef) if choice in STRUCTURED_VARIANTS else None
                rows.append(("features", coef, fs, choice, None, None,
                             epochs_of.get(own, epochs_of.get(("features", coef)))))
    if "envelope" in comparisons:
        for case, points in envelope_cases(campaign).items():
            rows.append(("envelope", "Cm", ENVELOPE_FEATURE_SET.for_aircraft(
                             "longitudinal", absent_of(data_key), effects_of(data_key)),
                         "fs2", case, points,
                         epochs_of.get(("envelope", case)) if points
                         else epochs_of.get(("features", "Cm"))))
    specs = []
    for kind, coef, fs, choice, case, points, chosen in rows:
        cfg = training_of(choice, train_cfg)
        if chosen is not None:
            cfg["epochs"] = int(chosen)
        specs.append(ModelSpec(kind, coef, fs.name, choice, fs.to_dict(), points, cfg,
                               data_key, case, seed,
                               training_data=training_data if kind == "features"
                               else "per_type"))
    return specs


def unique_specs(specs):
    """The first spec of each key, in order."""
    seen, out = set(), []
    for s in specs:
        if s.key not in seen:
            seen.add(s.key)
            out.append(s)
    return out
