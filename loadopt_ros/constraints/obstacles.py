"""The cell's obstacles: every robot geometry keeps a signed distance d >= collision_margin (m)
from every obstacle of ``task.obstacles`` (except its ``touch_links``). Shapes, frames, pairs,
gradients and culling: ``loadopt_ros.collision``.

c = min(d, margin + CUTOFF) - margin per (link geometry, obstacle) pair; d c / d q from coal's
witness points and normal. Active when ``task.collision`` is true, the task has obstacles and the
model has collision geometry (an obstacle for a model without geometry is an error).
"""

from typing import TYPE_CHECKING, List, Optional

from ..exceptions import InvalidTask
from .base import TaskView
from .pair_distances import PairDistances

if TYPE_CHECKING:
    from ..collision import PairSet


class Obstacles(PairDistances):
    """min(d, margin + CUTOFF) - margin >= 0 per (link geometry, obstacle) pair (m)."""

    name = "obstacles"

    def __init__(self, pairs: "PairSet", margin: float, ids: List[str]) -> None:
        super().__init__(pairs, margin)
        self.ids = ids  # obstacle ids

    @classmethod
    def from_task(cls, manifold: TaskView) -> Optional["Obstacles"]:
        task = manifold.task
        if not task.collision or not task.obstacles:
            return None
        cm = manifold.model.collision_model()
        if cm is None:
            raise InvalidTask(
                f"obstacle {task.obstacles[0].id!r}: the robot model has no collision geometry "
                "(no <collision> elements), so obstacles cannot be checked"
            )
        pairs = cm.obstacle_pair_set(task.obstacles, task.collision_margin)
        if not len(pairs):
            return None
        return cls(pairs, task.collision_margin, [ob.id for ob in task.obstacles])
