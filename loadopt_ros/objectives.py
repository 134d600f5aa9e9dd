"""The three objectives over the joint loads tau = G + a, a = J^T w (see statics.py).

Lower cost is better for all three (so the search compares one number):

- ``rms``   cost = sqrt(tau^T Lambda tau), Lambda = diag(lambda) (N m | N; the method's eq. 1).
- ``max``   cost = max_i lambda_i |tau_i| / tau_max_i (dimensionless utilisation; eq. 2).
- ``force`` cost = -s(q), s(q) = the largest s >= 0 with |G_i + s a_i| <= tau_max_i for every joint
            with lambda_i > 0 (how many times w the tool can push within all effort limits).
            Joint i allows s <= U_i = (tau_max_i - sign(a_i) G_i) / |a_i| (U_i = inf if
            a_i = 0), so s(q) = min_i U_i when gravity alone is within every limit. When gravity
            alone exceeds a limit no s is feasible; then
            s(q) := min(min_i U_i, 0) - max_i (|G_i| - tau_max_i) / tau_max_i (negative,
            so such configurations rank below every feasible one).

``max`` and ``force`` need a finite effort limit on every weighted joint (model.py: an unknown
limit is ``inf``); ``check_objective`` says so by name. Gradients are exact where the cost is
smooth; the search handles the nonsmooth ``max``/``force`` by their epigraph forms
(``epigraph_constraints``).
"""

import numpy as np

from .exceptions import InvalidTask


def check_objective(objective, weights, tau_max, joint_names, wrench):
    if objective in ("max", "force"):
        bad = [
            joint_names[i]
            for i in range(len(weights))
            if weights[i] > 0 and not np.isfinite(tau_max[i])
        ]
        if bad:
            raise InvalidTask(
                f"objective {objective!r} needs an effort limit for every weighted joint; {bad} "
                "have none "
                "(missing or zero in the URDF): give effort_limits or set their joint_weights to "
                "0"
            )
    if not np.any(np.asarray(weights) > 0):
        raise InvalidTask(f"joint_weights {list(weights)} are all zero: no joint to protect")
    if objective == "force" and not np.any(np.asarray(wrench) != 0):
        raise InvalidTask("objective 'force' needs a nonzero wrench (it scales w)")


def rms(tau, weights) -> float:
    return float(np.sqrt(weights.dot(tau * tau)))


def rms_squared_gradient(tau, dtau, weights):
    """(tau^T Lambda tau, its gradient 2 tau^T Lambda dtau/dq)."""
    lt = weights * tau
    return float(np.dot(lt, tau)), 2.0 * lt @ dtau


def max_utilization(tau, weights, tau_max) -> float:
    return float(np.max(weights * np.abs(tau) / tau_max))


def force_scale(G, a, weights, tau_max) -> float:
    """s(q) of the module docstring (may be negative when gravity alone exceeds a limit); joints
    without a known limit are ignored."""
    sel = (weights > 0) & np.isfinite(tau_max)
    if not np.any(sel):
        return float("inf")
    G, a, T = G[sel], a[sel], tau_max[sel]
    with np.errstate(divide="ignore", invalid="ignore"):
        U = np.where(np.abs(a) > 1e-12, (T - np.sign(a) * G) / np.abs(a), np.inf)
    s = float(np.min(U))
    over = float(np.max((np.abs(G) - T) / T))
    if over > 0:
        return min(s, 0.0) - over
    return s


def cost(objective, G, a, weights, tau_max) -> float:
    tau = G + a
    if objective == "rms":
        return rms(tau, weights)
    if objective == "max":
        return max_utilization(tau, weights, tau_max)
    return -force_scale(G, a, weights, tau_max)


def epigraph_constraints(objective, G, dG, a, da, t, weights, tau_max):
    """Smooth inequality constraints c >= 0 of the epigraph form, with d c / d q and d c / d t.

    ``max``:   minimise t  s.t.  t -+ lambda_i tau_i / tau_max_i >= 0.
    ``force``: minimise -t s.t.  1 -+ (G_i + t a_i) / tau_max_i >= 0   (t = s).
    Only weighted joints enter."""
    sel = np.flatnonzero(weights > 0)
    T = tau_max[sel]
    if objective == "max":
        k = weights[sel] / T
        tau = (G + a)[sel]
        dtau = (dG + da)[sel]
        c = np.concatenate((t - k * tau, t + k * tau))
        dq = np.vstack((-(k[:, None] * dtau), k[:, None] * dtau))
        dt = np.ones(2 * sel.size)
        return c, dq, dt
    tau = (G + t * a)[sel] / T
    dtau = (dG + t * da)[sel] / T[:, None]
    c = np.concatenate((1.0 - tau, 1.0 + tau))
    dq = np.vstack((-dtau, dtau))
    dt = np.concatenate((-a[sel] / T, a[sel] / T))
    return c, dq, dt
