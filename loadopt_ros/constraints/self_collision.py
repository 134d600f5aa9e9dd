"""Self-collision: every active pair of the robot's own links keeps a signed distance
d >= collision_margin (m). Pairs, distances, gradients and culling: ``loadopt_ros.collision``.

c = min(d, margin + CUTOFF) - margin per pair; d c / d q = n . (J_p2 - J_p1) from coal's witness
points (zero beyond the cutoff). Active when ``task.collision`` is true and the model has
collision geometry with at least one pair.
"""

from .base import Constraint


class SelfCollision(Constraint):
    name = "self-collision"

    def __init__(self, pairs, margin):
        self.pairs, self.margin = pairs, margin  # collision.PairSet, m

    @classmethod
    def from_task(cls, manifold):
        task = manifold.task
        if not task.collision:
            return None
        cm = manifold.model.collision_model()
        if cm is None or not cm.self_pairs:
            return None
        return cls(cm.self_pair_set(task.collision_margin), task.collision_margin)

    def value(self, point):
        return self.pairs.value(point.q)

    def jacobian(self, point):
        return self.pairs.jacobian(point.q)

    def admissible(self, point):
        return not self.pairs.collides(point.q)

    def closest(self, q):
        """``collision.Clearance`` of the closest self pair at q."""
        return self.pairs.closest(q)

    def describe(self):
        return f"self-collision: {len(self.pairs)} link pairs >= {self.margin:g} m apart"
