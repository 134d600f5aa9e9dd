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

from typing import TYPE_CHECKING, NamedTuple, Optional, Protocol, Tuple

import numpy as np

from ..arrays import Mask, Matrix, NDArray, Vector

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..statics import LoadTerms
    from ..task import LoadTask

TOLERANCE = 1e-6  # m | rad: slack of ``admissible`` on smooth constraints (as the pose tolerance)


class Point(NamedTuple):
    """One configuration with what the kinematics pass at it gave."""

    q: Vector  # free joints (rad | m)
    e: Optional[Vector]  # task error [p - p*, log3(R R*^T)] (m, rad), base axes; None: box only
    J: Optional[Matrix]  # TCP Jacobian (6 x n), base axes, LOCAL_WORLD_ALIGNED; None: box only
    Je: Optional[Matrix] = None  # d e / d q (6 x n); the refinement sets it
    terms: Optional["LoadTerms"] = None  # statics.LoadTerms at q; the refinement sets it


class TaskView(Protocol):
    """What a constraint's ``from_task`` reads of the task manifold it is built for.

    ``manifold.TaskManifold`` satisfies it (it builds its constraints, ``build(self)``); the
    constraints sit below the manifold and never import it (``docs/architecture.md``)."""

    @property
    def model(self) -> "RobotModel":
        """The robot model (free joints, limits, collision model)."""
        ...

    @property
    def task(self) -> "LoadTask":
        """The task (margins, tolerances, limits, obstacles)."""
        ...

    @property
    def lo(self) -> Vector:
        """Lower joint limits plus zeta1 (n; rad | m)."""
        ...

    @property
    def hi(self) -> Vector:
        """Upper joint limits minus zeta1 (n; rad | m)."""
        ...

    @property
    def box_lo(self) -> Vector:
        """The joint box's lower side (n; rad | m; -inf for the periodic joints)."""
        ...

    @property
    def box_hi(self) -> Vector:
        """The joint box's upper side (n; rad | m; inf for the periodic joints)."""
        ...

    @property
    def bounded(self) -> NDArray[np.intp]:
        """Indices of the free pose components with a tolerance (0..5)."""
        ...

    @property
    def tol(self) -> Vector:
        """The task's axis tolerances (6; m | rad)."""
        ...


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
    def from_task(cls, manifold: TaskView) -> Optional["Constraint"]:
        """Returns the constraint for this manifold's task, or None when inactive there."""
        raise NotImplementedError

    def value(self, point: Point) -> Optional[Vector]:
        """Returns c(q) (k; the constraint's unit, m | rad | 1), >= 0 where satisfied; None for a
        box-only constraint (see ``bounds``)."""
        raise NotImplementedError

    def jacobian(self, point: Point) -> Matrix:
        """Returns d c / d q (k x n; per rad | m), exact."""
        raise NotImplementedError

    def bounds(self) -> Optional[Tuple[Vector, Vector]]:
        """Returns (lower, upper) on q (n each, rad | m, +-inf where unbounded) for box-type
        constraints, else None. The refinement passes them to SLSQP as bounds instead of as
        inequalities."""
        return None

    def rows_near(self, point: Point, band: float) -> Optional[NDArray[np.intp]]:
        """Returns the indices (sorted) of the rows that can matter to a local refinement starting
        at ``point``: for a constraint whose rows are constant beyond a cutoff (the distance
        constraints: c = CUTOFF, zero Jacobian), the rows within the cutoff plus ``band`` (its
        unit) there; None (the default): every row."""
        return None

    def want_rows(self, rows: NDArray[np.intp]) -> None:
        """Returns None; asks ``rows_near`` to return ``rows`` as well from now on (the rows a
        refinement needed that ``rows_near`` had left out: the next refinements of the same solve
        start with them). The default (every row is returned): nothing to do."""

    def admissible(self, point: Point) -> bool:
        """Returns whether c(q) >= -TOLERANCE componentwise."""
        value = self.value(point)
        assert value is not None, "a box-only constraint overrides admissible"
        return bool(np.min(value) >= -TOLERANCE)

    def admissible_many(self, Q: Matrix, E: Matrix, J: Matrix, candidates: Mask) -> Mask:
        """Returns ``admissible`` (k booleans) for the rows i of Q (k x n), E (k x 6), J (k x 6 x
        n) where ``candidates[i]`` is true (the others stay false). Override to vectorise."""
        out = np.zeros(len(Q), dtype=bool)
        for i in np.flatnonzero(candidates):
            out[i] = self.admissible(Point(Q[i], E[i], J[i]))
        return out
