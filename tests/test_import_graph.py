"""The import graph of the project's packages: no cycles, and the data flow goes one way.

    symbolic -> spectral -> linear_stability -> comparison -> sweep -> biofilm_cli
    figure_style (the figure style) at the bottom, used by linear_stability, comparison, sweep

The graph is read from the source with :mod:`ast` (nothing is imported): every ``import`` and
``from ... import`` of a module, at module level or inside a function, relative imports
resolved.  An edge goes to the module imported (``from pkg.mod import name``: to ``pkg.mod``,
or to ``pkg.mod.name`` when that is a module itself).
"""

from __future__ import annotations

import ast
import tomllib
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Each package and the packages it may import (besides itself).
ALLOWED: dict[str, frozenset[str]] = {
    "figure_style": frozenset(),
    "symbolic": frozenset(),
    "spectral": frozenset({"symbolic"}),
    "linear_stability": frozenset({"symbolic", "spectral", "figure_style"}),
    "comparison": frozenset({"symbolic", "spectral", "linear_stability", "figure_style"}),
    "sweep": frozenset({"symbolic", "spectral", "linear_stability", "comparison",
                        "figure_style"}),
    "biofilm_kinetics": frozenset({"symbolic", "spectral", "linear_stability", "comparison",
                                   "figure_style", "sweep"}),
    "biofilm_cli": frozenset({"symbolic", "spectral", "linear_stability", "comparison",
                              "sweep", "figure_style", "biofilm_kinetics"}),
}
PACKAGES = tuple(ALLOWED)

#: Imports left out of the cycle check, each with the reason.  Keep this list empty: an entry
#: is a cycle still to be broken.
KNOWN_CYCLE_EDGES: dict[tuple[str, str], str] = {}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


@cache
def _modules() -> dict[str, Path]:
    """Every module of the packages: dotted name -> file."""
    out: dict[str, Path] = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if "__pycache__" not in path.parts:
                out[_module_name(path)] = path
    return out


def _resolve(name: str, modules: dict[str, Path]) -> str | None:
    """The module of the project that ``import name`` loads (longest known prefix), or None
    for a module outside the packages (numpy, the standard library, ...)."""
    parts = name.split(".")
    for n in range(len(parts), 0, -1):
        candidate = ".".join(parts[:n])
        if candidate in modules:
            return candidate
    return None


def _imports(module: str, path: Path, modules: dict[str, Path]) -> dict[str, int]:
    """The project modules imported by ``module``: name -> line of the first import."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_package = path.name == "__init__.py"
    out: dict[str, int] = {}

    def add(target: str | None, line: int) -> None:
        if target is not None and target != module:
            out.setdefault(target, line)

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(_resolve(alias.name, modules), node.lineno)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".") if is_package else module.split(".")[:-1]
                if node.level > 1:
                    base = base[: -(node.level - 1)]
                assert base, f"{path}:{node.lineno}: relative import beyond the top level"
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            for alias in node.names:
                full = f"{prefix}.{alias.name}"
                add(full if full in modules else _resolve(prefix, modules), node.lineno)
    return out


@cache
def import_graph() -> dict[str, dict[str, int]]:
    """module -> {imported module: line}."""
    modules = _modules()
    return {m: _imports(m, p, modules) for m, p in modules.items()}


def _where(module: str, target: str) -> str:
    path = _modules()[module].relative_to(ROOT)
    return f"{path}:{import_graph()[module][target]} ({module} -> {target})"


def _strongly_connected(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """Tarjan's algorithm: the strongly connected components with more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _cycle_in(component: list[str], graph: dict[str, dict[str, int]]) -> list[str]:
    """One cycle through the first module of a strongly connected component (BFS back)."""
    members = set(component)
    start = component[0]
    parent: dict[str, str] = {}
    queue = [start]
    while queue:
        v = queue.pop(0)
        for w in sorted(graph[v]):
            if w == start:
                path = [v]
                while path[-1] != start:
                    path.append(parent[path[-1]])
                return [start, *reversed(path[:-1]), start] if v != start else [start, start]
            if w in members and w not in parent:
                parent[w] = v
                queue.append(w)
    raise AssertionError(f"no cycle through {start}")  # pragma: no cover


def test_the_graph_is_read() -> None:
    """A few known edges, so that the checks below do not pass on an empty graph."""
    graph = import_graph()
    assert {"symbolic.parameters", "spectral.biofilm.run", "linear_stability.plots",
            "comparison.gallery", "figure_style", "biofilm_cli.main"} <= set(graph)
    assert "biofilm_cli.options" in graph["biofilm_cli.main"]  # module level
    assert "figure_style" in graph["linear_stability.plots"]
    assert "linear_stability.figures" in graph["comparison.gallery"]  # inside a function


def test_no_import_cycle() -> None:
    graph = {m: {t: line for t, line in targets.items() if (m, t) not in KNOWN_CYCLE_EDGES}
             for m, targets in import_graph().items()}
    cycles = []
    for comp in _strongly_connected(graph):
        cycle = _cycle_in(comp, graph)
        steps = "\n    ".join(_where(a, b) for a, b in zip(cycle, cycle[1:], strict=False))
        cycles.append(f"{' -> '.join(cycle)}\n    {steps}")
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_only_the_cli_imports_the_cli() -> None:
    graph = import_graph()
    bad = [_where(m, t) for m, targets in graph.items() for t in targets
           if t.split(".")[0] == "biofilm_cli" and m.split(".")[0] != "biofilm_cli"]
    assert not bad, "libraries import the command line:\n" + "\n".join(bad)


def test_packages_are_layered() -> None:
    """A lower package never imports a higher one (the data flow in the module docstring)."""
    graph = import_graph()
    bad = []
    for m, targets in graph.items():
        pkg = m.split(".")[0]
        for t in targets:
            tpkg = t.split(".")[0]
            if tpkg != pkg and tpkg not in ALLOWED[pkg]:
                bad.append(_where(m, t))
    assert not bad, "imports against the layering:\n" + "\n".join(bad)


def test_every_package_is_in_the_wheel() -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    include = config["tool"]["setuptools"]["packages"]["find"]["include"]
    missing = [p for p in PACKAGES if f"{p}*" not in include]
    assert not missing, f"pyproject.toml [tool.setuptools.packages.find] lacks {missing}"


def test_the_stress_forms_sit_below_the_problem() -> None:
    """The stress forms (:mod:`spectral.biofilm.stress`) are called by the problem and see it
    as a parameter only: no module of the package imports the problem, its layout or the run
    machinery above it (a new form plugs in without touching them)."""
    graph = import_graph()
    forms = [m for m in graph if m.startswith("spectral.biofilm.stress")]
    assert {"spectral.biofilm.stress", "spectral.biofilm.stress.base",
            "spectral.biofilm.stress.conservative", "spectral.biofilm.stress.per_biomass"} <= set(
        forms)
    assert "spectral.biofilm.stress" in graph["spectral.biofilm.problem"]
    above = ("spectral.biofilm.problem", "spectral.biofilm.layout", "spectral.biofilm.driver",
             "spectral.biofilm.options", "spectral.biofilm.run_trackers")
    bad = [_where(m, t) for m in forms for t in graph[m] if t in above]
    assert not bad, "the stress forms import the problem or the run:\n" + "\n".join(bad)
