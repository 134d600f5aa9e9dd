"""The node's parameters: names, types, defaults, ranges, descriptions, and the validators.

``PARAMETERS`` is the one table (name: ``Spec``). Model parameters rebuild the robot model
(``build_serving_model``), log parameters reopen the log, the rest are checked by
``check_values``. Every value a DDS peer can set is checked here *before* it is used: types
(an integer is accepted for a double), ranges, the URDF's size and joint count (before pinocchio
sees it), loads that stay finite, a ``zeta1`` that leaves every joint a range, a writable
``log_dir`` (``param_files.probe_log_dir``). The task options' parameters (objective, zeta1,
zeta2, the budgets, the collision and arm-angle defaults) come from ``loadopt_ros/options.py``.
No rclpy here except the parameter type constants. Where the model comes from
(URDF, SRDF, the cell file) and how it is built is ``model_source``; what messages echo of a
value is ``text``.
"""

import copy
import math
from typing import Any, Dict, List, Mapping, NamedTuple, Optional, Protocol, Tuple

from rcl_interfaces.msg import ParameterType

from .. import objectives, options, rules
from ..exceptions import InvalidTask
from .markers import frame_prefix_problem
from ..echo import plain, shown


class Valued(Protocol):
    """What ``raw_values`` reads of a parameter: rclpy's Parameter, a parameter file's value."""

    @property
    def value(self) -> object:
        """The plain Python value (None: not set)."""
        ...


NODE_NAME = "loadopt_node"
P = ParameterType
MiB = 2**20


class Spec(NamedTuple):
    """One parameter: ROS type, default, description (with units), inclusive range (numbers),
    and whether it is fixed at start-up (``read_only``: limits a peer must not raise)."""

    ptype: int
    default: object
    text: str
    lo: Optional[float] = None
    hi: Optional[float] = None
    read_only: bool = False


PARAMETERS: Dict[str, Spec] = {
    "robot_description": Spec(
        P.PARAMETER_STRING,
        "",
        "URDF XML of the robot (the ROS convention; XML only, a path goes in robot_model). "
        "Empty: the robot_description topic, else robot_model.",
    ),
    "robot_model": Spec(
        P.PARAMETER_STRING,
        "yumi_right",
        "shipped model name (yumi_right, yumi, gantry, ur5e_track) or the path of a URDF file "
        "(a regular file of at most max_urdf_bytes); used when no robot_description is given",
    ),
    "robot_description_semantic": Spec(
        P.PARAMETER_STRING,
        "",
        "SRDF of the robot (the MoveIt convention), as XML or a path to the .srdf file: its "
        "disable_collisions pairs are not checked. Empty: the robot_description_semantic "
        "topic's latest message (XML only), else the shipped model's "
        "robots/<name>.srdf with robot_model, else the automatic pair rule (MoveIt's Adjacent, "
        "Default, Always, plus pairs closer than the collision margin in nearly every "
        "configuration of a fixed sample; `loadopt srdf URDF` writes it)",
    ),
    "cell_obstacles_file": Spec(
        P.PARAMETER_STRING,
        "",
        "YAML file of the cell's static obstacles (key obstacles: a list in the task file's "
        "form, docs/collision.md), read when set; empty = none. Frames and touch_links must be "
        "of the model",
    ),
    "base_frame": Spec(
        P.PARAMETER_STRING,
        "",
        "frame whose axes every task vector uses; empty = the shipped model's, else the URDF root",
    ),
    "tcp_frame": Spec(
        P.PARAMETER_STRING, "", "TCP frame; empty = the shipped model's (required with a URDF)"
    ),
    "locked_joints.names": Spec(
        P.PARAMETER_STRING_ARRAY,
        [],
        "joints held at locked_joints.positions (gripper fingers, the other arm); "
        "empty = the shipped model's; no duplicates",
    ),
    "locked_joints.positions": Spec(
        P.PARAMETER_DOUBLE_ARRAY, [], "values of locked_joints.names (rad | m)"
    ),
    "gravity": Spec(P.PARAMETER_BOOL, True, "include gravity G(q) in the joint loads"),
    "payload_mass": Spec(P.PARAMETER_DOUBLE, 0.0, "payload held at the TCP (kg)", 0.0, 1.0e4),
    "payload_com": Spec(
        P.PARAMETER_DOUBLE_ARRAY,
        [0.0, 0.0, 0.0],
        "payload centre of mass in the TCP frame (m), 3 values",
        -100.0,
        100.0,
    ),
    "effort_limits": Spec(
        P.PARAMETER_DOUBLE_ARRAY,
        [],
        "effort limit per free joint in model order (N m | N); empty = the URDF's",
        0.0,
        1.0e9,
    ),
    "default_joint_weights": Spec(
        P.PARAMETER_DOUBLE_ARRAY,
        [],
        "lambda_i per free joint when a request gives none; empty = the shipped model's, "
        "else all 1",
        0.0,
        1.0e9,
    ),
    "path_max_acceleration": Spec(
        P.PARAMETER_DOUBLE_ARRAY,
        [],
        "acceleration limits of a ComputeBestPath trajectory when its goal gives none "
        "(rad/s^2 | m/s^2): 1 value (every free joint) or one per free joint; empty = 2 rad/s^2 "
        "revolute, 1 m/s^2 prismatic",
        1e-6,
        1e6,
    ),
    "search_mode": Spec(
        P.PARAMETER_STRING,
        "default",
        "default | reference: reference searches with many more seeds and a finer self-motion "
        "trace (slow; for offline use), within the budget",
    ),
    "stale_joint_states_s": Spec(
        P.PARAMETER_DOUBLE,
        0.5,
        "joint_states older than this (s) are not used as the start",
        0.0,
        3600.0,
    ),
    "log_dir": Spec(
        P.PARAMETER_STRING,
        "",
        "folder of the MCAP solve log (must be a writable folder); "
        "empty = $ROS_LOG_DIR/loadopt or ~/.ros/log/loadopt",
    ),
    "log_enabled": Spec(P.PARAMETER_BOOL, True, "write every solve to the MCAP log"),
    "log_max_file_mb": Spec(
        P.PARAMETER_DOUBLE, 100.0, "rotate the MCAP log at this size (MiB)", 0.01, 1.0e6
    ),
    "log_max_total_mb": Spec(
        P.PARAMETER_DOUBLE,
        1024.0,
        "total size cap of the log folder's files (MiB); the oldest are removed first",
        0.01,
        1.0e7,
    ),
    "log_fsync": Spec(
        P.PARAMETER_BOOL,
        True,
        "fsync each solve before its response (survives power loss); "
        "false: written to the OS only (still survives kill -9 of the node), ~0.5 ms faster",
    ),
    "service_introspection": Spec(
        P.PARAMETER_STRING, "off", "service event publishing: off | metadata | contents"
    ),
    "solver_workers": Spec(
        P.PARAMETER_INTEGER,
        1,
        "solves run at the same time (threads, each with its own model copy); start-up only",
        1,
        8,
        True,
    ),
    "max_queue": Spec(
        P.PARAMETER_INTEGER,
        32,
        "requests that may wait for a solver; more are answered STATUS_BUSY; start-up only",
        0,
        1000,
        True,
    ),
    "service_queue_depth": Spec(
        P.PARAMETER_INTEGER,
        1000,
        "DDS history depth of the service (requests held before the node takes them); "
        "start-up only",
        10,
        100000,
        True,
    ),
    "max_urdf_bytes": Spec(
        P.PARAMETER_INTEGER,
        4 * MiB,
        "largest URDF accepted (bytes; robot_description, the topic or a robot_model file), "
        "checked before the model is built; start-up only",
        1024,
        256 * MiB,
        True,
    ),
    "max_joints": Spec(
        P.PARAMETER_INTEGER,
        64,
        "most <joint> elements a URDF may have, checked before the model is built; start-up only",
        1,
        10000,
        True,
    ),
    "follow_rate_hz": Spec(
        P.PARAMETER_DOUBLE,
        100.0,
        "Follow goals: cycle rate when the goal's rate_hz is 0 (Hz)",
        1.0,
        1000.0,
    ),
    "follow_joint_states_timeout": Spec(
        P.PARAMETER_DOUBLE,
        0.2,
        "Follow: joint_states older than this hold the command (s)",
        0.001,
        60.0,
    ),
    "follow_wrench_timeout": Spec(
        P.PARAMETER_DOUBLE,
        0.5,
        "Follow: a wrench older than this holds the command (s)",
        0.001,
        60.0,
    ),
    "follow_pose_timeout": Spec(
        P.PARAMETER_DOUBLE,
        0.5,
        "Follow: a target_pose older than this holds the command (s; 0 = none: a pose sent once)",
        0.0,
        60.0,
    ),
    "follow_proposal_threshold": Spec(
        P.PARAMETER_DOUBLE,
        0.05,
        "Follow: relative load gain above which another branch is proposed (0..1)",
        0.0,
        1.0,
    ),
    "follow_log_every": Spec(
        P.PARAMETER_INTEGER,
        10,
        "Follow: log every n-th cycle (inputs, state, command)",
        1,
        100000,
    ),
    "group": Spec(
        P.PARAMETER_STRING,
        "",
        "SRDF planning group whose joints move (robot_description_semantic, MoveIt's <group>); "
        "empty = the joints on the chain base_frame -> tcp_frame. The others are held at their "
        "latest joint_states value, else 0 clipped into their limits",
    ),
    "marker_frame_prefix": Spec(
        P.PARAMETER_STRING,
        "",
        "prefix of the ghost markers' frame id (the model's base frame), e.g. 'loadopt/' for a "
        "ghost robot_state_publisher with frame_prefix; empty: the real robot's base frame",
    ),
    "max_mesh_bytes": Spec(
        P.PARAMETER_INTEGER,
        32 * MiB,
        "bytes of all collision mesh files of a model together, checked before a mesh is "
        "loaded; start-up only",
        0,
        1024 * MiB,
        True,
    ),
    "max_mesh_triangles": Spec(
        P.PARAMETER_INTEGER,
        1_000_000,
        "triangles of all collision meshes of a model together (STL: counted before loading); "
        "start-up only",
        0,
        100_000_000,
        True,
    ),
    "mesh_roots": Spec(
        P.PARAMETER_STRING_ARRAY,
        [],
        "further folders an absolute collision mesh path may lie below (beside the URDF file's "
        "folder and ROS package folders); start-up only",
        read_only=True,
    ),
    "max_collision_pairs": Spec(
        P.PARAMETER_INTEGER,
        20_000,
        "most collision pairs checked in one solve (self pairs plus robot geometries times "
        "obstacles); a model or request with more is refused; start-up only",
        1,
        1_000_000,
        True,
    ),
}
_KINDS = {
    "double": P.PARAMETER_DOUBLE,
    "bool": P.PARAMETER_BOOL,
    "string": P.PARAMETER_STRING,
    "double_array": P.PARAMETER_DOUBLE_ARRAY,
}


def option_parameters() -> Dict[str, Spec]:
    """Returns the parameters of the task options (``loadopt_ros/options.py``, ``Option.node``):
    objective, zeta1, zeta2, time_budget, path_time_budget, collision, collision_margin,
    arm_angle_limits, each with the option's default in its scope."""
    return {
        p.name: Spec(_KINDS[p.kind], options.parameter_default(o, p), p.text, p.lo, p.hi)
        for o, p in options.node_parameters()
    }


PARAMETERS.update(option_parameters())
MODEL_PARAMETERS = (
    "robot_description",
    "robot_description_semantic",
    "robot_model",
    "base_frame",
    "tcp_frame",
    "locked_joints.names",
    "locked_joints.positions",
    "gravity",
    "payload_mass",
    "payload_com",
    "effort_limits",
    "default_joint_weights",
    "group",
)
LOG_PARAMETERS = ("log_dir", "log_enabled", "log_max_file_mb", "log_max_total_mb", "log_fsync")
SOLVE_PARAMETERS = (
    *option_parameters(),
    "path_max_acceleration",
    "stale_joint_states_s",
    "search_mode",
)
CHOICES = {
    "objective": tuple(objectives.NAMES),
    "search_mode": ("default", "reference"),
    "service_introspection": ("off", "metadata", "contents"),
}
MAX_NAME_LIST = 1024  # entries of a string-array parameter


def raw_values(params: Mapping[str, Valued]) -> Dict[str, object]:
    """{name: plain Python value} of rclpy Parameter objects (empty byte arrays -> []). An unset
    value (PARAMETER_NOT_SET, None: what rcl makes of a parameter file's empty array ``[]``, as
    ``ros2 param dump`` writes it) is the parameter's default."""
    out: Dict[str, object] = {}
    for name, p in params.items():
        v = p.value
        if v is None and name in PARAMETERS:
            v = copy.deepcopy(PARAMETERS[name].default)
        if isinstance(v, (bytes, bytearray)) or (
            isinstance(v, (list, tuple)) and v and isinstance(v[0], bytes)
        ):
            v = []
        elif hasattr(v, "tolist"):
            v = v.tolist()
        elif isinstance(v, tuple):
            v = list(v)
        out[name] = v
    return out


def _number(name: str, v: object, spec: Spec) -> Tuple[object, str]:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return v, f"{name} is {plain(v)!r}: must be a number"
    if spec.ptype == P.PARAMETER_INTEGER and not isinstance(v, int):
        return v, f"{name} is {v}: must be an integer"
    x = float(v)
    lo, hi = spec.lo, spec.hi
    if not math.isfinite(x) or (lo is not None and hi is not None and not lo <= x <= hi):
        return v, f"{name} is {v}: must be finite and within [{spec.lo:g}, {spec.hi:g}]"
    return (int(v) if spec.ptype == P.PARAMETER_INTEGER else x), ""


def _array(name: str, v: object, spec: Spec) -> Tuple[object, str]:
    if not isinstance(v, (list, tuple)):
        return v, f"{name} is {plain(v)!r}: must be a list"
    if len(v) > MAX_NAME_LIST:
        return v, f"{name} has {len(v)} entries: at most {MAX_NAME_LIST}"
    if spec.ptype == P.PARAMETER_STRING_ARRAY:
        bad = [x for x in v if not isinstance(x, str)]
        return list(v), (f"{name}: {shown(bad)} are not strings" if bad else "")
    out = []
    for i, x in enumerate(v):
        val, problem = _number(f"{name}[{i}]", x, spec._replace(ptype=P.PARAMETER_DOUBLE))
        if problem:
            return v, problem
        out.append(val)
    return out, ""


def coerce(name: str, v: object) -> Tuple[object, str]:
    """(value of the declared kind, problem text or ""): integers become floats for double
    parameters, ranges and types are checked."""
    spec = PARAMETERS[name]
    if spec.ptype in (P.PARAMETER_DOUBLE, P.PARAMETER_INTEGER):
        return _number(name, v, spec)
    if spec.ptype in (P.PARAMETER_DOUBLE_ARRAY, P.PARAMETER_STRING_ARRAY):
        return _array(name, v, spec)
    if spec.ptype == P.PARAMETER_BOOL and not isinstance(v, bool):
        return v, f"{name} is {plain(v)!r}: must be true or false"
    if spec.ptype == P.PARAMETER_STRING and not isinstance(v, str):
        return v, f"{name} is {plain(v)!r}: must be a string"
    if name in CHOICES and v not in CHOICES[name]:
        return v, f"{name} {plain(v)!r} is not one of {list(CHOICES[name])}"
    return v, ""


def check_values(values: Dict[str, object]) -> Tuple[Dict[str, Any], List[str]]:
    """(coerced values, problems): every parameter's type, range and choice, and the shape of
    arm_angle_limits."""
    out, problems, typed = {}, [], set()
    for name, v in values.items():
        if name not in PARAMETERS:
            continue
        out[name], problem = coerce(name, v)
        if problem:
            problems.append(problem)
        else:
            typed.add(name)
    lim = out.get("arm_angle_limits")
    if isinstance(lim, list) and lim and not (len(lim) == 2 and lim[0] < lim[1]):
        problems.append(
            f"arm_angle_limits is {shown(lim)}: must be empty or [min, max] rad with min < max"
        )
    elif isinstance(lim, list) and lim and "arm_angle_limits" in typed:
        try:
            rules.arm_angle_range(lim[0], lim[1], shown=shown)
        except InvalidTask as e:
            problems.append(str(e))
    prefix = out.get("marker_frame_prefix")
    if isinstance(prefix, str) and frame_prefix_problem(prefix):
        problems.append(frame_prefix_problem(prefix))
    return out, problems
