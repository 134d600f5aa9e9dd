"""ROS messages <-> numpy and the solver's types. The only module that knows both sides.

Frames: a request's pose and wrench may be given in any link or fixed frame of the model; they
are turned into the model's base frame by ``loadopt_ros/frames.py`` (the geometry, for every
front end). A frame that moves with the robot is evaluated at the starting configuration, and the
message says so. TF is not consulted: a frame outside the model (e.g. ``world`` of another tree)
is an error.

Limits: ``check_request_limits`` bounds every array and string of a request before any
per-element work (``MAX_NAMES`` entries, ``MAX_TEXT`` characters; obstacles: ``cell``'s
bounds), and messages echo at most ``text.MAX_SHOWN`` values of any input ("…(N more)").

Options (objective, weights, budget, collision switch and margin, obstacles, arm angle limits,
alternatives; zeta1 and zeta2 from the node): ``task_options.from_request`` turns the request's
fields into LoadTask arguments; ``fill_response`` reports the distances.
"""

import re
from typing import List, Optional, Sequence

import numpy as np

from .. import frames, rules
from ..exceptions import InvalidTask
from ..frames import model_frames, pose_in_base, wrench_in_base  # noqa: F401  (re-exported)
from ..model import RobotModel
from ..options import MAX_ALTERNATIVES
from ..result import SolveResult, Status
from ..task import LoadTask
from . import task_options
from .cell import check_obstacle_limits
from .text import duplicates, shown

AXES = rules.AXES
MAX_NAMES = 256  # entries of any array in a request (joint names, weights, positions)
MAX_TEXT = 256  # characters of a joint or frame name, and of the objective
MAX_MESSAGE = 4000  # characters of a response message


def name_limit(values) -> int:
    """Entries allowed in a request's name arrays for the node's parameter ``values``:
    ``MAX_NAMES``, or ``max_joints`` when that is larger (a model of 300 joints takes requests
    naming all of them)."""
    return max(MAX_NAMES, int(values.get("max_joints", 0) or 0))


def check_request_limits(req, max_names: int = MAX_NAMES) -> None:
    """Raise InvalidTask if an array or string of ``req`` exceeds the limits (``max_names``
    entries per array: ``name_limit``); only lengths are looked at, so a huge request costs
    nothing more than its transport."""
    arrays = {
        "joint_weight_names": req.joint_weight_names,
        "joint_weights": req.joint_weights,
        "axis_tolerance": req.axis_tolerance,
        "initial.name": req.initial.name,
        "initial.position": req.initial.position,
        "initial.velocity": req.initial.velocity,
        "initial.effort": req.initial.effort,
        "arm_angle_limits": req.arm_angle_limits,
    }
    for name, arr in arrays.items():
        if len(arr) > max_names:
            raise InvalidTask(f"{name} has {len(arr)} entries: at most {max_names}")
    texts = {
        "objective": req.objective,
        "tcp_pose.header.frame_id": req.tcp_pose.header.frame_id,
        "wrench.header.frame_id": req.wrench.header.frame_id,
        "group": req.group,
    }
    texts.update({f"joint_weight_names[{i}]": n for i, n in enumerate(req.joint_weight_names)})
    texts.update({f"initial.name[{i}]": n for i, n in enumerate(req.initial.name)})
    for name, text in texts.items():
        if len(text) > MAX_TEXT:
            raise InvalidTask(f"{name} has {len(text)} characters: at most {MAX_TEXT}")
    n_alt = int(req.max_alternatives)
    if n_alt > MAX_ALTERNATIVES:
        raise InvalidTask(f"max_alternatives is {n_alt}: at most {MAX_ALTERNATIVES}")
    check_obstacle_limits(req.obstacles)


def _no_duplicates(what: str, names: Sequence[str]) -> None:
    dup = duplicates(names)
    if dup:
        raise InvalidTask(f"{what} names a joint more than once: {shown(dup)}")


_NUMPY_REPR = re.compile(r"np\.(?:float|int|uint|bool)\w*\(([^()]*)\)")


def bounded_message(text: str, limit: int = MAX_MESSAGE) -> str:
    """``text`` without numpy reprs (``np.float64(0.5)`` -> ``0.5``), cut to ``limit``
    characters, saying how many were left out."""
    text = re.sub(r"np\.(True|False)_", r"\1", _NUMPY_REPR.sub(r"\1", text))
    if len(text) <= limit:
        return text
    return text[:limit] + f"…({len(text) - limit} more characters)"


def finite(name: str, values: Sequence[float]) -> np.ndarray:
    """``values`` as a float array; InvalidTask naming ``name[i]`` of the first non-finite one."""
    arr = np.asarray(list(values), dtype=float)
    for i, v in enumerate(arr):
        if not np.isfinite(v):
            raise InvalidTask(f"{name}[{i}] is {v}: every value must be finite")
    return arr


def weights_by_name(values: np.ndarray, weight_names: Sequence[str], names: Sequence[str]):
    """The weight of each of ``names`` (the model's free joints) from ``values`` (checked finite
    by the caller), given for ``weight_names``: one each, no duplicates, every one a free joint
    (a joint not named gets 0); with no ``weight_names``, one value per joint in model order.
    InvalidTask naming the mismatch."""
    names = list(names)
    if len(weight_names) == 0:
        if len(values) != len(names):
            raise InvalidTask(
                f"joint_weights has {len(values)} values, the model has {len(names)} free "
                f"joints {shown(names)} (or name them in joint_weight_names)"
            )
        return values
    if len(weight_names) != len(values):
        raise InvalidTask(
            f"joint_weight_names has {len(weight_names)} names but "
            f"joint_weights has {len(values)} values"
        )
    _no_duplicates("joint_weight_names", weight_names)
    weights = np.zeros(len(names))
    for jn, v in zip(weight_names, values):
        if jn not in names:
            raise InvalidTask(
                f"joint_weight_names: {shown([jn])[1:-1]} is not a free joint of the "
                f"model {shown(names)}"
            )
        weights[names.index(jn)] = v
    return weights


def pose_to_arrays(pose, where: str = "tcp_pose") -> (np.ndarray, np.ndarray):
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


def wrench_to_array(wrench) -> np.ndarray:
    f, t = wrench.force, wrench.torque
    return finite("wrench.wrench", [f.x, f.y, f.z, t.x, t.y, t.z])


def joint_state_positions(msg, joint_names: Sequence[str], what: str) -> np.ndarray:
    """Positions of ``joint_names`` out of a JointState (any order, extra joints ignored).

    Raises InvalidTask naming the missing joints or a bad value."""
    if len(msg.position) != len(msg.name):
        raise InvalidTask(f"{what}: {len(msg.name)} names but {len(msg.position)} positions")
    _no_duplicates(what, msg.name)
    index = {n: i for i, n in enumerate(msg.name)}
    missing = [n for n in joint_names if n not in index]
    if missing:
        raise InvalidTask(
            f"{what} lacks the model joints {shown(missing)} (it has {shown(msg.name)})"
        )
    q = np.array([msg.position[index[n]] for n in joint_names], dtype=float)
    for n, v in zip(joint_names, q):
        if not np.isfinite(v):
            raise InvalidTask(f"{what}: position of {n!r} is {v}")
    return q


class Frames(frames.Frames):
    """``frames.Frames`` whose refusals echo at most ``text.MAX_SHOWN`` names (``shown``): the
    frame lookups of one request or goal."""

    def __init__(self, model: RobotModel, q_start: Optional[np.ndarray]):
        super().__init__(model, q_start, shown=shown)


def joint_weights(msg, names: Sequence[str], default_weights) -> Optional[np.ndarray]:
    """The weights of a request or goal (``joint_weights`` / ``joint_weight_names``), or the
    node's defaults when none are given (None: every joint 1); InvalidTask for a negative one."""
    weights = None
    if len(msg.joint_weights):
        wv = finite("joint_weights", msg.joint_weights)
        weights = weights_by_name(wv, msg.joint_weight_names, names)
    elif len(msg.joint_weight_names):
        raise InvalidTask("joint_weight_names given without joint_weights")
    elif default_weights is not None and len(default_weights):
        weights = np.asarray(default_weights, dtype=float)
    if weights is not None:
        neg = [(names[i], float(v)) for i, v in enumerate(weights) if v < 0]
        if neg:
            raise InvalidTask(
                f"joint_weights: weight of {neg[0][0]!r} is {neg[0][1]}: weights must be >= 0"
            )
    return weights


def request_to_task(
    req,
    model: RobotModel,
    *,
    defaults: "task_options.Defaults",
    q_start: Optional[np.ndarray],
    given: Optional[dict] = None,
) -> (LoadTask, List[str]):
    """Build the solver's LoadTask from a ComputeBestConfiguration request: the pose and wrench
    (in base axes), the mask, the start ``q_start`` and every option by its request rule
    (``task_options.from_request`` with ``defaults``, the model's joint names filled in;
    ``given``: options already resolved, e.g. the geometry checked before the queue).

    Returns (task, notes): notes are remarks for the response message (frame conversions).
    Raises InvalidTask (or FrameNotFound) naming the bad field and value."""
    notes: List[str] = []
    frames = Frames(model, q_start)
    names = list(model.joint_names)

    # --- pose and wrench ------------------------------------------------------------------
    position, quat = pose_to_arrays(req.tcp_pose.pose)
    pose_frame = req.tcp_pose.header.frame_id.lstrip("/")
    position, quat = pose_in_base(position, quat, pose_frame, frames, "tcp_pose.header.frame_id")
    if frames.is_moving(pose_frame):
        notes.append(
            f"tcp_pose given in moving frame {pose_frame!r}: converted at the start configuration"
        )
    wframe = req.wrench.header.frame_id.lstrip("/")
    w = wrench_in_base(
        wrench_to_array(req.wrench.wrench), wframe, frames, quat, "wrench.header.frame_id"
    )
    if wframe != model.tcp_frame and frames.is_moving(wframe):
        notes.append(f"wrench axes of moving frame {wframe!r} taken at the start configuration")

    # --- mask and tolerances ------------------------------------------------------------------
    fixed = np.array([bool(v) for v in req.fixed_axes], dtype=bool)
    tol = np.zeros(6)
    if len(req.axis_tolerance):
        if len(req.axis_tolerance) != 6:
            raise InvalidTask(
                f"axis_tolerance must be empty or have 6 values (x y z rx ry rz), "
                f"got {len(req.axis_tolerance)}"
            )
        tol = finite("axis_tolerance", req.axis_tolerance)

    opts = task_options.from_request(req, defaults._replace(names=names), given=given)
    task = LoadTask(
        position=position,
        orientation=quat,
        wrench=w,
        fixed_axes=fixed,
        axis_tolerance=tol,
        q_init=q_start,
        **opts,
    )
    task.validate(names)
    return task, notes


def fill_response(
    resp, result: SolveResult, stamp, extra_message: str = "", checked: bool = False
):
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


def fill_distances(resp, result: SolveResult, checked: bool) -> None:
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


def fill_alternatives(resp, result: SolveResult, stamp) -> None:
    """``result.alternatives`` (NamedTuples q, tau, cost) into the response's ``alternatives``
    (JointState: names, positions, loads in effort) and ``alternative_costs``."""
    from sensor_msgs.msg import JointState

    alts = list(result.alternatives or [])
    resp.alternatives = [
        joint_state_msg(JointState, result.joint_names, a.q, a.tau, stamp) for a in alts
    ]
    resp.alternative_costs = [_f(a.cost) for a in alts]


def error_response(resp, status: Status, message: str):
    resp.success = False
    resp.status = int(status)
    resp.message = message
    for k in ("cost", "initial_cost", "worst_cost", "force_scale", "pose_error"):
        setattr(resp, k, float("nan"))
    resp.collision_checked = False
    resp.min_distance = resp.start_min_distance = float("nan")
    resp.closest_pair, resp.start_closest_pair = [], []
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
