"""``loadopt``: the offline command line front end.

    loadopt solve TASK.yaml [--json]     solve one task file (taskfile.py), print the result

Each verb registers itself in one small ``_add_<verb>`` function and runs in ``_run_<verb>``;
``replay`` and ``export`` (MCAP solve logs) are added the same way in ``_VERBS``. Exit codes: 0 the
solve succeeded (status SUCCESS, TIME_BUDGET_REACHED, CONFIGURATION_INDEPENDENT), 1 it ran but did
not succeed (EFFORT_LIMIT_EXCEEDED, UNREACHABLE), 2 bad input (task file, model), never a traceback.
"""

import argparse
import json
import math
import sys

from .exceptions import InvalidTask, LoadoptError, ModelError

EXIT_OK, EXIT_FAILED, EXIT_INPUT = 0, 1, 2


def _clean(v):
    """JSON-safe: NaN/inf -> None."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, list):
        return [_clean(x) for x in v]
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    return v


def format_result(res) -> str:
    """Human-readable table of a SolveResult."""
    lines = [f"status:       {res.status.name} ({int(res.status)})", f"message:      {res.message}"]
    if res.q is not None:
        lines += [f"cost:         {res.cost:.6g}   (start {res.initial_cost:.6g}, worst {res.worst_cost:.6g})",
                  f"reduction:    {res.reduction:.2f} %",
                  f"force scale:  {res.force_scale:.6g}",
                  f"pose error:   {res.pose_error:.3g}",
                  f"solve time:   {1e3 * res.solve_time_s:.1f} ms, {res.evaluations} evaluations",
                  "",
                  f"{'joint':<28} {'q':>10} {'q start':>10} {'tau':>11} {'util %':>8}"]
        for i, name in enumerate(res.joint_names):
            u = res.utilization[i]
            us = f"{100 * u:8.1f}" if math.isfinite(u) else f"{'-':>8}"
            q0 = res.q_initial[i] if res.q_initial is not None else float("nan")
            lines.append(f"{name:<28} {res.q[i]:10.4f} {q0:10.4f} {res.tau[i]:11.4f} {us}")
    return "\n".join(lines)


# ---------------------------------------------------------------------------- solve
def _add_solve(sub):
    p = sub.add_parser("solve", help="solve one task file and print the result")
    p.add_argument("task", help="task file (YAML or JSON), see docs/solver.md")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--reference", action="store_true", help="brute-force reference mode (slow)")
    p.set_defaults(run=_run_solve)


def _run_solve(args) -> int:
    from .search import solve
    from .taskfile import load_task_file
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


# ---------------------------------------------------------------------------- replay / export
# (MCAP solve logs; added by the solve_log work as _add_replay / _add_export)

from .replay import add_export_parser, add_replay_parser  # noqa: E402  (solve log verbs)

_VERBS = [_add_solve, add_replay_parser, add_export_parser]

from .study.cli import add_parser as add_study_parser  # noqa: E402  (loadopt study, issue 12)
_VERBS.append(add_study_parser)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="loadopt", description="load-minimising robot configurations")
    sub = parser.add_subparsers(dest="verb", required=True)
    for add in _VERBS:
        add(sub)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # a bug: say what, without a traceback
        print(f"loadopt: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
