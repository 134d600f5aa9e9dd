"""The solve log writer: one MCAP file per node run, each solve committed durably.

See the package docstring (``loadopt_ros.solve_log``) for the layout and the durability rule.
``SolveLog`` holds the run's state (files, channels, the models, the sequence counter) and its
API; the committing stream, file names and the folder's size cap are ``files``, the encoding of
one solve's records ``solve_record``.
"""

import datetime
import os
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Dict, List, Mapping, Optional, Sequence, Union

from .definitions import (
    CHANNEL_QOS,
    DEFAULT_MAX_FILE_BYTES,
    DEFAULT_MAX_RECORD_BYTES,
    DEFAULT_NODE_NAME,
    DEFAULT_SERVICE,
    DEFAULT_TF_PREFIX,
    DESCRIPTION_TOPIC,
    MODEL_RECORD_TYPE,
    STRING_TYPE,
    TF_STATIC_TOPIC,
    TF_TYPE,
    Payloads,
    Positions,
    complete_definition,
)
from .encoding import Encoders, dump_yaml, ros_time
from .files import CommitFile, create_file, default_log_dir, mcap_writer, provisional_end
from .files import trim_folder
from .solve_record import solve_payloads
from .tf_records import (
    ModelFrames,
    description_payload,
    solve_configuration,
    static_payload,
    tf_payloads,
)

if TYPE_CHECKING:
    from mcap.writer import Writer


class SolveLog:
    """Writes the MCAP solve log of one node run. Thread-safe; never raises from its methods.

    ``SolveLog(log_dir=None, max_file_bytes=64 MiB, enabled=True, node_name="/loadopt_node",
    service_name=None, fsync=True)``: ``log_dir`` None = ``default_log_dir()``; ``service_name``
    None = ``<node_name>/compute_best_configuration`` (the service-event channel is
    ``<service_name>/_service_event``). With ``fsync=False`` a solve is handed to the OS
    (survives ``kill -9`` of the node, not a power loss) without waiting for the disk.
    ``max_total_bytes`` (None = no cap): the folder's ``loadopt_*.mcap`` files are kept within it,
    oldest removed first, never the current file (``removed`` lists what went).
    ``max_record_bytes`` (default 1 MiB): a solve whose records (two service events and the
    SolveRecord, CDR) are larger is logged summarised (arrays and strings cut, flagged in the
    record's ``stats.log_truncated``).
    ``tf_prefix`` (default ``loadopt/``): the frame prefix of the proposals on ``/tf``; each
    model's URDF goes to ``/robot_description`` (``tf_records``).

    A failed write (disk full, I/O error) cuts the file back to its last complete solve and
    rewrites that solve's provisional end, so every reader still opens it; logging then stops.

    ``ok`` is true while records are written; ``status`` is ``"ok"``, ``"disabled"`` or
    ``"failed"``; ``message`` says what happened last (the file, or why logging is off);
    ``path`` is the current file (None before / without one).
    """

    def __init__(
        self,
        log_dir: Union[str, "os.PathLike[str]", None] = None,
        max_file_bytes: int = DEFAULT_MAX_FILE_BYTES,
        enabled: bool = True,
        node_name: str = DEFAULT_NODE_NAME,
        service_name: Optional[str] = None,
        fsync: bool = True,
        max_total_bytes: Optional[int] = None,
        max_record_bytes: int = DEFAULT_MAX_RECORD_BYTES,
        tf_prefix: str = DEFAULT_TF_PREFIX,
    ) -> None:
        self._lock = threading.RLock()
        self.node_name = node_name if node_name.startswith("/") else "/" + node_name
        service = service_name or f"{self.node_name.rstrip('/')}/{DEFAULT_SERVICE}"
        self.service_name = service if service.startswith("/") else "/" + service
        self.max_file_bytes = int(max_file_bytes)
        self.fsync = bool(fsync)
        self.log_dir = Path(log_dir).expanduser() if log_dir else default_log_dir()
        self.path: Optional[Path] = None
        self.paths: List[Path] = []
        self.status = "disabled"
        self.message = "solve log disabled (log_enabled is false)"
        self._file: Optional[CommitFile] = None
        self._writer: Optional["Writer"] = None
        self._schemas: Dict[str, int] = {}
        self._channels: Dict[str, int] = {}
        self._models: Dict[str, bytes] = {}  # model_id -> serialized ModelRecord
        self._models_in_file: set[str] = set()
        self._sequence = 0
        self._encoders = Encoders()
        self._solves_in_file = 0
        self._last_log_time = 0  # ns: the log time of the file's last record (_log_time)
        self._started = datetime.datetime.now()
        self._index = 0
        self._stem = ""
        self._end = b""
        self.max_total_bytes = None if max_total_bytes is None else int(max_total_bytes)
        self.max_record_bytes = int(max_record_bytes)
        self.removed: List[Path] = []  # files the total-size cap removed
        self._others_bytes = 0  # the folder's other log files at the last scan
        self.tf_prefix = str(tf_prefix)
        self._frames: Dict[str, ModelFrames] = {}  # model_id -> its URDF tree (for /tf)
        self._descriptions: Dict[str, bytes] = {}  # model_id -> its /robot_description CDR
        if not enabled:
            return
        try:
            self._end = provisional_end()
            self._open_file()
        except Exception as exc:  # noqa: BLE001 - a log failure must not stop the node
            self._fail(f"cannot open the solve log in {self.log_dir}", exc)

    # -- state --------------------------------------------------------------------------------
    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def _fail(self, what: str, exc: BaseException) -> None:
        detail = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        self.status = "failed"
        self.message = f"solve log off: {what}: {type(exc).__name__}: {detail}"
        if self._file is not None:
            try:
                self._file.close()
            except OSError:
                pass
        self._file = None
        self._writer = None

    # -- file ---------------------------------------------------------------------------------
    def _open_file(self) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        fd, path, self._stem = create_file(self.log_dir, self._started, self._stem, self._index)
        self._file = CommitFile(fd, path, self.fsync)
        writer = self._writer = mcap_writer(self._file)
        self._schemas.clear()
        self._channels.clear()
        self._models_in_file.clear()
        self._solves_in_file = 0
        self._last_log_time = 0
        writer.add_metadata(
            "loadopt_solve_log",
            {
                "node_name": self.node_name,
                "service_name": self.service_name,
                "started": self._started.isoformat(),
                "file_index": str(self._index),
                "pid": str(os.getpid()),
            },
        )
        writer.flush()
        self._file.commit(self._end)
        self.path = path
        self.paths.append(path)
        self.status = "ok"
        self.message = f"solve log: {path}"
        self._enforce_total(rescan=True)

    def _enforce_total(self, rescan: bool = False) -> None:
        """Keep the folder's log files (``loadopt_*.mcap``, this writer's naming pattern) within
        ``max_total_bytes``: the oldest (modification time, then name) are removed first; the
        current file never is, even when it alone is over the cap. The folder is scanned when a
        file is opened, whenever the last scan's total plus the current file passes the cap, and
        once more when a file is finished (its summary lengthens it).
        """
        cap = self.max_total_bytes
        if cap is None or self.path is None:
            return
        if self._file is not None:
            current = self._file.position
        else:  # just finished (closed): its summary is on disk, the size is the file's
            try:
                current = self.path.stat().st_size
            except OSError:
                return
            rescan = True
        if not rescan and self._others_bytes + current <= cap:
            return
        self._others_bytes = trim_folder(self.log_dir, self.path, current, cap, self.removed)

    def _open(self) -> "tuple[Writer, CommitFile]":
        """The open file's writer and stream (a closed or failed log has none: RuntimeError)."""
        if self._writer is None or self._file is None:
            raise RuntimeError(f"the solve log has no open file ({self.status})")
        return self._writer, self._file

    def _channel(
        self, topic: str, type_name: str, durability: str = "volatile", depth: int = 10
    ) -> int:
        writer = self._open()[0]
        if topic not in self._channels:
            if type_name not in self._schemas:
                self._schemas[type_name] = writer.register_schema(
                    type_name, "ros2msg", complete_definition(type_name).encode()
                )
            self._channels[topic] = writer.register_channel(
                topic,
                "cdr",
                self._schemas[type_name],
                {"offered_qos_profiles": CHANNEL_QOS.format(depth=depth, durability=durability)},
            )
        return self._channels[topic]

    def _topic(self, leaf: str) -> str:
        return f"{self.node_name.rstrip('/')}/solve_log/{leaf}"

    def _log_time(self, now: int) -> int:
        """The MCAP log time of records written now: the write time, never before the file's
        last one (a wall clock stepped back by NTP included). Readers of a file without a summary
        (a killed node's; rosbags) need the messages in log-time order, so a record's own time
        (a request's arrival, a path goal's acceptance) is its publish time and in its stamp."""
        self._last_log_time = max(int(now), self._last_log_time)
        return self._last_log_time

    def _write_model(self, model_id: str, now: int) -> None:
        writer = self._open()[0]
        ch = self._channel(self._topic("model"), MODEL_RECORD_TYPE, "transient_local", 1)
        writer.add_message(ch, self._log_time(now), self._models[model_id], now)
        if model_id in self._descriptions:
            ch = self._channel(DESCRIPTION_TOPIC, STRING_TYPE, "transient_local", 1)
            writer.add_message(ch, self._log_time(now), self._descriptions[model_id], now)
        if model_id in self._frames:  # the fixed joints, once per model and file
            data = static_payload(self._encoders, self._frames[model_id], self.tf_prefix, now)
            ch = self._channel(TF_STATIC_TOPIC, TF_TYPE, "transient_local", 1)
            writer.add_message(ch, self._log_time(now), data, now)
        self._models_in_file.add(model_id)

    def _rotate_if_full(self) -> None:
        if self._file is None or self._file.position < self.max_file_bytes:
            return
        self._finish_file()
        self._index += 1  # the next file is opened by the next record (no empty files)

    def _finish_file(self) -> None:
        writer, f = self._open()
        self._writer, self._file = None, None
        writer.finish()
        f.commit()
        f.close()
        self._enforce_total()  # the summary has made the finished file longer

    # -- API ------------------------------------------------------------------------------------
    def log_model(
        self,
        model_id: str,
        urdf_xml: str,
        parameters: Mapping[str, Any],
        locked_joints: Optional[Dict[str, float]] = None,
    ) -> bool:
        """Record a model the node built: its URDF and every node parameter value (and the URDF
        on ``/robot_description``). Returns whether it is on disk. Solves refer to it by
        ``model_id``. ``locked_joints`` (name -> rad | m): the values the model holds them at,
        for the proposals' ``/tf``."""
        with self._lock:
            if not self.ok:
                return False
            try:
                now = time.time_ns()
                key = (
                    self.node_name.lstrip("/")
                    if self.node_name.count("/") == 1
                    else self.node_name
                )
                params_text = dump_yaml({key: {"ros__parameters": dict(parameters or {})}})
                record = {
                    "stamp": ros_time(now),
                    "model_id": str(model_id),
                    "node_name": self.node_name,
                    "urdf": str(urdf_xml or ""),
                    "parameters": params_text,
                }
                self._models[str(model_id)] = self._encoders.encode(MODEL_RECORD_TYPE, record)
                self._add_frames(str(model_id), str(urdf_xml or ""), locked_joints, now)
            except Exception as exc:  # noqa: BLE001
                self.message = (
                    f"solve log: model {model_id!r} not logged: {type(exc).__name__}: {exc}"
                )
                return False
            try:
                if self._file is None:
                    self._open_file()
                self._write_model(str(model_id), now)
                writer, stream = self._open()
                writer.flush()
                stream.commit(self._end)
                self.message = f"solve log: {self.path}"
                self._enforce_total()
                return True
            except Exception as exc:  # noqa: BLE001
                self._fail(f"writing to {self.path}", exc)
                return False

    def log_solve(
        self,
        request: Any,
        response: Any,
        start_joint_state: Any = None,
        start_source: str = "",
        task_dict: Optional[Dict[str, Any]] = None,
        stats: Optional[Dict[str, Any]] = None,
        model_id: str = "",
        stamp_ns: Optional[int] = None,
        sequence_number: Optional[int] = None,
        client_gid: Sequence[int] = (),
    ) -> bool:
        """Record one answered call; True once it is on disk (written and, by default, fsynced).

        ``request`` / ``response``: the ``ComputeBestConfiguration`` request and response
        messages. ``start_joint_state``: the start handed to the solver (a ``JointState`` or
        ``(names, positions)``; None = IK seeds). ``start_source``: e.g. ``"request.initial"``,
        ``"joint_states (age 0.02 s)"``, ``"ik seeds"``. ``task_dict``: the resolved task as
        ``taskfile.task_to_dict`` returns it (None when the request was rejected first).
        ``stats``: ``evaluations``, ``solve_time`` (s), ``status``, ``time_budget`` (s), and any
        more (all are kept as YAML). ``model_id``: as given to ``log_model``. ``stamp_ns``: when
        the request arrived (default now); ``sequence_number``: default a counter from 1.
        """
        with self._lock:
            if not self.ok:
                return False
            try:
                now = time.time_ns()
                stamp_ns = now if stamp_ns is None else int(stamp_ns)
                if sequence_number is None:
                    self._sequence += 1
                    sequence_number = self._sequence
                else:
                    self._sequence = max(self._sequence, int(sequence_number))
                payloads = solve_payloads(
                    self,
                    self._encoders,
                    request,
                    response,
                    start_joint_state,
                    start_source,
                    task_dict,
                    stats or {},
                    str(model_id),
                    stamp_ns,
                    now,
                    int(sequence_number),
                    client_gid,
                )
                conf = solve_configuration(response)
                frames = self._frames.get(str(model_id))
                if conf and frames is not None:  # the proposal on /tf
                    payloads += tf_payloads(
                        self._encoders, frames, [conf], self.tf_prefix, now, now
                    )
            except Exception as exc:  # noqa: BLE001 - a bad record loses this solve only
                self.message = f"solve log: solve not logged: {type(exc).__name__}: {exc}"
                return False
            return self._commit_group(payloads, str(model_id), int(sequence_number), now)

    def _add_frames(
        self, model_id: str, urdf_xml: str, locked: Positions | None, now: int
    ) -> None:
        """The model's /robot_description record and URDF tree; a URDF the tree cannot read
        keeps the model record and logs no /tf for it (``message`` says why)."""
        self._descriptions[model_id] = description_payload(self._encoders, urdf_xml, now)[2]
        try:
            self._frames[model_id] = ModelFrames(urdf_xml, locked)
        except Exception as exc:  # noqa: BLE001 - the model record is logged all the same
            self._frames.pop(model_id, None)
            self.message = f"solve log: no /tf for model {model_id!r}: {exc}"

    def model_frames(self, model_id: str) -> Optional[ModelFrames]:
        """The URDF tree of a logged model (None: not logged, or its URDF has no tree)."""
        return self._frames.get(str(model_id))

    def next_sequence(self) -> int:
        """The next sequence number of the run (solves and paths share the counter)."""
        with self._lock:
            self._sequence += 1
            return self._sequence

    def log_records(self, payloads: Payloads, model_id: str, sequence_number: int) -> bool:
        """Commit one group of already encoded records ``[(topic, type name, CDR bytes, publish
        time ns)]`` (the path log's goal, result and PathRecord: ``path_log``) as one unit, with
        the durability of ``log_solve`` (log time: now, ``_log_time``); the model record of
        ``model_id`` goes first if this file lacks it. True once it is on disk; never raises."""
        with self._lock:
            if not self.ok:
                return False
            return self._commit_group(
                payloads, str(model_id), int(sequence_number), time.time_ns()
            )

    def _commit_group(
        self, payloads: Payloads, model_id: str, sequence_number: int, now: int
    ) -> bool:
        try:
            if self._file is None:
                self._open_file()
            if model_id and model_id in self._models and model_id not in self._models_in_file:
                self._write_model(model_id, now)
            log_time = self._log_time(now)
            writer, stream = self._open()
            for topic, type_name, data, t in payloads:
                writer.add_message(
                    self._channel(topic, type_name),
                    log_time,
                    data,
                    int(t),
                    sequence=int(sequence_number) & 0xFFFFFFFF,
                )
            writer.flush()
            stream.commit(self._end)
            self._solves_in_file += 1
            self.message = f"solve log: {self.path}"
            self._enforce_total()
        except Exception as exc:  # noqa: BLE001
            self._fail(f"writing to {self.path}", exc)
            return False
        try:
            self._rotate_if_full()
        except Exception as exc:  # noqa: BLE001 - this group is on disk; the next ones are not
            self._fail(f"rotating to a new file in {self.log_dir}", exc)
        return True

    def close(self) -> None:
        """Write the summary (index, statistics) and close the file. Idempotent."""
        with self._lock:
            if self._file is None:
                if self.ok:
                    self.status, self.message = "closed", f"solve log closed: {self.path}"
                return
            try:
                self._finish_file()
                if self.ok:
                    self.status = "closed"
                    self.message = f"solve log closed: {self.path}"
            except Exception as exc:  # noqa: BLE001
                self._fail(f"closing {self.path}", exc)

    def __enter__(self) -> "SolveLog":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
