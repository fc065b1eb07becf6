"""Deep ensembles: K networks from independent seeds, their mean and their spread.

:class:`EnsembleRegressor` clones one unfitted network (plain
:class:`~sysid.identification.regressor.CoefficientRegressor` or structured
:class:`~sysid.identification.structured.StructuredRegressor`) into ``n_members``
members whose seeds are drawn independently from the ensemble's ``seed``
(:func:`member_seeds`: ensembles of different run seeds share no member). Each member
draws its own initial weights, shuffle and early-stopping manoeuvres from its seed, so
the members differ where the data do not pin them down: away from the training data.
They train in stacks (:func:`~sysid.identification.stacked.stack_groups`), as one
computation where their row counts allow.

The prediction is the members' mean; :meth:`EnsembleRegressor.predict_std` is their
sample standard deviation (``ddof=1``), the model's own estimate of its error.
:func:`uncertainty_scores` judges that estimate against the truth: the share of samples
whose truth lies within ``mean +- 2 sigma`` and the rank correlation of ``sigma`` with
``|error|``.
"""

import json
from pathlib import Path

import numpy as np

from ..io import write_json
from . import validation
from .base import BaseRegressor, check_is_fitted, clone
from .metrics import score as score_all
from .networks import ModelError
from .families import FAMILIES
from .stacked import fit_stacked, stack_groups

__all__ = ["EnsembleRegressor", "NumpyEnsemble", "member_seeds", "uncertainty_scores",
           "MEMBER_CLASSES"]

#: Member classes an ensemble saves and loads, by class name (the network families).
MEMBER_CLASSES = {cls.__name__: cls for cls in FAMILIES.values()}


def member_seeds(seed, n_members):
    """The members' seeds: ``n_members`` independent 31-bit integers drawn from ``seed``.

    Parameters
    ----------
    seed : int
        The ensemble's seed (e.g. the run seed).
    n_members : int

    Returns
    -------
    list of int
        Distinct for distinct ``(seed, k)`` (``numpy.random.SeedSequence([seed, k])``),
        so the ensembles of run seeds 0, 1 and 2 are independent of each other.
    """
    return [int(np.random.SeedSequence([int(seed), k]).generate_state(1)[0] >> 1)
            for k in range(int(n_members))]


def uncertainty_scores(y_true, mean, std, k=2.0):
    """How well a predicted spread describes the error.

    Parameters
    ----------
    y_true, mean, std : array_like, shape (n,)
        The truth, the ensemble's mean and its standard deviation (same units).
    k : float
        Width of the band in standard deviations.

    Returns
    -------
    dict
        ``coverage``: share of samples with ``|mean - y_true| <= k * std``;
        ``spearman``: rank correlation of ``std`` with ``|mean - y_true|`` (nan when
        either is constant); ``mean_std`` and ``rmse`` (units of y); ``n``.

    Raises
    ------
    ModelError
        Shapes differ, a value is not finite, or a standard deviation is negative.
    """
    from scipy.stats import spearmanr

    y, m, s = (np.asarray(a, float) for a in (y_true, mean, std))
    if not (y.shape == m.shape == s.shape and y.ndim == 1 and y.size):
        raise ModelError(f"uncertainty_scores needs three 1-D arrays of one length; got "
                         f"shapes {y.shape}, {m.shape}, {s.shape}.")
    if not (np.isfinite(y).all() and np.isfinite(m).all() and np.isfinite(s).all()):
        raise ModelError("uncertainty_scores got NaN/inf values.")
    if (s < 0).any():
        raise ModelError("uncertainty_scores got a negative standard deviation.")
    err = np.abs(m - y)
    rho = (float(spearmanr(s, err).statistic) if np.ptp(s) > 0 and np.ptp(err) > 0
           else float("nan"))
    return {"coverage": float(np.mean(err <= k * s)), "spearman": rho,
            "mean_std": float(np.mean(s)), "rmse": float(np.sqrt(np.mean(err ** 2))),
            "n": int(y.size)}


class EnsembleRegressor(BaseRegressor):
    """``n_members`` clones of one network, from independent seeds.

    Parameters
    ----------
    estimator : CoefficientRegressor or StructuredRegressor
        The unfitted member (its ``seed`` is replaced by each member's).
    n_members : int
        Members (K >= 2, for a spread).
    seed : int
        Draws the members' seeds (:func:`member_seeds`).

    Attributes
    ----------
    members_ : list of fitted estimators
    member_seeds_ : list of int
    n_features_in_, feature_names_in_
        The members'.
    """

    _FITTED_ATTRIBUTE = "members_"

    def __init__(self, estimator, n_members=5, seed=0):
        self.estimator = estimator
        self.n_members = n_members
        self.seed = seed

    @property
    def features(self):
        """The members' feature set (their terms, for structured members)."""
        return self.estimator.features

    @property
    def target(self):
        """The column the members learn."""
        return self.estimator.target

    def get_params(self, deep=False):
        """``{"estimator": {"class", "params"}, "n_members", "seed"}``, JSON-ready."""
        est = self.estimator
        return {"estimator": {"class": type(est).__name__, "params": est.get_params()},
                "n_members": self.n_members, "seed": self.seed}

    @classmethod
    def _decode_params(cls, params):
        params = dict(params)
        est = params.get("estimator")
        if isinstance(est, dict):
            name = est.get("class")
            if name not in MEMBER_CLASSES:
                raise ModelError(f"unknown ensemble member class {name!r}; valid: "
                                 f"{', '.join(MEMBER_CLASSES)}.")
            params["estimator"] = MEMBER_CLASSES[name].from_params(est["params"])
        return params

    def _members(self):
        if not isinstance(self.estimator, tuple(MEMBER_CLASSES.values())):
            raise ModelError(f"an ensemble's estimator must be one of "
                             f"{', '.join(MEMBER_CLASSES)}, got "
                             f"{type(self.estimator).__name__}.")
        if int(self.n_members) < 2:
            raise ModelError(f"an ensemble needs at least 2 members for a spread, got "
                             f"n_members={self.n_members!r}.")
        seeds = member_seeds(self.seed, self.n_members)
        return [clone(self.estimator).set_params(seed=s) for s in seeds], seeds

    def fit(self, data, progress=None):
        """Train every member on ``data`` (stacked where their row counts allow).

        Returns
        -------
        self
        """
        members, seeds = self._members()
        for group in stack_groups(members, data):
            fit_stacked([members[i] for i in group], data, progress=progress)
        return self.set_fitted_state(members, seeds)

    def set_fitted_state(self, members, seeds):
        """Install fitted members (the training code's and :meth:`load`'s way); returns self."""
        self.members_ = list(members)
        self.member_seeds_ = [int(s) for s in seeds]
        self.n_features_in_ = self.members_[0].n_features_in_
        self.feature_names_in_ = self.members_[0].feature_names_in_
        return self

    def validated_xy(self, data, reset=False):
        """The members' validated inputs and target (see :meth:`BaseRegressor.validated_xy
        <sysid.identification.base.BaseRegressor.validated_xy>`)."""
        return self.estimator.validated_xy(data, reset=False)

    def predict_members(self, data):
        """Every member's prediction, shape ``(n_members, n_samples)``."""
        check_is_fitted(self, "members_")
        return np.stack([m.predict(data) for m in self.members_])

    def predict(self, data):
        """The members' mean, shape (n_samples,)."""
        return self.predict_members(data).mean(axis=0)

    def predict_std(self, data):
        """The members' sample standard deviation (``ddof=1``), shape (n_samples,)."""
        return self.predict_members(data).std(axis=0, ddof=1)

    def evaluate(self, data):
        """Every metric of :mod:`~sysid.identification.metrics` of the mean, with the
        :func:`uncertainty_scores` of the spread (``coverage``, ``spearman``,
        ``mean_std``)."""
        y = validation.target_vector(data, self.target)
        p = self.predict_members(data)
        out = score_all(y, p.mean(axis=0))
        unc = uncertainty_scores(y, p.mean(axis=0), p.std(axis=0, ddof=1))
        out.update({k: unc[k] for k in ("coverage", "spearman", "mean_std")})
        return out

    def score(self, data):
        """Coefficient of determination R^2 of the mean."""
        return self.evaluate(data)["r2"]

    @property
    def n_params_(self):
        """Weights and biases of all members."""
        check_is_fitted(self, "members_")
        return int(sum(m.n_params_ for m in self.members_))

    def to_numpy(self):
        """The fitted ensemble as a :class:`NumpyEnsemble` (every member in NumPy)."""
        check_is_fitted(self, "members_")
        return NumpyEnsemble([m.to_numpy() for m in self.members_])

    def save(self, folder):
        """Save into ``folder``: ``ensemble.json`` and ``member_<k>/`` per member."""
        from ..provenance import provenance

        check_is_fitted(self, "members_")
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        for k, m in enumerate(self.members_):
            m.save(folder / f"member_{k}")
        write_json(folder / "ensemble.json",
                   {"params": self.get_params(), "member_seeds": self.member_seeds_,
                    "provenance": provenance()}, indent=1)
        return folder

    @classmethod
    def load(cls, folder):
        """Load an ensemble saved by :meth:`save`; it predicts identically."""
        folder = Path(folder)
        try:
            meta = json.loads((folder / "ensemble.json").read_text())
        except (OSError, ValueError) as err:
            raise ModelError(f"cannot load the ensemble in {folder}: {err}. Delete the "
                             "folder to retrain it.") from None
        ens = cls.from_params(meta["params"])
        member_cls = type(ens.estimator)
        members = [member_cls.load(folder / f"member_{k}")
                   for k in range(len(meta["member_seeds"]))]
        return ens.set_fitted_state(members, meta["member_seeds"])


class NumpyEnsemble:
    """A fitted ensemble in NumPy: its members' ``predict`` averaged.

    Flown by :class:`~sysid.identification.simulation.IdentifiedAeroModel` through
    :meth:`predict` (the mean); each of :attr:`members` can be flown alone, for the
    band of the simulated responses.
    """

    def __init__(self, members):
        self.members = list(members)

    @property
    def features(self):
        return self.members[0].features

    def predict_members(self, data):
        """Shape ``(n_members, n)``."""
        return np.stack([m.predict(data) for m in self.members])

    def predict(self, data):
        """The members' mean, shape (n,)."""
        return self.predict_members(data).mean(axis=0)

    def predict_std(self, data):
        """The members' sample standard deviation, shape (n,)."""
        return self.predict_members(data).std(axis=0, ddof=1)
