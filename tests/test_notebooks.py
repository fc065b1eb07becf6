"""The notebooks run top to bottom (at small sizes) and are stored without outputs."""

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("keras")

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


def test_there_are_notebooks():
    assert len(NOTEBOOKS) >= 4


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_stored_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert not cell.outputs and cell.execution_count is None, path.name


#: Notebooks executed by the default run; the others (35-150 s each on a 2-core machine)
#: run with ``-m slow``.
DEFAULT_RUN = ("01_flight_data_and_manoeuvres.ipynb", "02_preprocessing.ipynb")


#: Notebooks that fly JSBSim (the optional ``jsbsim`` extra): skipped without it.
NEEDS_JSBSIM = ("07_identify_a_jsbsim_aircraft.ipynb",)


def _marks(path):
    marks = [] if path.name in DEFAULT_RUN else [pytest.mark.slow]
    if path.name in NEEDS_JSBSIM:
        from sysid.flighttest.jsbsim_plant import jsbsim_available

        marks.append(pytest.mark.skipif(not jsbsim_available(), reason="needs jsbsim"))
    return marks


@pytest.mark.parametrize("path", [pytest.param(p, marks=_marks(p)) for p in NOTEBOOKS],
                         ids=lambda p: p.name)
def test_runs_top_to_bottom(path, monkeypatch):
    monkeypatch.setenv("F16_SYSID_SMALL", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(path.parent)}})
    client.execute()
