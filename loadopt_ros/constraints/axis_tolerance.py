"""Bounded free pose components: |e_k| <= axis_tolerance[k] for every free component k with a
positive tolerance (m for x y z, rad for rx ry rz; base axes).

c = [tol - e_b; tol + e_b] >= 0, d c / d q = [-Je_b; Je_b]. The IK pulls a component back only
while it exceeds its tolerance (``pull_back``).
"""

from typing import Optional, Tuple

import numpy as np

from ..arrays import Mask, Matrix, NDArray, Vector
from .base import TOLERANCE, Constraint, Point, TaskView


class AxisTolerance(Constraint):
    """|e_k| <= tol_k for the bounded free components (rows m | rad)."""

    name = "axis tolerance"

    def __init__(self, rows: NDArray[np.intp], tol: Vector) -> None:
        self.rows = rows  # indices of the bounded free components
        self.tol = tol  # their tolerances (m | rad)

    @classmethod
    def from_task(cls, manifold: TaskView) -> Optional["AxisTolerance"]:
        rows = manifold.bounded
        return cls(rows, manifold.tol[rows]) if rows.size else None

    def value(self, point: Point) -> Vector:
        assert point.e is not None
        eb = point.e[self.rows]
        return np.concatenate((self.tol - eb, self.tol + eb))

    def jacobian(self, point: Point) -> Matrix:
        assert point.Je is not None
        Jb = point.Je[self.rows]
        return np.vstack((-Jb, Jb))

    def admissible(self, point: Point) -> bool:
        assert point.e is not None
        return bool(np.max(np.abs(point.e[self.rows]) - self.tol) <= TOLERANCE)

    def excess(self, e: Vector) -> float:
        """Returns max_k (|e_k| - tol_k) over the bounded components (m | rad; <= 0 when
        within)."""
        return float(np.max(np.abs(e[self.rows]) - self.tol))

    def pull_back(self, E: Matrix) -> Tuple[Matrix, Mask]:
        """Returns the IK residuals (m | rad) of the bounded components for the rows of E (k x 6):
        e_k - sign(e_k) tol_k where |e_k| > tol_k, else 0; and the mask of those that exceed (k x
        b)."""
        Eb = E[:, self.rows]
        over = np.abs(Eb) > self.tol
        return np.where(over, Eb - np.sign(Eb) * self.tol, 0.0), over
