"""Time-parameterise a solved joint path (toppra) under velocity, acceleration and effort limits.

``time_path(model, path_task, path_result) -> TimedPath`` (``path/timed.py``).

Geometric path: the cubic spline (scipy ``CubicSpline``, not-a-knot ends, toppra's
``SplineInterpolator``) through the solved waypoints' configurations q_i, parameterised by the
joint-space arc length s (s_0 = 0, s_{i+1} = s_i + |q_{i+1} - q_i|, Euclidean over the free
joints, rad and m alike). It passes through every q_i; the trajectory's point of waypoint i
carries q_i itself (bit-exact). Consecutive waypoints with the same configuration share one
point. Between waypoints the spline is not checked for collision or the solver's constraints
(the waypoints are close: ``max_joint_step``); it is checked against the position limits and the
message says where it leaves them.

Timing: toppra 0.6 (time-optimal path parameterisation by reachability analysis, solver
``seidel``, the interpolation discretisation, rest to rest: path velocity 0 at both ends) on a
grid of the waypoints' s plus at least ``SUBDIVISIONS`` (2) equal steps per segment, and at least
``GRID_MIN`` (200) steps in all (at most ``GRID_MAX`` 20 000). Constraints, per free joint:

- velocity |qd| <= the URDF's ``<limit velocity>`` (rad/s | m/s); a joint without one (0 or
  missing) is bounded by ``UNLIMITED_VELOCITY`` only, and the result says so;
- acceleration |qdd| <= ``max_acceleration`` (rad/s^2 | m/s^2; the task's, else
  ``DEFAULT_ACCELERATION`` by joint type: 2 rad/s^2, 1 m/s^2);
- effort |tau| <= the model's effort limit (N m | N; the URDF's or the override), with
  tau = M(q) qdd + C(q, qd) qd + G(q) + J(q)^T w(s) (``path/dynamics.py``: pinocchio RNEA
  through toppra's ``SecondOrderConstraint``, the wrench term J^T w(s) as its path-dependent
  ``custom_term``, w(s) linear in s between the waypoints' wrenches). A joint without an effort
  limit has no effort constraint (the result lists it). A joint whose STATIC load
  G + J^T w already exceeds its limit somewhere along the path cannot be helped by any timing:
  it is left out of the effort constraint, the timing status is ``EFFORT_LIMIT_EXCEEDED`` and the
  message names the joint, the load and where.

The constraints are enforced at the grid points (toppra's discretisation); between them the
trajectory may exceed a limit by a small amount, which ``test/test_path_timing.py`` bounds by
an independent check.
"""

import logging
import math
import time
from typing import TYPE_CHECKING, List, Optional, Sequence, Tuple

import numpy as np

from .. import optional
from ..arrays import ArrayLike, Matrix, NDArray, Vector
from ..exceptions import InvalidTask
from . import approach
from .dynamics import InverseDynamics, WrenchAlongPath
from .timed import (
    Parameterisation,
    SplinePath,
    TimedPath,
    TimingLimits,
    TimingStatus,
    build_timed,
)

if TYPE_CHECKING:
    from ..model import RobotModel
    from .report import PathResult
    from .spec import PathTask

DEFAULT_ACCELERATION = {"revolute": 2.0, "prismatic": 1.0}  # rad/s^2, m/s^2
UNLIMITED_VELOCITY = 1e3  # rad/s | m/s: the bound of a joint without a URDF velocity limit
SUBDIVISIONS = 2  # grid steps per waypoint segment, at least
GRID_MIN = 200  # grid steps in all, at least
GRID_MAX = 20000  # grid steps in all, at most (then fewer per segment, at least 1)
MIN_SEGMENT = 1e-12  # rad | m: consecutive configurations closer than this share one point


def acceleration_limits(
    model: "RobotModel", max_acceleration: Optional[ArrayLike] = None
) -> Vector:
    """Returns the acceleration limit per free joint (rad/s^2 | m/s^2): ``max_acceleration``
    None or empty = ``DEFAULT_ACCELERATION`` by joint type; one value = every joint; else one per
    free joint. Raises InvalidTask naming the bad value."""
    kinds = ["prismatic" if t == "prismatic" else "revolute" for t in model.joint_types]
    default = np.array([DEFAULT_ACCELERATION[k] for k in kinds])
    if max_acceleration is None:
        return default
    try:
        a = np.asarray(max_acceleration, dtype=float).ravel()
    except (TypeError, ValueError):
        raise InvalidTask(
            f"max_acceleration must be a list of numbers, got {max_acceleration!r}"
        ) from None
    if a.size == 0:
        return default
    if a.size not in (1, model.nq):
        raise InvalidTask(
            f"max_acceleration has {a.size} values: give none (the defaults), 1 (every joint) or "
            f"one per free joint ({model.nq}), rad/s^2 | m/s^2"
        )
    from .spec import ACCELERATION_RANGE

    lo, hi = ACCELERATION_RANGE
    bad = [i for i, v in enumerate(a) if not (math.isfinite(v) and lo <= v <= hi)]
    if bad:
        raise InvalidTask(
            f"max_acceleration[{bad[0]}] is {a[bad[0]]}: must be > 0 and within [{lo:g}, "
            f"{hi:g}] (rad/s^2 | m/s^2)"
        )
    return np.full(model.nq, a[0]) if a.size == 1 else a


def velocity_limits(model: "RobotModel") -> Vector:
    """Returns the URDF's velocity limit per free joint (rad/s | m/s); inf where it has none (0 or
    missing)."""
    m = model.pin_model
    v = np.array([m.velocityLimit[m.joints[j].idx_v] for j in range(1, m.njoints)], dtype=float)
    return np.where(np.isfinite(v) & (v > 0), v, np.inf)


def timing_limits(
    model: "RobotModel", max_acceleration: Optional[ArrayLike] = None
) -> TimingLimits:
    """Returns the velocity (rad/s | m/s), acceleration (rad/s^2 | m/s^2) and effort (N m | N)
    limits of the model's free joints (inf: none)."""
    effort = np.asarray(model.effort_limit, dtype=float)
    return TimingLimits(
        velocity_limits(model),
        acceleration_limits(model, max_acceleration),
        np.where(np.isfinite(effort) & (effort > 0), effort, np.inf),
    )


def _unique_waypoints(Q: Matrix) -> Tuple[NDArray[np.int_], NDArray[np.int_], Vector]:
    """Returns (indices of the distinct consecutive configurations, waypoint -> point index, s)."""
    keep, point_of = [0], [0]
    for i in range(1, len(Q)):
        if np.linalg.norm(Q[i] - Q[keep[-1]]) > MIN_SEGMENT:
            keep.append(i)
        point_of.append(len(keep) - 1)
    d = np.linalg.norm(np.diff(Q[keep], axis=0), axis=1)
    return np.array(keep), np.array(point_of), np.concatenate(([0.0], np.cumsum(d)))


def _grid(s: Vector) -> Tuple[Vector, NDArray[np.int_]]:
    """Returns the grid (s, rad | m): every waypoint's s and equal steps between (module
    docstring); and the grid index of each waypoint."""
    n_seg = len(s) - 1
    per = max(SUBDIVISIONS, math.ceil(GRID_MIN / n_seg))
    per = max(1, min(per, GRID_MAX // n_seg))
    pieces = [np.linspace(s[i], s[i + 1], per + 1)[:-1] for i in range(n_seg)]
    grid = np.concatenate(pieces + [s[-1:]])
    return grid, np.arange(len(s)) * per


def static_loads(
    ids: InverseDynamics, path: SplinePath, wrench: WrenchAlongPath, grid: Vector
) -> Matrix:
    """Returns G + J^T w(s) at every grid point (N m | N), (len(grid) x n)."""
    zero = np.zeros(path.dof)
    return np.array([ids.torque(path(s), zero, zero, wrench(s)) for s in grid])


def position_note(model: "RobotModel", path: SplinePath, grid: Vector, s_wp: Vector) -> str:
    """Returns "" if the spline stays within the position limits at every grid point, else a note
    naming the joint, how far and between which waypoints (1-based) it leaves them."""
    P = path(grid)
    over = np.maximum(P - model.upper, model.lower - P)  # > 0 outside (rad | m); nan-free
    over = np.where(np.isfinite(over), over, -np.inf)
    if not np.any(over > 1e-9):
        return ""
    k, j = np.unravel_index(int(np.argmax(over)), over.shape)
    wp = int(np.clip(np.searchsorted(s_wp, grid[k], side="right"), 1, len(s_wp) - 1))
    return (
        f"the spline between waypoints {wp} and {wp + 1} leaves the position limits of "
        f"{model.joint_names[j]} by {over[k, j]:.3g} (rad | m)"
    )


def _toppra(
    path: SplinePath,
    grid: Vector,
    limits: TimingLimits,
    ids: InverseDynamics,
    wrench: WrenchAlongPath,
    effort_joints: List[int],
) -> Optional[Tuple[Vector, Vector]]:
    """Returns (sd, sdd) of the time-optimal rest-to-rest parameterisation, or None."""
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    n = path.dof
    v = np.where(np.isfinite(limits.velocity), limits.velocity, UNLIMITED_VELOCITY)
    cons = [
        constraint.JointVelocityConstraint(np.column_stack((-v, v))),
        constraint.JointAccelerationConstraint(
            np.column_stack((-limits.acceleration, limits.acceleration)),
            discretization_scheme=constraint.DiscretizationType.Interpolation,
        ),
    ]
    if len(effort_joints):
        sel = np.eye(n)[effort_joints]
        F = np.vstack((sel, -sel))
        lim = limits.effort[effort_joints]
        g = np.concatenate((lim, lim))
        cons.append(
            constraint.SecondOrderConstraint(
                ids.rnea,
                lambda _q: F,
                lambda _q: g,
                n,
                custom_term=lambda p, s: ids.wrench_term(p(s), wrench(s)),
                discretization_scheme=constraint.DiscretizationType.Interpolation,
            )
        )
    logging.getLogger("toppra").setLevel(logging.ERROR)  # its retries are not our warnings
    inst = algo.TOPPRA(cons, path, gridpoints=grid, solver_wrapper="seidel")
    sdd, sd, _ = inst.compute_parameterization(0.0, 0.0)
    if sd is None or sdd is None or not np.all(np.isfinite(sd)) or not np.all(np.isfinite(sdd)):
        return None
    return np.asarray(sd, dtype=float), np.asarray(sdd, dtype=float)


def _exceeded_text(
    names: List[str],
    limits: TimingLimits,
    c: Matrix,
    grid: Vector,
    s_wp: Vector,
    joints: Sequence[int],
) -> str:
    parts = []
    for j in joints:
        k = int(np.argmax(np.abs(c[:, j]) / limits.effort[j]))
        wp = int(np.searchsorted(s_wp, grid[k], side="right"))  # 1-based: segment after wp
        parts.append(
            f"{names[j]} carries {abs(c[k, j]):.4g} > its limit {limits.effort[j]:.4g} (N m | N) "
            f"at rest near waypoint {min(wp, len(s_wp))}"
        )
    return (
        "static loads G + J^T w exceed the effort limit: "
        + "; ".join(parts)
        + ": no timing can fix that, timed without the effort constraint on "
        + ", ".join(names[j] for j in joints)
    )


def time_path(
    model: "RobotModel",
    path_task: "PathTask",
    path_result: "PathResult",
    max_acceleration: Optional[ArrayLike] = None,
) -> TimedPath:
    """Returns the ``TimedPath`` of ``path_result.q`` (s, rad | m; module docstring).
    ``max_acceleration``: overrides the task's ``max_acceleration`` when given (a bad one raises
    InvalidTask). Never raises for a path it cannot time: the result's status and message say why
    (an unexpected error too: the path is still returned, untimed)."""
    acc = path_task.max_acceleration if max_acceleration is None else max_acceleration
    limits = timing_limits(model, acc)
    try:
        optional.require("toppra")  # without it: the path, untimed, and the reason
    except optional.MissingDependency as exc:
        return TimedPath.empty(model.joint_names, limits, f"not timed: {exc}")
    import toppra  # noqa: F401 - imported before the clock starts (~1 s the first time)

    t0 = time.perf_counter()
    try:
        timed = _time_path(model, path_task, path_result, limits, t0)
    except Exception as exc:  # noqa: BLE001 - the timing never loses the solved path
        text = f"timing failed: {type(exc).__name__}: {exc}"
        return TimedPath.empty(model.joint_names, limits, text)
    return _with_approach(model, path_task, timed, limits)


def _with_approach(
    model: "RobotModel", path_task: "PathTask", timed: TimedPath, limits: TimingLimits
) -> TimedPath:
    """The timed path preceded by the approach from the start (``path/approach.py``) when the
    task asks for one and the line passes its check; else the path, its message saying why
    not."""
    why = approach.needs_approach(path_task, timed)
    if why is not None:
        return approach.no_approach(timed, why) if why else timed
    assert path_task.q_start is not None and timed.positions is not None
    q_start = np.asarray(path_task.q_start, dtype=float)
    q0 = timed.positions[0]
    check = approach.check_approach(model, path_task, q_start, q0)
    if not check.ok:
        return approach.no_approach(timed, check.problem)
    try:
        a = time_configurations(
            model, np.vstack((q_start, q0)), np.zeros((2, 6)), limits, time.perf_counter()
        )
    except Exception as exc:  # noqa: BLE001 - the path stays, without the approach
        return approach.no_approach(timed, f"timing failed: {type(exc).__name__}: {exc}")
    if not a.timed:
        return approach.no_approach(timed, f"the approach is not timed: {a.message}")
    joined = approach.join(a, timed)
    joined.message = "; ".join(x for x in (approach.approach_text(a), timed.message) if x)
    return joined


def _time_path(
    model: "RobotModel",
    path_task: "PathTask",
    path_result: "PathResult",
    limits: TimingLimits,
    t0: float,
) -> TimedPath:
    names = list(model.joint_names)
    if path_result.q is None or len(path_result.q) == 0:
        return TimedPath.empty(names, limits, "no joint path to time")
    Q = np.asarray(path_result.q, dtype=float)
    W = np.array([t.wrench for t in path_task.tasks[: len(Q)]], dtype=float)
    return time_configurations(model, Q, W, limits, t0)


def time_configurations(
    model: "RobotModel", Q: Matrix, W: Matrix, limits: TimingLimits, t0: float
) -> TimedPath:
    """Returns the ``TimedPath`` through the rows of Q (k x n, rad | m) with the wrenches W (k x 6,
    N and N m), rest to rest (module docstring); ``t0``: ``time.perf_counter()`` at the start."""
    import toppra

    names = list(model.joint_names)
    keep, point_of, s_wp = _unique_waypoints(Q)
    ids = InverseDynamics(model)
    if len(keep) == 1:
        text = "one configuration: nothing to move, one point at time 0"
        return build_timed(model, Q, W, point_of, limits, None, ids, TimingStatus.OK, text, [], t0)
    wrench = WrenchAlongPath(s_wp, W[keep])
    path = toppra.SplineInterpolator(s_wp, Q[keep])
    grid, wp_grid = _grid(s_wp)
    c = static_loads(ids, path, wrench, grid)
    over = np.abs(c) > limits.effort  # inf limits never
    exceeded = [j for j in range(len(names)) if over[:, j].any()]
    effort_joints = [j for j in range(len(names)) if np.isfinite(limits.effort[j])]
    effort_joints = [j for j in effort_joints if j not in exceeded]
    notes, status = [position_note(model, path, grid, s_wp)], TimingStatus.OK
    if exceeded:
        status = TimingStatus.EFFORT_LIMIT_EXCEEDED
        notes.append(_exceeded_text(names, limits, c, grid, s_wp, exceeded))
    sol = _toppra(path, grid, limits, ids, wrench, effort_joints)
    if sol is None and effort_joints:
        notes.append(
            "toppra found no timing within the effort limits (a joint's load near its limit "
            "leaves no margin to accelerate): timed under velocity and acceleration limits only"
        )
        status = TimingStatus.EFFORT_LIMIT_EXCEEDED
        effort_joints = []
        sol = _toppra(path, grid, limits, ids, wrench, effort_joints)
    if sol is None:
        text = "; ".join(n for n in notes if n)
        return TimedPath.empty(names, limits, "toppra found no timing: " + text)
    par = Parameterisation(path, grid, wp_grid, keep, sol[0], sol[1], wrench, effort_joints)
    text = "; ".join(n for n in notes if n)
    return build_timed(model, Q, W, point_of, limits, par, ids, status, text, exceeded, t0)
