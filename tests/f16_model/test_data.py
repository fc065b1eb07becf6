"""Data-folder resolution and table loading."""

from pathlib import Path

import numpy as np
import pytest

from f16_model import data
from f16_model.data import (
    ENV_VAR,
    HIFI_FILES,
    load_hifi_tables,
    load_lofi_tables,
    read_numbers,
    resolve_data_dir,
)
from f16_model.errors import DataFolderError


def _table_folder(path):
    """A folder that passes for a data folder (resolution only looks for ALPHA1.dat)."""
    path.mkdir(parents=True)
    (path / "ALPHA1.dat").write_text("0")
    return path


@pytest.fixture
def clone(tmp_path, monkeypatch):
    """A repository root in a temporary folder, F16_AERO_DATA unset.

    The real folders (wherever this clone sits, whatever the environment says) must not
    decide the outcome of the resolution tests.
    """
    root = tmp_path / "somewhere" / "repo"
    root.mkdir(parents=True)
    monkeypatch.setattr(data, "REPO_ROOT", root)
    monkeypatch.delenv(ENV_VAR, raising=False)
    return root


def test_resolution_order(tmp_path, monkeypatch, clone):
    """Explicit argument, then F16_AERO_DATA, then ../shared/f16_aero next to the root."""
    default = clone.parent / "shared" / "f16_aero"
    assert data.default_data_dir() == default
    _table_folder(default)
    assert resolve_data_dir() == default                      # default last
    monkeypatch.setenv(ENV_VAR, "")
    assert resolve_data_dir() == default                      # an empty variable is unset
    env = _table_folder(tmp_path / "from_env")
    monkeypatch.setenv(ENV_VAR, str(env))
    assert resolve_data_dir() == env                          # env beats the default
    arg = _table_folder(tmp_path / "from_arg")
    assert resolve_data_dir(arg) == arg                       # argument beats env
    assert resolve_data_dir(str(arg)) == arg


def test_a_missing_choice_does_not_fall_through(tmp_path, monkeypatch, clone):
    """A given folder that does not exist is an error, not a step down the order."""
    _table_folder(clone.parent / "shared" / "f16_aero")
    monkeypatch.setenv(ENV_VAR, str(tmp_path / "nowhere"))
    with pytest.raises(DataFolderError, match="environment variable"):
        resolve_data_dir()
    with pytest.raises(DataFolderError, match="argument data_dir"):
        resolve_data_dir(tmp_path / "nowhere")


def test_no_folder_anywhere_message(clone):
    """With none of the three, the error names the default it tried and all three ways."""
    with pytest.raises(DataFolderError) as ei:
        resolve_data_dir()
    msg = str(ei.value)
    assert str(clone.parent / "shared" / "f16_aero") in msg
    assert "data_dir" in msg and ENV_VAR in msg and "../shared/f16_aero" in msg


def test_missing_folder_message(tmp_path, monkeypatch):
    monkeypatch.setenv(ENV_VAR, str(tmp_path / "nowhere"))
    with pytest.raises(DataFolderError, match=ENV_VAR) as ei:
        resolve_data_dir()
    msg = str(ei.value)
    assert "data_dir" in msg and "../shared/f16_aero" in msg


def test_folder_without_tables(tmp_path):
    with pytest.raises(DataFolderError, match="ALPHA1.dat"):
        resolve_data_dir(tmp_path)


def test_read_numbers_formats(tmp_path):
    f = tmp_path / "t.dat"
    f.write_bytes(b" -20.0 +5.0\r\n1e-3\t+0.25")
    np.testing.assert_array_equal(read_numbers(f), [-20.0, 5.0, 1e-3, 0.25])


def test_spot_values_follow_alpha_fastest_order(data_dir, rng):
    """Value (i, j, k) sits at flat position i + Na*(j + Nb*k) of the file."""
    raw = load_hifi_tables()
    for name in ("cx", "cn", "cy", "cl_a20_lef", "cmq", "eta_el"):
        stem, axes = HIFI_FILES[name]
        flat = np.array((Path(data_dir) / f"{stem}.dat").read_text().split(), dtype=float)
        shape = raw.tables[name].shape
        assert shape == tuple(len(raw.axes[a]) for a in axes)
        for _ in range(20):
            idx = tuple(int(rng.integers(n)) for n in shape)
            pos, stride = 0, 1
            for i, n in zip(idx, shape):
                pos += i * stride
                stride *= n
            assert raw.tables[name][idx] == flat[pos]


def test_breakpoints(data_dir):
    raw = load_hifi_tables()
    np.testing.assert_array_equal(raw.axes["a2"], np.arange(-20.0, 46.0, 5.0))
    np.testing.assert_array_equal(raw.axes["a1"][-6:], [50, 55, 60, 70, 80, 90])
    np.testing.assert_array_equal(raw.axes["d1"], [-25, -10, 0, 10, 25])
    np.testing.assert_array_equal(raw.axes["d2"], [-25, 0, 25])
    assert raw.axes["b"].size == 19 and raw.axes["b"][9] == 0.0


def test_tables_cached_and_read_only():
    a, b = load_hifi_tables(), load_hifi_tables()
    assert a is b
    with pytest.raises(ValueError):
        a.tables["cx"][0, 0, 0] = 1.0
    lo = load_lofi_tables()
    assert lo is load_lofi_tables()
    assert lo.tables["cx"].shape == (5, 12) and lo.tables["damping"].shape == (9, 12)


def test_lofi_reference_variant_numbers():
    """The README lists where the reference's lo-fi numbers differ from a transcription."""
    t = load_lofi_tables().tables
    alpha = load_lofi_tables().alpha_deg
    assert t["damping"][0, list(alpha).index(-5.0)] == pytest.approx(0.110)   # Cxq(-5)
    assert t["cz0"][list(alpha).index(5.0)] == pytest.approx(-0.416)
    assert t["cz0"][list(alpha).index(20.0)] == pytest.approx(-1.366)
    assert t["damping"][2, -1] == pytest.approx(-2.27)                        # Cyp(45)
    assert t["damping"][6, 1] == pytest.approx(-0.54)                         # Cmq(-5)
