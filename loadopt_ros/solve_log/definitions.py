"""The solve log's message definitions: ros2msg complete definitions from the interface files.

The type names and constants of the three record kinds live here; ``complete_definition`` builds
the text a ``ros2msg`` schema holds (the root definition, then every dependency once).
"""

import os
import re
from pathlib import Path
from typing import List

INTERFACE_PACKAGE = "loadopt_interfaces"
SERVICE_TYPE = "ComputeBestConfiguration"
MODEL_RECORD_TYPE = f"{INTERFACE_PACKAGE}/msg/ModelRecord"
SOLVE_RECORD_TYPE = f"{INTERFACE_PACKAGE}/msg/SolveRecord"
SERVICE_EVENT_TYPE = f"{INTERFACE_PACKAGE}/srv/{SERVICE_TYPE}_Event"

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
_FIELD_TYPE = re.compile(r"^\s*([A-Za-z][A-Za-z0-9_/]*)(?:\[[^\]]*\])?\s+[A-Za-z]")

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


def _dependencies(text: str, package: str) -> List[str]:
    """Message types (``pkg/msg/Name``) named by the fields of a .msg text, sorted."""
    deps = set()
    for line in text.splitlines():
        line = line.split("#", 1)[0]
        m = _FIELD_TYPE.match(line)
        if not m or "=" in line:
            continue
        typ = m.group(1)
        if typ in _PRIMITIVES:
            continue
        parts = typ.split("/")
        if len(parts) == 1:
            deps.add(f"{package}/msg/{parts[0]}")
        elif len(parts) == 2:
            deps.add(f"{parts[0]}/msg/{parts[1]}")
        else:
            deps.add(typ)
    return sorted(deps)


def _msg_text(full_name: str) -> str:
    package, kind, name = full_name.split("/")
    if kind == "srv" and (name.endswith("_Request") or name.endswith("_Response")):
        service, part = name.rsplit("_", 1)
        text = _interface_file(package, "srv", service, "srv").read_text()
        request, _, response = text.partition("\n---")
        return (request if part == "Request" else response.lstrip("-").lstrip("\n")).strip(
            "\n"
        ) + "\n"
    return _interface_file(package, kind, name, "msg").read_text()


def complete_definition(type_name: str) -> str:
    """The ``ros2msg`` complete definition of ``type_name`` (``pkg/msg/Name`` or a service's
    ``pkg/srv/Name_Event``): its text, then every type it uses once, each after a line of 80 ``=``
    and ``MSG: pkg/msg/Name`` (the rosbag2 layout, docs/message_definition_encoding.md of rosbag2).

    A service event's text is what rosidl generates for it: ``service_msgs/ServiceEventInfo info``
    and bounded sequences ``Name_Request[<=1] request``, ``Name_Response[<=1] response``; the two
    parts follow as ``MSG: pkg/srv/Name_Request`` / ``_Response``.
    """
    package, kind, name = type_name.split("/")
    if kind == "srv" and name.endswith("_Event"):
        service = name[: -len("_Event")]
        root = (
            f"service_msgs/ServiceEventInfo info\n"
            f"{service}_Request[<=1] request\n"
            f"{service}_Response[<=1] response\n"
        )
        pending = [
            "service_msgs/msg/ServiceEventInfo",
            f"{package}/srv/{service}_Request",
            f"{package}/srv/{service}_Response",
        ]
    else:
        root = _msg_text(type_name)
        pending = _dependencies(root, package)
    parts = [root.rstrip("\n")]
    seen = set()

    def add(dep: str) -> None:
        if dep in seen:
            return
        seen.add(dep)
        text = _msg_text(dep)
        parts.append(f"{_SEPARATOR}\nMSG: {dep}\n{text.rstrip(chr(10))}")
        for sub in _dependencies(text, dep.split("/")[0]):
            add(sub)

    for dep in pending:
        add(dep)
    return "\n".join(parts) + "\n"
