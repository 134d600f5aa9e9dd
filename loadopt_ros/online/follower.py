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

``Follower.step`` returns a ``Step``; it keeps no state between cycles that changes a step (the
session does), so the same inputs give the same step. What it keeps saves work only: the last
TCP Jacobian whose sigma_min was computed, so that the next cycle's sigma_min is bounded by
Weyl's inequality (|sigma_min(J) - sigma_min(J_ref)| <= ||J - J_ref||_F) and a singular value
decomposition is done only where the bound does not decide the floor (and, from the cycle's
held rows, the re-projection's damping); each distance constraint's values where they were last
computed, so that its rows are left out of the pose correction's scaling (and computed only for
a load step) while a Lipschitz bound shows they cannot bind it (distance_bound.py); the last
pose correction's Cholesky factor (the re-projection at rest solves the same matrix); per
session, the indices, boxes and rows that do not change per cycle. Without state: the one
null direction of full-rank held rows by one LU solve, with a lower bound of sigma_min from the
same solve (``_null_space``; the SVD where the bound does not decide), and at rest (a move of
at most LINEAR_STEP) the re-projection from the kinematics at q to first order
(``_linear_reprojection``): a cycle after a sleep costs by the calls it makes (cold caches), so
these leave whole calls out, each within 1e-12 of what it replaces (test_online_fast_cycle.py).
The load terms, e and Je at q come from one compiled call where the extension is built, and
with them, for n - 1 held rows, the LU null direction and the first pose correction with its
Cholesky factor (``_compiled_start``), and from these the at-rest first-order re-projection
(``_linear_reprojection``'s compiled branch; native_terms.py; within 1e-9 of the Python path,
test_follow_native_terms.py).
"""

import math
from typing import TYPE_CHECKING, Callable, List, NamedTuple, Optional, Tuple

import numpy as np
import pinocchio as pin

from .. import objectives
from ..arrays import ArrayLike, Floats
from ..constraints import Point, SingularityMargin, sigma_min
from ..constraints.pair_distances import PairDistances
from ..manifold import TaskManifold, quat_to_matrix

from .correction import SIGMA_DAMP, SKIP_MARGIN, Corrections, _count
from .descent import lm_step, null_direction, null_space, residual_model, step_fraction
from .distance_bound import DistanceBound
from .native_terms import CycleTerms
from .settings import FollowSettings

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..task import LoadTask

CostAt = Callable[[np.ndarray, np.ndarray], float]  # cost(q, the TCP Jacobian J at q)
LimitRows = Tuple[np.ndarray, np.ndarray, List[str], np.ndarray]  # (G, h, names, pose_rows)

ACTIVE_ITERATIONS = 3
HALVINGS = 6
ACTIVE_EPS = 1e-9  # rad | m: a limit row with less room than this blocks at once
# SIGMA_DAMP, FLOOR_BAND, SKIP_MARGIN, LINEAR_STEP: correction.py (the helpers that use them)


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


class Follower(Corrections):
    """The cycle of one follow session's task options (model, mask, bounds, weights, objective,
    zeta1, zeta2, collision, margin, obstacles, arm-angle limits: a ``LoadTask`` whose pose and
    wrench are only the first target; ``set_target`` and ``step``'s wrench replace them). The
    pose correction, limit rows and re-projection are its base ``Corrections`` (correction.py)."""

    def __init__(
        self, model: "RobotModel", task: "LoadTask", settings: Optional[FollowSettings] = None
    ) -> None:
        self.model, self.task = model, task
        self.settings = settings or FollowSettings()
        self.man = TaskManifold(model, task)
        self._terms = CycleTerms(model, self.man)  # one compiled call where it runs
        self._terms.set_held(self.man.fixed, self.settings.damping, self.settings.pose_gain)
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
        # distance constraints whose rows a cycle computes only when they may bind
        self._bounds = [
            DistanceBound(model, c) if isinstance(c, PairDistances) else None for c in self.ineq
        ]
        floor = self.settings.sigma_floor
        self.floor = SingularityMargin(model, floor) if task.zeta2 < floor else None
        self.floor_value = floor if self.floor is not None else 0.0
        self.lo, self.hi = self.man.box_lo, self.man.box_hi  # periodic joints unbounded
        self._eye = np.eye(self.n)
        # what does not change within a session, computed once (the cycle's numpy calls cost
        # more than their arithmetic at these sizes)
        f = self.man.fixed
        self._all_held = f.size == 6  # Je[f] is Je itself: no copy
        self._pos, self._rot = f[f < 3], f[f >= 3]  # held position / rotation components
        self._vdt = self.vmax * self.settings.dt  # rad | m per cycle
        self._neg_vdt = -self._vdt
        self._box_rows = np.vstack((self._eye, -self._eye))  # the velocity and position rows
        self._box_rows.flags.writeable = False  # a cycle's G may be this array itself
        self._sigma_ref: Optional[tuple] = None  # (J, sigma_min(J)) last computed (floor)
        self._held_sigma = 0.0  # sigma_min of this cycle's held rows (or a lower bound)
        # the right-hand sides of null_direction's solve: zeros, then the identity
        m = f.size
        # (Jf, lam, the Cholesky factor of Jf Jf^T + lam I) of the last pose correction solve
        self._factor: Optional[tuple] = None
        self._compiled_cycle = False  # this cycle's first steps came from the compiled call
        self._null_rhs = np.hstack((np.zeros((m, 1)), np.eye(m))) if m == self.n - 1 else None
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
        terms, e, Je = self._terms.at(q, w)  # load terms, e and Je at q (native_terms.py)
        f = man.fixed
        Jf, ef = (Je, e) if self._all_held else (Je[f], e[f])
        self.held_jacobian = Jf  # the held rows at q (the session's limiter keeps the pose)
        self._e0, self._Je0 = e, Je  # the linear re-projection's model at q
        start = self._compiled_start(Jf)
        self._compiled_cycle = start is not None
        if start is None:
            N, sig2 = self._null_space(Jf)  # n x d; sigma_min(Jf)^2 or a lower bound
            dq0 = None
        else:
            N, sig2, dq0 = start
        self._held_sigma = math.sqrt(sig2)
        room_lo, room_hi = np.minimum(self.lo - q, 0.0), np.maximum(self.hi - q, 0.0)
        dq_t = self._clamped_correction(Jf, ef, sig2, room_lo, room_hi, dq0)
        dq_full = dq_t
        point = Point(q, e, terms.J, Je, terms)
        G, h, pose_rows = self._limit_rows(q, point, room_lo, room_hi, dq_t)
        s_t = step_fraction(G[:pose_rows].dot(dq_t), h[:pose_rows])
        if s_t != 1.0:
            dq_t = s_t * dq_t
        obj = objective or self.objective
        r, R = residual_model(obj, terms, self.weights, self.tau_max, dq_t, q, q_target)
        dq_n = N.dot(lm_step(r, R, N, cfg.step_damping)) if _count(R) else np.zeros(self.n)
        step_norm = float(np.abs(dq_n).max()) if dq_n.size else 0.0
        active = ""
        if step_norm <= cfg.optimum_step:
            dq_n = np.zeros(self.n)  # at the optimum: no load step (and no line search)
            remaining = dq_full + dq_n
        else:
            remaining = dq_full + dq_n
            if self._partial:  # the rows left out for the pose correction: all of them now
                G, h, _ = self._limit_rows(q, point, room_lo, room_hi)
            room = np.maximum(h - G.dot(dq_t), 0.0)
            dq_n, active = self._limited(N, dq_n, G, room)
        q_next, dq_n, e_next = self._branch_checked(q, dq_t, dq_n, ef, f, (w, obj, q_target))
        cost = objectives.cost(self.objective, terms.G, terms.a, self.weights, self.tau_max)
        over = np.abs(terms.tau) > self.tau_max  # False where tau_max is inf
        names = self.model.joint_names
        e_p, e_r = e_next[self._pos], e_next[self._rot]
        return Step(
            q_next=q_next,
            dq=q_next - q,
            cost=float(cost),
            tau=terms.tau,
            position_error=math.sqrt(e_p.dot(e_p)),  # np.linalg.norm's formula
            rotation_error=math.sqrt(e_r.dot(e_r)),
            at_optimum=step_norm <= cfg.optimum_step or (bool(active) and not _count(dq_n)),
            active=active,
            pose_limited=s_t < 1.0,
            overloaded=tuple(names[i] for i in np.flatnonzero(over)) if _count(over) else (),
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

    def _compiled_start(self, Jf: np.ndarray) -> Optional[Tuple[np.ndarray, float, np.ndarray]]:
        """(N, sig2, dq_t) of ``_null_space`` and the first ``_pose_correction`` from the
        compiled call's held outputs (native_terms.py), where ``_null_space`` takes the LU
        direction (the same rule on the same lower bound; the damping then has no extra term,
        as the compiled solve assumes), its Cholesky factor kept for a reuse; else None."""
        held = self._terms.held
        if held is None:
            return None
        t, lower, top, dq, U = held
        if t is None or dq is None:
            return None
        margin = 1.0 + SKIP_MARGIN
        if not (lower >= SIGMA_DAMP * margin and lower >= 1e-9 * max(1.0, top) * margin):
            return None
        self._factor = (Jf, self.settings.damping, U)
        return t[:, None], lower * lower, dq

    def _null_space(self, Jf: np.ndarray) -> Tuple[np.ndarray, float]:
        """(N, sig2) as ``descent.null_space``, but for held rows of one row fewer than joints
        whose sigma_min the LU solve of ``null_direction`` bounds from below by at least
        SIGMA_DAMP (and the rank rule's threshold, with sigma_max <= ||Jf||_F), the one
        direction from that solve and sig2 that lower bound squared: what the pose correction's
        damping (then without an extra term) and ``_damping_sigma2`` need, without an SVD. Jf
        alone decides which (no state: a replayed cycle takes the same path)."""
        m = Jf.shape[0]
        if m == self.n - 1:
            assert self._null_rhs is not None  # made for this many held rows
            out = null_direction(Jf, self._null_rhs)
            if out is not None:
                t, lower = out
                margin = 1.0 + SKIP_MARGIN
                top = math.sqrt(np.vdot(Jf, Jf))
                if lower >= SIGMA_DAMP * margin and lower >= 1e-9 * max(1.0, top) * margin:
                    return t[:, None], lower * lower
        return null_space(Jf, self.n, self._eye)

    def row_name(self, k: int) -> str:
        """The name of row k of the last ``_limit_rows``."""
        n = self.n
        if k < 2 * n:
            lo, hi = self._rows_box
            by_speed = hi[k] >= self._vdt[k] if k < n else lo[k - n] <= -self._vdt[k - n]
            return self._names[0 if by_speed else 1][k]
        return next(name for first, name in reversed(self._row_names) if first <= k)

    def _limited(
        self, N: np.ndarray, dq_n: np.ndarray, G: np.ndarray, room: np.ndarray
    ) -> Tuple[np.ndarray, str]:
        """(the load step inside the rows, the name of the blocking constraint or "")."""
        if not _count(dq_n):
            return dq_n, ""
        z = N.T.dot(dq_n)
        blocked = []
        active = ""
        for _ in range(ACTIVE_ITERATIONS):
            d = N.dot(z)
            g = G.dot(d)
            grow = g > 0
            if not _count(grow):
                return d, active
            ratio = np.full(g.size, np.inf)
            ratio[grow] = room[grow] / g[grow]
            k = int(ratio.argmin())
            alpha = float(ratio[k])
            active = self.row_name(k)
            if alpha >= 1.0:
                return d, ""
            if room[k] > ACTIVE_EPS:
                return alpha * d, active
            if N.shape[1] < 2:  # the one direction is blocked at once: no step (an optimum)
                return np.zeros(self.n), active
            blocked.append(G[k].dot(N))  # an active row: slide along it
            B = np.array(blocked)
            z = z - B.T @ np.linalg.lstsq(B @ B.T, B @ z, rcond=None)[0]
            if not np.any(np.abs(z) > 1e-15):
                return np.zeros(self.n), active
        d = N.dot(z)
        g = G.dot(d)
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
        cost_args: Tuple[np.ndarray, str, Optional[np.ndarray]],
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_next, dq_n', e_next) with dq_n' halved until step 4 passes (dropped after
        HALVINGS): the branch check, and no increase of the objective at a configuration
        (``_cost_function(*cost_args)``, from the J the re-projection computed) against the
        pose correction alone (a backtracking line search: the Gauss-Newton model overshoots
        where the loads are far from zero). q_next includes the re-projection, kept inside the
        velocity box."""
        if not _count(dq_n):
            first = self._linear_reprojection(q, dq_t, f)
            if first is not None:
                return first[0], dq_n, first[1]
            q_t, e_t = self._reprojected(q, q + dq_t, f, final_jacobian=False)
            return q_t, dq_n, e_t
        tol = self.settings.branch_tolerance
        allowed = 2.0 * float(np.max(np.abs(ef), initial=0.0)) + tol
        q_t, e_t = self._reprojected(q, q + dq_t, f)
        cost_at = self._cost_function(*cost_args)
        c_t = cost_at(q_t, self._J_next)
        for _ in range(HALVINGS + 1):
            q_next, e = self._reprojected(q, q + dq_t + dq_n, f)
            lin = float(np.max(np.abs(e[f]))) if f.size else 0.0
            fits = lin <= tol or (lin <= allowed and not self._clipped)
            if fits and self._admissible(q_next, e) and cost_at(q_next, self._J_next) <= c_t:
                return q_next, dq_n, e
            dq_n = 0.5 * dq_n
        return q_t, np.zeros(self.n), e_t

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
