"""The approach: the trajectory begins where the robot stands, not at the first waypoint.

A JointTrajectoryController commands a trajectory's first point on its first cycle; MoveIt's
trajectories begin at the current state. When the path task has a start (``q_start``: the path
file's, the goal's ``initial`` or the latest ``joint_states``) and ``approach`` is on (the
default), the timed trajectory is: the approach from q_start to waypoint 0, then the path.

- Geometry: the straight joint-space line q(s) = q_start + s (q_0 - q_start), s in [0, 1]
  (continuous joints are already unwrapped next to q_start by the path solver: the short way).
  Both ends lie within the joint box, so the line does (the box is convex).
- Checked: with collision checking on, the signed distances of the path's pairs (self and the
  obstacles, ``clearance``) at points no more than ``CHECK_STEP`` apart (largest joint
  change, rad | m) must stay >= the collision margin, or >= the start's own distance when the
  robot already stands closer than the margin (never < 0). A line that fails is not used: the
  trajectory then begins at waypoint 0 and the message names the pair, its distance and where
  (a free-space planner, e.g. MoveIt, must bring the robot there).
- Timed: under the same limits as the path (velocity, acceleration, effort; ``path/timing.py``),
  rest to rest, with no wrench (the tool touches nothing before waypoint 0; the path's first
  point, at rest, then carries waypoint 0's wrench).
- Joined: the approach's points, then the path's, shifted by the approach's duration; the
  junction (waypoint 0, at rest) is one point. ``waypoint_points`` count from the first point;
  ``bindings`` are both parts' as shares of the whole duration, the approach's from waypoint -1
  (the start) to 0; ``peaks`` cover both.
"""

import math
from typing import TYPE_CHECKING, List, NamedTuple, Optional

import numpy as np

from ..arrays import Matrix, Vector
from ..constraints.pair_distances import clearance
from ..manifold import TaskManifold
from .timed import Binding, Peak, TimedPath, TimingStatus

if TYPE_CHECKING:
    from ..model import RobotModel
    from .spec import PathTask

CHECK_STEP = 0.01  # rad | m: the line is checked at least this densely (largest joint change)
SAME = 1e-12  # rad | m: a start this close to waypoint 0 needs no approach


class ApproachCheck(NamedTuple):
    """The line's check: ``ok``; the smallest signed distance (m; nan: not checked) and where
    (fraction of the line, 0 = the start); ``problem``: why it is refused ("" when ok)."""

    ok: bool
    distance: float
    at: float
    problem: str


def approach_line(q_start: Vector, q0: Vector, step: float = CHECK_STEP) -> Matrix:
    """Returns the checked points of the line q_start -> q0 (rows; both ends included)."""
    dq = np.asarray(q0, dtype=float) - np.asarray(q_start, dtype=float)
    n = max(1, int(math.ceil(float(np.max(np.abs(dq))) / step)))
    s = np.linspace(0.0, 1.0, n + 1)
    return np.asarray(q_start, dtype=float) + s[:, None] * dq


def check_approach(
    model: "RobotModel", path_task: "PathTask", q_start: Vector, q0: Vector
) -> ApproachCheck:
    """Returns the ``ApproachCheck`` of the line (module docstring)."""
    lo, hi = model.lower - 1e-9, model.upper + 1e-9
    outside = np.nonzero((q_start < lo) | (q_start > hi))[0]
    if len(outside):
        j = int(outside[0])
        return ApproachCheck(
            False,
            float("nan"),
            0.0,
            f"the start is outside the position limits of {model.joint_names[j]} "
            f"({q_start[j]:.6g} not in [{model.lower[j]:.6g}, {model.upper[j]:.6g}])",
        )
    if not path_task.template.collision:
        return ApproachCheck(True, float("nan"), 0.0, "")
    constraints = TaskManifold(model, path_task.tasks[0]).constraints
    line = approach_line(q_start, q0)
    first = clearance(constraints, line[0])
    if first is None:  # no distance pair (a model without collision geometry)
        return ApproachCheck(True, float("nan"), 0.0, "")
    margin = float(path_task.template.collision_margin)
    floor = max(0.0, min(margin, first.distance))
    best, at = first, 0.0
    for k, q in enumerate(line[1:], start=1):
        cl = clearance(constraints, q)
        if cl is not None and cl.distance < best.distance:
            best, at = cl, k / (len(line) - 1)
    if best.distance < floor - 1e-9:
        return ApproachCheck(
            False,
            float(best.distance),
            at,
            f"the straight joint line from the start to waypoint 1 comes within "
            f"{best.distance:.4g} m (< {floor:.4g} m) at {100 * at:.0f} % of the way: "
            f"{best.text()}",
        )
    return ApproachCheck(True, float(best.distance), at, "")


def _merge_peaks(a: TimedPath, p: TimedPath) -> dict:
    out = dict(a.peaks)
    for kind, pk in p.peaks.items():
        shifted = Peak(pk.utilization, pk.joint, pk.time_s + a.duration)
        if kind not in out or shifted.utilization > out[kind].utilization:
            out[kind] = shifted
    return out


def _bindings(a: TimedPath, p: TimedPath, scale: float) -> List[Binding]:
    """Both parts' bindings as shares of the whole duration; the approach's run from waypoint
    -1 (the start) to 0."""
    out = [b._replace(share=b.share * scale) for b in p.bindings]
    out += [b._replace(share=b.share * (1 - scale), first_waypoint=-1, last_waypoint=0)
            for b in a.bindings]  # fmt: skip
    return sorted(out, key=lambda b: (-b.share, b.kind, b.joint))


def join(a: TimedPath, p: TimedPath) -> TimedPath:
    """Returns the approach ``a`` followed by the path ``p`` (module docstring): one
    ``TimedPath``; ``p``'s arrays are not changed."""
    assert a.positions is not None and p.positions is not None
    assert a.velocities is not None and p.velocities is not None
    assert a.accelerations is not None and p.accelerations is not None
    assert a.loads is not None and p.loads is not None
    n_a = len(a.times) - 1  # the approach's last point is the path's first (waypoint 0, at rest)
    total = a.duration + p.duration
    scale = p.duration / total if total > 0 else 1.0
    out = TimedPath(
        max(a.status, p.status),
        p.message,
        list(p.joint_names),
        p.limits,
        times=np.concatenate((a.times[:-1], p.times + a.duration)),
        positions=np.vstack((a.positions[:-1], p.positions)),
        velocities=np.vstack((a.velocities[:-1], p.velocities)),
        accelerations=np.vstack((a.accelerations[:-1], p.accelerations)),
        loads=np.vstack((a.loads[:-1], p.loads)),
        waypoint_points=p.waypoint_points + n_a,
        bindings=_bindings(a, p, scale),
        peaks=_merge_peaks(a, p),
        effort_exceeded=sorted(set(p.effort_exceeded) | set(a.effort_exceeded)),
        effort_joints=list(p.effort_joints),
        compute_time_s=a.compute_time_s + p.compute_time_s,
    )
    out.approach_duration = a.duration
    return out


def approach_text(a: TimedPath) -> str:
    """One phrase: the approach's duration and what limited it."""
    text = f"approach from the start: {a.duration:.3g} s"
    if a.bindings:
        b = a.bindings[0]
        text += f", limited by {b.kind} of {a.joint_names[b.joint]}"
    if a.status == TimingStatus.EFFORT_LIMIT_EXCEEDED:
        text += f" ({a.message})"
    return text


def no_approach(p: TimedPath, why: str) -> TimedPath:
    """Returns ``p`` with the message saying the trajectory begins at waypoint 0, and why."""
    p.message = "; ".join(x for x in (p.message, f"no approach: {why}") if x)
    return p


def needs_approach(path_task: "PathTask", p: TimedPath) -> Optional[str]:
    """Returns None when an approach is to be added, else why not ("" when it is off on
    purpose, nothing to say)."""
    if not path_task.approach:
        return ""
    if path_task.q_start is None:
        return "no start configuration (q_start, initial or joint_states): it begins at waypoint 1"
    if not p.timed or p.positions is None:
        return ""
    if float(np.max(np.abs(p.positions[0] - path_task.q_start))) <= SAME:
        return ""
    return None
