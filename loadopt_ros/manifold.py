"""The task manifold: the pose error, its Jacobian, the admissible set and the IK projection.

Conventions (task.py has the task's): e(q) = [p(q) - p*, log3(R(q) R*^T)] (m, rad) in base axes;
the held components (mask Psi) must satisfy |e_k| <= POSE_TOL; q is in the joint box (limits minus
zeta1, periodic joints modulo whole turns) and satisfies every constraint of
``loadopt_ros.constraints``.
"""

import math
from typing import TYPE_CHECKING, List, NamedTuple, Optional

import numpy as np
import pinocchio as pin

from scipy.linalg import lapack

from . import _native_ik, constraints, joints, rules
from .arrays import ArrayLike, Mask, Matrix, Vector
from .exceptions import InvalidTask
from .rotations import quat_to_matrix
from .task import LoadTask

if TYPE_CHECKING:
    from .model import RobotModel

_dposv = lapack.dposv
_EYE = [np.eye(m) for m in range(13)]


def _damped_steps(Je: Matrix, res: Matrix, lam: Vector) -> Matrix:
    """-Je^T (Je Je^T + lam I)^-1 res for each seed (Je: k x m x n, res: k x m, lam: k). One seed:
    LAPACK's Cholesky directly (numpy's batched solve costs several times more in call overhead
    there); least squares if numerically singular."""
    if Je.shape[0] == 1:
        J, r = Je[0], res[0]
        A = J.dot(J.T) + lam[0] * _EYE[J.shape[0]]
        x, info = _dposv(A, r)[1:]
        if info != 0:
            x = np.linalg.lstsq(A, r, rcond=None)[0]
        return -x.dot(J)[None]
    A = Je @ Je.transpose(0, 2, 1) + lam[:, None, None] * np.eye(res.shape[1])
    return -np.einsum("kmn,km->kn", Je, np.linalg.solve(A, res[..., None])[..., 0])


POSE_TOL = 1e-6  # m | rad: a held component is satisfied when |e_k| <= POSE_TOL


def pose_error(p: Vector, R: Matrix, p_target: Vector, R_target: Matrix) -> Vector:
    """Returns e = [p - p*, log3(R R*^T)] (6; m, rad), base axes."""
    e = np.empty(6)
    e[:3] = p - p_target
    e[3:] = pin.log3(R @ R_target.T)
    return e


def pose_error_jacobian(R: Matrix, J: Matrix, R_target: Matrix) -> Matrix:
    """Returns de/dq (6 x n; m | rad per rad | m) from the base-axes LOCAL_WORLD_ALIGNED Jacobian J
    (left perturbation: d(log3(R_e)) = Jlog3(R_e) R_e^T omega)."""
    Re = R @ R_target.T
    out = np.empty_like(J)
    out[:3] = J[:3]
    out[3:] = np.asarray(pin.Jlog3(Re)) @ Re.T @ J[3:]
    return out


def task_error(model: "RobotModel", task: "LoadTask", q: ArrayLike) -> Vector:
    """Returns e(q) = [p(q) - p*, log3(R(q) R*^T)] (m, rad) in base axes, all six components (apply
    the mask Psi = ``task.fixed_axes`` yourself)."""
    p, R, _ = model.kinematics(model.check_q(q))
    return pose_error(p, R, task.position, quat_to_matrix(task.orientation))


class Projection(NamedTuple):
    """One IK result: the configuration, the task error and Jacobian there, and admissibility."""

    q: Vector  # free joints (rad | m)
    e: Vector  # task error at q (6; m, rad)
    J: Matrix  # base-axes TCP Jacobian at q (6 x n)
    ok: bool  # admissible: held components within POSE_TOL and every constraint satisfied


class ErrorJacobian(NamedTuple):
    """The task error, its Jacobian and the TCP Jacobian at q (a tuple: ``e, Je, J = ...``); for
    a batch of k configurations each field has a leading k axis."""

    e: Vector  # task error (6; m, rad)
    Je: Matrix  # de/dq (6 x n)
    J: Matrix  # base-axes LOCAL_WORLD_ALIGNED TCP Jacobian (6 x n)


class TaskManifold:
    """The admissible task manifold of one (model, task): Psi e(q) = 0 (|e_k| <= POSE_TOL on the
    held components) and every constraint of ``loadopt_ros.constraints`` (joint limits minus
    zeta1, bounded free components within their tolerance, sigma_min(J) >= zeta2, ...).

    Attributes used by the search: ``fixed`` / ``bounded`` (indices of the held and of the bounded
    free components), ``lo`` / ``hi`` (limits minus zeta1), ``periodic`` (joints compared modulo
    2 pi by the single-pose search: ``multi_turn`` | ``continuous``, see ``loadopt_ros.joints``),
    ``seed_lo`` / ``seed_hi`` (the finite box IK seeds are drawn from), ``constraints``."""

    def __init__(self, model: "RobotModel", task: "LoadTask") -> None:
        task.validate(model.joint_names)
        self.model, self.task = model, task
        self.p_target = np.asarray(task.position, dtype=float)
        self.R_target = quat_to_matrix(task.orientation)
        self.fixed = np.flatnonzero(task.fixed_axes)
        self.bounded = np.flatnonzero(~task.fixed_axes & (task.axis_tolerance > 0))
        self.tol = task.axis_tolerance
        self.lo = model.lower + task.zeta1
        self.hi = model.upper - task.zeta1
        bad = rules.joints_without_range(model.lower, model.upper, task.zeta1)
        if bad.size:
            i = int(bad[0])
            raise InvalidTask(
                f"zeta1 = {task.zeta1} leaves no range for joint {model.joint_names[i]!r} "
                f"(limits [{model.lower[i]}, {model.upper[i]}])"
            )
        self.zeta2 = task.zeta2
        self._lo_in, self._hi_in = self.lo + 1e-12, self.hi - 1e-12  # "at a limit" in the IK
        self._RtT = np.ascontiguousarray(self.R_target.T)
        self._periodic_joints(model)
        # a finite box to draw IK seeds from (continuous: +-pi, unlimited prismatic: +-1 m)
        rev = np.array([t != "prismatic" for t in model.joint_types])
        span = np.where(rev, np.pi, 1.0)
        self.seed_lo = np.where(np.isfinite(self.lo), self.lo, -span)
        self.seed_hi = np.where(np.isfinite(self.hi), self.hi, span)
        self.constraints = constraints.build(self)
        self._box = next(c for c in self.constraints if isinstance(c, constraints.JointMargin))
        self._axis = next(
            (c for c in self.constraints if isinstance(c, constraints.AxisTolerance)), None
        )
        axis = self._axis
        self._native = _native_ik.kernel(  # the compiled IK; None: the Python one
            model,
            self.fixed,
            axis.rows if axis is not None else (),
            axis.tol if axis is not None else np.zeros(0),
            (self.lo, self.hi, self._lo_in, self._hi_in),
        )

    def _periodic_joints(self, model: "RobotModel") -> None:
        """Periodic joints: continuous, or revolute with a range of at least one turn (every angle
        has an admissible representative; the search treats them as continuous, results are moved
        by whole turns into the range, ``to_box``)."""
        classes = joints.classify(model.joint_types, self.lo, self.hi)
        # multi_turn: real values within [lo, hi] (a path, a step, a distance); continuous:
        # differences wrapped (joints.py). The single-pose search takes both modulo a turn.
        self.multi_turn = joints.mask(classes, joints.JointClass.MULTI_TURN)
        self.continuous = joints.mask(classes, joints.JointClass.CONTINUOUS)
        self.periodic = self.continuous | self.multi_turn
        self._turn = self.multi_turn
        self.box_lo = np.where(self.periodic, -np.inf, self.lo)
        self.box_hi = np.where(self.periodic, np.inf, self.hi)
        self._mid = np.zeros(model.nq)
        self._mid[self._turn] = 0.5 * (self.lo[self._turn] + self.hi[self._turn])

    def clamp(self, q: Vector) -> Vector:
        """Returns q (rad | m; rows or one vector) clipped to the limits minus zeta1."""
        return np.minimum(np.maximum(q, self.lo), self.hi)

    def in_box(self, q: Vector) -> bool:
        """Returns whether q (rad | m) is within the limits minus zeta1, up to whole turns of the
        periodic joints."""
        return self._box.admissible(constraints.Point(q, None, None))

    def to_box(self, q: ArrayLike, ref: Optional[Vector] = None) -> Vector:
        """Returns q (rad | m) with each periodic revolute joint moved by whole turns into its
        range: to the admissible copy closest to ``ref`` (default: the middle of the range). Same
        pose, same loads."""
        q = np.array(q, dtype=float)
        if not self._turn.any():
            return q
        two_pi = 2 * np.pi
        # Python floats (the same IEEE operations as numpy's scalars, a tenth of their cost);
        # numpy's where a value is not finite
        for i in np.flatnonzero(self._turn).tolist():
            qi, lo, hi = float(q[i]), float(self.lo[i]), float(self.hi[i])
            r = float(self._mid[i] if ref is None else ref[i])
            if not (math.isfinite(qi) and math.isfinite(r)):
                k_lo = np.ceil((lo - qi) / two_pi)
                k_hi = np.floor((hi - qi) / two_pi)
                if k_lo > k_hi:
                    continue
                q[i] += two_pi * np.clip(np.round((r - qi) / two_pi), k_lo, k_hi)
                continue
            k_lo, k_hi = math.ceil((lo - qi) / two_pi), math.floor((hi - qi) / two_pi)
            if k_lo > k_hi:
                continue
            q[i] = qi + two_pi * min(max(round((r - qi) / two_pi), k_lo), k_hi)
        return q

    def error(self, p: Vector, R: Matrix) -> Vector:
        """Returns the task error (6; m, rad) of the TCP pose (p (m), R), base axes."""
        return pose_error(p, R, self.p_target, self.R_target)

    def error_jacobian(self, q: Vector) -> ErrorJacobian:
        """Returns ``ErrorJacobian`` (e, Je, J) at q (rad | m) from one pinocchio pass (the frame
        Jacobian with the TCP placement): e the task error, Je = de/dq (6 x n), J the base-axes
        LOCAL_WORLD_ALIGNED Jacobian."""
        return self.error_and_jacobian(*self._tcp_state(q))

    def error_at(self, q: Vector) -> Vector:
        """Returns ``error_jacobian(q).e`` (6; m, rad) bit for bit, without the Jacobian's
        products."""
        p, R, _ = self._tcp_state(q)
        return np.concatenate((p - self.p_target, pin.log3(R.dot(self._RtT))))

    def _tcp_state(self, q: Vector) -> tuple[Vector, Matrix, Matrix]:
        """(p, R, J) of the TCP at q in base axes from one pinocchio pass (p and R may be views
        into ``model.data``: use them before the next pass)."""
        model = self.model
        m, d = model.pin_model, model.data
        qp = q if model.plain_layout else model.to_pinocchio(q)
        J = pin.computeFrameJacobian(m, d, qp, model.tcp_id, pin.LOCAL_WORLD_ALIGNED)
        oMf = d.oMf[model.tcp_id]
        if model.base_is_root:
            return oMf.translation, oMf.rotation, J
        Rb = model.R_base
        p = Rb.T @ (oMf.translation - model.oMb.translation)
        return p, Rb.T @ oMf.rotation, np.vstack((Rb.T @ J[:3], Rb.T @ J[3:]))

    def error_and_jacobian(self, p: Vector, R: Matrix, J: Matrix) -> ErrorJacobian:
        """Returns ``ErrorJacobian`` (e, Je, J) of the TCP pose (p (m), R) and its base-axes
        LOCAL_WORLD_ALIGNED Jacobian J (6 x n): ``error`` and ``pose_error_jacobian`` in one
        pass."""
        # ndarray.dot: a third of the call overhead of @ at these sizes
        Re = R.dot(self._RtT)
        e = np.concatenate((p - self.p_target, pin.log3(Re)))
        Je = np.concatenate((J[:3], pin.Jlog3(Re).dot(Re.T).dot(J[3:])))
        return ErrorJacobian(e, Je, J)

    def residual(self, e: Vector) -> float:
        """Returns max |Psi e| and the excess of bounded components over their tolerance (m |
        rad)."""
        r = np.abs(e[self.fixed]).max() if self.fixed.size else 0.0
        if self._axis is not None:
            r = max(r, self._axis.excess(e))
        return float(r)

    def admissible(self, q: Vector, e: Vector, J: Matrix, tol: float = POSE_TOL) -> bool:
        """Returns whether the held components are within ``tol`` and every constraint satisfied at
        q."""
        if self.fixed.size and np.abs(e[self.fixed]).max() > tol:
            return False
        point = constraints.Point(q, e, J)
        return all(c.admissible(point) for c in self.constraints)

    def admissible_many(self, Q: Matrix, E: Matrix, J: Matrix) -> Mask:
        """Returns ``admissible`` (k booleans) for the rows of Q (k x n), E (k x 6), J (k x 6 x
        n)."""
        k = Q.shape[0]
        ok = (
            np.abs(E[:, self.fixed]).max(axis=1) <= POSE_TOL
            if self.fixed.size
            else np.ones(k, bool)
        )
        for c in self.constraints:
            ok = c.admissible_many(Q, E, J, ok)
        return ok

    def project(self, q0: ArrayLike, max_iter: int = 40, tol: float = 1e-10) -> Projection:
        """Returns ``project_many``'s ``Projection`` for one seed q0 (rad | m)."""
        return self.project_many(np.asarray(q0, dtype=float)[None], max_iter, tol)[0]

    def error_jacobian_many(self, Q: Matrix, single: Optional[bool] = None) -> ErrorJacobian:
        """Returns ``error_jacobian`` for the rows of Q (k x n): E (k x 6), JE, J (k x 6 x n). One
        pinocchio call per row for the frame Jacobian and placement; log3 and Jlog3 vectorised
        (pinocchio's own for rotation errors near pi, and, with ``single``, for a batch of one
        row: the IK's one-seed case, default ``Q.shape[0] == 1``)."""
        if Q.shape[0] == 1 if single is None else single:
            e, Je, J = self.error_jacobian(Q[0])
            return ErrorJacobian(e[None], Je[None], J[None])
        model = self.model
        m, d, tcp = model.pin_model, model.data, model.tcp_id
        k = Q.shape[0]
        J = np.empty((k, 6, model.nq))
        p = np.empty((k, 3))
        R = np.empty((k, 3, 3))
        for i in range(k):
            qp = Q[i] if model.plain_layout else model.to_pinocchio(Q[i])
            J[i] = pin.computeFrameJacobian(m, d, qp, tcp, pin.LOCAL_WORLD_ALIGNED)
            oMf = d.oMf[tcp]
            p[i] = oMf.translation
            R[i] = oMf.rotation
        if not model.base_is_root:
            Rb = model.R_base
            p = (p - model.oMb.translation) @ Rb
            R = Rb.T @ R
            J = np.concatenate((Rb.T @ J[:, :3], Rb.T @ J[:, 3:]), axis=1)
        Re = R @ self._RtT
        w = np.stack(
            (Re[:, 2, 1] - Re[:, 1, 2], Re[:, 0, 2] - Re[:, 2, 0], Re[:, 1, 0] - Re[:, 0, 1]),
            axis=1,
        )
        c = np.clip((Re[:, 0, 0] + Re[:, 1, 1] + Re[:, 2, 2] - 1.0) * 0.5, -1.0, 1.0)
        th = np.arccos(c)
        sn = np.sin(th)
        small = th < 1e-4
        f = np.where(small, 0.5 + th * th / 12.0, th / (2.0 * np.where(small, 1.0, sn)))
        r = w * f[:, None]  # log3(Re)
        near_pi = th > np.pi - 1e-3
        for j in np.flatnonzero(near_pi):
            r[j] = pin.log3(Re[j])
        # Jlog3 = a I + b r r^T + [r]x / 2, a = (th/2) cot(th/2), b = (1 - a) / th^2
        h = 0.5 * th
        a = np.where(small, 1.0 - th * th / 12.0, h * np.cos(h) / np.where(small, 1.0, np.sin(h)))
        b = np.where(small, 1.0 / 12.0, (1.0 - a) / np.where(small, 1.0, th * th))
        Jl = b[:, None, None] * (r[:, :, None] * r[:, None, :])
        Jl[:, 0, 0] += a
        Jl[:, 1, 1] += a
        Jl[:, 2, 2] += a
        Jl[:, 0, 1] -= 0.5 * r[:, 2]
        Jl[:, 1, 0] += 0.5 * r[:, 2]
        Jl[:, 0, 2] += 0.5 * r[:, 1]
        Jl[:, 2, 0] -= 0.5 * r[:, 1]
        Jl[:, 1, 2] -= 0.5 * r[:, 0]
        Jl[:, 2, 1] += 0.5 * r[:, 0]
        for j in np.flatnonzero(near_pi):
            Jl[j] = pin.Jlog3(Re[j])
        E = np.concatenate((p - self.p_target, r), axis=1)
        JE = np.concatenate((J[:, :3], (Jl @ Re.transpose(0, 2, 1)) @ J[:, 3:]), axis=1)
        return ErrorJacobian(E, JE, J)

    def project_many(
        self, Q0: ArrayLike, max_iter: int = 40, tol: float = 1e-10
    ) -> List[Projection]:
        """Levenberg-Marquardt from each seed (rows of Q0, k x n) onto the manifold, clamped to the
        joint box, all seeds at once (numpy's per-call overhead dominates at these sizes). The one
        IK of the package: ``project`` is this for one seed.

        Damping lambda = 0.1 |r|^2 + 1e-9 (error-adaptive: Newton near the manifold, gradient-like
        far away); a joint at its limit whose step points outward is frozen for that step (active
        set, up to two re-solves), so that the others keep converging. A seed whose residual has
        not halved in 4 iterations is given up (another seed will do). Bounded free components are
        pulled back only while they exceed their tolerance. Returns one ``Projection`` per seed, in
        order; ``ok`` is ``admissible``. Runs compiled where ``loadopt_ros._native_ik`` says so
        (the same iteration, seed by seed; ``LOADOPT_NATIVE=0``: always in Python)."""
        Q = self.clamp(np.atleast_2d(np.asarray(Q0, dtype=float)))
        k = Q.shape[0]
        if self._native is not None:
            E, J = self._native.iterate_many(Q, max_iter, tol, self.p_target, self._RtT)
        elif k == 1:
            E, J = self._iterate_one(Q, max_iter, tol)
        else:
            E, J = self._iterate_batch(Q, max_iter, tol)
        ok = self.admissible_many(Q, E, J)
        return [Projection(Q[i], E[i], J[i], bool(ok[i])) for i in range(k)]

    def _iterate_batch(self, Q: Matrix, max_iter: int, tol: float) -> tuple[Matrix, Matrix]:
        """The LM iterations of ``project_many`` on the rows of Q (in place); (E, J) at the final
        rows. Per-seed bookkeeping (best residual, stall count) as arrays."""
        k = Q.shape[0]
        E, J = np.empty((k, 6)), np.empty((k, 6, Q.shape[1]))
        best = np.full(k, np.inf)
        stall = np.zeros(k, dtype=int)
        active = np.ones(k, dtype=bool)
        for _ in range(max_iter):
            idx = np.flatnonzero(active)
            Eb, JEb, Jb = self.error_jacobian_many(Q[idx], False)
            E[idx], J[idx] = Eb, Jb
            res, Je = self._held_rows(Eb, JEb)
            r2 = np.einsum("ij,ij->i", res, res)
            better = r2 < 0.5 * best[idx]
            best[idx] = np.where(better, r2, best[idx])
            stall[idx] = np.where(better, 0, stall[idx] + 1)
            # converged, or not converging from this seed (another seed will do)
            stop = (r2 <= tol * tol) | ((stall[idx] >= 4) & (r2 > 1e-6))
            active[idx[stop]] = False
            if stop.all():
                return E, J
            keep = ~stop
            idx = idx[keep]
            Q[idx] = self.clamp(Q[idx] + self._lm_step(Q[idx], Je[keep], res[keep], r2[keep]))
        idx = np.flatnonzero(active)  # stepped in the last iteration: evaluate once more
        E[idx], _, J[idx] = self.error_jacobian_many(Q[idx], False)
        return E, J

    def _iterate_one(self, Q: Matrix, max_iter: int, tol: float) -> tuple[Matrix, Matrix]:
        """``_iterate_batch`` for a single seed (Q: 1 x n): the same iteration and stopping rule,
        with the bookkeeping in Python floats (a third of the call overhead for one seed)."""
        best, stall = np.inf, 0
        for _ in range(max_iter):
            E, JE, J = self.error_jacobian_many(Q, True)
            res, Je = self._held_rows(E, JE)
            r2 = float(res[0].dot(res[0]))
            if r2 < 0.5 * best:
                best, stall = r2, 0
            else:
                stall += 1
            if r2 <= tol * tol or (stall >= 4 and r2 > 1e-6):
                return E, J
            Q[0] = self.clamp(Q[0] + self._lm_step(Q, Je, res, np.array([r2]))[0])
        E, _, J = self.error_jacobian_many(Q, True)
        return E, J

    def _held_rows(self, E: Matrix, JE: Matrix) -> tuple[Matrix, Matrix]:
        """The IK's residual rows (k x m) and their Jacobians (k x m x n): the held components,
        then the bounded ones (zero rows while within their tolerance)."""
        res, Je = E[:, self.fixed], JE[:, self.fixed]
        if self._axis is None:
            return res, Je
        pulled, over = self._axis.pull_back(E)
        Jb = JE[:, self._axis.rows] * over[:, :, None]
        return np.concatenate((res, pulled), axis=1), np.concatenate((Je, Jb), axis=1)

    def _lm_step(self, Q: Matrix, Je: Matrix, res: Matrix, r2: Vector) -> Matrix:
        """Damped least-squares steps (k x n) with the joint-limit active set, length <= 1."""
        lam = 0.1 * r2 + 1e-9
        dq = _damped_steps(Je, res, lam)
        at_lo, at_hi = Q <= self._lo_in, Q >= self._hi_in
        if at_lo.any() or at_hi.any():
            self._freeze_outward(dq, Je, res, lam, at_lo, at_hi)
        if dq.shape[0] == 1:
            nrm = float(dq[0].dot(dq[0]))
            if nrm > 1.0:
                dq *= 1.0 / np.sqrt(nrm)
            return dq
        nrm = np.einsum("ij,ij->i", dq, dq)
        big = nrm > 1.0
        if big.any():
            dq[big] /= np.sqrt(nrm[big])[:, None]
        return dq

    @staticmethod
    def _freeze_outward(
        dq: Matrix, Je: Matrix, res: Matrix, lam: Vector, at_lo: Mask, at_hi: Mask
    ) -> None:
        """The active set (in place on dq): freeze the joints at a limit whose step points
        outward and solve again, at most twice."""
        out = (at_lo & (dq < 0)) | (at_hi & (dq > 0))
        rows = np.flatnonzero(out.any(axis=1))
        if not rows.size:
            return
        free = ~out[rows]
        for _ in range(2):
            dqr = _damped_steps(Je[rows] * free[:, None, :], res[rows], lam[rows])
            dq[rows] = dqr
            o2 = ((at_lo[rows] & (dqr < 0)) | (at_hi[rows] & (dqr > 0))) & free
            if not o2.any():
                break
            free &= ~o2
