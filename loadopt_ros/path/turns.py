"""A waypoint's candidates in real joint values (docs/path.md, "Joints of more than one turn").

The search holds multi-turn joints modulo a turn; the graph needs real positions within the
limits. Which copies of a candidate enter the graph:

- after the first layer, the copies nearest those candidates of the previous layer that could
  be joined to it modulo a turn (every joint within ``max_joint_step`` modulo a turn): the only
  copies an edge can reach (``max_joint_step`` < pi); distinct copies only;
- at the first layer (no predecessor): every combination of copies within the limits when there
  are at most ``MAX_COMBINATIONS`` (YuMi: 2 multi-turn joints, <= 4), so that a path may start on
  either side of a joint's extra turn; else (a UR arm's six +-360 deg joints: up to 729) only the
  copy nearest the reference (``q_start``, else the middle of the range).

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
    base = joints.nearest_copy(q, ref, man.lo, man.hi, man.multi_turn)
    every = joints.copies(base[None], man.lo, man.hi, man.multi_turn)
    return every if len(every) <= MAX_COMBINATIONS else base[None]


def _later_layer(man, Q, prev, max_step):
    """Per row of Q: its copies nearest the rows of ``prev`` joined to it modulo a turn."""
    mt = man.multi_turn
    D = np.abs(joints.steps(Q[:, None, :], prev[None, :, :], man.periodic))
    joinable = np.all(D <= max_step * (1 + 1e-9), axis=2)  # k x kp
    near = _nearest_each(man, Q, prev)
    out = []
    worst = D.max(axis=2)  # k x kp
    for q, values, ok, w in zip(Q, near, joinable, worst):
        if not ok.any():  # joined to none: the copy nearest its nearest predecessor (gap report)
            ok = np.arange(len(w)) == int(np.argmin(w))
        rows = []
        # distinct copies in the order of the predecessors (so the DP's lowest-index tie-break
        # keeps following the copy the first layer put first: the one nearest q_start)
        vals = np.round(values[ok], 12)
        _, first = np.unique(vals, axis=0, return_index=True)
        for v in vals[np.sort(first)]:
            r = q.copy()
            r[mt] = v
            rows.append(r)
        out.append(np.array(rows))
    return out


def real_candidates(man, Q, C, prev=None, ref=None, max_step=None):
    """(Q, C) in real values (module docstring). ``prev``: the previous layer's candidates (real,
    k' x n) or None at the first layer; ``ref``: the first layer's reference (None: the middle);
    ``max_step``: rad | m per joint. A candidate joined to no predecessor keeps one copy, the one
    nearest its nearest predecessor (it cannot be on a path, but the gap report sees it)."""
    if len(Q) == 0 or not (man.multi_turn.any() or man.continuous.any()):
        return Q, C
    Q = np.array(Q, dtype=float)
    c = man.continuous
    Q[:, c] = np.arctan2(np.sin(Q[:, c]), np.cos(Q[:, c]))
    if not man.multi_turn.any():
        return Q, C
    if prev is None or len(prev) == 0:
        mid = 0.5 * (man.lo + man.hi) if ref is None else np.asarray(ref, dtype=float)
        groups = [_first_layer(man, q, mid) for q in Q]
    else:
        groups = _later_layer(man, Q, np.asarray(prev, dtype=float), max_step)
    rows = np.vstack(groups)
    return rows, np.repeat(np.asarray(C, dtype=float), [len(g) for g in groups])
