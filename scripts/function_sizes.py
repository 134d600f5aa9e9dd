"""Functions that are too long or nested too deep, measured with ``ast``.

    python scripts/function_sizes.py [PATH ...] [--max-lines 60] [--max-depth 4]

For every function and method under PATH (files or folders; default ``loadopt_ros``) it counts
the code lines of its body: lines that are not blank, not comments and not the docstring (a
nested function's lines count in its own entry and in the enclosing one), and its nesting depth:
the deepest chain of compound statements (if, for, while, with, try, match) inside it, a nested
function starting again at 0. It prints each function over a limit, ``path:line name lines
depth``, and exits 1 if any is over (0 otherwise).
"""

import argparse
import ast
import io
import pathlib
import sys
import tokenize
from typing import NamedTuple

COMPOUND = (
    ast.If,
    ast.For,
    ast.AsyncFor,
    ast.While,
    ast.With,
    ast.AsyncWith,
    ast.Try,
    ast.Match,
)
if hasattr(ast, "TryStar"):
    COMPOUND += (ast.TryStar,)
FUNCTIONS = (ast.FunctionDef, ast.AsyncFunctionDef)


class FunctionSize(NamedTuple):
    """One function's measures: ``path``, first ``line``, qualified ``name``, ``lines`` (code
    lines of its body) and ``depth`` (compound statements nested inside it)."""

    path: str
    line: int
    name: str
    lines: int
    depth: int


def code_lines(source):
    """The set of line numbers (1-based) that hold a token other than a comment or a newline."""
    lines = set()
    skip = {tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type in skip or tok.type == tokenize.ENDMARKER:
            continue
        lines.update(range(tok.start[0], tok.end[0] + 1))
    return lines


def _docstring_lines(func):
    """The line numbers of a function's docstring (an empty set when it has none)."""
    first = func.body[0]
    if (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    ):
        return set(range(first.lineno, first.end_lineno + 1))
    return set()


def _is_elif(parent, child):
    """True when ``child`` is the ``elif`` branch of the ``if`` statement ``parent`` (written on
    the same column, unlike an ``if`` nested in an ``else`` block)."""
    return (
        isinstance(parent, ast.If)
        and isinstance(child, ast.If)
        and parent.orelse == [child]
        and child.col_offset == parent.col_offset
    )


def nesting_depth(node):
    """The deepest chain of compound statements below ``node``, not entering nested functions
    or classes (their bodies are measured on their own); an ``elif`` is on the level of its
    ``if``. 0 for a flat body."""
    deepest = 0
    for child in ast.iter_child_nodes(node):
        if isinstance(child, FUNCTIONS + (ast.ClassDef, ast.Lambda)):
            continue
        inner = nesting_depth(child)
        if isinstance(child, COMPOUND) and not _is_elif(node, child):
            inner += 1
        deepest = max(deepest, inner)
    return deepest


def _functions(tree):
    """Every function of a module with its dotted name (``Class.method``, ``outer.inner``)."""
    stack = [(node, "") for node in tree.body]
    while stack:
        node, prefix = stack.pop()
        if isinstance(node, FUNCTIONS + (ast.ClassDef,)):
            name = prefix + node.name
            if isinstance(node, FUNCTIONS):
                yield node, name
            stack.extend((child, name + ".") for child in ast.iter_child_nodes(node))
        else:
            stack.extend((child, prefix) for child in ast.iter_child_nodes(node))


def measure_file(path):
    """A ``FunctionSize`` for every function of the Python file ``path``, in line order."""
    source = pathlib.Path(path).read_text(encoding="utf-8")
    tree = ast.parse(source, filename=str(path))
    code = code_lines(source)
    sizes = []
    for func, name in _functions(tree):
        body = set(range(func.body[0].lineno, func.end_lineno + 1)) - _docstring_lines(func)
        sizes.append(
            FunctionSize(str(path), func.lineno, name, len(body & code), nesting_depth(func))
        )
    return sorted(sizes, key=lambda s: s.line)


def measure(paths):
    """A ``FunctionSize`` for every function in the files and folders ``paths`` (``*.py``)."""
    sizes = []
    for root in map(pathlib.Path, paths):
        files = sorted(root.rglob("*.py")) if root.is_dir() else [root]
        for path in files:
            sizes.extend(measure_file(path))
    return sizes


def offenders(sizes, max_lines, max_depth):
    """The measured functions with more than ``max_lines`` code lines or a nesting depth over
    ``max_depth``."""
    return [s for s in sizes if s.lines > max_lines or s.depth > max_depth]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paths", nargs="*", default=["loadopt_ros"])
    ap.add_argument("--max-lines", type=int, default=60, help="code lines per function")
    ap.add_argument("--max-depth", type=int, default=4, help="nested compound statements")
    args = ap.parse_args(argv)
    over = offenders(measure(args.paths), args.max_lines, args.max_depth)
    for s in over:
        print(f"{s.path}:{s.line} {s.name} lines={s.lines} depth={s.depth}")
    print(f"{len(over)} functions over {args.max_lines} code lines or depth {args.max_depth}")
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main())
