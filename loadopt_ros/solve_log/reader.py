"""The solve log reader (mcap's stream reader, rosbags' typestore to decode; no ROS needed):
models, solves and path goals of one or more files.

Tolerates a file cut anywhere (a killed writer): every record before the cut is returned.
"""

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Dict, Iterable, List, Optional, Tuple, Type, Union

from ..paramfile import first_entry_parameters
from .definitions import (
    MODEL_RECORD_TYPE,
    PATH_GOAL_TYPE,
    PATH_RECORD_TYPE,
    PATH_RESULT_TYPE,
    REQUEST_RECEIVED,
    RESPONSE_SENT,
    SERVICE_EVENT_TYPE,
    SOLVE_RECORD_TYPE,
)
from .encoding import Decoders, load_text

if TYPE_CHECKING:
    from mcap.records import Message


@dataclass
class LoggedModel:
    model_id: str
    node_name: str
    urdf: str
    parameters: Dict[str, Any]  # the ros__parameters mapping
    stamp_ns: int


@dataclass
class LoggedSolve:
    """One logged call. ``request`` / ``response`` are decoded messages (attribute access, the
    field names of ComputeBestConfiguration.srv); None if their event is missing."""

    sequence_number: int
    stamp_ns: int
    model_id: str
    start_names: List[str]
    start_positions: List[float]
    start_source: str
    task_text: str
    status: int
    success: bool
    cost: float
    evaluations: int
    solve_time: float
    time_budget: float
    stats: Dict[str, Any]
    request: Any = None  # a decoded message (encoding.Decoders): attribute access
    response: Any = None
    file: Optional[Path] = None
    model_urdf: str = ""  # the URDF of the solve's ModelRecord (model_id), if in the files read

    @property
    def task(self) -> Optional[Dict[str, Any]]:
        """The task-file mapping (None when the request was rejected before a task existed).

        The node logs the task without its robot's URDF (the solve's ModelRecord holds it once);
        here it is put back as ``robot.urdf_xml``, so the mapping is a complete task file."""
        return _with_model_urdf(self.task_text, self.model_urdf)


@dataclass
class LoggedPath:
    """One logged ComputeBestPath goal (solve_log/path_log.py). ``goal`` / ``result`` are
    decoded messages (the field names of ComputeBestPath.action), None if missing; ``record``
    the decoded PathRecord."""

    sequence_number: int
    stamp_ns: int
    record: Any  # a decoded message (encoding.Decoders): attribute access
    goal: Any = None
    result: Any = None
    file: Optional[Path] = None
    model_urdf: str = ""

    @property
    def model_id(self) -> str:
        return str(self.record.model_id)

    @property
    def status(self) -> int:
        return int(self.record.status)

    @property
    def stats(self) -> Dict[str, Any]:
        return load_text(self.record.stats) or {}

    @property
    def path(self) -> Optional[Dict[str, Any]]:
        """The path-file mapping as the node resolved the goal (None when the goal was answered
        before a path task existed), with the robot's URDF put back as ``robot.urdf_xml`` from
        the goal's ModelRecord, so that it is a complete path file."""
        return _with_model_urdf(self.record.path, self.model_urdf)


def _with_model_urdf(text: str, model_urdf: str) -> Optional[Dict[str, Any]]:
    """The logged task or path file mapping of ``text`` (None when empty), with the model
    record's URDF put back as ``robot.urdf_xml`` when its robot names no model of its own."""
    if not text.strip():
        return None
    d = load_text(text)
    robot = d.get("robot") if isinstance(d, dict) else None
    if isinstance(robot, dict) and not ({"urdf", "urdf_xml", "model"} & set(robot)) and model_urdf:
        d["robot"] = {"urdf_xml": model_urdf, **robot}
    return d


@dataclass
class SolveLogContents:
    models: Dict[str, LoggedModel] = field(default_factory=dict)
    solves: List[LoggedSolve] = field(default_factory=list)
    paths: List[LoggedPath] = field(default_factory=list)
    complete: bool = True  # every file ended with a footer (false: truncated, still read)
    problems: List[str] = field(default_factory=list)


def _file_order(path: Path) -> Tuple[str, int]:
    """Sort key: the run's name, then the rotation index as a number (``_2`` before ``_10``)."""
    m = re.match(r"^(.*)_(\d+)\.mcap$", path.name)
    return (m.group(1), int(m.group(2))) if m else (path.stem, -1)


def log_files(paths: Iterable[Union[str, "os.PathLike[str]"]]) -> List[Path]:
    """The ``.mcap`` files named, folders expanded to their ``*.mcap`` (run by run, each in
    rotation order); a leading ``~`` is the home folder."""
    files: List[Path] = []
    for p in paths:
        p = Path(p).expanduser()  # "~/.ros/log/loadopt" as the shell would read it
        files.extend(sorted(p.glob("*.mcap"), key=_file_order) if p.is_dir() else [p])
    return files


def read_solve_log(*paths: Union[str, "os.PathLike[str]"]) -> SolveLogContents:
    """Read solve-log files (or folders of them). Tolerates a file cut anywhere (a killed
    writer): every record before the cut is returned, ``complete`` turns false."""
    out = SolveLogContents()
    for path in log_files(paths):
        found = _read_file(path, out)
        if not found.saw_footer:
            out.complete = False
            if not any(p.startswith(str(path)) for p in out.problems):
                out.problems.append(f"{path}: no footer (file not closed)")
        for msg in found.records:
            out.solves.append(_logged_solve(msg, found.events.get(msg.sequence_number, {}), path))
        out.paths.extend(_logged_paths(found.path_parts, path))
    for item in out.solves + out.paths:
        model = out.models.get(item.model_id)
        if model is not None:
            item.model_urdf = model.urdf
    return out


@dataclass
class _FileRecords:
    """What one file's stream holds so far: its schemas and channels by id, the service events
    by sequence number (``request`` / ``response``), the SolveRecords, the path action's parts
    by MCAP sequence (``goal`` / ``result`` / ``record``) and whether its footer was seen."""

    schemas: Dict[int, Any] = field(default_factory=dict)
    channels: Dict[int, Any] = field(default_factory=dict)
    decoders: Decoders = field(default_factory=Decoders)
    events: Dict[int, Dict[str, Any]] = field(default_factory=dict)
    records: List[Any] = field(default_factory=list)
    path_parts: Dict[int, Dict[str, Any]] = field(default_factory=dict)
    saw_footer: bool = False


def _read_file(path: Path, out: SolveLogContents) -> _FileRecords:
    """Every record of the file ``path`` up to its end or its cut; the models go straight into
    ``out.models``, a cut into ``out.problems``. Returns the file's other records."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, Footer, Message, Schema
    from mcap.stream_reader import StreamReader

    found = _FileRecords()
    with open(path, "rb") as f:
        try:
            for rec in StreamReader(f, record_size_limit=1 << 31).records:
                if isinstance(rec, Schema):
                    found.schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    found.channels[rec.id] = rec
                elif isinstance(rec, Footer):
                    found.saw_footer = True
                elif isinstance(rec, Message):
                    _take_message(found, rec, out)
        except (McapError, EOFError, ValueError, KeyError, struct_error()) as exc:
            out.problems.append(f"{path}: read stopped: {type(exc).__name__}: {exc}")
    return found


def _take_message(found: _FileRecords, rec: "Message", out: SolveLogContents) -> None:
    """Decode one MCAP message and file it by its schema: a model into ``out.models``, a service
    event, a SolveRecord or a path part into ``found`` (other types are skipped)."""
    schema = found.schemas[found.channels[rec.channel_id].schema_id]
    msg = found.decoders.decode(schema, rec.data)
    if schema.name == MODEL_RECORD_TYPE:
        out.models[msg.model_id] = _logged_model(msg)
    elif schema.name == SERVICE_EVENT_TYPE:
        info = msg.info
        slot = found.events.setdefault(info.sequence_number, {})
        if info.event_type == REQUEST_RECEIVED and msg.request:
            slot["request"] = msg.request[0]
        elif info.event_type == RESPONSE_SENT and msg.response:
            slot["response"] = msg.response[0]
    elif schema.name == SOLVE_RECORD_TYPE:
        found.records.append(msg)
    elif schema.name in _PATH_PARTS:
        found.path_parts.setdefault(rec.sequence, {})[_PATH_PARTS[schema.name]] = msg


def _stamp_ns(stamp: Any) -> int:
    """A builtin_interfaces Time as integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _logged_model(msg: Any) -> LoggedModel:
    """A decoded ModelRecord as a LoggedModel (its parameters: the ros__parameters mapping of
    the first node entry, empty when none)."""
    return LoggedModel(
        msg.model_id,
        msg.node_name,
        msg.urdf,
        first_entry_parameters(msg.parameters),
        _stamp_ns(msg.stamp),
    )


def _logged_solve(msg: Any, event: Dict[str, Any], path: Path) -> LoggedSolve:
    """A decoded SolveRecord with its service ``event`` (``request`` / ``response``, each may be
    missing) as a LoggedSolve of the file ``path``."""
    return LoggedSolve(
        sequence_number=msg.sequence_number,
        stamp_ns=_stamp_ns(msg.stamp),
        model_id=msg.model_id,
        start_names=list(msg.start.name),
        start_positions=[float(v) for v in msg.start.position],
        start_source=msg.start_source,
        task_text=msg.task,
        status=msg.status,
        success=msg.success,
        cost=msg.cost,
        evaluations=msg.evaluations,
        solve_time=msg.solve_time,
        time_budget=msg.time_budget,
        stats=load_text(msg.stats) or {},
        request=event.get("request"),
        response=event.get("response"),
        file=path,
    )


def _logged_paths(path_parts: Dict[int, Dict[str, Any]], path: Path) -> List[LoggedPath]:
    """The path goals of the file ``path`` that have a PathRecord, in MCAP sequence order of
    first appearance, each with its goal and result when logged."""
    return [
        LoggedPath(
            parts["record"].sequence_number,
            _stamp_ns(parts["record"].stamp),
            parts["record"],
            parts.get("goal"),
            parts.get("result"),
            path,
        )
        for parts in path_parts.values()
        if "record" in parts
    ]


_PATH_PARTS = {PATH_GOAL_TYPE: "goal", PATH_RESULT_TYPE: "result", PATH_RECORD_TYPE: "record"}


def struct_error() -> Type[Exception]:
    import struct

    return struct.error
