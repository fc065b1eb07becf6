"""The network families a comparison trains, by name: the one registry of their classes.

``network`` is the plain :class:`~sysid.identification.regressor.CoefficientRegressor`,
``structured`` the :class:`~sysid.identification.structured.StructuredRegressor`. A
training-settings dict names its family under ``"family"`` (absent: ``network``, so the
settings of every plain model stay what they were); :func:`make` builds the estimator,
:func:`load` reads a saved one back.
"""

from .networks import ModelError
from .regressor import CoefficientRegressor
from .structured import StructuredRegressor

__all__ = ["FAMILIES", "family_of", "make", "load"]

#: Family name -> estimator class.
FAMILIES = {"network": CoefficientRegressor, "structured": StructuredRegressor}


def family_of(settings):
    """The family a training-settings dict names (``'network'`` when it names none).

    Raises
    ------
    ModelError
        An unknown family (the valid ones named).
    """
    family = settings.get("family", "network")
    if family not in FAMILIES:
        raise ModelError(f"unknown model family {family!r}; valid: {', '.join(FAMILIES)}.")
    return family


def make(features, target, settings):
    """The unfitted estimator of ``settings`` (its ``family`` and constructor arguments)."""
    params = {k: v for k, v in settings.items() if k != "family"}
    return FAMILIES[family_of(settings)](features, target, **params)


def load(settings, folder):
    """A model of ``settings``' family saved in ``folder``."""
    return FAMILIES[family_of(settings)].load(folder)
