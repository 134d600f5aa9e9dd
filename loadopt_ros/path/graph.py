"""The layered graph of a path and its dynamic programme.

Layer i holds the candidate configurations of waypoint i (k_i x n) and their costs. An edge joins a
candidate of layer i to one of layer i + 1 when every joint moves by at most ``max_step`` (rad | m
per joint; periodic joints' differences wrapped to (-pi, pi]). The path objective is ``sum`` (the
sum of the candidates' costs) or ``max`` (the largest). An optional start configuration is a layer
of its own before the first waypoint (value 0 for ``sum``, -1e300 for ``max``: it adds no cost).

Tie-break (deterministic): among paths whose objective values agree within ``TIE_RTOL`` (relative,
and 1e-12 absolute) the one with the smallest largest joint step (rad | m, over all joints and
pairs) wins; then the lowest candidate index, decided from the last waypoint backwards (at the
last layer, then at each predecessor).

The programme is forward and incremental: ``add`` processes one layer, so after any layer the
best connected path to it is known (``best``, ``path``): what a cancel returns.
"""

from typing import List, NamedTuple, Optional

import numpy as np

from .report import step_matrix

TIE_RTOL = 1e-9


class Gap(NamedTuple):
    """No edge joins the reachable candidates of layer i to any of layer i + 1: the pair with the
    smallest relative excess, its largest joint step (rad | m) and that joint's index."""

    size: float
    joint: int
    ratio: float  # size / max_step[joint] (> 1)


class _Layer(NamedTuple):
    Q: np.ndarray  # candidates (k x n)
    V: np.ndarray  # path objective of the best path ending at each candidate (inf: none)
    B: np.ndarray  # its largest joint step
    pred: np.ndarray  # index of the predecessor in the previous layer (-1: first layer)


def _ties(values, extra):
    """Index of the tie-break winner: lowest ``values`` within TIE_RTOL, then lowest ``extra``,
    then lowest index (values are finite where they count; inf never wins over finite)."""
    best = np.min(values)
    tie = values <= best + TIE_RTOL * abs(best) + 1e-12 if np.isfinite(best) else values == best
    e = np.where(tie, extra, np.inf)
    return int(np.flatnonzero(tie & (e <= np.min(e)))[0])


def _row_ties(Vm, Bm):
    """``_ties`` for every row of (Vm, Bm) at once (rows without a finite value: index 0)."""
    best = Vm.min(axis=1, keepdims=True)
    fin = np.isfinite(best)
    tie = np.where(fin, Vm <= best + TIE_RTOL * np.abs(np.where(fin, best, 0)) + 1e-12, False)
    E = np.where(tie, Bm, np.inf)
    win = tie & (E <= E.min(axis=1, keepdims=True))
    return np.argmax(win, axis=1)


class LayeredGraph:
    """The forward dynamic programme over the layers added so far."""

    def __init__(self, max_step, periodic, objective="sum", start=None):
        self.max_step = np.asarray(max_step, dtype=float)
        self.periodic = np.asarray(periodic, dtype=bool)
        self.objective = objective
        self.layers: List[_Layer] = []
        self.has_start = start is not None
        if self.has_start:
            v0 = 0.0 if objective == "sum" else -1e300  # below every cost
            q0 = np.asarray(start, dtype=float)[None]
            self.layers.append(_Layer(q0, np.array([v0]), np.zeros(1), np.array([-1])))

    def _combine(self, v_prev, c):
        return v_prev + c if self.objective == "sum" else np.maximum(v_prev, c)

    def add(self, Q, C) -> Optional[Gap]:
        """Add the next layer (candidates Q, k x n, costs C, k). Returns a Gap (and adds nothing)
        when none of Q is reachable from the previous layer."""
        Q, C = np.asarray(Q, dtype=float), np.asarray(C, dtype=float)
        if not self.layers:
            k = len(C)
            self.layers.append(_Layer(Q, C.copy(), np.zeros(k), np.full(k, -1)))
            return None
        prev = self.layers[-1]
        D = np.abs(step_matrix(Q[:, None, :], prev.Q[None, :, :], self.periodic))
        ok = np.all(D <= self.max_step * (1 + 1e-9), axis=2) & np.isfinite(prev.V)[None, :]
        if not ok.any():
            return self._gap(D, prev)
        Vm = np.where(ok, prev.V[None, :], np.inf)
        Bm = np.maximum(prev.B[None, :], D.max(axis=2))
        pred = _row_ties(Vm, Bm)
        rows = np.arange(len(C))
        V = np.where(ok.any(axis=1), self._combine(prev.V[pred], C), np.inf)
        B = np.where(ok.any(axis=1), Bm[rows, pred], np.inf)
        pred = np.where(ok.any(axis=1), pred, -1)
        self.layers.append(_Layer(Q, V, B, pred))
        return None

    def _gap(self, D, prev) -> Gap:
        R = D / self.max_step
        R[:, ~np.isfinite(prev.V), :] = np.inf
        worst = R.max(axis=2)
        b, a = np.unravel_index(int(np.argmin(worst)), worst.shape)
        j = int(np.argmax(R[b, a]))
        return Gap(float(D[b, a, j]), j, float(R[b, a, j]))

    @property
    def n_waypoints(self) -> int:
        """Waypoint layers added (the start layer not counted)."""
        return len(self.layers) - int(self.has_start)

    def best(self):
        """(index in the last layer, its path objective) of the best path to the last layer."""
        last = self.layers[-1]
        e = _ties(last.V, last.B)
        return e, float(last.V[e])

    def path(self) -> List[int]:
        """Candidate indices, one per waypoint layer, of the best path to the last layer."""
        idx = [self.best()[0]]
        for layer in self.layers[:0:-1]:
            idx.append(int(layer.pred[idx[-1]]))
        idx = idx[::-1]
        return idx[1:] if self.has_start else idx

    def candidates(self, i) -> np.ndarray:
        """The candidates of waypoint layer i."""
        return self.layers[i + int(self.has_start)].Q
