"""``loadopt path PATHFILE.yaml [--json] [--quiet]``: the least-load joint path along a path file
(format: docs/path.md), printed as a table or one JSON object; a progress bar on stderr when stderr
is a terminal (not with ``--quiet``). Exit codes as ``loadopt solve``: 0 success (SUCCESS,
TIME_BUDGET_REACHED), 1 ran without success (EFFORT_LIMIT_EXCEEDED, UNREACHABLE, NO_CONNECTION,
CANCELLED), 2 bad input, 3 internal error."""

import math
import sys

import numpy as np

from ..exceptions import InvalidTask
from .common import solve_and_print

BAR_WIDTH = 30


def add_parser(sub):
    """Register the ``path`` verb."""
    p = sub.add_parser("path", help="least-load joint path along a path file (docs/path.md)")
    p.add_argument("pathfile", help="path file (YAML or JSON), see docs/path.md")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.set_defaults(run=run)


class ProgressBar:
    """A one-line progress bar on ``stream`` (redrawn with carriage returns)."""

    def __init__(self, stream):
        self.stream = stream

    def __call__(self, p):
        n = max(p.n_waypoints, 1)
        full = int(BAR_WIDTH * p.waypoints_done / n)
        cost = f"{p.best_cost:.4g}" if math.isfinite(p.best_cost) else "-"
        self.stream.write(
            f"\r[{'#' * full}{'.' * (BAR_WIDTH - full)}] {p.waypoints_done}/{p.n_waypoints} "
            f"{p.stage:<10} best {cost}  {p.elapsed_s:.1f} s"
        )
        if p.stage == "done":
            self.stream.write("\n")
        self.stream.flush()


def format_path(res) -> str:
    """Human-readable table of a PathResult; ``max util`` is the waypoint's largest utilisation,
    a fraction of the effort limit (1.000 = at the limit), as everywhere."""
    lines = [f"status:   {res.status.name} ({int(res.status)})", f"message:  {res.message}"]
    if res.q is None:
        return "\n".join(lines)
    lines += [
        f"time:     {res.solve_time_s:.2f} s, candidates per waypoint {min(res.candidates)}-"
        f"{max(res.candidates)}",
        "",
        f"{'wp':>4} {'cost':>11} {'max util':>10} {'step to next':>13}  q",
    ]
    per = res.max_joint_step is not None
    for i in range(len(res.q)):
        u = res.utilization[i]
        # a fraction of the effort limit (1 = at the limit), as in `loadopt solve` and the action
        umax = f"{max(u[~_nan(u)]):10.3f}" if (~_nan(u)).any() else f"{'-':>10}"
        nxt = (
            f"{abs(res.q[i + 1] - res.q[i]).max():13.4f}"
            if per and i + 1 < len(res.q)
            else " " * 13
        )
        qs = " ".join(f"{v:7.3f}" for v in res.q[i])
        lines.append(f"{i + 1:4d} {res.costs[i]:11.5g} {umax} {nxt}  {qs}")
    return "\n".join(lines)


def _nan(u):
    return np.isnan(u)


def run(args) -> int:
    """Solve the path file; print; the exit code (module docstring)."""
    from ..path import solve_path
    from ..path.pathfile import load_path_file

    def compute():
        model, pt = load_path_file(args.pathfile)
        bar = None if args.quiet or not sys.stderr.isatty() else ProgressBar(sys.stderr)
        return solve_path(model, pt, progress=bar)

    def bad_input(exc):
        kind = "invalid path file" if isinstance(exc, InvalidTask) else "model error"
        return f"{kind} {args.pathfile}: {exc}"

    return solve_and_print(compute, format_path, args.json, bad_input)
