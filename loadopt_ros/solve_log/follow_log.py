"""A follow session in the solve log: its start, its cycles (every ``log_every``-th), its
statuses and branch proposals, and reading them back for replay (online/replay.py).

Channels (CDR, ros2msg complete definitions, as every channel of the log):

- ``<node>/follow/record``: ``loadopt_interfaces/msg/FollowRecord`` (kind "session": the options
  as a task-file dict with the robot inline and the model's limits (``session_inputs``) and the
  settings; kind "cycle": the state before the cycle, its inputs, its command);
- ``<node>/follow/status``: ``loadopt_interfaces/msg/FollowStatus`` of each logged cycle;
- ``<node>/follow/proposal``: ``loadopt_interfaces/msg/BranchProposal``, every proposal.

``FollowLogWriter`` queues encoded records and commits them in groups from its own thread (at
most every ``COMMIT_PERIOD`` s), so that the cycle never waits for the disk; a record that
cannot be encoded is counted and dropped, never raised.
"""

import json
import queue
import threading
import time
from typing import TYPE_CHECKING, Any, Dict, Iterable, List, Optional, Sequence, Tuple, Union

from .definitions import Payload
from .encoding import Encoders, message_to_dict, ros_time
from .log_target import RecordLog

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..online.replay import ReplayResult
    from ..online.settings import FollowSettings
    from ..task import LoadTask

Queued = Tuple[str, str, Any, int]  # (channel leaf, type name, plain value, publish time ns)
FollowRecordDict = Dict[str, Any]  # a decoded FollowRecord (read_follow_records)

RECORD_TYPE = "loadopt_interfaces/msg/FollowRecord"
STATUS_TYPE = "loadopt_interfaces/msg/FollowStatus"
PROPOSAL_TYPE = "loadopt_interfaces/msg/BranchProposal"
COMMIT_PERIOD = 0.5  # s
MAX_QUEUE = 10000  # records waiting; more are dropped (counted)


def _topic(log: RecordLog, leaf: str) -> str:
    return f"{log.node_name.rstrip('/')}/follow/{leaf}"


class FollowLogWriter:
    """Queued, grouped commits of one session's records to a ``SolveLog``."""

    def __init__(self, log: RecordLog, model_id: str) -> None:
        self.log, self.model_id = log, model_id
        self._enc = Encoders()
        self._q: "queue.Queue[Optional[Queued]]" = queue.Queue(MAX_QUEUE)
        self.dropped = 0
        self.written = 0
        self._thread = threading.Thread(target=self._run, name="follow-log", daemon=True)
        self._thread.start()

    def put(self, leaf: str, type_name: str, value: Any) -> None:
        try:
            self._q.put_nowait((leaf, type_name, message_to_dict(value), time.time_ns()))
        except queue.Full:
            self.dropped += 1

    def record(
        self,
        session_id: str,
        kind: str,
        cycle: int,
        state: Any,
        inputs: Any,
        command: Optional[Sequence[float]],
        held: bool,
        reason: str,
    ) -> None:
        self.put(
            "record",
            RECORD_TYPE,
            {
                "stamp": ros_time(time.time_ns()),
                "session_id": session_id,
                "kind": kind,
                "cycle": int(cycle),
                "model_id": self.model_id,
                "state": json.dumps(state),
                "inputs": json.dumps(inputs),
                "command": [] if command is None else list(command),
                "held": bool(held),
                "reason": str(reason)[:2000],
            },
        )

    def _run(self) -> None:
        stop = False
        while not stop:
            batch: List[Queued] = []
            deadline = time.monotonic() + COMMIT_PERIOD
            while time.monotonic() < deadline:
                try:
                    item = self._q.get(timeout=max(0.0, deadline - time.monotonic()))
                except queue.Empty:
                    break
                if item is None:
                    stop = True
                    break
                batch.append(item)
            if batch:
                self._commit(batch)

    def _commit(self, batch: List[Queued]) -> None:
        payloads: List[Payload] = []
        for leaf, type_name, value, t in batch:
            try:
                payloads.append(
                    (_topic(self.log, leaf), type_name, self._enc.encode(type_name, value), t)
                )
            except Exception:  # noqa: BLE001 - a bad record is dropped, counted
                self.dropped += 1
        if payloads and self.log.log_records(payloads, self.model_id, self.log.next_sequence()):
            self.written += len(payloads)
        else:
            self.dropped += len(payloads)

    def close(self, timeout: float = 5.0) -> Tuple[bool, str]:
        """Commit what is queued; (ok, message)."""
        self._q.put(None)
        self._thread.join(timeout)
        msg = f"{self.written} follow records in {self.log.path}"
        if self.dropped:
            msg += f"; {self.dropped} dropped"
        return self.dropped == 0, msg


def session_inputs(model: "RobotModel", options: "LoadTask") -> Dict[str, Any]:
    """What a session record keeps to rebuild the session offline: the options as a task-file
    dict with the robot inline (URDF, SRDF) and the model's effort and position limits (the
    node's overrides are not part of a task file)."""
    from ..taskfile import task_to_dict

    def fl(a: Iterable[float]) -> List[float]:
        return [float(v) for v in a]

    return {
        "task": task_to_dict(model, options),
        "effort_limits": fl(model.effort_limit),
        "lower": fl(model.lower),
        "upper": fl(model.upper),
    }


def session_from_record(
    record: FollowRecordDict,
) -> Tuple["RobotModel", "LoadTask", "FollowSettings", bool]:
    """(model, options, FollowSettings, measured_wrench) of a decoded session record."""
    import numpy as np

    from ..online import FollowSettings
    from ..taskfile import task_from_dict

    d = record["inputs"]
    model, options = task_from_dict(d["task"])
    model.effort_limit = np.array(d["effort_limits"], dtype=float)
    model.lower, model.upper = np.array(d["lower"]), np.array(d["upper"])
    settings = dict(record["state"])
    measured = bool(settings.pop("measured_wrench", True))
    return model, options, FollowSettings(**settings), measured


def replay_follow_log(
    paths: Union[str, Iterable[str]],
) -> List[Tuple[str, "ReplayResult"]]:
    """Every logged follow session of ``paths`` run again: [(session id, ReplayResult)]."""
    from ..online.replay import replay

    sessions, cycles = read_follow_records(paths)
    out = []
    for s in sessions:
        model, options, settings, measured = session_from_record(s)
        mine = [c for c in cycles if c["session_id"] == s["session_id"]]
        out.append((s["session_id"], replay(model, options, settings, mine, measured)))
    return out


def read_follow_records(
    paths: Union[str, Iterable[str]],
) -> Tuple[List[FollowRecordDict], List[FollowRecordDict]]:
    """(session records, cycle records) of the log files ``paths``, decoded: dicts with the
    FollowRecord fields, ``state`` and ``inputs`` parsed from JSON."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    sessions: List[FollowRecordDict] = []
    cycles: List[FollowRecordDict] = []
    for path in [paths] if isinstance(paths, str) else paths:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for schema, channel, msg, dec in reader.iter_decoded_messages():
                if schema is None or schema.name != RECORD_TYPE:
                    continue
                d = {
                    k: getattr(dec, k)
                    for k in ("session_id", "kind", "cycle", "model_id", "held", "reason")
                }
                d["state"] = json.loads(dec.state)
                d["inputs"] = json.loads(dec.inputs)
                d["command"] = list(dec.command) or None
                (sessions if dec.kind == "session" else cycles).append(d)
    return sessions, cycles
