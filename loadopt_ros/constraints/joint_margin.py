"""Joint limits with margin zeta1: lower + zeta1 <= q <= upper - zeta1 (rad | m).

A box: SLSQP gets it as bounds. Periodic joints (``TaskManifold.periodic``: continuous, or
revolute with a range of a full turn or more) are admissible modulo whole turns, so the
admissibility test leaves them out; the search moves answers into the range (``to_box``).
"""

from typing import Tuple

from ..arrays import Mask, Matrix, Vector
from .base import Constraint, Point, TaskView


class JointMargin(Constraint):
    """The joint box [lower + zeta1, upper - zeta1] (rad | m): SLSQP bounds, no rows."""

    name = "joint limits"

    def __init__(
        self, lo: Vector, hi: Vector, box_lo: Vector, box_hi: Vector, zeta1: float
    ) -> None:
        self.lo, self.hi = lo, hi  # limits minus the margin, every joint
        self.box_lo, self.box_hi = box_lo, box_hi  # the same with periodic joints unbounded
        self.zeta1 = zeta1

    @classmethod
    def from_task(cls, manifold: TaskView) -> "JointMargin":
        return cls(manifold.lo, manifold.hi, manifold.box_lo, manifold.box_hi, manifold.task.zeta1)

    def value(self, point: Point) -> None:
        return None

    def bounds(self) -> Tuple[Vector, Vector]:
        return self.lo, self.hi

    def admissible(self, point: Point, slack: float = 1e-9) -> bool:
        # max() of a difference: a fraction of the cost of np.all on these short vectors
        q = point.q
        return bool((self.box_lo - q).max() <= slack and (q - self.box_hi).max() <= slack)

    def admissible_many(self, Q: Matrix, E: Matrix, J: Matrix, candidates: Mask) -> Mask:
        inside = ((self.box_lo - Q).max(axis=1) <= 1e-9) & ((Q - self.box_hi).max(axis=1) <= 1e-9)
        return inside & candidates
