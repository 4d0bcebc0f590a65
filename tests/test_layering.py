"""The layering of the project, from the source: every import of plant, compass, envs and autopilot.

An AST scan of every module's imports at all levels (inside functions and TYPE_CHECKING blocks
too, and the names a package's ``_LAZY`` table imports on first use), each resolved to a module of
the project. Asserted: no import cycle; plant and compass import nothing of the project and not
each other (they meet only in envs); envs imports no autopilot; inside autopilot the layers go
one way, control <- seaway <- simulation, io beside them, the command line on top; nothing imports
autopilot.cli; no module of autopilot is over 1,000 lines. And ``import autopilot`` loads none of
envs, numba, gymnasium, matplotlib and python-control.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("plant", "compass", "envs", "autopilot")

def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            out[_module_name(path)] = path
    return out


MODULES = _modules()


def _resolve(name: str) -> str | None:
    """The project's module ``name`` is, or is inside (a name imported from a module); None if external."""
    while name:
        if name in MODULES:
            return name
        name = name.rpartition(".")[0]
    return None


def _imports(module: str, path: Path) -> set[str]:
    """The project's modules ``module`` imports, at any level of its source."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            # "from a import b": the module a.b if there is one, else a
            targets = [f"{prefix}.{alias.name}" for alias in node.names]
        elif (isinstance(node, ast.Assign) and path.name == "__init__.py"
              and any(isinstance(t, ast.Name) and t.id == "_LAZY" for t in node.targets)):
            table = ast.literal_eval(node.value)
            targets = [package + where.partition(":")[0] for where in table.values()]
        else:
            continue
        for target in targets:
            resolved = _resolve(target)
            if resolved is not None and resolved != module:
                found.add(resolved)
    return found


GRAPH = {module: _imports(module, path) for module, path in MODULES.items()}


def _imports_of(prefix: str) -> set[tuple[str, str]]:
    return {(m, t) for m, ts in GRAPH.items() if m == prefix or m.startswith(prefix + ".") for t in ts}


def _in(module: str, *prefixes: str) -> bool:
    return any(module == p or module.startswith(p + ".") for p in prefixes)


def _cycles() -> list[set[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[set[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(component)

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(GRAPH)))
    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    return out


def test_the_scan_sees_the_project_and_its_lazy_names():
    assert len(MODULES) > 80 and {"plant", "compass.frames", "envs.kernel", "autopilot.cli"} <= set(MODULES)
    assert "autopilot.control.cost" in GRAPH["autopilot"]  # through autopilot's _LAZY table
    assert "autopilot.seaway.tuning" in GRAPH["autopilot.simulation.tuning"]
    assert "autopilot.simulation.simulated" in GRAPH["autopilot.simulation.tuning"]  # a function-level import
    # the scan finds a cycle where there is one (a cycle hidden in a function is still a cycle)
    saved = {k: set(v) for k, v in GRAPH.items()}
    try:
        GRAPH["autopilot.control.cost"].add("autopilot.control.tuning")
        assert any({"autopilot.control.cost", "autopilot.control.tuning"} <= c for c in _cycles())
    finally:
        GRAPH.clear()
        GRAPH.update(saved)


def test_no_import_cycle_anywhere():
    cycles = [sorted(c) for c in _cycles()]
    assert cycles == []


def test_plant_and_compass_import_nothing_of_the_project_and_not_each_other():
    for package in ("plant", "compass"):
        offenders = sorted((m, t) for m, t in _imports_of(package) if not _in(t, package))
        assert offenders == [], f"{package} imports {offenders}"


def test_envs_imports_no_autopilot():
    assert sorted((m, t) for m, t in _imports_of("envs") if _in(t, "autopilot")) == []


@pytest.mark.parametrize(("layer", "forbidden"), [
    ("autopilot.control",
     ("envs", "autopilot.seaway", "autopilot.simulation", "autopilot.io", "autopilot.cli")),
    ("autopilot.seaway", ("envs", "autopilot.simulation", "autopilot.io", "autopilot.cli")),
    ("autopilot.simulation", ("autopilot.io", "autopilot.cli")),
    ("autopilot.io", ("envs", "autopilot.seaway", "autopilot.simulation", "autopilot.cli")),
])
def test_the_autopilot_layers_import_one_way(layer, forbidden):
    offenders = sorted((m, t) for m, t in _imports_of(layer) if _in(t, *forbidden))
    assert offenders == []


def test_nothing_imports_the_command_line():
    offenders = sorted((m, t) for m, ts in GRAPH.items() for t in ts
                       if _in(t, "autopilot.cli") and not _in(m, "autopilot.cli"))
    assert offenders == []


def test_no_module_of_autopilot_over_1000_lines():
    long = {m: n for m, p in MODULES.items() if _in(m, "autopilot")
            and (n := len(p.read_text(encoding="utf-8").splitlines())) > 1000}
    assert long == {}


def test_import_autopilot_loads_no_heavy_dependency():
    heavy = ("envs", "numba", "gymnasium", "matplotlib", "control", "plant", "compass")
    code = f"import sys, autopilot, autopilot.cli; print(sorted(m for m in {heavy!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"
