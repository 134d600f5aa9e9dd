"""A JointTrajectoryController-like check of a trajectory, written here after the rules of
ros2_controllers' ``JointTrajectoryController::validate_trajectory_msg`` (Jazzy), so that the
path action's result and ``loadopt path --json`` are checked the way a controller would take
them:

- the joint names are not empty, have no duplicates and, unless partial goals are allowed,
  are exactly the controller's joints (any order);
- there is at least one point;
- time_from_start is strictly increasing from point to point (the first may be 0);
- every point has as many positions as joint names; velocities and accelerations are empty or
  of that length; effort is empty (a position / velocity controller refuses effort);
- every value is finite.

``validate(joint_names, points, controller_joints=None)`` returns the list of problems (empty:
accepted). ``points``: dicts or JointTrajectoryPoint messages; ``time_from_start`` a number
(s) or a builtin_interfaces/Duration.
"""

import math


def _field(p, name):
    v = p.get(name) if isinstance(p, dict) else getattr(p, name)
    return [] if v is None else list(v)


def _seconds(p) -> float:
    t = p.get("time_from_start") if isinstance(p, dict) else p.time_from_start
    if isinstance(t, (int, float)):
        return float(t)
    return int(t.sec) + int(t.nanosec) * 1e-9


def _nanoseconds(p) -> int:
    t = p.get("time_from_start") if isinstance(p, dict) else p.time_from_start
    if isinstance(t, (int, float)):
        return round(float(t) * 1e9)
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def validate(joint_names, points, controller_joints=None) -> list:
    """Problems of the trajectory (module docstring); empty when a controller accepts it."""
    names = list(joint_names)
    problems = []
    if not names:
        problems.append("empty joint names")
    if len(set(names)) != len(names):
        problems.append(f"duplicate joint names {names}")
    if controller_joints is not None and sorted(names) != sorted(controller_joints):
        problems.append(f"joints {names} do not match the controller's {list(controller_joints)}")
    points = list(points)
    if not points:
        problems.append("empty trajectory")
    previous = None
    for i, p in enumerate(points):
        t = _nanoseconds(p)
        if previous is not None and t <= previous:
            problems.append(f"time between points {i - 1} and {i} is not strictly increasing")
        previous = t
        if len(_field(p, "positions")) != len(names):
            problems.append(f"point {i}: {len(_field(p, 'positions'))} positions")
        for name in ("velocities", "accelerations"):
            k = len(_field(p, name))
            if k not in (0, len(names)):
                problems.append(f"point {i}: {k} {name} for {len(names)} joints")
        if _field(p, "effort"):
            problems.append(f"point {i}: effort given (the controller does not command effort)")
        values = [_seconds(p)] + [
            v for f in ("positions", "velocities", "accelerations") for v in _field(p, f)
        ]
        if not all(math.isfinite(float(v)) for v in values):
            problems.append(f"point {i}: a value is not finite")
    return problems


# ---------------------------------------------------------------------------- the limits
def cubic_hermite(p0, v0, p1, v1, h, t):
    """The controller's interpolation between two points with positions and velocities."""
    c2 = (3 * (p1 - p0) - (2 * v0 + v1) * h) / h**2
    c3 = (2 * (p0 - p1) + (v0 + v1) * h) / h**3
    return p0 + v0 * t + c2 * t**2 + c3 * t**3


def sample_executed(times, P, V, per_step=16):
    """(t, q) sampled densely along what the controller executes (cubic Hermite per step)."""
    import numpy as np

    ts, qs = [], []
    for k in range(len(times) - 1):
        h = times[k + 1] - times[k]
        for j in range(per_step):
            t = j * h / per_step
            ts.append(times[k] + t)
            qs.append(cubic_hermite(P[k], V[k], P[k + 1], V[k + 1], h, t))
    ts.append(times[-1])
    qs.append(P[-1])
    return np.array(ts), np.array(qs)


def independent_torques(model, Q, QD, QDD, wrenches):
    """tau = RNEA(q, qd, qdd) + J^T w from pinocchio directly (own Data, own Jacobian call; the
    model has one pinocchio coordinate per joint here), the wrenches in base axes."""
    import numpy as np
    import pinocchio as pin

    m = model.pin_model
    d = m.createData()
    Rb = model.R_base
    out = []
    for q, qd, qdd, w in zip(Q, QD, QDD, wrenches):
        tau = pin.rnea(m, d, q, qd, qdd).copy()
        J = pin.computeFrameJacobian(m, d, q, model.tcp_id, pin.LOCAL_WORLD_ALIGNED)
        out.append(tau + J[:3].T @ (Rb @ w[:3]) + J[3:].T @ (Rb @ w[3:]))
    return np.array(out)


def executed_utilisation(model, times, P, V, wrench, limits, per_step=16):
    """The highest |value| / limit of velocity, acceleration and effort per joint along the
    executed trajectory: sampled densely (``sample_executed``), velocities and accelerations by
    finite differences of the positions (numpy.gradient, second order inside), loads by
    ``independent_torques`` with the constant ``wrench``. Free joints only (P's columns)."""
    import numpy as np

    ts, qs = sample_executed(np.asarray(times), np.asarray(P), np.asarray(V), per_step)
    qd = np.gradient(qs, ts, axis=0, edge_order=2)
    qdd = np.gradient(qd, ts, axis=0, edge_order=2)
    tau = independent_torques(model, qs, qd, qdd, [np.asarray(wrench, dtype=float)] * len(qs))
    return {
        "velocity": np.max(np.abs(qd), axis=0) / limits.velocity,
        "acceleration": np.max(np.abs(qdd), axis=0) / limits.acceleration,
        "effort": np.max(np.abs(tau), axis=0) / limits.effort,
    }


def quintic_hermite(p0, v0, a0, p1, v1, a1, h, t):
    """The controller's interpolation between two points with positions, velocities and
    accelerations."""
    d = p1 - p0
    c3 = (20 * d - (8 * v1 + 12 * v0) * h - (3 * a0 - a1) * h**2) / (2 * h**3)
    c4 = (-30 * d + (14 * v1 + 16 * v0) * h + (3 * a0 - 2 * a1) * h**2) / (2 * h**4)
    c5 = (12 * d - 6 * (v1 + v0) * h + (a1 - a0) * h**2) / (2 * h**5)
    return p0 + v0 * t + a0 / 2 * t**2 + c3 * t**3 + c4 * t**4 + c5 * t**5
