"""``loadopt solve TASK.yaml [--json] [--reference]``: solve one task file, print the result."""

import json
import sys

from ..exceptions import InvalidTask, LoadoptError, ModelError
from .common import EXIT_FAILED, EXIT_INPUT, EXIT_OK, _clean, format_result


def add_parser(sub):
    p = sub.add_parser("solve", help="solve one task file and print the result")
    p.add_argument("task", help="task file (YAML or JSON), see docs/solver.md")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--reference", action="store_true", help="brute-force reference mode (slow)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..search import solve
    from ..taskfile import load_task_file

    try:
        model, task = load_task_file(args.task)
        res = solve(model, task, reference=args.reference)
    except (InvalidTask, ModelError, LoadoptError) as exc:
        kind = "invalid task" if isinstance(exc, InvalidTask) else "model error"
        print(f"loadopt: {kind} in {args.task}: {exc}", file=sys.stderr)
        return EXIT_INPUT
    if args.json:
        print(json.dumps(_clean(res.to_dict())))
    else:
        print(format_result(res))
    return EXIT_OK if res.success else EXIT_FAILED
