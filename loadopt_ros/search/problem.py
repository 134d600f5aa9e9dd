"""One search problem: the (model, task) pair, its manifold, objective, budget and counters.

``Problem`` is what every search stage works on; ``BudgetExceeded`` unwinds a stage when the time
budget is spent. The small vector helpers here respect periodic joints
(``TaskManifold.periodic``).
"""

import time
from typing import TYPE_CHECKING, Any, Dict, NamedTuple, Optional, Tuple

import numpy as np
import pinocchio as pin

from .. import _native_ik, joints, objectives
from ..arrays import ArrayLike, Matrix, Vector
from ..task import LoadTask
from ..manifold import TaskManifold

if TYPE_CHECKING:
    from ..model import RobotModel


class BudgetExceeded(Exception):
    """The time budget or the evaluation cap is spent: unwinds the running search stage."""


class PointTerms(NamedTuple):
    """``Problem.point``: the cheap evaluation at q (a tuple: ``e, J, G, a = ...``)."""

    e: Vector  # task error (6; m, rad)
    J: Matrix  # base-axes TCP Jacobian (6 x n)
    G: Vector  # gravity loads (n; N m | N)
    a: Vector  # J^T w (n; N m | N)


class Evaluation(NamedTuple):
    """``Problem.evaluate``: cost and admissibility at q (a tuple: ``c, e, J, ok = ...``)."""

    cost: float  # the objective's cost (its unit: objectives.py)
    e: Vector  # task error (6; m, rad)
    J: Matrix  # base-axes TCP Jacobian (6 x n)
    ok: bool  # admissible (manifold.TaskManifold.admissible)


class CostAt(NamedTuple):
    """``Problem.cost_at``: cost and admissibility at q (a tuple: ``c, ok = ...``)."""

    cost: float  # the objective's cost
    ok: bool  # admissible


class HeldJacobian(NamedTuple):
    """``Problem.held_jacobian`` (a tuple: ``e, Jf, J = ...``)."""

    e: Vector  # task error (6; m, rad)
    Jf: Matrix  # de/dq of the held components (m x n)
    J: Matrix  # base-axes TCP Jacobian (6 x n)


class Problem:
    """One (model, task): manifold, objective and the evaluation counter.

    ``max_evaluations`` (None = none): once ``cap_armed`` is set (the driver arms it for the search
    proper), counting an evaluation beyond the cap raises ``BudgetExceeded`` as the time budget
    does, so a capped search stops after exactly that many evaluations."""

    def __init__(
        self,
        model: "RobotModel",
        task: LoadTask,
        deadline: float,
        max_evaluations: Optional[int] = None,
    ) -> None:
        self.model, self.task = model, task
        self.man = TaskManifold(model, task)
        self.n = model.nq
        self.w = np.asarray(task.wrench, dtype=float)
        self.weights = task.weights(self.n)
        self.tau_max = model.effort_limit
        self.objective = task.objective
        objectives.check_objective(
            self.objective, self.weights, self.tau_max, model.joint_names, self.w
        )
        self.deadline = deadline
        self.max_evaluations = None if max_evaluations is None else int(max_evaluations)
        self.cap_armed = False
        self._evaluations = 0
        self._checked_at = -1  # evaluation count at the last clock check
        self.out_of_time = False
        self.worst: Tuple[float, Optional[Vector]] = (-np.inf, None)
        self.pm, self.pd = model.pin_model, model.data
        self._tracers: Dict[int, Tuple[TaskManifold, Any]] = {}  # id(man) -> (man, kernel)

    @property
    def evaluations(self) -> int:
        """Returns the number of evaluations so far (count); setting it past an armed cap
        raises."""
        return self._evaluations

    @evaluations.setter
    def evaluations(self, value: int) -> None:
        cap = self.max_evaluations
        if self.cap_armed and cap is not None and value > cap:
            self.out_of_time = True
            raise BudgetExceeded()
        self._evaluations = value

    def check_time(self) -> None:
        """Returns None; raises ``BudgetExceeded`` past the deadline (``time.perf_counter``, s),
        or with an armed cap once ``max_evaluations`` are made.

        Once the cap is armed (the search proper) only the first check after an evaluation looks:
        a search stopped by its clock then stops at the first check after its N-th evaluation,
        which is exactly where the search capped at N stops (the replay of a time-limited solve
        relies on it). Between two evaluations the search proper runs at most one IK chunk or
        one trace step's corrector, so the clock is still looked at every few milliseconds."""
        if self.cap_armed and self._evaluations == self._checked_at:
            return
        self._checked_at = self._evaluations
        cap = self.max_evaluations
        spent = self.cap_armed and cap is not None and self._evaluations >= cap
        if spent or time.perf_counter() > self.deadline:
            self.out_of_time = True
            raise BudgetExceeded()

    # cheap evaluation: kinematics + loads, no derivatives
    def point(self, q: Vector) -> PointTerms:
        """Returns ``PointTerms`` at q (rad | m): e, J, G and a = J^T w (N m | N); counts one."""
        e, _, J = self.man.error_jacobian(q)
        G = pin.computeGeneralizedGravity(self.pm, self.pd, self.model.to_pinocchio(q)).copy()
        a = J.T @ self.w
        self.evaluations += 1
        return PointTerms(e, J, G, a)

    def cost_of(self, G: Vector, a: Vector) -> float:
        """Returns the objective's cost at tau = G + a (its unit: objectives.py)."""
        return objectives.cost(self.objective, G, a, self.weights, self.tau_max)

    def record(self, q: ArrayLike, c: float) -> None:
        """Returns None; keeps (c, q) as ``worst`` when c is the highest cost so far."""
        if c > self.worst[0]:
            self.worst = (c, np.array(q))

    def evaluate(self, q: Vector) -> Evaluation:
        """Returns the ``Evaluation`` (cost, e, J, admissible) at q (rad | m), recording the worst
        admissible point."""
        e, J, G, a = self.point(q)
        c = self.cost_of(G, a)
        ok = self.man.admissible(q, e, J)
        if ok:
            self.record(q, c)
        return Evaluation(c, e, J, ok)

    def cost_at(self, q: Vector, e: Vector, J: Matrix) -> CostAt:
        """Returns ``CostAt`` (cost, admissible) at q whose error e and Jacobian J are already
        known."""
        qp = q if self.model.plain_layout else self.model.to_pinocchio(q)
        G = pin.computeGeneralizedGravity(self.pm, self.pd, qp)
        c = self.cost_of(G, self.w.dot(J))
        self.evaluations += 1
        ok = self.man.admissible(q, e, J)
        if ok:
            self.record(q, c)
        return CostAt(c, ok)

    def trace_kernel(self) -> Optional[Any]:
        """Returns the compiled self-motion trace of the current manifold (``search.tracing``;
        ``_native_ik.trace_kernel``, made once per manifold), None where the Python one runs."""
        man = self.man
        hit = self._tracers.get(id(man))
        if hit is None or hit[0] is not man:
            kern = _native_ik.trace_kernel(
                self.model, man.fixed, (man.box_lo, man.box_hi), man.periodic, self.w,
                self.weights, self.tau_max, self.objective,
            )  # fmt: skip
            hit = self._tracers[id(man)] = (man, kern)
        return hit[1]

    def held_jacobian(self, q: Vector) -> HeldJacobian:
        """Returns ``HeldJacobian`` at q: e, the held rows of de/dq (m x n) and J."""
        man = self.man
        e, Je, J = man.error_jacobian(q)
        return HeldJacobian(e, (Je if man.fixed.size == 6 else Je[man.fixed]), J)


def wrapped_diff(man: TaskManifold, a: ArrayLike, b: ArrayLike) -> Vector:
    """Returns a - b (rad | m) with the periodic joints' differences wrapped to (-pi, pi]
    (TaskManifold.periodic)."""
    d = np.asarray(a) - np.asarray(b)
    c = man.periodic
    if c.any():
        d[..., c] = np.arctan2(np.sin(d[..., c]), np.cos(d[..., c]))
    return d


def real_diff(man: TaskManifold, a: ArrayLike, b: ArrayLike) -> Vector:
    """Returns a - b (rad | m) as joint positions: a's multi-turn joints moved by whole turns to
    the copy within the limits nearest b (the copy the answer would take), continuous joints
    wrapped to [-pi, pi] (``loadopt_ros.joints``). Unlike ``wrapped_diff`` it never takes a
    multi-turn joint across its limit: the distance the robot would really move."""
    d = wrapped_diff(man, a, b)
    mt = man.multi_turn
    if mt.any():
        # where the nearest copy modulo a turn lies outside the limits, the real nearest one
        # (elsewhere the wrapped difference as it is: the same numbers as before, bit for bit)
        b = np.asarray(b, dtype=float)
        out = mt & ((b + d < man.lo - 1e-9) | (b + d > man.hi + 1e-9))
        if out.any():
            near = joints.nearest_copy(a, b, man.lo, man.hi, mt) - b
            d = np.where(out, near, d)
    return d


def norm(v: Vector) -> float:
    """Returns the Euclidean norm of v (v's unit)."""
    return float(np.sqrt(v.dot(v)))


def null_space(Jf: Matrix, n: int) -> Matrix:
    """Returns an orthonormal basis (d x n) of the null space of the held rows Jf (m x n)."""
    if Jf.shape[0] == 0:
        return np.eye(n)
    _, s, Vt = np.linalg.svd(Jf)
    rank = int(np.sum(s > 1e-9 * max(1.0, s[0])))
    return Vt[rank:]
