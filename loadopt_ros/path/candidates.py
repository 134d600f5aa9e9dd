"""Candidate configurations of one waypoint, over every self-motion branch (see settings.py for
the sources and their order).

The branch tracing is the solver's (``search.tracing.trace_branches``). With free mask components
the branches are traced on sampled *fully held* poses: each free rotation component takes
``free_samples`` angles over a full turn (bounded ones: evenly over +-axis_tolerance), each
bounded free translation ``free_samples`` offsets over +-axis_tolerance, an unbounded free
translation only its target value (with two or more sampled components: 3 values each); the
projection and the refinement then move along the free components. Every candidate is checked
admissible on the waypoint's own manifold (``TaskManifold.admissible``, so every constraint of
``loadopt_ros.constraints`` applies).
"""

import itertools
from dataclasses import replace
from typing import List, NamedTuple, Optional, Tuple

import numpy as np
import pinocchio as pin

from ..arrays import Mask, Matrix, NDArray, Vector
from ..joints import TWO_PI
from ..rotations import quat_to_matrix
from ..search import DEFAULT, flip_triples
from ..search.problem import BudgetExceeded, Problem
from ..search.seeding import branch_points, flip_seeds
from ..search.tracing import Trace, trace_branches
from ..task import LoadTask
from .report import step_matrix
from .settings import PathSettings


class Candidates(NamedTuple):
    """One waypoint's candidates."""

    Q: Matrix  # admissible candidates (k x n), rad | m
    C: Vector  # their costs
    traced: bool  # this waypoint's branches were traced
    basin: Optional[Mask] = None  # rows that are basin points of this waypoint (basins.py)


def _offsets(task: LoadTask, k: int) -> List[Vector]:
    """The sampled values (list of 6-vectors) of the free components of ``task``."""
    free = np.flatnonzero(~task.fixed_axes)
    per = k if free.size <= 1 else 3
    axes = []
    for j in free:
        tol = task.axis_tolerance[j]
        if tol > 0:
            axes.append(np.linspace(-tol, tol, per))
        elif j >= 3:
            axes.append(2 * np.pi * np.arange(per) / per)
        else:
            axes.append(np.zeros(1))
    out = []
    for combo in itertools.product(*axes):
        v = np.zeros(6)
        v[free] = combo
        out.append(v)
    return out


def _held_task(task: LoadTask, offset: Vector) -> LoadTask:
    """The fully held task at the target moved by ``offset`` (e = offset there, base axes)."""
    if not (~task.fixed_axes).any():
        return task
    R = pin.exp3(offset[3:]) @ quat_to_matrix(task.orientation)
    return replace(
        task,
        position=task.position + offset[:3],
        orientation=np.asarray(pin.Quaternion(R).coeffs()),
        fixed_axes=np.ones(6, dtype=bool),
        axis_tolerance=np.zeros(6),
    )


def _nearest_offsets(prob: Problem, known: Matrix, offsets: List[Vector]) -> NDArray[np.int_]:
    """Per row of ``known``: the index of the sampled offset nearest its own free components
    (its pose error on the waypoint's manifold, m | rad; rotations compared modulo a turn)."""
    free = ~prob.task.fixed_axes
    O = np.array(offsets)[:, free]  # s x f
    E = np.array([prob.man.error_at(q) for q in known])[:, free]  # k x f
    D = E[:, None, :] - O[None, :, :]
    rot = np.flatnonzero(free)[None, None, :] >= 3
    D = np.where(rot, np.arctan2(np.sin(D), np.cos(D)), D)
    return np.argmin(np.einsum("ksf,ksf->ks", D, D), axis=1)


def trace_points(
    prob: Problem,
    known: Matrix,
    cfg: PathSettings,
    step: float,
    rng: np.random.Generator,
    deadline: float,
) -> Tuple[Matrix, Vector]:
    """Returns (Q (rad | m), C): the admissible points of every traced branch of ``prob``'s
    waypoint (k x n) and their costs, over its sampled held poses; ``known``: points near the
    manifold (previous candidates) traced first."""
    search_cfg = replace(DEFAULT, trace_step=step, max_trace_steps=cfg.max_trace_steps)
    subsets = flip_triples(prob.model) if cfg.flip_points else []
    out: List[Matrix] = []
    costs: List[Vector] = []
    offsets = _offsets(prob.task, cfg.free_samples)
    # with free components each known point (on the waypoint's own manifold) starts a trace only
    # on the sampled held pose nearest its free components: projected onto every sampled pose
    # they were most of a free-rz waypoint's IK work, and mostly landed on branches already
    # traced from another known point there (random seeds still search every sampled pose)
    near = _nearest_offsets(prob, known, offsets) if len(offsets) > 1 and len(known) else None
    for s, offset in enumerate(offsets):
        sub = Problem(prob.model, _held_task(prob.task, offset), deadline)
        curves: List[Trace] = []
        seeds = rng.uniform(sub.man.seed_lo, sub.man.seed_hi, size=(cfg.n_seeds, prob.n))
        mine = known if near is None else known[near == s]
        try:
            # with collision on, IK solutions that only collide start traces too (their
            # collision-free pieces count), as in search.solve
            pts = branch_points(sub, mine, max_iter=10) if len(mine) else []
            trace_branches(sub, curves, pts + branch_points(sub, seeds), search_cfg, _noop)
            if subsets and curves:
                flips = flip_seeds(sub, curves, cfg.flip_points, subsets)
                trace_branches(
                    sub, curves, branch_points(sub, flips, max_iter=6), search_cfg, _noop
                )
        except BudgetExceeded:
            pass
        out += [tr.Q[tr.OK] for tr in curves]
        costs += [tr.C[tr.OK] for tr in curves]
    if not out:
        return np.zeros((0, prob.n)), np.zeros(0)
    Q, C = np.vstack(out), np.concatenate(costs)
    if (~prob.task.fixed_axes).any():  # traced on held poses: check on the waypoint's manifold
        C, OK = evaluate(prob, Q)
        Q, C = Q[OK], C[OK]
    return Q, C


def _noop(q: Vector, c: float, ok: bool) -> None:
    pass


FULL_MATRIX_ROWS = 1500  # up to this many rows one k x k distance matrix (<= 126 MB at n = 7)


def dedupe(Q: Matrix, radius: float, continuous: Mask, cap: int) -> NDArray[np.int_]:
    """Returns the indices of the rows of Q farther than ``radius`` (joint-space norm of the real
    difference, only ``continuous`` joints wrapped: two copies of a multi-turn joint a turn
    apart are two candidates) from every earlier kept row; the radius grows by half until at
    most ``cap`` rows are kept."""
    if len(Q) == 0:
        return np.zeros(0, dtype=int)
    Q = np.asarray(Q, dtype=float)
    if len(Q) <= FULL_MATRIX_ROWS:
        return _dedupe_matrix(np.sqrt(_squared_distances(Q, continuous)), radius, cap)

    def row(i: int, keep: List[int]) -> Vector:  # memory k x cap, not k x k
        D = step_matrix(Q[i][None, :], Q[keep], continuous)
        return np.sqrt(np.einsum("jk,jk->j", D, D))

    while True:
        keep = [0]
        for i in range(1, len(Q)):
            if row(i, keep).min() > radius:
                keep.append(i)
                if len(keep) > cap:
                    break
        if len(keep) <= cap:
            return np.array(keep, dtype=int)
        radius *= 1.5


def _squared_distances(Q: Matrix, continuous: Mask) -> Matrix:
    """Returns the k x k squared joint-space distances of the rows of Q (``step_matrix``'s steps,
    only ``continuous`` joints wrapped), summed joint by joint in one k x k array instead of the
    k x k x n array of steps (a third of a free-rz waypoint's de-duplication time)."""
    cont = np.asarray(continuous, dtype=bool)
    D2 = np.zeros((len(Q), len(Q)))
    for j in range(Q.shape[1]):
        d = Q[:, j][:, None] - Q[:, j][None, :]
        if cont[j]:  # the wrap of joints.steps, the same numbers
            d -= TWO_PI * np.round(d * (0.5 / np.pi))
        D2 += d * d
    return D2


def _dedupe_matrix(dist: Matrix, radius: float, cap: int) -> NDArray[np.int_]:
    """``dedupe`` from the full distance matrix (k x k): the same greedy rule (row i is kept when
    its least distance to the rows kept before it exceeds the radius), with that least distance
    carried along as one vector (updated when a row is kept) instead of recomputed per row."""
    cols = np.ascontiguousarray(dist.T)  # cols[j][i] = dist[i, j]
    while True:
        keep = [0]
        nearest = cols[0].copy()  # nearest[i] = min of dist[i, j] over the kept rows j so far
        for i in range(1, len(dist)):
            if nearest[i] > radius:
                keep.append(i)
                if len(keep) > cap:
                    break
                np.minimum(nearest, cols[i], out=nearest)
        if len(keep) <= cap:
            return np.array(keep, dtype=int)
        radius *= 1.5


def evaluate(prob: Problem, Q: Matrix) -> Tuple[Vector, Mask]:
    """Returns (costs, admissible) of the rows of Q on the waypoint's own problem."""
    C, OK = np.empty(len(Q)), np.zeros(len(Q), dtype=bool)
    for i, q in enumerate(Q):
        C[i], _, _, OK[i] = prob.evaluate(q)
    return C, OK
