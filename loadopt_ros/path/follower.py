"""The IK follower: each waypoint's IK from the previous waypoint's configuration, with a jump
threshold (like MoveIt's Cartesian path: no load objective). It is a baseline of the benchmark and
a candidate source of ``solve_path``, so the path answer is never worse than following the start's
branch waypoint by waypoint when that is feasible.
"""

from typing import TYPE_CHECKING, List, NamedTuple, Optional

import numpy as np

from ..arrays import Matrix, Vector
from ..joints import nearest_copy
from ..manifold import TaskManifold
from .report import step_matrix

if TYPE_CHECKING:
    from ..model import RobotModel
    from .spec import PathTask


class FollowStep(NamedTuple):
    """One follower step: the next configuration or why there is none."""

    q: Optional[Vector]  # the next configuration; None: the follower stops here
    reason: str  # "" | "ik" (no admissible IK solution) | "jump" (a step above max_step)


def follow_step(
    man: TaskManifold, q_prev: Vector, max_step: Vector, check_jump: bool = True
) -> FollowStep:
    """Returns the ``FollowStep`` of one follower step onto the manifold ``man`` from ``q_prev``
    (rad | m): the projection, multi-turn joints at their copy within the limits nearest ``q_prev``
    (``loadopt_ros.joints``), a "jump" when a real step exceeds ``max_step``."""
    p = man.project(q_prev)
    if not p.ok:
        return FollowStep(None, "ik")
    # the IK takes multi-turn joints modulo a turn: the real copy within the limits nearest
    # q_prev is the one the robot reaches, and its real step is what the jump check sees
    q = nearest_copy(p.q, q_prev, man.lo, man.hi, man.multi_turn)
    if check_jump and np.any(np.abs(step_matrix(q, q_prev, man.continuous)) > max_step):
        return FollowStep(None, "jump")
    return FollowStep(q, "")


class Followed(NamedTuple):
    """The follower's path: the configurations reached and whether it got to the end."""

    Q: Matrix  # (k x n) the configurations reached, k <= number of waypoints
    complete: bool
    reason: str  # why it stopped at waypoint k ("" when complete)


def follow(model: "RobotModel", path_task: "PathTask") -> Followed:
    """Returns the ``Followed`` path (rad | m) of the follower over a validated ``PathTask`` from
    ``q_start`` (default: the model's mid-range configuration); the first step is jump-checked only
    with ``connect_start``."""
    q = model.neutral() if path_task.q_start is None else np.asarray(path_task.q_start, float)
    max_step = path_task.max_joint_step
    assert max_step is not None, "PathTask.validate sets max_joint_step"
    out: List[Vector] = []
    for i, task in enumerate(path_task.tasks):
        man = TaskManifold(model, task)
        st = follow_step(man, q, max_step, i > 0 or path_task.connect_start)
        if st.q is None:
            return Followed(np.array(out).reshape(-1, model.nq), False, st.reason)
        q = st.q
        out.append(q)
    return Followed(np.array(out), True, "")
