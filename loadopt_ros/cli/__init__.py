"""``loadopt``: the offline command line front end.

    loadopt solve TASK.yaml [--json] [--reference]   solve one task file, print the result
    loadopt replay LOG... [--tol T]                  solve every logged request again and compare
    loadopt export LOG DIR [--urdf-files]            write each logged solve as a task file
    loadopt path PATHFILE [--json] [--quiet]         least-load joint path along a path file
    loadopt srdf URDF [--output FILE] [--margin M]   the automatic collision-pair rule's SRDF
    loadopt study STUDY.yaml --output OUT.parquet    a study over many tasks, on Ray
    loadopt study plot OUT.parquet --output DIR      its pictures
    loadopt cell FILE                                check a cell file, name what is wrong
    loadopt sim [SCENARIO ...]                       press in MuJoCo: torques measured vs predicted
    loadopt --version                                the installed version

One module per verb (``cli/<verb>.py``), each with ``add_parser(subparsers)`` (registers the verb
and sets ``run``) and ``run(args) -> exit code``; ``VERBS`` lists them in help order. Adding a verb
is one module plus one entry in ``VERBS``. Exit codes: 0 the solve succeeded (status SUCCESS,
TIME_BUDGET_REACHED, CONFIGURATION_INDEPENDENT), 1 it ran but did not succeed
(EFFORT_LIMIT_EXCEEDED, UNREACHABLE) or a replay mismatched, 2 bad input (task file, model,
log, a flag; also an input so large or so deeply nested that it exhausts memory or the recursion
limit) or an optional package the verb needs is not installed (one line naming it,
``optional.py``),
3 an internal error (one line, never a traceback), 141 stdout was closed by its reader (e.g.
``| head -1``; nothing more is printed).
"""

import argparse
import os
import sys
from typing import Optional, Sequence

from . import cell, export, path, replay, sim, solve, srdf, study
from ..exceptions import LoadoptError
from .common import EXIT_FAILED, EXIT_INPUT, EXIT_OK, format_result

VERBS = [solve, replay, export, path, srdf, study, cell, sim]
EXIT_PIPE = 141  # stdout closed by its reader: as a process ended by SIGPIPE (128 + 13)

__all__ = [
    "main",
    "build_parser",
    "VERBS",
    "EXIT_OK",
    "EXIT_FAILED",
    "EXIT_INPUT",
    "format_result",
]


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's final flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def version() -> str:
    """The installed loadopt_ros distribution's version (setup.py, package.xml)."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version

    try:
        return dist_version("loadopt_ros")
    except PackageNotFoundError:  # a source tree on PYTHONPATH, not installed
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    """The ``loadopt`` parser with every verb of ``VERBS``."""
    parser = argparse.ArgumentParser(
        prog="loadopt", description="load-minimising robot configurations"
    )
    parser.add_argument("--version", action="version", version=f"loadopt {version()}")
    sub = parser.add_subparsers(dest="verb", required=True)
    for verb in VERBS:
        verb.add_parser(sub)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run one verb; returns its exit code."""
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # e.g. `loadopt replay LOG | head -1`: the reader has gone
        _silence_stdout()
        return EXIT_PIPE
    except ImportError as exc:  # an optional package missing (loadopt_ros/optional.py)
        missing = _missing_optional(exc)
        if not missing:
            print(f"loadopt: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
            return 3
        print(f"loadopt: {missing}", file=sys.stderr)
        return EXIT_INPUT
    except LoadoptError as exc:  # a bad input a verb did not catch itself
        print(f"loadopt: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except (MemoryError, RecursionError) as exc:  # the bounds should have caught the input
        print(
            f"loadopt: the input is too large or too deeply nested ({type(exc).__name__})",
            file=sys.stderr,
        )
        return EXIT_INPUT
    except Exception as exc:  # a bug: say what, without a traceback
        print(f"loadopt: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 3


def _missing_optional(exc: ImportError) -> str:
    """The one line of an optional package that is not installed, "" for another ImportError."""
    from .. import optional

    if isinstance(exc, optional.MissingDependency):
        return str(exc)
    name = (getattr(exc, "name", None) or "").split(".")[0]
    if name in optional.OPTIONAL and not optional.found(name):
        dist, feature = optional.OPTIONAL[name]
        return f"{feature} needs {dist}, which is not installed: pip install {dist}"
    return ""
