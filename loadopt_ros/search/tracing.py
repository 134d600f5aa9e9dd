"""Self-motion tracing: predictor-corrector continuation along the 1-D self-motion of a held pose.

A *branch* is one connected self-motion curve; ``trace_branches`` traces every manifold point that
lies on no curve traced so far. Arc length in rad | m (joint-space norm, periodic joints wrapped).

The steps of a 1-D self-motion (n - 1 held rows) run compiled where ``loadopt_ros._native`` is
built (``Problem.trace_kernel``, native/src/trace_kernel.cpp: predictor, corrector, tangent,
joint box, cost, closure, for a run of points); whether each point is admissible is decided here,
by ``TaskManifold.admissible`` as in the Python loop, which runs otherwise (LOADOPT_NATIVE=0, d >
1, another layout). Both give the same points within rounding (test/test_native_trace.py).
"""

from typing import (
    TYPE_CHECKING,
    Any,
    Callable,
    Dict,
    List,
    NamedTuple,
    Optional,
    Sequence,
    Tuple,
    cast,
)

import numpy as np
from scipy.linalg import lapack

from ..arrays import Mask, Matrix, Vector
from .problem import Problem, norm, null_space, wrapped_diff

if TYPE_CHECKING:
    from ..manifold import TaskManifold
    from .settings import SearchSettings

# what a search stage calls for every evaluated point: consider(q, cost, admissible)
Consider = Callable[[Vector, float, bool], None]

_dposv, _dgesv = lapack.dposv, lapack.dgesv


class Trace(NamedTuple):
    """A traced self-motion curve, ordered by arc length."""

    S: Vector  # signed arc length from the start point (rad | m, joint-space norm)
    Q: Matrix  # points (k x n)
    C: Vector  # cost at each point
    OK: Mask  # admissibility of each point


class Corrected(NamedTuple):
    """``correct``'s result at the final q (a tuple: ``q, e, Jf, J, ok = ...``)."""

    q: Vector  # configuration (rad | m)
    e: Vector  # task error (6; m, rad)
    Jf: Matrix  # de/dq of the held components (m x n)
    J: Matrix  # base-axes TCP Jacobian (6 x n)
    ok: bool  # the held components converged


# self-motion tracing


def min_norm_step(Jf: Matrix, r: Vector) -> Vector:
    """Returns -Jf^+ r (rad | m) for a full-row-rank Jf (normal equations; lstsq fallback near
    singularity)."""
    x, info = _dposv(Jf.dot(Jf.T), r, overwrite_a=1)[1:]
    if info != 0:
        return cast(Vector, -np.linalg.lstsq(Jf, r, rcond=None)[0])
    return -x.dot(Jf)


def correct(prob: Problem, q: Vector, iters: int = 8, tol: float = 1e-8) -> Corrected:
    """Min-norm Newton back onto the held rows; returns ``Corrected`` (q, e, Jf, J, ok) at the
    final q. Gives up early when the residual does not contract (the predictor left the basin: the
    caller halves h)."""
    fixed = prob.man.fixed
    prev = np.inf
    for _ in range(iters):
        e, Jf, J = prob.held_jacobian(q)
        r = e[fixed]
        rn = max(r.max(), -r.min())
        if rn <= tol:
            return Corrected(q, e, Jf, J, True)
        if rn > 0.5 * prev:
            return Corrected(q, e, Jf, J, False)
        prev = rn
        q = q + min_norm_step(Jf, r)
    e, Jf, J = prob.held_jacobian(q)
    return Corrected(q, e, Jf, J, bool(np.abs(e[fixed]).max() <= tol * 100))


def tangent(Jf: Matrix, t_prev: Vector, n: int) -> Optional[Vector]:
    """Returns the unit null-space direction of Jf closest to t_prev (d = 1: the curve tangent,
    oriented; dimensionless), or None where there is none."""
    m = Jf.shape[0]
    if m == n - 1:
        A = np.empty((n, n))
        A[:m] = Jf
        A[m] = t_prev
        b = np.zeros(n)
        b[m] = 1.0
        t, info = _dgesv(A, b)[2:]
        if info != 0:
            return None
    else:
        N = null_space(Jf, n)
        if N.shape[0] == 0:
            return None
        t = N.T @ (N @ t_prev)
    nt = norm(t)
    if not np.isfinite(nt) or nt < 1e-9:
        return None
    return t / nt


def trace_self_motion(
    prob: Problem,
    q0: Vector,
    step: float,
    max_steps: int,
    direction: Optional[Vector] = None,
    fine: Optional[float] = None,
    compiled: bool = True,
) -> Trace:
    """Trace the self-motion through q0 in both directions.

    ``fine`` (rad, optional): a step from an admissible to an inadmissible point is redone at
    ``fine``, and after an inadmissible point the step is at most ``fine`` until the next
    admissible one (collision on: the transitions and the short admissible pieces inside
    colliding stretches are sampled at ``fine``, free stretches at ``step``). ``compiled``:
    False keeps the Python loop even where the compiled steps are available.

    Predictor: a step h along the unit null-space tangent (for d > 1 the projection of the previous
    tangent, i.e. a smoothly continued direction). Corrector: min-norm Newton onto the held rows.
    Stops at a joint limit, when the curve closes, after ``max_steps`` per direction, or when the
    budget runs out. Returns a ``Trace`` (s, Q, C, ok): signed arc length (rad), points, costs and
    admissibility, ordered by s."""
    n = prob.n
    e, Jf, J = prob.held_jacobian(q0)
    N = null_space(Jf, n)
    c0, _, _, ok0 = prob.evaluate(q0)
    if N.shape[0] == 0:
        return Trace(np.zeros(1), np.array([q0]), np.array([c0]), np.array([ok0]))
    t0 = N[0] if direction is None else N.T @ (N @ direction)
    t0 = t0 / np.linalg.norm(t0)
    kern = prob.trace_kernel() if compiled and N.shape[0] == 1 else None
    pts: Dict[int, List[_Point]] = {1: [], -1: []}
    for sign in (1, -1):
        start = _State(q0.copy(), sign * t0, None, 0.0, step, ok0)
        if kern is None:
            closed = _direction(prob, q0, start, sign, step, max_steps, fine, pts[sign])
        else:
            closed = _direction_native(
                prob, kern, q0, start, sign, step, max_steps, fine, pts[sign]
            )
        if closed:
            break
    seq = pts[-1][::-1] + [(0.0, q0.copy(), c0, ok0)] + pts[1]
    S = np.array([p[0] for p in seq])
    Q = np.array([p[1] for p in seq])
    C = np.array([p[2] for p in seq])
    OK = np.array([p[3] for p in seq])
    return Trace(S, Q, C, OK)


_Point = Tuple[float, Vector, float, bool]  # (s, q, cost, admissible) of a traced point


class _State(NamedTuple):
    """The loop state of one traced direction: at q (on the curve) with unit tangent t."""

    q: Vector  # rad | m
    t: Vector  # unit tangent
    kappa: Optional[Vector]  # curvature estimate dt/ds (None: none yet)
    s: float  # signed arc length (rad | m)
    h: float  # the next step (rad | m)
    ok_prev: bool  # the last point was admissible


def _direction(
    prob: Problem,
    q0: Vector,
    st: _State,
    sign: int,
    step: float,
    max_steps: int,
    fine: Optional[float],
    out: List[_Point],
) -> bool:
    """The Python loop of one direction of ``trace_self_motion`` from ``st``; appends the points
    to ``out``; returns whether the curve closed."""
    man, n = prob.man, prob.n
    q, t, kappa, s, h, ok_prev = st
    for _ in range(max_steps):
        prob.check_time()
        qp = q + h * t if kappa is None else q + h * t + (0.5 * h * h) * kappa
        qn, e, Jfn, Jn, okc = correct(prob, qp)
        tn = tangent(Jfn, t, n) if okc else None
        if tn is None or np.dot(tn, t) < 0.5:
            if h > step / 16:
                h *= 0.5
                continue
            break
        if not man.in_box(qn):
            break
        c, ok = prob.cost_at(qn, e, Jn)
        if fine is not None and ok_prev and not ok and h > fine:
            h = fine  # admissible -> inadmissible: cross again at the fine step
            continue
        ds = norm(wrapped_diff(man, qn, q))
        s += sign * ds
        if ds > 1e-12:
            kappa = (tn - t) / ds
        q, t = qn, tn
        out.append((s, q.copy(), c, ok))
        ok_prev = ok
        h = min(step if ok or fine is None else min(step, fine), 1.5 * h)
        if abs(s) > 3 * step and norm(wrapped_diff(man, q, q0)) < 0.75 * step:
            return True
    return False


_RUN_POINTS = 12  # points per compiled run: those past the first wrong guess are recomputed
_END_POINTS, _END_CLOSED = 0, 3  # the compiled run's ends (native/src/trace_kernel.hpp RunEnd)


def _direction_native(
    prob: Problem,
    kern: Any,
    q0: Vector,
    st: _State,
    sign: int,
    step: float,
    max_steps: int,
    fine: Optional[float],
    out: List[_Point],
) -> bool:
    """``_direction`` with the steps compiled (``Problem.trace_kernel``): the same points within
    rounding. Each run takes every point as admissible as the one before; the points are checked
    here in order (``TaskManifold.admissible``, counted and recorded as ``Problem.cost_at``
    does), and the run restarts after the first one where that was wrong: from the point before
    it at the fine step (``fine``'s rule), or from it. Returns whether the curve closed."""
    man, left = prob.man, max_steps
    zero = np.zeros(prob.n)
    while left > 0:
        prob.check_time()
        cap = prob.max_evaluations
        k = _RUN_POINTS
        if prob.cap_armed and cap is not None:
            k = max(1, min(k, cap - prob.evaluations))
        run = kern.run(
            st.q, st.t, zero if st.kappa is None else st.kappa, st.kappa is not None, st.s,
            st.h, st.ok_prev, q0, float(sign), step, -1.0 if fine is None else fine, left, k,
            man.p_target, man.R_target.T,
        )  # fmt: skip
        used, st, closed, more = _take_run(prob, run, st, step, fine, out)
        left -= used
        if closed or not more:
            return closed
    return False


def _take_run(
    prob: Problem,
    run: Tuple[Any, ...],
    st: _State,
    step: float,
    fine: Optional[float],
    out: List[_Point],
) -> Tuple[int, _State, bool, bool]:
    """The points of one compiled run checked in order: returns (loop iterations used, the state
    to go on from, closed, whether to go on)."""
    end, Q, T, K, HK, S, H, IT, E, J, C = run
    man = prob.man
    for i in range(len(C)):
        ok = man.admissible(Q[i], E[i], J[i])
        prob.evaluations += 1
        c = float(C[i])
        if ok:
            prob.record(Q[i], c)
        if ok != st.ok_prev and fine is not None and st.ok_prev and H[i] > fine:
            if i > 0:  # admissible -> inadmissible: cross again at the fine step
                st = _State(Q[i - 1], T[i - 1], K[i - 1] if HK[i - 1] else None, S[i - 1], 0, True)
            return int(IT[i]), st._replace(h=fine), False, True
        out.append((float(S[i]), Q[i].copy(), c, ok))
        if ok != st.ok_prev or i == len(C) - 1:
            h = min(step if ok or fine is None else min(step, fine), 1.5 * H[i])
            nxt = _State(Q[i], T[i], K[i] if HK[i] else None, float(S[i]), h, ok)
            closed = i == len(C) - 1 and end == _END_CLOSED
            return int(IT[i]), nxt, closed, not closed and (ok != st.ok_prev or end == _END_POINTS)
    return 0, st, False, False  # no point: the direction ended


def on_curves(man: "TaskManifold", q: Vector, curves: Sequence[Matrix], radius: float) -> bool:
    """Returns whether q lies within ``radius`` (rad | m) of a point of one of ``curves``."""
    for Q in curves:
        d = wrapped_diff(man, Q, q)
        if np.min(np.einsum("ij,ij->i", d, d)) < radius * radius:
            return True
    return False


def curve_minima(S: Vector, C: Vector, OK: Mask) -> List[int]:
    """Returns the indices of admissible discrete local minima along a traced curve, best first.
    The curve splits into its admissible pieces: an inadmissible neighbour counts as +inf (a
    piece's minimum may lie at its end, next to a collision)."""
    idx = []
    m = len(C)
    for i in range(m):
        if not OK[i]:
            continue
        left = C[i - 1] if i > 0 and OK[i - 1] else np.inf
        right = C[i + 1] if i < m - 1 and OK[i + 1] else np.inf
        if C[i] <= left and C[i] <= right:
            idx.append(i)
    return sorted(idx, key=lambda i: C[i])


def trace_branches(
    prob: Problem,
    curves: List[Trace],
    points: Sequence[Vector],
    cfg: "SearchSettings",
    consider: Consider,
    compiled: bool = True,
) -> None:
    """Returns None; the branches of a 1-D self-motion: each manifold point of ``points`` off every
    traced curve is a new branch, traced at once and appended to ``curves`` (``compiled``: as
    ``trace_self_motion``'s)."""
    for x in points:
        prob.check_time()
        if on_curves(prob.man, x, [c.Q for c in curves], 1.5 * cfg.trace_step):
            continue
        curves.append(
            trace_self_motion(
                prob,
                x,
                cfg.trace_step,
                cfg.max_trace_steps,
                fine=cfg.colliding_step,
                compiled=compiled,
            )
        )
        for qq, cc, oo in zip(curves[-1].Q, curves[-1].C, curves[-1].OK):
            consider(qq, cc, oo)
