"""The package layout: no import cycles between modules, and the theory layer stands alone.

The import graph is read from the source with ``ast`` (no module is imported): every ``import sskt...``,
``from sskt... import ...`` and relative import, at module level or inside a function, is an edge from
the importing module to the module it names (``from pkg import name`` points to ``pkg.name`` when that
is a module, else to ``pkg``). A lazy import inside a function still makes the importer depend on the
imported module, so it counts like any other.
"""

from __future__ import annotations

import ast
from pathlib import Path

import sskt

PKG = Path(sskt.__file__).parent
LOWER_LAYERS_FORBIDDEN = {"sskt.theory": ("sskt.dem", "sskt.flows", "sskt.reproduce", "sskt.cli", "sskt.theory_cli",
                                          "sskt.doctor")}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _imports(name: str, path: Path, modules: dict[str, Path]) -> dict[str, int]:
    """Modules of sskt that ``name`` imports, with the line of the first such import."""
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    out: dict[str, int] = {}

    def add(target: str, line: int) -> None:
        while target and target not in modules:  # an attribute of a module: the module
            target = target.rpartition(".")[0]
        if target and target != name:
            out.setdefault(target, line)

    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == "sskt" or alias.name.startswith("sskt."):
                    add(alias.name, node.lineno)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                stem = base[: len(base) - (node.level - 1)] if node.level > 1 else base
                source = ".".join(stem + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if source != "sskt" and not source.startswith("sskt."):
                continue
            for alias in node.names:
                sub = f"{source}.{alias.name}"
                add(sub if sub in modules else source, node.lineno)
    return out


def _graph() -> dict[str, dict[str, int]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def _describe(comp: list[str], graph: dict[str, dict[str, int]]) -> str:
    members = set(comp)
    edges = [f"    {a} -> {b} (line {graph[a][b]})" for a in comp for b in sorted(graph[a]) if b in members]
    return "  cycle between " + ", ".join(comp) + ":\n" + "\n".join(edges)


def test_graph_sees_the_package():
    """The walk finds the layers and their known imports (so the checks below can fail)."""
    graph = _graph()
    for name in ("sskt.theory.models", "sskt.theory.scales", "sskt.dem.engine.simulate", "sskt.dem.run.runner",
                 "sskt.dem.lammps.run", "sskt.reproduce.runner", "sskt.flows.shear"):
        assert name in graph, name
    assert "sskt.theory.material" in graph["sskt.theory.models"]
    assert "sskt.dem.engine.contact" in graph["sskt.dem.engine.simulate"]
    assert "sskt.dem.run.runner_shear" in graph["sskt.dem.run.runner"]
    assert "sskt.dem.lammps" in graph["sskt.dem.run.runner"]  # a function-level import


def test_cycle_finder_finds_cycles():
    graph = {"a": {"b": 1}, "b": {"c": 2}, "c": {"a": 3}, "d": {"a": 4}}
    assert _cycles(graph) == [["a", "b", "c"]]
    assert _cycles({"a": {"b": 1}, "b": {}}) == []


def test_no_import_cycles():
    graph = _graph()
    cycles = _cycles(graph)
    assert not cycles, ("modules of sskt import each other (module-level or inside functions); make the "
                        "dependency go one way:\n" + "\n".join(_describe(c, graph) for c in cycles))


def test_theory_imports_no_higher_layer():
    graph = _graph()
    bad = []
    for layer, forbidden in LOWER_LAYERS_FORBIDDEN.items():
        for name, targets in graph.items():
            if name != layer and not name.startswith(layer + "."):
                continue
            for target, line in targets.items():
                if any(target == f or target.startswith(f + ".") for f in forbidden):
                    bad.append(f"  {name} imports {target} (line {line})")
    assert not bad, f"the theory layer must not depend on {', '.join(LOWER_LAYERS_FORBIDDEN['sskt.theory'])}:\n" \
                    + "\n".join(bad)
