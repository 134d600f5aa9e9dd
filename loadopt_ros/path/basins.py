"""Basin points: candidates at the cost minima along a waypoint's self-motion.

The graph compares paths by their candidates' costs. Candidates spaced ``trace_step`` apart along
a branch (and, between trace waypoints, the previous waypoint's candidates projected, which stay
where they were while the least-cost point moves along the self-motion) sit up to half a step
from the minimum of each cost basin, so two basins of about the same least cost can be ranked
the wrong way round: the refinement then polishes the path in the worse basin, and no local step
leaves it (measured on the path bench's YuMi turning arc: the path the solver kept, 360.70,
against 357.01 for the refinement of the path of the other basin).

So at every waypoint the ``basin_points`` cheapest *local minima* among its candidates (a
candidate no other candidate within ``1.5 trace_step`` undercuts; distances modulo a turn on the
periodic joints, so a multi-turn joint's copies count once) get a parabolic line search along each
direction of the self-motion (an orthonormal basis of the null space of the held rows of the task
Jacobian): the points at +-``basin_step * trace_step`` (joint-space norm, rad | m) projected onto
the waypoint, and the vertex of the parabola through the three costs (within +-2 of those steps)
projected. The cheapest admissible of a line search's points, if cheaper than its start, is a
candidate (one per basin and direction: the fewer candidates, the less the projection carries).
The points of a waypoint are candidates of the next one through the projection of the previous
candidates, where they are local minima again: each basin's minimum is followed along the path
at the cost of a few projections per basin and waypoint (a full trace at every waypoint costs
the whole branch). A second refinement guards the graph's choice (``second_opinion.py``).
"""

from typing import Callable, List, Tuple

import numpy as np

from ..arrays import Matrix, Vector
from ..search.problem import Problem, null_space
from .candidates import _squared_distances

Cost = Callable[[Problem, Vector, Matrix], float]  # (prob, q, TCP Jacobian) -> cost


def local_minima(
    Q: Matrix, C: Vector, radius: float, periodic: np.ndarray, k: int, within: float
) -> List[int]:
    """Returns the indices of the rows of Q no other row within ``radius`` (joint-space norm,
    ``periodic`` joints wrapped) undercuts and whose cost is within the fraction ``within`` of
    the least, the ``k`` cheapest, cheapest first (ties: lower index). Only the rows of such
    costs are compared: a row that undercuts one of them is one of them."""
    if len(Q) == 0 or k <= 0:
        return []
    sel = np.flatnonzero(C <= C.min() + within * abs(C.min()))
    D2 = _squared_distances(Q[sel], periodic)
    Cs = C[sel]
    is_min = Cs <= np.where(D2 <= radius * radius, Cs[None, :], np.inf).min(axis=1)
    idx = sel[is_min]
    return [int(i) for i in idx[np.argsort(C[idx], kind="stable")][:k]]


def _null_basis(prob: Problem, q: Vector) -> Matrix:
    """Returns an orthonormal basis (d x n) of the null space of the held rows of de/dq at q."""
    _, Jh, _ = prob.held_jacobian(q)
    return null_space(Jh, prob.n)


def _projected(prob: Problem, S: Matrix, iters: int, cost: Cost) -> Tuple[Matrix, Vector]:
    """(Q, C): the admissible projections of the rows of S and their costs (inf: not
    admissible, row kept so that the rows stay aligned with S)."""
    if len(S) == 0:
        return S, np.zeros(0)
    P = prob.man.project_many(S, iters)
    Q = np.array([p.q for p in P]).reshape(len(S), prob.n)
    C = np.array([cost(prob, p.q, p.J) if p.ok else np.inf for p in P])
    return Q, C


def _vertex(cm: float, c0: float, cp: float) -> float:
    """The vertex of the parabola through (-1, cm), (0, c0), (1, cp) within [-2, 2]; nan when
    the parabola opens downwards or a cost is missing."""
    curv = cm - 2.0 * c0 + cp
    if not (np.isfinite(cm) and np.isfinite(cp) and curv > 1e-15):
        return float("nan")
    return float(np.clip(0.5 * (cm - cp) / curv, -2.0, 2.0))


def basin_points(
    prob: Problem,
    Q: Matrix,
    C: Vector,
    h: float,
    k: int,
    within: float,
    step: float,
    iters: int,
    cost: Cost,
) -> Tuple[Matrix, Vector]:
    """Returns (Q, C) of the admissible points of the line searches from the ``k`` cheapest local
    minima of the candidates (Q, C) (module docstring): ``h`` the trace step, ``step`` the line
    search's step as a fraction of it, ``iters`` IK iterations per projection."""
    n = prob.n
    mins = local_minima(Q, C, 1.5 * h, prob.man.periodic, k, within)
    if not mins:
        return np.zeros((0, n)), np.zeros(0)
    s = step * h
    starts, dirs = [], []
    for i in mins:
        for v in _null_basis(prob, Q[i]):
            starts.append(i)
            dirs.append(v)
    if not starts:
        return np.zeros((0, n)), np.zeros(0)
    Q0, Vd = Q[starts], np.array(dirs)
    Qs, Cs = _projected(prob, np.vstack([Q0 - s * Vd, Q0 + s * Vd]), iters, cost)
    m = len(starts)
    t = np.array([_vertex(Cs[r], C[starts[r]], Cs[m + r]) for r in range(m)])
    has = np.isfinite(t)
    Qv, Cv = _projected(prob, Q0[has] + (s * t[has])[:, None] * Vd[has], iters, cost)
    # per line search the cheapest admissible of its points (-s, +s, the vertex), if below the
    # start: one candidate per basin and direction
    Qa = np.stack([Qs[:m], Qs[m:], np.zeros((m, n))])
    Ca = np.stack([Cs[:m], Cs[m:], np.full(m, np.inf)])
    Qa[2, has], Ca[2, has] = Qv, Cv
    b = np.argmin(Ca, axis=0)
    Qb, Cb = Qa[b, np.arange(m)], Ca[b, np.arange(m)]
    ok = Cb < C[starts]
    return Qb[ok], Cb[ok]
