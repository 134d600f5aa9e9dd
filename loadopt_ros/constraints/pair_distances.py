"""The shared part of the distance constraints (self_collision.py, obstacles.py): a
``collision.PairSet`` gives c = min(d, margin + CUTOFF) - margin per pair, its Jacobian, a cheap
collision test for admissibility and the closest pair for the report; ``clearance``: the
closest pair over a manifold's distance constraints.

The collision test is a pure function of q for one constraint (its pairs, margin and obstacles
are fixed), and the search asks it again at the same q (a candidate projected, then costed; a
path's candidates, projected again): ``admissible`` keeps the answers of the last ``MEMO``
distinct q of this constraint, which lives for one solve (a new manifold builds new
constraints). About half of a path's collision tests were repeats (measured on the path bench's
Panda lines: 28,163 tests, 13,872 distinct q).
"""

from typing import TYPE_CHECKING, Dict, Optional, Sequence

import numpy as np

from ..arrays import Matrix, NDArray, Vector
from .base import Constraint, Point

if TYPE_CHECKING:
    from ..collision import Clearance, PairSet


MEMO = 4096  # collision answers kept per constraint (then the memo starts again)


class PairDistances(Constraint):
    """A constraint over the signed distances of one ``collision.PairSet`` (m)."""

    def __init__(self, pairs: "PairSet", margin: float) -> None:
        self._seen: Dict[bytes, bool] = {}  # q.tobytes() -> collides (at most MEMO entries)
        self.pairs, self.margin = pairs, margin  # collision.PairSet, m

    @property
    def pairs(self) -> "PairSet":
        """Returns the ``collision.PairSet``; setting another one (the path solver shares one
        per path) forgets the collision answers kept."""
        return self._pairs

    @pairs.setter
    def pairs(self, pairs: "PairSet") -> None:
        self._pairs = pairs
        self._seen = {}
        self._wanted = np.zeros(0, dtype=np.intp)

    def value(self, point: Point) -> Vector:
        return self.pairs.value(point.q)

    def jacobian(self, point: Point) -> Matrix:
        return self.pairs.jacobian(point.q)

    def rows_near(self, point: Point, band: float) -> Optional[NDArray[np.intp]]:
        """Returns the pairs (sorted indices) whose signed distance at ``point`` is below their
        margin + CUTOFF + ``band`` (m): the exact distance within the cutoff, the broad phase's
        lower bound beyond it (``PairSet.distances``), so no pair closer than that is left out;
        and the pairs ``want_rows`` was given in this solve."""
        near = self.pairs.within(point.q, band)  # sorted, unique
        return np.union1d(near, self._wanted) if self._wanted.size else near

    def want_rows(self, rows: NDArray[np.intp]) -> None:
        self._wanted = np.union1d(self._wanted, np.asarray(rows, dtype=np.intp))

    def admissible(self, point: Point) -> bool:
        key = np.asarray(point.q, dtype=float).tobytes()
        hit = self._seen.get(key)
        if hit is None:
            if len(self._seen) >= MEMO:
                self._seen.clear()
            hit = self._seen[key] = bool(self.pairs.collides(point.q))
        return not hit

    def closest(self, q: Vector) -> Optional["Clearance"]:
        """Returns the ``collision.Clearance`` (distance in m) of the closest pair at q (None
        without pairs)."""
        return self.pairs.closest(q)


def clearance(constraints: Sequence[Constraint], q: Vector) -> Optional["Clearance"]:
    """Returns the smallest ``collision.Clearance`` at q (rad | m) over the distance constraints
    among ``constraints`` (self-collision, obstacles); None when none is active."""
    near = [c.closest(q) for c in constraints if isinstance(c, PairDistances)]
    found = [x for x in near if x is not None]
    return min(found, key=lambda x: x.distance) if found else None
