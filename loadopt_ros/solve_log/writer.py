"""The solve log writer: one MCAP file per node run, each solve committed durably.

See the package docstring (``loadopt_ros.solve_log``) for the layout and the durability rule.
"""

import datetime
import math
import os
import threading
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from .definitions import (
    DEFAULT_MAX_FILE_BYTES,
    DEFAULT_MAX_RECORD_BYTES,
    DEFAULT_NODE_NAME,
    DEFAULT_SERVICE,
    MODEL_RECORD_TYPE,
    REQUEST_RECEIVED,
    RESPONSE_SENT,
    SERVICE_EVENT_TYPE,
    SOLVE_RECORD_TYPE,
    complete_definition,
)
from .encoding import (
    Encoders,
    bounded,
    dump_json,
    dump_yaml,
    field_of,
    joint_state_dict,
    load_text,
    message_to_dict,
    ros_time,
)


def default_log_dir() -> Path:
    """The ROS log area's ``loadopt`` folder: ``$ROS_LOG_DIR``, ``$ROS_HOME/log`` or
    ``~/.ros/log``."""
    if os.environ.get("ROS_LOG_DIR"):
        base = Path(os.environ["ROS_LOG_DIR"])
    elif os.environ.get("ROS_HOME"):
        base = Path(os.environ["ROS_HOME"]) / "log"
    else:
        base = Path.home() / ".ros" / "log"
    return base.expanduser() / "loadopt"


# ---------------------------------------------------------------------------------------------
# The file: MCAP written through a buffer, committed with one pwrite plus a provisional end

_QOS_TEMPLATE = (
    "- history: keep_last\n  depth: {depth}\n  reliability: reliable\n  durability: {durability}\n"
    "  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"
    "  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n"
    "  liveliness: automatic\n"
    "  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n"
    "  avoid_ros_namespace_conventions: false\n"
)


def _provisional_end() -> bytes:
    from mcap.data_stream import RecordBuilder
    from mcap.records import DataEnd, Footer

    builder = RecordBuilder()
    DataEnd(data_section_crc=0).write(builder)
    Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(builder)
    return builder.end() + b"\x89MCAP0\r\n"


class _CommitFile:
    """The stream ``mcap.writer.Writer`` writes into: bytes collect in memory; ``commit(end)``
    writes them, plus ``end`` (not counted as written), with one ``os.pwrite`` at the committed
    position, then fsyncs. The next commit starts where ``end`` started, overwriting it."""

    def __init__(self, fd: int, path: Path, fsync: bool):
        self.path = path
        self.fd = fd
        self.position = 0
        self.pending = bytearray()
        self.fsync = fsync
        self.end = b""  # the end written by the last commit (at ``position``)

    def write(self, data) -> int:
        self.pending += data
        return len(data)

    def tell(self) -> int:
        return self.position + len(self.pending)

    def flush(self) -> None:  # mcap's Writer.flush() calls it; commit() does the real work
        pass

    def commit(self, end: bytes = b"") -> None:
        """Write the pending bytes and ``end`` at the committed position. On an OS error (disk
        full, I/O error) the file is cut back to the last commit and that commit's end is
        written again (``restore``), then the error is raised: the file stays a valid MCAP."""
        data = bytes(self.pending) + end
        offset = 0
        try:
            while offset < len(data):
                offset += _pwrite(self.fd, data[offset:], self.position + offset)
            if not end:
                os.ftruncate(self.fd, self.position + len(self.pending))
            if self.fsync:
                os.fsync(self.fd)
        except OSError:
            self.restore()
            raise
        self.position += len(self.pending)
        self.pending.clear()
        self.end = end

    def restore(self) -> None:
        """Cut the file back to the last commit and rewrite that commit's end in place. The end's
        bytes were on disk there already, so this needs no new space. Best effort."""
        self.pending.clear()
        try:
            os.ftruncate(self.fd, self.position + len(self.end))
            written = 0
            while written < len(self.end):
                written += os.pwrite(self.fd, self.end[written:], self.position + written)
            os.fsync(self.fd)
        except OSError:
            pass

    def close(self) -> None:
        os.close(self.fd)


_pwrite = os.pwrite  # tests replace it to simulate a full disk


def _stat(stats: dict, default, *names):
    for key in names:
        if key in stats and stats[key] is not None:
            return stats[key]
    return default


def _solve_record(request, response, start, start_source, task_dict, stats, model_id, stamp_ns):
    """The SolveRecord of one solve as a dict (``sequence_number`` is set by the caller)."""
    status = _stat(stats, field_of(response, "status", 0), "status")
    budget = _stat(stats, field_of(request, "time_budget", 0.0), "time_budget")
    solve_time = _stat(stats, field_of(response, "solve_time", 0.0), "solve_time", "solve_time_s")
    return {
        "stamp": ros_time(stamp_ns),
        "sequence_number": 0,
        "model_id": model_id,
        "start": joint_state_dict(start),
        "start_source": str(start_source or ""),
        "task": "" if task_dict is None else dump_json(task_dict),
        "status": int(status),
        "success": bool(_stat(stats, field_of(response, "success", False), "success")),
        "cost": float(_stat(stats, field_of(response, "cost", math.nan), "cost")),
        "evaluations": int(_stat(stats, 0, "evaluations")),
        "solve_time": float(solve_time),
        "time_budget": float(budget),
        "stats": dump_json(stats),
    }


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

    A failed write (disk full, I/O error) cuts the file back to its last complete solve and
    rewrites that solve's provisional end, so every reader still opens it; logging then stops.

    ``ok`` is true while records are written; ``status`` is ``"ok"``, ``"disabled"`` or
    ``"failed"``; ``message`` says what happened last (the file, or why logging is off);
    ``path`` is the current file (None before / without one).
    """

    def __init__(
        self,
        log_dir=None,
        max_file_bytes: int = DEFAULT_MAX_FILE_BYTES,
        enabled: bool = True,
        node_name: str = DEFAULT_NODE_NAME,
        service_name: Optional[str] = None,
        fsync: bool = True,
        max_total_bytes: Optional[int] = None,
        max_record_bytes: int = DEFAULT_MAX_RECORD_BYTES,
    ):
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
        self._file: Optional[_CommitFile] = None
        self._writer = None
        self._schemas: Dict[str, int] = {}
        self._channels: Dict[str, int] = {}
        self._models: Dict[str, bytes] = {}  # model_id -> serialized ModelRecord
        self._models_in_file: set = set()
        self._sequence = 0
        self._encoders = Encoders()
        self._solves_in_file = 0
        self._started = datetime.datetime.now()
        self._index = 0
        self._stem = ""
        self._end = b""
        self.max_total_bytes = None if max_total_bytes is None else int(max_total_bytes)
        self.max_record_bytes = int(max_record_bytes)
        self.removed: List[Path] = []  # files the total-size cap removed
        self._others_bytes = 0  # the folder's other log files at the last scan
        if not enabled:
            return
        try:
            self._end = _provisional_end()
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
    def _create(self):
        """(fd, path) of a new file, created with O_EXCL so that no two writers share one.

        The first file of a run is ``loadopt_<start time>_0.mcap``; when that name is taken
        (another run, or another writer of this process, started in the same second) the stem
        gets ``-<pid>``, then ``-<pid>-<k>`` (k = 2, 3, ...). Rotations keep the stem."""
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL
        base = "loadopt_" + self._started.strftime("%Y_%m_%d-%H_%M_%S")
        stems = [self._stem] if self._stem else [base, f"{base}-{os.getpid()}"]
        stems += [f"{base}-{os.getpid()}-{k}" for k in range(2, 1000)]
        for stem in stems:
            path = self.log_dir / f"{stem}_{self._index}.mcap"
            try:
                fd = os.open(path, flags, 0o644)
            except FileExistsError:
                continue
            self._stem = stem
            return fd, path
        raise FileExistsError(f"no free file name for {base} in {self.log_dir}")

    def _open_file(self) -> None:
        from mcap.writer import CompressionType, Writer

        self.log_dir.mkdir(parents=True, exist_ok=True)
        fd, path = self._create()
        self._file = _CommitFile(fd, path, self.fsync)
        self._writer = Writer(
            self._file, chunk_size=1 << 30, compression=CompressionType.NONE, use_chunking=True
        )
        self._writer.start(profile="ros2", library="loadopt_ros solve_log")
        self._schemas.clear()
        self._channels.clear()
        self._models_in_file.clear()
        self._solves_in_file = 0
        self._writer.add_metadata(
            "loadopt_solve_log",
            {
                "node_name": self.node_name,
                "service_name": self.service_name,
                "started": self._started.isoformat(),
                "file_index": str(self._index),
                "pid": str(os.getpid()),
            },
        )
        self._writer.flush()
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
        others = []
        for path in self.log_dir.glob("loadopt_*.mcap"):
            try:
                st = path.stat()
            except OSError:
                continue
            if path != self.path and path.is_file():
                others.append((st.st_mtime_ns, path.name, path, st.st_size))
        others.sort()
        total = current + sum(o[3] for o in others)
        for _, _, path, size in others:
            if total <= cap:
                break
            try:
                path.unlink()
            except FileNotFoundError:  # another writer removed it
                pass
            total -= size
            self.removed.append(path)
        self._others_bytes = total - current

    def _channel(
        self, topic: str, type_name: str, durability: str = "volatile", depth: int = 10
    ) -> int:
        if topic not in self._channels:
            if type_name not in self._schemas:
                self._schemas[type_name] = self._writer.register_schema(
                    type_name, "ros2msg", complete_definition(type_name).encode()
                )
            self._channels[topic] = self._writer.register_channel(
                topic,
                "cdr",
                self._schemas[type_name],
                {"offered_qos_profiles": _QOS_TEMPLATE.format(depth=depth, durability=durability)},
            )
        return self._channels[topic]

    def _topic(self, leaf: str) -> str:
        return f"{self.node_name.rstrip('/')}/solve_log/{leaf}"

    def _write_model(self, model_id: str, now: int) -> None:
        ch = self._channel(self._topic("model"), MODEL_RECORD_TYPE, "transient_local", 1)
        self._writer.add_message(ch, now, self._models[model_id], now)
        self._models_in_file.add(model_id)

    def _rotate_if_full(self) -> None:
        if self._file is None or self._file.position < self.max_file_bytes:
            return
        self._finish_file()
        self._index += 1  # the next file is opened by the next record (no empty files)

    def _finish_file(self) -> None:
        writer, f = self._writer, self._file
        self._writer, self._file = None, None
        writer.finish()
        f.commit()
        f.close()
        self._enforce_total()  # the summary has made the finished file longer

    # -- API ------------------------------------------------------------------------------------
    def log_model(self, model_id: str, urdf_xml: str, parameters: Dict[str, Any]) -> bool:
        """Record a model the node built: its URDF and every node parameter value. Returns
        whether it is on disk. Solves refer to it by ``model_id``."""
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
            except Exception as exc:  # noqa: BLE001
                self.message = (
                    f"solve log: model {model_id!r} not logged: {type(exc).__name__}: {exc}"
                )
                return False
            try:
                if self._file is None:
                    self._open_file()
                self._write_model(str(model_id), now)
                self._writer.flush()
                self._file.commit(self._end)
                self.message = f"solve log: {self.path}"
                self._enforce_total()
                return True
            except Exception as exc:  # noqa: BLE001
                self._fail(f"writing to {self.path}", exc)
                return False

    def log_solve(
        self,
        request,
        response,
        start_joint_state=None,
        start_source: str = "",
        task_dict: Optional[dict] = None,
        stats: Optional[dict] = None,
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
                payloads = self._solve_payloads(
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
            except Exception as exc:  # noqa: BLE001 - a bad record loses this solve only
                self.message = f"solve log: solve not logged: {type(exc).__name__}: {exc}"
                return False
            return self._commit_group(payloads, str(model_id), int(sequence_number), now)

    def next_sequence(self) -> int:
        """The next sequence number of the run (solves and paths share the counter)."""
        with self._lock:
            self._sequence += 1
            return self._sequence

    def log_records(self, payloads, model_id: str, sequence_number: int) -> bool:
        """Commit one group of already encoded records ``[(topic, type name, CDR bytes, log time
        ns)]`` (the path log's goal, result and PathRecord: ``path_log``) as one unit, with the
        durability of ``log_solve``; the model record of ``model_id`` goes first if this file
        lacks it. True once it is on disk; never raises."""
        with self._lock:
            if not self.ok:
                return False
            return self._commit_group(
                payloads, str(model_id), int(sequence_number), time.time_ns()
            )

    def _commit_group(self, payloads, model_id: str, sequence_number: int, now: int) -> bool:
        try:
            if self._file is None:
                self._open_file()
            if model_id and model_id in self._models and model_id not in self._models_in_file:
                self._write_model(model_id, now)
            for topic, type_name, data, t in payloads:
                self._writer.add_message(
                    self._channel(topic, type_name),
                    t,
                    data,
                    t,
                    sequence=int(sequence_number) & 0xFFFFFFFF,
                )
            self._writer.flush()
            self._file.commit(self._end)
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

    def _solve_payloads(
        self,
        request,
        response,
        start,
        start_source,
        task_dict,
        stats,
        model_id,
        stamp_ns,
        now,
        sequence_number,
        client_gid,
    ):
        """[(topic, type, CDR bytes, log time)] of one solve: its two service events and its
        SolveRecord, bounded by ``max_record_bytes`` (``_bounded_payloads``)."""
        gid = [int(b) for b in client_gid][:16]
        gid += [0] * (16 - len(gid))
        info = {"client_gid": gid, "sequence_number": sequence_number}
        req, res = message_to_dict(request), message_to_dict(response)
        record = _solve_record(
            request, response, start, start_source, task_dict, stats, model_id, stamp_ns
        )
        record["sequence_number"] = sequence_number
        parts = (
            dict(info, event_type=REQUEST_RECEIVED, stamp=ros_time(stamp_ns)),
            dict(info, event_type=RESPONSE_SENT, stamp=ros_time(now)),
        )
        payloads = self._encode_solve(parts, req, res, record, now, stamp_ns)
        if sum(len(p[2]) for p in payloads) <= self.max_record_bytes:
            return payloads
        return self._bounded_payloads(parts, req, res, record, now, stamp_ns)

    def _encode_solve(self, parts, req, res, record, now, stamp_ns):
        enc = self._encoders.encode
        topic = f"{self.service_name.rstrip('/')}/_service_event"
        req_event = {"info": parts[0], "request": [req], "response": []}
        res_event = {"info": parts[1], "request": [], "response": [res]}
        return [
            (topic, SERVICE_EVENT_TYPE, enc(SERVICE_EVENT_TYPE, req_event), stamp_ns),
            (topic, SERVICE_EVENT_TYPE, enc(SERVICE_EVENT_TYPE, res_event), now),
            (self._topic("solve"), SOLVE_RECORD_TYPE, enc(SOLVE_RECORD_TYPE, record), now),
        ]

    def _bounded_payloads(self, parts, req, res, record, now, stamp_ns):
        """The solve summarised to fit ``max_record_bytes``: every array of the request, the
        response and the start cut to its first ``RECORD_MAX_ITEMS`` values, every string to its
        first ``RECORD_MAX_CHARS`` characters, the task dropped if it is over half the bound; the
        stats say what was cut (``log_truncated``: field -> original length)."""
        cut: Dict[str, int] = {}
        req = bounded(req, "request", cut)
        res = bounded(res, "response", cut)
        record = dict(record, start=bounded(record["start"], "start", cut))
        if len(record["task"]) > self.max_record_bytes // 2:
            cut["task"] = len(record["task"])
            record["task"] = ""
        stats = load_text(record["stats"])
        stats = bounded(stats, "stats", cut) if isinstance(stats, dict) else {}
        stats["log_truncated"] = dict(cut)
        stats["log_max_record_bytes"] = self.max_record_bytes
        record["stats"] = dump_json(stats)
        return self._encode_solve(parts, req, res, record, now, stamp_ns)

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

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
