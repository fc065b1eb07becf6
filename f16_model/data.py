"""Locating and loading the aerodynamic tables.

The NASA TP-1538 (hi-fi) and Stevens & Lewis (lo-fi) tables are **not** part of this
package. They are read at run time from a data folder, resolved in this order:

1. an explicit ``data_dir`` argument;
2. the environment variable ``F16_AERO_DATA``;
3. ``../shared/f16_aero`` next to the repository root.

Each table set is loaded once per process and cached; the arrays are read-only.
"""

import functools
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import DataFolderError

__all__ = [
    "ENV_VAR", "REPO_ROOT", "default_data_dir", "resolve_data_dir", "read_numbers",
    "RawHifiTables", "RawLofiTables", "load_hifi_tables", "load_lofi_tables", "HIFI_FILES",
]

ENV_VAR = "F16_AERO_DATA"
#: The folder that holds the package: the repository root of a source checkout.
REPO_ROOT = Path(__file__).resolve().parent.parent


def default_data_dir():
    """The last step of the resolution order: ``../shared/f16_aero`` next to the repository.

    Returns
    -------
    Path
        ``REPO_ROOT.parent / 'shared' / 'f16_aero'``, whether it exists or not. Built at
        call time from :data:`REPO_ROOT`, so that tests can place the repository root in
        a temporary folder.
    """
    return REPO_ROOT.parent / "shared" / "f16_aero"

#: name -> (file stem, axes, fastest first). Axes: a1 = ALPHA1, a2 = ALPHA2, b = BETA1,
#: d1 = DH1, d2 = DH2.
HIFI_FILES = {
    "cx": ("CX0120_ALPHA1_BETA1_DH1_201", ("a1", "b", "d1")),
    "cz": ("CZ0120_ALPHA1_BETA1_DH1_301", ("a1", "b", "d1")),
    "cm": ("CM0120_ALPHA1_BETA1_DH1_101", ("a1", "b", "d1")),
    "cy": ("CY0320_ALPHA1_BETA1_401", ("a1", "b")),
    "cn": ("CN0120_ALPHA1_BETA1_DH2_501", ("a1", "b", "d2")),
    "cl": ("CL0120_ALPHA1_BETA1_DH2_601", ("a1", "b", "d2")),
    "cx_lef": ("CX0820_ALPHA2_BETA1_202", ("a2", "b")),
    "cz_lef": ("CZ0820_ALPHA2_BETA1_302", ("a2", "b")),
    "cm_lef": ("CM0820_ALPHA2_BETA1_102", ("a2", "b")),
    "cy_lef": ("CY0820_ALPHA2_BETA1_402", ("a2", "b")),
    "cn_lef": ("CN0820_ALPHA2_BETA1_502", ("a2", "b")),
    "cl_lef": ("CL0820_ALPHA2_BETA1_602", ("a2", "b")),
    "cxq": ("CX1120_ALPHA1_204", ("a1",)),
    "czq": ("CZ1120_ALPHA1_304", ("a1",)),
    "cmq": ("CM1120_ALPHA1_104", ("a1",)),
    "cyp": ("CY1220_ALPHA1_408", ("a1",)),
    "cyr": ("CY1320_ALPHA1_406", ("a1",)),
    "cnp": ("CN1220_ALPHA1_508", ("a1",)),
    "cnr": ("CN1320_ALPHA1_506", ("a1",)),
    "clp": ("CL1220_ALPHA1_608", ("a1",)),
    "clr": ("CL1320_ALPHA1_606", ("a1",)),
    "dcxq_lef": ("CX1420_ALPHA2_205", ("a2",)),
    "dczq_lef": ("CZ1420_ALPHA2_305", ("a2",)),
    "dcmq_lef": ("CM1420_ALPHA2_105", ("a2",)),
    "dcyp_lef": ("CY1520_ALPHA2_409", ("a2",)),
    "dcyr_lef": ("CY1620_ALPHA2_407", ("a2",)),
    "dcnp_lef": ("CN1520_ALPHA2_509", ("a2",)),
    "dcnr_lef": ("CN1620_ALPHA2_507", ("a2",)),
    "dclp_lef": ("CL1520_ALPHA2_609", ("a2",)),
    "dclr_lef": ("CL1620_ALPHA2_607", ("a2",)),
    "cy_r30": ("CY0720_ALPHA1_BETA1_405", ("a1", "b")),
    "cn_r30": ("CN0720_ALPHA1_BETA1_503", ("a1", "b")),
    "cl_r30": ("CL0720_ALPHA1_BETA1_603", ("a1", "b")),
    "cy_a20": ("CY0620_ALPHA1_BETA1_403", ("a1", "b")),
    "cn_a20": ("CN0620_ALPHA1_BETA1_504", ("a1", "b")),
    "cl_a20": ("CL0620_ALPHA1_BETA1_604", ("a1", "b")),
    "cy_a20_lef": ("CY0920_ALPHA2_BETA1_404", ("a2", "b")),
    "cn_a20_lef": ("CN0920_ALPHA2_BETA1_505", ("a2", "b")),
    "cl_a20_lef": ("CL0920_ALPHA2_BETA1_605", ("a2", "b")),
    "dcnbeta": ("CN9999_ALPHA1_brett", ("a1",)),
    "dclbeta": ("CL9999_ALPHA1_brett", ("a1",)),
    "dcm": ("CM9999_ALPHA1_brett", ("a1",)),
    "eta_el": ("ETA_DH1_brett", ("d1",)),
}
_HIFI_AXES = {"a1": "ALPHA1", "a2": "ALPHA2", "b": "BETA1", "d1": "DH1", "d2": "DH2"}

_LOFI_FILES = {
    "cx": ("lofi_cx_5x12", (5, 12)),
    "cm": ("lofi_cm_5x12", (5, 12)),
    "cz0": ("lofi_cz_12", (12,)),
    "cl": ("lofi_cl_7x12", (7, 12)),
    "cn": ("lofi_cn_7x12", (7, 12)),
    "dlda": ("lofi_dlda_7x12", (7, 12)),
    "dldr": ("lofi_dldr_7x12", (7, 12)),
    "dnda": ("lofi_dnda_7x12", (7, 12)),
    "dndr": ("lofi_dndr_7x12", (7, 12)),
    "damping": ("lofi_damping_9x12", (9, 12)),
}


def resolve_data_dir(data_dir=None):
    """Return the aerodynamic data folder as a :class:`~pathlib.Path`.

    Parameters
    ----------
    data_dir : str or os.PathLike, optional
        Explicit folder. Takes precedence over ``F16_AERO_DATA`` and the default.

    Raises
    ------
    DataFolderError
        If no candidate folder exists, or the chosen one lacks the table files.
    """
    tried = []
    if data_dir is not None:
        candidates = [("argument data_dir", Path(data_dir))]
    elif os.environ.get(ENV_VAR):
        candidates = [(f"environment variable {ENV_VAR}", Path(os.environ[ENV_VAR]))]
    else:
        candidates = [("default location", default_data_dir())]
    for source, path in candidates:
        tried.append(f"{source}: {path}")
        if path.is_dir():
            if not (path / "ALPHA1.dat").is_file():
                raise DataFolderError(
                    f"The F-16 data folder {path} (from the {source}) has no ALPHA1.dat; "
                    "it must hold the NASA TP-1538 .dat tables and a lofi/ sub-folder."
                )
            return path
    raise DataFolderError(
        "F-16 aerodynamic data folder not found (" + "; ".join(tried) + "). Provide it "
        f"in one of three ways: pass data_dir=..., set the environment variable {ENV_VAR} "
        "to the folder holding ALPHA1.dat and lofi/, or place it at ../shared/f16_aero "
        "next to the repository root."
    )


def read_numbers(path):
    """Read a whitespace-separated ASCII table into a flat float array.

    Leading ``+`` signs, CRLF line endings and a missing final newline are accepted.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise DataFolderError(f"Table file {path} is missing from the data folder.") from None
    return np.array([float(tok) for tok in text.split()], dtype=float)


def _frozen(a):
    a = np.ascontiguousarray(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class RawHifiTables:
    """The hi-fi tables as read from disk (read-only arrays, degrees for angles).

    Attributes
    ----------
    axes : dict
        ``{'a1', 'a2', 'b', 'd1', 'd2'}`` -> breakpoints (deg).
    tables : dict
        Table name (see :data:`HIFI_FILES`) -> array shaped by its axes, fastest
        axis first (e.g. ``cx[i_alpha, j_beta, k_dh]``).
    source : Path
        Folder the tables were read from.
    """

    axes: dict
    tables: dict
    source: Path


@dataclass(frozen=True, eq=False)
class RawLofiTables:
    """The lo-fi tables (Stevens & Lewis variant of the reference model).

    ``tables[name]`` has the file's row-major layout: rows are elevator
    (-24..24 step 12) or ``|beta|`` (0..30 step 5), columns alpha (-10..45 step 5).
    """

    alpha_deg: np.ndarray
    elevator_deg: np.ndarray
    abs_beta_deg: np.ndarray
    tables: dict
    source: Path


@functools.lru_cache(maxsize=None)
def _load_hifi(path):
    path = Path(path)
    axes = {k: _frozen(read_numbers(path / f"{stem}.dat")) for k, stem in _HIFI_AXES.items()}
    tables = {}
    for name, (stem, ax) in HIFI_FILES.items():
        flat = read_numbers(path / f"{stem}.dat")
        shape = tuple(len(axes[a]) for a in ax)
        if flat.size != int(np.prod(shape)):
            raise DataFolderError(
                f"{stem}.dat holds {flat.size} numbers, expected {int(np.prod(shape))} "
                f"for axes {ax} of sizes {shape}."
            )
        # alpha varies fastest in the files, hence Fortran order.
        tables[name] = _frozen(flat.reshape(shape, order="F"))
    return RawHifiTables(axes=axes, tables=tables, source=path)


@functools.lru_cache(maxsize=None)
def _load_lofi(path):
    path = Path(path)
    tables = {}
    for name, (stem, shape) in _LOFI_FILES.items():
        flat = read_numbers(path / "lofi" / f"{stem}.dat")
        if flat.size != int(np.prod(shape)):
            raise DataFolderError(
                f"lofi/{stem}.dat holds {flat.size} numbers, expected {int(np.prod(shape))}."
            )
        tables[name] = _frozen(flat.reshape(shape))
    return RawLofiTables(
        alpha_deg=_frozen(np.arange(-10.0, 46.0, 5.0)),
        elevator_deg=_frozen(np.arange(-24.0, 25.0, 12.0)),
        abs_beta_deg=_frozen(np.arange(0.0, 31.0, 5.0)),
        tables=tables,
        source=path,
    )


def load_hifi_tables(data_dir=None):
    """Load (once per process and folder) the raw hi-fi tables."""
    return _load_hifi(str(resolve_data_dir(data_dir).resolve()))


def load_lofi_tables(data_dir=None):
    """Load (once per process and folder) the raw lo-fi tables."""
    return _load_lofi(str(resolve_data_dir(data_dir).resolve()))
