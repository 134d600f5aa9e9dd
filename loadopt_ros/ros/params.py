"""The node's parameters: names, types, defaults, descriptions, and the validators.

``PARAMETERS`` is the one table (name: (type, default, description with units)); model parameters
rebuild the robot model (``build_serving_model``), log parameters reopen the log, the rest are
checked by ``check_scalars``. No rclpy here except the parameter type constants.
"""

import hashlib
import json
from dataclasses import dataclass
from typing import Dict, Optional

import numpy as np
from rcl_interfaces.msg import ParameterType

from .. import objectives
from ..exceptions import LoadoptError
from ..model import RobotModel

NODE_NAME = "loadopt_node"
P = ParameterType
# name: (type, default, description). Model parameters rebuild the robot model when changed.
PARAMETERS = {
    "robot_description": (
        P.PARAMETER_STRING,
        "",
        "URDF XML of the robot (the ROS convention). When empty, robot_model is used.",
    ),
    "robot_model": (
        P.PARAMETER_STRING,
        "yumi_right",
        "shipped model name (yumi_right, yumi, gantry, "
        "ur5e_track) or a URDF file path; used when robot_description is empty",
    ),
    "base_frame": (
        P.PARAMETER_STRING,
        "",
        "frame whose axes every task vector uses; empty = the shipped model's, else the URDF root",
    ),
    "tcp_frame": (
        P.PARAMETER_STRING,
        "",
        "TCP frame; empty = the shipped model's (required with a plain URDF)",
    ),
    "locked_joints.names": (
        P.PARAMETER_STRING_ARRAY,
        [],
        "joints held at locked_joints.positions "
        "(gripper fingers, the other arm); empty = the shipped model's",
    ),
    "locked_joints.positions": (
        P.PARAMETER_DOUBLE_ARRAY,
        [],
        "values of locked_joints.names (rad | m)",
    ),
    "gravity": (P.PARAMETER_BOOL, True, "include gravity G(q) in the joint loads"),
    "payload_mass": (P.PARAMETER_DOUBLE, 0.0, "payload held at the TCP (kg)"),
    "payload_com": (
        P.PARAMETER_DOUBLE_ARRAY,
        [0.0, 0.0, 0.0],
        "payload centre of mass in the TCP frame (m)",
    ),
    "effort_limits": (
        P.PARAMETER_DOUBLE_ARRAY,
        [],
        "effort limit per free joint in model order (N m | N); empty = the URDF's",
    ),
    "default_joint_weights": (
        P.PARAMETER_DOUBLE_ARRAY,
        [],
        "lambda_i per free joint when a request "
        "gives none; empty = the shipped model's, else all 1",
    ),
    "objective": (P.PARAMETER_STRING, "rms", "default objective: rms | max | force"),
    "zeta1": (P.PARAMETER_DOUBLE, 0.05, "margin to the joint position limits (rad | m)"),
    "zeta2": (P.PARAMETER_DOUBLE, 0.0, "lower bound on sigma_min(J) (singularity distance, -)"),
    "time_budget": (P.PARAMETER_DOUBLE, 1.0, "default time budget of a solve (s)"),
    "search_mode": (
        P.PARAMETER_STRING,
        "default",
        "default | reference: reference searches with many "
        "more seeds and a finer self-motion trace (slow; for offline use), within the budget",
    ),
    "stale_joint_states_s": (
        P.PARAMETER_DOUBLE,
        0.5,
        "joint_states older than this (s) are not used as the start",
    ),
    "log_dir": (
        P.PARAMETER_STRING,
        "",
        "folder of the MCAP solve log; empty = $ROS_LOG_DIR/loadopt or ~/.ros/log/loadopt",
    ),
    "log_enabled": (P.PARAMETER_BOOL, True, "write every solve to the MCAP log"),
    "log_max_file_mb": (P.PARAMETER_DOUBLE, 100.0, "rotate the MCAP log at this size (MiB)"),
    "log_fsync": (
        P.PARAMETER_BOOL,
        True,
        "fsync each solve before its response (survives power loss); "
        "false: written to the OS only (still survives kill -9 of the node), ~0.5 ms faster",
    ),
    "service_introspection": (
        P.PARAMETER_STRING,
        "off",
        "service event publishing: off | metadata | contents",
    ),
}
MODEL_PARAMETERS = (
    "robot_description",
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
)
LOG_PARAMETERS = ("log_dir", "log_enabled", "log_max_file_mb", "log_fsync")


@dataclass
class ServingModel:
    """What one model version serves with; swapped as a whole."""

    model: RobotModel
    default_weights: Optional[np.ndarray]
    model_id: str
    parameters: Dict[str, object]


def _values(params) -> Dict[str, object]:
    out = {}
    for name, p in params.items():
        v = p.value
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


def build_serving_model(values: Dict[str, object]) -> ServingModel:
    """Build the robot model from parameter values. Raises LoadoptError with the reason."""
    from ..robots import resolve_model

    desc = str(values.get("robot_description") or "")
    base = str(values.get("base_frame") or "") or None
    tcp = str(values.get("tcp_frame") or "") or None
    locked_names = list(values.get("locked_joints.names") or [])
    locked_pos = list(values.get("locked_joints.positions") or [])
    if len(locked_names) != len(locked_pos):
        raise LoadoptError(
            f"locked_joints.names has {len(locked_names)} names but locked_joints.positions "
            f"has {len(locked_pos)} values"
        )
    locked = dict(zip(locked_names, locked_pos))
    default_weights = list(values.get("default_joint_weights") or [])
    if desc.strip():
        urdf = desc
        source = "robot_description"
    else:
        name = str(values.get("robot_model") or "")
        if not name:
            raise LoadoptError("both robot_description and robot_model are empty: set one of them")
        info = resolve_model(name)
        urdf = str(info.urdf_path)
        source = f"robot_model {name!r}"
        base = base or info.base_frame
        tcp = tcp or info.tcp_frame
        if not locked_names and info.locked_joints:
            locked = dict(info.locked_joints)
        if not default_weights and info.default_joint_weights:
            default_weights = list(info.default_joint_weights)
    if not tcp:
        raise LoadoptError(
            f"tcp_frame is empty: a model from {source} needs the tcp_frame parameter"
        )
    com = list(values.get("payload_com") or [0.0, 0.0, 0.0])
    if len(com) != 3:
        raise LoadoptError(f"payload_com must have 3 values (m, TCP frame), got {com}")
    effort = list(values.get("effort_limits") or []) or None
    model = RobotModel.from_urdf(
        urdf,
        tcp_frame=tcp,
        base_frame=base,
        locked_joints=locked,
        gravity=bool(values.get("gravity", True)),
        payload_mass=float(values.get("payload_mass", 0.0)),
        payload_com=com,
        effort_limits=effort,
    )
    weights = None
    if default_weights:
        if len(default_weights) != model.nq:
            raise LoadoptError(
                f"default_joint_weights has {len(default_weights)} values, the model has "
                f"{model.nq} free joints {model.joint_names}"
            )
        weights = np.asarray(default_weights, dtype=float)
        if np.any(weights < 0) or not np.all(np.isfinite(weights)):
            raise LoadoptError(
                f"default_joint_weights {default_weights}: every weight must be finite and >= 0"
            )
    model_id = model_content_id(model.urdf_xml, values)
    return ServingModel(
        model=model, default_weights=weights, model_id=model_id, parameters=dict(values)
    )


def model_content_id(urdf_xml: str, values: Dict[str, object]) -> str:
    """The model's id in the solve log: a content hash (SHA-256, 16 hex digits) of the URDF and
    every parameter value, so the same model gets the same id in every process and run."""
    text = json.dumps(
        {"urdf": urdf_xml, "parameters": sorted((k, repr(v)) for k, v in values.items())}
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def model_from_parameters(parameters: Dict[str, object]) -> RobotModel:
    """The RobotModel the node builds from (flat, dotted) parameter values, e.g. a parameter file's
    (``robots.parameters_from_file``); parameters not given take the node's defaults."""
    values = {name: spec[1] for name, spec in PARAMETERS.items()}
    values.update(parameters)
    return build_serving_model(values).model


def check_scalars(values):
    """Problems (texts) of the non-model parameter values; empty when all are valid."""
    problems = []
    if values["objective"] not in objectives.NAMES:
        problems.append(
            f"objective {values['objective']!r} is not one of {list(objectives.NAMES)}"
        )
    for n in ("zeta1", "zeta2", "time_budget", "stale_joint_states_s", "log_max_file_mb"):
        v = float(values[n])
        if not np.isfinite(v) or v < 0 or (n in ("time_budget", "log_max_file_mb") and v == 0):
            problems.append(
                f"{n} is {v}: must be finite and "
                f"{'> 0' if n in ('time_budget', 'log_max_file_mb') else '>= 0'}"
            )
    if values["search_mode"] not in ("default", "reference"):
        problems.append(
            f"search_mode {values['search_mode']!r} is not one of ['default', 'reference']"
        )
    if values["service_introspection"] not in ("off", "metadata", "contents"):
        problems.append(
            f"service_introspection {values['service_introspection']!r} is not one of "
            f"['off', 'metadata', 'contents']"
        )
    return problems
