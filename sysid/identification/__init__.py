"""Identification of the aerodynamic coefficients from preprocessed data.

Data: :mod:`~sysid.identification.datasets` (per-coefficient training and validation
sets), :mod:`~sysid.identification.features` (feature sets: the thesis' tables and safe
user expressions) and :mod:`~sysid.identification.validation` (the one validator of
feature matrices and targets).

Estimators, all on :mod:`~sysid.identification.base` (scikit-learn's rules:
``get_params``/``set_params``, :func:`clone`, :func:`check_is_fitted`), their families
by name in :mod:`~sysid.identification.families`:
:mod:`~sysid.identification.regressor` (the Keras coefficient regressor, with
:mod:`~sysid.identification.networks` and :mod:`~sysid.identification.stacked`: several
networks trained as one computation), :mod:`~sysid.identification.structured` (structured
networks: a stability-derivative model whose derivatives a network computes),
:mod:`~sysid.identification.ensemble` (deep ensembles: members from independent seeds,
their mean and spread) and :mod:`~sysid.identification.baselines` (OLS,
stepwise and orthogonal-function models).

Selection: :mod:`~sysid.identification.candidates` (candidate term libraries),
:mod:`~sysid.identification.forward` (the one forward-selection loop),
:mod:`~sysid.identification.selection` (feature-set selection by grouped CV) and
:mod:`~sysid.identification.crossval` (grouped CV of the epoch count).

Scoring: :mod:`~sysid.identification.metrics` (MSE, MAE, R², Theil U...),
:mod:`~sysid.identification.derivatives` (local derivatives of a model and of the
plant),
:mod:`~sysid.identification.simulation` (proof of match: the models flown) and
:mod:`~sysid.identification.qualification` (the FAA Part 60 tolerances of a flown
record).
"""

from .baselines import (
                        MOFRegressor,
                        OLSRegressor,
                        StepwiseRegressor,
                        predicted_squared_error,
)
from .base import BaseRegressor, check_is_fitted, clone
from .datasets import COEFFICIENTS, CoefficientData, coefficient_data
from .ensemble import EnsembleRegressor
from .features import FEATURE_SETS, FeatureSet, custom, feature_set
from .metrics import METRICS, score
from .regressor import CoefficientRegressor, ModelError, build_network
from .structured import StructuredRegressor

__all__ = ["COEFFICIENTS", "CoefficientData", "coefficient_data", "FEATURE_SETS",
           "FeatureSet", "custom", "feature_set", "METRICS", "score",
           "CoefficientRegressor", "StructuredRegressor", "EnsembleRegressor",
           "ModelError", "build_network", "OLSRegressor", "StepwiseRegressor",
           "MOFRegressor", "predicted_squared_error", "BaseRegressor", "clone",
           "check_is_fitted"]
