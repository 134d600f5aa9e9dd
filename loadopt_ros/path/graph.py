"""The layered graph of a path and its dynamic programme.

Layer i holds the candidate configurations of waypoint i (k_i x n) and their costs. An edge joins a
candidate of layer i to one of layer i + 1 when every joint moves by at most ``max_step`` (rad | m
per joint) by its real values: only continuous joints' differences are wrapped to [-pi, pi]; a
multi-turn joint (``loadopt_ros.joints``) moves from one real value to the other, so its two
copies a turn apart are two candidates and an edge never unwinds a turn. The path objective is
``sum`` (the sum of the candidates' costs) or ``max`` (the largest). An optional start
configuration is a layer of its own before the first waypoint (it adds no cost).

Order of paths (deterministic): the least objective value; values within ``TIE_RTOL`` (relative,
plus 1e-12 absolute) are equal. For ``max``, among the paths of the least max value, the least
sum of the costs (a second pass: the ``sum`` programme over the candidates whose cost is at most
that max value). Then, among equal ones, the smallest largest joint step (rad | m, over all
joints and pairs), then the lowest candidate index, decided from the last waypoint backwards (at
the last layer, then at each predecessor). The tie-break is applied where the programme compares
(at each candidate), which is the global order except for exactly equal partial values.

The programme is forward and incremental: ``add`` processes one layer, so after any layer the
best connected path to it is known (``best``, ``path``): what a cancel returns.
"""

from typing import TYPE_CHECKING, List, NamedTuple, Optional, Tuple

import numpy as np

from ..arrays import ArrayLike, Mask, Matrix, NDArray, Vector
from ..joints import TWO_PI
from .report import step_matrix

if TYPE_CHECKING:
    from ..model import RobotModel

TIE_RTOL = 1e-9


class Gap(NamedTuple):
    """No edge joins the reachable candidates of layer i to any of layer i + 1: the pair with the
    smallest relative excess, its largest joint step (rad | m) and that joint's index. When some
    pair would be joined modulo a turn of its multi-turn joints (``unwind``), that pair instead:
    the path would have to unwind ``joint`` by a turn between the two waypoints."""

    size: float
    joint: int
    ratio: float  # size / max_step[joint] (> 1)
    modular: float  # that step taken modulo a turn (rad; = size unless the joint is multi-turn)
    unwind: bool = False  # within max_step modulo a turn: only the joint's limit is in the way


class _Labels(NamedTuple):
    V: Vector  # objective value of the best path ending at each candidate (inf: none)
    B: Vector  # its largest joint step
    pred: NDArray[np.intp]  # index of the predecessor in the previous layer (-1: none)


def _tol(best: Matrix) -> Matrix:
    return TIE_RTOL * np.abs(np.where(np.isfinite(best), best, 0.0)) + 1e-12


def _row_ties(Vm: Matrix, Bm: Matrix) -> NDArray[np.intp]:
    """Per row of (Vm, Bm): the index of the lowest value within the tolerance, then the lowest
    Bm, then the lowest index (rows without a finite value: index 0)."""
    best = Vm.min(axis=1, keepdims=True)
    tie = np.isfinite(best) & (Vm <= best + _tol(best))
    E = np.where(tie, Bm, np.inf)
    return np.argmax(tie & (E <= E.min(axis=1, keepdims=True)), axis=1)


def pair_steps(Q: Matrix, P: Matrix, continuous: Mask, limit: Vector) -> Tuple[Matrix, Mask]:
    """Returns (W, ok) for every pair of a row of Q (k x n) and a row of P (kp x n), k x kp each:
    W the largest |joint step| (``joints.steps``: real differences, only the ``continuous``
    joints wrapped) and ok = every joint j within ``limit[j]``. One contiguous k x kp pass per
    joint, without the k x kp x n array of steps and numpy's reductions along its last axis of
    6-7 values (several times slower); the same numbers (the steps and their maximum are exact
    copies: only the sign of a zero step can differ, and it is taken absolute)."""
    wrap = bool(np.any(continuous))
    W = np.zeros((len(Q), len(P)))
    ok = np.ones((len(Q), len(P)), dtype=bool)
    for j in range(Q.shape[1]):
        d = Q[:, j][:, None] - P[:, j][None, :]
        if wrap and continuous[j]:
            d -= TWO_PI * np.round(d * (0.5 / np.pi))
        np.abs(d, out=d)
        np.maximum(W, d, out=W)
        ok &= d <= limit[j]
    return W, ok


def _forward(prev: _Labels, ok: Mask, W: Matrix, C: Vector, objective: str) -> _Labels:
    """The labels of a layer (costs C) from those of the previous one over the edges ``ok`` whose
    largest joint step is W (k x kp)."""
    ok = ok & (prev.V < np.inf)[None, :]
    Vp = prev.V[None, :]
    Vm = np.where(
        ok, Vp + C[:, None] if objective == "sum" else np.maximum(Vp, C[:, None]), np.inf
    )
    Bm = np.maximum(prev.B[None, :], W)
    pred = _row_ties(Vm, Bm)
    has, rows = ok.any(axis=1), np.arange(len(C))
    return _Labels(
        np.where(has, Vm[rows, pred], np.inf),
        np.where(has, Bm[rows, pred], np.inf),
        np.where(has, pred, -1),
    )


def _first(C: Vector, objective: str, has_start: bool) -> _Labels:
    """Labels of the first layer: the start (adds nothing) or the first waypoint's costs."""
    k = len(C)
    if has_start:
        v = np.zeros(k) if objective == "sum" else np.full(k, -np.inf)
    else:
        v = np.array(C, dtype=float)
    return _Labels(v, np.zeros(k), np.full(k, -1))


class LayeredGraph:
    """The forward dynamic programme over the layers added so far."""

    def __init__(
        self,
        max_step: ArrayLike,
        continuous: ArrayLike,
        objective: str = "sum",
        start: Optional[ArrayLike] = None,
        multi_turn: Optional[ArrayLike] = None,
    ) -> None:
        self.max_step = np.asarray(max_step, dtype=float)
        self.continuous = np.asarray(continuous, dtype=bool)  # wrapped (joints.steps)
        self.multi_turn = (
            np.zeros_like(self.continuous) if multi_turn is None else np.asarray(multi_turn, bool)
        )  # only for the Gap's modular step
        self.objective = objective
        self.Q: List[Matrix] = []  # candidates per layer (the start layer first, if any)
        self.C: List[Vector] = []
        self.labels: List[_Labels] = []  # of the objective's own programme
        self.has_start = start is not None
        if self.has_start:
            self.Q.append(np.asarray(start, dtype=float)[None])
            self.C.append(np.zeros(1))
            self.labels.append(_first(self.C[0], objective, True))

    def _edges(self, l: int) -> Tuple[Mask, Matrix]:
        """(ok, W) between layer l - 1 and layer l: feasible edges (k x kp) and their largest
        joint step (k x kp)."""
        W, ok = pair_steps(self.Q[l], self.Q[l - 1], self.continuous, self.max_step * (1 + 1e-9))
        return ok, W

    def add(self, Q: ArrayLike, C: ArrayLike) -> Optional[Gap]:
        """Adds the next layer (candidates Q, k x n, costs C, k). Returns a Gap (and adds nothing)
        when none of Q is reachable from the previous layer."""
        self.Q.append(np.asarray(Q, dtype=float))
        self.C.append(np.asarray(C, dtype=float))
        if len(self.Q) == 1:
            self.labels.append(_first(self.C[0], self.objective, False))
            return None
        ok, W = self._edges(len(self.Q) - 1)
        prev = self.labels[-1]
        if not (ok & (prev.V < np.inf)[None, :]).any():
            Q, Qp = self.Q.pop(), self.Q[-1]
            self.C.pop()
            D = np.abs(step_matrix(Q[:, None, :], Qp[None, :, :], self.continuous))
            return self._gap(D, prev)
        self.labels.append(_forward(prev, ok, W, self.C[-1], self.objective))
        return None

    def _gap(self, D: Matrix, prev: _Labels) -> Gap:
        R = D / self.max_step
        R[:, ~(prev.V < np.inf), :] = np.inf
        unwind = False
        if self.multi_turn.any():
            # the pairs an edge would join modulo a turn: only a multi-turn limit is in the way
            Dm = np.where(self.multi_turn, np.abs(D - 2 * np.pi * np.round(D / (2 * np.pi))), D)
            near = np.all(Dm <= self.max_step * (1 + 1e-9), axis=2) & np.isfinite(R.max(axis=2))
            if near.any():
                R, unwind = np.where(near[:, :, None], R, np.inf), True
        worst = R.max(axis=2)
        b, a = np.unravel_index(int(np.argmin(worst)), worst.shape)
        j = int(np.argmax(R[b, a]))
        d = float(D[b, a, j])
        modular = abs(d - 2 * np.pi * round(d / (2 * np.pi))) if self.multi_turn[j] else d
        return Gap(d, j, float(R[b, a, j]), modular, unwind)

    @property
    def n_waypoints(self) -> int:
        """Returns the number of waypoint layers added (the start layer not counted)."""
        return len(self.Q) - int(self.has_start)

    def best(self) -> Tuple[int, float]:
        """Returns (index in the last layer, objective value) of the best path to the last
        layer."""
        last = self.labels[-1]
        e = int(_row_ties(last.V[None], last.B[None])[0])
        return e, float(last.V[e])

    def _labels(self) -> List[_Labels]:
        """The labels the path is read from: the objective's own (sum), or for max the second
        pass, the sum programme over the candidates of cost <= the least max value."""
        if self.objective == "sum":
            return self.labels
        vmax = self.best()[1]
        cap = vmax + TIE_RTOL * abs(vmax) + 1e-12
        out = []
        for l, C in enumerate(self.C):
            Cc = np.where(C <= cap, C, np.inf)
            if l == 0:
                first = _first(Cc, "sum", self.has_start)
                out.append(first)
                continue
            ok, W = self._edges(l)
            lab = _forward(out[-1], ok & np.isfinite(Cc)[:, None], W, Cc, "sum")
            out.append(lab)
        return out

    def path(self) -> List[int]:
        """Returns the candidate indices, one per waypoint layer, of the best path to the last
        layer."""
        labels = self._labels()
        last = labels[-1]
        idx = [int(_row_ties(last.V[None], last.B[None])[0])]
        for lab in labels[:0:-1]:
            idx.append(int(lab.pred[idx[-1]]))
        idx = idx[::-1]
        return idx[1:] if self.has_start else idx

    def candidates(self, i: int) -> Matrix:
        """Returns the candidates (k x n; rad | m) of waypoint layer i."""
        return self.Q[i + int(self.has_start)]


def gap_message(i: int, model: "RobotModel", gap: Gap, step: Vector) -> str:
    unit = "m" if model.joint_types[gap.joint] == "prismatic" else "rad"
    j, name = gap.joint, model.joint_names[gap.joint]
    where = "the start and waypoint 1" if i < 0 else f"waypoints {i + 1} and {i + 2}"
    if gap.unwind:
        return (
            f"no connection between {where} within max_joint_step: the path would have to "
            f"unwind joint {j + 1} ({name}) by a turn there: it spans more than one turn (limits "
            f"[{model.lower[j]:.4g}, {model.upper[j]:.4g}] rad) and the position "
            f"{gap.modular:.3g} rad away modulo a turn lies outside them, so its real step is "
            f"{gap.size:.3g} rad, max_joint_step there {step[j]:.3g} rad"
        )
    return (
        f"no connection between {where} within max_joint_step: smallest step {gap.size:.3g} "
        f"{unit} on joint {j + 1} ({name}), max_joint_step there {step[j]:.3g} {unit}"
    )
