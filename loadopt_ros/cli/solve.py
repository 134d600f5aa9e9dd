"""``loadopt solve TASK.yaml [--json] [--reference]``: solve one task file, print the result."""

import argparse

from ..exceptions import InvalidTask
from ..result import SolveResult
from .common import Subparsers, format_result, solve_and_print


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser("solve", help="solve one task file and print the result")
    p.add_argument("task", help="task file (YAML or JSON), see docs/solver.md")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--reference", action="store_true", help="brute-force reference mode (slow)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..search import solve
    from ..taskfile import load_task_file

    def compute() -> SolveResult:
        model, task = load_task_file(args.task)
        return solve(model, task, reference=args.reference)

    def bad_input(exc: Exception) -> str:
        kind = "invalid task" if isinstance(exc, InvalidTask) else "model error"
        return f"{kind} in {args.task}: {exc}"

    return solve_and_print(compute, format_result, args.json, bad_input)
