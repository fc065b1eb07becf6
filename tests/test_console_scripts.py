"""Every console script of setup.cfg, and every ``python -m`` command, answers --help."""

import configparser
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _entry_points():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    lines = cfg["options.entry_points"]["console_scripts"].strip().splitlines()
    return dict(tuple(x.strip() for x in line.split("=")) for line in lines)


ENTRY_POINTS = _entry_points()
MODULES = ["sysid.compare", "sysid.fly", "sysid.wb_estimate", "sysid.tune", "f16_model.demo"]


def test_the_commands_are_declared():
    assert set(ENTRY_POINTS) == {"f16-demo", "f16-fly", "f16-compare", "f16-wb-estimate",
                                 "f16-tune"}


@pytest.mark.parametrize("name", sorted(ENTRY_POINTS))
def test_entry_point_help(name):
    module, func = ENTRY_POINTS[name].split(":")
    code = (f"import sys; from {module} import {func}; sys.argv = [{name!r}, '--help']; "
            f"sys.exit({func}())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("usage:"), out.stdout[:200]
    assert out.stderr == "", out.stderr
    exe = shutil.which(name)
    if exe:                                   # installed: the script itself too
        out = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=120)
        assert out.returncode == 0 and out.stdout.startswith("usage:"), out.stderr


@pytest.mark.parametrize("module", MODULES)
def test_python_m_help(module):
    out = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True,
                         text=True, cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("usage:") and out.stderr == "", out.stderr


@pytest.mark.parametrize("module", MODULES[:4])
def test_every_option_has_help(module):
    """Each option line of the help text carries a description."""
    out = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True,
                         text=True, cwd=ROOT, timeout=120).stdout
    opts = out.split("options:")[1]
    entries, cur = [], None
    for line in opts.splitlines()[1:]:
        if line.startswith("  -"):
            cur = [line]
            entries.append(cur)
        elif cur is not None and line.strip():
            cur.append(line)
    for e in entries:
        described = len(e) > 1 or re.search(r"\S\s{2,}\S", e[0].strip())
        assert described, f"{module}: no help for {e[0].strip()!r}"
