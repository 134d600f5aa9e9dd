"""Requests for clients, tests and tools: ``request_message`` builds a ComputeBestConfiguration
request from plain values, ``request_from_task`` the one that asks the node for a ``LoadTask``
(the inverse of ``conversions.request_to_task``)."""

from typing import Any, Iterable, Optional, Sequence, Tuple

import numpy as np

from ..collision import Obstacle
from ..task import LoadTask
from . import task_options
from .task_options import obstacle_to_msg

# the requests returned below are ComputeBestConfiguration requests (generated, no type hints: Any)


def request_message(
    position: Iterable[float],
    orientation: Iterable[float],
    wrench: Iterable[float] = (0.0,) * 6,
    fixed_axes: Iterable[bool] = (True,) * 6,
    objective: str = "",
    initial: Optional[Tuple[Iterable[str], Iterable[float]]] = None,
    time_budget: float = 0.0,
    axis_tolerance: Iterable[float] = (),
    joint_weights: Iterable[float] = (),
    joint_weight_names: Iterable[str] = (),
    pose_frame: str = "",
    wrench_frame: str = "",
    max_alternatives: int = 0,
    collision: Optional[bool] = None,
    collision_margin: float = -1.0,
    obstacles: Iterable[Obstacle] = (),
    arm_angle_limits: Iterable[float] = (),
    group: str = "",
) -> Any:  # a ComputeBestConfiguration request (generated message, no type hints)
    """A ComputeBestConfiguration request (the inverse of ``request_to_task``), for clients, tests
    and tools. ``initial``: (joint names, positions) or None (= the node uses joint_states).
    ``collision``: None = COLLISION_DEFAULT, True / False = COLLISION_ON / OFF;
    ``collision_margin`` < 0 = the node's; ``obstacles``: ``collision.Obstacle`` objects;
    ``arm_angle_limits``: () = the node's, (min, max) rad; ``group``: "" = the node's."""
    from loadopt_interfaces.srv import ComputeBestConfiguration
    from sensor_msgs.msg import JointState

    req = ComputeBestConfiguration.Request()
    req.tcp_pose.header.frame_id = pose_frame
    p, o = req.tcp_pose.pose.position, req.tcp_pose.pose.orientation
    p.x, p.y, p.z = (float(v) for v in position)
    o.x, o.y, o.z, o.w = (float(v) for v in orientation)
    req.fixed_axes = [bool(v) for v in fixed_axes]
    req.wrench.header.frame_id = wrench_frame
    f, t = req.wrench.wrench.force, req.wrench.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in wrench)
    req.objective = objective
    if initial is not None:
        names, positions = initial
        req.initial = JointState(name=list(names), position=[float(v) for v in positions])
    req.time_budget = float(time_budget)
    req.axis_tolerance = [float(v) for v in axis_tolerance]
    req.joint_weights = [float(v) for v in joint_weights]
    req.joint_weight_names = list(joint_weight_names)
    req.max_alternatives = int(max_alternatives)
    req.collision = {
        None: req.COLLISION_DEFAULT,
        True: req.COLLISION_ON,
        False: req.COLLISION_OFF,
    }[collision]
    req.collision_margin = float(collision_margin)
    req.obstacles = [obstacle_to_msg(ob) for ob in obstacles]
    req.arm_angle_limits = [float(v) for v in arm_angle_limits]
    req.group = group
    return req


def request_from_task(task: LoadTask, joint_names: Sequence[str], geometry: bool = False) -> Any:
    """The request that asks the node for ``task`` (start ``task.q_init`` as ``initial``): its
    pose, mask and wrench, and its options by their request rules (``task_options.to_request``;
    zeta1 and zeta2 are the node's). Without ``geometry`` the collision switch, margin,
    obstacles and arm angle limits are left to the node's parameters; with it they are the
    task's (no arm-angle bound goes out as [-pi, pi], for a node that has no cell obstacles)."""
    req = request_message(
        task.position,
        task.orientation,
        task.wrench,
        task.fixed_axes,
        initial=None if task.q_init is None else (joint_names, task.q_init),
        axis_tolerance=task.axis_tolerance if np.any(task.axis_tolerance) else (),
    )
    skip = () if geometry else task_options.GEOMETRY
    return task_options.to_request(req, task, skip=skip, whole_circle=True)
