"""Imports point down: the import graph of ``loadopt_ros/``, ``bench/`` and ``scripts/``, read from
the source by ``scripts/import_layers.py`` (every import wherever it stands, ``TYPE_CHECKING``
included), has no circle and no import against the layer order ``LAYERS`` of that script, which
``docs/architecture.md`` draws. The checker itself is tried on small packages with planted
faults."""

import importlib.util
import re
import sys
import textwrap
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def _checker():
    spec = importlib.util.spec_from_file_location(
        "import_layers", REPO / "scripts" / "import_layers.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up while it runs
    spec.loader.exec_module(module)
    return module


LAYERS = _checker()


def test_the_repository_keeps_the_layers():
    """No circle (but the listed known ones, which must still exist), no upward import, no
    module importing its own package's facade, every module in a layer."""
    graph = LAYERS.build_graph(REPO)
    assert len(graph.modules) > 150 and len(graph.edges) > 600  # the whole tree was read
    problems = LAYERS.findings(graph)
    assert not problems, "\n".join(problems)


def _write(base: Path, files: dict) -> Path:
    for name, text in files.items():
        path = base / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return base


# pkg: low <-> mid is a circle (one side inside a function), low -> high goes up (under
# TYPE_CHECKING), sub/inner imports its own package's facade.
PLANTED = {
    "pkg/__init__.py": "from .low import f\n",
    "pkg/low.py": """
        from typing import TYPE_CHECKING

        if TYPE_CHECKING:
            from pkg.high import H


        def f():
            from . import mid

            return mid
    """,
    "pkg/mid.py": "import pkg.low.nothing_here\n",
    "pkg/high.py": "from .sub import leaf, thing\nH = 1\n",
    "pkg/sub/__init__.py": "thing = 1\n",
    "pkg/sub/leaf.py": "x = 1\n",
    "pkg/sub/inner.py": "from pkg import sub\nfrom .. import mid\n",
    "pkg/sub/__main__.py": "from . import thing\n",
    "pkg/tool.py": 'import importlib\n\nhigh = importlib.import_module("pkg.high")\n',
}
PLANTED_LAYERS = (
    ("low", ("pkg.low", "pkg.mid")),
    ("sub", ("pkg.sub.*",)),
    ("high", ("pkg.high",)),
    ("facade", ("pkg",)),
    ("tools", ("pkg.tool",)),
)


def _edges(graph):
    return {(e.source, e.target) for e in graph.edges}


def test_every_import_form_is_an_edge(tmp_path):
    """Module level, inside a function, under TYPE_CHECKING, relative (one and two levels),
    ``import a.b.c`` to the deepest module, ``from package import module`` to the submodule,
    ``from package import name`` to the package's ``__init__``, ``import_module("...")``."""
    graph = LAYERS.build_graph(_write(tmp_path, PLANTED), ["pkg"])
    assert _edges(graph) == {
        ("pkg", "pkg.low"),
        ("pkg.low", "pkg.high"),  # under TYPE_CHECKING
        ("pkg.low", "pkg.mid"),  # inside a function, from . import module
        ("pkg.mid", "pkg.low"),  # import pkg.low.nothing_here: the deepest module
        ("pkg.high", "pkg.sub.leaf"),  # from .sub import leaf: a submodule
        ("pkg.high", "pkg.sub"),  # from .sub import thing: a name of the package
        ("pkg.sub.inner", "pkg.sub"),  # from pkg import sub: the package itself
        ("pkg.sub.inner", "pkg.mid"),  # from .. import mid
        ("pkg.sub.__main__", "pkg.sub"),
        ("pkg.tool", "pkg.high"),  # importlib.import_module("pkg.high")
    }
    line = {(e.source, e.target): e.line for e in graph.edges}
    assert line["pkg.low", "pkg.mid"] == 9 and line["pkg.low", "pkg.high"] == 5


def test_a_script_imports_its_sibling_by_its_bare_name(tmp_path):
    """``scripts/`` puts its own folder on sys.path: ``import b`` there is ``scripts/b.py``; a
    name that is no sibling is outside the graph."""
    files = {"scripts/a.py": "import b\nimport json\nfrom b import c\n", "scripts/b.py": "c = 1\n"}
    graph = LAYERS.build_graph(_write(tmp_path, files), ["scripts"])
    assert _edges(graph) == {("scripts.a", "scripts.b")}
    assert [e.line for e in graph.edges] == [1, 3]


def test_a_planted_circle_and_an_upward_import_are_reported(tmp_path):
    """The checker names the circle with its edges, the upward import with its layers and
    place, and the facade imported from inside its package (a ``__main__`` may import it)."""
    graph = LAYERS.build_graph(_write(tmp_path, PLANTED), ["pkg"])
    assert LAYERS.circles(sorted(graph.modules), graph.edges) == [["pkg.low", "pkg.mid"]]
    problems = LAYERS.findings(graph, PLANTED_LAYERS, known=())
    assert problems[0] == "circle of 2: pkg.low, pkg.mid"
    assert "    pkg.low -> pkg.mid  (pkg/low.py:9)" in problems
    assert "    pkg.mid -> pkg.low  (pkg/mid.py:1)" in problems
    assert "upward (low -> high): pkg.low -> pkg.high  (pkg/low.py:5)" in problems
    assert "facade imported from inside its package: pkg.sub.inner -> pkg.sub" in "\n".join(
        problems
    )
    assert len(problems) == 5, problems  # nothing else: sub/inner -> mid points down


def test_the_same_package_without_the_faults_is_clean(tmp_path):
    """Take the three faults out and nothing is reported: the findings above are the faults."""
    files = dict(PLANTED)
    files["pkg/low.py"] = "def f():\n    return 1\n"
    files["pkg/sub/inner.py"] = "from .. import mid\n"
    graph = LAYERS.build_graph(_write(tmp_path, files), ["pkg"])
    assert LAYERS.findings(graph, PLANTED_LAYERS, known=()) == []


def test_known_circles_unplaced_modules_and_stale_entries(tmp_path):
    """A circle listed as known is not reported while it exists, and is reported once it is
    gone; a module no layer claims and an entry that claims no module are findings."""
    graph = LAYERS.build_graph(_write(tmp_path, PLANTED), ["pkg"])
    known = [("pkg.mid", "pkg.low")]
    problems = LAYERS.findings(graph, PLANTED_LAYERS, known=known)
    assert not any(p.startswith("circle") for p in problems)
    layers = (("low", ("pkg.low", "pkg.gone")),) + PLANTED_LAYERS[1:]
    (tmp_path / "pkg" / "mid.py").write_text("x = 1\n")  # the circle is gone
    problems = LAYERS.findings(LAYERS.build_graph(tmp_path, ["pkg"]), layers, known=known)
    assert "known circle no longer found (remove it from KNOWN_CIRCLES): " in "\n".join(problems)
    assert "in no layer: pkg.mid" in problems
    assert "layer entry without a module: pkg.gone" in problems


def _short(entry: str) -> str:
    """A layer entry as docs/architecture.md writes it: ``loadopt_ros.search.*`` -> ``search/``,
    ``loadopt_ros.model`` -> ``model``, ``loadopt_ros`` -> ``__init__``, ``bench.*`` ->
    ``bench/``."""
    if entry == "loadopt_ros":
        return "__init__"
    entry = entry.removeprefix("loadopt_ros.")
    return entry[:-2].replace(".", "/") + "/" if entry.endswith(".*") else entry


def test_the_architecture_doc_draws_the_same_layers():
    """docs/architecture.md's "## Layers" diagram: one line per layer, top layer first, its name
    and its modules, as in ``LAYERS``."""
    text = (REPO / "docs" / "architecture.md").read_text(encoding="utf-8")
    section = text.split("\n## Layers\n", 1)[1]
    diagram = re.search(r"```text\n(.*?)```", section, re.S).group(1)
    drawn = [re.split(r"\s{2,}", line.strip(), maxsplit=1) for line in diagram.splitlines()]
    drawn = [(name, {m.strip() for m in rest.split(",")}) for name, rest in drawn]
    table = [(name, {_short(e) for e in entries}) for name, entries in reversed(LAYERS.LAYERS)]
    assert drawn == table
