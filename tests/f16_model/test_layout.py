"""The layout of ``f16_model``: no import cycles, no private names across modules.

Every ``import`` and ``from ... import`` of every module of the package is read with
:mod:`ast` -- function-level imports included, since they run too (a cycle through one
only shows when the function is first called) -- and resolved to the package modules it
loads. A module may use its own private names, never another module's: what one module
needs from another is a public, documented name. Dunder names (``__version__``) are not
private.

Also: the named vector layouts of :mod:`f16_model.state` are the containers' field order.
"""

import ast
import importlib
from pathlib import Path

from f16_model import state
from f16_model.simulate import COMMAND_NAMES

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = "f16_model"


def _modules(root=ROOT, package=PACKAGE):
    """Dotted name -> (path, is_package) of every module of ``package`` under ``root``."""
    out = {}
    for path in sorted((root / package).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        out[".".join(parts)] = (path, is_pkg)
    return out


def _is_private(name):
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _dotted(node):
    """``a.b.c`` of an attribute chain on a plain name, as a list; None otherwise."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return [node.id] + parts[::-1]


def _scan(mod, modules):
    """The package modules ``mod`` imports, and the private names it takes from others.

    Returns ``(targets, private)``: a set of dotted module names (``mod``'s own package
    parents left out: they are loading when ``mod`` is) and a sorted list of
    ``(line, 'module.name')``.
    """
    path, is_pkg = modules[mod]
    tree = ast.parse(path.read_text(), filename=str(path))
    package = mod if is_pkg else mod.rpartition(".")[0]
    top = mod.split(".")[0]
    targets, private, aliases = set(), set(), {}

    def take(module, name, line):
        """``name`` (None: the module itself) taken from ``module`` at ``line``."""
        if module.split(".")[0] != top:
            return
        parts = module.split(".")
        targets.update(".".join(parts[:k]) for k in range(1, len(parts) + 1))
        if module != mod and (any(_is_private(p) for p in parts)
                              or (name is not None and _is_private(name))):
            private.add((line, module if name is None else f"{module}.{name}"))

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                take(a.name, None, node.lineno)
                if a.asname:
                    aliases[a.asname] = a.name
                else:
                    aliases[a.name.split(".")[0]] = a.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            for a in node.names:
                sub = f"{source}.{a.name}"
                if sub in modules:          # ``from . import dynamics``: the module itself
                    take(sub, None, node.lineno)
                    aliases[a.asname or a.name] = sub
                else:
                    take(source, a.name, node.lineno)
    # ``from . import aero`` then ``aero._get_hifi``: a private name all the same.
    for node in ast.walk(tree):
        parts = _dotted(node) if isinstance(node, ast.Attribute) else None
        if not parts or parts[0] not in aliases:
            continue
        full = aliases[parts[0]].split(".") + parts[1:]
        for k in range(len(full) - 1, 0, -1):
            owner = ".".join(full[:k])
            if owner in modules:
                if _is_private(full[k]) and owner != mod:
                    private.add((node.lineno, f"{owner}.{full[k]}"))
                break
    own = {".".join(mod.split(".")[:k]) for k in range(1, mod.count(".") + 1)}
    return (targets & set(modules)) - own - {mod}, sorted(private)


def _graph(modules):
    return {m: _scan(m, modules)[0] for m in modules}


def _private_imports(modules):
    return sorted((m, line, name) for m in modules for line, name in _scan(m, modules)[1])


def _cycles(graph):
    status, stack, cycles = {}, [], []

    def visit(m):
        status[m] = "open"
        stack.append(m)
        for t in sorted(graph[m]):
            if status.get(t) == "open":
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in status:
                visit(t)
        stack.pop()
        status[m] = "done"

    for m in sorted(graph):
        if m not in status:
            visit(m)
    return cycles


MODULES = _modules()
GRAPH = _graph(MODULES)


def test_every_module_is_read():
    assert {"f16_model", "f16_model.state", "f16_model.dynamics", "f16_model.aero_model",
            "f16_model.simulate", "f16_model.trim"} <= set(MODULES)
    assert "f16_model.aero" in GRAPH["f16_model.dynamics"]


def test_no_import_cycles():
    cycles = _cycles(GRAPH)
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_the_plant_and_the_pluggable_aero_model_do_not_import_each_other():
    """dynamics calls the aero model; the aero model needs only the containers and tables."""
    assert "f16_model.aero_model" in GRAPH["f16_model.dynamics"]
    assert GRAPH["f16_model.aero_model"] <= {"f16_model.aero", "f16_model.data",
                                             "f16_model.errors", "f16_model.state",
                                             "f16_model.units"}


def test_no_private_names_from_other_modules():
    bad = _private_imports(MODULES)
    assert not bad, "private names taken from other modules: " + "; ".join(
        f"{m} (line {line}) uses {name}" for m, line, name in bad)


def test_the_checks_can_fail(tmp_path):
    """A planted cycle (through a function-level import) and planted private uses are found."""
    files = {
        "pkg/__init__.py": "from .a import thing\n",
        "pkg/a.py": "from .b import helper\n\nthing = 1\n_hidden = 2\n",
        "pkg/b.py": "def helper():\n    from .a import _hidden\n    return _hidden\n",
        "pkg/c.py": "from . import a\nimport pkg.b as bee\n\nx = a._hidden + bee._y\n",
        "pkg/d.py": "from .a import __doc__\n_own = 1\nfrom .d import _own as again\n",
    }
    for rel, text in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    modules = _modules(tmp_path, "pkg")
    graph = _graph(modules)
    assert graph["pkg.b"] == {"pkg.a"}
    assert graph["pkg.c"] == {"pkg.a", "pkg.b"}
    assert _cycles(graph) == [["pkg.a", "pkg.b", "pkg.a"]]
    assert _private_imports(modules) == [("pkg.b", 2, "pkg.a._hidden"),
                                         ("pkg.c", 4, "pkg.a._hidden"),
                                         ("pkg.c", 4, "pkg.b._y")]


def test_state_layout_follows_the_containers():
    assert [state.StateIndex[n] for n in state.STATE_NAMES] == list(range(state.N_STATES))
    assert [state.ControlIndex[n] for n in state.CONTROL_NAMES] == list(range(5))
    assert state.StateIndex.alpha_rad == 7 and state.ControlIndex.elevator_deg == 1
    assert state.CONTROL_NAMES[state.SURFACES] == ("elevator_deg", "aileron_deg",
                                                   "rudder_deg")
    assert COMMAND_NAMES == ("thrust_lbf", "elevator_deg", "aileron_deg", "rudder_deg")
    # The reference kernel's 18-vectors.
    xu = list(state.STATE_NAMES) + list(state.CONTROL_NAMES) + ["fi_flag"]
    assert len(xu) == state.N_XU == 18
    assert tuple(xu[state.XU_STATES]) == state.STATE_NAMES
    assert tuple(xu[state.XU_CONTROLS]) == state.CONTROL_NAMES
    assert xu[state.XU_FI_FLAG] == "fi_flag"
    assert [o.name for o in state.OutputIndex] == list(state.OUTPUT_NAMES)
    assert [int(o) for o in state.OutputIndex] == list(range(12, 18))
    # simulate's augmented state: plant, surfaces, flap, lead-lag state, nothing else.
    rows = list(range(state.N_SIM_ROWS))
    assert rows[state.SIM_PLANT] == list(range(12))
    assert rows[state.SIM_SURFACES] == [12, 13, 14]
    assert (state.SIM_LEF, state.SIM_LEF_FILTER, state.N_SIM_ROWS) == (15, 16, 17)


def test_former_private_names_still_work():
    """Callers outside the package (benchmarks, notebooks) may still use the old names."""
    from f16_model import aero, dynamics

    # The package's ``atmosphere`` is the function; the module is in sys.modules.
    atmosphere = importlib.import_module("f16_model.atmosphere")
    assert dynamics._evaluate is dynamics.plant_flat
    assert atmosphere._atmos is atmosphere.atmos
    assert aero._get_hifi is aero.packed_hifi_tables
    assert aero._get_lofi is aero.packed_lofi_tables
    assert aero._hifi_point is aero.hifi_point and aero._lofi_point is aero.lofi_point
    assert aero._lofi_kernel is aero.lofi_kernel
    assert dynamics.State is state.State and dynamics.fidelity_mask is aero.fidelity_mask
