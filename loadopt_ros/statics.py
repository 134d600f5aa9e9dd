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

from typing import NamedTuple

import numpy as np
import pinocchio as pin


def _check(model, q, wrench):
    q = model.check_q(q)
    w = np.asarray(wrench, dtype=float).ravel()
    if w.size != 6:
        from .exceptions import InvalidTask

        raise InvalidTask(f"wrench must have 6 values [Fx, Fy, Fz, Mx, My, Mz], got {w.size}")
    return q, w


def _world_wrench(model, w):
    Rb = model.R_base
    return Rb @ w[:3], Rb @ w[3:]


def gravity_loads(model, q) -> np.ndarray:
    """G(q) (N m | N), payload included; zero when the model's gravity is off."""
    q = model.check_q(q)
    return pin.computeGeneralizedGravity(model.pin_model, model.data, model.to_pinocchio(q)).copy()


def joint_loads(model, q, wrench) -> np.ndarray:
    """tau(q) = G(q) + J(q)^T w, see the module docstring."""
    return loads_and_jacobian(model, q, wrench)[0]


def loads_and_jacobian(model, q, wrench):
    """(tau, J) at q; J is the base-axes LOCAL_WORLD_ALIGNED TCP Jacobian (6 x n)."""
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
    return tau, np.vstack((Rb.T @ J[:3], Rb.T @ J[3:]))


def _skew(a):
    """[a]x, so that X @ _skew(a) = X x a row-wise and X @ _skew(a).T = a x X (X: k x 3)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _twists(model, qp):
    """World twists S (6 x n), TCP position p (world) and LOCAL_WORLD_ALIGNED linear part at p."""
    m, d = model.pin_model, model.data
    pin.computeJointJacobians(m, d, qp)
    pin.updateFramePlacements(m, d)
    S = pin.getFrameJacobian(m, d, model.tcp_id, pin.WORLD)
    p = d.oMf[model.tcp_id].translation.copy()
    v, om = S[:3].T, S[3:].T  # (n, 3)
    dp = v + om @ _skew(p)  # TCP point velocity per joint (n, 3): v_i + w_i x p
    return S, p, v, om, dp


class LoadTerms(NamedTuple):
    """Everything the search needs at q from one kinematics pass (base axes throughout)."""

    G: np.ndarray  # gravity loads (n; N m | N)
    dG: np.ndarray  # d G / d q (n x n)
    a: np.ndarray  # J^T w (n; N m | N)
    da: np.ndarray  # d (J^T w) / d q (n x n)
    tau: np.ndarray  # G + a
    dtau: np.ndarray  # dG + da
    p: np.ndarray  # TCP position (3; m)
    R: np.ndarray  # TCP rotation (3 x 3)
    J: np.ndarray  # TCP Jacobian [linear; angular] (6 x n), LOCAL_WORLD_ALIGNED


def load_terms(model, q, wrench) -> LoadTerms:
    """``LoadTerms`` at q (see the module docstring for the derivatives)."""
    q, w = _check(model, q, wrench)
    m, d = model.pin_model, model.data
    qp = model.to_pinocchio(q)
    G = pin.computeGeneralizedGravity(m, d, qp).copy()
    dG = pin.computeGeneralizedGravityDerivatives(m, d, qp).copy()
    S, p, v, om, dp = _twists(model, qp)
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
    Rb = model.R_base
    oMf = d.oMf[model.tcp_id]
    return LoadTerms(
        G=G,
        dG=dG,
        a=a,
        da=da,
        tau=G + a,
        dtau=dG + da,
        p=Rb.T @ (oMf.translation - model.oMb.translation),
        R=Rb.T @ oMf.rotation,
        J=np.vstack((Rb.T @ dp.T, Rb.T @ om.T)),
    )


def joint_loads_derivative(model, q, wrench):
    """(tau, dtau/dq) with dtau/dq[i, k] = d tau_i / d q_k (analytic, see module docstring)."""
    t = load_terms(model, q, wrench)
    return t.tau, t.dtau


def jacobian_derivative(model, q):
    """(J, dJ) with J the base-axes LOCAL_WORLD_ALIGNED TCP Jacobian (6 x n) and
    dJ[:, i, k] = d J[:, i] / d q_k (6 x n x n)."""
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
    return np.vstack((Rb.T @ J[:3], Rb.T @ J[3:])), dJ
