"""What an UNREACHABLE answer says (search/driver.py): the pose and the limits that no admissible
configuration met (``unreachable_message``), and whether the arm angle blocks (``blocking_note``:
it projects again without the arm angle limits)."""

from dataclasses import replace

import numpy as np

from ..arrays import ArrayLike
from ..constraints.arm_angle import ArmAngle
from ..manifold import TaskManifold
from ..task import LoadTask
from .problem import Problem


def unreachable_message(task: LoadTask, prob: Problem) -> str:
    """Returns the UNREACHABLE message: the pose (m, unit quaternion, held axes) and the limits
    no admissible configuration met, and whether the time budget ran out first."""
    fl = lambda a: [round(float(x), 6) for x in a]  # noqa: E731
    return (
        f"no admissible configuration holds the pose (position {fl(task.position)}, "
        f"orientation {fl(task.orientation)}, fixed_axes {[int(x) for x in task.fixed_axes]}) "
        f"within the joint limits minus zeta1 = {task.zeta1}"
        + (f" and sigma_min >= zeta2 = {task.zeta2}" if task.zeta2 > 0 else "")
        + (": the time budget ran out" if prob.out_of_time else "")
    )


def blocking_note(man: TaskManifold, seeds: ArrayLike, max_seeds: int = 64) -> str:
    """Returns the part of an UNREACHABLE message that says the arm angle blocks: "" unless the
    task has ``arm_angle_limits`` and IK from (at most ``max_seeds`` of) ``seeds`` finds
    configurations that hold the pose and meet every other constraint; then their arm angles'
    range."""
    lim = man.task.arm_angle_limits
    if lim is None:
        return ""
    free = TaskManifold(man.model, replace(man.task, arm_angle_limits=None))
    found = [p.q for p in free.project_many(np.asarray(seeds)[:max_seeds]) if p.ok]
    if not found:
        return ""
    arm = ArmAngle.from_task(man)
    assert arm is not None  # the task has arm_angle_limits
    angle = arm.angle
    psi = [angle(q) for q in found]
    return (
        f"; the arm angle blocks: {len(found)} IK solutions hold the pose within every other "
        f"limit, with arm angles in [{min(psi):.3f}, {max(psi):.3f}] rad, none within "
        f"arm_angle_limits [{lim[0]:g}, {lim[1]:g}] rad"
    )
