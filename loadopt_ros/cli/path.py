"""``loadopt path PATHFILE.yaml [--json] [--quiet] [--timed] [--max-acceleration A ...]``: the
least-load joint path along a path file (format: docs/path.md), timed (``path/timing.py``),
printed as a table or one JSON object (with ``trajectory``: joint_names and points with
positions, velocities and time_from_start in s, as a JointTrajectoryController takes them, no
accelerations: ``ros/trajectory.py`` says why; and ``timing``: what limited it, the loads along
it). ``--timed`` adds the timing's table (per joint: the limits and the highest utilisation of
each); ``--max-acceleration`` overrides the file's ``max_acceleration``. With a ``q_start`` the
trajectory begins there, with the approach to the first waypoint (``path/approach.py``);
``--no-approach`` (or the file's ``approach: false``) begins it at the first waypoint. A progress
bar on stderr when stderr is a terminal (not with ``--quiet``). Exit codes as ``loadopt solve``: 0
success (SUCCESS, TIME_BUDGET_REACHED), 1 ran without success (EFFORT_LIMIT_EXCEEDED,
UNREACHABLE, NO_CONNECTION, CANCELLED), 2 bad input, 3 internal error."""

import argparse
import math
import sys
from typing import TYPE_CHECKING, Any, Dict, TextIO

import numpy as np

from ..exceptions import InvalidTask
from .common import Subparsers, solve_and_print

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..path import PathResult, PathTask, Progress
    from ..path.timed import TimedPath

BAR_WIDTH = 30


def add_parser(sub: Subparsers) -> None:
    """Register the ``path`` verb."""
    p = sub.add_parser("path", help="least-load joint path along a path file (docs/path.md)")
    p.add_argument("pathfile", help="path file (YAML or JSON), see docs/path.md")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.add_argument(
        "--timed",
        action="store_true",
        help="also print the timing table: per joint its limits and highest utilisations",
    )
    p.add_argument(
        "--max-acceleration",
        type=_acceleration,
        nargs="+",
        metavar="A",
        help="the trajectory's acceleration limits instead of the file's max_acceleration: one "
        "value (every free joint) or one per free joint, rad/s^2 | m/s^2",
    )
    p.add_argument(
        "--no-approach",
        action="store_true",
        help="begin the trajectory at the first waypoint, not with the approach from q_start",
    )
    p.set_defaults(run=run)


def _acceleration(text: str) -> float:
    """``--max-acceleration``'s type: a number within ``path.spec.ACCELERATION_RANGE``
    (argparse's error, exit 2, before anything is solved)."""

    from ..path.spec import ACCELERATION_RANGE

    lo, hi = ACCELERATION_RANGE
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not lo <= value <= hi:  # NaN fails too
        raise argparse.ArgumentTypeError(
            f"{text!r}: must be within [{lo:g}, {hi:g}] rad/s^2 | m/s^2"
        )
    return value


class TimedRun:
    """A path result with its timing: what ``solve_and_print`` prints."""

    def __init__(
        self,
        model: "RobotModel",
        pt: "PathTask",
        res: "PathResult",
        timed: "TimedPath",
        table_timing: bool = False,
    ) -> None:
        self.model, self.pt, self.res, self.timed = model, pt, res, timed
        self.table_timing = table_timing

    @property
    def success(self) -> bool:
        return self.res.success

    def to_dict(self) -> Dict[str, Any]:
        d = self.res.to_dict()
        d["trajectory"] = trajectory_dict(self.model, self.timed, self.pt.free_joints_only)
        d["timing"] = self.timed.to_dict()
        return d


def trajectory_dict(model: "RobotModel", timed: "TimedPath", free_only: bool) -> Dict[str, Any]:
    """The trajectory as a JointTrajectory-like dict (time_from_start in s)."""
    if not timed.timed:
        return {"joint_names": list(timed.joint_names), "points": []}
    names, P, V, _ = timed.rows(model, free_only)
    assert P is not None and V is not None  # a timed path has both (path/timed.py)
    points = [
        {"positions": P[k].tolist(), "velocities": V[k].tolist(), "time_from_start": float(t)}
        for k, t in enumerate(timed.times)
    ]
    return {"joint_names": names, "points": points}


def format_timing(timed: "TimedPath") -> str:
    """The timing table: per free joint its limits and the highest utilisation of each kind
    (fractions, 1 = at the limit) along the timed trajectory."""
    lines = [f"timing:   {timed.summary()}"]
    if not timed.timed:
        return "\n".join(lines)
    lim = timed.limits
    velocities, accelerations, loads = timed.velocities, timed.accelerations, timed.loads
    # a timed path has all three (path/timed.py)
    assert velocities is not None and accelerations is not None and loads is not None
    vel = np.max(np.abs(velocities), axis=0) / lim.velocity
    acc = np.max(np.abs(accelerations), axis=0) / lim.acceleration
    eff = np.max(np.abs(loads), axis=0) / lim.effort
    lines += [
        "",
        f"{'joint':<24} {'v max':>8} {'a max':>8} {'tau max':>9} {'util v':>7} {'util a':>7} "
        f"{'util tau':>8}",
    ]
    for j, name in enumerate(timed.joint_names):
        cells = [_num(lim.velocity[j], 8), _num(lim.acceleration[j], 8), _num(lim.effort[j], 9)]
        utils = [_num(u, 7, ".3f") for u in (vel[j], acc[j])] + [_num(eff[j], 8, ".3f")]
        lines.append(f"{name:<24} " + " ".join(cells + utils))
    return "\n".join(lines)


def _num(v: float, width: int, fmt: str = ".4g") -> str:
    return f"{v:{width}{fmt}}" if np.isfinite(v) and v != 0 or v == 0 else f"{'-':>{width}}"


class ProgressBar:
    """A one-line progress bar on ``stream`` (redrawn with carriage returns)."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream

    def __call__(self, p: "Progress") -> None:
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


def format_path(res: "PathResult") -> str:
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
    util, costs = res.utilization, res.costs
    assert util is not None and costs is not None  # set with q (path/report.py)
    for i in range(len(res.q)):
        u = util[i]
        # a fraction of the effort limit (1 = at the limit), as in `loadopt solve` and the action
        umax = f"{max(u[~_nan(u)]):10.3f}" if (~_nan(u)).any() else f"{'-':>10}"
        nxt = (
            f"{abs(res.q[i + 1] - res.q[i]).max():13.4f}"
            if per and i + 1 < len(res.q)
            else " " * 13
        )
        qs = " ".join(f"{v:7.3f}" for v in res.q[i])
        lines.append(f"{i + 1:4d} {costs[i]:11.5g} {umax} {nxt}  {qs}")

    return "\n".join(lines)


def _nan(u: np.ndarray) -> np.ndarray:
    return np.isnan(u)


def run(args: argparse.Namespace) -> int:
    """Solve the path file; print; the exit code (module docstring)."""
    from ..path import solve_path
    from ..path.pathfile import load_path_file
    from ..path.timing import time_path

    def compute() -> TimedRun:
        model, pt = load_path_file(args.pathfile)
        if args.no_approach:
            pt.approach = False
        bar = None if args.quiet or not sys.stderr.isatty() else ProgressBar(sys.stderr)
        res = solve_path(model, pt, progress=bar)
        timed = time_path(model, pt, res, max_acceleration=args.max_acceleration)
        return TimedRun(model, pt, res, timed, args.timed)

    def bad_input(exc: Exception) -> str:
        kind = "invalid path file" if isinstance(exc, InvalidTask) else "model error"
        return f"{kind} {args.pathfile}: {exc}"

    def table(run_: TimedRun) -> str:
        if run_.table_timing:
            return format_path(run_.res) + "\n\n" + format_timing(run_.timed)
        return format_path(run_.res) + "\n\ntiming:   " + run_.timed.summary()

    return solve_and_print(compute, table, args.json, bad_input)
