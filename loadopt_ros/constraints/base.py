"""The constraint interface: one term c(q) >= 0 of the admissible set, with its Jacobian.

Every constraint of the search is a ``Constraint``. The search uses it in three places, always
through this interface:

- IK acceptance and the self-motion trace: ``admissible(point)`` (or ``admissible_many`` for a
  batch of IK results) decides whether a configuration may be an answer;
- the local refinement (SLSQP): ``value(point) >= 0`` with ``jacobian(point)`` (d value / d q,
  k x n) as inequality constraints, and ``bounds()`` for box-type constraints.

A ``Point`` carries what one kinematics pass gives at q, so that a constraint computes nothing
twice: ``q`` (n, rad | m), ``e`` (6, the task error, m | rad), ``J`` (6 x n, the base-axes TCP
Jacobian), ``Je`` (6 x n, d e / d q; only in the refinement) and ``terms`` (``statics.LoadTerms``;
only in the refinement). Constraints must be deterministic and cheap in ``admissible``: it runs
for every traced point.
"""

from typing import NamedTuple, Optional, Tuple

import numpy as np

TOLERANCE = 1e-6  # m | rad: slack of ``admissible`` on smooth constraints (as the pose tolerance)


class Point(NamedTuple):
    """One configuration with what the kinematics pass at it gave."""

    q: np.ndarray  # free joints (rad | m)
    e: np.ndarray  # task error [p - p*, log3(R R*^T)] (m, rad), base axes
    J: np.ndarray  # TCP Jacobian (6 x n), base axes, LOCAL_WORLD_ALIGNED
    Je: Optional[np.ndarray] = None  # d e / d q (6 x n); the refinement sets it
    terms: Optional[object] = None  # statics.LoadTerms at q; the refinement sets it


class Constraint:
    """Base class: c(q) >= 0 componentwise. Subclasses set ``name`` and implement ``value`` and
    ``jacobian`` (or ``bounds`` for a box); ``admissible`` defaults to
    ``min(value) >= -TOLERANCE``.

    ``from_task(manifold)`` is the factory the registry calls (``constraints/__init__.py``): it
    returns the constraint for this manifold's model and task, or None when it is inactive there
    (e.g. zeta2 = 0), so that an inactive constraint costs nothing.
    """

    name = "constraint"

    @classmethod
    def from_task(cls, manifold) -> Optional["Constraint"]:
        raise NotImplementedError

    def value(self, point: Point) -> Optional[np.ndarray]:
        """c(q) (k,), >= 0 where satisfied; None for a box-only constraint (see ``bounds``)."""
        raise NotImplementedError

    def jacobian(self, point: Point) -> np.ndarray:
        """d c / d q (k x n), exact."""
        raise NotImplementedError

    def bounds(self) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        """(lower, upper) on q (n each, +-inf where unbounded) for box-type constraints, else
        None. The refinement passes them to SLSQP as bounds instead of as inequalities."""
        return None

    def admissible(self, point: Point) -> bool:
        return bool(np.min(self.value(point)) >= -TOLERANCE)

    def admissible_many(self, Q, E, J, candidates) -> np.ndarray:
        """``admissible`` for the rows i of Q (k x n), E (k x 6), J (k x 6 x n) where
        ``candidates[i]`` is true (the others stay false). Override to vectorise."""
        out = np.zeros(len(Q), dtype=bool)
        for i in np.flatnonzero(candidates):
            out[i] = self.admissible(Point(Q[i], E[i], J[i]))
        return out
