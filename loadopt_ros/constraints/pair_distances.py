"""The shared part of the distance constraints (self_collision.py, obstacles.py): a
``collision.PairSet`` gives c = min(d, margin + CUTOFF) - margin per pair, its Jacobian, a cheap
collision test for admissibility and the closest pair for the report.
"""

from .base import Constraint


class PairDistances(Constraint):
    """A constraint over the signed distances of one ``collision.PairSet`` (m)."""

    def __init__(self, pairs, margin):
        self.pairs, self.margin = pairs, margin  # collision.PairSet, m

    def value(self, point):
        return self.pairs.value(point.q)

    def jacobian(self, point):
        return self.pairs.jacobian(point.q)

    def admissible(self, point):
        return not self.pairs.collides(point.q)

    def closest(self, q):
        """``collision.Clearance`` of the closest pair at q."""
        return self.pairs.closest(q)
