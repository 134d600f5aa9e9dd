"""Self-collision: every active pair of the robot's own links keeps a signed distance
d >= collision_margin (m). Pairs, distances, gradients and culling: ``loadopt_ros.collision``.

c = min(d, margin + CUTOFF) - margin per pair; d c / d q = n . (J_p2 - J_p1) from coal's witness
points (zero beyond the cutoff). Active when ``task.collision`` is true and the model has
collision geometry with at least one pair checked at the task's margin (the automatic rule's
pairs depend on it: ``collision.pair_rule``).
"""

from typing import Optional

from .base import TaskView
from .pair_distances import PairDistances


class SelfCollision(PairDistances):
    """min(d, margin + CUTOFF) - margin >= 0 per self pair (m)."""

    name = "self-collision"

    @classmethod
    def from_task(cls, manifold: TaskView) -> Optional["SelfCollision"]:
        task = manifold.task
        if not task.collision:
            return None
        cm = manifold.model.collision_model()
        if cm is None or not cm.self_pairs_at(task.collision_margin):
            return None
        return cls(cm.self_pair_set(task.collision_margin), task.collision_margin)
