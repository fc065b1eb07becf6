"""Identification of the aerodynamic coefficients from preprocessed data.

:mod:`~sysid.identification.features` (feature sets: the thesis' tables and safe user
expressions), :mod:`~sysid.identification.datasets` (per-coefficient training and
validation sets), :mod:`~sysid.identification.regressor` (the Keras coefficient
regressor), :mod:`~sysid.identification.metrics` (MSE, MAE, R², Theil U...) and
:mod:`~sysid.identification.baselines` (OLS, stepwise and orthogonal-function models).
"""

from .baselines import (
                        MOFRegressor,
                        OLSRegressor,
                        StepwiseRegressor,
                        predicted_squared_error,
)
from .datasets import COEFFICIENTS, CoefficientData, coefficient_data
from .features import FEATURE_SETS, FeatureSet, custom, feature_set
from .metrics import METRICS, score
from .regressor import CoefficientRegressor, ModelError, build_network

__all__ = ["COEFFICIENTS", "CoefficientData", "coefficient_data", "FEATURE_SETS",
           "FeatureSet", "custom", "feature_set", "METRICS", "score",
           "CoefficientRegressor", "ModelError", "build_network", "OLSRegressor",
           "StepwiseRegressor", "MOFRegressor", "predicted_squared_error"]
