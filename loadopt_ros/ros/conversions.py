"""ROS messages -> the solver's requests, and results -> responses: the one way in of a
ComputeBestConfiguration request, a ComputeBestPath goal and a Follow goal.

Each is read here once, at arrival (``read_request``, ``read_goal``, ``follow_task``): first its
bounds (lengths only, before any per-element work: ``request_rules``), then every value (a pose
finite and a unit quaternion, a wrench finite, masks, tolerances, waypoints) and last every option
by its request rule (``task_options.from_request``, with the node's parameters and the cell's
obstacles). The result is a ``loadopt_ros.request.TaskRequest`` / ``PathRequest`` of plain values;
what needs the model the request solves on (its start, its frames, the weights by joint name) is
done by ``loadopt_ros/request.py`` on that model.

Frames: a request's pose and wrench may be given in any link or fixed frame of the model; they
are turned into the model's base frame by ``loadopt_ros/frames.py``. A frame that moves with the
robot is evaluated at the starting configuration, and the message says so. TF is not consulted:
a frame outside the model (e.g. ``world`` of another tree) is an error.

Path goals (``srv_defs/action/ComputeBestPath.action``, docs/path.md "From ROS"): ``waypoints``
(PoseStamped[]), or ``path.poses`` when ``waypoints`` is empty (both given: an error; a pose's
empty frame is the path's ``header.frame_id``, then the base frame); ``fixed_axes`` /
``axis_tolerance``: empty, 6 values (every waypoint) or 6 per waypoint; ``wrenches``: 1 or one per
waypoint; ``path_objective`` empty = ``sum``; ``max_joint_step`` / ``max_acceleration`` (empty =
the node's ``path_max_acceleration``; each within its range ``ACCELERATION_RANGE``) checked
against the model's free joints by ``request.py``; ``approach`` DEFAULT / ON / OFF. At most
``path.spec.MAX_WAYPOINTS`` waypoints and wrenches, 6 per waypoint of ``fixed_axes`` /
``axis_tolerance``. Every error is an ``InvalidTask`` naming the field and the value (waypoint
indices 0-based, as in the goal); messages echo at most ``echo.MAX_SHOWN`` values of any input.
"""

from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .. import options, request_rules, rules
from ..arrays import Floats
from ..echo import MAX_MESSAGE, bounded_message, shown  # noqa: F401  (re-exported)
from ..collision import Obstacle
from ..exceptions import InvalidTask
from ..frames import model_frames  # noqa: F401  (re-exported)
from ..model import RobotModel
from ..options import MAX_ALTERNATIVES
from ..path import PathTask
from ..path.spec import MAX_WAYPOINTS, PATH_OBJECTIVES
from ..request import GivenPose, GivenWrench, PathRequest, TaskRequest, path_task_for, task_for
from ..request_rules import MAX_NAMES, MAX_TEXT, finite, name_limit, weights_by_name  # noqa: F401
from ..request_rules import check_pair_count
from ..result import SolveResult, Status
from ..task import LoadTask
from . import task_options
from .task_options import ServingView
from .params import PARAMETERS

AXES = rules.AXES
_ACC = PARAMETERS["path_max_acceleration"]
assert _ACC.lo is not None and _ACC.hi is not None  # a bounded parameter (ros/params.py)
ACCELERATION_RANGE = (float(_ACC.lo), float(_ACC.hi))  # rad/s^2 | m/s^2: the parameter's range


def check_request_limits(req: Any, max_names: int = MAX_NAMES) -> None:
    """Raise InvalidTask if an array or string of ``req`` exceeds the limits (``max_names``
    entries per array: ``name_limit``); only lengths are looked at."""
    fields = ("joint_weight_names", "joint_weights", "axis_tolerance")
    arrays = {name: (len(getattr(req, name)), max_names) for name in fields}
    for name in ("name", "position", "velocity", "effort"):
        arrays[f"initial.{name}"] = (len(getattr(req.initial, name)), max_names)
    arrays["arm_angle_limits"] = (len(req.arm_angle_limits), max_names)
    texts = {
        "objective": req.objective,
        "tcp_pose.header.frame_id": req.tcp_pose.header.frame_id,
        "wrench.header.frame_id": req.wrench.header.frame_id,
        "group": req.group,
    }
    texts.update({f"joint_weight_names[{i}]": n for i, n in enumerate(req.joint_weight_names)})
    texts.update({f"initial.name[{i}]": n for i, n in enumerate(req.initial.name)})
    request_rules.check_lengths(arrays, texts)
    n_alt = int(req.max_alternatives)
    if n_alt > MAX_ALTERNATIVES:
        raise InvalidTask(f"max_alternatives is {n_alt}: at most {MAX_ALTERNATIVES}")
    request_rules.check_obstacle_limits(req.obstacles)


def pose_to_arrays(pose: Any, where: str = "tcp_pose") -> Tuple[np.ndarray, np.ndarray]:
    """geometry_msgs/Pose -> (position (3,), quaternion x y z w (4,)), checked finite and unit
    (``rules.is_unit_norm``, then normalised); errors name ``<where>.pose.position`` /
    ``.orientation``."""
    p = finite(f"{where}.pose.position", [pose.position.x, pose.position.y, pose.position.z])
    o = pose.orientation
    q = finite(f"{where}.pose.orientation", [o.x, o.y, o.z, o.w])
    n = rules.quaternion_norm(q)
    if n < 1e-9:
        raise InvalidTask(f"{where}.pose.orientation {shown(q.tolist())} is a zero quaternion")
    if not rules.is_unit_norm(n):
        raise InvalidTask(
            f"{where}.pose.orientation {shown(q.tolist())} is not normalised (norm {n:.6g})"
        )
    return p, q / n


def _wrench(wrench: Any, where: str) -> np.ndarray:
    f, t = wrench.force, wrench.torque
    return finite(where, [f.x, f.y, f.z, t.x, t.y, t.z])


def _initial(msg: Any) -> Optional[Tuple[List[str], List[float]]]:
    return (list(msg.name), list(msg.position)) if len(msg.name) else None


def _task_request(
    req: Any, defaults: task_options.Defaults, given: Optional[Dict[str, Any]] = None
) -> TaskRequest:
    """The TaskRequest of ComputeBestConfiguration request ``req``: the pose, wrench, mask,
    tolerances, and last every option by its rule (``given``: options already resolved)."""
    position, quat = pose_to_arrays(req.tcp_pose.pose)
    pose = GivenPose(
        position, quat, req.tcp_pose.header.frame_id.lstrip("/"), "tcp_pose.header.frame_id"
    )
    w = _wrench(req.wrench.wrench, "wrench.wrench")
    wrench = GivenWrench(w, req.wrench.header.frame_id.lstrip("/"), "wrench.header.frame_id")
    fixed = np.array([bool(v) for v in req.fixed_axes], dtype=bool)
    tol = np.zeros(6)
    if len(req.axis_tolerance):
        if len(req.axis_tolerance) != 6:
            raise InvalidTask(
                f"axis_tolerance must be empty or have 6 values (x y z rx ry rz), "
                f"got {len(req.axis_tolerance)}"
            )
        tol = finite("axis_tolerance", req.axis_tolerance)
    weights = (list(req.joint_weights), list(req.joint_weight_names))
    initial = _initial(req.initial)
    opts = task_options.from_request(req, defaults, given=given, skip=task_options.DEFERRED)
    return TaskRequest(pose, wrench, fixed, tol, opts, weights, initial, req.group)


def read_request(req: Any, state: ServingView) -> TaskRequest:
    """The TaskRequest of a ComputeBestConfiguration request at its arrival, for the serving
    ``state`` (its parameter values, cell and model: the request's obstacles' frames and the
    collision pair count are checked against it). The bounds are ``check_request_limits``'."""
    assert state.serving is not None  # asked only of a node that serves (solving.py)
    tr = _task_request(req, task_options.Defaults(state.values, cell=state.cell))
    model, obstacles = state.serving.model, tr.options["obstacles"]
    request_rules.check_obstacles(model, obstacles[len(state.cell) :])
    if tr.options["collision"]:
        check_pair_count(model, len(obstacles))
    return tr


def request_to_task(
    req: Any,
    model: RobotModel,
    *,
    defaults: task_options.Defaults,
    q_start: Optional[np.ndarray],
    given: Optional[Dict[str, Any]] = None,
) -> Tuple[LoadTask, List[str]]:
    """The LoadTask of a ComputeBestConfiguration request on ``model`` from ``q_start`` and the
    notes for the response message (frame conversions), in one call (for tests and tools)."""
    tr = _task_request(req, defaults, given)
    return task_for(tr, model, q_start, defaults.default_weights)


def check_goal_limits(goal: Any, names: int = MAX_NAMES) -> None:
    """Raise InvalidTask if an array or string of ComputeBestPath ``goal`` exceeds the bounds
    (module docstring; ``names``: entries per name array, ``name_limit``). Only lengths."""
    n_max, initial = MAX_WAYPOINTS, goal.initial
    arrays = {
        "waypoints": (len(goal.waypoints), n_max),
        "path.poses": (len(goal.path.poses), n_max),
        "fixed_axes": (len(goal.fixed_axes), 6 * n_max),
        "axis_tolerance": (len(goal.axis_tolerance), 6 * n_max),
        "wrenches": (len(goal.wrenches), n_max),
        "joint_weight_names": (len(goal.joint_weight_names), names),
        "joint_weights": (len(goal.joint_weights), names),
        "max_joint_step": (len(goal.max_joint_step), names),
    }
    for name in ("name", "position", "velocity", "effort"):
        arrays[f"initial.{name}"] = (len(getattr(initial, name)), names)
    arrays["arm_angle_limits"] = (len(goal.arm_angle_limits), 2)
    arrays["max_acceleration"] = (len(goal.max_acceleration), names)
    texts = {
        "objective": goal.objective,
        "path_objective": goal.path_objective,
        "group": goal.group,
        "path.header.frame_id": goal.path.header.frame_id,
    }
    for key, seq in (("waypoints", goal.waypoints), ("path.poses", goal.path.poses)):
        texts.update({f"{key}[{i}].header.frame_id": p.header.frame_id for i, p in enumerate(seq)})
    for i, w in enumerate(goal.wrenches):
        texts[f"wrenches[{i}].header.frame_id"] = w.header.frame_id
    texts.update({f"joint_weight_names[{i}]": n for i, n in enumerate(goal.joint_weight_names)})
    texts.update({f"initial.name[{i}]": n for i, n in enumerate(initial.name)})
    request_rules.check_lengths(arrays, texts)
    request_rules.check_obstacle_limits(goal.obstacles)


def n_waypoints(goal: Any) -> int:
    """The goal's waypoint count (``waypoints``, else ``path.poses``)."""
    return len(goal.waypoints) or len(goal.path.poses)


def goal_budget(goal: Any, default_budget: float) -> float:
    """The goal's time budget (s), or the node's ``path_time_budget`` ``default_budget`` for 0."""
    opt = options.BY_NAME["time_budget"]
    values = {"path_time_budget": default_budget}
    return request_rules.budget(goal.time_budget, opt, options.PATH, values)


def _poses(goal: Any) -> Tuple[List[Any], str]:  # geometry_msgs PoseStamped messages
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


def _per_waypoint(
    name: str, values: Sequence[Any], n: int, default: np.ndarray, flags: bool = False
) -> List[np.ndarray]:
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


def _goal_poses(goal: Any) -> Tuple[List[GivenPose], List[GivenWrench]]:
    """The waypoint poses and the wrenches of ``goal`` as given (checked finite, unit)."""
    poses, field = _poses(goal)
    n = len(poses)
    if len(goal.wrenches) not in (1, n):
        raise InvalidTask(
            f"wrenches has {len(goal.wrenches)} entries: give 1 (every waypoint) or one per "
            f"waypoint ({n})"
        )
    default_frame = goal.path.header.frame_id.lstrip("/") if field == "path.poses" else ""
    given, wrenches = [], []
    for i, ps in enumerate(poses):
        where = f"{field}[{i}]"
        position, quat = pose_to_arrays(ps.pose, where)
        frame = ps.header.frame_id.lstrip("/") or default_frame
        given.append(GivenPose(position, quat, frame, f"{where}.header.frame_id"))
        if i < len(goal.wrenches):
            ws = goal.wrenches[i]
            w = _wrench(ws.wrench, f"wrenches[{i}].wrench")
            frame = ws.header.frame_id.lstrip("/")
            wrenches.append(GivenWrench(w, frame, f"wrenches[{i}].header.frame_id"))
    return given, wrenches


def _approach(goal: Any) -> bool:
    """The goal's approach: DEFAULT and ON -> True, OFF -> False; another value is refused."""
    allowed = (goal.APPROACH_DEFAULT, goal.APPROACH_ON, goal.APPROACH_OFF)
    if goal.approach not in allowed:
        raise InvalidTask(
            f"approach {goal.approach} is not one of {goal.APPROACH_DEFAULT} (default: on), "
            f"{goal.APPROACH_ON} (on), {goal.APPROACH_OFF} (off)"
        )
    return goal.approach != goal.APPROACH_OFF


def read_goal(
    goal: Any, values: dict, cell: Sequence[Obstacle] = (), given: Optional[dict] = None
) -> PathRequest:
    """The PathRequest of a ComputeBestPath goal (module docstring) with the node's parameter
    ``values`` and the cell's obstacles (``given``: options already resolved, e.g. the budget
    checked at acceptance); its bounds are ``check_goal_limits``'. InvalidTask."""
    poses, wrenches = _goal_poses(goal)
    n = len(poses)
    fixed = _per_waypoint("fixed_axes", goal.fixed_axes, n, np.ones(6, dtype=bool), flags=True)
    tol = _per_waypoint("axis_tolerance", goal.axis_tolerance, n, np.zeros(6))
    path_objective = goal.path_objective.strip() or "sum"
    if path_objective not in PATH_OBJECTIVES:
        raise InvalidTask(
            f"path_objective {shown([path_objective])[1:-1]} is not one of {list(PATH_OBJECTIVES)}"
        )
    own_acc = len(goal.max_acceleration)
    acc = list(goal.max_acceleration) or list(values.get("path_max_acceleration") or [])
    acc_name = "max_acceleration" if own_acc else "path_max_acceleration"
    approach, initial = _approach(goal), _initial(goal.initial)
    defaults = task_options.Defaults(values, options.PATH, cell=tuple(cell))
    opts = task_options.from_request(goal, defaults, given=given, skip=task_options.DEFERRED)
    weights = (list(goal.joint_weights), list(goal.joint_weight_names))
    return PathRequest(
        poses, wrenches, fixed, tol, opts, weights, list(goal.max_joint_step),
        (acc, acc_name, ACCELERATION_RANGE), path_objective, bool(goal.connect_start),
        bool(goal.free_joints_only), approach, initial, goal.group,
    )  # fmt: skip


def goal_to_path_task(
    goal: Any,
    model: RobotModel,
    *,
    values: Dict[str, Any],
    default_weights: Optional[Floats],
    cell_obstacles: Sequence[Obstacle] = (),
    q_start: Optional[np.ndarray],
) -> Tuple[PathTask, List[str]]:
    """The PathTask of a ComputeBestPath goal on ``model`` from ``q_start`` and the notes for
    the result message, in one call (bounds included; for tests and tools)."""
    check_goal_limits(goal, name_limit(values))
    pr = read_goal(goal, values, cell_obstacles)
    return path_task_for(pr, model, q_start, default_weights)


# a Follow goal's fields that go into its options request: the mask, the weights' names and every
# task option the Follow goal has a field for (options.py; time_budget and max_alternatives not)
MASK_FIELDS = ("fixed_axes", "axis_tolerance", "joint_weight_names")


def options_request(goal: Any, model: RobotModel, q_now: np.ndarray) -> Any:
    """A ComputeBestConfiguration request holding the goal's options, the TCP pose at q_now."""
    from loadopt_interfaces.srv import ComputeBestConfiguration

    req = ComputeBestConfiguration.Request()
    fields = goal.get_fields_and_field_types()
    for name in (*MASK_FIELDS, *options.NAMES):
        if name in fields:
            setattr(req, name, getattr(goal, name))
    if not any(bool(v) for v in goal.fixed_axes):
        req.fixed_axes = [True] * 6  # all false (the message default): every component held
    p, quat = model.tcp_pose(q_now)
    pose = req.tcp_pose.pose
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in p)
    o = pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in quat)
    return req


def follow_task(goal: Any, model: RobotModel, joint_state: Any, state: ServingView) -> LoadTask:
    """The options LoadTask of a Follow goal (the service's conversion, so every field means and
    is checked the same): the TCP pose at the latest ``joint_state`` (the model's neutral
    configuration without one), a zero wrench (both come from the streams each cycle), the
    ``state``'s parameter values, cell and default weights. InvalidTask naming a bad option."""
    q_now = model.neutral()
    if joint_state is not None:
        js = (joint_state.name, joint_state.position)
        q_now = request_rules.positions_by_name(*js, model.joint_names, "joint_states")
    req = options_request(goal, model, q_now)
    assert state.serving is not None  # the model came from it (follow_setup.follow_model)
    weights = state.serving.default_weights
    tr = _task_request(req, task_options.Defaults(state.values, cell=state.cell))
    request_rules.check_obstacles(model, tr.options["obstacles"][len(state.cell) :])
    return task_for(tr, model, q_now, weights)[0]


def fill_response(
    resp: Any, result: SolveResult, stamp: Any, extra_message: str = "", checked: bool = False
) -> Any:
    """Copy a SolveResult into a ComputeBestConfiguration response; ``checked``: the collision
    constraints were on (the distance report is filled)."""
    resp.success = bool(result.success)
    resp.status = int(result.status)
    resp.message = result.message + (("; " + extra_message) if extra_message else "")
    if result.q is not None:
        resp.configuration.header.stamp = stamp
        resp.configuration.name = list(result.joint_names)
        resp.configuration.position = [float(v) for v in result.q]
        if result.tau is not None:
            resp.configuration.effort = [float(v) for v in result.tau]
    resp.cost = _f(result.cost)
    resp.initial_cost = _f(result.initial_cost)
    resp.worst_cost = _f(result.worst_cost)
    resp.reduction = _f(result.reduction)
    resp.force_scale = _f(result.force_scale)
    if result.utilization is not None:
        resp.utilization = [float(v) for v in result.utilization]
    resp.pose_error = _f(result.pose_error)
    resp.solve_time = _f(result.solve_time_s)
    fill_alternatives(resp, result, stamp)
    fill_distances(resp, result, checked)
    return resp


def fill_distances(resp: Any, result: SolveResult, checked: bool) -> None:
    """The distance report: ``collision_checked`` and the answer's and the start's smallest
    signed distance (m) and closest pair (NaN and no names when not checked or not known; the
    answer's also when there is no configuration, as with NO_ADMISSIBLE_CONFIGURATION, whose
    message names the best candidate's pair)."""
    resp.collision_checked = bool(checked)
    answer = checked and result.q is not None
    resp.min_distance = _f(result.min_distance) if answer else float("nan")
    resp.start_min_distance = _f(result.start_min_distance) if checked else float("nan")
    resp.closest_pair = [str(n) for n in result.closest_pair if n] if answer else []
    resp.start_closest_pair = [str(n) for n in result.start_closest_pair if n] if checked else []


def fill_alternatives(resp: Any, result: SolveResult, stamp: Any) -> None:
    """``result.alternatives`` (NamedTuples q, tau, cost) into the response's ``alternatives``
    (JointState: names, positions, loads in effort) and ``alternative_costs``."""
    from sensor_msgs.msg import JointState

    alts = list(result.alternatives or [])
    resp.alternatives = [
        joint_state_msg(JointState, result.joint_names, a.q, a.tau, stamp) for a in alts
    ]
    resp.alternative_costs = [_f(a.cost) for a in alts]


def error_response(resp: Any, status: Status, message: str) -> Any:
    """``resp`` without a configuration: ``status``, ``message``, the numbers NaN."""
    resp.success = False
    resp.status = int(status)
    resp.message = message
    for k in ("cost", "initial_cost", "worst_cost", "force_scale", "pose_error"):
        setattr(resp, k, float("nan"))
    resp.collision_checked = False
    resp.min_distance = resp.start_min_distance = float("nan")
    resp.closest_pair, resp.start_closest_pair = [], []
    return resp


def _f(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def joint_state_msg(
    msg_type: Any,
    names: Sequence[str],
    positions: Floats,
    efforts: Optional[Floats],
    stamp: Any,
) -> Any:
    """A ``msg_type`` (JointState) of ``names``, ``positions`` and ``efforts`` at ``stamp``."""
    msg = msg_type()
    msg.header.stamp = stamp
    msg.name = list(names)
    msg.position = [float(v) for v in positions]
    if efforts is not None:
        msg.effort = [float(v) for v in efforts]
    return msg


def joint_state_positions(msg: Any, joint_names: Sequence[str], what: str) -> np.ndarray:
    """Positions of ``joint_names`` out of a JointState (any order, extra joints ignored);
    InvalidTask naming the missing joints or a bad value."""
    return request_rules.positions_by_name(msg.name, msg.position, joint_names, what)
