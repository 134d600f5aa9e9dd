"""The node's health on ``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``), once a second.

The ROS convention for drivers and long-running nodes (rqt_robot_monitor and Foxglove's
diagnostics panels read the topic): the absolute topic ``/diagnostics``, reliable, depth 10,
one ``DiagnosticArray`` every ``PERIOD_S`` s. Each array holds five ``DiagnosticStatus`` entries,
named ``<node's full name>: <part>``, ``hardware_id`` the node's full name:

- ``model``: OK with a model (values: ``source`` (URDF and SRDF), ``joints``, ``base_frame``,
  ``tcp_frame``, ``model_id``), ERROR without one (message: why; requests get MODEL_ERROR);
- ``solves``: the ComputeBestConfiguration answers since start-up: ``served``, ``succeeded``,
  ``failed``, ``busy`` (STATUS_BUSY answers), ``budget_reached`` (STATUS_TIME_BUDGET_REACHED),
  ``over_budget`` (answered more than ``OVERRUN_S`` after the request's time budget counted
  from arrival: docs/reliability.md measured at most 0.033 s by the node's own account), and
  ``in_service`` now; WARN while the last period had a BUSY answer or an answer over budget;
- ``paths``: the ComputeBestPath goals answered (``served``, ``succeeded``, ``failed``,
  ``busy``) and ``in_flight``; WARN while the last period had a BUSY answer;
- ``log``: the MCAP solve log: ``state`` (``ok``, ``disabled``, ``off``), ``file``,
  ``folder``, ``free_mib`` (free space of the log folder's file system, MiB); OK when logging or
  disabled on purpose, WARN when it is off for another reason (the message says why) or less
  than ``LOW_FREE_MIB`` MiB are free;
- ``follow``: the follow session: ``state`` (``running`` or ``idle``); always OK.

Counting is thread-safe (solver threads, the path and follow actions and the timer).
"""

import os
import shutil
import threading
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Tuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from ..result import Status

if TYPE_CHECKING:
    from .serving import ServingState

PERIOD_S = 1.0  # s between two arrays
LOW_FREE_MIB = 100.0  # MiB: less free space in the log folder is a warning
TOPIC = "/diagnostics"
OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


OVERRUN_S = 0.1  # s: an answer this much later than its budget after arrival is over budget


def over_budget(wall_s: float, queue_wait: float, solver_budget: Optional[float]) -> bool:
    """True if an answer ``wall_s`` s after arrival is more than ``OVERRUN_S`` past its budget
    (``queue_wait`` + the ``solver_budget`` the queue left, s; None: no solve started)."""
    return solver_budget is not None and wall_s > queue_wait + solver_budget + OVERRUN_S


class Counts:
    """Answers of one interface since start-up and in the current period (thread-safe)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.total: Dict[str, int] = {}
        self.period: Dict[str, int] = {}

    def add(self, *keys: str) -> None:
        with self._lock:
            for k in keys:
                self.total[k] = self.total.get(k, 0) + 1
                self.period[k] = self.period.get(k, 0) + 1

    def take(self) -> Tuple[Dict[str, int], Dict[str, int]]:
        """(totals, this period's counts), the period restarted."""
        with self._lock:
            period, self.period = self.period, {}
            return dict(self.total), period


def _kv(values: Dict[str, object]) -> List[KeyValue]:
    return [KeyValue(key=k, value=str(v)) for k, v in values.items()]


def _status(
    name: str, hw: str, level: bytes, message: str, values: Dict[str, object]
) -> DiagnosticStatus:
    return DiagnosticStatus(
        level=level,
        name=f"{hw}: {name}",
        message=message[:1000],
        hardware_id=hw,
        values=_kv(values),
    )


class NodeDiagnostics:
    """The ``/diagnostics`` publisher of ``node`` (a LoadoptNode) and the counters it reports."""

    # ``node``: a LoadoptNode (node.py imports this module: Any, not imported)
    def __init__(self, node: Any) -> None:
        self.node = node
        self.solves = Counts()
        self.paths = Counts()
        self.pub = node.create_publisher(DiagnosticArray, TOPIC, 10)
        self._timer = node.create_timer(PERIOD_S, self.publish)

    def count_solve(self, status: int, over_budget: bool) -> None:
        """One ComputeBestConfiguration answer (its status; answered past its budget)."""
        keys = ["served", "succeeded" if Status(status).success else "failed"]
        if status == Status.BUSY:
            keys.append("busy")
        if status == Status.TIME_BUDGET_REACHED:
            keys.append("budget_reached")
        if over_budget:
            keys.append("over_budget")
        self.solves.add(*keys)

    def count_path(self, success: bool, busy: bool) -> None:
        """One ComputeBestPath answer."""
        self.paths.add("served", "succeeded" if success else "failed", *(["busy"] if busy else []))

    def publish(self) -> None:
        """One DiagnosticArray (the timer's callback; never raises into the executor)."""
        try:
            self.pub.publish(self.array())
        except Exception as exc:  # noqa: BLE001 - diagnostics never stop the node
            self.node.get_logger().warning(f"diagnostics not published: {exc}")

    def array(self) -> DiagnosticArray:
        """The node's health now (module docstring)."""
        hw = self.node.get_fully_qualified_name()
        state = self.node._state
        out = DiagnosticArray()
        out.header.stamp = self.node.get_clock().now().to_msg()
        out.status = [
            model_status(hw, state),
            self._solve_status(hw),
            self._path_status(hw),
            log_status(hw, state),
            _status(
                "follow",
                hw,
                OK,
                "running" if self.node._follow.in_flight() else "idle",
                {"state": "running" if self.node._follow.in_flight() else "idle"},
            ),
        ]
        return out

    def _solve_status(self, hw: str) -> DiagnosticStatus:
        total, period = self.solves.take()
        values: Dict[str, object] = {
            k: total.get(k, 0)
            for k in ("served", "succeeded", "failed", "busy", "budget_reached", "over_budget")
        }
        values["in_service"] = self.node.in_service()
        problems = []
        if period.get("busy"):
            problems.append(f"{period['busy']} BUSY answers in the last {PERIOD_S:g} s")
        if period.get("over_budget"):
            problems.append(f"{period['over_budget']} answers over their time budget")
        text = "; ".join(problems) or f"{values['served']} requests answered"
        return _status("solves", hw, WARN if problems else OK, text, values)

    def _path_status(self, hw: str) -> DiagnosticStatus:
        total, period = self.paths.take()
        values: Dict[str, object] = {
            k: total.get(k, 0) for k in ("served", "succeeded", "failed", "busy")
        }
        values["in_flight"] = self.node._paths.in_flight()
        if period.get("busy"):
            text = f"{period['busy']} goals answered BUSY in the last {PERIOD_S:g} s"
            return _status("paths", hw, WARN, text, values)
        return _status("paths", hw, OK, f"{values['served']} path goals answered", values)


def model_status(hw: str, state: "ServingState") -> DiagnosticStatus:
    """The ``model`` entry of a ServingState."""
    if state.serving is None:
        text = f"no robot model: {state.model_error}; requests get MODEL_ERROR"
        return _status("model", hw, ERROR, text, {"source": ""})
    model = state.serving.model
    values = {
        "source": state.serving.source,
        "joints": len(model.joint_names),
        "base_frame": model.base_frame,
        "tcp_frame": model.tcp_frame,
        "model_id": state.serving.model_id,
    }
    return _status("model", hw, OK, f"serving {values['joints']} joints", values)


def log_status(hw: str, state: "ServingState") -> DiagnosticStatus:
    """The ``log`` entry of a ServingState."""
    handle = state.log
    log = handle.log if handle is not None else None
    folder = str(getattr(log, "log_dir", "") or state.values.get("log_dir") or "")
    values: Dict[str, object] = {"state": "ok", "file": str(getattr(log, "path", "") or "")}
    values["folder"] = folder
    free = free_mib(folder)
    values["free_mib"] = "" if free is None else f"{free:.0f}"
    if log is None or not log.ok:
        reason = state.log_error if log is None else log.message
        disabled = not state.values.get("log_enabled", True)
        values["state"] = "disabled" if disabled else "off"
        return _status("log", hw, OK if disabled else WARN, reason or "solve log off", values)
    if free is not None and free < LOW_FREE_MIB:
        text = f"only {free:.0f} MiB free in the log folder"
        return _status("log", hw, WARN, text, values)
    return _status("log", hw, OK, f"logging to {values['file']}", values)


def free_mib(folder: str) -> Optional[float]:
    """Free space (MiB) of the file system of ``folder`` (its nearest existing ancestor), None
    if unknown."""
    d = os.path.abspath(os.path.expanduser(folder)) if folder else ""
    while d and not os.path.isdir(d):
        up = os.path.dirname(d)
        d = "" if up == d else up
    if not d:
        return None
    try:
        return shutil.disk_usage(d).free / 2**20
    except OSError:
        return None
