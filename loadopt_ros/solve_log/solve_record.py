"""One solve's records: its two service events and its SolveRecord, encoded and bounded.

``solve_payloads(log, encoders, ...)`` returns ``[(topic, type name, CDR bytes, publish time ns)]``
for one answered call: the request event (at arrival) and the response event on
``<service>/_service_event``, the SolveRecord on ``<node>/solve_log/solve`` (both at ``now``). A
solve whose three records are over ``max_record_bytes`` is logged summarised: arrays and strings
cut, the task dropped when it is over half the bound, what was cut named in the record's
``stats.log_truncated``.
"""

import math
from typing import Any, Dict, List, Optional, Sequence, Tuple

from .definitions import (
    REQUEST_RECEIVED,
    RESPONSE_SENT,
    SERVICE_EVENT_TYPE,
    SOLVE_RECORD_TYPE,
    Payload,
)
from .encoding import (
    Encoders,
    dump_json,
    field_of,
    joint_state_dict,
    message_to_dict,
    ros_time,
    summarised,
)
from .log_target import RecordLog

Parts = Tuple[Dict[str, Any], Dict[str, Any]]  # the request's and the response's event info


def _stat(stats: Dict[str, Any], default: Any, *names: str) -> Any:
    for key in names:
        if key in stats and stats[key] is not None:
            return stats[key]
    return default


def solve_record(
    request: Any,
    response: Any,
    start: Any,
    start_source: Optional[str],
    task_dict: Optional[Dict[str, Any]],
    stats: Dict[str, Any],
    model_id: str,
    stamp_ns: int,
) -> Dict[str, Any]:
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


def solve_topic(log: RecordLog) -> str:
    """``<node>/solve_log/solve`` of the log's node."""
    return f"{log.node_name.rstrip('/')}/solve_log/solve"


def event_topic(log: RecordLog) -> str:
    """``<service>/_service_event`` of the log's service."""
    return f"{log.service_name.rstrip('/')}/_service_event"


def solve_payloads(
    log: RecordLog,
    encoders: Encoders,
    request: Any,
    response: Any,
    start: Any,
    start_source: Optional[str],
    task_dict: Optional[Dict[str, Any]],
    stats: Dict[str, Any],
    model_id: str,
    stamp_ns: int,
    now: int,
    sequence_number: int,
    client_gid: Sequence[int],
) -> List[Payload]:
    """[(topic, type, CDR bytes, publish time)] of one solve for the SolveLog ``log`` (its
    ``node_name``, ``service_name``, ``max_record_bytes``): its two service events and its
    SolveRecord, summarised when over ``max_record_bytes`` (``_bounded_payloads``)."""
    gid = [int(b) for b in client_gid][:16]
    gid += [0] * (16 - len(gid))
    info = {"client_gid": gid, "sequence_number": sequence_number}
    req, res = message_to_dict(request), message_to_dict(response)
    record = solve_record(
        request, response, start, start_source, task_dict, stats, model_id, stamp_ns
    )
    record["sequence_number"] = sequence_number
    parts: Parts = (
        dict(info, event_type=REQUEST_RECEIVED, stamp=ros_time(stamp_ns)),
        dict(info, event_type=RESPONSE_SENT, stamp=ros_time(now)),
    )
    payloads = _encode_solve(log, encoders, parts, req, res, record, now, stamp_ns)
    if sum(len(p[2]) for p in payloads) <= log.max_record_bytes:
        return payloads
    return _bounded_payloads(log, encoders, parts, req, res, record, now, stamp_ns)


def _encode_solve(
    log: RecordLog,
    encoders: Encoders,
    parts: Parts,
    req: Any,
    res: Any,
    record: Dict[str, Any],
    now: int,
    stamp_ns: int,
) -> List[Payload]:
    enc = encoders.encode
    topic = event_topic(log)
    req_event = {"info": parts[0], "request": [req], "response": []}
    res_event = {"info": parts[1], "request": [], "response": [res]}
    return [
        (topic, SERVICE_EVENT_TYPE, enc(SERVICE_EVENT_TYPE, req_event), stamp_ns),
        (topic, SERVICE_EVENT_TYPE, enc(SERVICE_EVENT_TYPE, res_event), now),
        (solve_topic(log), SOLVE_RECORD_TYPE, enc(SOLVE_RECORD_TYPE, record), now),
    ]


def _bounded_payloads(
    log: RecordLog,
    encoders: Encoders,
    parts: Parts,
    req: Any,
    res: Any,
    record: Dict[str, Any],
    now: int,
    stamp_ns: int,
) -> List[Payload]:
    """The solve summarised to fit ``max_record_bytes``: every array of the request, the
    response and the start cut to its first ``RECORD_MAX_ITEMS`` values, every string to its
    first ``RECORD_MAX_CHARS`` characters, the task dropped if it is over half the bound; the
    stats say what was cut (``log_truncated``: field -> original length)."""
    (req, res), record = summarised(
        (("request", req), ("response", res)), record, "task", log.max_record_bytes
    )
    return _encode_solve(log, encoders, parts, req, res, record, now, stamp_ns)
