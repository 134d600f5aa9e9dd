"""The node's parameters as plain data: names, type tags, defaults, ranges, descriptions, and
which parameters rebuild the model, reopen the log or set a solve's defaults.

``PARAMETERS`` is the one table (name: ``Param``), in the order the node declares them; the task
options' parameters (objective, zeta1, zeta2, the budgets, the collision and arm-angle defaults)
come from their one declaration in ``loadopt_ros/options.py`` (``Option.node``). A type is a tag
(``KINDS``); the node (``ros/params.py``) turns the tags into ROS parameter types and
descriptors, and checks the values a peer sets. No ROS here: the CLI, scripts and tests without
DDS read the defaults from this table (``defaults``).
"""

import copy
from typing import Dict, NamedTuple, Optional

from . import objectives, options

KINDS = ("double", "integer", "bool", "string", "double_array", "string_array")
MiB = 2**20


class Param(NamedTuple):
    """One parameter: type tag (one of ``KINDS``), default, description (with units), inclusive
    range (numbers), and whether it is fixed at start-up (``read_only``: limits a peer must not
    raise)."""

    kind: str
    default: object
    text: str
    lo: Optional[float] = None
    hi: Optional[float] = None
    read_only: bool = False


PARAMETERS: Dict[str, Param] = {
    "robot_description": Param(
        "string",
        "",
        "URDF XML of the robot (the ROS convention; XML only, a path goes in robot_model). "
        "Empty: the robot_description topic, else robot_model.",
    ),
    "robot_model": Param(
        "string",
        "yumi_right",
        "shipped model name (yumi_right, yumi, gantry, ur5e_track) or the path of a URDF file "
        "(a regular file of at most max_urdf_bytes); used when no robot_description is given",
    ),
    "robot_description_semantic": Param(
        "string",
        "",
        "SRDF of the robot (the MoveIt convention), as XML or a path to the .srdf file: its "
        "disable_collisions pairs are not checked. Empty: the robot_description_semantic "
        "topic's latest message (XML only), else the shipped model's "
        "robots/<name>.srdf with robot_model, else the automatic pair rule (MoveIt's Adjacent, "
        "Default, Always, plus pairs closer than the collision margin in nearly every "
        "configuration of a fixed sample; `loadopt srdf URDF` writes it)",
    ),
    "cell_obstacles_file": Param(
        "string",
        "",
        "YAML file of the cell's static obstacles (key obstacles: a list in the task file's "
        "form, docs/collision.md), read when set; empty = none. Frames and touch_links must be "
        "of the model",
    ),
    "base_frame": Param(
        "string",
        "",
        "frame whose axes every task vector uses; empty = the shipped model's, else the URDF root",
    ),
    "tcp_frame": Param(
        "string", "", "TCP frame; empty = the shipped model's (required with a URDF)"
    ),
    "locked_joints.names": Param(
        "string_array",
        [],
        "joints held at locked_joints.positions (gripper fingers, the other arm); "
        "empty = the shipped model's; no duplicates",
    ),
    "locked_joints.positions": Param(
        "double_array", [], "values of locked_joints.names (rad | m)"
    ),
    "gravity": Param("bool", True, "include gravity G(q) in the joint loads"),
    "payload_mass": Param("double", 0.0, "payload held at the TCP (kg)", 0.0, 1.0e4),
    "payload_com": Param(
        "double_array",
        [0.0, 0.0, 0.0],
        "payload centre of mass in the TCP frame (m), 3 values",
        -100.0,
        100.0,
    ),
    "effort_limits": Param(
        "double_array",
        [],
        "effort limit per free joint in model order (N m | N); empty = the URDF's",
        0.0,
        1.0e9,
    ),
    "default_joint_weights": Param(
        "double_array",
        [],
        "lambda_i per free joint when a request gives none; empty = the shipped model's, "
        "else all 1",
        0.0,
        1.0e9,
    ),
    "path_max_acceleration": Param(
        "double_array",
        [],
        "acceleration limits of a ComputeBestPath trajectory when its goal gives none "
        "(rad/s^2 | m/s^2): 1 value (every free joint) or one per free joint; empty = 2 rad/s^2 "
        "revolute, 1 m/s^2 prismatic",
        1e-6,
        1e6,
    ),
    "search_mode": Param(
        "string",
        "default",
        "default | reference: reference searches with many more seeds and a finer self-motion "
        "trace (slow; for offline use), within the budget",
    ),
    "stale_joint_states_s": Param(
        "double",
        0.5,
        "joint_states older than this (s) are not used as the start",
        0.0,
        3600.0,
    ),
    "log_dir": Param(
        "string",
        "",
        "folder of the MCAP solve log (must be a writable folder); "
        "empty = $ROS_LOG_DIR/loadopt or ~/.ros/log/loadopt",
    ),
    "log_enabled": Param("bool", True, "write every solve to the MCAP log"),
    "log_max_file_mb": Param(
        "double", 100.0, "rotate the MCAP log at this size (MiB)", 0.01, 1.0e6
    ),
    "log_max_total_mb": Param(
        "double",
        1024.0,
        "total size cap of the log folder's files (MiB); the oldest are removed first",
        0.01,
        1.0e7,
    ),
    "log_fsync": Param(
        "bool",
        True,
        "fsync each solve before its response (survives power loss); "
        "false: written to the OS only (still survives kill -9 of the node), ~0.5 ms faster",
    ),
    "service_introspection": Param(
        "string", "off", "service event publishing: off | metadata | contents"
    ),
    "solver_workers": Param(
        "integer",
        1,
        "solves run at the same time (threads, each with its own model copy); start-up only",
        1,
        8,
        True,
    ),
    "max_queue": Param(
        "integer",
        32,
        "requests that may wait for a solver; more are answered STATUS_BUSY; start-up only",
        0,
        1000,
        True,
    ),
    "service_queue_depth": Param(
        "integer",
        1000,
        "DDS history depth of the service (requests held before the node takes them); "
        "start-up only",
        10,
        100000,
        True,
    ),
    "max_urdf_bytes": Param(
        "integer",
        4 * MiB,
        "largest URDF accepted (bytes; robot_description, the topic or a robot_model file), "
        "checked before the model is built; start-up only",
        1024,
        256 * MiB,
        True,
    ),
    "max_joints": Param(
        "integer",
        64,
        "most <joint> elements a URDF may have, checked before the model is built; start-up only",
        1,
        10000,
        True,
    ),
    "follow_rate_hz": Param(
        "double",
        100.0,
        "Follow goals: cycle rate when the goal's rate_hz is 0 (Hz)",
        1.0,
        1000.0,
    ),
    "follow_joint_states_timeout": Param(
        "double",
        0.2,
        "Follow: joint_states older than this hold the command (s)",
        0.001,
        60.0,
    ),
    "follow_wrench_timeout": Param(
        "double",
        0.5,
        "Follow: a wrench older than this holds the command (s)",
        0.001,
        60.0,
    ),
    "follow_pose_timeout": Param(
        "double",
        0.5,
        "Follow: a target_pose older than this holds the command (s; 0 = none: a pose sent once)",
        0.0,
        60.0,
    ),
    "follow_proposal_threshold": Param(
        "double",
        0.05,
        "Follow: relative load gain above which another branch is proposed (0..1)",
        0.0,
        1.0,
    ),
    "follow_log_every": Param(
        "integer",
        10,
        "Follow: log every n-th cycle (inputs, state, command)",
        1,
        100000,
    ),
    "group": Param(
        "string",
        "",
        "SRDF planning group whose joints move (robot_description_semantic, MoveIt's <group>); "
        "empty = the joints on the chain base_frame -> tcp_frame. The others are held at their "
        "latest joint_states value, else 0 clipped into their limits",
    ),
    "marker_frame_prefix": Param(
        "string",
        "",
        "prefix of the ghost markers' frame id (the model's base frame), e.g. 'loadopt/' for a "
        "ghost robot_state_publisher with frame_prefix; empty: the real robot's base frame",
    ),
    "max_mesh_bytes": Param(
        "integer",
        32 * MiB,
        "bytes of all collision mesh files of a model together, checked before a mesh is "
        "loaded; start-up only",
        0,
        1024 * MiB,
        True,
    ),
    "max_mesh_triangles": Param(
        "integer",
        1_000_000,
        "triangles of all collision meshes of a model together (STL: counted before loading); "
        "start-up only",
        0,
        100_000_000,
        True,
    ),
    "mesh_roots": Param(
        "string_array",
        [],
        "further folders an absolute collision mesh path may lie below (beside the URDF file's "
        "folder and ROS package folders); start-up only",
        read_only=True,
    ),
    "max_collision_pairs": Param(
        "integer",
        20_000,
        "most collision pairs checked in one solve (self pairs plus robot geometries times "
        "obstacles); a model or request with more is refused; start-up only",
        1,
        1_000_000,
        True,
    ),
}


def option_parameters() -> Dict[str, Param]:
    """Returns the parameters of the task options (``loadopt_ros/options.py``, ``Option.node``):
    objective, zeta1, zeta2, time_budget, path_time_budget, collision, collision_margin,
    arm_angle_limits, each with the option's default in its scope."""
    return {
        p.name: Param(p.kind, options.parameter_default(o, p), p.text, p.lo, p.hi)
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


def default(name: str) -> object:
    """Returns a copy of the default of the parameter ``name``."""
    return copy.deepcopy(PARAMETERS[name].default)


def defaults() -> Dict[str, object]:
    """Returns {name: default} of every parameter (copies), in the table's order."""
    return {name: default(name) for name in PARAMETERS}
