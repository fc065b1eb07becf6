"""The plant's containers and vector layouts, defined once.

Every array layout of the package is named here, so that no module indexes a state,
control or kernel row by a bare number:

* :class:`State` (12 rigid-body states, the reference state vector) and
  :class:`Controls` (thrust, three surfaces, flap): their field order *is* the layout;
  :class:`StateIndex` and :class:`ControlIndex` name the positions on a last axis
  (``x[..., StateIndex.alpha_rad]``).
* The reference kernel's 18-vectors (:func:`~f16_model.dynamics.nlplant`): the input
  is states, controls, fi_flag (:data:`XU_STATES`, :data:`XU_CONTROLS`,
  :data:`XU_FI_FLAG`); the output is the 12 state derivatives, then
  :data:`OUTPUT_NAMES` (:class:`OutputIndex`).
* The augmented state :func:`~f16_model.simulate.simulate` integrates: the 12 plant
  states, the three surface actuators, the flap and its lead-lag filter state
  (:data:`SIM_PLANT`, :data:`SIM_SURFACES`, :data:`SIM_LEF`, :data:`SIM_LEF_FILTER`).

Shape convention (used throughout the package): samples or time first, channels last,
batches as leading axes. A container's fields are arrays of one common batch shape
(scalars broadcast); its :meth:`to_array` stacks them on a last axis.
"""

from dataclasses import dataclass, fields
from enum import IntEnum

import numpy as np

from .errors import InputError

__all__ = [
    "State", "Controls", "Coefficients", "STATE_NAMES", "CONTROL_NAMES", "OUTPUT_NAMES",
    "N_STATES", "N_CONTROLS", "StateIndex", "ControlIndex", "OutputIndex", "SURFACES",
    "N_XU", "XU_STATES", "XU_CONTROLS", "XU_FI_FLAG",
    "N_SIM_ROWS", "SIM_PLANT", "SIM_SURFACES", "SIM_LEF", "SIM_LEF_FILTER",
]


class _Vector:
    """Mixin: a frozen dataclass of equally shaped arrays, stackable on a last axis."""

    @classmethod
    def names(cls):
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_array(cls, arr):
        """Build from an array whose last axis holds the fields in order."""
        arr = np.asarray(arr, dtype=float)
        n = len(fields(cls))
        if arr.shape[-1:] != (n,):
            raise InputError(f"{cls.__name__}.from_array needs a last axis of {n}, got "
                             f"shape {arr.shape}.")
        return cls(*np.moveaxis(arr, -1, 0))

    def to_array(self):
        """Stack the fields on a new last axis: shape ``batch + (n_fields,)``."""
        vals = np.broadcast_arrays(*[np.asarray(getattr(self, n), float) for n in self.names()])
        return np.stack(vals, axis=-1)

    @property
    def shape(self):
        return np.broadcast_shapes(*[np.shape(getattr(self, n)) for n in self.names()])

    def __getitem__(self, key):
        arr = self.to_array()
        return type(self).from_array(arr[key])

    def replace(self, **changes):
        from dataclasses import replace
        return replace(self, **changes)


@dataclass(frozen=True, eq=False)
class State(_Vector):
    """The 12 states of the plant (order of the reference state vector)."""

    npos_ft: np.ndarray = 0.0
    epos_ft: np.ndarray = 0.0
    alt_ft: np.ndarray = 0.0
    phi_rad: np.ndarray = 0.0
    theta_rad: np.ndarray = 0.0
    psi_rad: np.ndarray = 0.0
    vt_fps: np.ndarray = 500.0
    alpha_rad: np.ndarray = 0.0
    beta_rad: np.ndarray = 0.0
    p_rps: np.ndarray = 0.0
    q_rps: np.ndarray = 0.0
    r_rps: np.ndarray = 0.0


@dataclass(frozen=True, eq=False)
class Controls(_Vector):
    """Control inputs of the plant: thrust and surface deflections (lef is an input)."""

    thrust_lbf: np.ndarray = 0.0
    elevator_deg: np.ndarray = 0.0
    aileron_deg: np.ndarray = 0.0
    rudder_deg: np.ndarray = 0.0
    lef_deg: np.ndarray = 0.0


@dataclass(frozen=True, eq=False)
class Coefficients(_Vector):
    """Total aerodynamic coefficients; ``cm`` and ``cn`` about the c.g.

    ``cm_ref`` and ``cn_ref`` are the same moments about the reference point
    ``xcg_ref``: ``cm = cm_ref + cz*(xcg_ref - xcg)`` and
    ``cn = cn_ref - cy*(xcg_ref - xcg)*cbar/b``.
    """

    cx: np.ndarray
    cy: np.ndarray
    cz: np.ndarray
    cl: np.ndarray
    cm: np.ndarray
    cn: np.ndarray
    cm_ref: np.ndarray
    cn_ref: np.ndarray


STATE_NAMES = State.names()
CONTROL_NAMES = Controls.names()
#: The reference kernel's outputs after the 12 state derivatives, in order.
OUTPUT_NAMES = ("nx_g", "ny_g", "nz_g", "mach", "qbar_psf", "ps_psf")
N_STATES = len(STATE_NAMES)
N_CONTROLS = len(CONTROL_NAMES)

# The index enums are built from the containers' fields so that the order is written
# down once (in the dataclasses above) and cannot drift.
StateIndex = IntEnum("StateIndex", [(n, i) for i, n in enumerate(STATE_NAMES)],
                     module=__name__)
StateIndex.__doc__ = """Position of each state on a state array's last axis (0-11).

``StateIndex.alpha_rad == 7``; ``StateIndex['alpha_rad']`` looks a name up. Also the rows
of the state derivatives ``xdot``.
"""
ControlIndex = IntEnum("ControlIndex", [(n, i) for i, n in enumerate(CONTROL_NAMES)],
                       module=__name__)
ControlIndex.__doc__ = """Position of each control on a control array's last axis (0-4).

``ControlIndex.elevator_deg == 1``. :func:`~f16_model.simulate.simulate`'s commands use
the first four (thrust and the surfaces), plus the flap with ``lef='commanded'``.
"""
OutputIndex = IntEnum("OutputIndex",
                      [(n, N_STATES + i) for i, n in enumerate(OUTPUT_NAMES)],
                      module=__name__)
OutputIndex.__doc__ = """Rows 12-17 of the reference kernel's 18 outputs (after ``xdot``).

``OutputIndex.nz_g == 14``: ``nlplant(xu)[..., OutputIndex.nz_g]`` is Nz.
"""

#: Elevator, aileron and rudder on a control array's last axis (slice 1:4).
SURFACES = slice(int(ControlIndex.elevator_deg), int(ControlIndex.rudder_deg) + 1)

#: Length of the reference kernel's input and output vectors.
N_XU = N_STATES + N_CONTROLS + 1
#: The states in a kernel input vector (0:12; in the output: the derivatives).
XU_STATES = slice(0, N_STATES)
#: The controls in a kernel input vector (12:17).
XU_CONTROLS = slice(N_STATES, N_STATES + N_CONTROLS)
#: The fidelity flag in a kernel input vector (17; 1 hi-fi, 0 lo-fi).
XU_FI_FLAG = N_STATES + N_CONTROLS

# simulate's augmented state: the actuator and flap states follow the plant's, so that
# rows 0-11 can be handed to the plant as they are.
#: The plant states in simulate's augmented state (rows 0:12).
SIM_PLANT = slice(0, N_STATES)
#: The elevator, aileron and rudder actuator positions, deg (rows 12:15).
SIM_SURFACES = slice(N_STATES, N_STATES + 3)
#: The leading-edge flap deflection, deg (row 15).
SIM_LEF = N_STATES + 3
#: The flap law's lead-lag filter state, deg (row 16).
SIM_LEF_FILTER = N_STATES + 4
#: Rows of simulate's augmented state (17).
N_SIM_ROWS = N_STATES + 5
