"""The task manifold: the pose error, its Jacobian, the admissible set and the IK projection.

Conventions (task.py has the task's): e(q) = [p(q) - p*, log3(R(q) R*^T)] (m, rad) in base axes;
the held components (mask Psi) must satisfy |e_k| <= POSE_TOL; q is in the joint box (limits minus
zeta1, periodic joints modulo whole turns) and satisfies every constraint of
``loadopt_ros.constraints``.
"""

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from .exceptions import InvalidTask
from .task import LoadTask

_dgesdd = lapack.dgesdd
_dposv = lapack.dposv


def _spd_solve(A, b):
    """x = A^-1 b for a small symmetric positive definite A (LAPACK directly: numpy's solve costs
    ~10x more in call overhead at these sizes); least squares when A is numerically singular."""
    x, info = _dposv(A, b)[1:]
    if info != 0:
        return np.linalg.lstsq(A, b, rcond=None)[0]
    return x


POSE_TOL = 1e-6  # m | rad: a held component is satisfied when |e_k| <= POSE_TOL


def quat_to_matrix(quat_xyzw) -> np.ndarray:
    x, y, z, w = quat_xyzw
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _log3(R) -> np.ndarray:
    import pinocchio as pin

    return np.asarray(pin.log3(R))


def _jlog3(R) -> np.ndarray:
    import pinocchio as pin

    return np.asarray(pin.Jlog3(R))


def pose_error(p, R, p_target, R_target) -> np.ndarray:
    """e = [p - p*, log3(R R*^T)] (m, rad), base axes."""
    e = np.empty(6)
    e[:3] = p - p_target
    e[3:] = _log3(R @ R_target.T)
    return e


def pose_error_jacobian(R, J, R_target) -> np.ndarray:
    """de/dq (6 x n) from the base-axes LOCAL_WORLD_ALIGNED Jacobian J (left perturbation:
    d(log3(R_e)) = Jlog3(R_e) R_e^T omega)."""
    Re = R @ R_target.T
    out = np.empty_like(J)
    out[:3] = J[:3]
    out[3:] = _jlog3(Re) @ Re.T @ J[3:]
    return out


def task_error(model, task: "LoadTask", q) -> np.ndarray:
    """e(q) = [p(q) - p*, log3(R(q) R*^T)] (m, rad) in base axes, all six components (apply the
    mask Psi = ``task.fixed_axes`` yourself)."""
    p, R, _ = model.kinematics(model.check_q(q))
    return pose_error(p, R, task.position, quat_to_matrix(task.orientation))


class TaskManifold:
    """The admissible task manifold of one (model, task): Psi e(q) = 0, |e_k| <= tol_k on bounded
    free components, q in [lower + zeta1, upper - zeta1], sigma_min(J) >= zeta2."""

    def __init__(self, model, task: "LoadTask"):
        task.validate(model.joint_names)
        self.model, self.task = model, task
        self.p_target = np.asarray(task.position, dtype=float)
        self.R_target = quat_to_matrix(task.orientation)
        self.fixed = np.flatnonzero(task.fixed_axes)
        self.bounded = np.flatnonzero(~task.fixed_axes & (task.axis_tolerance > 0))
        self.tol = task.axis_tolerance
        self.lo = model.lower + task.zeta1
        self.hi = model.upper - task.zeta1
        bad = np.flatnonzero(self.lo > self.hi)
        if bad.size:
            i = int(bad[0])
            raise InvalidTask(
                f"zeta1 = {task.zeta1} leaves no range for joint {model.joint_names[i]!r} "
                f"(limits [{model.lower[i]}, {model.upper[i]}])"
            )
        self.zeta2 = task.zeta2
        self._RtT = np.ascontiguousarray(self.R_target.T)
        self._eye = [np.eye(k) for k in range(7)]
        # periodic joints: continuous, or revolute with a range of at least one turn (every angle
        # has
        # an admissible representative; the search treats them as continuous, results are moved by
        # whole turns into the range, ``to_box``)
        revolute = np.array([t == "revolute" for t in model.joint_types], dtype=bool)
        self.periodic = model.continuous | (revolute & (self.hi - self.lo >= 2 * np.pi))
        self._turn = revolute & self.periodic
        self._box_lo = np.where(self.periodic, -np.inf, self.lo)
        self._box_hi = np.where(self.periodic, np.inf, self.hi)
        self._mid = np.zeros(model.nq)
        self._mid[self._turn] = 0.5 * (self.lo[self._turn] + self.hi[self._turn])
        # a finite box to draw IK seeds from (continuous: +-pi, unlimited prismatic: +-1 m)
        rev = np.array([t != "prismatic" for t in model.joint_types])
        span = np.where(rev, np.pi, 1.0)
        self.seed_lo = np.where(np.isfinite(self.lo), self.lo, -span)
        self.seed_hi = np.where(np.isfinite(self.hi), self.hi, span)

    def clamp(self, q):
        return np.minimum(np.maximum(q, self.lo), self.hi)

    def in_box(self, q, slack=1e-9) -> bool:
        """q within the limits minus zeta1, up to whole turns of the periodic joints."""
        # max() of a difference: a fraction of the cost of np.all on these short vectors
        return bool((self._box_lo - q).max() <= slack and (q - self._box_hi).max() <= slack)

    def to_box(self, q, ref=None) -> np.ndarray:
        """q with each periodic revolute joint moved by whole turns into its range: to the
        admissible
        copy closest to ``ref`` (default: the middle of the range). Same pose, same loads."""
        q = np.array(q, dtype=float)
        if not self._turn.any():
            return q
        two_pi = 2 * np.pi
        for i in np.flatnonzero(self._turn):
            r = self._mid[i] if ref is None else ref[i]
            k_lo = np.ceil((self.lo[i] - q[i]) / two_pi)
            k_hi = np.floor((self.hi[i] - q[i]) / two_pi)
            if k_lo > k_hi:
                continue
            k = np.clip(np.round((r - q[i]) / two_pi), k_lo, k_hi)
            q[i] += two_pi * k
        return q

    def error(self, p, R) -> np.ndarray:
        return pose_error(p, R, self.p_target, self.R_target)

    def error_jacobian(self, q):
        """(e, Je, J) at q from one pinocchio pass (the frame Jacobian with the TCP placement):
        e the task error, Je = de/dq (6 x n), J the base-axes LOCAL_WORLD_ALIGNED Jacobian."""
        model = self.model
        m, d = model.pin_model, model.data
        qp = q if model.plain_layout else model.to_pinocchio(q)
        J = pin.computeFrameJacobian(m, d, qp, model.tcp_id, pin.LOCAL_WORLD_ALIGNED)
        oMf = d.oMf[model.tcp_id]
        if model.base_is_root:
            p, R = oMf.translation, oMf.rotation
        else:
            Rb = model.R_base
            p = Rb.T @ (oMf.translation - model.oMb.translation)
            R = Rb.T @ oMf.rotation
            J = np.vstack((Rb.T @ J[:3], Rb.T @ J[3:]))
        # ndarray.dot: a third of the call overhead of @ at these sizes
        Re = R.dot(self._RtT)
        e = np.concatenate((p - self.p_target, pin.log3(Re)))
        Je = np.concatenate((J[:3], pin.Jlog3(Re).dot(Re.T).dot(J[3:])))
        return e, Je, J

    def residual(self, e) -> float:
        """max |Psi e| and the excess of bounded components over their tolerance (m | rad)."""
        r = np.abs(e[self.fixed]).max() if self.fixed.size else 0.0
        if self.bounded.size:
            r = max(r, float(np.max(np.abs(e[self.bounded]) - self.tol[self.bounded])))
        return float(r)

    def sigma_min(self, J) -> float:
        if J.shape[1] < 1:
            return 0.0
        return float(_dgesdd(J, compute_uv=0)[1][-1])

    def admissible(self, q, e, J, tol=POSE_TOL) -> bool:
        if not self.in_box(q):
            return False
        if self.residual(e) > tol:
            return False
        return self.zeta2 <= 0 or self.sigma_min(J) >= self.zeta2

    def project(self, q0, max_iter=40, tol=1e-10):
        """Levenberg-Marquardt from q0 onto the manifold, clamped to the joint box.

        Damping lambda = 0.1 |r|^2 + 1e-9 (error-adaptive: Newton near the manifold, gradient-like
        far away); a joint at its limit whose step points outward is frozen for that step (active
        set), so that the others keep converging. A seed whose residual has not halved in 4
        iterations is given up (another seed will do). Returns (q, e, J, ok);
        ``ok`` means admissible (pose within POSE_TOL, in the box, sigma_min >= zeta2). Bounded
        free
        components are pulled back only when they exceed their tolerance."""
        q = self.clamp(np.array(q0, dtype=float))
        lo, hi = self.lo + 1e-12, self.hi - 1e-12
        best = np.inf
        stall = 0
        fixed = self.fixed
        simple = self.bounded.size == 0
        full = simple and fixed.size == 6
        for it in range(max_iter):
            e, Je, J = self.error_jacobian(q)
            if full:
                rows, res = fixed, e
            elif simple:
                rows, res = fixed, e[fixed]
            else:
                rows, res = self._rows(e)
            r2 = float(res @ res)
            if r2 <= tol * tol:
                return q, e, J, self.admissible(q, e, J)
            if r2 < 0.5 * best:
                best, stall = r2, 0
            else:
                stall += 1
                if stall >= 4 and r2 > 1e-6:
                    break  # not converging from this seed; another seed will do
            if not full:
                Je = Je[rows]
            lam = 0.1 * r2 + 1e-9
            at_lo, at_hi = q <= lo, q >= hi
            Jr = Je
            free = None
            lam_eye = lam * self._eye[len(rows)]
            for _ in range(
                3
            ):  # the full step, then up to two re-solves with joints frozen (as project_many)
                dq = -_spd_solve(Jr.dot(Jr.T) + lam_eye, res).dot(Jr)
                if free is None and not (at_lo.any() or at_hi.any()):
                    break
                out = (at_lo & (dq < 0)) | (at_hi & (dq > 0))
                if free is not None:
                    out &= free
                if not out.any():
                    break
                free = ~out if free is None else free & ~out
                Jr = Je * free
            nrm = float(dq @ dq)
            if nrm > 1.0:
                dq *= 1.0 / np.sqrt(nrm)
            q = self.clamp(q + dq)
        e, Je, J = self.error_jacobian(q)
        return q, e, J, self.admissible(q, e, J)

    def error_jacobian_many(self, Q):
        """``error_jacobian`` for the rows of Q (k x n): (E (k x 6), JE, J (k x 6 x n)). One
        pinocchio
        call per row for the frame Jacobian and placement; log3 and Jlog3 vectorised (pinocchio's
        own
        for rotation errors near pi)."""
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
        for i in np.flatnonzero(near_pi):
            r[i] = pin.log3(Re[i])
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
        for i in np.flatnonzero(near_pi):
            Jl[i] = pin.Jlog3(Re[i])
        E = np.concatenate((p - self.p_target, r), axis=1)
        JE = np.concatenate((J[:, :3], (Jl @ Re.transpose(0, 2, 1)) @ J[:, 3:]), axis=1)
        return E, JE, J

    def project_many(self, Q0, max_iter=40, tol=1e-10):
        """``project`` for many seeds at once (k x n): the same iteration, with the small linear
        algebra batched over the seeds (numpy's per-call overhead dominates at these sizes).
        Returns
        a list of (q, e, J, ok), one per seed, in order. Bounded components: one seed at a time."""
        Q0 = np.atleast_2d(np.asarray(Q0, dtype=float))
        if self.bounded.size or Q0.shape[0] <= 1:
            return [self.project(q, max_iter, tol) for q in Q0]
        k, n = Q0.shape
        fixed = self.fixed
        m = fixed.size
        Q = self.clamp(Q0)
        lo, hi = self.lo + 1e-12, self.hi - 1e-12
        best = np.full(k, np.inf)
        stall = np.zeros(k, dtype=int)
        active = np.ones(k, dtype=bool)
        eye = np.eye(m)
        for _ in range(max_iter):
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            Eb, JEb, _ = self.error_jacobian_many(Q[idx])
            res, Je = Eb[:, fixed], JEb[:, fixed]
            r2 = np.einsum("ij,ij->i", res, res)
            done = r2 <= tol * tol
            better = r2 < 0.5 * best[idx]
            best[idx] = np.where(better, r2, best[idx])
            st = np.where(better, 0, stall[idx] + 1)
            stall[idx] = st
            give_up = (st >= 4) & (r2 > 1e-6)  # not converging from this seed
            stop = done | give_up
            active[idx[stop]] = False
            keep = ~stop
            if not keep.any():
                break
            idx, res, Je, r2 = idx[keep], res[keep], Je[keep], r2[keep]
            q = Q[idx]
            A = Je @ Je.transpose(0, 2, 1) + (0.1 * r2 + 1e-9)[:, None, None] * eye
            dq = -np.einsum("kmn,km->kn", Je, np.linalg.solve(A, res[..., None])[..., 0])
            at_lo, at_hi = q <= lo, q >= hi
            out = (at_lo & (dq < 0)) | (at_hi & (dq > 0))
            rows = np.flatnonzero(out.any(axis=1))
            if rows.size:
                # the active set, as in ``project``: freeze outward joints at a limit, solve again
                free = ~out[rows]
                for _ in range(2):
                    Jr = Je[rows] * free[:, None, :]
                    Ar = Jr @ Jr.transpose(0, 2, 1) + (0.1 * r2[rows] + 1e-9)[:, None, None] * eye
                    dqr = -np.einsum(
                        "kmn,km->kn", Jr, np.linalg.solve(Ar, res[rows][..., None])[..., 0]
                    )
                    dq[rows] = dqr
                    o2 = ((at_lo[rows] & (dqr < 0)) | (at_hi[rows] & (dqr > 0))) & free
                    if not o2.any():
                        break
                    free &= ~o2
            nrm = np.einsum("ij,ij->i", dq, dq)
            big = nrm > 1.0
            if big.any():
                dq[big] /= np.sqrt(nrm[big])[:, None]
            Q[idx] = self.clamp(q + dq)
        E, _, J = self.error_jacobian_many(Q)
        res = np.abs(E[:, fixed]).max(axis=1) if m else np.zeros(k)
        ok = (
            (res <= POSE_TOL)
            & ((self._box_lo - Q).max(axis=1) <= 1e-9)
            & ((Q - self._box_hi).max(axis=1) <= 1e-9)
        )
        if self.zeta2 > 0:
            ok &= np.array(
                [self.sigma_min(J[i]) >= self.zeta2 if ok[i] else False for i in range(k)]
            )
        return [(Q[i], E[i], J[i], bool(ok[i])) for i in range(k)]

    def _rows(self, e):
        rows = list(self.fixed)
        res = list(e[self.fixed])
        for k in self.bounded:
            if abs(e[k]) > self.tol[k]:
                rows.append(k)
                res.append(e[k] - np.sign(e[k]) * self.tol[k])
        return np.array(rows, dtype=int), np.array(res, dtype=float)
