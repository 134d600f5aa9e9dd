"""A request of a front end as plain values, and the task it asks for on a model.

``ros/conversions.py`` reads a ComputeBestConfiguration request, a ComputeBestPath goal or a
Follow goal into a ``TaskRequest`` or ``PathRequest`` once, at arrival: every bound, every value
and every option by its request rule (``request_rules``) is checked there. What needs the model
the request solves on (its group's free joints, its held values, its pinocchio data) is done here
afterwards, on the model the request got:

- the start (``start_configuration``): the request's ``initial``, else the joint_states that were
  fresh at arrival, else none;
- the frames (``loadopt_ros/frames.py``): a pose or wrench in any frame of the model into base
  axes, a moving frame taken at the start (the notes say so);
- the weights by the model's joint names (``request_rules.joint_weights``); a path's joint steps
  and acceleration limits by its free joint count; then ``LoadTask.validate`` /
  ``PathTask.validate``.
"""

from typing import Any, Dict, List, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from . import options, request_rules
from .arrays import Floats
from .echo import shown
from .exceptions import InvalidTask, LoadoptError
from .frames import Frames, pose_in_base, wrench_in_base
from .model import RobotModel
from .path import PathTask, Waypoint
from .task import LoadTask

JointValues = Tuple[Sequence[str], Sequence[float]]  # (names, positions): a joint state


class GivenPose(NamedTuple):
    """A pose as given: position (3,) m, unit quaternion x y z w, its frame ("" = the base) and
    the field that gave it (for refusals)."""

    position: np.ndarray
    orientation: np.ndarray
    frame: str
    where: str


class GivenWrench(NamedTuple):
    """A wrench [F, M] (N, N m) in the axes of ``frame`` ("" = the base), and its field."""

    wrench: np.ndarray
    frame: str
    where: str


class TaskRequest(NamedTuple):
    """One solve as a request gave it: the pose, wrench, mask and tolerances (checked), every
    option but the weights (``options``: LoadTask keyword arguments), the weights as given
    (``weights``: values, names), the start as given (``initial``: names, positions; None) and
    the joint ``group`` ("" = the node's)."""

    pose: GivenPose
    wrench: GivenWrench
    fixed_axes: np.ndarray
    axis_tolerance: np.ndarray
    options: Dict[str, Any]
    weights: Tuple[Sequence[float], Sequence[str]]
    initial: Optional[JointValues]
    group: str


class PathRequest(NamedTuple):
    """One path as a goal gave it: waypoint poses, wrenches (1 or one per waypoint), per-waypoint
    masks and tolerances, the template's options but the weights, the weights, the joint steps
    and acceleration limits as given (checked against the model here), the start, the group."""

    poses: List[GivenPose]
    wrenches: List[GivenWrench]
    fixed_axes: List[np.ndarray]
    axis_tolerance: List[np.ndarray]
    options: Dict[str, Any]
    weights: Tuple[Sequence[float], Sequence[str]]
    max_joint_step: Sequence[float]
    max_acceleration: Tuple[Sequence[float], str, Tuple[float, float]]  # values, field, range
    path_objective: str
    connect_start: bool
    free_joints_only: bool
    approach: bool
    initial: Optional[JointValues]
    group: str


def bounded_frames(model: RobotModel, q_start: Optional[np.ndarray]) -> Frames:
    """The frame lookups of one request or goal (``frames.Frames``) whose refusals echo at most
    ``echo.MAX_SHOWN`` names."""
    return Frames(model, q_start, shown=shown)


def start_configuration(
    initial: Optional[JointValues],
    joint_state: Optional[JointValues],
    age: float,
    joint_names: Sequence[str],
    stale_s: float,
    what: Tuple[str, str, str, str],
) -> Tuple[Optional[np.ndarray], str, str]:
    """Returns (q or None, source, note): ``initial`` when it names joints, else the
    ``joint_state`` (``age`` s old at arrival) when fresh, else None. ``what``: (the initial's
    field, the moment, the text after the reason why there is no start, the text after a bad
    joint state's refusal), e.g. ("request.initial", "arrival", "started from the solver's own
    IK seeds", the same). A bad ``initial`` raises InvalidTask; a bad joint state only says so
    in the note."""
    field, moment, fallback, refused = what
    if initial is not None and len(initial[0]):
        q = request_rules.positions_by_name(*initial, joint_names, "initial")
        return q, field, ""
    if joint_state is None:
        return None, "", f"no joint_states received: {fallback}"
    if age > stale_s:
        return (
            None,
            "",
            f"joint_states are stale ({age:.2f} s old > stale_joint_states_s {stale_s} s): "
            f"{fallback}",
        )
    try:
        q = request_rules.positions_by_name(*joint_state, joint_names, "joint_states")
    except LoadoptError as exc:
        return None, "", f"{exc}: {refused}"
    return q, f"joint_states (age {age:.3f} s at {moment})", ""


def task_for(
    req: TaskRequest,
    model: RobotModel,
    q_start: Optional[np.ndarray],
    default_weights: Optional[Floats],
) -> Tuple[LoadTask, List[str]]:
    """Returns (the LoadTask of ``req`` on ``model``, notes for the response message: frame
    conversions); ``default_weights``: the node's for the model (None: all 1)."""
    notes: List[str] = []
    frames = bounded_frames(model, q_start)
    pose = req.pose
    position, quat = pose_in_base(pose.position, pose.orientation, pose.frame, frames, pose.where)
    if frames.is_moving(pose.frame):
        notes.append(
            f"tcp_pose given in moving frame {pose.frame!r}: converted at the start configuration"
        )
    w = req.wrench
    wrench = wrench_in_base(w.wrench, w.frame, frames, quat, w.where)
    if w.frame != model.tcp_frame and frames.is_moving(w.frame):
        notes.append(f"wrench axes of moving frame {w.frame!r} taken at the start configuration")
    names = list(model.joint_names)
    weights = request_rules.joint_weights(*req.weights, names, default_weights)
    task = LoadTask(
        position=position,
        orientation=quat,
        wrench=wrench,
        fixed_axes=req.fixed_axes,
        axis_tolerance=req.axis_tolerance,
        q_init=q_start,
        joint_weights=weights,
        **req.options,
    )
    task.validate(names)
    return task, notes


def _waypoints(req: PathRequest, frames: Frames) -> List[Waypoint]:
    out = []
    for i, pose in enumerate(req.poses):
        position, quat = pose_in_base(
            pose.position, pose.orientation, pose.frame, frames, pose.where
        )
        w = req.wrenches[0 if len(req.wrenches) == 1 else i]
        wrench = wrench_in_base(w.wrench, w.frame, frames, quat, w.where)
        out.append(Waypoint(position, quat, req.fixed_axes[i], req.axis_tolerance[i], wrench))
    return out


def _max_step(given: Sequence[float], model: RobotModel) -> Optional[np.ndarray]:
    k = len(given)
    if k == 0:
        return None
    if k not in (1, model.nq):
        raise InvalidTask(
            f"max_joint_step has {k} values: give none (the default), 1 (every joint) or one per "
            f"free joint ({model.nq}: {shown(model.joint_names)}), rad | m"
        )
    step = request_rules.finite("max_joint_step", given)
    bad = [i for i, v in enumerate(step) if v <= 0]
    if bad:
        raise InvalidTask(f"max_joint_step[{bad[0]}] is {step[bad[0]]}: must be > 0 (rad | m)")
    return step


def max_acceleration(
    given: Sequence[float], name: str, bounds: Tuple[float, float], model: RobotModel
) -> Optional[np.ndarray]:
    """Returns the acceleration limits (rad/s^2 | m/s^2) ``given`` in field ``name`` (the goal's
    ``max_acceleration`` or the node's ``path_max_acceleration``), None for none (the defaults
    by joint type); each within ``bounds``, the parameter's length checked against ``model``."""
    if not len(given):
        return None
    if name == "path_max_acceleration" and len(given) not in (1, model.nq):
        raise InvalidTask(
            f"the node's path_max_acceleration has {len(given)} values: set it to none, 1 or "
            f"one per free joint ({model.nq}), or give the goal's max_acceleration"
        )
    acc = request_rules.finite(name, given)
    lo, hi = bounds
    bad = [i for i, v in enumerate(acc) if not lo <= v <= hi]
    if bad:
        raise InvalidTask(
            f"{name}[{bad[0]}] is {acc[bad[0]]}: must be within [{lo:g}, {hi:g}] "
            "(rad/s^2 | m/s^2, the range of the path_max_acceleration parameter)"
        )
    return acc


def check_path_max_acceleration(model: RobotModel, values: Dict[str, Any]) -> None:
    """InvalidTask unless the node's ``path_max_acceleration`` is empty, 1 value or one per free
    joint of ``model``: checked when the parameter is set and when the model changes, so that a
    value that would fail every later goal is refused where it is set."""
    given = list(values.get("path_max_acceleration") or [])
    if given and len(given) not in (1, model.nq):
        raise InvalidTask(
            f"path_max_acceleration has {len(given)} values: give none, 1 (every free joint) or "
            f"one per free joint ({model.nq}: {shown(list(model.joint_names))})"
        )


def path_task_for(
    req: PathRequest,
    model: RobotModel,
    q_start: Optional[np.ndarray],
    default_weights: Optional[Floats],
) -> Tuple[PathTask, List[str]]:
    """Returns (the PathTask of ``req`` on ``model``, notes for the result message: the frames
    that move with the robot)."""
    frames = bounded_frames(model, q_start)
    waypoints = _waypoints(req, frames)
    if req.connect_start and q_start is None:
        raise InvalidTask(
            "connect_start is true but there is no start: initial is empty and no fresh "
            "joint_states were received"
        )
    request_rules.check_obstacles(model, req.options["obstacles"])
    weights = request_rules.joint_weights(*req.weights, list(model.joint_names), default_weights)
    template = options.make(options.PATH, joint_weights=weights, **req.options)
    pt = PathTask(
        waypoints=waypoints,
        template=template,
        q_start=q_start,
        connect_start=req.connect_start,
        max_joint_step=_max_step(req.max_joint_step, model),
        path_objective=req.path_objective,
        max_acceleration=max_acceleration(*req.max_acceleration, model),
        free_joints_only=req.free_joints_only,
        approach=req.approach,
    )
    pt.validate(model)
    notes = [
        f"frame {f!r} moves with the robot: poses and wrench axes in it taken at the start"
        for f in frames.moving
    ]
    return pt, notes
