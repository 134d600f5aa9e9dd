"""When a cycle may leave out a distance constraint's rows (self-collision, obstacles): a
Lipschitz bound from the constraint's values at an earlier configuration.

A follow cycle's limit rows (follower.py, step 3) first only scale the pose correction dq_t:
the row of pair k binds when -A_k dq_t > max(c_k, 0), c_k = min(d_k, margin_k + CUTOFF) -
margin_k its value and A_k = d c_k / d q (constraints/pair_distances.py). For an arm whose joints
are all revolute, every point of its collision geometry and every joint origin lies within R
of the world origin at every configuration (R: the joint placements' lengths along each chain
plus each geometry's bounding sphere, collision/broadphase.py), so a point moves by at most
2 R per rad of each joint, and a pair's distance (both bodies moving) changes by at most
L = 4 R per rad: |c_k(q) - c_k(q0)| <= L |q - q0|_1 and |A_k dq| <= L |dq|_1. Hence when

    min_k c_k(q0) - L (|q - q0|_1 + |dq_t|_1) > SLACK   (and every d_k(q0) > SLACK)

no row of the constraint binds dq_t at q, and the cycle's pose correction is the same without
them: the follower computes them only when it needs them (a load step, the collision test).
SLACK (m) covers coal's rounding of the distances. A model with another kind of joint (or a
moving geometry without a bounded sphere) has no bound (never left out). Units: m, rad.
"""

import math
from typing import TYPE_CHECKING, Any, Optional

import numpy as np

if TYPE_CHECKING:
    from ..model import RobotModel

SLACK = 1e-3  # m
REVOLUTE = "JointModelR"  # RX, RY, RZ, RUB*, RevoluteUnaligned, RevoluteUnboundedUnaligned


def reach_radius(model: "RobotModel", geom: Any) -> float:
    """R (m): every joint origin and every point of a geometry of ``geom`` that moves lies
    within R of the world origin at every configuration; inf when that cannot be bounded (a
    joint that is not revolute, a moving geometry without a bounded sphere)."""
    m = model.pin_model
    reach = np.zeros(m.njoints)
    for j in range(1, m.njoints):
        if not m.joints[j].shortname().startswith(REVOLUTE) or m.joints[j].nv != 1:
            return math.inf
        reach[j] = reach[m.parents[j]] + float(np.linalg.norm(m.jointPlacements[j].translation))
    R = float(reach.max(initial=0.0))
    for o in geom.geometryObjects:
        if o.parentJoint == 0:
            continue  # fixed in the world: it does not move
        o.geometry.computeLocalAABB()
        r = float(o.geometry.aabb_radius)
        c = o.placement.act(np.asarray(o.geometry.aabb_center))
        R = max(R, reach[o.parentJoint] + float(np.linalg.norm(c)) + r)
    return R if math.isfinite(R) else math.inf


class DistanceBound:
    """The bound of one distance constraint (``PairDistances``: its ``pairs`` and margins)."""

    def __init__(self, model: "RobotModel", constraint: Any) -> None:
        self.lipschitz = 4.0 * reach_radius(model, constraint.pairs.geom)  # m per rad
        self.margins = np.asarray(constraint.pairs.margins, dtype=float)
        self._q0: Optional[np.ndarray] = None
        self._room = -math.inf  # min_k c_k(q0) - SLACK, or -inf (no bound known)

    def remember(self, q: np.ndarray, values: np.ndarray) -> None:
        """The constraint's values (m) at q (rad), computed in full."""
        if not math.isfinite(self.lipschitz):
            return
        room = float(values.min(initial=math.inf))
        if float((values + self.margins).min(initial=math.inf)) <= SLACK:
            room = -math.inf  # a pair at or inside contact: no bound from there
        self._q0, self._room = q.copy(), room - SLACK

    def cannot_bind(self, q: np.ndarray, dq: np.ndarray) -> bool:
        """Whether no row of the constraint binds the step dq (rad) at q (module docstring)."""
        if self._q0 is None or self._room <= 0.0:
            return False
        moved = float(np.abs(q - self._q0).sum()) + float(np.abs(dq).sum())
        return self.lipschitz * moved < self._room
