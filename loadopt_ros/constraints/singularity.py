"""Distance from singularities: sigma_min(J(q)) >= zeta2 (the smallest singular value of the
6 x n TCP Jacobian; m/rad-mixed units as J's).

c = sigma_min - zeta2; d sigma_min / d q_k = u^T (d J / d q_k) v with u, v the singular vectors of
sigma_min (``statics.jacobian_derivative`` gives dJ).
"""

from typing import TYPE_CHECKING, Optional, Tuple

import numpy as np
from scipy.linalg import lapack

from ..arrays import Matrix, Vector
from ..statics import jacobian_derivative
from .base import Constraint, Point, TaskView

if TYPE_CHECKING:
    from ..model import RobotModel

_dgesdd = lapack.dgesdd


def sigma_min(J: Matrix) -> float:
    """Returns the smallest singular value of J (J's mixed m | 1 units; 0 for a Jacobian without
    columns)."""
    if J.shape[1] < 1:
        return 0.0
    return float(_dgesdd(J, compute_uv=0)[1][-1])


class SingularityMargin(Constraint):
    """sigma_min(J(q)) - zeta2 >= 0 (one row, J's units)."""

    name = "singularity margin"

    def __init__(self, model: "RobotModel", zeta2: float) -> None:
        self.model, self.zeta2 = model, zeta2

    @classmethod
    def from_task(cls, manifold: TaskView) -> Optional["SingularityMargin"]:
        zeta2 = manifold.task.zeta2
        return cls(manifold.model, zeta2) if zeta2 > 0 else None

    def admissible(self, point: Point) -> bool:
        assert point.J is not None
        return sigma_min(point.J) >= self.zeta2

    def _svd(self, point: Point) -> Tuple[float, Vector]:
        J, dJ = jacobian_derivative(self.model, point.q)
        U, s, Vt = np.linalg.svd(J)
        k = min(J.shape) - 1
        return s[k], np.einsum("a,aik,i->k", U[:, k], dJ, Vt[k])

    def value(self, point: Point) -> Vector:
        return np.array([self._svd(point)[0] - self.zeta2])

    def jacobian(self, point: Point) -> Matrix:
        return self._svd(point)[1][None, :]
