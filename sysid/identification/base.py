"""The estimator base of the identification regressors, on scikit-learn's model.

Every coefficient model (:class:`~sysid.identification.regressor.CoefficientRegressor`
and the baselines of :mod:`~sysid.identification.baselines`) derives from
:class:`BaseRegressor` and follows scikit-learn's rules: ``__init__`` only stores its
arguments under their own names, learned state ends in ``_`` and is set by ``fit``
(which returns ``self``). The base gives them, from the ``__init__`` signature alone:

* :meth:`BaseRegressor.get_params` / :meth:`BaseRegressor.set_params`;
* :func:`clone`, a new unfitted estimator with the same parameters;
* :func:`check_is_fitted`, the one "not fitted yet" error;
* :meth:`BaseRegressor.validated_xy` / :meth:`BaseRegressor.validated_x`, the validated
  feature matrix and target (through :mod:`~sysid.identification.validation`), the
  public way for code outside the estimator (e.g. stacked training) to get them.

The parameters are read from the signature (as scikit-learn's ``_get_param_names``),
so a new parameter needs no list kept beside ``__init__``.
"""

import copy
import inspect

from . import validation
from .features import FeatureSet, feature_set
from .networks import ModelError

__all__ = ["BaseRegressor", "clone", "check_is_fitted"]


def check_is_fitted(estimator, attributes):
    """Raise unless ``estimator`` has been fitted (or loaded).

    Parameters
    ----------
    estimator : object
    attributes : str or sequence of str
        Fitted attributes (ending in ``_``) that must all be set on the instance, e.g.
        ``"model_"``. Looked up in the instance's own ``__dict__`` (as scikit-learn
        does), so a property ending in ``_`` that itself checks fitting cannot recurse.

    Raises
    ------
    ModelError
        Naming the estimator's class and saying to call ``fit``.
    """
    if isinstance(attributes, str):
        attributes = (attributes,)
    state = vars(estimator)
    if not all(a in state for a in attributes):
        raise ModelError(f"this {type(estimator).__name__} is not fitted yet; call fit "
                         "first (or load a saved model).")


def _copy_param(value):
    # A FeatureSet is frozen: share it (a registered set stays the registered object);
    # anything else is deep-copied, as scikit-learn's clone does, so that mutating the
    # clone's list or array parameters cannot reach the original.
    return value if isinstance(value, FeatureSet) else copy.deepcopy(value)


def clone(estimator):
    """A new, unfitted estimator of the same class with the same parameters.

    Parameters
    ----------
    estimator : BaseRegressor

    Returns
    -------
    BaseRegressor
        ``type(estimator)(**params)`` with the constructor arguments as stored on
        ``estimator`` (the feature set object itself, not its dict); no fitted state.

    Raises
    ------
    ModelError
        ``estimator`` is not a :class:`BaseRegressor`.
    """
    if not isinstance(estimator, BaseRegressor):
        raise ModelError(f"clone needs an identification regressor, got "
                         f"{type(estimator).__name__}.")
    return type(estimator)(**{name: _copy_param(getattr(estimator, name))
                              for name in estimator._get_param_names()})


class BaseRegressor:
    """Parameter handling and validated inputs shared by the coefficient regressors.

    Subclasses take ``features`` (a :class:`~sysid.identification.features.FeatureSet`
    or the name of one) and ``target`` (a column name) among their ``__init__``
    arguments, store every argument unchanged under its own name, and accept no
    ``*args``/``**kwargs`` (the parameters must be knowable from the signature).
    """

    @classmethod
    def _get_param_names(cls):
        """Constructor argument names, in signature order (scikit-learn's rule)."""
        init = cls.__init__
        if init is object.__init__:
            return ()
        names = []
        for p in list(inspect.signature(init).parameters.values())[1:]:
            if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                raise ModelError(f"{cls.__name__}.__init__ must name its parameters; "
                                 f"*args/**kwargs ({p.name!r}) cannot be introspected.")
            names.append(p.name)
        return tuple(names)

    def get_params(self, deep=False):
        """Constructor arguments, JSON-serialisable.

        Parameters
        ----------
        deep : bool
            Accepted for scikit-learn's interface; these estimators hold no
            sub-estimators, so it changes nothing.

        Returns
        -------
        dict
            Every ``__init__`` argument in signature order, except that the feature set
            comes last, as its :meth:`~sysid.identification.features.FeatureSet.to_dict`
            (the layout of the ``params`` of saved models). :meth:`set_params` and
            :meth:`from_params` accept this dict back.
        """
        p = {k: getattr(self, k) for k in self._get_param_names() if k != "features"}
        p["features"] = feature_set(self.features).to_dict()
        return p

    @classmethod
    def _decode_params(cls, params):
        """``params`` with a feature-set dict (as :meth:`get_params` gives) made a FeatureSet."""
        params = dict(params)
        if isinstance(params.get("features"), dict):
            params["features"] = FeatureSet.from_dict(params["features"])
        return params

    def set_params(self, **params):
        """Set constructor arguments; returns ``self``.

        A fitted estimator keeps its fitted state (scikit-learn's rule); refit it, or
        :func:`clone` it first, for the new values to take effect. ``features`` may be
        given as the dict :meth:`get_params` returns.

        Raises
        ------
        ModelError
            An unknown parameter name (the message names it and the valid ones).
        """
        valid = self._get_param_names()
        unknown = sorted(set(params) - set(valid))
        if unknown:
            raise ModelError(f"{type(self).__name__} has no parameter(s) {unknown}; valid: "
                             f"{', '.join(valid)}.")
        for k, v in self._decode_params(params).items():
            setattr(self, k, v)
        return self

    @classmethod
    def from_params(cls, params):
        """A new unfitted estimator from a :meth:`get_params` dict (the inverse).

        Raises
        ------
        ModelError
            An unknown parameter name.
        """
        valid = cls._get_param_names()
        unknown = sorted(set(params) - set(valid))
        if unknown:
            raise ModelError(f"{cls.__name__} has no parameter(s) {unknown}; valid: "
                             f"{', '.join(valid)}.")
        return cls(**cls._decode_params(params))

    def _check_fitted(self):
        """:func:`check_is_fitted` on the subclass' ``_FITTED_ATTRIBUTE``."""
        check_is_fitted(self, self._FITTED_ATTRIBUTE)

    def validated_xy(self, data, reset=False):
        """The validated feature matrix and target of ``data``.

        Parameters
        ----------
        data : pandas.DataFrame
            The feature-set inputs and the ``target`` column.
        reset : bool
            Record ``n_features_in_`` and ``feature_names_in_`` on the estimator (a fit
            does; scikit-learn's ``reset``). False changes nothing on the estimator.

        Returns
        -------
        x : ndarray, shape (n, n_features), float64
            Columns in the feature set's order, each in its expression's units.
        y : ndarray, shape (n,), float64
            The target, in its column's units.

        Raises
        ------
        FeatureError, ModelError
            As :func:`~sysid.identification.validation.feature_matrix` and
            :func:`~sysid.identification.validation.target_vector`.
        """
        fs = feature_set(self.features)
        x = validation.feature_matrix(fs, data)
        y = validation.target_vector(data, self.target)
        if reset:
            self.n_features_in_ = x.shape[1]
            self.feature_names_in_ = tuple(fs.names)
        return x, y

    def validated_x(self, data):
        """The validated feature matrix of ``data`` for prediction (no target needed).

        Once fitted, the feature set must still give the features it was fitted on.

        Returns
        -------
        ndarray, shape (n, n_features), float64

        Raises
        ------
        FeatureError, ModelError
            As :func:`~sysid.identification.validation.feature_matrix`; also the feature
            names differ from ``feature_names_in_`` (e.g. after ``set_params(features=...)``
            without a refit).
        """
        fs = feature_set(self.features)
        expected = vars(self).get("feature_names_in_")
        if expected is not None:
            validation.check_feature_names(fs.names, expected, type(self).__name__)
        return validation.feature_matrix(fs, data)
