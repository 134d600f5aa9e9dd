"""Bounded free pose components: |e_k| <= axis_tolerance[k] for every free component k with a
positive tolerance (m for x y z, rad for rx ry rz; base axes).

c = [tol - e_b; tol + e_b] >= 0, d c / d q = [-Je_b; Je_b]. The IK pulls a component back only
while it exceeds its tolerance (``pull_back``).
"""

import numpy as np

from .base import TOLERANCE, Constraint


class AxisTolerance(Constraint):
    name = "axis tolerance"

    def __init__(self, rows, tol):
        self.rows = rows  # indices of the bounded free components
        self.tol = tol  # their tolerances (m | rad)

    @classmethod
    def from_task(cls, manifold):
        rows = manifold.bounded
        return cls(rows, manifold.tol[rows]) if rows.size else None

    def value(self, point):
        eb = point.e[self.rows]
        return np.concatenate((self.tol - eb, self.tol + eb))

    def jacobian(self, point):
        Jb = point.Je[self.rows]
        return np.vstack((-Jb, Jb))

    def admissible(self, point):
        return bool(np.max(np.abs(point.e[self.rows]) - self.tol) <= TOLERANCE)

    def excess(self, e) -> float:
        """max_k (|e_k| - tol_k) over the bounded components (m | rad; <= 0 when within)."""
        return float(np.max(np.abs(e[self.rows]) - self.tol))

    def pull_back(self, E):
        """IK residuals of the bounded components for the rows of E (k x 6): e_k - sign(e_k) tol_k
        where |e_k| > tol_k, else 0; and the mask of those that exceed (k x b)."""
        Eb = E[:, self.rows]
        over = np.abs(Eb) > self.tol
        return np.where(over, Eb - np.sign(Eb) * self.tol, 0.0), over
