"""The follow cycle's pose correction, limit rows and re-projection (``Follower``'s helpers).

``Corrections`` is the part of ``follower.Follower`` (its base class) that corrects the held pose
rows and bounds a step: the damped least-squares pose correction with the joint limits as an
active set (``_pose_correction``, ``_clamped_correction``), the linear limit rows G dq <= h of a
cycle (``_limit_rows``, with the sigma floor's row ``_floor_sigma``), and the re-projection at the
step's end inside the velocity and position box (``_reprojected``, ``_linear_reprojection``,
``_boxed_correction``, ``_damping_sigma2``). follower.py's docstring gives the cycle these serve
and the state they keep; the attributes below are set by ``Follower.__init__`` and its cycle.
"""

import math
from typing import TYPE_CHECKING, List, Optional, Tuple

import numpy as np
from scipy.linalg import lapack

from ..constraints import Point, SingularityMargin, sigma_min
from ..manifold import TaskManifold

from .descent import spd_solve_factor
from .distance_bound import DistanceBound
from .native_terms import CycleTerms
from .settings import FollowSettings

if TYPE_CHECKING:
    from ..constraints import Constraint

SIGMA_DAMP = 0.005  # sigma_min of Je_f below which the pose correction is damped more
_count = np.count_nonzero  # "any" of a small array, a fifth of ndarray.any's cost
FLOOR_BAND = 1.5  # the sigma floor's row is linearised within 1.5 x sigma_floor (checked always)
SKIP_MARGIN = 1e-9  # relative and absolute margin of a singular value bound over rounding
# rad | m: a re-projection whose whole move from q (pose correction and its own) stays within
# this per joint is computed from the kinematics at q to first order (``_linear_reprojection``)
LINEAR_STEP = 1e-7


class Corrections:
    """The pose correction, the limit rows and the re-projection of one follow session's cycle
    (the base of ``follower.Follower``, which sets every attribute named here)."""

    settings: FollowSettings
    man: TaskManifold
    n: int
    lo: np.ndarray  # rad | m, the joint box (periodic joints unbounded)
    hi: np.ndarray
    ineq: List["Constraint"]  # the inequality constraints of the task's admissible set
    _bounds: List[Optional[DistanceBound]]  # per constraint of ineq (distance constraints)
    floor: Optional[SingularityMargin]
    floor_value: float
    _all_held: bool
    _vdt: np.ndarray  # rad | m per cycle
    _neg_vdt: np.ndarray
    _box_rows: np.ndarray
    _factor: Optional[tuple]  # (Jf, lam, the Cholesky factor) of the last pose correction solve
    _sigma_ref: Optional[tuple]  # (J, sigma_min(J)) last computed (floor)
    held_jacobian: np.ndarray  # the cycle's held rows at q
    _held_sigma: float  # sigma_min of held_jacobian (or a lower bound)
    _e0: np.ndarray  # the error and its Jacobian at the cycle's q (the linear re-projection)
    _Je0: np.ndarray
    # set by the cycle: the last limit rows' box, names and partiality, the floor's sigma_min,
    # the last re-projection's clipping and TCP Jacobian
    _rows_box: Tuple[np.ndarray, np.ndarray]
    _row_names: List[Tuple[int, str]]
    _partial: bool
    _sigma: float
    _clipped: bool
    _J_next: np.ndarray
    _compiled_cycle: bool  # this cycle's null direction and pose correction were compiled
    _terms: CycleTerms  # the compiled call (native_terms.py)

    def _pose_correction(
        self, Jf: np.ndarray, ef: np.ndarray, sig2: Optional[float] = None
    ) -> np.ndarray:
        """dq_t of step 1 (rad | m); ``sig2`` the smallest eigenvalue of Jf Jf^T
        (sigma_min(Jf)^2) when the caller has it."""
        if not ef.size:
            return np.zeros(self.n)
        gain = self.settings.pose_gain
        if sig2 is not None:
            extra = SIGMA_DAMP**2 - (sig2 if sig2 > 0.0 else 0.0)
            lam = self.settings.damping + (extra if extra > 0.0 else 0.0)
            last = self._factor
            if last is not None and last[0] is Jf and last[1] == lam:
                # the same Jf Jf^T + lam I as the last solve: its Cholesky factor again
                # (dposv is dpotrf then dpotrs: the same bits)
                x, info = lapack.dpotrs(last[2], ef)
                if info == 0:
                    return -gain * (Jf.T.dot(x))
        A = Jf.dot(Jf.T)
        if sig2 is None:
            sig2 = float(np.linalg.eigvalsh(A)[0])
        extra = SIGMA_DAMP**2 - (sig2 if sig2 > 0.0 else 0.0)
        lam = self.settings.damping + (extra if extra > 0.0 else 0.0)
        A.flat[:: ef.size + 1] += lam  # A + lam I
        x, factor = spd_solve_factor(A, ef)
        self._factor = None if factor is None else (Jf, lam, factor)
        return -gain * (Jf.T.dot(x))

    def _clamped_correction(
        self,
        Jf: np.ndarray,
        ef: np.ndarray,
        sig2: float,
        lo: np.ndarray,
        hi: np.ndarray,
        dq0: Optional[np.ndarray] = None,
    ) -> np.ndarray:
        """dq_t of step 1 within the joint limits (rad | m; lo <= 0 <= hi the room to them): a
        joint B the correction would push past its limit is held at the limit (dq_B the room
        left), its column dropped and the correction solved again by the other joints F for what
        remains, e_f + J_B dq_B / gain (an active set on the joint limits, at most n rounds):
        one blocked joint does not scale down the whole correction. ``dq0``: the first
        ``_pose_correction(Jf, ef, sig2)`` where the caller has it (the compiled call's)."""
        dq = self._pose_correction(Jf, ef, sig2) if dq0 is None else dq0
        if not _count((dq > hi) | (dq < lo)):
            return dq  # the usual case: no joint pushed past its limit
        blocked = np.zeros(self.n, dtype=bool)
        gain = self.settings.pose_gain
        for _ in range(self.n):
            out = ~blocked & ((dq > hi) | (dq < lo))
            if not _count(out):
                break
            blocked |= out
            free = ~blocked
            dq = np.where(blocked, np.clip(dq, lo, hi), 0.0)
            if not _count(free):
                break
            rest = ef + Jf[:, blocked].dot(dq[blocked]) / gain  # the error the free joints fix
            dq[free] = self._pose_correction(Jf[:, free], rest)
        return dq

    def _limit_rows(
        self,
        q: np.ndarray,
        point: Point,
        room_lo: np.ndarray,
        room_hi: np.ndarray,
        dq_t: Optional[np.ndarray] = None,
    ) -> Tuple[np.ndarray, np.ndarray, int]:
        """(G, h, pose_rows): the rows G dq <= h of step 3 (h >= 0); the first ``pose_rows``
        also bound the pose correction (all but the sigma floor). ``room_lo`` <= 0 <= ``room_hi``:
        the room to the joint limits (rad | m). ``row_name(k)`` names row k afterwards. With
        ``dq_t``: a distance constraint that cannot bind dq_t (distance_bound.py) is left out
        (``_partial`` says so; only the pose correction's scaling may use such rows)."""
        vdt = self._vdt
        lo = np.maximum(self._neg_vdt, room_lo)
        hi = np.minimum(vdt, room_hi)
        self._rows_box = (lo, hi)
        rows, rhs = [self._box_rows], [hi, -lo]
        self._row_names = []  # (first row, name) of each constraint after the joint boxes
        k = 2 * self.n
        self._partial = False
        for c, bound in zip(self.ineq, self._bounds):
            if bound is not None and dq_t is not None and bound.cannot_bind(q, dq_t):
                self._partial = True
                continue
            v, A = c.value(point), c.jacobian(point)  # arrays (the Constraint contract)
            assert v is not None and A is not None
            if bound is not None:
                bound.remember(q, v)
            rows.append(-A)
            rhs.append(np.maximum(v, 0.0))  # c + A dq >= min(c, 0)
            self._row_names.append((k, c.name))
            k += v.size
        assert point.J is not None  # the cycle's point carries its Jacobian
        self._sigma = self._floor_sigma(point.J) if self.floor is not None else np.inf
        pose_rows = k
        if self._sigma < FLOOR_BAND * self.floor_value:
            fl = self.floor
            assert fl is not None  # _sigma is finite only with a floor
            sig, grad = fl._svd(point)  # sigma_min and its exact gradient in one pass
            rows.append(-grad[None, :])
            rhs.append(np.array([max(sig - fl.zeta2, 0.0)]))
            self._row_names.append((k, f"sigma_floor {fl.zeta2:g}"))
        G = rows[0] if len(rows) == 1 else np.concatenate(rows)  # the boxes alone: no copy
        return G, np.concatenate(rhs), pose_rows

    def _floor_sigma(self, J: np.ndarray) -> float:
        """sigma_min(J), or a lower bound of it that is at least FLOOR_BAND x sigma_floor (then
        neither the floor row nor the floor check at the step's end is needed, which is all
        that the value decides): by Weyl's inequality sigma_min moves by at most ||dJ||_F from
        the last J whose sigma_min was computed (SKIP_MARGIN above the rounding)."""
        ref = self._sigma_ref
        if ref is not None:
            D = J - ref[0]
            lower = ref[1] - math.sqrt(np.vdot(D, D))
            if lower >= FLOOR_BAND * self.floor_value * (1.0 + SKIP_MARGIN) + SKIP_MARGIN:
                return lower
        sig = sigma_min(J)
        self._sigma_ref = (J, sig)
        return sig

    def _damping_sigma2(self, Jc: np.ndarray) -> float:
        """sigma_min(Jc)^2 for the pose correction's damping of the held rows Jc, or SIGMA_DAMP^2
        when Weyl's inequality from this cycle's held rows (``held_jacobian``, whose sigma_min
        or a lower bound of it the null space gave) shows sigma_min(Jc) >= SIGMA_DAMP: the
        damping is then the same (no extra term), without a singular value decomposition."""
        D = Jc - self.held_jacobian
        if self._held_sigma - math.sqrt(np.vdot(D, D)) >= SIGMA_DAMP * (1.0 + SKIP_MARGIN):
            return SIGMA_DAMP**2
        sig = sigma_min(Jc) if Jc.shape[0] <= self.n else 0.0
        return sig * sig

    def _reprojected(
        self, q: np.ndarray, q1: np.ndarray, f: np.ndarray, final_jacobian: bool = True
    ) -> Tuple[np.ndarray, np.ndarray]:
        """(q1 + c dq_c, e there): one damped least-squares correction of the held rows at q1,
        c <= 1 so that every joint stays within its velocity and position box around q.
        ``final_jacobian`` False: the TCP Jacobian at the result is not needed (``_J_next`` is
        left as it was), only the error there."""
        man = self.man
        e, Je, J1 = man.error_jacobian(q1)
        self._clipped = False
        if not f.size:
            self._J_next = J1
            return q1, e
        Jc, ec = (Je, e) if self._all_held else (Je[f], e[f])
        q2 = self._boxed_correction(q, q1, Jc, ec)
        if not final_jacobian:
            return q2, man.error_at(q2)
        e2, _, J2 = man.error_jacobian(q2)
        self._J_next = J2
        return q2, e2

    def _linear_reprojection(
        self, q: np.ndarray, dq_t: np.ndarray, f: np.ndarray
    ) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        """``_reprojected(q, q + dq_t, f, final_jacobian=False)`` from the error and its
        Jacobian at q (``_e0``, ``_Je0``) to first order, without a kinematics pass, where the
        whole move from q stays within LINEAR_STEP per joint (None elsewhere, and without held
        rows): e(q + d) = e + Je d + O(|d|^2), and the remainder is at most about n^2
        LINEAR_STEP^2 (1 + the arm's reach) (second derivatives of the pose of a chain of
        revolute and prismatic joints), 1e-12 for 7 joints and a 1 m reach."""
        if not f.size:
            return None
        if self._compiled_cycle and self._held_sigma >= SIGMA_DAMP * (1.0 + SKIP_MARGIN):
            # the compiled call's (native_terms.py): the same steps from its e, Je and factor
            native = self._terms.native
            assert native is not None  # _compiled_cycle: this cycle's held outputs came from it
            out = native.linear_reprojection(q, dq_t, self.lo, self.hi, self._vdt, LINEAR_STEP)
            if out is not None:  # None: a joint pushed past its limit (the active set below)
                if not out[0]:
                    return None
                self._clipped = out[3]
                return out[1], out[2]
        if _count(np.abs(dq_t) > LINEAR_STEP):
            return None
        e, Je = self._e0, self._Je0
        e1 = e + Je.dot(dq_t)
        Jc, ec = (Je, e1) if self._all_held else (Je[f], e1[f])
        self._clipped = False
        q1 = q + dq_t
        q2 = self._boxed_correction(q, q1, Jc, ec)
        d = q2 - q
        if _count(np.abs(d) > LINEAR_STEP):
            return None
        return q2, e + Je.dot(d)

    def _boxed_correction(
        self, q: np.ndarray, q1: np.ndarray, Jc: np.ndarray, ec: np.ndarray
    ) -> np.ndarray:
        """q1 + c dq_c: the damped least-squares correction dq_c of the held rows (Jc, ec) at q1,
        c <= 1 so that every joint stays within its velocity and position box around q
        (``_clipped`` says whether c < 1)."""
        lo_p, hi_p = np.minimum(self.lo, q), np.maximum(self.hi, q)
        room = (np.minimum(lo_p - q1, 0.0), np.maximum(hi_p - q1, 0.0))
        dq_c = self._clamped_correction(Jc, ec, self._damping_sigma2(Jc), *room)
        vdt = self._vdt
        lo, hi = np.maximum(q - vdt, lo_p), np.minimum(q + vdt, hi_p)
        c = 1.0
        up, down = dq_c > 0, dq_c < 0
        if _count(up):
            c_up = float(((hi[up] - q1[up]) / dq_c[up]).min())
            c = c_up if c_up < c else c
        if _count(down):
            c_down = float(((lo[down] - q1[down]) / dq_c[down]).min())
            c = c_down if c_down < c else c
        c = c if c > 0.0 else 0.0
        self._clipped = c < 1.0
        return q1 + c * dq_c
