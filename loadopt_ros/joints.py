"""Which joints are which: the three classes of a free joint, and joint differences that respect
them. Every place that compares joint values (the path graph, its refinement and report, the IK
follower, candidate dedupe, the tie-break, the alternatives, the replays) uses these helpers.

Classes (``classify``; ``RobotModel.joint_classes`` for the model's limits):

- ``BOUNDED``: prismatic, or revolute with a range (upper - lower) below one turn (2 pi). Values
  are real; differences are plain.
- ``MULTI_TURN``: revolute with finite limits spanning one turn or more (YuMi axes 4 and 6:
  +-229 deg, +-290 deg). Every angle has an admissible representative, so the single-pose search
  treats the joint modulo a turn (``TaskManifold.periodic``) and moves its answer into the range.
  But its *values* are real: 3.9 rad and 3.9 - 2 pi are two different joint positions a turn
  apart, the joint cannot pass its limit, and a motion between them sweeps the whole turn. A
  path, a step and a distance between two configurations use the real values within the limits
  (``steps``); a configuration known modulo a turn has one or more admissible copies
  (``copies``, ``nearest_copy``).
- ``CONTINUOUS``: revolute without limits (URDF ``continuous``). Truly periodic: differences are
  wrapped to [-pi, pi] (``steps``), values are reported wrapped to (-pi, pi].

Units: rad for revolute joints, m for prismatic ones.
"""

from enum import Enum
from typing import Optional, Sequence

import numpy as np

TWO_PI = 2 * np.pi


class JointClass(str, Enum):
    BOUNDED = "bounded"  # prismatic, or revolute with a range below one turn
    MULTI_TURN = "multi_turn"  # revolute, finite limits, range of one turn or more
    CONTINUOUS = "continuous"  # revolute without limits


def classify(types: Sequence[Optional[str]], lower, upper) -> list:
    """The ``JointClass`` of each joint from its type (``"revolute"`` | ``"continuous"`` |
    ``"prismatic"``, as ``RobotModel.joint_types``) and its limits (rad | m; a continuous joint's
    are infinite). A revolute joint with an infinite limit counts as continuous."""
    out = []
    for kind, lo, hi in zip(types, np.asarray(lower, float), np.asarray(upper, float)):
        if kind == "prismatic":
            out.append(JointClass.BOUNDED)
        elif kind == "continuous" or not (np.isfinite(lo) and np.isfinite(hi)):
            out.append(JointClass.CONTINUOUS)
        elif hi - lo >= TWO_PI:
            out.append(JointClass.MULTI_TURN)
        else:
            out.append(JointClass.BOUNDED)
    return out


def mask(classes, which: JointClass) -> np.ndarray:
    """Boolean mask of the joints of class ``which``."""
    return np.array([c == which for c in classes], dtype=bool)


def steps(A, B, continuous) -> np.ndarray:
    """A - B (any leading shape, rad | m): the real differences, with only the ``continuous``
    joints' (mask) wrapped to [-pi, pi]. Multi-turn joints are NOT wrapped: their real positions
    are compared."""
    d = np.asarray(A, dtype=float) - np.asarray(B, dtype=float)
    if np.any(continuous):
        # whole turns off (to [-pi, pi]; +-pi alike): one multiply-round on the whole array is
        # several times cheaper than arctan2(sin, cos) on the continuous columns
        turns = np.round(d * (0.5 / np.pi)) * np.asarray(continuous, dtype=float)
        d -= TWO_PI * turns
    return d


def nearest_copy(q, ref, lo, hi, multi_turn) -> np.ndarray:
    """q with each multi-turn joint (mask) moved by whole turns to the copy within [lo, hi]
    nearest ``ref`` (a joint without a copy in the range keeps its value). Same pose, same
    loads; other joints unchanged."""
    q = np.array(q, dtype=float)
    for i in np.flatnonzero(multi_turn):
        k_lo = np.ceil((lo[i] - q[i]) / TWO_PI - 1e-12)
        k_hi = np.floor((hi[i] - q[i]) / TWO_PI + 1e-12)
        if k_lo > k_hi:
            continue
        q[i] += TWO_PI * np.clip(np.round((ref[i] - q[i]) / TWO_PI), k_lo, k_hi)
    return q


def copies(Q, lo, hi, multi_turn, slack=1e-9) -> np.ndarray:
    """Every admissible copy of each row of Q (k x n): the multi-turn joints (mask) moved by
    whole turns to each of their values within [lo - slack, hi + slack], all combinations (a
    range below two turns has one or two copies per joint). Rows in order, each row's copies
    together, the nearest-to-the-row copy first. Rows without an admissible copy are dropped."""
    Q = np.asarray(Q, dtype=float).reshape(len(Q), -1)
    idx = np.flatnonzero(multi_turn)
    if idx.size == 0 or len(Q) == 0:
        return Q.copy()
    out = []
    for q in Q:
        rows = [q.copy()]
        for i in idx:
            k_lo = int(np.ceil((lo[i] - slack - q[i]) / TWO_PI))
            k_hi = int(np.floor((hi[i] + slack - q[i]) / TWO_PI))
            ks = sorted(range(k_lo, k_hi + 1), key=abs)
            grown = []
            for r in rows:
                for k in ks:
                    c = r.copy()
                    c[i] = q[i] + TWO_PI * k
                    grown.append(c)
            rows = grown
        out += rows
    return np.array(out).reshape(-1, Q.shape[1])


def within_limits(q, lo, hi, multi_turn, slack=1e-9) -> bool:
    """The multi-turn joints (mask) of q within [lo, hi] by their real values (the manifold's
    admissibility takes them modulo a turn)."""
    q = np.asarray(q, dtype=float)
    m = np.asarray(multi_turn, dtype=bool)
    if not m.any():
        return True
    return bool(np.all(q[..., m] >= lo[m] - slack) and np.all(q[..., m] <= hi[m] + slack))
