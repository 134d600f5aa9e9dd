"""One cycle of the follow mode: correct the pose, then step down the load along the self-motion.

At q (rad | m) with the commanded pose (p*, R*) and the wrench w (the solver's convention,
statics.py), one cycle of time dt:

1. Pose correction (damped least squares on the held rows Je_f of the task Jacobian,
   manifold.py): dq_t = -gain Je_f^T (Je_f Je_f^T + lambda I)^-1 e_f, lambda = damping +
   max(0, SIGMA_DAMP^2 - sigma_min(Je_f)^2) (more damping near a singularity).
2. Load step in the null space N of Je_f (the self-motion and the free pose components): one
   Levenberg-Marquardt step z of the objective's least-squares model (descent.py), dq_n = N z.
3. Limits as linear rows G dq <= h, all with h >= 0 at the start of the step: every joint's step
   within +-v_max dt, the joint limits minus zeta1 (a joint already outside may only move back),
   and every other constraint of the task's admissible set (constraints/: bounded free
   components, sigma_min >= zeta2, the arm angle, self-collision and obstacles with the margin;
   and sigma_min(J) >= ``sigma_floor`` for the load step when zeta2 is smaller, linearised
   within ``FLOOR_BAND`` x sigma_floor and checked exactly at the step's end: the load often
   falls towards a stretched, singular arm, where the pose correction would need large joint
   speeds) linearised, c + A dq >= min(c, 0). A joint that dq_t would push past its limit
   is held there and dq_t solved again with the other joints (``_clamped_correction``, an
   active set: a joint at its limit must not stall the pose); dq_t is then scaled into the
   rows (all but the floor: the pose correction is never traded for load); then the largest
   alpha in [0, 1] keeps dq_t + alpha dq_n inside; a row that blocks at once is an active
   constraint: z is projected onto its tangent (at most ``ACTIVE_ITERATIONS`` times) and the
   step taken along what remains.
4. Re-projection and branch check: one more damped least-squares correction of the held rows
   at q + dq (the load step's second-order drift; the joint limits by the same active set,
   kept in the velocity box), then the held pose error there must be within
   branch_tolerance, or within 2 |e_f(q)| + branch_tolerance with the correction not cut by
   the velocity box, every constraint must hold (``admissible``) and
   the objective must not be above its value after the pose correction alone (a backtracking
   line search); otherwise the load step is halved (up to ``HALVINGS`` times, then dropped).
   A step of at most v_max dt per joint whose first-order model holds stays on the
   self-motion branch it started on.

``Follower.step`` returns a ``Step``; it keeps no state between cycles (the session does), so
the same inputs give the same step.
"""

from typing import TYPE_CHECKING, Callable, List, NamedTuple, Optional, Tuple

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from .. import objectives
from ..arrays import ArrayLike, Floats
from ..constraints import Point, SingularityMargin, sigma_min
from ..manifold import TaskManifold, pose_error_jacobian, quat_to_matrix
from ..statics import load_terms
from .descent import lm_step, residual_model, spd_solve
from .settings import FollowSettings

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..task import LoadTask

CostAt = Callable[[np.ndarray, np.ndarray], float]  # cost(q, the TCP Jacobian J at q)
LimitRows = Tuple[np.ndarray, np.ndarray, List[str], np.ndarray]  # (G, h, names, pose_rows)

SIGMA_DAMP = 0.005  # sigma_min of Je_f below which the pose correction is damped more
ACTIVE_ITERATIONS = 3
HALVINGS = 6
FLOOR_BAND = 1.5  # the sigma floor's row is linearised within 1.5 x sigma_floor (checked always)
ACTIVE_EPS = 1e-9  # rad | m: a limit row with less room than this blocks at once


class Step(NamedTuple):
    """One cycle's result (rad | m, N m | N, m, rad)."""

    q_next: np.ndarray  # the command
    dq: np.ndarray  # q_next - q
    cost: float  # objective at q (objectives.py units)
    tau: np.ndarray  # loads at q
    position_error: float  # m, held position components at the command q_next
    rotation_error: float  # rad, held rotation components at the command q_next
    at_optimum: bool  # the load step (before any limit) is below settings.optimum_step
    active: str  # the constraint that limited the load step ("" if none)
    pose_limited: bool  # the pose correction was scaled down by a limit
    overloaded: tuple  # names of the joints whose |tau| exceeds the effort limit at q
    step_norm: float  # the unlimited load step's largest joint component (rad | m)
    remaining: np.ndarray  # the unlimited step (pose correction + load step, before any limit):
    # how far the cycle's equilibrium lies, to first order (rad | m; the limiter brakes on it)


class Follower:
    """The cycle of one follow session's task options (model, mask, bounds, weights, objective,
    zeta1, zeta2, collision, margin, obstacles, arm-angle limits: a ``LoadTask`` whose pose and
    wrench are only the first target; ``set_target`` and ``step``'s wrench replace them)."""

    def __init__(
        self, model: "RobotModel", task: "LoadTask", settings: Optional[FollowSettings] = None
    ) -> None:
        self.model, self.task = model, task
        self.settings = settings or FollowSettings()
        self.man = TaskManifold(model, task)
        self.n = model.nq
        self.weights = task.weights(self.n)
        self.tau_max = model.effort_limit
        self.objective = task.objective
        # the "force needs a nonzero wrench" check is per cycle here (a zero wrench: no step)
        objectives.check_objective(
            self.objective, self.weights, self.tau_max, model.joint_names, np.ones(6)
        )
        self.vmax = self.settings.joint_velocities(model)
        self.ineq = [c for c in self.man.constraints if c.bounds() is None]
        floor = self.settings.sigma_floor
        self.floor = SingularityMargin(model, floor) if task.zeta2 < floor else None
        self.floor_value = floor if self.floor is not None else 0.0
        self.lo, self.hi = self.man.box_lo, self.man.box_hi  # periodic joints unbounded
        self._eye = np.eye(self.n)
        joints = list(model.joint_names) * 2
        self._names = (
            [f"velocity limit of {j}" for j in joints],
            [f"position limit of {j} (minus zeta1)" for j in joints],
        )

    def set_target(self, position: ArrayLike, orientation_xyzw: Floats) -> None:
        """The commanded pose (m; unit quaternion x y z w), base frame."""
        man = self.man
        man.p_target = np.asarray(position, dtype=float).copy()
        man.R_target = quat_to_matrix(orientation_xyzw)
        man._RtT = np.ascontiguousarray(man.R_target.T)

    # ------------------------------------------------------------------ the cycle
    def step(
        self,
        q: ArrayLike,
        wrench: ArrayLike,
        objective: Optional[str] = None,
        q_target: Optional[np.ndarray] = None,
    ) -> Step:
        """One cycle from q (see the module docstring). ``objective`` overrides the task's
        (``"target"`` with ``q_target``: move along the self-motion towards q_target)."""
        cfg, man = self.settings, self.man
        q = np.asarray(q, dtype=float)
        w = np.asarray(wrench, dtype=float)
        terms = load_terms(self.model, q, w)
        e = man.error(terms.p, terms.R)
        Je = pose_error_jacobian(terms.R, terms.J, man.R_target)
        f = man.fixed
        Jf, ef = Je[f], e[f]
        self.held_jacobian = Jf  # the held rows at q (the session's limiter keeps the pose)
        N, sig2 = _null_space(Jf, self.n, self._eye)  # n x d; sigma_min(Jf)^2
        room_lo, room_hi = np.minimum(self.lo - q, 0.0), np.maximum(self.hi - q, 0.0)
        dq_t = self._clamped_correction(Jf, ef, sig2, room_lo, room_hi)
        dq_full = dq_t
        G, h, names, pose_rows = self._limit_rows(q, Point(q, e, terms.J, Je, terms))
        s_t = _fraction(G[pose_rows] @ dq_t, h[pose_rows])
        dq_t = s_t * dq_t
        obj = objective or self.objective
        r, R = residual_model(obj, terms, self.weights, self.tau_max, dq_t, q, q_target)
        dq_n = N @ lm_step(r, R, N, cfg.step_damping) if np.any(R) else np.zeros(self.n)
        step_norm = float(np.max(np.abs(dq_n))) if dq_n.size else 0.0
        if step_norm <= cfg.optimum_step:
            dq_n = np.zeros(self.n)  # at the optimum: no load step (and no line search)
        remaining = dq_full + dq_n
        dq_n, active = self._limited(N, dq_n, G, np.maximum(h - G @ dq_t, 0.0), names)
        cost_at = self._cost_function(w, obj, q_target)
        q_next, dq_n, e_next = self._branch_checked(q, dq_t, dq_n, ef, f, cost_at)
        cost = objectives.cost(self.objective, terms.G, terms.a, self.weights, self.tau_max)
        pos = [k for k in f if k < 3]
        rot = [k for k in f if k >= 3]
        over = np.isfinite(self.tau_max) & (np.abs(terms.tau) > self.tau_max)
        return Step(
            q_next=q_next,
            dq=q_next - q,
            cost=float(cost),
            tau=terms.tau,
            position_error=float(np.linalg.norm(e_next[pos])) if pos else 0.0,
            rotation_error=float(np.linalg.norm(e_next[rot])) if rot else 0.0,
            at_optimum=step_norm <= cfg.optimum_step or (bool(active) and not np.any(dq_n)),
            active=active,
            pose_limited=s_t < 1.0,
            overloaded=tuple(self.model.joint_names[i] for i in np.flatnonzero(over)),
            step_norm=step_norm,
            remaining=remaining,
        )

    def _cost_function(
        self, w: np.ndarray, objective: str, q_target: Optional[np.ndarray]
    ) -> CostAt:
        """cost(q, J): the objective the load step lowers (the distance to q_target for a
        switch), from the base-axes TCP Jacobian J at q and G(q)."""
        if objective == "target":
            return lambda q, J: float(np.sum((q - q_target) ** 2))
        model, name = self.model, self.objective
        pm, data = model.pin_model, model.data

        def cost(q: np.ndarray, J: np.ndarray) -> float:
            qp = q if model.plain_layout else model.to_pinocchio(q)
            G = pin.computeGeneralizedGravity(pm, data, qp)
            return objectives.cost(name, G, w.dot(J), self.weights, self.tau_max)

        return cost

    def _pose_correction(
        self, Jf: np.ndarray, ef: np.ndarray, sig2: Optional[float] = None
    ) -> np.ndarray:
        """dq_t of step 1 (rad | m); ``sig2`` the smallest eigenvalue of Jf Jf^T
        (sigma_min(Jf)^2) when the caller has it."""
        if not ef.size:
            return np.zeros(self.n)
        A = Jf.dot(Jf.T)
        if sig2 is None:
            sig2 = float(np.linalg.eigvalsh(A)[0])
        lam = self.settings.damping + max(0.0, SIGMA_DAMP**2 - max(sig2, 0.0))
        A.flat[:: ef.size + 1] += lam  # A + lam I
        x = spd_solve(A, ef)
        return -self.settings.pose_gain * (Jf.T.dot(x))

    def _clamped_correction(
        self, Jf: np.ndarray, ef: np.ndarray, sig2: float, lo: np.ndarray, hi: np.ndarray
    ) -> np.ndarray:
        """dq_t of step 1 within the joint limits (rad | m; lo <= 0 <= hi the room to them): a
        joint B the correction would push past its limit is held at the limit (dq_B the room
        left), its column dropped and the correction solved again by the other joints F for what
        remains, e_f + J_B dq_B / gain (an active set on the joint limits, at most n rounds):
        one blocked joint does not scale down the whole correction."""
        dq = self._pose_correction(Jf, ef, sig2)
        blocked = np.zeros(self.n, dtype=bool)
        gain = self.settings.pose_gain
        for _ in range(self.n):
            out = ~blocked & ((dq > hi) | (dq < lo))
            if not out.any():
                break
            blocked |= out
            free = ~blocked
            dq = np.where(blocked, np.clip(dq, lo, hi), 0.0)
            if not free.any():
                break
            rest = ef + Jf[:, blocked].dot(dq[blocked]) / gain  # the error the free joints fix
            dq[free] = self._pose_correction(Jf[:, free], rest)
        return dq

    def _limit_rows(self, q: np.ndarray, point: Point) -> LimitRows:
        """(G, h, names, pose_rows): the rows G dq <= h of step 3 (h >= 0), the name of each row
        and which rows also bound the pose correction (all but the sigma floor)."""
        vdt = self.vmax * self.settings.dt
        lo = np.maximum(-vdt, np.minimum(self.lo - q, 0.0))
        hi = np.minimum(vdt, np.maximum(self.hi - q, 0.0))
        rows, rhs = [self._eye, -self._eye], [hi, -lo]
        by_speed = np.concatenate((hi >= vdt, lo <= -vdt))  # else a position limit binds
        names = [
            self._names[0][i] if by_speed[i] else self._names[1][i] for i in range(2 * self.n)
        ]
        for c in self.ineq:
            v = np.asarray(c.value(point), dtype=float)
            A = np.asarray(c.jacobian(point), dtype=float)
            rows.append(-A)
            rhs.append(np.maximum(v, 0.0))  # c + A dq >= min(c, 0)
            names += [c.name] * v.size
        assert point.J is not None  # the cycle's point carries its Jacobian
        self._sigma = sigma_min(point.J) if self.floor is not None else np.inf

        if self._sigma < FLOOR_BAND * self.floor_value:
            fl = self.floor
            assert fl is not None  # _sigma is finite only with a floor
            sig, grad = fl._svd(point)  # sigma_min and its exact gradient in one pass
            rows.append(-grad[None, :])
            rhs.append(np.array([max(sig - fl.zeta2, 0.0)]))
            names.append(f"sigma_floor {fl.zeta2:g}")
        h = np.concatenate(rhs)
        pose_rows = np.ones(h.size, dtype=bool)
        if len(names) > h.size - 1 and names[-1].startswith("sigma_floor"):
            pose_rows[-1] = False  # the floor holds back the load step only
        return np.vstack(rows), h, names, pose_rows

    def _limited(
        self, N: np.ndarray, dq_n: np.ndarray, G: np.ndarray, room: np.ndarray, names: List[str]
    ) -> Tuple[np.ndarray, str]:
        """(the load step inside the rows, the name of the blocking constraint or "")."""
        if not np.any(dq_n):
            return dq_n, ""
        z = N.T @ dq_n
        blocked = []
        active = ""
        for _ in range(ACTIVE_ITERATIONS):
            d = N @ z
            g = G @ d
            grow = g > 0
            if not grow.any():
                return d, active
            ratio = np.full(g.size, np.inf)
            ratio[grow] = room[grow] / g[grow]
            k = int(np.argmin(ratio))
            alpha = float(ratio[k])
            active = names[k]
            if alpha >= 1.0:
                return d, ""
            if room[k] > ACTIVE_EPS:
                return alpha * d, active
            if N.shape[1] < 2:  # the one direction is blocked at once: no step (an optimum)
                return np.zeros(self.n), active
            blocked.append(G[k] @ N)  # an active row: slide along it
            B = np.array(blocked)
            z = z - B.T @ np.linalg.lstsq(B @ B.T, B @ z, rcond=None)[0]
            if not np.any(np.abs(z) > 1e-15):
                return np.zeros(self.n), active
        d = N @ z
        g = G @ d
        grow = g > 0
        alpha = min(1.0, float(np.min(room[grow] / g[grow]))) if grow.any() else 1.0
        return max(alpha, 0.0) * d, active

    def _branch_checked(
        self,
        q: np.ndarray,
        dq_t: np.ndarray,
        dq_n: np.ndarray,
        ef: np.ndarray,
        f: np.ndarray,
        cost_at: CostAt,
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_next, dq_n', e_next) with dq_n' halved until step 4 passes (dropped after
        HALVINGS): the branch check, and no increase of ``cost_at`` (the objective at a
        configuration, from the J the re-projection computed) against the pose correction
        alone (a backtracking line search: the Gauss-Newton model overshoots where the loads
        are far from zero). q_next includes the re-projection, kept inside the velocity box."""
        tol = self.settings.branch_tolerance
        allowed = 2.0 * float(np.max(np.abs(ef), initial=0.0)) + tol
        q_t, e_t = self._reprojected(q, q + dq_t, f)
        if not np.any(dq_n):
            return q_t, dq_n, e_t
        c_t = cost_at(q_t, self._J_next)
        for _ in range(HALVINGS + 1):
            q_next, e = self._reprojected(q, q + dq_t + dq_n, f)
            lin = float(np.max(np.abs(e[f]))) if f.size else 0.0
            fits = lin <= tol or (lin <= allowed and not self._clipped)
            if fits and self._admissible(q_next, e) and cost_at(q_next, self._J_next) <= c_t:
                return q_next, dq_n, e
            dq_n = 0.5 * dq_n
        return q_t, np.zeros(self.n), e_t

    def _reprojected(
        self, q: np.ndarray, q1: np.ndarray, f: np.ndarray
    ) -> Tuple[np.ndarray, np.ndarray]:
        """(q1 + c dq_c, e there): one damped least-squares correction of the held rows at q1,
        c <= 1 so that every joint stays within its velocity and position box around q."""
        e, Je, _ = self.man.error_jacobian(q1)
        self._clipped = False
        if not f.size:
            self._J_next = _
            return q1, e
        Jc = Je[f]
        sig = sigma_min(Jc) if f.size <= self.n else 0.0
        lo_p, hi_p = np.minimum(self.lo, q), np.maximum(self.hi, q)
        room = (np.minimum(lo_p - q1, 0.0), np.maximum(hi_p - q1, 0.0))
        dq_c = self._clamped_correction(Jc, e[f], sig * sig, *room)
        vdt = self.vmax * self.settings.dt
        lo, hi = np.maximum(q - vdt, lo_p), np.minimum(q + vdt, hi_p)
        c = 1.0
        up, down = dq_c > 0, dq_c < 0
        if up.any():
            c = min(c, float(np.min((hi[up] - q1[up]) / dq_c[up])))
        if down.any():
            c = min(c, float(np.min((lo[down] - q1[down]) / dq_c[down])))
        c = max(0.0, c)
        self._clipped = c < 1.0
        q2 = q1 + c * dq_c
        e2, _, J2 = self.man.error_jacobian(q2)
        self._J_next = J2
        return q2, e2

    def _admissible(self, q: np.ndarray, e: np.ndarray) -> bool:
        """Every constraint at q (the axis tolerance is the pose correction's), and the sigma
        floor unless the cycle started below it."""
        point = Point(q, e, self._J_next)
        if not all(c.admissible(point) for c in self.ineq if c.name != "axis tolerance"):
            return False
        floor = self.floor_value
        if self.floor is None or self._sigma < floor:
            return True
        return sigma_min(self._J_next) >= floor


def _null_space(Jf: np.ndarray, n: int, eye: np.ndarray) -> Tuple[np.ndarray, float]:
    """(N, sig2): an orthonormal basis N (n x d, columns) of the null space of the held rows Jf
    (m x n; the rank rule of search.problem.null_space) and sigma_min(Jf)^2 (1.0 without rows),
    from one SVD (the pose correction's damping needs the second, the load step the first)."""
    if Jf.shape[0] == 0:
        return eye, 1.0
    _, s, Vt, info = lapack.dgesdd(Jf)  # what np.linalg.svd calls, without its wrapper
    if info != 0:
        _, s, Vt = np.linalg.svd(Jf)  # LinAlgError where LAPACK did not converge
    rank = int(np.sum(s > 1e-9 * max(1.0, s[0])))
    smin = float(s[-1]) if Jf.shape[0] <= n else 0.0
    return Vt[rank:].T, smin * smin


def _fraction(g: np.ndarray, h: np.ndarray) -> float:
    """The largest s in [0, 1] with s g <= h (h >= 0)."""
    grow = g > h
    if not grow.any():
        return 1.0
    return float(max(0.0, min(1.0, np.min(h[grow] / g[grow]))))
