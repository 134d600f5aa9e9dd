"""The path result's trajectory and timing fields (ComputeBestPath result, ``TimedPath`` ->
message).

``trajectory`` (trajectory_msgs/JointTrajectory) is what a ros2_controllers
JointTrajectoryController takes as it is: ``joint_names`` the free joints (model order), then,
unless the goal asked for the free joints only, the locked joints (the model's
``locked_joints``, in their order) held at their values with velocity 0; every point has
positions and velocities of that length, no accelerations, no effort; ``time_from_start``
strictly increasing from 0 (whole nanoseconds: a step that would round to the previous point's
time gets one more nanosecond). Not timed (``TIMING_NOT_TIMED``): no points.

Accelerations are left out on purpose: the time-optimal parameterisation's acceleration jumps
at the points (bang-bang), and with accelerations given a JointTrajectoryController
interpolates quintic through the jump values and overshoots the acceleration limit (1.57 times
it on examples/yumi_path_press_edge.yaml); with positions and velocities it interpolates cubic
Hermite, which reproduces the timed motion (``test/test_path_timing.py`` checks that cubic
interpolation against every limit).

The loads go to their own fields, rows of ``load_joint_names`` (the free joints), row-major:
``waypoint_loads`` (the static loads G + J^T w at each waypoint covered), ``point_loads`` (the
loads along the timed trajectory, M qdd + C qd + G + J^T w(s), at each point),
``waypoint_positions`` (the solved configurations). NaN in a limit field: no limit.
"""

from typing import TYPE_CHECKING, Any, Iterable, List, Optional

import numpy as np

from ..arrays import ArrayLike

if TYPE_CHECKING:
    from trajectory_msgs.msg import JointTrajectory

    from ..model import RobotModel
    from ..path import PathResult
    from ..path.timed import TimedPath

NAN = float("nan")


def _nanoseconds(times: Iterable[float]) -> List[int]:
    """Whole nanoseconds, strictly increasing."""
    ns = [int(round(float(t) * 1e9)) for t in times]
    for k in range(1, len(ns)):
        ns[k] = max(ns[k], ns[k - 1] + 1)
    return ns


def fill_trajectory(
    traj: "JointTrajectory", model: "RobotModel", timed: Optional["TimedPath"], free_only: bool
) -> None:
    """``traj`` (a JointTrajectory) from ``timed`` (module docstring)."""
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectoryPoint

    traj.points = []
    if timed is None or not timed.timed:
        traj.joint_names = [] if timed is None else list(timed.joint_names)
        return
    names, P, V, _ = timed.rows(model, free_only)
    assert P is not None and V is not None  # a timed path has both (path/timed.py)
    traj.joint_names = names
    for k, ns in enumerate(_nanoseconds(timed.times)):
        traj.points.append(
            JointTrajectoryPoint(
                positions=P[k].tolist(),
                velocities=V[k].tolist(),
                time_from_start=Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000),
            )
        )


def _flat(a: Optional[ArrayLike]) -> List[float]:
    return [] if a is None else [float(v) for v in np.asarray(a, dtype=float).ravel()]


def _nan_inf(a: ArrayLike) -> List[float]:
    return [float(v) if np.isfinite(v) else NAN for v in np.asarray(a, dtype=float)]


def fill_timing(res_msg: Any, path_result: "PathResult", timed: Optional["TimedPath"]) -> None:
    """The result's timing, loads and limits fields from ``timed`` (a ``TimedPath`` or None)."""
    res_msg.load_joint_names = list(path_result.joint_names)
    res_msg.waypoint_loads = _flat(path_result.tau)
    res_msg.waypoint_positions = _flat(path_result.q)
    if timed is None:
        res_msg.timing_status = res_msg.TIMING_NOT_TIMED
        res_msg.timing_message = "not timed" if path_result.q is not None else "no joint path"
        res_msg.duration, res_msg.limited_by_share = NAN, NAN
        res_msg.limited_by_from = res_msg.limited_by_to = -1
        return
    res_msg.timing_status = int(timed.status)
    res_msg.timing_message = timed.summary()[:4000]
    res_msg.duration = float(timed.duration)
    res_msg.waypoint_points = [int(i) for i in timed.waypoint_points]
    res_msg.point_loads = _flat(timed.loads)
    lim = timed.limits
    res_msg.velocity_limits = _nan_inf(lim.velocity)
    res_msg.acceleration_limits = _nan_inf(lim.acceleration)
    res_msg.effort_limits = _nan_inf(lim.effort)
    res_msg.effort_unconstrained_joints = timed.effort_unconstrained
    if timed.bindings:
        b = timed.bindings[0]
        res_msg.limited_by, res_msg.limited_by_joint = b.kind, timed.joint_names[b.joint]
        res_msg.limited_by_share = float(b.share)
        res_msg.limited_by_from, res_msg.limited_by_to = b.first_waypoint, b.last_waypoint
    else:
        res_msg.limited_by_share = NAN
        res_msg.limited_by_from = res_msg.limited_by_to = -1
