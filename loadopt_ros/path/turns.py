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

from typing import TYPE_CHECKING, List, Optional, Tuple

import numpy as np

from .. import joints
from ..arrays import ArrayLike, Matrix, NDArray, Vector
from .graph import pair_steps

if TYPE_CHECKING:
    from ..manifold import TaskManifold

MAX_COMBINATIONS = 8
TWO_PI = 2 * np.pi


def _nearest_turns(man: "TaskManifold", Q: Matrix, P: Matrix) -> NDArray[np.int64]:
    """(k x kp x m) integer turns moving each row of Q's multi-turn joints to the copy within the
    limits nearest each row of P."""
    mt = man.multi_turn
    lo, hi = man.lo[mt], man.hi[mt]
    q, p = Q[:, None, mt], P[None, :, mt]
    k_lo = np.ceil((lo - q) / TWO_PI - 1e-12)
    k_hi = np.floor((hi - q) / TWO_PI + 1e-12)
    return np.clip(np.round((p - q) / TWO_PI), k_lo, k_hi).astype(np.int64)


def _first_layer(man: "TaskManifold", q: Vector, ref: Vector) -> Matrix:
    """The copies of q at the first layer (module docstring), nearest-to-ref first."""
    base = joints.nearest_copy(q, ref, man.lo, man.hi, man.multi_turn)
    every = joints.copies(base[None], man.lo, man.hi, man.multi_turn)
    return every if len(every) <= MAX_COMBINATIONS else base[None]


def _later_layer(man: "TaskManifold", Q: Matrix, prev: Matrix, max_step: Vector) -> List[Matrix]:
    """Per row of Q: its copies nearest the rows of ``prev`` joined to it modulo a turn, in the
    order of the predecessors (so the DP's lowest-index tie-break keeps following the copy the
    first layer put first: the one nearest q_start)."""
    mt = man.multi_turn
    worst, joinable = pair_steps(Q, prev, man.periodic, max_step * (1 + 1e-9))  # k x kp each
    turns = _nearest_turns(man, Q, prev)  # k x kp x m
    # one integer per turn vector (turns are within +-3 for a range below seven turns)
    codes = (turns + 3) @ (7 ** np.arange(int(mt.sum()), dtype=np.int64))
    ok = joinable.copy()
    none = ~ok.any(axis=1)
    if none.any():  # joined to none: the copy nearest its nearest predecessor (gap report)
        ok[none] = False
        ok[np.flatnonzero(none), np.argmin(worst[none], axis=1)] = True
    # per row, the first joined predecessor of each turn vector, in the predecessors' order
    # (all rows at once: one key per (row, turn vector), first occurrences in row-major order)
    ri, cj = np.nonzero(ok)
    code = codes[ri, cj]
    code = code - code.min()
    key = ri * (int(code.max()) + 1) + code
    first = np.sort(np.unique(key, return_index=True)[1])
    ri, cj = ri[first], cj[first]
    rows = Q[ri].copy()
    rows[:, mt] = Q[ri][:, mt] + TWO_PI * turns[ri, cj]
    return np.split(rows, np.cumsum(np.bincount(ri, minlength=len(Q)))[:-1])


def real_candidates(
    man: "TaskManifold",
    Q: Matrix,
    C: Vector,
    prev: Optional[Matrix] = None,
    ref: Optional[ArrayLike] = None,
    max_step: Optional[Vector] = None,
) -> Tuple[Matrix, Vector]:
    """Returns (Q (rad | m), C) in real values (module docstring). ``prev``: the previous layer's
    candidates (real, k' x n) or None at the first layer; ``ref``: the first layer's reference
    (None: the middle); ``max_step``: rad | m per joint. A candidate joined to no predecessor
    keeps one copy, the one nearest its nearest predecessor (it cannot be on a path, but the gap
    report sees it)."""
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
        assert max_step is not None, "a later layer needs max_step"
        groups = _later_layer(man, Q, np.asarray(prev, dtype=float), max_step)
    rows = np.vstack(groups)
    return rows, np.repeat(np.asarray(C, dtype=float), [len(g) for g in groups])


def modular_unique(man: "TaskManifold", Q: ArrayLike) -> Matrix:
    """Returns the rows of Q (real, k x n) that differ modulo a turn of the multi-turn joints,
    first occurrences in order: a candidate's copies project onto the next waypoint alike."""
    Q = np.asarray(Q, dtype=float)
    if len(Q) < 2 or not man.multi_turn.any():
        return Q
    W = Q.copy()
    mt = man.multi_turn
    W[:, mt] = np.round((W[:, mt] + np.pi) % TWO_PI, 9)
    _, first = np.unique(np.round(W, 9), axis=0, return_index=True)
    return Q[np.sort(first)]
