"""Aircraft parameters of the reference F-16 model."""

from dataclasses import dataclass, fields, replace

import numpy as np

from .errors import InputError
from .units import G_DYNAMICS_FPS2

__all__ = ["AircraftParams", "DEFAULT_PARAMS"]


@dataclass(frozen=True, eq=False)
class AircraftParams:
    """Mass, inertia, geometry and c.g. of the aircraft (defaults: the reference model).

    Any numeric field may be an array that broadcasts against the batch shape of the
    states, so that, for example, every row of a batch can have its own weight and c.g.
    (see :meth:`with_weight`).

    Attributes
    ----------
    mass_slug : float or ndarray
        Mass (slug). 636.94 slug = 9295.4 kg, a weight of 20,490 lbf at g = 32.17.
    jx_slugft2, jy_slugft2, jz_slugft2, jxz_slugft2 : float
        Moments and product of inertia (slug ft^2).
    s_ft2, b_ft, cbar_ft : float
        Wing area, span and mean aerodynamic chord.
    xcg_ref, xcg : float or ndarray
        Aerodynamic reference point and c.g., fractions of cbar, aft positive.
    heng_slugft2ps : float
        Engine angular momentum (slug ft^2/s). The reference model uses 0.
    thrust_idle_lbf, thrust_max_lbf : float
        Thrust range accepted by the trim (the reference trim's bounds).
    """

    mass_slug: float = 636.94
    jx_slugft2: float = 9496.0
    jy_slugft2: float = 55814.0
    jz_slugft2: float = 63100.0
    jxz_slugft2: float = 982.0
    s_ft2: float = 300.0
    b_ft: float = 30.0
    cbar_ft: float = 11.32
    xcg_ref: float = 0.35
    xcg: float = 0.30
    heng_slugft2ps: float = 0.0
    thrust_idle_lbf: float = 1000.0
    thrust_max_lbf: float = 19000.0

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            arr = np.asarray(v, dtype=float)
            if np.isnan(arr).any():
                raise InputError(f"AircraftParams.{f.name} contains NaN.")
            if arr.ndim:
                arr = arr.copy()
                arr.setflags(write=False)
                object.__setattr__(self, f.name, arr)
        if np.any(np.asarray(self.mass_slug) <= 0):
            raise InputError("AircraftParams.mass_slug must be positive (slug).")
        for name in ("jx_slugft2", "jy_slugft2", "jz_slugft2", "s_ft2", "b_ft", "cbar_ft"):
            if np.any(np.asarray(getattr(self, name)) <= 0):
                raise InputError(f"AircraftParams.{name} must be positive.")
        object.__setattr__(self, "_batched", tuple(
            f.name for f in fields(self) if np.ndim(getattr(self, f.name))))

    @property
    def weight_lbf(self):
        """Weight (lbf) at the plant's gravity, 32.17 ft/s^2."""
        return self.mass_slug * G_DYNAMICS_FPS2

    @property
    def batched_fields(self):
        """Names of the fields that hold arrays (per-row values)."""
        return self._batched

    def with_weight(self, weight_lbf=None, xcg=None):
        """Copy with another weight (lbf, converted at g = 32.17) and/or c.g. (fraction of cbar)."""
        kw = {}
        if weight_lbf is not None:
            kw["mass_slug"] = np.asarray(weight_lbf, dtype=float) / G_DYNAMICS_FPS2
        if xcg is not None:
            kw["xcg"] = xcg
        return replace(self, **kw)

    def replace(self, **changes):
        """Copy with some fields changed (:func:`dataclasses.replace`)."""
        return replace(self, **changes)

    def _scalars(self):
        """Every field as a Python float (cached), or None when some field is an array."""
        cached = self.__dict__.get("_scalar_cache", False)
        if cached is False:
            cached = None if self._batched else {
                f.name: float(getattr(self, f.name)) for f in fields(self)}
            object.__setattr__(self, "_scalar_cache", cached)
        return cached

    def broadcast_flat(self, batch_shape):
        """Dict of every field, array-valued ones broadcast to ``batch_shape`` and raveled."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        for name in self._batched:
            try:
                out[name] = np.broadcast_to(out[name], batch_shape).ravel()
            except ValueError:
                raise InputError(
                    f"AircraftParams.{name} has shape {np.shape(out[name])}, which does not "
                    f"broadcast to the batch shape {batch_shape}."
                ) from None
        return out


DEFAULT_PARAMS = AircraftParams()
