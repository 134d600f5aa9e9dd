"""The load-descent direction of one cycle in the self-motion coordinates z (dq = N z).

Every objective is turned into a (weighted) least-squares model of the loads linearised at the
configuration after the pose correction, tau(q + dq) ~ tau + dtau dq, and one Levenberg-Marquardt
step of it is taken in the null space N of the held task rows:

- ``rms``: r = Lambda^(1/2) tau, the exact Gauss-Newton model of cost^2 = r^T r.
- ``max``: iteratively reweighted least squares for max_i k_i |tau_i| (k_i = lambda_i /
  tau_max_i): r_i = sqrt(omega_i) k_i tau_i with omega_i = (u_i / max u)^(P_MAX - 2), u_i =
  k_i |tau_i|: the minimiser of the P_MAX-norm, which weighs the largest utilisations.
- ``force``: the largest s with |G + s a| <= tau_max is limited by the joints with the smallest
  U_i (objectives.py); a step that lowers their utilisation at the current wrench raises s, so
  the same IRLS model is used on u_i = |G_i + s a_i| / tau_max_i (at the current s), weighing
  the joints that bound s.
- ``target`` (a branch switch, global.py): r = q - q_target (rad | m), moving along the
  self-motion towards a configuration.

``lm_step`` returns z = -(B^T B + mu I)^-1 B^T r (B = dr/dq N), mu = damping * trace(B^T B) / d
+ 1e-12 (scale-free Levenberg damping). ``null_space`` gives N (and sigma_min of the held rows
from the same SVD), ``null_direction`` the one
direction of a full-rank (n - 1) x n Jf by one LU solve, ``step_fraction`` how much of a step the
limit rows allow.
"""

import math
from typing import TYPE_CHECKING, Optional, Tuple

import numpy as np
from scipy.linalg import lapack

if TYPE_CHECKING:
    from ..statics import LoadTerms

COS_MIN = 0.2  # null_direction: the chosen joint's least share of the null direction
P_MAX = 12.0  # the p of the p-norm that stands for the max in ``max`` and ``force``


def residual_model(
    objective: str,
    terms: "LoadTerms",
    weights: np.ndarray,
    tau_max: np.ndarray,
    dq_t: np.ndarray,
    q: Optional[np.ndarray] = None,
    q_target: Optional[np.ndarray] = None,
) -> Tuple[np.ndarray, np.ndarray]:
    """(r, R) with r the residual after the pose correction dq_t and R = d r / d q (k x n)."""
    if objective == "target":
        assert q is not None and q_target is not None  # the "target" objective gives both
        return q + dq_t - q_target, np.eye(q.size)

    tau = terms.tau + terms.dtau @ dq_t
    if objective == "rms":
        s = np.sqrt(weights)
        return s * tau, s[:, None] * terms.dtau
    sel = (weights > 0) & np.isfinite(tau_max)
    if objective == "max":
        k = np.where(sel, weights / np.where(sel, tau_max, 1.0), 0.0)
        r_full, R_full = k * tau, k[:, None] * terms.dtau
    else:  # force: utilisation at the current force scale
        from ..objectives import force_scale

        s = force_scale(terms.G, terms.a, weights, tau_max)
        s = 1.0 if not np.isfinite(s) else max(s, 0.0)
        k = np.where(sel, 1.0 / np.where(sel, tau_max, 1.0), 0.0)
        G = terms.G + terms.dG @ dq_t
        a = terms.a + terms.da @ dq_t
        r_full, R_full = k * (G + s * a), k[:, None] * (terms.dG + s * terms.da)
    u = np.abs(r_full)
    top = float(u.max()) if u.size else 0.0
    if top <= 0.0:
        return r_full, R_full
    omega = np.sqrt((u / top) ** (P_MAX - 2.0))
    return omega * r_full, omega[:, None] * R_full


def lm_step(r: np.ndarray, R: np.ndarray, N: np.ndarray, damping: float) -> np.ndarray:
    """z = -(B^T B + mu I)^-1 B^T r with B = R N (see the module docstring)."""
    d = N.shape[1]
    if d == 0:
        return np.zeros(0)
    if d == 1:  # the same formula in scalars: no LAPACK call for a 1 x 1 system
        b = R.dot(N[:, 0])
        h = float(b.dot(b))
        mu = damping * h + 1e-12
        return np.array([-float(b.dot(r)) / (h + mu)])
    B = R @ N
    H = B.T @ B
    mu = damping * float(H.trace()) / d + 1e-12
    H.flat[:: d + 1] += mu  # H + mu I
    return -spd_solve(H, B.T.dot(r))


def spd_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x = A^-1 b for a symmetric positive definite A: a Cholesky solve straight through LAPACK
    (dposv; a quarter of np.linalg.solve's cost at these sizes, where the wrapper is most of
    it), np.linalg.solve where the factorisation fails (A not positive definite in floating
    point: LinAlgError for a singular one, as before)."""
    _, x, info = lapack.dposv(A, b)
    if info != 0:
        return np.linalg.solve(A, b)
    return x


def spd_solve_factor(A: np.ndarray, b: np.ndarray) -> Tuple[np.ndarray, Optional[np.ndarray]]:
    """(x, the Cholesky factor of A) as ``spd_solve`` (the factor None where np.linalg.solve
    was taken): lapack.dpotrs(factor, b2) solves A x2 = b2 with the same bits as dposv."""
    c, x, info = lapack.dposv(A, b)
    if info != 0:
        return np.linalg.solve(A, b), None
    return x, c


def null_space(Jf: np.ndarray, n: int, eye: np.ndarray) -> Tuple[np.ndarray, float]:
    """(N, sig2): an orthonormal basis N (n x d, columns) of the null space of the held rows Jf
    (m x n; the rank rule of search.problem.null_space) and sigma_min(Jf)^2 (1.0 without rows),
    from one SVD (the pose correction's damping needs the second, the load step the first)."""
    if Jf.shape[0] == 0:
        return eye, 1.0
    _, s, Vt, info = lapack.dgesdd(Jf)  # what np.linalg.svd calls, without its wrapper
    if info != 0:
        _, s, Vt = np.linalg.svd(Jf)  # LinAlgError where LAPACK did not converge
    rank = np.count_nonzero(s > 1e-9 * max(1.0, s[0]))
    smin = float(s[-1]) if Jf.shape[0] <= n else 0.0
    return Vt[rank:].T, smin * smin


def null_direction(Jf: np.ndarray, rhs: np.ndarray) -> Optional[Tuple[np.ndarray, float]]:
    """(t, lower) for held rows Jf = [B b] (m x (m + 1)): t the unit null-space direction with
    t[m] > 0 from one LU solve B x = -b (dgesv, as search.tracing.tangent does), lower a lower
    bound of sigma_min(Jf): 1 / ||B^-1||_F (sigma_min(Jf) >= sigma_min(B) as Jf Jf^T >= B B^T;
    B^-1 from the same solve: ``rhs`` is m x (m + 1), zeros then the identity, and is not
    changed). Only Jf decides the result (no state), so a replayed cycle gives the same bits.
    None where the solve fails, is not finite, or t[m] < COS_MIN |t| (x ill-conditioned: the
    caller then takes the SVD)."""
    m = Jf.shape[0]
    b = rhs.copy()
    b[:, 0] = -Jf[:, m]
    _, _, x, info = lapack.dgesv(Jf[:, :m], b)
    if info != 0:
        return None
    x0, inv = x[:, 0], x[:, 1:]
    nt = math.sqrt(1.0 + x0.dot(x0))
    fro = math.sqrt(np.vdot(inv, inv))
    if not (math.isfinite(nt) and math.isfinite(fro) and fro > 0.0) or 1.0 < COS_MIN * nt:
        return None
    t = np.empty(m + 1)
    t[:m] = x0
    t[m] = 1.0
    return t / nt, 1.0 / fro


def step_fraction(g: np.ndarray, h: np.ndarray) -> float:
    """The largest s in [0, 1] with s g <= h (h >= 0)."""
    grow = g > h
    if not np.count_nonzero(grow):
        return 1.0
    return float(max(0.0, min(1.0, np.min(h[grow] / g[grow]))))
