"""The import graph of the repository's Python code and the layer rule it must keep.

Usage::

    python scripts/import_layers.py                # the circles and every finding; exit 1 if any
    python scripts/import_layers.py --graph        # also every edge, one ``a -> b`` a line
    python scripts/import_layers.py --root DIR     # another checkout (e.g. an older commit)

The graph is read from the source with ``ast``, nothing is imported. A module is a ``.py`` file
under one of ``ROOTS`` (``loadopt_ros/`` and its subpackages, ``bench/``, ``scripts/``), named by
its path (``loadopt_ros/search/driver.py`` -> ``loadopt_ros.search.driver``); a package's
``__init__.py`` is a node of its own, named after the package. An edge is drawn for every
``import`` and ``from ... import`` statement wherever it stands (module level, inside a function,
under ``if TYPE_CHECKING:``, in a ``try``) and for every ``importlib.import_module("...")`` with
a literal name:

- ``import a.b.c`` -> the deepest of ``a.b.c``, ``a.b``, ``a`` that is a module of the graph;
- ``from a.b import x`` -> ``a.b.x`` when that is a module (a submodule imported by name), else
  ``a.b`` (a name from the module, or from the package's ``__init__``);
- relative imports are resolved against the importing module's package (``from .. import x`` in
  ``a/b/c.py`` is ``from a import x``);
- a script's bare ``import name`` is its sibling ``scripts/name.py`` when there is one (the scripts
  put their own folder on ``sys.path``).

Python runs a package's ``__init__`` before any of its submodules; that implicit step is not an
edge. Package ``__init__`` modules are facades that import down: each sits in the layer of its
package, and ``loadopt_ros/__init__.py`` (the public API, ``__all__``) is a layer of its own
(``facade``), above the solver and below the front ends, so that a module below it that wrote
``from loadopt_ros import solve`` is an upward import. No module imports the ``__init__`` of a
package that contains it (it imports the module that defines the name); a package's
``__main__`` (``python -m package``) is the one module that may.

Findings (``findings``), each one line naming the module, the target and ``file:line``:

- a circle: a strongly connected component of more than one module (or a module importing
  itself), inside a layer too, with its edges; ``KNOWN_CIRCLES`` lists the ones another change
  removes, and a listed circle that no longer exists is a finding;
- an upward edge: a module imports a module of a higher layer of ``LAYERS`` (bottom to top);
- a facade imported from inside its package (above);
- a module that no layer claims, and a layer entry that claims no module.

``docs/architecture.md`` draws ``LAYERS`` (``test/test_layers.py`` checks that it draws the same).
"""

from __future__ import annotations

import argparse
import ast
import sys
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
# the folders whose .py files are the graph's modules (paths relative to the repository)
ROOTS = ("loadopt_ros", "bench", "scripts")

# Bottom to top. An entry ``name`` claims that one module; ``name.*`` claims a package: its
# ``__init__`` and every module below it. A module claimed by no entry is itself a finding (a new
# module is placed here when it is added). ``docs/architecture.md`` draws these layers.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "base",
        (
            "loadopt_ros.exceptions",
            "loadopt_ros.arrays",
            "loadopt_ros.optional",
            "loadopt_ros.yamltext",
            "loadopt_ros.rules",
            "loadopt_ros.joints",
            "loadopt_ros.frame_ids",
            "loadopt_ros.boundedfile",
            "loadopt_ros.rotations",
            "loadopt_ros.urdf_bounds",
            "loadopt_ros.robot_xml",
            "loadopt_ros.paramfile",
            "loadopt_ros.urdf_tree",
            "loadopt_ros.echo",
        ),
    ),
    ("geometry", ("loadopt_ros.collision.*",)),
    (
        "model",
        (
            "loadopt_ros.groups",
            "loadopt_ros.model_build",
            "loadopt_ros.model",
            "loadopt_ros.statics",
            "loadopt_ros.frames",
            "loadopt_ros.robots",
            "loadopt_ros.variants",
        ),
    ),
    (
        "task",
        (
            "loadopt_ros.objectives",
            "loadopt_ros.option_checks",
            "loadopt_ros.options",
            "loadopt_ros.task",
            "loadopt_ros.result",
            "loadopt_ros.taskfile",
            "loadopt_ros.request_rules",
            "loadopt_ros.node_parameters",
        ),
    ),
    ("constraints", ("loadopt_ros.constraints.*",)),
    ("manifold", ("loadopt_ros.manifold", "loadopt_ros._native_ik")),
    ("search", ("loadopt_ros.search.*",)),
    ("path", ("loadopt_ros.path.*",)),
    (
        "request",
        ("loadopt_ros.request", "loadopt_ros.model_checks", "loadopt_ros.model_parameters"),
    ),
    ("facade", ("loadopt_ros",)),
    ("library", ("loadopt_ros.online.*", "loadopt_ros.sim.*", "loadopt_ros.solve_log.*")),
    ("front ends", ("loadopt_ros.study.*", "loadopt_ros.cli.*", "loadopt_ros.ros.*")),
    ("tools", ("bench.*", "scripts.*")),
)

Layers = Sequence[tuple[str, Sequence[str]]]

# Circles that another change removes: listed here with the reason until it lands (then the
# entry goes; a listed circle that no longer exists is a finding too, so the list cannot rot).
KNOWN_CIRCLES: tuple[tuple[str, ...], ...] = ()


@dataclass(frozen=True)
class Edge:
    """One import: ``source`` imports ``target``, written at ``path:line``."""

    source: str
    target: str
    path: str
    line: int

    def __str__(self) -> str:
        return f"{self.source} -> {self.target}  ({self.path}:{self.line})"


def module_name(path: Path, base: Path) -> str:
    """The dotted name of the file ``path`` under ``base`` (a package's ``__init__`` is the
    package)."""
    parts = list(path.relative_to(base).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def find_modules(base: Path, roots: Iterable[str]) -> dict[str, Path]:
    """Every ``.py`` file under ``base / root`` for each root: dotted name -> path."""
    found: dict[str, Path] = {}
    for root in roots:
        for path in sorted((base / root).rglob("*.py")):
            if "__pycache__" not in path.parts:
                found[module_name(path, base)] = path
    return found


def _package_of(name: str, path: Path) -> str:
    """The package a relative import in module ``name`` (file ``path``) starts from."""
    return name if path.name == "__init__.py" else name.rpartition(".")[0]


def _deepest(dotted: str, modules: Mapping[str, Path]) -> str | None:
    """The deepest prefix of ``dotted`` that is a module of the graph, None if none is."""
    parts = dotted.split(".")
    for end in range(len(parts), 0, -1):
        candidate = ".".join(parts[:end])
        if candidate in modules:
            return candidate
    return None


def _absolute(node: ast.ImportFrom, package: str) -> str:
    """The absolute module name of a ``from`` import (``from ..a import b`` -> ``pkg.a``)."""
    if not node.level:
        return node.module or ""
    parts = package.split(".") if package else []
    keep = len(parts) - (node.level - 1)
    if keep < 0:
        raise ValueError(f"relative import beyond the top package: level {node.level}")
    base = ".".join(parts[:keep])
    if node.module:
        return f"{base}.{node.module}" if base else node.module
    return base


def _literal_import_module(node: ast.Call) -> str | None:
    """The name of an ``importlib.import_module("a.b")`` call with a literal string."""
    func = node.func
    called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
    if called != "import_module" or not node.args:
        return None
    first = node.args[0]
    if isinstance(first, ast.Constant) and isinstance(first.value, str):
        return first.value
    return None


def _targets(
    node: ast.AST, name: str, path: Path, modules: Mapping[str, Path]
) -> Iterator[str | None]:
    """The graph modules one AST node imports (None where a name is not in the graph)."""
    sibling = name.startswith("scripts.")
    if isinstance(node, ast.Import):
        for alias in node.names:
            local = f"scripts.{alias.name}" if sibling else None
            yield local if local in modules else _deepest(alias.name, modules)
    elif isinstance(node, ast.ImportFrom):
        source = _absolute(node, _package_of(name, path))
        if sibling and not node.level and f"scripts.{source}" in modules:
            source = f"scripts.{source}"
        for alias in node.names:
            sub = f"{source}.{alias.name}"
            yield sub if sub in modules else _deepest(source, modules)
    elif isinstance(node, ast.Call):
        literal = _literal_import_module(node)
        if literal is not None:
            yield _deepest(literal, modules)


def module_edges(name: str, path: Path, modules: Mapping[str, Path], base: Path) -> list[Edge]:
    """The edges out of one module: every import in its AST that names a module of the graph."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    where = str(path.relative_to(base))
    edges: dict[tuple[str, int], Edge] = {}
    for node in ast.walk(tree):
        if not isinstance(node, (ast.Import, ast.ImportFrom, ast.Call)):
            continue
        for target in _targets(node, name, path, modules):
            if target is not None:
                edges.setdefault((target, node.lineno), Edge(name, target, where, node.lineno))
    return sorted(edges.values(), key=lambda e: (e.line, e.target))


@dataclass
class Graph:
    """The modules (dotted name -> file) and every import edge between them."""

    modules: dict[str, Path]
    edges: list[Edge]

    def is_package(self, name: str) -> bool:
        """Whether ``name`` is a package's ``__init__``."""
        return self.modules[name].name == "__init__.py"


def build_graph(base: Path = REPO, roots: Iterable[str] = ROOTS) -> Graph:
    """All modules under ``base``'s ``roots`` and every import edge between them."""
    modules = find_modules(base, roots)
    edges = [e for name, path in modules.items() for e in module_edges(name, path, modules, base)]
    return Graph(modules, edges)


def circles(nodes: Sequence[str], edges: Iterable[Edge]) -> list[list[str]]:
    """The strongly connected components with more than one module, or one that imports itself
    (Tarjan's algorithm, iterative), each sorted, largest first."""
    succ: dict[str, list[str]] = {n: [] for n in nodes}
    loops: set[str] = set()
    for e in edges:
        succ.setdefault(e.source, []).append(e.target)
        succ.setdefault(e.target, [])
        if e.source == e.target:
            loops.add(e.source)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for root in succ:
        if root not in index:
            _strong_from(root, succ, index, low, stack, on_stack, found)
    kept = [sorted(c) for c in found if len(c) > 1 or c[0] in loops]
    return sorted(kept, key=lambda c: (-len(c), c))


def _strong_from(
    root: str,
    succ: Mapping[str, list[str]],
    index: dict[str, int],
    low: dict[str, int],
    stack: list[str],
    on_stack: set[str],
    found: list[list[str]],
) -> None:
    """Tarjan's depth-first pass from ``root`` without recursion (deep graphs, no stack limit)."""
    work = [(root, iter(succ[root]))]
    index[root] = low[root] = len(index)
    stack.append(root)
    on_stack.add(root)
    while work:
        node, children = work[-1]
        child = next(children, None)
        if child is not None:
            if child not in index:
                index[child] = low[child] = len(index)
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(succ[child])))
            elif child in on_stack:
                low[node] = min(low[node], index[child])
            continue
        work.pop()
        if work:
            parent = work[-1][0]
            low[parent] = min(low[parent], low[node])
        if low[node] == index[node]:
            component: list[str] = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                component.append(top)
                if top == node:
                    break
            found.append(component)


def _claims(entry: str, module: str) -> bool:
    """Whether a ``LAYERS`` entry claims ``module`` (``a.b`` exactly, ``a.b.*`` the package)."""
    if entry.endswith(".*"):
        package = entry[:-2]
        return module == package or module.startswith(package + ".")
    return module == entry


def layer_of(module: str, layers: Layers = LAYERS) -> int | None:
    """The index (0 = bottom) of the layer that claims ``module``: the most specific entry (the
    longest) decides; None when no entry claims it."""
    best: tuple[int, int] | None = None
    for rank, (_, entries) in enumerate(layers):
        for entry in entries:
            if _claims(entry, module) and (best is None or len(entry) > best[0]):
                best = (len(entry), rank)
    return None if best is None else best[1]


def unplaced(nodes: Iterable[str], layers: Layers = LAYERS) -> list[str]:
    """The modules no layer claims (each module must be in one)."""
    return [n for n in nodes if layer_of(n, layers) is None]


def stale_entries(nodes: Iterable[str], layers: Layers = LAYERS) -> list[str]:
    """The layer entries that claim no module (a module moved or removed: the table follows)."""
    names = list(nodes)
    return [e for _, entries in layers for e in entries if not any(_claims(e, n) for n in names)]


def upward(edges: Iterable[Edge], layers: Layers = LAYERS) -> list[Edge]:
    """The edges from a lower layer to a higher one."""
    ups = []
    for e in edges:
        low, high = layer_of(e.source, layers), layer_of(e.target, layers)
        if low is not None and high is not None and high > low:
            ups.append(e)
    return ups


def inward(graph: Graph) -> list[Edge]:
    """The edges from a module to the ``__init__`` of a package that contains it (its own
    package's facade, or an enclosing one's). A facade imports its modules, never the other way;
    a package's ``__main__`` (``python -m package``) is the one module that runs its package's
    facade."""
    return [
        e
        for e in graph.edges
        if graph.is_package(e.target)
        and e.source.startswith(e.target + ".")
        and not e.source.endswith(".__main__")
    ]


def findings(
    graph: Graph, layers: Layers = LAYERS, known: Iterable[Iterable[str]] = KNOWN_CIRCLES
) -> list[str]:
    """Every finding as a line of text: circles (but the ``known`` ones, which must still
    exist), upward edges, inward facade imports, modules in no layer, layer entries without a
    module."""
    lines = []
    expected = {tuple(sorted(c)) for c in known}
    found = circles(sorted(graph.modules), graph.edges)
    for circle in found:
        if tuple(circle) in expected:
            continue
        inside = set(circle)
        lines.append(f"circle of {len(circle)}: {', '.join(circle)}")
        lines.extend(f"    {e}" for e in graph.edges if e.source in inside and e.target in inside)
    gone = expected - {tuple(c) for c in found}
    lines.extend(f"known circle no longer found (remove it from KNOWN_CIRCLES): {c}" for c in gone)
    names = [name for name, _ in layers]
    for e in upward(graph.edges, layers):
        low, high = layer_of(e.source, layers), layer_of(e.target, layers)
        assert low is not None and high is not None
        lines.append(f"upward ({names[low]} -> {names[high]}): {e}")
    lines.extend(f"facade imported from inside its package: {e}" for e in inward(graph))
    lines.extend(f"in no layer: {name}" for name in unplaced(graph.modules, layers))
    lines.extend(
        f"layer entry without a module: {e}" for e in stale_entries(graph.modules, layers)
    )
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", type=Path, default=REPO, help="repository (default: this one)")
    parser.add_argument("--graph", action="store_true", help="print every edge too")
    args = parser.parse_args(argv)
    graph = build_graph(args.root)
    if args.graph:
        for e in graph.edges:
            print(e)
    found = circles(sorted(graph.modules), graph.edges)
    print(
        f"{len(graph.modules)} modules, {len(graph.edges)} imports, {len(found)} circles, "
        f"{sum(len(c) for c in found)} modules in circles"
        + "".join(f"\n  circle of {len(c)}: {', '.join(c)}" for c in found)
    )
    problems = findings(graph)
    clean = "no finding: no circle but the known ones, every import points down"
    print("\n".join(problems) if problems else clean)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
