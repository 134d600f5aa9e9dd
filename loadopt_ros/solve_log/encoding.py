"""Encoding of the solve log's records: plain values, JSON/YAML text fields, CDR from definitions.

Writer and reader both work from complete definitions (definitions.py), not from rclpy, so that
neither needs ROS at run time.
"""

import json
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any, Dict, Iterable, List, Optional, Tuple, Union

import numpy as np
import yaml

if TYPE_CHECKING:
    from mcap.records import Schema

from .definitions import (
    ACTION_PART,
    RECORD_MAX_CHARS,
    RECORD_MAX_ITEMS,
    SERVICE_PART,
    complete_definition,
)

# ---------------------------------------------------------------------------------------------
# Plain values for YAML: numpy arrays and scalars become lists, floats, ints


def plain(value: Any) -> Any:
    """``value`` with numpy arrays / scalars and tuples turned into lists, floats, ints, bools."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return [plain(v) for v in value.tolist()]
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if hasattr(value, "value") and hasattr(value, "name") and isinstance(value, int):  # IntEnum
        return int(value)
    if isinstance(value, Path):
        return str(value)
    return value


_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def dump_json(value: Any) -> str:
    """Per-solve records: JSON (a subset of YAML 1.2; ~20x faster to write than YAML here). Floats
    are written with repr(), so they read back to the same doubles; NaN and inf as JSON's NaN /
    Infinity tokens (Python's json reads them)."""
    return json.dumps(plain(value), separators=(",", ":"))


def load_text(text: str) -> Any:
    """A record's text field: JSON (what the node writes per solve) or YAML (older logs)."""
    if not text.strip():
        return None
    if text.lstrip().startswith(("{", "[")):
        try:
            return json.loads(text)
        except ValueError:
            pass
    return yaml.load(text, Loader=_LOADER)


def dump_yaml(value: Any) -> str:
    # safe_dump writes floats with repr(): the text reads back to the same doubles.
    # libyaml's emitter when present: the pure-Python one takes ~20 ms for a task with its URDF
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
    return yaml.dump(
        plain(value), Dumper=dumper, sort_keys=False, default_flow_style=None, width=100
    )


def message_to_dict(msg: Any) -> Any:
    """A ROS message object (rclpy generated class, or anything with the fields as attributes /
    keys) as nested dicts and lists of plain values, the form the CDR encoder takes."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {
            name: message_to_dict(getattr(msg, name)) for name in msg.get_fields_and_field_types()
        }
    if isinstance(msg, dict):
        return {k: message_to_dict(v) for k, v in msg.items()}
    if isinstance(msg, (list, tuple)):
        return [message_to_dict(v) for v in msg]
    if isinstance(msg, np.ndarray) or type(msg).__name__ == "array":
        return [message_to_dict(v) for v in msg.tolist()]
    if isinstance(msg, (np.generic,)):
        return msg.item()
    return msg


_DTYPES = {
    "bool": np.bool_,
    "byte": np.uint8,
    "char": np.uint8,
    "uint8": np.uint8,
    "int8": np.int8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
    "float32": np.float32,
    "float64": np.float64,
}


class Encoders:
    """CDR encoders built from the same complete definitions the file's schemas hold, with the
    public rosbags API (``get_types_from_msg``, ``typestore.serialize_cdr``); the bytes equal
    mcap_ros2's dynamic encoder's (tested).

    Encoding from the definition, not with ``rclpy.serialization``: rmw_fastrtps (Jazzy) returns
    serialized messages with up to 8 trailing bytes of uninitialised memory after some types
    (e.g. sensor_msgs/JointState), which strict readers (rosbags) reject as a size mismatch.
    A field a value does not give gets its type's default (0, "", false, empty).
    """

    def __init__(self) -> None:
        from .. import optional

        optional.require("rosbags")  # MissingDependency: the log says why it is off
        from rosbags.typesys import Stores, get_typestore

        self._store = get_typestore(Stores.EMPTY)
        self._known: Dict[str, str] = {}  # type name -> rosbags' name of it

    def _name(self, type_name: str) -> str:
        name = self._known.get(type_name)
        if name is None:
            from rosbags.typesys import get_types_from_msg
            from rosbags.typesys.msg import normalize_msgtype

            types = get_types_from_msg(complete_definition(type_name), type_name)
            self._store.register({k: v for k, v in types.items() if k not in self._store.types})
            name = self._known[type_name] = normalize_msgtype(type_name)
        return name

    def encode(self, type_name: str, value: Any) -> bytes:
        name = self._name(type_name)
        msg = self._build(name, message_to_dict(value))
        return bytes(self._store.serialize_cdr(msg, name))

    def _build(self, name: str, value: Optional[Dict[str, Any]]) -> Any:
        _consts, fields = self._store.fielddefs[name]
        value = value or {}
        return self._store.types[name](
            **{f: self._value(kind, value.get(f)) for f, kind in fields}
        )

    def _value(self, kind: Any, value: Any) -> Any:
        """A field value in the form rosbags serialises (``kind``: its (Nodetype, args))."""
        from rosbags.interfaces import Nodetype

        nodetype, args = kind
        if nodetype == Nodetype.BASE:
            return _base(args[0], value)
        if nodetype == Nodetype.NAME:
            return self._build(args, value)
        sub, _size = args
        items = [] if value is None else list(value)
        if sub[0] == Nodetype.BASE and sub[1][0] in _DTYPES:
            return np.array([_base(sub[1][0], v) for v in items], dtype=_DTYPES[sub[1][0]])
        return [self._value(sub, v) for v in items]


def _base(typ: str, value: Any) -> Union[str, bool, float, int]:
    """A primitive value of ROS type ``typ`` (None = its default)."""
    if typ in ("string", "wstring"):
        return "" if value is None else str(value)
    if typ == "bool":
        return bool(value) if value is not None else False
    if typ in ("float32", "float64"):
        return float(value) if value is not None else 0.0
    return int(value) if value is not None else 0


def bounded(
    value: Any,
    path: str,
    cut: Dict[str, int],
    items: int = RECORD_MAX_ITEMS,
    chars: int = RECORD_MAX_CHARS,
) -> Any:
    """``value`` (plain dicts / lists / strings) with every list longer than ``items`` cut to its
    first ``items`` values and every string longer than ``chars`` to its first ``chars``
    characters; ``cut`` gets ``path -> original length`` of each (``a.b[2]`` paths)."""
    if isinstance(value, dict):
        return {k: bounded(v, f"{path}.{k}", cut, items, chars) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        if len(value) > items:
            cut[path] = len(value)
            value = value[:items]
        return [bounded(v, f"{path}[{i}]", cut, items, chars) for i, v in enumerate(value)]
    if isinstance(value, str) and len(value) > chars:
        cut[path] = len(value)
        return value[:chars]
    return value


def summarised(
    messages: Iterable[Tuple[str, Any]],
    record: Dict[str, Any],
    text_field: str,
    max_record_bytes: int,
) -> Tuple[List[Any], Dict[str, Any]]:
    """One record group (a solve's or a path goal's) summarised to fit ``max_record_bytes``:
    ``messages`` ``[(name, plain value)]`` (the request and response, or the goal and result)
    ``bounded`` under their names, the record's ``start`` bounded, its ``text_field`` (the task or
    path JSON) dropped if over half the bound, its ``stats`` bounded and told what was cut
    (``log_truncated``: field -> original length; ``log_max_record_bytes``). Returns (the
    bounded messages in order, the record)."""
    cut: Dict[str, int] = {}
    out = [bounded(value, name, cut) for name, value in messages]
    record = dict(record, start=bounded(record["start"], "start", cut))
    if len(record[text_field]) > max_record_bytes // 2:
        cut[text_field] = len(record[text_field])
        record[text_field] = ""
    stats = load_text(record["stats"])
    stats = bounded(stats, "stats", cut) if isinstance(stats, dict) else {}
    stats["log_truncated"] = dict(cut)
    stats["log_max_record_bytes"] = max_record_bytes
    record["stats"] = dump_json(stats)
    return out, record


def ros_time(ns: int) -> Dict[str, int]:
    return {"sec": int(ns // 1_000_000_000), "nanosec": int(ns % 1_000_000_000)}


def joint_state_dict(start: Any) -> Dict[str, Any]:
    if start is None:
        return {}
    if isinstance(start, (tuple, list)) and len(start) == 2:
        names, positions = start
        return {"name": [str(n) for n in names], "position": [float(v) for v in positions]}
    return message_to_dict(start)


def field_of(msg: Any, name: str, default: Any) -> Any:
    if isinstance(msg, dict):
        return msg.get(name, default)
    return getattr(msg, name, default)


_SRV_TYPE = re.compile(r"\b([a-zA-Z][a-zA-Z0-9_]*)/(?:srv|action)/([A-Z][A-Za-z0-9_]*)")


def for_mcap_ros2(name: str, text: str) -> Tuple[str, str]:
    """(name, text) of a schema in the form mcap_ros2's parser takes: a service part's name
    joined (``Name_Request`` -> ``NameRequest``, likewise an action's ``Name_Goal``, ``_Result``,
    ``_Feedback``) and ``pkg/srv/Name`` / ``pkg/action/Name`` spelled ``pkg/Name`` (its .msg
    parser refuses both forms). Only names change; the layout, and so the decoding, is the
    same. Old logs (bare ``Name_Request`` fields, ``MSG: pkg/srv/...`` / ``MSG: pkg/msg/...``
    headers) and new ones (rosbag2's names) both come out readable."""
    name, text = (ACTION_PART.sub(r"\1\2", SERVICE_PART.sub(r"\1\2", x)) for x in (name, text))
    return _SRV_TYPE.sub(r"\1/\2", name), _SRV_TYPE.sub(r"\1/\2", text)


class Decoders:
    """CDR decoders from the ros2msg schemas of one file, with rosbags' public API (as its
    ``AnyReader`` does): each schema's types registered from its text (``get_types_from_msg``)
    into the file's own typestore, messages read with ``typestore.deserialize_cdr``. rosbags
    reads every file this project wrote: the service-event channel (``Name_Event`` with
    ``pkg/srv/Name_Request`` fields), the action parts, old logs' ``MSG: pkg/msg/Name`` headers.

    A decoded message is a ``types.SimpleNamespace`` of plain values (primitive arrays as lists
    of Python numbers, uint8 arrays as lists of ints), so that callers see the same values
    whichever reader wrote them. One ``Decoders`` per file: a type's definition may differ
    between files (older logs), never within one.
    """

    def __init__(self) -> None:
        from .. import optional

        optional.require("rosbags")  # MissingDependency: the log says why it is off
        from rosbags.typesys import Stores, get_typestore

        self._store = get_typestore(Stores.EMPTY)
        self._by_schema: Dict[int, str] = {}  # schema id -> the rosbags type name

    def _name(self, schema: "Schema") -> str:
        name = self._by_schema.get(schema.id)
        if name is None:
            from rosbags.typesys import get_types_from_msg
            from rosbags.typesys.msg import normalize_msgtype

            types = get_types_from_msg(schema.data.decode(), schema.name)
            self._store.register({k: v for k, v in types.items() if k not in self._store.types})
            name = self._by_schema[schema.id] = normalize_msgtype(schema.name)
        return name

    def decode(self, schema: "Schema", data: bytes) -> Any:
        """The message of CDR ``data`` under ``schema`` (an mcap Schema record)."""
        return _plain_message(self._store.deserialize_cdr(bytes(data), self._name(schema)))


def _plain_message(value: Any) -> Any:
    """A rosbags message (dataclass) as nested SimpleNamespaces of plain values."""
    from types import SimpleNamespace

    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain_message(v) for v in value]
    fields = getattr(value, "__dataclass_fields__", None)
    if fields is None:
        return value.item() if isinstance(value, np.generic) else value
    return SimpleNamespace(
        **{k: _plain_message(getattr(value, k)) for k in fields if k != "__msgtype__"}
    )
