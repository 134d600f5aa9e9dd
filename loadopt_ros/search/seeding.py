"""Seeds of the search: batched IK from random configurations, and branch-neighbour seeds.

Branch-neighbour seeds flip a nearly spherical shoulder or wrist (``flip_triples``) at points of
the branches found so far, which lands on other branches of the same self-motion.
"""

import weakref
from dataclasses import replace
from typing import TYPE_CHECKING, List, Sequence, Tuple

import numpy as np

from ..arrays import ArrayLike, Matrix, Vector
from ..manifold import TaskManifold
from . import collision_hooks
from .problem import Problem, null_space
from .tracing import Consider, Trace, curve_minima, trace_branches

if TYPE_CHECKING:
    from ..model import RobotModel
    from .settings import SearchSettings


def branch_points(
    prob: Problem, seeds: Matrix, max_iter: int = 40, chunk: int = 64
) -> List[Vector]:
    """Returns the trace start points (rad | m) from ``seeds``: the admissible IK solutions and,
    with a collision constraint active, also those that only collide (their branches'
    collision-free pieces are admissible; the trace marks them)."""
    man = prob.man
    if not collision_hooks.active(man):
        return ik_solutions(prob, seeds, max_iter=max_iter)
    out: List[Vector] = []
    for i in range(0, len(seeds), chunk):
        prob.check_time()
        out += collision_hooks.pose_points(man, man.project_many(seeds[i : i + chunk], max_iter))
    return out


def ik_solutions(
    prob: Problem, seeds: Matrix, chunk: int = 64, max_iter: int = 40
) -> List[Vector]:
    """Returns the admissible IK solutions (rad | m) (TaskManifold.project_many) of ``seeds``, in
    seed order."""
    out: List[Vector] = []
    for i in range(0, len(seeds), chunk):
        prob.check_time()
        out += [q for q, _, _, ok in prob.man.project_many(seeds[i : i + chunk], max_iter) if ok]
    return out


FLIP_OFFSET = 0.1  # m, see flip_triples
# RobotModel -> flip_triples(model), computed once
_FLIP_TRIPLES: "weakref.WeakKeyDictionary[RobotModel, List[List[int]]]" = (
    weakref.WeakKeyDictionary()
)


def flip_triples(model: "RobotModel", n_checks: int = 3) -> List[List[int]]:
    """Returns the runs of three consecutive revolute joints (i, i+1, i+2) for which the flip
    (q_i + pi, -q_{i+1}, q_{i+2} + pi) keeps the TCP orientation and moves the TCP by at most
    ``FLIP_OFFSET`` (a spherical or nearly spherical shoulder or wrist: the other solution of the
    same orientation, exact up to the axis offsets), checked by forward kinematics at fixed
    configurations. Every subset of non-overlapping ones, as index lists."""
    cached = _FLIP_TRIPLES.get(model)
    if cached is not None:
        return cached
    n = model.nq
    rev = [t != "prismatic" for t in model.joint_types]
    rng = np.random.default_rng(0)
    Qc = rng.uniform(-2.0, 2.0, size=(n_checks, n))
    ref = [model.kinematics(q)[:2] for q in Qc]
    found = []
    for i in range(n - 2):
        if not (rev[i] and rev[i + 1] and rev[i + 2]):
            continue
        ok = True
        for q, (p0, R0) in zip(Qc, ref):
            p1, R1 = model.kinematics(flip(q, [i]))[:2]
            if np.abs(p1 - p0).max() > FLIP_OFFSET or np.abs(R1 - R0).max() > 1e-9:
                ok = False
                break
        if ok:
            found.append(i)
    subsets = []
    for mask in range(1, 1 << len(found)):
        sub = [found[k] for k in range(len(found)) if mask >> k & 1]
        if all(b - a >= 3 for a, b in zip(sub, sub[1:])):
            subsets.append(sub)
    _FLIP_TRIPLES[model] = subsets
    return subsets


def flip(q: ArrayLike, triples: Sequence[int]) -> Vector:
    """Returns q (rad) with each triple (i, i+1, i+2) flipped: q_i + pi, -q_{i+1}, q_{i+2} + pi."""
    x = np.array(q, dtype=float)
    for i in triples:
        x[i] += np.pi
        x[i + 1] = -x[i + 1]
        x[i + 2] += np.pi
    return x


def flip_seeds(
    prob: Problem, curves: Sequence[Trace], k: int, subsets: Sequence[Sequence[int]]
) -> Matrix:
    """Returns the branch-neighbour points (rad | m): from ``k`` evenly spaced points of each
    curve, the flips of ``subsets`` (``flip_triples``): the same TCP orientation, (nearly) the same
    position, on another branch of the self-motion; IK seeds (k x n). Revolute joints are taken
    modulo a turn into a window around their range."""
    man, n = prob.man, prob.n
    rev = np.array([t != "prismatic" for t in prob.model.joint_types])
    fin = np.isfinite(man.lo) & np.isfinite(man.hi) & ~man.periodic & rev
    mid = 0.5 * (np.where(fin, man.lo, 0.0) + np.where(fin, man.hi, 0.0))  # no inf - inf
    out = []
    for c in curves:
        Q = c.Q
        for j in np.unique(np.linspace(0, len(Q) - 1, k).round().astype(int)):
            for sub in subsets:
                x = flip(Q[j], sub)
                x[rev] = mid[rev] + np.mod(x[rev] - mid[rev] + np.pi, 2 * np.pi) - np.pi
                out.append(x)
    return np.array(out).reshape(-1, n)


def held_pose_minima(
    prob: Problem, q0: Vector, seeds: Matrix, cfg: "SearchSettings", consider: Consider
) -> List[Tuple[float, Vector]]:
    """d >= 2: the branches of the *fully held* target pose (all six components at their target
    values: a 1-D subset of the manifold for a 7-joint arm, same cost, admissible there means
    admissible here), traced like d = 1; returns their curves' discrete cost minima, best first, as
    (cost, q). Empty when that pose has no 1-D self-motion or no admissible point."""
    man = prob.man
    task = prob.task
    sub = TaskManifold(
        prob.model, replace(task, fixed_axes=np.ones(6, dtype=bool), axis_tolerance=np.zeros(6))
    )
    prob.man = sub
    try:
        curves: List[Trace] = []
        pts = ik_solutions(prob, np.vstack(([q0], seeds)))
        if not pts:
            return []
        _, Jf, _ = prob.held_jacobian(pts[0])
        if null_space(Jf, prob.n).shape[0] != 1:
            return []
        # The Python loop, not the compiled steps: these minima start the short multistart SLSQP
        # runs, whose ends at the iteration limit amplify rounding-level differences of a start;
        # with the compiled steps here the ur5e_track fixture's free-rz `max` solve (a near tie of
        # two optima 1.3e-6 relative apart) ended on the other optimum, and on a third under
        # OPENBLAS_CORETYPE=Sandybridge. With the Python loop it replays under every kernel.
        trace_branches(prob, curves, pts, cfg, consider, compiled=False)
    finally:
        prob.man = man
    cands = []
    for S_, Q_, C_, OK_ in curves:
        cands += [(C_[i], Q_[i]) for i in curve_minima(S_, C_, OK_)[: cfg.n_refine]]
    cands.sort(key=lambda x: x[0])
    return cands
