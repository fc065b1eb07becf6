"""A vectorised NumPy port of R. Russell's nonlinear F-16 model (hi-fi and lo-fi)."""

from .aero_model import AeroContext, TableAeroModel, table_aero_model
from .atmosphere import Atmosphere, atmosphere
from .data import ENV_VAR, load_hifi_tables, load_lofi_tables, resolve_data_dir
from .dynamics import PlantOutput, aero_coefficients, nlplant, plant
from .errors import (
                     AeroModelError,
                     DataFolderError,
                     F16Error,
                     InputError,
                     OutOfTableRangeError,
                     SimulationError,
                     TrimError,
)
from .params import DEFAULT_PARAMS, AircraftParams
from .state import (
                     CONTROL_NAMES,
                     STATE_NAMES,
                     Coefficients,
                     ControlIndex,
                     Controls,
                     OutputIndex,
                     State,
                     StateIndex,
)

__all__ = [
    "Atmosphere", "atmosphere", "ENV_VAR", "load_hifi_tables", "load_lofi_tables",
    "resolve_data_dir", "DataFolderError", "F16Error", "InputError", "OutOfTableRangeError",
    "SimulationError", "TrimError", "DEFAULT_PARAMS", "AircraftParams", "CONTROL_NAMES",
    "STATE_NAMES", "Coefficients", "Controls", "PlantOutput", "State", "aero_coefficients",
    "nlplant", "plant", "AeroContext", "AeroModelError", "TableAeroModel",
    "table_aero_model", "StateIndex", "ControlIndex", "OutputIndex",
]
