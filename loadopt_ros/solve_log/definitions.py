"""The solve log's message definitions: ros2msg complete definitions from the interface files.

The type names and constants of the three record kinds live here; ``complete_definition`` builds
the text a ``ros2msg`` schema holds (the root definition, then every dependency once).
"""

import os
import re
from pathlib import Path
from typing import List, Mapping, Sequence, Tuple

# one record ready for the file: (topic, type name, CDR bytes, publish time ns)
Payload = Tuple[str, str, bytes, int]
Payloads = Sequence[Payload]  # a group of records committed together
Positions = Mapping[str, float]  # joint name -> rad | m

INTERFACE_PACKAGE = "loadopt_interfaces"
SERVICE_TYPE = "ComputeBestConfiguration"
MODEL_RECORD_TYPE = f"{INTERFACE_PACKAGE}/msg/ModelRecord"
SOLVE_RECORD_TYPE = f"{INTERFACE_PACKAGE}/msg/SolveRecord"
SERVICE_EVENT_TYPE = f"{INTERFACE_PACKAGE}/srv/{SERVICE_TYPE}_Event"
# The path action's records (solve_log/path_log.py): its goal and result, and the PathRecord.
ACTION_TYPE = "ComputeBestPath"
PATH_GOAL_TYPE = f"{INTERFACE_PACKAGE}/action/{ACTION_TYPE}_Goal"
PATH_RESULT_TYPE = f"{INTERFACE_PACKAGE}/action/{ACTION_TYPE}_Result"
PATH_FEEDBACK_TYPE = f"{INTERFACE_PACKAGE}/action/{ACTION_TYPE}_Feedback"
PATH_RECORD_TYPE = f"{INTERFACE_PACKAGE}/msg/PathRecord"
# What Foxglove / RViz draw from a log (solve_log/tf_records.py): the URDF once per model, the
# proposal as TF under a frame prefix.
STRING_TYPE = "std_msgs/msg/String"
TF_TYPE = "tf2_msgs/msg/TFMessage"
DESCRIPTION_TOPIC = "/robot_description"
TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"  # the fixed joints, once per model and file (transient local)
DEFAULT_TF_PREFIX = "loadopt/"
DEFAULT_ACTION = "compute_best_path"

# service_msgs/msg/ServiceEventInfo event types.
REQUEST_RECEIVED = 1
RESPONSE_SENT = 2

DEFAULT_MAX_FILE_BYTES = 64 * 1024 * 1024
# One solve's records (its two service events and its SolveRecord) above this are logged
# summarised (writer.SolveLog: arrays and strings cut, flagged in stats.log_truncated).
DEFAULT_MAX_RECORD_BYTES = 1024 * 1024
RECORD_MAX_ITEMS = 64  # values kept of an array of a summarised solve
RECORD_MAX_CHARS = 4096  # characters kept of a string of a summarised solve
DEFAULT_NODE_NAME = "/loadopt_node"
DEFAULT_SERVICE = "compute_best_configuration"

_SEPARATOR = "=" * 80
_PRIMITIVES = {
    "bool",
    "byte",
    "char",
    "float32",
    "float64",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "string",
    "wstring",
}
SERVICE_PART = re.compile(r"\b([A-Z][A-Za-z0-9]*)_(Request|Response|Event)\b")
ACTION_PART = re.compile(r"\b([A-Z][A-Za-z0-9]*)_(Goal|Result|Feedback)\b")
ACTION_SECTIONS = ("Goal", "Result", "Feedback")  # the three parts of a .action file, in order

# ---------------------------------------------------------------------------------------------
# Complete message definitions (ros2msg), built from the installed interface files


def _share_dirs() -> List[Path]:
    dirs = [
        Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p
    ]
    return dirs


def _interface_file(package: str, kind: str, name: str, ext: str) -> Path:
    """``share/<package>/<kind>/<name>.<ext>`` of the first prefix that has it.

    Looks in ``AMENT_PREFIX_PATH``, then for our own package in the source tree (``srv_defs``
    next to this package), so that a source checkout with the built interface package works.
    """
    for share in _share_dirs():
        path = share / package / kind / f"{name}.{ext}"
        if path.is_file():
            return path
    if package == INTERFACE_PACKAGE:
        path = Path(__file__).resolve().parent.parent / "srv_defs" / kind / f"{name}.{ext}"
        if path.is_file():
            return path
    shipped = Path(__file__).resolve().parent / "interfaces" / package / kind / f"{name}.{ext}"
    if shipped.is_file():  # a type of a package the ROS wheels lack (interfaces/README.md)
        return shipped
    try:  # a colcon workspace that is sourced differently
        from ament_index_python.packages import get_package_share_directory

        path = Path(get_package_share_directory(package)) / kind / f"{name}.{ext}"
        if path.is_file():
            return path
    except Exception:  # noqa: BLE001 - not installed, or package unknown
        pass
    raise FileNotFoundError(
        f"no definition {package}/{kind}/{name}.{ext} in AMENT_PREFIX_PATH "
        f"{os.environ.get('AMENT_PREFIX_PATH', '')!r}"
    )


# rosbag2's rule (rosbag2_cpp LocalMessageDefinitionSource, MSG_FIELD_TYPE_REGEX): the first word
# of a line, an optional array suffix, then white space, is a field type
_ROSBAG2_FIELD = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_ROSBAG2_PRIMITIVES = _PRIMITIVES - {"wstring"}


def _dependencies(text: str, package: str) -> List[str]:
    """The types the fields of a .msg text use, named as rosbag2 names them: as the field spells
    the type (``std_msgs/Header``), a bare name prefixed with ``package`` (``pkg/Name``); sorted
    (rosbag2 keeps them in a ``std::set``)."""
    deps: set[str] = set()
    for m in _ROSBAG2_FIELD.finditer(text):
        typ = m.group(1)
        if typ in _ROSBAG2_PRIMITIVES or typ in _PRIMITIVES:
            continue
        deps.add(typ if "/" in typ else f"{package}/{typ}")
    return sorted(deps)


def _split_name(name: str) -> Tuple[str, str, str]:
    """(package, kind, type) of ``pkg/Name``, ``pkg/msg/Name``, ``pkg/srv/Name_Part`` or
    ``pkg/action/Name_Part``."""
    parts = name.split("/")
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    raise ValueError(f"type name {name!r} is not pkg/Name or pkg/kind/Name")


def _msg_text(full_name: str) -> str:
    """The text of a type's interface file as rosbag2 reads it (the whole file), or for a
    service's ``Name_Request`` / ``Name_Response`` (a ``pkg/srv/`` or a bare ``pkg/`` name) that
    part of ``Name.srv``."""
    package, kind, name = _split_name(full_name)
    if kind == "action":
        return _action_text(package, name)
    if name.endswith("_Request") or name.endswith("_Response"):
        service, part = name.rsplit("_", 1)
        text = _interface_file(package, "srv", service, "srv").read_text()
        request, _, response = text.partition("\n---")
        body = request if part == "Request" else response.lstrip("-").lstrip("\n")
        return body.strip("\n") + "\n"
    return _interface_file(package, kind, name, "msg").read_text()


def _action_text(package: str, name: str) -> str:
    """The ``Goal``, ``Result`` or ``Feedback`` part (``Name_Part``) of ``Name.action``: the text
    between its ``---`` separator lines, as rosidl splits the file."""
    action, _, part = name.rpartition("_")
    if part not in ACTION_SECTIONS or not action:
        raise ValueError(f"action type {name!r} is not Name_Goal, Name_Result or Name_Feedback")
    text = _interface_file(package, "action", action, "action").read_text()
    sections = re.split(r"(?m)^---[ \t]*$", text)
    if len(sections) != 3:
        raise ValueError(f"{package}/action/{action}.action has {len(sections)} parts, not 3")
    return sections[ACTION_SECTIONS.index(part)].strip("\n") + "\n"


def _event_text(package: str, service: str) -> str:
    """The fields rosidl gives a service's ``Name_Event``: service_msgs/ServiceEventInfo and at
    most one request and one response, the parts spelled with their package and ``srv``
    namespace (``pkg/srv/Name_Request``: the rosidl type name, and one that every reader resolves
    alike; a bare ``Name_Request`` would be read as ``pkg/msg/...`` by some)."""
    return (
        "service_msgs/ServiceEventInfo info\n"
        f"{package}/srv/{service}_Request[<=1] request\n"
        f"{package}/srv/{service}_Response[<=1] response\n"
    )


def complete_definition(type_name: str) -> str:
    """The ``ros2msg`` complete definition of ``type_name`` (``pkg/msg/Name``, a service's
    ``pkg/srv/Name_Event`` or an action's ``pkg/action/Name_Goal`` / ``_Result`` /
    ``_Feedback``: that section of the .action file as the root text), in rosbag2's layout
    (rosbag2_cpp ``LocalMessageDefinitionSource``):
    the type's text as in its file, then, depth first, every type it uses once, each after a
    newline, a line of 80 ``=`` and ``MSG: <the type as the field spells it>`` (a bare name
    with the package of the definition that uses it: ``MSG: std_msgs/Header``, and
    ``MSG: geometry_msgs/Pose`` for PoseStamped's ``Pose pose``).

    A service event's root text is what rosidl generates for it (``_event_text``); its request
    and response follow as ``MSG: pkg/srv/Name_Request`` / ``_Response`` (as its fields spell
    them) with their part of the .srv. (rosbag2 itself writes a service-event channel as
    ``SRV: pkg/srv/Name`` with the whole .srv, a form that message-definition parsers do not
    read as the event type.)
    """
    package, kind, name = type_name.split("/")
    if kind == "srv" and name.endswith("_Event"):
        root = _event_text(package, name[: -len("_Event")])
    else:
        root = _msg_text(type_name)
    seen: set[str] = set()

    def expand(text: str, context: str) -> str:
        out = text
        for dep in _dependencies(text, context):
            if dep in seen:
                continue
            seen.add(dep)
            out += f"\n{_SEPARATOR}\nMSG: {dep}\n" + expand(_msg_text(dep), dep.split("/")[0])
        return out

    return expand(root, package)


# the offered_qos_profiles text of a channel (rosbag2's form; depth and durability filled in)
CHANNEL_QOS = (
    "- history: keep_last\n  depth: {depth}\n  reliability: reliable\n  durability: {durability}\n"
    "  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"
    "  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n"
    "  liveliness: automatic\n"
    "  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n"
    "  avoid_ros_namespace_conventions: false\n"
)
