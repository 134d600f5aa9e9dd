"""The shared part of the distance constraints (self_collision.py, obstacles.py): a
``collision.PairSet`` gives c = min(d, margin + CUTOFF) - margin per pair, its Jacobian, a cheap
collision test for admissibility and the closest pair for the report.
"""

from typing import TYPE_CHECKING, Optional

from ..arrays import Matrix, Vector
from .base import Constraint, Point

if TYPE_CHECKING:
    from ..collision import Clearance, PairSet


class PairDistances(Constraint):
    """A constraint over the signed distances of one ``collision.PairSet`` (m)."""

    def __init__(self, pairs: "PairSet", margin: float) -> None:
        self.pairs, self.margin = pairs, margin  # collision.PairSet, m

    def value(self, point: Point) -> Vector:
        return self.pairs.value(point.q)

    def jacobian(self, point: Point) -> Matrix:
        return self.pairs.jacobian(point.q)

    def admissible(self, point: Point) -> bool:
        return not self.pairs.collides(point.q)

    def closest(self, q: Vector) -> Optional["Clearance"]:
        """Returns the ``collision.Clearance`` (distance in m) of the closest pair at q (None
        without pairs)."""
        return self.pairs.closest(q)
