"""Deterministic choice among equal-cost optima, and the distinct alternatives of a solve.

Why: a degenerate objective (e.g. ``force`` on a robot whose binding joint carries the same load
over the whole task manifold, like the UR5e's linear track) has many configurations of one cost.
Which of them the search meets first depends on the last bits of its floating-point arithmetic,
and those depend on the CPU (OpenBLAS picks kernels per CPU). The rule below picks the same
configuration on every CPU whenever the search has met the same candidates.

The rule (``choose``), over the admissible candidates the search kept (every admissible point it
evaluated: traced points, IK solutions, refined optima):

1. the *tie set*: candidates whose cost is within ``TIE_RTOL`` relative
   (``c <= c_best + TIE_RTOL * max(1, |c_best|)``) of the best cost found;
2. among them the least weighted RMS load ``sqrt(tau^T Lambda tau)`` (N m | N), compared with the
   same relative tolerance (values within it count as equal);
3. then the one nearest the start (Euclidean norm of the joint difference as positions,
   ``problem.real_diff``: a multi-turn joint at its copy within the limits nearest the start,
   continuous joints wrapped; rad | m), again within ``TIE_RTOL``;
4. then the lexicographically smallest q.

The chosen configuration's cost is within ``TIE_RTOL`` of the best found, never worse.

Alternatives (``alternatives``): the candidates marked as local optima (refined results, discrete
minima along traced self-motion branches, isolated IK solutions), best first, each in its output
form (multi-turn joints at the copy within the limits nearest the answer, continuous joints
wrapped) at a joint-space distance of more than ``ALT_MIN_DISTANCE`` (Euclidean norm of the real
difference, continuous joints wrapped, rad | m) from the answer and from every alternative before
it.
"""

from typing import List, NamedTuple, Sequence, Tuple

import numpy as np

from .. import objectives
from ..arrays import ArrayLike, Vector
from ..joints import steps
from ..result import Alternative
from ..statics import joint_loads
from .problem import Problem, real_diff

TIE_RTOL = 1e-9
ALT_MIN_DISTANCE = 0.1  # rad | m, Euclidean norm of the real joint difference


class Candidate(NamedTuple):
    """One admissible point the search evaluated: q (rad | m), cost, and whether it is a local
    optimum (refined, a discrete minimum along a branch, or an isolated IK solution)."""

    q: Vector
    cost: float
    optimum: bool


class Candidates:
    """The admissible points one solve kept, in the order the search met them."""

    def __init__(self) -> None:
        self.items: List[Candidate] = []

    def add(self, q: ArrayLike, cost: float, optimum: bool = False) -> None:
        """Returns None; keeps (q (rad | m), cost, optimum) when the cost is finite."""
        if np.isfinite(cost):
            self.items.append(Candidate(np.array(q, dtype=float), float(cost), bool(optimum)))


def _within(value: float, best: float) -> bool:
    return value <= best + TIE_RTOL * max(1.0, abs(best))


def _rank_keys(
    prob: Problem, items: List[Candidate], q_start: ArrayLike
) -> List[Tuple[float, float]]:
    """(weighted RMS load, distance to the start) of each candidate."""
    out = []
    for cand in items:
        tau = joint_loads(prob.model, cand.q, prob.w)
        rms = objectives.rms(tau, prob.weights)
        dist = float(np.linalg.norm(real_diff(prob.man, cand.q, q_start)))
        out.append((rms, dist))
    return out


def _narrow(items: List[Candidate], values: Sequence[float]) -> Tuple[List[Candidate], List[int]]:
    """The items whose value is within TIE_RTOL of the least value."""
    least = min(values)
    keep = [i for i, v in enumerate(values) if _within(v, least)]
    return [items[i] for i in keep], keep


def choose(
    prob: Problem, candidates: Candidates, best_q: ArrayLike, best_c: float, q_start: ArrayLike
) -> Vector:
    """Returns the configuration (rad | m) the solve answers with, by the rule of the module
    docstring."""
    pool = list(candidates.items) + [Candidate(np.array(best_q, dtype=float), best_c, True)]
    least = min(c.cost for c in pool)
    tied = [c for c in pool if _within(c.cost, least)]
    if len(tied) == 1:
        return tied[0].q
    keys = _rank_keys(prob, tied, q_start)
    tied, kept = _narrow(tied, [k[0] for k in keys])
    if len(tied) > 1:
        tied, _ = _narrow(tied, [keys[i][1] for i in kept])
    return min(tied, key=lambda c: tuple(c.q.tolist())).q


def alternatives(
    prob: Problem, candidates: Candidates, answer_q: Vector, count: int
) -> List[Alternative]:
    """Returns up to ``count`` distinct local optima other than ``answer_q``, best first (see the
    module docstring); q in the solver's output form (periodic joints moved next to the answer)."""
    if count <= 0:
        return []
    chosen: List[Vector] = [np.asarray(answer_q, dtype=float)]
    out: List[Alternative] = []
    order = sorted(
        (c for c in candidates.items if c.optimum), key=lambda c: (c.cost, tuple(c.q.tolist()))
    )
    cont = prob.man.continuous
    for cand in order:
        if len(out) >= count:
            break
        q = prob.model.wrap(prob.man.to_box(cand.q, ref=answer_q))
        if all(np.linalg.norm(steps(q, c, cont)) > ALT_MIN_DISTANCE for c in chosen):
            chosen.append(q)
            tau = joint_loads(prob.model, q, prob.w)
            out.append(Alternative(q=q, tau=tau, cost=cand.cost))
    return out
