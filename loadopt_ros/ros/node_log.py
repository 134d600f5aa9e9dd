"""The node's solve log: the handle the solves share, opening it, its model and solve records.

A parameter change that touches a ``log_*`` parameter opens a new ``SolveLog`` (``open_log``); the
replaced one is closed only when the last solve that took it has written its record
(``LogHandle``). A solve's record goes in with ``write_log``, which also fills the response's
``logged`` and ``log_message``. None of these raises into the node: a log failure is a message.
"""

import threading
from typing import TYPE_CHECKING, Any, Dict, Optional, Protocol, Tuple

from rclpy.impl.rcutils_logger import RcutilsLogger

from .model_source import ServingModel
from .solving import RequestContext

if TYPE_CHECKING:
    from ..solve_log import SolveLog


class LogState(Protocol):
    """What ``write_log`` reads of a ``serving.ServingState`` (which imports this module)."""

    @property
    def serving(self) -> Optional[ServingModel]: ...

    @property
    def log(self) -> Optional["LogHandle"]: ...

    @property
    def log_error(self) -> str: ...


class LogHandle:
    """A SolveLog shared by the solves that took it: ``retire`` closes it once no solve uses it."""

    def __init__(self, log: "SolveLog") -> None:
        self.log = log
        self._users = 0
        self._retired = False
        self._lock = threading.Lock()

    def acquire(self) -> None:
        with self._lock:
            self._users += 1

    def release(self) -> None:
        with self._lock:
            self._users -= 1
            close = self._retired and self._users == 0
        if close:
            self._close()

    def retire(self) -> None:
        with self._lock:
            self._retired = True
            close = self._users == 0
        if close:
            self._close()

    def close_now(self) -> None:
        """Close even though a solve still holds it (shutdown after the grace period)."""
        self._close()

    def _close(self) -> None:
        try:
            self.log.close()
        except Exception:  # noqa: BLE001 - closing never raises into the node
            pass


def open_log(
    values: Dict[str, Any], serving: Optional[ServingModel], node_name: str, logger: RcutilsLogger
) -> Tuple[Optional[LogHandle], str]:
    """(LogHandle or None, the reason there is none) for the parameter ``values`` (``log_enabled``,
    ``log_dir``, ``log_max_file_mb`` and ``log_max_total_mb`` in MiB, ``log_fsync``); the model
    record of ``serving`` is written into a new log. ``node_name``: the node's fully qualified
    name (the log's channels); ``logger``: the node's logger."""
    if not values["log_enabled"]:
        return None, "logging disabled (log_enabled=false)"
    try:
        from ..solve_log import SolveLog, default_log_dir
    except ImportError as exc:
        return None, f"solve log unavailable: {exc}"
    kwargs: Dict[str, Any] = dict(
        max_file_bytes=int(float(values["log_max_file_mb"]) * 2**20),
        node_name=node_name,
        fsync=bool(values["log_fsync"]),
    )
    if "max_total_bytes" in SolveLog.__init__.__code__.co_varnames:
        kwargs["max_total_bytes"] = int(float(values["log_max_total_mb"]) * 2**20)
    try:
        log = SolveLog(str(values["log_dir"]) or default_log_dir(), **kwargs)
    except Exception as exc:  # noqa: BLE001 - the log never stops the service
        return None, f"solve log off: {type(exc).__name__}: {exc}"
    if not log.ok:
        logger.error(log.message)
        return None, log.message
    logger.info(f"logging solves to {log.path}")
    handle = LogHandle(log)
    if serving is not None:
        log_model(handle, serving, logger)
    return handle, ""


def log_model(handle: LogHandle, serving: ServingModel, logger: RcutilsLogger) -> None:
    """The model record of ``serving`` (its URDF and parameter values) into the log."""
    try:
        handle.log.log_model(
            serving.model_id,
            serving.model.urdf_xml,
            serving.parameters,
            locked_joints=serving.model.locked_joints,
        )
    except Exception as exc:  # noqa: BLE001
        logger.error(f"solve log: could not write the model record: {exc}")


def write_log(
    request: Any,
    response: Any,
    ctx: RequestContext,
    state: LogState,
    wall_s: float,
    logger: RcutilsLogger,
) -> None:
    """One answered request into the log of ``state`` (the ``ServingState`` it was solved with);
    sets ``response.logged`` and ``response.log_message``. ``wall_s``: s from arrival."""
    if state.log is None:
        response.logged = False
        response.log_message = state.log_error or "solve log not open"
        return
    log = state.log.log
    stats = {
        "wall_time_s": wall_s,
        "solve_time_s": response.solve_time,
        "status": int(response.status),
        "evaluations": int(ctx.evaluations),
        "time_budget": ctx.time_budget,
        "queue_wait_s": ctx.queue_wait,
    }
    logged_request = request if ctx.logged_request is None else ctx.logged_request
    model_id = state.serving.model_id if state.serving else ""
    try:
        ok = log.log_solve(
            logged_request, response, ctx.start_msg, ctx.source, ctx.task_dict, stats, model_id
        )
    except Exception as exc:  # noqa: BLE001
        ok = False
        logger.error(f"solve log: {exc}")
    response.logged = bool(ok)
    response.log_message = "" if ok else (log.message or "not logged")
    if ctx.log_note:
        response.log_message = (response.log_message + "; " + ctx.log_note).lstrip("; ")
    if not ok and not log.ok:
        logger.error(log.message)
