"""The method's original search (a local line search along the self-motion from the start).

Kept for comparison in the benchmarks and the worked example; ``solve`` does not use it.
"""

import time
from typing import TYPE_CHECKING, Tuple

import numpy as np

from ..arrays import Vector
from ..result import SolveResult, Status
from ..task import LoadTask
from .driver import finish, status_and_message
from .problem import Problem, null_space
from .tracing import correct, trace_self_motion

if TYPE_CHECKING:
    from ..model import RobotModel


def method_search(
    model: "RobotModel", task: LoadTask, step: float = 0.05, max_steps: int = 2000
) -> SolveResult:
    """Returns the ``SolveResult`` of the method's search from the projected start only: for a 1-D
    null space a discretised line search along the self-motion (both directions, step ``step`` rad)
    keeping the best point; for more dimensions hill climbing (+-step along each null-space
    direction, halving the step when nothing improves). Local by construction: it never leaves the
    start's branch."""
    t_start = time.perf_counter()
    prob = Problem(model, task, t_start + max(task.time_budget, 60.0))
    man = prob.man
    q_start = model.neutral() if task.q_init is None else model.check_q(task.q_init, "q_init")
    q0, _, _, ok = man.project(q_start)
    if not ok:
        return finish(
            prob,
            model,
            task,
            Status.UNREACHABLE,
            "start not projectable",
            None,
            None,
            np.nan,
            t_start,
        )
    c0, _, _, _ = prob.evaluate(q0)
    best_q, best_c = q0, c0
    _, Jf, _ = prob.held_jacobian(q0)
    d = null_space(Jf, prob.n).shape[0]
    if d == 1 and man.bounded.size == 0:
        S, Q, C, OK = trace_self_motion(prob, q0, step, max_steps)
        for qq, cc, oo in zip(Q, C, OK):
            if oo and cc < best_c:
                best_q, best_c = qq, cc
    elif d >= 1 or man.bounded.size:
        h = 0.2
        while h > 1e-3:
            best_q, best_c, improved = _climb(prob, best_q, best_c, h)
            if not improved:
                h *= 0.5
    res = finish(prob, model, task, Status.SUCCESS, "", best_q, q0, c0, t_start)
    res.status, res.message = status_and_message(
        res.exceeds_limits, False, task.objective, res.cost, c0
    )
    return res


def _climb(prob: Problem, best_q: Vector, best_c: float, h: float) -> Tuple[Vector, float, bool]:
    """One hill-climbing sweep of ``method_search``: steps of +-``h`` (rad | m) along each
    null-space direction at ``best_q`` (each joint direction when no pose axis is fixed),
    corrected back onto the task manifold, keeping every admissible improvement in turn.
    Returns (best q, its cost, whether any step improved)."""
    man = prob.man
    _, Jf, _ = prob.held_jacobian(best_q)
    N = null_space(Jf, prob.n) if man.fixed.size else np.eye(prob.n)
    improved = False
    for v in N:
        for sg in (1, -1):
            if man.fixed.size:
                q, _, _, _, okc = correct(prob, best_q + sg * h * v)
            else:
                q, okc = best_q + sg * h * v, True
            if not okc:
                continue
            if man.bounded.size:
                q, _, _, okc = man.project(q)
            c, _, _, oo = prob.evaluate(q)
            if oo and c < best_c - 1e-12:
                best_q, best_c, improved = q, c, True
    return best_q, best_c, improved
