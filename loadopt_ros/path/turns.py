"""A waypoint's candidates in real joint values (docs/path.md, "Joints of more than one turn").

The search holds multi-turn joints modulo a turn; the graph needs real positions within the
limits. Which copies of a candidate enter the graph:

- after the first layer, the copies nearest each candidate of the previous layer (the only ones
  an edge can reach, since ``max_joint_step`` < pi: a copy that is nearest no predecessor has no
  incoming edge and could never be on a path); distinct copies only;
- at the first layer (no predecessor): the copy nearest the reference (``q_start``, else the
  middle of the range) and, per multi-turn joint, its other copies within the limits with the
  other joints at the reference's copy; every combination when there are at most
  ``MAX_COMBINATIONS`` (YuMi: 2 multi-turn joints, <= 4 combinations; a UR arm's 6 joints of
  +-360 deg would give up to 729, hence the bound).

Continuous joints are wrapped to (-pi, pi]. Copies have the same pose and the same cost.
"""

import numpy as np

from .. import joints

MAX_COMBINATIONS = 8
TWO_PI = 2 * np.pi


def _nearest_each(man, Q, P):
    """(k x kp x m) the multi-turn values of each row of Q at its copy nearest each row of P."""
    mt = man.multi_turn
    lo, hi = man.lo[mt], man.hi[mt]
    q, p = Q[:, None, mt], P[None, :, mt]
    k_lo = np.ceil((lo - q) / TWO_PI - 1e-12)
    k_hi = np.floor((hi - q) / TWO_PI + 1e-12)
    k = np.clip(np.round((p - q) / TWO_PI), k_lo, k_hi)
    return q + TWO_PI * k


def _first_layer(man, q, ref):
    """The copies of q at the first layer (module docstring), nearest-to-ref first."""
    mt = man.multi_turn
    base = joints.nearest_copy(q, ref, man.lo, man.hi, mt)
    every = joints.copies(base[None], man.lo, man.hi, mt)
    if len(every) <= MAX_COMBINATIONS:
        return every
    rows = [base]
    for i in np.flatnonzero(mt):
        single = np.zeros_like(mt)
        single[i] = True
        rows += [r for r in joints.copies(base[None], man.lo, man.hi, single) if r[i] != base[i]]
    return np.array(rows)


def real_candidates(man, Q, C, prev=None, ref=None):
    """(Q, C) in real values (module docstring). ``prev``: the previous layer's candidates (real,
    k' x n) or None at the first layer; ``ref``: the first layer's reference (None: the middle)."""
    if len(Q) == 0 or not (man.multi_turn.any() or man.continuous.any()):
        return Q, C
    Q = np.array(Q, dtype=float)
    c = man.continuous
    Q[:, c] = np.arctan2(np.sin(Q[:, c]), np.cos(Q[:, c]))
    mt = man.multi_turn
    if not mt.any():
        return Q, C
    rows, costs = [], []
    if prev is None or len(prev) == 0:
        mid = 0.5 * (man.lo + man.hi) if ref is None else np.asarray(ref, dtype=float)
        for q, cost in zip(Q, C):
            K = _first_layer(man, q, mid)
            rows.append(K)
            costs.append(np.full(len(K), cost))
    else:
        near = _nearest_each(man, Q, np.asarray(prev, dtype=float))
        for q, cost, values in zip(Q, C, near):
            K = np.repeat(q[None], 0, axis=0)
            for v in np.unique(np.round(values, 12), axis=0):
                r = q.copy()
                r[mt] = v
                K = np.vstack([K, r[None]])
            rows.append(K)
            costs.append(np.full(len(K), cost))
    return np.vstack(rows), np.concatenate(costs)
