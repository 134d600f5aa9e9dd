"""``PathResult`` -> ComputeBestPath result, and the goal that asks for a ``PathTask`` (for
clients, tests and tools). The goal's way in (bounds, waypoints, frames, options) is
``ros/conversions.py`` (``read_goal``) and ``loadopt_ros/request.py`` (``path_task_for``); the
trajectory ``ros/trajectory.py``.
"""

from typing import TYPE_CHECKING, Any, Iterable, Optional, Sequence

import numpy as np

from .. import options
from ..arrays import Floats
from ..echo import bounded_message
from ..path import PathResult, PathTask
from . import task_options, trajectory
from .conversions import check_goal_limits, goal_budget, goal_to_path_task  # noqa: F401

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..path.clearance import PathClearance
    from ..path.timed import TimedPath

# ``res_msg`` below: a ComputeBestPath result message (generated, no type hints: Any)
NAN = float("nan")


def fill_result(
    res_msg: Any,  # a ComputeBestPath result (generated message, no type hints)
    result: PathResult,
    clearance: Optional["PathClearance"] = None,
    extra_message: str = "",
    timed: Optional["TimedPath"] = None,
    model: Optional["RobotModel"] = None,
    free_only: bool = False,
) -> Any:
    """Copy a ``PathResult`` (the path's ``PathClearance`` or None, its ``TimedPath`` or None
    and the model the trajectory's locked joints come from, needed with ``timed``) into a
    ComputeBestPath result message (``ros/trajectory.py``)."""
    res_msg.success = bool(result.success)
    res_msg.status = int(result.status)
    res_msg.message = bounded_message(
        result.message + (("; " + extra_message) if extra_message else "")
    )
    if timed is not None:
        assert model is not None, "a timed path's trajectory needs its model (locked joints)"
        trajectory.fill_trajectory(res_msg.trajectory, model, timed, free_only)
    else:
        res_msg.trajectory.points = []
        res_msg.trajectory.joint_names = list(result.joint_names)
    trajectory.fill_timing(res_msg, result, timed if result.q is not None else None)
    if result.q is not None:
        assert result.costs is not None  # a result with a path has its costs (path/report.py)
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


def fill_clearance(res_msg: Any, clearance: Optional["PathClearance"]) -> None:
    """The result's distance fields: checked (smallest distance, pair, waypoint) or not (NaN,
    empty, -1)."""
    res_msg.collision_checked = clearance is not None
    if clearance is None:
        res_msg.min_distance, res_msg.closest_pair, res_msg.min_distance_waypoint = NAN, [], -1
        return
    res_msg.min_distance = float(clearance.distance)
    res_msg.closest_pair = [clearance.name_a, clearance.name_b]
    res_msg.min_distance_waypoint = int(clearance.waypoint)


def error_result(res_msg: Any, status: int, message: str) -> Any:
    """A result without a path: ``status`` and ``message`` (bounded), the numbers NaN."""
    res_msg.success = False
    res_msg.status = int(status)
    res_msg.message = bounded_message(message)
    res_msg.complete = False
    for k in ("path_cost", "follower_cost", "worst_cost", "largest_step"):
        setattr(res_msg, k, NAN)
    res_msg.worst_waypoint = res_msg.largest_step_at = -1
    fill_clearance(res_msg, None)
    res_msg.timing_status = res_msg.TIMING_NOT_TIMED
    res_msg.duration = res_msg.limited_by_share = NAN
    res_msg.limited_by_from = res_msg.limited_by_to = -1
    return res_msg


def goal_from_path_task(
    pt: PathTask, joint_names: Sequence[str], time_budget: float = 0.0
) -> Any:  # a ComputeBestPath goal (generated message, no type hints)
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


def _joint_state(names: Iterable[str], positions: Floats) -> Any:  # a sensor_msgs JointState
    from sensor_msgs.msg import JointState

    return JointState(name=list(names), position=[float(v) for v in positions])
