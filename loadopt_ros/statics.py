"""Static joint loads of a robot holding a wrench at its TCP.

Conventions (the one place they are written for the loads; docs/solver.md repeats them):

- q: the free joints of a ``RobotModel`` in model order (rad | m), see model.py.
- w = [F; M] (N, N m): the wrench the tool EXERTS ON ITS ENVIRONMENT, base-frame axes, moment about
  the TCP origin.
- J(q): the 6 x n TCP Jacobian [linear; angular], pinocchio's LOCAL_WORLD_ALIGNED (origin at
  the TCP, axes of the base frame).
- tau(q) = G(q) + J(q)^T w (N m for revolute, N for prismatic joints): the joint torques the drives
  must produce to hold the robot still against gravity (payload included) while the tool pushes on
  the environment with w (the environment pushes back with -w).

Derivatives (n x n, d tau_i / d q_k): dG/dq from
``pinocchio.computeGeneralizedGravityDerivatives``;
d(J^T w)/dq from the spatial (WORLD) joint twists S_i that pinocchio's Jacobian gives: with the
wrench moved to the world origin, W_o = [F; M + p x F], (J^T w)_i = S_i . W_o, and
dS_i/dq_k = ad(S_k) S_i for k a strict ancestor of i (0 otherwise), dp/dq_k = J_lin,k.
"""

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin

from .arrays import ArrayLike, Matrix, Vector

if TYPE_CHECKING:
    from .model import RobotModel


def _check(model: "RobotModel", q: ArrayLike, wrench: ArrayLike) -> tuple[Vector, Vector]:
    q = model.check_q(q)
    w = np.asarray(wrench, dtype=float).ravel()
    if w.size != 6:
        from .exceptions import InvalidTask

        raise InvalidTask(f"wrench must have 6 values [Fx, Fy, Fz, Mx, My, Mz], got {w.size}")
    return q, w


def _world_wrench(model: "RobotModel", w: Vector) -> tuple[Vector, Vector]:
    Rb = model.R_base
    return Rb @ w[:3], Rb @ w[3:]


def gravity_loads(model: "RobotModel", q: ArrayLike) -> Vector:
    """Returns G(q) (n; N m | N), payload included; zero when the model's gravity is off."""
    q = model.check_q(q)
    return pin.computeGeneralizedGravity(model.pin_model, model.data, model.to_pinocchio(q)).copy()


def joint_loads(model: "RobotModel", q: ArrayLike, wrench: ArrayLike) -> Vector:
    """Returns tau(q) = G(q) + J(q)^T w (n; N m | N), see the module docstring."""
    return loads_and_jacobian(model, q, wrench)[0]


def loads_and_jacobian(model: "RobotModel", q: ArrayLike, wrench: ArrayLike) -> "LoadsJacobian":
    """Returns ``LoadsJacobian`` (tau (n; N m | N), J) at q; J is the base-axes LOCAL_WORLD_ALIGNED
    TCP Jacobian (6 x n; m/rad | 1 for linear rows, 1 | 0 for angular rows)."""
    q, w = _check(model, q, wrench)
    m, d = model.pin_model, model.data
    qp = model.to_pinocchio(q)
    g = pin.computeGeneralizedGravity(m, d, qp).copy()
    pin.computeJointJacobians(m, d, qp)
    pin.updateFramePlacements(m, d)
    J = pin.getFrameJacobian(m, d, model.tcp_id, pin.LOCAL_WORLD_ALIGNED)
    F, M = _world_wrench(model, w)
    tau = g + J[:3].T @ F + J[3:].T @ M
    Rb = model.R_base
    return LoadsJacobian(tau, np.vstack((Rb.T @ J[:3], Rb.T @ J[3:])))


def _skew(a: Vector) -> Matrix:
    """[a]x, so that X @ _skew(a) = X x a row-wise and X @ _skew(a).T = a x X (X: k x 3)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _twists(
    model: "RobotModel", qp: Vector, joint_jacobians: bool = True
) -> tuple[Matrix, Vector, Matrix, Matrix, Matrix]:
    """World twists S (6 x n), TCP position p (world) and LOCAL_WORLD_ALIGNED linear part at p.
    ``joint_jacobians`` False: the joint placements and Jacobians of ``model.data`` are already
    those of qp (``computeGeneralizedGravityDerivatives`` computes both, the same numbers bit for
    bit as ``computeJointJacobians``), so that pass is not repeated."""
    m, d = model.pin_model, model.data
    if joint_jacobians:
        pin.computeJointJacobians(m, d, qp)
    pin.updateFramePlacements(m, d)
    S = pin.getFrameJacobian(m, d, model.tcp_id, pin.WORLD)
    p = d.oMf[model.tcp_id].translation.copy()
    v, om = S[:3].T, S[3:].T  # (n, 3)
    dp = v + om @ _skew(p)  # TCP point velocity per joint (n, 3): v_i + w_i x p
    return S, p, v, om, dp


class LoadTerms(NamedTuple):
    """Everything the search needs at q from one kinematics pass (base axes throughout)."""

    G: Vector  # gravity loads (n; N m | N)
    dG: Matrix  # d G / d q (n x n)
    a: Vector  # J^T w (n; N m | N)
    da: Matrix  # d (J^T w) / d q (n x n)
    tau: Vector  # G + a
    dtau: Matrix  # dG + da
    p: Vector  # TCP position (3; m)
    R: Matrix  # TCP rotation (3 x 3)
    J: Matrix  # TCP Jacobian [linear; angular] (6 x n), LOCAL_WORLD_ALIGNED


class LoadsJacobian(NamedTuple):
    """tau and the TCP Jacobian at q (a tuple: ``tau, J = ...`` unpacks it)."""

    tau: Vector  # joint loads (n; N m | N)
    J: Matrix  # TCP Jacobian [linear; angular] (6 x n), LOCAL_WORLD_ALIGNED, base axes


class LoadsDerivative(NamedTuple):
    """tau and its analytic derivative at q (a tuple)."""

    tau: Vector  # joint loads (n; N m | N)
    dtau: Matrix  # d tau_i / d q_k (n x n; N m | N per rad | m)


class JacobianDerivative(NamedTuple):
    """The TCP Jacobian and its derivative at q (a tuple)."""

    J: Matrix  # (6 x n), LOCAL_WORLD_ALIGNED, base axes
    dJ: Matrix  # d J[:, i] / d q_k (6 x n x n)


def load_terms(
    model: "RobotModel", q: ArrayLike, wrench: ArrayLike, gravity_pass: bool = True
) -> LoadTerms:
    """Returns the ``LoadTerms`` at q (units in its fields; derivatives: module docstring).
    ``gravity_pass`` False: G is the one the derivatives' pass leaves in ``model.data.g``
    (pinocchio's own recursion, equal to computeGeneralizedGravity's within rounding, ~1e-14
    N m, not bit for bit), one pinocchio pass fewer (the follow cycle's choice)."""
    q, w = _check(model, q, wrench)
    m, d = model.pin_model, model.data
    qp = model.to_pinocchio(q)
    G = pin.computeGeneralizedGravity(m, d, qp).copy() if gravity_pass else None
    dG = pin.computeGeneralizedGravityDerivatives(m, d, qp).copy()
    if G is None:
        G = d.g.copy()
    S, p, v, om, dp = _twists(model, qp, joint_jacobians=False)
    F, M = _world_wrench(model, w)
    Mo = M + np.array(
        [p[1] * F[2] - p[2] * F[1], p[2] * F[0] - p[0] * F[2], p[0] * F[1] - p[1] * F[0]]
    )
    a = v @ F + om @ Mo
    # ad(S_k) S_i . W_o for all (i, k) = (w_k x v_i + v_k x w_i) . F + (w_k x w_i) . Mo, written as
    # scalar triple products so that each term is an (n x 3) @ (3 x n) product
    SF = _skew(F)
    dS = ((v @ SF) @ om.T + (om @ SF) @ v.T + (om @ _skew(Mo)) @ om.T) * model.ancestor
    dW = (om @ SF.T) @ dp.T  # [i, k] = w_i . (dp_k x F) = (F x w_i) . dp_k
    da = dS + dW
    oMf = d.oMf[model.tcp_id]
    if model.base_is_root:  # R_base = I, oMb at the origin: the products below are exact
        # copies: pinocchio's translation and rotation are views into model.data
        p_b, R_b = oMf.translation.copy(), oMf.rotation.copy()
        J = np.concatenate((dp.T, om.T))
    else:
        Rb = model.R_base
        p_b, R_b = Rb.T @ (oMf.translation - model.oMb.translation), Rb.T @ oMf.rotation
        J = np.concatenate((Rb.T @ dp.T, Rb.T @ om.T))
    return LoadTerms(G=G, dG=dG, a=a, da=da, tau=G + a, dtau=dG + da, p=p_b, R=R_b, J=J)


def joint_loads_derivative(
    model: "RobotModel", q: ArrayLike, wrench: ArrayLike
) -> "LoadsDerivative":
    """Returns ``LoadsDerivative`` (tau (n; N m | N), dtau (n x n; N m/rad ...)) with
    dtau[i, k] = d tau_i / d q_k (analytic, see module docstring)."""
    t = load_terms(model, q, wrench)
    return LoadsDerivative(t.tau, t.dtau)


def jacobian_derivative(model: "RobotModel", q: ArrayLike) -> "JacobianDerivative":
    """Returns ``JacobianDerivative`` (J, dJ): J the base-axes LOCAL_WORLD_ALIGNED TCP Jacobian
    (6 x n) and dJ[:, i, k] = d J[:, i] / d q_k (6 x n x n; per rad | m of joint k)."""
    q = model.check_q(q)
    S, p, v, om, dp = _twists(model, model.to_pinocchio(q))
    A = model.ancestor[:, :, None]
    wk, vk = om[None, :, :], v[None, :, :]
    vi, wi = v[:, None, :], om[:, None, :]
    d_om = np.cross(wk, wi) * A  # d w_i / d q_k
    d_v = (np.cross(wk, vi) + np.cross(vk, wi)) * A  # d v_i / d q_k
    d_lin = d_v + np.cross(d_om, p) + np.cross(wi, dp[None, :, :])
    J = np.vstack(((v + np.cross(om, p)).T, om.T))
    Rb = model.R_base
    dJ = np.concatenate(
        (np.einsum("ab,ikb->aik", Rb.T, d_lin), np.einsum("ab,ikb->aik", Rb.T, d_om))
    )
    return JacobianDerivative(np.vstack((Rb.T @ J[:3], Rb.T @ J[3:])), dJ)
