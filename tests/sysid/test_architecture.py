"""The package layout: imports point only down the pipeline, with no cycles.

Every ``import`` and ``from ... import`` of every module under ``sysid/`` is read with
:mod:`ast` (function-level imports included, since they run too), resolved to the module
it loads and checked against the stage order of ``docs/architecture.md``::

    base (errors, io, kinematics, earth, differentiate, report, progress, backend)
      -> flighttest -> reconstruction -> coefficients -> identification -> compare
      -> flighttest -> reconstruction -> weight_balance ------------------> compare
"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: stage -> the stages it may import from (besides itself).
ALLOWED = {
    "base": set(),
    "flighttest": {"base"},
    "reconstruction": {"base", "flighttest"},
    "coefficients": {"base", "flighttest", "reconstruction"},
    "identification": {"base", "flighttest", "reconstruction", "coefficients"},
    "weight_balance": {"base", "flighttest", "reconstruction"},
    "compare": {"base", "flighttest", "reconstruction", "coefficients", "identification",
                "weight_balance"},
    "commands": {"base", "flighttest", "reconstruction", "coefficients", "identification",
                 "weight_balance", "compare"},
}
#: top-level modules of ``sysid`` that are command shims (``python -m sysid.fly``).
COMMAND_SHIMS = {"fly", "wb_estimate", "tune"}
#: modules holding numerical kernels: no printing, no files, no plotting.
KERNELS = ["sysid/kinematics.py", "sysid/earth.py", "sysid/differentiate.py",
           "sysid/identification/metrics.py", "sysid/weight_balance/physics.py"]


def _modules(root=ROOT):
    out = {}
    for path in sorted((root / "sysid").rglob("*.py")):
        rel = path.relative_to(root).with_suffix("")
        parts = list(rel.parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        out[".".join(parts)] = (path, is_pkg)
    return out


MODULES = _modules()


def _stage(mod):
    parts = mod.split(".")
    if len(parts) == 1:
        return "base"
    if parts[1] in ALLOWED and parts[1] not in ("base", "commands"):
        return parts[1]
    if parts[1] in COMMAND_SHIMS:
        return "commands"
    return "base"


def _imports(mod, modules=MODULES):
    """The sysid modules that ``mod`` imports (resolved, without its own package parents)."""
    path, is_pkg = modules[mod]
    tree = ast.parse(path.read_text(), filename=str(path))
    package = mod if is_pkg else mod.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            names = [target] + [f"{target}.{a.name}" for a in node.names]
        else:
            continue
        for name in names:
            if name and name.split(".")[0] == "sysid" and name in modules:
                found.add(name)
    own = {".".join(mod.split(".")[:k]) for k in range(1, mod.count(".") + 1)}
    return found - own - {mod}


def _graph(modules):
    return {m: _imports(m, modules) for m in modules}


def _violations(graph):
    return sorted((m, t) for m in graph for t in graph[m]
                  if _stage(t) != _stage(m) and _stage(t) not in ALLOWED[_stage(m)])


def _cycles(graph):
    state, stack, cycles = {}, [], []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for t in sorted(graph[m]):
            if state.get(t) == "open":
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t)
        stack.pop()
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m)
    return cycles


GRAPH = _graph(MODULES)


def test_layout_has_the_stage_packages():
    for pkg in ("flighttest", "reconstruction", "coefficients", "identification", "compare",
                "weight_balance"):
        assert f"sysid.{pkg}" in MODULES and MODULES[f"sysid.{pkg}"][1], pkg
    flat = [m for m in MODULES if m.count(".") == 1 and not MODULES[m][1]]
    assert sorted(flat) == ["sysid.backend", "sysid.differentiate", "sysid.earth", "sysid.errors",
                            "sysid.fly",
                            "sysid.io", "sysid.kinematics", "sysid.progress",
                            "sysid.provenance", "sysid.report", "sysid.tune", "sysid.wb_estimate"]


@pytest.mark.parametrize("mod", sorted(MODULES))
def test_imports_point_down_the_pipeline(mod):
    bad = [t for m, t in _violations(GRAPH) if m == mod]
    assert not bad, f"{mod} (stage {_stage(mod)}) imports from later or sibling stages: {bad}"


def test_no_import_cycles():
    cycles = _cycles(GRAPH)
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_the_checks_can_fail(tmp_path):
    """A planted backward import and a planted cycle are both found."""
    files = {"sysid/__init__.py": "",
             "sysid/errors.py": "",
             "sysid/flighttest/__init__.py": "from .flight import fly\n",
             "sysid/flighttest/flight.py": "def fly():\n    from ..compare import run\n",
             "sysid/compare/__init__.py": "from ..flighttest import flight as run\n"}
    for rel, text in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    graph = _graph(_modules(tmp_path))
    assert graph["sysid.flighttest.flight"] == {"sysid.compare"}
    assert _violations(graph) == [("sysid.flighttest.flight", "sysid.compare")]
    assert _cycles(graph) == [["sysid.compare", "sysid.flighttest", "sysid.flighttest.flight",
                               "sysid.compare"]]


def test_storage_does_not_fly():
    for store in ("sysid.flighttest.logfiles", "sysid.flighttest.campaign_store"):
        assert "sysid.flighttest.flight" not in GRAPH[store], store
    assert "sysid.flighttest.campaign_store" in GRAPH["sysid.flighttest.flight"]


@pytest.mark.parametrize("rel", KERNELS)
def test_numerical_kernels_do_no_io(rel):
    tree = ast.parse((ROOT / rel).read_text())
    calls = {n.func.id for n in ast.walk(tree)
             if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
    assert not calls & {"print", "open", "input"}, rel
    mods = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    mods |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert not any(m.split(".")[0] in ("matplotlib", "pathlib", "json", "pandas.io")
                   for m in mods), rel


def test_every_module_imports_alone():
    """Each package imports in a fresh interpreter (an import cycle would fail here)."""
    pkgs = ["sysid.flighttest", "sysid.reconstruction", "sysid.coefficients",
            "sysid.identification", "sysid.weight_balance", "sysid.compare", "sysid.fly",
            "sysid.wb_estimate"]
    code = "; ".join(f"import {p}" for p in pkgs)
    for p in pkgs:
        subprocess.run([sys.executable, "-c", f"import {p}"], check=True, cwd=ROOT)
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def _all_modules():
    """Every module of ``sysid`` and ``f16_model`` (packages by their package name)."""
    out = set(MODULES)
    for path in sorted((ROOT / "f16_model").rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        out.add(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return out


def _documented(text):
    """The dotted module names written as ``code`` in a Markdown text."""
    import re

    return set(re.findall(r"`((?:sysid|f16_model)(?:\.[a-z_0-9]+)*)`", text))


def test_every_module_is_in_the_architecture_doc():
    """docs/architecture.md's module index names every module (with its one job)."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    index = text.split("## Modules", 1)
    assert len(index) == 2, "docs/architecture.md has no '## Modules' section"
    missing = sorted(_all_modules() - _documented(index[1]))
    assert not missing, f"modules missing from docs/architecture.md's index: {missing}"
    stale = sorted(_documented(index[1]) - _all_modules())
    assert not stale, f"docs/architecture.md names modules that do not exist: {stale}"


def test_the_doc_check_can_fail():
    names = _documented("| `sysid.io` | atomic writes |\n| `f16_model.trim` | trim |")
    assert names == {"sysid.io", "f16_model.trim"}
    assert "sysid.compare.cli" in _all_modules() - names


@pytest.mark.parametrize("pkg", sorted(m for m, (_, is_pkg) in MODULES.items() if is_pkg
                                       and m != "sysid"))
def test_package_docstrings_name_their_modules(pkg):
    """A sub-package's docstring names each of its modules (``name`` or ``pkg.name``)."""
    path, _ = MODULES[pkg]
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    subs = [m.rsplit(".", 1)[1] for m in MODULES if m.rsplit(".", 1)[0] == pkg]
    import re

    missing = [s for s in subs if not re.search(rf"[.`]{re.escape(s)}\b(?!\.)", doc)]
    assert not missing, f"{pkg}'s docstring does not name {missing}"
