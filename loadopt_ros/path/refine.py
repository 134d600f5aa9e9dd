"""Continuous refinement of a joint path: each waypoint re-optimised (``search.refine``: SLSQP on
the smooth objective, held rows as equalities, every constraint of the manifold) inside the box of
its neighbours' step constraints, |q_i - q_{i +- 1}| <= max_joint_step per joint (real steps:
multi-turn joints keep their copy, ``loadopt_ros.joints``). A waypoint takes
the refined configuration only when it is admissible, cheaper (by more than 1e-12) and within the
step limits to both neighbours after the IK polish, so the path objective never increases
(``sum`` and ``max`` alike) and no step exceeds the maximum.
"""

from typing import Callable, Optional, Sequence, Tuple

import numpy as np

from ..arrays import Mask, Matrix, Vector
from ..joints import nearest_copy, within_limits
from ..search import refine
from ..search.problem import BudgetExceeded, Problem
from .report import step_matrix
from .settings import PathSettings


def neighbour_box(
    q: Vector, neighbours: Sequence[Vector], max_step: Vector, continuous: Mask
) -> Tuple[Vector, Vector]:
    """Returns (lo, hi): the box around each neighbour (rad | m), intersected, in q's
    representation of the continuous joints (multi-turn joints by their real values:
    ``loadopt_ros.joints``)."""
    lo, hi = np.full(q.size, -np.inf), np.full(q.size, np.inf)
    for qn in neighbours:
        centre = q + step_matrix(qn, q, continuous)
        lo, hi = np.maximum(lo, centre - max_step), np.minimum(hi, centre + max_step)
    return lo, hi


def within(q: Vector, neighbours: Sequence[Vector], max_step: Vector, continuous: Mask) -> bool:
    """Returns whether every joint of q is within max_step (rad | m) of every neighbour, by the
    real steps."""
    return all(
        np.all(np.abs(step_matrix(q, qn, continuous)) <= max_step * (1 + 1e-9))
        for qn in neighbours
    )


def refine_waypoint(
    prob: Problem, q: Vector, neighbours: Sequence[Vector], max_step: Vector, iters: int
) -> Optional[Tuple[Vector, float]]:
    """Returns (q (rad | m), cost) improved inside the neighbours' box, or None when nothing better
    is admissible. q and the answer are real values (multi-turn joints within their limits, not
    moved by a turn: the path's copy is kept)."""
    man = prob.man
    c0, _, _, _ = prob.evaluate(q)
    try:
        r = refine(prob, q, iters, box=neighbour_box(q, neighbours, max_step, man.continuous))
    except BudgetExceeded:
        return None
    if not (r.ok and r.cost < c0 - 1e-12):
        return None
    # the final IK polish takes multi-turn joints modulo a turn: back to the copy next to q
    qr = nearest_copy(r.q, q, man.lo, man.hi, man.multi_turn)
    if within_limits(qr, man.lo, man.hi, man.multi_turn) and within(
        qr, neighbours, max_step, man.continuous
    ):
        return qr, r.cost
    return None


def refine_path(
    probs: Sequence[Problem],
    Q: Matrix,
    C: Vector,
    max_step: Vector,
    cfg: PathSettings,
    stop: Callable[[], bool],
    start: Optional[Vector] = None,
    done: Optional[Callable[[int], None]] = None,
) -> int:
    """Gauss-Seidel passes over the path (Q: k x n, C: k, both updated in place):
    ``refine_sweeps``, then more while a pass gains (``PathSettings.refine_gain``). ``stop()`` is
    checked before each waypoint, ``done(i)`` called after waypoint i; ``start``: a fixed
    neighbour of the first waypoint. Returns the number of waypoints improved."""
    improved, gained = 0, np.inf
    if cfg.refine_sweeps <= 0:
        return 0
    for sweep in range(max(cfg.refine_sweeps, cfg.refine_max_sweeps)):
        before = float(np.sum(C))
        if sweep >= cfg.refine_sweeps and not gained > cfg.refine_gain * abs(before):
            break
        for i in range(len(Q)):
            if stop():
                return improved
            nb = [Q[j] for j in (i - 1, i + 1) if 0 <= j < len(Q)]
            if i == 0 and start is not None:
                nb.append(start)
            r = refine_waypoint(probs[i], Q[i], nb, max_step, cfg.refine_iter)
            if r is not None:
                Q[i], C[i] = r
                improved += 1
            if done is not None:
                done(i)
        gained = before - float(np.sum(C))
    return improved
