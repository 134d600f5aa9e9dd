"""The IK follower: each waypoint's IK from the previous waypoint's configuration, with a jump
threshold (like MoveIt's Cartesian path: no load objective). It is a baseline of the benchmark and
a candidate source of ``solve_path``, so the path answer is never worse than following the start's
branch waypoint by waypoint when that is feasible.
"""

from typing import NamedTuple, Optional

import numpy as np

from ..joints import nearest_copy
from ..manifold import TaskManifold
from .report import step_matrix


class FollowStep(NamedTuple):
    q: Optional[np.ndarray]  # the next configuration; None: the follower stops here
    reason: str  # "" | "ik" (no admissible IK solution) | "jump" (a step above max_step)


def follow_step(man, q_prev, max_step, check_jump=True) -> FollowStep:
    """One follower step onto the manifold ``man`` from ``q_prev`` (rad | m): the projection,
    multi-turn joints at their copy within the limits nearest ``q_prev`` (``loadopt_ros.joints``),
    a "jump" when a real step exceeds ``max_step``."""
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
    Q: np.ndarray  # (k x n) the configurations reached, k <= number of waypoints
    complete: bool
    reason: str  # why it stopped at waypoint k ("" when complete)


def follow(model, path_task) -> Followed:
    """The follower over a validated ``PathTask`` from ``q_start`` (default: the model's mid-range
    configuration); the first step is jump-checked only with ``connect_start``."""
    q = model.neutral() if path_task.q_start is None else np.asarray(path_task.q_start, float)
    out = []
    for i, task in enumerate(path_task.tasks):
        man = TaskManifold(model, task)
        st = follow_step(man, q, path_task.max_joint_step, i > 0 or path_task.connect_start)
        if st.q is None:
            return Followed(np.array(out).reshape(-1, model.nq), False, st.reason)
        q = st.q
        out.append(q)
    return Followed(np.array(out), True, "")
