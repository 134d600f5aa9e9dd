"""Type-hint coverage of the package: per module, the share of function arguments and returns that
carry an annotation, for every function and for the public signatures alone.

    python scripts/type_coverage.py                 # every module of loadopt_ros, then the total
    python scripts/type_coverage.py loadopt_ros/search loadopt_ros/statics.py   # these only

Counted with ``ast`` (nothing is imported): every ``def`` (methods and nested functions included)
contributes its arguments (``self``/``cls`` of a method excepted, ``*args``/``**kwargs`` included)
and its return (except ``__init__``'s, always None). A signature is public when its name has no
leading underscore (dunders are public), it is not nested in a function, its class (if any) is
public and its module path has no private part.
"""

import argparse
import ast
import os
import sys
from typing import Iterator, NamedTuple

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = "loadopt_ros"


class Counts(NamedTuple):
    """Hinted and total arguments and returns of a set of signatures (counts)."""

    args: int = 0
    args_hinted: int = 0
    returns: int = 0
    returns_hinted: int = 0

    def __add__(self, other: object) -> "Counts":
        assert isinstance(other, Counts)
        return Counts(*(a + b for a, b in zip(self, other)))

    @property
    def total(self) -> int:
        """Arguments plus returns (count)."""
        return self.args + self.returns

    @property
    def hinted(self) -> int:
        """Annotated arguments plus annotated returns (count)."""
        return self.args_hinted + self.returns_hinted

    @property
    def share(self) -> float:
        """Annotated share of arguments and returns (percent; 100 for no signature)."""
        return 100.0 * self.hinted / self.total if self.total else 100.0


class ModuleCoverage(NamedTuple):
    """One module's counts: every signature and the public ones."""

    module: str
    every: Counts
    public: Counts


def _is_public(name: str) -> bool:
    return not name.startswith("_") or (name.startswith("__") and name.endswith("__"))


def _signature(fn: ast.FunctionDef | ast.AsyncFunctionDef, method: bool) -> Counts:
    a = fn.args
    args = [*a.posonlyargs, *a.args]
    static = any(isinstance(d, ast.Name) and d.id == "staticmethod" for d in fn.decorator_list)
    if method and not static and args:
        args = args[1:]
    args += a.kwonlyargs + [x for x in (a.vararg, a.kwarg) if x is not None]
    hinted = sum(x.annotation is not None for x in args)
    ret = 0 if fn.name == "__init__" else 1
    ret_hinted = ret if fn.returns is not None else 0
    return Counts(len(args), hinted, ret, ret_hinted)


def _walk(node: ast.AST, public: bool, method: bool) -> Iterator[tuple[bool, Counts]]:
    for child in ast.iter_child_nodes(node):
        if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield public and _is_public(child.name), _signature(child, method)
            yield from _walk(child, False, False)
        elif isinstance(child, ast.ClassDef):
            yield from _walk(child, public and _is_public(child.name), True)
        elif not isinstance(child, ast.Lambda):
            yield from _walk(child, public, method)


def module_coverage(path: str) -> ModuleCoverage:
    """Counts of one source file (``path`` absolute or relative to the repository root)."""
    full = path if os.path.isabs(path) else os.path.join(ROOT, path)
    rel = os.path.relpath(full, ROOT)
    parts = rel[: -len(".py")].split(os.sep)
    module = ".".join(p for p in parts if p != "__init__")
    private = any(p.startswith("_") and p != "__init__" and p != "__main__" for p in parts)
    with open(full, encoding="utf-8") as f:
        tree = ast.parse(f.read(), filename=rel)
    every, public = Counts(), Counts()
    for is_public, counts in _walk(tree, not private, False):
        every += counts
        if is_public:
            public += counts
    return ModuleCoverage(module, every, public)


def source_files(targets: list[str]) -> list[str]:
    """The ``.py`` files under each target (a file or a folder, relative to the root), sorted."""
    out: list[str] = []
    for target in targets:
        full = os.path.join(ROOT, target)
        if os.path.isfile(full):
            out.append(target)
            continue
        for folder, dirs, files in os.walk(full):
            dirs[:] = sorted(d for d in dirs if d != "__pycache__")
            out += [
                os.path.relpath(os.path.join(folder, n), ROOT) for n in files if n.endswith(".py")
            ]
    return sorted(out)


def coverage(targets: list[str]) -> list[ModuleCoverage]:
    """Counts of every module under the targets, in path order."""
    return [module_coverage(p) for p in source_files(targets)]


def _row(name: str, every: Counts, public: Counts) -> str:
    return (
        f"{name:<44} {every.args_hinted:>4}/{every.args:<4} {every.returns_hinted:>4}/"
        f"{every.returns:<4} {every.share:6.1f} %   {public.hinted:>4}/{public.total:<4}"
        f" {public.share:6.1f} %"
    )


def table(rows: list[ModuleCoverage]) -> str:
    """The text table: a line per module, then the total (shares in percent)."""
    head = (
        f"{'module':<44} {'args':>9} {'returns':>9} {'all %':>8}   {'public':>9} {'public %':>8}"
    )
    lines = [head]
    lines += [_row(r.module, r.every, r.public) for r in rows]
    every = sum((r.every for r in rows), Counts())
    public = sum((r.public for r in rows), Counts())
    lines.append(_row("total", every, public))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Print the table; returns the exit code (0)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "targets", nargs="*", default=[PACKAGE], help="files or folders (root-relative)"
    )
    args = ap.parse_args(argv)
    print(table(coverage(args.targets)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
