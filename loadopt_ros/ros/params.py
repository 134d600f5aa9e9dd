"""The node's parameters: names, types, defaults, ranges, descriptions, and the validators.

``PARAMETERS`` is the one table (name: ``Spec``). Model parameters rebuild the robot model
(``build_serving_model``), log parameters reopen the log, the rest are checked by
``check_values``. Every value a DDS peer can set is checked here *before* it is used: types
(an integer is accepted for a double), ranges, the URDF's size and joint count (before pinocchio
sees it), loads that stay finite, a ``zeta1`` that leaves every joint a range, a writable
``log_dir``. No rclpy here except the parameter type constants.
"""

import hashlib
import json
import math
import os
import stat
import tempfile
from dataclasses import dataclass
from typing import Dict, List, NamedTuple, Optional, Tuple
from xml.parsers import expat

import numpy as np
from rcl_interfaces.msg import ParameterType

from .. import objectives
from ..exceptions import LoadoptError, ModelError
from ..model import RobotModel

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
        "SRDF XML of the robot (the MoveIt convention): its disable_collisions pairs are not "
        "checked. Empty: the shipped model's robots/<name>.srdf with robot_model, else adjacent "
        "links and pairs in collision in nearly every configuration of a fixed sample",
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
    "objective": Spec(P.PARAMETER_STRING, "rms", "default objective: rms | max | force"),
    "zeta1": Spec(
        P.PARAMETER_DOUBLE,
        0.05,
        "margin to the joint position limits (rad | m); must leave every joint a range",
        0.0,
        10.0,
    ),
    "zeta2": Spec(
        P.PARAMETER_DOUBLE, 0.0, "lower bound on sigma_min(J) (singularity distance, -)", 0.0, 1e3
    ),
    "time_budget": Spec(
        P.PARAMETER_DOUBLE, 1.0, "default time budget of a solve, from arrival (s)", 0.001, 3600.0
    ),
    "path_time_budget": Spec(
        P.PARAMETER_DOUBLE,
        30.0,
        "default time budget of a ComputeBestPath goal (its time_budget 0), from acceptance (s)",
        0.01,
        3600.0,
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
}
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
)
LOG_PARAMETERS = ("log_dir", "log_enabled", "log_max_file_mb", "log_max_total_mb", "log_fsync")
SOLVE_PARAMETERS = (
    "objective",
    "zeta1",
    "zeta2",
    "time_budget",
    "path_time_budget",
    "stale_joint_states_s",
    "search_mode",
)
CHOICES = {
    "objective": tuple(objectives.NAMES),
    "search_mode": ("default", "reference"),
    "service_introspection": ("off", "metadata", "contents"),
}
MAX_NAME_LIST = 1024  # entries of a string-array parameter
MAX_SHOWN = 8  # values echoed in a message


@dataclass(frozen=True)
class ServingModel:
    """What one model version serves with; swapped as a whole. ``copies`` are further models
    built from the same inputs, one per extra solver worker (each has its own pinocchio Data)."""

    model: RobotModel
    default_weights: Optional[np.ndarray]
    model_id: str
    parameters: Dict[str, object]
    copies: Tuple[RobotModel, ...] = ()
    path_model: Optional[RobotModel] = None  # the path action's own copy (ros/path_action.py)


# ---------------------------------------------------------------------------- values and types
def duplicates(names) -> list:
    """The names that occur more than once, each once, in order of their second occurrence."""
    seen, dup = set(), []
    for n in names:
        if n in seen and n not in dup:
            dup.append(n)
        seen.add(n)
    return dup


def shown(values, limit: int = MAX_SHOWN) -> str:
    """``values`` for a message: plain Python numbers/strings (no numpy reprs), at most ``limit``
    of them, then "…(N more)"."""
    items = list(values)
    head = [_plain(v) for v in items[:limit]]
    text = ", ".join(repr(v) if isinstance(v, str) else str(v) for v in head)
    more = len(items) - limit
    return f"[{text}" + (f", …({more} more)]" if more > 0 else "]")


def _plain(v, text_limit: int = 64):
    """A numpy scalar as a Python number; a string cut to ``text_limit`` characters."""
    if isinstance(v, str):
        if len(v) <= text_limit:
            return v
        return v[:text_limit] + f"…({len(v) - text_limit} more characters)"
    return v.item() if hasattr(v, "item") else v


def raw_values(params) -> Dict[str, object]:
    """{name: plain Python value} of rclpy Parameter objects (empty byte arrays -> [])."""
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


def _number(name: str, v, spec: Spec) -> Tuple[object, str]:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return v, f"{name} is {_plain(v)!r}: must be a number"
    if spec.ptype == P.PARAMETER_INTEGER and not isinstance(v, int):
        return v, f"{name} is {v}: must be an integer"
    x = float(v)
    if not math.isfinite(x) or (spec.lo is not None and not spec.lo <= x <= spec.hi):
        return v, f"{name} is {v}: must be finite and within [{spec.lo:g}, {spec.hi:g}]"
    return (int(v) if spec.ptype == P.PARAMETER_INTEGER else x), ""


def _array(name: str, v, spec: Spec) -> Tuple[object, str]:
    if not isinstance(v, (list, tuple)):
        return v, f"{name} is {_plain(v)!r}: must be a list"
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


def coerce(name: str, v) -> Tuple[object, str]:
    """(value of the declared kind, problem text or ""): integers become floats for double
    parameters, ranges and types are checked."""
    spec = PARAMETERS[name]
    if spec.ptype in (P.PARAMETER_DOUBLE, P.PARAMETER_INTEGER):
        return _number(name, v, spec)
    if spec.ptype in (P.PARAMETER_DOUBLE_ARRAY, P.PARAMETER_STRING_ARRAY):
        return _array(name, v, spec)
    if spec.ptype == P.PARAMETER_BOOL and not isinstance(v, bool):
        return v, f"{name} is {_plain(v)!r}: must be true or false"
    if spec.ptype == P.PARAMETER_STRING and not isinstance(v, str):
        return v, f"{name} is {_plain(v)!r}: must be a string"
    if name in CHOICES and v not in CHOICES[name]:
        return v, f"{name} {_plain(v)!r} is not one of {list(CHOICES[name])}"
    return v, ""


def check_values(values: Dict[str, object]) -> Tuple[Dict[str, object], List[str]]:
    """(coerced values, problems): every parameter's type, range and choice."""
    out, problems = {}, []
    for name, v in values.items():
        if name not in PARAMETERS:
            continue
        out[name], problem = coerce(name, v)
        if problem:
            problems.append(problem)
    return out, problems


def check_scalars(values) -> List[str]:
    """Problems (texts) of the parameter values; empty when all are valid."""
    return check_values(values)[1]


# ---------------------------------------------------------------------------- URDF limits
class _Refused(Exception):
    pass


def check_urdf_text(xml: str, max_bytes: int, max_joints: int, source: str) -> None:
    """Refuse a URDF that is not XML, larger than ``max_bytes``, declares entities, or has more
    than ``max_joints`` ``<joint>`` elements under ``<robot>``: a streaming expat count, before
    pinocchio builds anything. Raises ModelError naming ``source``."""
    if len(xml) > max_bytes or len(xml.encode("utf-8", "replace")) > max_bytes:
        raise ModelError(
            f"{source} is {len(xml)} characters: more than max_urdf_bytes {max_bytes}"
        )
    if not xml.lstrip().startswith("<"):
        raise ModelError(
            f"{source} is not URDF XML (it does not start with '<'): robot_description holds "
            "XML only; give a file path in robot_model"
        )
    count = _count_joints(xml, max_joints, source)
    if count == 0:
        raise ModelError(f"{source}: no <robot> with <joint> elements found")


def _count_joints(xml: str, max_joints: int, source: str) -> int:
    parser = expat.ParserCreate()
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    stack: List[str] = []
    count = [0]

    def start(name, _attrs):
        if name == "joint" and stack == ["robot"]:
            count[0] += 1
            if count[0] > max_joints:
                raise _Refused(f"{source} has more than max_joints {max_joints} joints")
        stack.append(name)

    def refuse_entity(*_args):
        raise _Refused(f"{source} declares XML entities, which a URDF does not need")

    parser.StartElementHandler = start
    parser.EndElementHandler = lambda _name: stack.pop()
    parser.EntityDeclHandler = refuse_entity
    try:
        parser.Parse(xml, True)
    except _Refused as exc:
        raise ModelError(str(exc)) from None
    except expat.ExpatError as exc:
        raise ModelError(f"{source} is not well-formed XML: {exc}") from None
    return count[0]


def read_urdf_file(path: str, max_bytes: int) -> str:
    """The text of a regular file of 1 to ``max_bytes`` bytes (files of /proc report 0 and are
    never read). One error text whether the file is missing, unreadable, not a regular file, too
    large or not URDF XML: a peer learns only whether a path holds a URDF."""
    refused = ModelError(
        f"robot_model {_plain(path, 256)!r} is neither a shipped robot model nor a readable "
        f"regular URDF file of at most max_urdf_bytes {max_bytes}"
    )
    try:
        fd = os.open(os.path.expanduser(path), os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY)
    except (OSError, ValueError):
        raise refused from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode) or not 0 < info.st_size <= max_bytes:
            raise refused
        data = os.read(fd, max_bytes + 1)
        if len(data) > max_bytes or not data.lstrip().startswith(b"<"):
            raise refused
        text = data.decode("utf-8")
        _count_joints(text, 2**31, "robot_model")  # well-formed XML, else the same refusal
        return text
    except ModelError:
        raise refused from None
    except (OSError, UnicodeDecodeError):
        raise refused from None
    finally:
        os.close(fd)


# ---------------------------------------------------------------------------- model
class ModelInputs(NamedTuple):
    """Everything ``RobotModel.from_urdf`` gets, resolved from the parameter values."""

    xml: str
    source: str
    tcp: Optional[str]
    base: Optional[str]
    locked: Dict[str, float]
    default_weights: List[float]
    srdf: Optional[str] = None  # SRDF XML (disabled collision pairs), None: derived pairs


def _locked_joints(values) -> Dict[str, float]:
    names = list(values.get("locked_joints.names") or [])
    pos = list(values.get("locked_joints.positions") or [])
    if len(names) != len(pos):
        raise LoadoptError(
            f"locked_joints.names has {len(names)} names but locked_joints.positions "
            f"has {len(pos)} values"
        )
    dup = duplicates(names)
    if dup:
        raise LoadoptError(f"locked_joints.names has duplicates: {shown(dup)}")
    return dict(zip(names, pos))


def model_inputs(values: Dict[str, object], topic_description: str = "") -> ModelInputs:
    """Resolve where the URDF comes from: the robot_description parameter, else the
    robot_description topic, else robot_model (shipped name or a file). Limits checked here."""
    from ..robots import model_names, resolve_model

    max_bytes = int(values.get("max_urdf_bytes", PARAMETERS["max_urdf_bytes"].default))
    max_joints = int(values.get("max_joints", PARAMETERS["max_joints"].default))
    base = str(values.get("base_frame") or "") or None
    tcp = str(values.get("tcp_frame") or "") or None
    locked = _locked_joints(values)
    weights = list(values.get("default_joint_weights") or [])
    desc = str(values.get("robot_description") or "")
    srdf = str(values.get("robot_description_semantic") or "").strip() or None
    if srdf is not None and not srdf.startswith("<"):
        raise LoadoptError("robot_description_semantic must be SRDF XML (starting with '<')")
    if srdf is not None and len(srdf.encode()) > max_bytes:
        raise LoadoptError(f"robot_description_semantic is larger than max_urdf_bytes {max_bytes}")
    if desc.strip():
        xml, source = desc, "the robot_description parameter"
    elif topic_description.strip():
        xml, source = topic_description, "the robot_description topic"
    else:
        name = str(values.get("robot_model") or "")
        if not name:
            raise LoadoptError(
                "robot_description, the robot_description topic and robot_model are all empty"
            )
        if name in model_names():
            info = resolve_model(name)
            xml = read_urdf_file(str(info.urdf_path), max_bytes)
            base, tcp = base or info.base_frame, tcp or info.tcp_frame
            locked = locked or dict(info.locked_joints or {})
            weights = weights or list(info.default_joint_weights or [])
            shipped_srdf = info.urdf_path.with_suffix(".srdf")
            if srdf is None and shipped_srdf.is_file():
                srdf = read_urdf_file(str(shipped_srdf), max_bytes)
        else:
            xml = read_urdf_file(name, max_bytes)
        source = f"robot_model {_plain(name)!r}"
    check_urdf_text(xml, max_bytes, max_joints, source)
    if not tcp:
        raise LoadoptError(
            f"tcp_frame is empty: a model from {source} needs the tcp_frame parameter"
        )
    return ModelInputs(xml, source, tcp, base, locked, weights, srdf)


def _build(inputs: ModelInputs, values) -> RobotModel:
    com = list(values.get("payload_com") or [0.0, 0.0, 0.0])
    if len(com) != 3:
        raise LoadoptError(f"payload_com must have 3 values (m, TCP frame), got {shown(com)}")
    effort = list(values.get("effort_limits") or []) or None
    model = RobotModel.from_urdf(
        inputs.xml,
        tcp_frame=inputs.tcp,
        base_frame=inputs.base,
        locked_joints=inputs.locked,
        gravity=bool(values.get("gravity", True)),
        payload_mass=float(values.get("payload_mass", 0.0)),
        payload_com=com,
        effort_limits=effort,
        srdf=inputs.srdf,
    )
    # the collision model now, so that a missing mesh or a bad SRDF is a model error when the
    # parameter is set, not an invalid request at the first solve
    model.collision_model()
    return model


def check_finite_loads(model: RobotModel) -> None:
    """Refuse a model whose gravity loads are not finite at the neutral configuration and at 25,
    50 and 75 % of every joint range (e.g. payload_mass 1e308)."""
    from ..statics import joint_loads

    configs = [model.neutral()]
    for frac in (0.25, 0.5, 0.75):
        q = model.lower + frac * (model.upper - model.lower)
        configs.append(np.where(np.isfinite(q), q, frac))
    for q in configs:
        tau = joint_loads(model, q, np.zeros(6))
        if not np.all(np.isfinite(tau)):
            raise LoadoptError(
                f"the joint loads are not finite (G(q) = {shown(tau.tolist())} at q = "
                f"{shown(q.tolist())}): check payload_mass {model.payload_mass} and payload_com"
            )


def check_zeta1(model: RobotModel, zeta1: float) -> None:
    """Refuse a zeta1 that leaves a joint no admissible range (upper - lower <= 2 zeta1)."""
    span = model.upper - model.lower
    bad = [
        f"{n} ({s:.4g})"
        for n, s in zip(model.joint_names, span)
        if np.isfinite(s) and s <= 2 * zeta1
    ]
    if bad:
        raise LoadoptError(
            f"zeta1 {zeta1} leaves no position range on the joints {shown(bad)} "
            "(their range, rad | m, must exceed 2 zeta1)"
        )


def _weights(default_weights: List[float], model: RobotModel) -> Optional[np.ndarray]:
    if not default_weights:
        return None
    if len(default_weights) != model.nq:
        raise LoadoptError(
            f"default_joint_weights has {len(default_weights)} values, the model has "
            f"{model.nq} free joints {shown(model.joint_names)}"
        )
    weights = np.asarray(default_weights, dtype=float)
    if np.any(weights < 0) or not np.all(np.isfinite(weights)):
        raise LoadoptError(
            f"default_joint_weights {shown(default_weights)}: every weight must be finite and >= 0"
        )
    return weights


def build_serving_model(
    values: Dict[str, object],
    topic_description: str = "",
    copies: int = 0,
    check_zeta=True,
    path_copy: bool = False,
) -> ServingModel:
    """Build the robot model (and ``copies`` more, for extra solver workers, and with
    ``path_copy`` one more for the path action) from parameter values. Raises LoadoptError with
    the reason."""
    inputs = model_inputs(values, topic_description)
    model = _build(inputs, values)
    check_finite_loads(model)
    if check_zeta:
        check_zeta1(model, float(values.get("zeta1", PARAMETERS["zeta1"].default)))
    weights = _weights(inputs.default_weights, model)
    extra = tuple(_build(inputs, values) for _ in range(copies))
    path_model = _build(inputs, values) if path_copy else None
    model_id = model_content_id(model.urdf_xml, values)
    return ServingModel(model, weights, model_id, dict(values), extra, path_model)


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
    values = {name: spec.default for name, spec in PARAMETERS.items()}
    values.update(parameters)
    return build_serving_model(values).model


# ---------------------------------------------------------------------------- log folder
def probe_log_dir(log_dir: str) -> str:
    """ "" if ``log_dir`` is (or can be made) a folder this process can create files in, else the
    reason, naming the value. Creates the folder and one temporary file, removed at once."""
    where = f"log_dir {_plain(log_dir, 256)!r}"
    if os.path.lexists(log_dir) and not os.path.isdir(log_dir):
        return f"{where} is not a folder"
    try:
        os.makedirs(log_dir, exist_ok=True)
    except OSError as exc:
        return f"{where} cannot be created: {exc.strerror or exc}"
    if not os.path.isdir(log_dir):
        return f"{where} is not a folder"
    if not os.access(log_dir, os.W_OK | os.X_OK):
        return f"{where} is not writable"
    try:
        with tempfile.TemporaryFile(dir=log_dir, prefix=".loadopt-probe-") as f:
            f.write(b"x")
    except OSError as exc:
        return f"{where} is not writable: {exc.strerror or exc}"
    return ""


# ---------------------------------------------------------------------------- parameter files
def parameters_from_yaml(path) -> Tuple[Dict[str, object], str]:
    """(flat parameter values, namespace) of a ROS 2 parameter file, read the way rcl reads it
    (``rclpy.parameter.parameter_dict_from_yaml_file``: every node entry of the file, ``/**``
    first). The namespace is that of the file's ``/<ns>/loadopt_node`` entry ("" if none), as
    ``ros2 param dump`` writes it, so that a node started in it gets the file's values."""
    import yaml
    from rclpy.parameter import parameter_dict_from_yaml_file, parameter_value_to_python

    msgs = parameter_dict_from_yaml_file(str(path), use_wildcard=True)
    values = {name: parameter_value_to_python(m.value) for name, m in msgs.items()}
    with open(path) as f:
        keys = [k for k in (yaml.safe_load(f) or {}) if str(k).endswith("/" + NODE_NAME)]
    namespace = ""
    if keys and "*" not in keys[0]:
        namespace = keys[0][: -len(NODE_NAME) - 1]
    return raw_values({k: _Value(v) for k, v in values.items()}), namespace


class _Value(NamedTuple):
    value: object
