"""ROS messages <-> numpy and the solver's types. The only module that knows both sides.

Frames: a request's pose and wrench may be given in any frame of the model; they are turned into
the model's base frame here (conventions of the solver: loadopt_ros/task.py). A frame that moves
with the robot is evaluated at the starting configuration, and the message says so.
"""

from typing import List, Optional, Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidTask
from ..model import RobotModel
from ..result import SolveResult, Status
from ..task import LoadTask

AXES = ("x", "y", "z", "rx", "ry", "rz")


def _finite(name: str, values: Sequence[float]) -> np.ndarray:
    arr = np.asarray(list(values), dtype=float)
    for i, v in enumerate(arr):
        if not np.isfinite(v):
            raise InvalidTask(f"{name}[{i}] is {v}: every value must be finite")
    return arr


def pose_to_arrays(pose) -> (np.ndarray, np.ndarray):
    """geometry_msgs/Pose -> (position (3,), quaternion x y z w (4,)), checked finite."""
    p = _finite("tcp_pose.pose.position", [pose.position.x, pose.position.y, pose.position.z])
    o = pose.orientation
    q = _finite("tcp_pose.pose.orientation", [o.x, o.y, o.z, o.w])
    n = float(np.linalg.norm(q))
    if n < 1e-9:
        raise InvalidTask(f"tcp_pose.pose.orientation {q.tolist()} is a zero quaternion")
    if abs(n - 1.0) > 1e-3:
        raise InvalidTask(
            f"tcp_pose.pose.orientation {q.tolist()} is not normalised (norm {n:.6g})"
        )
    return p, q / n


def wrench_to_array(wrench) -> np.ndarray:
    f, t = wrench.force, wrench.torque
    return _finite("wrench.wrench", [f.x, f.y, f.z, t.x, t.y, t.z])


def joint_state_positions(msg, joint_names: Sequence[str], what: str) -> np.ndarray:
    """Positions of ``joint_names`` out of a JointState (any order, extra joints ignored).

    Raises InvalidTask naming the missing joints or a bad value."""
    if len(msg.position) != len(msg.name):
        raise InvalidTask(f"{what}: {len(msg.name)} names but {len(msg.position)} positions")
    index = {n: i for i, n in enumerate(msg.name)}
    missing = [n for n in joint_names if n not in index]
    if missing:
        raise InvalidTask(f"{what} lacks the model joints {missing} (it has {list(msg.name)})")
    q = np.array([msg.position[index[n]] for n in joint_names], dtype=float)
    for n, v in zip(joint_names, q):
        if not np.isfinite(v):
            raise InvalidTask(f"{what}: position of {n!r} is {v}")
    return q


def frame_rotation_translation(model: RobotModel, frame: str, q: Optional[np.ndarray]):
    """(R, p) of ``frame`` in the base frame at q (neutral if q is None)."""
    qq = model.neutral() if q is None else q
    p, quat = model.frame_pose(qq, frame)
    R = pin.Quaternion(np.array(quat)).toRotationMatrix()
    return R, p


def frame_is_fixed(model: RobotModel, frame: str) -> bool:
    """True if ``frame`` does not move with any free joint (fixed to the base)."""
    m = model.pin_model
    fid = m.getFrameId(frame)
    return m.frames[fid].parentJoint == 0


def request_to_task(
    req,
    model: RobotModel,
    *,
    default_weights: Optional[Sequence[float]],
    default_objective: str,
    zeta1: float,
    zeta2: float,
    default_time_budget: float,
    q_start: Optional[np.ndarray],
) -> (LoadTask, List[str]):
    """Build the solver's LoadTask from a ComputeBestConfiguration request.

    Returns (task, notes): notes are remarks for the response message (frame conversions).
    Raises InvalidTask (or FrameNotFound) naming the bad field and value."""
    notes: List[str] = []
    frames = [f.name for f in model.pin_model.frames]
    base = model.base_frame

    # --- pose ---------------------------------------------------------------------------
    position, quat = pose_to_arrays(req.tcp_pose.pose)
    pose_frame = req.tcp_pose.header.frame_id.lstrip("/")
    if pose_frame not in ("", base):
        if pose_frame not in frames:
            raise InvalidTask(
                f"tcp_pose.header.frame_id {pose_frame!r} is not a frame of the model; "
                f"use '' or {base!r}, or one of {frames}"
            )
        R, p = frame_rotation_translation(model, pose_frame, q_start)
        position = R @ position + p
        Rq = R @ pin.Quaternion(quat).toRotationMatrix()
        quat = np.array(pin.Quaternion(Rq).coeffs())
        if not frame_is_fixed(model, pose_frame):
            notes.append(
                f"tcp_pose given in moving frame {pose_frame!r}: converted at the start "
                "configuration"
            )

    # --- wrench ---------------------------------------------------------------------------
    w = wrench_to_array(req.wrench.wrench)
    wframe = req.wrench.header.frame_id.lstrip("/")
    if wframe not in ("", base):
        if wframe == model.tcp_frame:
            R = pin.Quaternion(quat).toRotationMatrix()  # TCP axes at the desired pose
        elif wframe in frames:
            R, _ = frame_rotation_translation(model, wframe, q_start)
            if not frame_is_fixed(model, wframe):
                notes.append(
                    f"wrench axes of moving frame {wframe!r} taken at the start configuration"
                )
        else:
            raise InvalidTask(
                f"wrench.header.frame_id {wframe!r} is not a frame of the model; use '', "
                f"{base!r} or {model.tcp_frame!r}"
            )
        w = np.concatenate([R @ w[:3], R @ w[3:]])

    # --- weights ----------------------------------------------------------------------------
    names = list(model.joint_names)
    weights = None
    if len(req.joint_weights):
        wv = _finite("joint_weights", req.joint_weights)
        if len(req.joint_weight_names):
            if len(req.joint_weight_names) != len(wv):
                raise InvalidTask(
                    f"joint_weight_names has {len(req.joint_weight_names)} names but "
                    f"joint_weights has {len(wv)} values"
                )
            weights = np.zeros(len(names))
            for jn, v in zip(req.joint_weight_names, wv):
                if jn not in names:
                    raise InvalidTask(
                        f"joint_weight_names: {jn!r} is not a free joint of the model {names}"
                    )
                weights[names.index(jn)] = v
        else:
            if len(wv) != len(names):
                raise InvalidTask(
                    f"joint_weights has {len(wv)} values, the model has {len(names)} free "
                    f"joints {names} (or name them in joint_weight_names)"
                )
            weights = wv
    elif len(req.joint_weight_names):
        raise InvalidTask("joint_weight_names given without joint_weights")
    elif default_weights is not None and len(default_weights):
        weights = np.asarray(default_weights, dtype=float)
    if weights is not None:
        neg = [(names[i], float(v)) for i, v in enumerate(weights) if v < 0]
        if neg:
            raise InvalidTask(
                f"joint_weights: weight of {neg[0][0]!r} is {neg[0][1]}: weights must be >= 0"
            )

    # --- mask and tolerances ------------------------------------------------------------------
    fixed = np.array([bool(v) for v in req.fixed_axes], dtype=bool)
    tol = np.zeros(6)
    if len(req.axis_tolerance):
        if len(req.axis_tolerance) != 6:
            raise InvalidTask(
                f"axis_tolerance must be empty or have 6 values (x y z rx ry rz), "
                f"got {len(req.axis_tolerance)}"
            )
        tol = _finite("axis_tolerance", req.axis_tolerance)

    objective = req.objective.strip() or default_objective
    budget = float(req.time_budget)
    if not np.isfinite(budget) or budget < 0:
        raise InvalidTask(f"time_budget is {budget}: must be >= 0 s (0 = the node's default)")
    if budget == 0:
        budget = default_time_budget

    task = LoadTask(
        position=position,
        orientation=quat,
        wrench=w,
        fixed_axes=fixed,
        axis_tolerance=tol,
        joint_weights=weights,
        objective=objective,
        q_init=q_start,
        zeta1=zeta1,
        zeta2=zeta2,
        time_budget=budget,
    )
    task.validate(names)
    return task, notes


def fill_response(resp, result: SolveResult, stamp, extra_message: str = ""):
    """Copy a SolveResult into a ComputeBestConfiguration response."""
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
    return resp


def error_response(resp, status: Status, message: str):
    resp.success = False
    resp.status = int(status)
    resp.message = message
    for k in ("cost", "initial_cost", "worst_cost", "force_scale", "pose_error"):
        setattr(resp, k, float("nan"))
    return resp


def _f(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def joint_state_msg(
    msg_type,
    names: Sequence[str],
    positions: Sequence[float],
    efforts: Optional[Sequence[float]],
    stamp,
):
    msg = msg_type()
    msg.header.stamp = stamp
    msg.name = list(names)
    msg.position = [float(v) for v in positions]
    if efforts is not None:
        msg.effort = [float(v) for v in efforts]
    return msg


def request_message(
    position,
    orientation,
    wrench=(0.0,) * 6,
    fixed_axes=(True,) * 6,
    objective: str = "",
    initial: Optional[tuple] = None,
    time_budget: float = 0.0,
    axis_tolerance=(),
    joint_weights=(),
    joint_weight_names=(),
    pose_frame: str = "",
    wrench_frame: str = "",
):
    """A ComputeBestConfiguration request (the inverse of ``request_to_task``), for clients, tests
    and tools. ``initial``: (joint names, positions) or None (= the node uses joint_states)."""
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
    return req


def request_from_task(task: LoadTask, joint_names: Sequence[str]):
    """The request that asks the node for ``task`` (start ``task.q_init`` as ``initial``)."""
    return request_message(
        task.position,
        task.orientation,
        task.wrench,
        task.fixed_axes,
        task.objective,
        None if task.q_init is None else (joint_names, task.q_init),
        task.time_budget,
        task.axis_tolerance if np.any(task.axis_tolerance) else (),
        () if task.joint_weights is None else task.joint_weights,
    )
