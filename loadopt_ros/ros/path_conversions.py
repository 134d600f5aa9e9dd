"""ComputeBestPath goal -> ``PathTask``, ``PathResult`` -> ComputeBestPath result.

Conventions of the goal (``srv_defs/action/ComputeBestPath.action``, docs/path.md "From ROS"):

- Waypoints: ``waypoints`` (PoseStamped[]), or ``path.poses`` (nav_msgs/Path) when ``waypoints``
  is empty (both given: an error). A pose's ``header.frame_id`` empty = the model's base frame
  (for ``path``: the path's ``header.frame_id``, then the base frame); any frame of the model is
  turned into the base frame as the service does (``conversions``: a frame that moves with the
  robot is taken at the start configuration, and the notes say so). TF is not consulted.
- ``fixed_axes`` / ``axis_tolerance``: empty (all held / no bound), 6 values (every waypoint)
  or 6 per waypoint, waypoint after waypoint.
- ``wrenches``: 1 (every waypoint) or one per waypoint. A wrench's frame: empty or the base (base
  axes), the TCP frame (TCP axes at that waypoint's pose), any other frame of the model (its
  axes, at the start configuration when it moves).
- ``joint_weight_names`` / ``joint_weights`` / ``objective``: as in ComputeBestConfiguration
  (empty: the node's defaults); ``path_objective`` empty = ``sum``.
- ``max_joint_step``: empty (the default, ``path.spec.default_max_step``), one value (every
  joint) or one per free joint (model order), rad | m, each > 0.
- ``time_budget`` (s): 0 = the node's ``path_time_budget``; else within (0, MAX_TIME_BUDGET].
- The options (``objective``, ``joint_weights``, ``time_budget``, the geometry ``collision``,
  ``collision_margin``, ``obstacles``, ``arm_angle_limits``; zeta1 and zeta2 are the node's):
  ``task_options.from_request`` in the path scope, with the node's parameters and the cell's
  obstacles, into the PathTask's template.
- Timing (``ros/trajectory.py``, ``path/timing.py``): ``max_acceleration`` empty = the node's
  ``path_max_acceleration`` (empty: the defaults by joint type), 1 value or one per free joint,
  rad/s^2 | m/s^2, each within the parameter's range [``ACCELERATION_RANGE``] (1e-6 .. 1e6: a
  goal cannot ask for what the parameter refuses); ``free_joints_only``. The parameter's length
  is checked when it is set and when the model changes (``check_path_max_acceleration``);
  ``approach`` (DEFAULT / ON: the trajectory begins at the start, ``path/approach.py``; OFF: at the
  first waypoint).

Bounds (any DDS peer may send a goal): ``check_goal_limits`` looks at lengths only, before any
per-element work: at most ``path.spec.MAX_WAYPOINTS`` waypoints and wrenches, 6 per waypoint of
``fixed_axes`` / ``axis_tolerance``, ``conversions.MAX_NAMES`` joint names / weights / steps /
start entries, ``conversions.MAX_TEXT`` characters per name, frame and objective. Every error
is an ``InvalidTask`` naming the field and the value (waypoint indices 0-based, as in the goal).
"""

from typing import List, Optional, Sequence, Tuple

import numpy as np

from .. import options
from ..exceptions import InvalidTask
from ..path import PathTask, Waypoint
from ..path.spec import MAX_WAYPOINTS, PATH_OBJECTIVES
from . import cell, conversions, task_options, trajectory
from .conversions import finite
from .task_options import MAX_TIME_BUDGET  # noqa: F401  (re-exported)
from .text import shown

NAN = float("nan")


def _too_long(name: str, n: int, limit: int) -> None:
    if n > limit:
        raise InvalidTask(f"{name} has {n} entries: at most {limit}")


def check_goal_limits(goal, names: int = conversions.MAX_NAMES) -> None:
    """Raise InvalidTask if an array or string of ``goal`` exceeds the bounds (module
    docstring; ``names``: entries per name array, ``conversions.name_limit``). Only lengths are
    looked at."""
    n_max = MAX_WAYPOINTS
    arrays = {
        "waypoints": (len(goal.waypoints), n_max),
        "path.poses": (len(goal.path.poses), n_max),
        "fixed_axes": (len(goal.fixed_axes), 6 * n_max),
        "axis_tolerance": (len(goal.axis_tolerance), 6 * n_max),
        "wrenches": (len(goal.wrenches), n_max),
        "joint_weight_names": (len(goal.joint_weight_names), names),
        "joint_weights": (len(goal.joint_weights), names),
        "max_joint_step": (len(goal.max_joint_step), names),
        "initial.name": (len(goal.initial.name), names),
        "initial.position": (len(goal.initial.position), names),
        "initial.velocity": (len(goal.initial.velocity), names),
        "initial.effort": (len(goal.initial.effort), names),
        "arm_angle_limits": (len(goal.arm_angle_limits), 2),
        "max_acceleration": (len(goal.max_acceleration), names),
    }
    for name, (n, limit) in arrays.items():
        _too_long(name, n, limit)
    texts = {
        "objective": goal.objective,
        "path_objective": goal.path_objective,
        "group": goal.group,
        "path.header.frame_id": goal.path.header.frame_id,
    }
    for key, seq in (("waypoints", goal.waypoints), ("path.poses", goal.path.poses)):
        texts.update({f"{key}[{i}].header.frame_id": p.header.frame_id for i, p in enumerate(seq)})
    texts.update(
        {f"wrenches[{i}].header.frame_id": w.header.frame_id for i, w in enumerate(goal.wrenches)}
    )
    texts.update({f"joint_weight_names[{i}]": n for i, n in enumerate(goal.joint_weight_names)})
    texts.update({f"initial.name[{i}]": n for i, n in enumerate(goal.initial.name)})
    for name, text in texts.items():
        if len(text) > conversions.MAX_TEXT:
            raise InvalidTask(f"{name} has {len(text)} characters: at most {conversions.MAX_TEXT}")
    cell.check_obstacle_limits(goal.obstacles)


def _poses(goal) -> Tuple[list, str]:
    """(the goal's PoseStamped list, its field name)."""
    if len(goal.waypoints) and len(goal.path.poses):
        raise InvalidTask(
            f"give either waypoints ({len(goal.waypoints)}) or path ({len(goal.path.poses)} "
            "poses), not both"
        )
    if len(goal.waypoints):
        return list(goal.waypoints), "waypoints"
    if len(goal.path.poses):
        return list(goal.path.poses), "path.poses"
    raise InvalidTask("no waypoints: waypoints and path.poses are both empty")


def _per_waypoint(name: str, values, n: int, default, flags=False) -> List[np.ndarray]:
    """Empty (``default`` for all), 6 (the same for all) or 6 n values, as n rows of 6."""
    k = len(values)
    if k == 0:
        return [np.array(default) for _ in range(n)]
    if k not in (6, 6 * n):
        raise InvalidTask(
            f"{name} has {k} values: give none, 6 (x y z rx ry rz, every waypoint) or 6 per "
            f"waypoint ({6 * n} for {n} waypoints)"
        )
    arr = (np.array([bool(v) for v in values]) if flags else finite(name, values)).reshape(-1, 6)
    return [arr[0 if len(arr) == 1 else i].copy() for i in range(n)]


def _max_step(goal, model) -> Optional[np.ndarray]:
    k = len(goal.max_joint_step)
    if k == 0:
        return None
    if k not in (1, model.nq):
        raise InvalidTask(
            f"max_joint_step has {k} values: give none (the default), 1 (every joint) or one per "
            f"free joint ({model.nq}: {shown(model.joint_names)}), rad | m"
        )
    step = finite("max_joint_step", goal.max_joint_step)
    bad = [i for i, v in enumerate(step) if v <= 0]
    if bad:
        raise InvalidTask(f"max_joint_step[{bad[0]}] is {step[bad[0]]}: must be > 0 (rad | m)")
    return step


def acceleration_range() -> Tuple[float, float]:
    """(lowest, highest) acceleration limit (rad/s^2 | m/s^2): ``path_max_acceleration``'s
    declared range, which a goal's ``max_acceleration`` is held to as well."""
    from .params import PARAMETERS

    spec = PARAMETERS["path_max_acceleration"]
    return float(spec.lo), float(spec.hi)


def check_path_max_acceleration(model, values) -> None:
    """InvalidTask unless the node's ``path_max_acceleration`` is empty, 1 value or one per free
    joint of ``model``: checked when the parameter is set and when the model changes, so that a
    value that would fail every later goal is refused where it is set."""
    given = list(values.get("path_max_acceleration") or [])
    if given and len(given) not in (1, model.nq):
        raise InvalidTask(
            f"path_max_acceleration has {len(given)} values: give none, 1 (every free joint) or "
            f"one per free joint ({model.nq}: {shown(list(model.joint_names))})"
        )


def _max_acceleration(goal, values, model) -> Optional[np.ndarray]:
    """The goal's acceleration limits, else the node's ``path_max_acceleration``; None: the
    defaults (``path.timing.DEFAULT_ACCELERATION``). Each within ``acceleration_range``. The
    parameter's length is checked again here (``check_path_max_acceleration`` refuses it when
    set)."""
    given = list(goal.max_acceleration) or list(values.get("path_max_acceleration") or [])
    name = "max_acceleration" if len(goal.max_acceleration) else "path_max_acceleration"
    if not given:
        return None
    if name == "path_max_acceleration" and len(given) not in (1, model.nq):
        raise InvalidTask(
            f"the node's path_max_acceleration has {len(given)} values: set it to none, 1 or "
            f"one per free joint ({model.nq}), or give the goal's max_acceleration"
        )
    acc = finite(name, given)
    lo, hi = acceleration_range()
    bad = [i for i, v in enumerate(acc) if not lo <= v <= hi]
    if bad:
        raise InvalidTask(
            f"{name}[{bad[0]}] is {acc[bad[0]]}: must be within [{lo:g}, {hi:g}] "
            "(rad/s^2 | m/s^2, the range of the path_max_acceleration parameter)"
        )
    return acc


def goal_budget(goal, default_budget: float) -> float:
    """The goal's time budget (s), or the node's ``path_time_budget`` for 0."""
    defaults = task_options.Defaults({"path_time_budget": default_budget}, options.PATH)
    return task_options.from_request(goal, defaults, ("time_budget",))["time_budget"]


def _waypoints(goal, poses, field: str, frames) -> List[Waypoint]:
    """The goal's waypoints: each pose of ``poses`` (the goal's ``field``) and its wrench in the
    model's base axes (``frames``: a conversions.Frames at the start), with the waypoint's
    fixed axes and axis tolerances. Raises InvalidTask naming the waypoint and field."""
    n = len(poses)
    fixed = _per_waypoint("fixed_axes", goal.fixed_axes, n, np.ones(6, dtype=bool), flags=True)
    tol = _per_waypoint("axis_tolerance", goal.axis_tolerance, n, np.zeros(6))
    if len(goal.wrenches) not in (1, n):
        raise InvalidTask(
            f"wrenches has {len(goal.wrenches)} entries: give 1 (every waypoint) or one per "
            f"waypoint ({n})"
        )
    default_frame = goal.path.header.frame_id.lstrip("/") if field == "path.poses" else ""
    waypoints = []
    for i, ps in enumerate(poses):
        where = f"{field}[{i}]"
        position, quat = conversions.pose_to_arrays(ps.pose, where)
        frame = ps.header.frame_id.lstrip("/") or default_frame
        position, quat = conversions.pose_in_base(
            position, quat, frame, frames, f"{where}.header.frame_id"
        )
        k = 0 if len(goal.wrenches) == 1 else i
        f, t = goal.wrenches[k].wrench.force, goal.wrenches[k].wrench.torque
        wrench = conversions.wrench_in_base(
            finite(f"wrenches[{k}].wrench", (f.x, f.y, f.z, t.x, t.y, t.z)),
            goal.wrenches[k].header.frame_id.lstrip("/"),
            frames,
            quat,
            f"wrenches[{k}].header.frame_id",
        )
        waypoints.append(Waypoint(position, quat, fixed[i], tol[i], wrench))
    return waypoints


def goal_to_path_task(
    goal,
    model,
    *,
    values: dict,
    default_weights: Optional[Sequence[float]],
    cell_obstacles: Sequence = (),
    q_start: Optional[np.ndarray],
) -> Tuple[PathTask, List[str]]:
    """The ``PathTask`` of a ComputeBestPath goal (module docstring) and notes for the result
    message (frame conversions). ``values``: the node's parameter values (``objective``,
    ``zeta1``, ``zeta2``, ``path_time_budget`` and the geometry defaults); ``q_start``: the start
    (``goal.initial`` or joint_states, resolved by the caller). Raises InvalidTask."""
    check_goal_limits(goal, conversions.name_limit(values))
    poses, field = _poses(goal)
    frames = conversions.Frames(model, q_start)
    waypoints = _waypoints(goal, poses, field, frames)
    path_objective = goal.path_objective.strip() or "sum"
    if path_objective not in PATH_OBJECTIVES:
        raise InvalidTask(
            f"path_objective {shown([path_objective])[1:-1]} is not one of {list(PATH_OBJECTIVES)}"
        )
    if goal.connect_start and q_start is None:
        raise InvalidTask(
            "connect_start is true but there is no start: initial is empty and no fresh "
            "joint_states were received"
        )
    defaults = task_options.Defaults(
        values, options.PATH, list(model.joint_names), default_weights, tuple(cell_obstacles)
    )
    given = task_options.from_request(goal, defaults, task_options.GEOMETRY)
    cell.check_obstacles(model, given["obstacles"])
    template = options.make(options.PATH, **task_options.from_request(goal, defaults, None, given))
    pt = PathTask(
        waypoints=waypoints,
        template=template,
        q_start=q_start,
        connect_start=bool(goal.connect_start),
        max_joint_step=_max_step(goal, model),
        path_objective=path_objective,
        max_acceleration=_max_acceleration(goal, values, model),
        free_joints_only=bool(goal.free_joints_only),
        approach=_approach(goal),
    )
    pt.validate(model)
    notes = [
        f"frame {f!r} moves with the robot: poses and wrench axes in it taken at the start"
        for f in frames.moving
    ]
    return pt, notes


def _approach(goal) -> bool:
    """The goal's approach: DEFAULT and ON -> True, OFF -> False; another value is refused."""
    allowed = (goal.APPROACH_DEFAULT, goal.APPROACH_ON, goal.APPROACH_OFF)
    if goal.approach not in allowed:
        raise InvalidTask(
            f"approach {goal.approach} is not one of {goal.APPROACH_DEFAULT} (default: on), "
            f"{goal.APPROACH_ON} (on), {goal.APPROACH_OFF} (off)"
        )
    return goal.approach != goal.APPROACH_OFF


def fill_result(
    res_msg,
    result,
    clearance=None,
    extra_message: str = "",
    timed=None,
    model=None,
    free_only=False,
):
    """Copy a ``PathResult`` (the path's ``PathClearance`` or None, its ``TimedPath`` or None
    and the model the trajectory's locked joints come from) into a ComputeBestPath result
    message (``ros/trajectory.py``)."""
    res_msg.success = bool(result.success)
    res_msg.status = int(result.status)
    res_msg.message = conversions.bounded_message(
        result.message + (("; " + extra_message) if extra_message else "")
    )
    trajectory.fill_trajectory(res_msg.trajectory, model, timed, free_only)
    if timed is None:
        res_msg.trajectory.joint_names = list(result.joint_names)
    trajectory.fill_timing(res_msg, result, timed if result.q is not None else None)
    if result.q is not None:
        res_msg.waypoint_costs = [float(c) for c in result.costs]
        res_msg.utilization = [float(v) for v in np.asarray(result.utilization).ravel()]
    res_msg.complete = bool(result.complete)
    res_msg.path_cost = float(result.path_cost)
    res_msg.follower_cost = float(result.follower_cost)
    res_msg.worst_waypoint = int(result.worst_waypoint)
    res_msg.worst_cost = float(result.worst_cost)
    if result.step is not None:
        res_msg.largest_step = float(result.step.size)
        res_msg.largest_step_joint = result.joint_names[result.step.joint]
        res_msg.largest_step_at = int(result.step.at)
    else:
        res_msg.largest_step, res_msg.largest_step_joint, res_msg.largest_step_at = NAN, "", -1
    if result.max_joint_step is not None:
        res_msg.max_joint_step = [float(v) for v in result.max_joint_step]
    fill_clearance(res_msg, clearance)
    res_msg.solve_time = float(result.solve_time_s)
    res_msg.approach_duration = float(timed.approach_duration) if timed is not None else 0.0
    return res_msg


def fill_clearance(res_msg, clearance) -> None:
    """The result's distance fields: checked (smallest distance, pair, waypoint) or not (NaN,
    empty, -1)."""
    res_msg.collision_checked = clearance is not None
    if clearance is None:
        res_msg.min_distance, res_msg.closest_pair, res_msg.min_distance_waypoint = NAN, [], -1
        return
    res_msg.min_distance = float(clearance.distance)
    res_msg.closest_pair = [clearance.name_a, clearance.name_b]
    res_msg.min_distance_waypoint = int(clearance.waypoint)


def error_result(res_msg, status: int, message: str):
    """A result without a path: ``status`` and ``message`` (bounded), the numbers NaN."""
    res_msg.success = False
    res_msg.status = int(status)
    res_msg.message = conversions.bounded_message(message)
    res_msg.complete = False
    for k in ("path_cost", "follower_cost", "worst_cost", "largest_step"):
        setattr(res_msg, k, NAN)
    res_msg.worst_waypoint = res_msg.largest_step_at = -1
    fill_clearance(res_msg, None)
    res_msg.timing_status = res_msg.TIMING_NOT_TIMED
    res_msg.duration = res_msg.limited_by_share = NAN
    res_msg.limited_by_from = res_msg.limited_by_to = -1
    return res_msg


def goal_from_path_task(pt: PathTask, joint_names: Sequence[str], time_budget: float = 0.0):
    """The ComputeBestPath goal that asks the node for ``pt`` (poses and wrenches in the base
    frame, the start ``pt.q_start`` as ``initial``, the task's geometry; the node adds its cell's
    obstacles), for clients, tests and tools. ``time_budget`` 0: the node's
    ``path_time_budget``."""
    from geometry_msgs.msg import PoseStamped, WrenchStamped

    from loadopt_interfaces.action import ComputeBestPath

    goal = ComputeBestPath.Goal()
    for wp, task in zip(pt.waypoints, pt.tasks):
        ps = PoseStamped()
        p, o = ps.pose.position, ps.pose.orientation
        p.x, p.y, p.z = (float(v) for v in task.position)
        o.x, o.y, o.z, o.w = (float(v) for v in task.orientation)
        goal.waypoints.append(ps)
    masks = [bool(v) for t in pt.tasks for v in t.fixed_axes]
    goal.fixed_axes = [] if all(masks) else masks
    tols = [float(v) for t in pt.tasks for v in t.axis_tolerance]
    goal.axis_tolerance = tols if any(tols) else []
    wrenches = [np.asarray(t.wrench, dtype=float) for t in pt.tasks]
    same = all(np.array_equal(w, wrenches[0]) for w in wrenches)
    for w in wrenches[:1] if same else wrenches:
        ws = WrenchStamped()
        f, t = ws.wrench.force, ws.wrench.torque
        f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in w)
        goal.wrenches.append(ws)
    task_options.to_request(goal, pt.template, options.PATH, skip=("time_budget",))
    goal.path_objective = pt.path_objective
    if pt.q_start is not None:
        goal.initial = _joint_state(joint_names, pt.q_start)
    goal.connect_start = bool(pt.connect_start)
    if pt.max_joint_step is not None:
        goal.max_joint_step = [float(v) for v in np.asarray(pt.max_joint_step).ravel()]
    goal.time_budget = float(time_budget)
    if pt.max_acceleration is not None:
        goal.max_acceleration = [float(v) for v in np.asarray(pt.max_acceleration).ravel()]
    goal.free_joints_only = bool(pt.free_joints_only)
    goal.approach = goal.APPROACH_DEFAULT if pt.approach else goal.APPROACH_OFF
    return goal


def _joint_state(names, positions):
    from sensor_msgs.msg import JointState

    return JointState(name=list(names), position=[float(v) for v in positions])
