"""One search problem: the (model, task) pair, its manifold, objective, budget and counters.

``Problem`` is what every search stage works on; ``BudgetExceeded`` unwinds a stage when the time
budget is spent. The small vector helpers here respect periodic joints
(``TaskManifold.periodic``).
"""

import time

import numpy as np
import pinocchio as pin

from .. import objectives
from ..task import LoadTask
from ..manifold import TaskManifold


class BudgetExceeded(Exception):
    pass


class Problem:
    """One (model, task): manifold, objective and the evaluation counter.

    ``max_evaluations`` (None = none): once ``cap_armed`` is set (the driver arms it for the search
    proper), counting an evaluation beyond the cap raises ``BudgetExceeded`` as the time budget
    does, so a capped search stops after exactly that many evaluations."""

    def __init__(self, model, task: LoadTask, deadline: float, max_evaluations=None):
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
        self.out_of_time = False
        self.worst = (-np.inf, None)
        self.pm, self.pd = model.pin_model, model.data

    @property
    def evaluations(self) -> int:
        return self._evaluations

    @evaluations.setter
    def evaluations(self, value: int) -> None:
        cap = self.max_evaluations
        if self.cap_armed and cap is not None and value > cap:
            self.out_of_time = True
            raise BudgetExceeded()
        self._evaluations = value

    def check_time(self):
        if time.perf_counter() > self.deadline:
            self.out_of_time = True
            raise BudgetExceeded()

    # cheap evaluation: kinematics + loads, no derivatives
    def point(self, q):
        e, _, J = self.man.error_jacobian(q)
        G = pin.computeGeneralizedGravity(self.pm, self.pd, self.model.to_pinocchio(q)).copy()
        a = J.T @ self.w
        self.evaluations += 1
        return e, J, G, a

    def cost_of(self, G, a) -> float:
        return objectives.cost(self.objective, G, a, self.weights, self.tau_max)

    def record(self, q, c):
        if c > self.worst[0]:
            self.worst = (c, np.array(q))

    def evaluate(self, q):
        """(cost, e, J, admissible) at q, recording the worst admissible point."""
        e, J, G, a = self.point(q)
        c = self.cost_of(G, a)
        ok = self.man.admissible(q, e, J)
        if ok:
            self.record(q, c)
        return c, e, J, ok

    def cost_at(self, q, e, J):
        """(cost, admissible) at q whose error e and Jacobian J are already known."""
        qp = q if self.model.plain_layout else self.model.to_pinocchio(q)
        G = pin.computeGeneralizedGravity(self.pm, self.pd, qp)
        c = self.cost_of(G, self.w.dot(J))
        self.evaluations += 1
        ok = self.man.admissible(q, e, J)
        if ok:
            self.record(q, c)
        return c, ok

    def held_jacobian(self, q):
        man = self.man
        e, Je, J = man.error_jacobian(q)
        return e, (Je if man.fixed.size == 6 else Je[man.fixed]), J


def wrapped_diff(man, a, b):
    """a - b with the periodic joints' differences wrapped to (-pi, pi] (TaskManifold.periodic)."""
    d = np.asarray(a) - np.asarray(b)
    c = man.periodic
    if c.any():
        d[..., c] = np.arctan2(np.sin(d[..., c]), np.cos(d[..., c]))
    return d


def norm(v):
    return float(np.sqrt(v.dot(v)))


def null_space(Jf, n):
    """Orthonormal basis (d x n) of the null space of the held rows Jf (m x n)."""
    if Jf.shape[0] == 0:
        return np.eye(n)
    _, s, Vt = np.linalg.svd(Jf)
    rank = int(np.sum(s > 1e-9 * max(1.0, s[0])))
    return Vt[rank:]
