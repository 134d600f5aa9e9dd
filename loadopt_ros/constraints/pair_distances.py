"""The shared part of the distance constraints (self_collision.py, obstacles.py): a
``collision.PairSet`` gives c = min(d, margin + CUTOFF) - margin per pair, its Jacobian, a cheap
collision test for admissibility and the closest pair for the report.
"""

import time

import numpy as np

from .base import Constraint


class PairDistances(Constraint):
    """A constraint over the signed distances of one ``collision.PairSet`` (m)."""

    def __init__(self, pairs, margin):
        self.pairs, self.margin = pairs, margin  # collision.PairSet, m

    def value(self, point):
        return self.pairs.value(point.q)

    def jacobian(self, point):
        return self.pairs.jacobian(point.q)

    deadline = None  # time.perf_counter() after which admissible_many stops (search.Problem)

    def admissible(self, point):
        return not self.pairs.collides(point.q)

    def admissible_many(self, Q, E, J, candidates):
        """``admissible`` per candidate row; past ``deadline`` the remaining rows stay
        inadmissible (one collision test of 20,000 pairs costs ~20 ms, an IK batch has dozens of
        rows), and the search's next budget check ends the stage."""
        out = np.zeros(len(Q), dtype=bool)
        for i in np.flatnonzero(candidates):
            if self.deadline is not None and time.perf_counter() > self.deadline:
                break
            out[i] = not self.pairs.collides(Q[i])
        return out

    def closest(self, q):
        """``collision.Clearance`` of the closest pair at q."""
        return self.pairs.closest(q)
