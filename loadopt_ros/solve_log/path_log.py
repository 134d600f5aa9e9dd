"""The path action's records in the solve log: one ComputeBestPath goal and its result.

Three records per goal, committed together by ``SolveLog.log_records`` (one MCAP chunk, the
provisional end, fsync: the durability of a solve), all with the MCAP sequence number of the goal
(``SolveLog.next_sequence``, shared with the solves):

- ``<node>/compute_best_path/goal``: ``loadopt_interfaces/action/ComputeBestPath_Goal``, the goal
  as the client sent it (publish time: acceptance; the log time of all three is when they are
  written, ``SolveLog._log_time``);
- ``<node>/compute_best_path/result``: ``loadopt_interfaces/action/ComputeBestPath_Result``, the
  result as sent (publish time: the result);
- ``<node>/solve_log/path``: ``loadopt_interfaces/msg/PathRecord``: the goal id, the model id
  (its ModelRecord holds the URDF and the node's parameters), the start and its source, the path
  task as the node resolved it (a path file, JSON, without the URDF), status, cost and statistics.

Schemas: ``ros2msg`` complete definitions (``definitions.complete_definition``: an action part's
root text is its section of the .action file, rosbag2's layout), CDR encoding.

Bounds: a goal whose three records exceed ``SolveLog.max_record_bytes`` is logged summarised, as a
solve is: every array cut to its first ``RECORD_MAX_ITEMS`` values, every string to
``RECORD_MAX_CHARS`` characters, the path task dropped if it is over half the bound, and the
record's ``stats.log_truncated`` says what was cut (such a path is not replayed). No function here
raises: a record that cannot be encoded loses that goal's log entry only (``SolveLog.message`` says
why), and the goal's result is sent all the same.
"""

import threading
import time
from typing import Any, Dict, List, Optional, Sequence

from .definitions import (
    DEFAULT_ACTION,
    PATH_GOAL_TYPE,
    PATH_RECORD_TYPE,
    PATH_RESULT_TYPE,
    Payload,
)
from .encoding import (
    Encoders,
    dump_json,
    joint_state_dict,
    message_to_dict,
    ros_time,
    summarised,
)
from .log_target import RecordLog

_ENCODERS = Encoders()  # the path records' CDR encoders (types registered on first use)
_ENCODE_LOCK = threading.Lock()  # a BUSY answer may be logged while a path's record is


def _encode(type_name: str, value: Any) -> bytes:
    with _ENCODE_LOCK:
        return _ENCODERS.encode(type_name, value)


def action_topic(log: RecordLog, leaf: str) -> str:
    """``<node>/compute_best_path/<leaf>`` of the log's node."""
    return f"{log.node_name.rstrip('/')}/{DEFAULT_ACTION}/{leaf}"


def record_topic(log: RecordLog) -> str:
    """``<node>/solve_log/path`` of the log's node."""
    return f"{log.node_name.rstrip('/')}/solve_log/path"


def path_record(
    stamp_ns: int,
    goal_id: Sequence[int],
    model_id: str,
    start: Any,
    start_source: str,
    path_dict: Optional[Dict[str, Any]],
    result: Any,
    stats: Dict[str, Any],
) -> Dict[str, Any]:
    """The PathRecord of one goal as a dict (``sequence_number`` set by ``log_path``).
    ``result``: the ComputeBestPath result message (or its dict)."""
    res = message_to_dict(result)
    gid = [int(b) & 0xFF for b in goal_id][:16]
    gid += [0] * (16 - len(gid))
    return {
        "stamp": ros_time(stamp_ns),
        "sequence_number": 0,
        "goal_id": gid,
        "model_id": str(model_id),
        "start": joint_state_dict(start),
        "start_source": str(start_source or ""),
        "path": "" if path_dict is None else dump_json(path_dict),
        "status": int(res.get("status", 0)),
        "success": bool(res.get("success", False)),
        "path_cost": float(res.get("path_cost", float("nan"))),
        "n_waypoints": int(stats.get("n_waypoints", 0)),
        "waypoints_covered": waypoints_covered(res),
        "solve_time": float(res.get("solve_time", 0.0)),
        "time_budget": float(stats.get("time_budget", 0.0)),
        "stats": dump_json(stats),
    }


def waypoints_covered(res: Dict[str, Any]) -> int:
    """Waypoints a result (as a dict) covers: its ``waypoint_positions`` rows (the result
    schema with a timed trajectory), else, in the older schema, its trajectory's points (one
    per waypoint then)."""
    names = res.get("load_joint_names") or []
    if names:
        return len(res.get("waypoint_positions") or []) // len(names)
    return len((res.get("trajectory") or {}).get("points") or [])


def _payloads(
    log: RecordLog, goal: Any, result: Any, record: Dict[str, Any], stamp_ns: int, now: int
) -> List[Payload]:
    return [
        (action_topic(log, "goal"), PATH_GOAL_TYPE, _encode(PATH_GOAL_TYPE, goal), stamp_ns),
        (action_topic(log, "result"), PATH_RESULT_TYPE, _encode(PATH_RESULT_TYPE, result), now),
        (record_topic(log), PATH_RECORD_TYPE, _encode(PATH_RECORD_TYPE, record), now),
    ]


def _summarised(
    log: RecordLog, goal: Any, result: Any, record: Dict[str, Any], stamp_ns: int, now: int
) -> List[Payload]:
    (goal, result), record = summarised(
        (("goal", goal), ("result", result)), record, "path", log.max_record_bytes
    )
    return _payloads(log, goal, result, record, stamp_ns, now)


def log_path(
    log: Optional[RecordLog],
    goal: Any,
    result: Any,
    record: Dict[str, Any],
    stamp_ns: Optional[int] = None,
) -> bool:
    """Commit one goal's three records (module docstring) to the SolveLog ``log``; True once they
    are on disk. ``goal`` / ``result``: the action's Goal and Result messages (or dicts);
    ``record``: ``path_record(...)``. Never raises."""
    if log is None or not log.ok:
        return False
    try:
        now = time.time_ns()
        stamp_ns = now if stamp_ns is None else int(stamp_ns)
        seq = log.next_sequence()
        record = dict(record, sequence_number=seq)
        goal_d, result_d = message_to_dict(goal), message_to_dict(result)
        payloads = _payloads(log, goal_d, result_d, record, stamp_ns, now)
        if sum(len(p[2]) for p in payloads) > log.max_record_bytes:
            payloads = _summarised(log, goal_d, result_d, record, stamp_ns, now)
    except Exception as exc:  # noqa: BLE001 - a bad record loses this goal's entry only
        log.message = f"solve log: path not logged: {type(exc).__name__}: {exc}"
        return False
    return log.log_records(payloads, str(record.get("model_id", "")), seq)
