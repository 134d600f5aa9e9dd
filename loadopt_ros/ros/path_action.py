"""The ``~/compute_best_path`` action server (loadopt_interfaces/action/ComputeBestPath).

Serialisation (docs/path.md "From ROS"):

- Paths run **one at a time**. A goal that arrives while another path runs is accepted and
  answered at once with ``STATUS_BUSY`` (13; the message names the running goal), goal state
  ABORTED, and logged; the client learns why, which a REJECT would not tell it.
- A goal takes the ``ServingState`` (model, parameter values, log) and the latest joint_states
  **at acceptance** (``handle_accepted_callback``): a parameter change while it runs does not
  touch it; the state's log stays open until its record is written (``LogHandle``).
- The path solves on the state's own path model copy (``ServingModel.path_model``, built with
  the others on every model change): its pinocchio Data is not shared with the service's solver
  pool, so a path and configuration solves run side by side (threads sharing the interpreter;
  on 2 cores each runs at roughly half speed while both run).
- The action server has its own ``ReentrantCallbackGroup``; the execute callback runs as an
  executor task in one executor thread, so a long path never blocks the configuration service,
  the parameter services or joint_states.

Feedback: from the solver's progress callback, at most ``FEEDBACK_HZ`` (10) messages per second,
plus always the last one (stage ``done``). Cancel: accepted at any time; the solver's cancel hook
(checked before every waypoint and every refined waypoint) then returns true, and the result is
the best connected path so far, ``STATUS_CANCELLED`` (goal state CANCELED). Shutdown: the same
hook stops a running path (CANCELLED, the message says why); its record is written before the
log closes (``LoadoptNode.begin_shutdown`` waits for it as for solves).

Time budget: the goal's ``time_budget`` (0 = the ``path_time_budget`` parameter), counted from
acceptance to the result: below ``MIN_S_PER_WAYPOINT`` per waypoint it is refused (INVALID_INPUT);
the solver gets what is left minus ``POST_S_PER_WAYPOINT`` per waypoint for the clearance, the
result and the log record and ``TIMING_S_PER_WAYPOINT`` for the trajectory's timing, together at
most ``POST_SHARE`` of the budget (docs/path.md "Time budget").
QoS: ``action_qos`` (README's table).
Bounded memory: results are kept ``RESULT_TIMEOUT`` (60) s for clients that ask late, and at most
``MAX_PENDING`` (8) goals are between acceptance and answer (a BUSY answer takes milliseconds);
a goal beyond that, or during shutdown, is REJECTED.
Every goal, whatever its outcome, goes into the solve log (``solve_log.path_log``) before its
result is sent; the result's ``logged`` / ``log_message`` say whether it is there.
"""

import threading
import time
import traceback
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Protocol, Tuple

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import Clock
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from loadopt_interfaces.action import ComputeBestPath

from ..exceptions import LoadoptError
from ..model import RobotModel
from ..path import PathResult, PathStatus, PathTask, Progress, solve_path
from ..path.clearance import path_clearance
from ..path.pathfile import path_to_dict
from ..path.settings import PathSettings
from ..path.timing import time_path
from ..request import path_task_for, start_configuration
from ..request_rules import MIN_S_PER_WAYPOINT, check_path_budget  # noqa: F401  (docs name it)
from .. import variants
from . import conversions, path_conversions
from .markers import GhostPublisher
from .serving import ServingState

_NO_START = "no start (the IK follower starts at the neutral pose)"

FEEDBACK_HZ = 10.0
RESULT_TIMEOUT = 60  # s a finished goal's result is kept for a late get_result
MAX_PENDING = 8  # goals accepted and not yet answered; more are REJECTED (bounded memory)
MIN_BUDGET = 0.01  # s: a path gets at least this much of its budget
POST_S_PER_WAYPOINT = 0.001  # s per waypoint kept from the solve for clearance, result and log
TIMING_S_PER_WAYPOINT = 0.0015  # s per waypoint kept from the solve for the timing (toppra)
POST_SHARE = 0.6  # at most this share of the budget is kept from the solve for what follows it
START = ("goal.initial", "acceptance", _NO_START, "no start")  # request.start_configuration
# s per waypoint a complete path needs: the solver's completion reserve and the two above
COMPLETE_S_PER_WAYPOINT = (
    PathSettings().complete_s_per_waypoint + POST_S_PER_WAYPOINT + TIMING_S_PER_WAYPOINT
)
R = ComputeBestPath.Result
# ``goal`` and ``result`` below: ComputeBestPath goal and result messages (generated, untyped)


class PathNode(Protocol):
    """What the action uses of the LoadoptNode (node.py imports this module), an rclpy Node."""

    @property
    def closing(self) -> bool: ...

    @property
    def ghosts(self) -> GhostPublisher: ...

    def latest_joint_state(self) -> Tuple[Optional[JointState], float]: ...

    def _take_state(self) -> ServingState: ...

    def get_clock(self) -> Clock: ...

    def get_logger(self) -> RcutilsLogger: ...

    def get_parameter(self, name: str) -> Parameter: ...


@dataclass
class Accepted:
    """What a goal took at acceptance."""

    state: ServingState  # its log acquired
    arrival: float  # time.monotonic()
    stamp_ns: int  # time.time_ns()
    joint_state: Optional[JointState]
    joint_state_age: float
    start_msg: JointState = field(default_factory=JointState)
    source: str = "none"
    path_dict: Optional[Dict[str, Any]] = None
    time_budget: float = 0.0
    feedback: int = 0
    notes: List[str] = field(default_factory=list)


class PathAction:
    """The action server of one node (created in ``LoadoptNode._create_interfaces``)."""

    def __init__(self, node: PathNode) -> None:
        self.node = node
        self._busy = threading.Lock()  # held while a path solves
        self._running_id = ""
        self._lock = threading.Lock()
        self._accepted: Dict[bytes, Accepted] = {}  # goal id -> Accepted (until execution)
        self._in_flight = 0
        self.group = ReentrantCallbackGroup()
        qos = action_qos(_queue_depth(node))
        assert isinstance(node, Node)  # the LoadoptNode is an rclpy Node
        self.server = ActionServer(
            node,
            ComputeBestPath,
            "~/compute_best_path",
            execute_callback=self._execute,
            goal_callback=self._on_goal,
            handle_accepted_callback=self._on_accepted,
            cancel_callback=self._on_cancel,
            callback_group=self.group,
            result_timeout=RESULT_TIMEOUT,
            **qos,
        )

    # ------------------------------------------------------------------ goal life cycle
    def _on_goal(self, _goal: Any) -> GoalResponse:
        """Accept (a second path is then answered BUSY), unless the node is shutting down or
        MAX_PENDING goals are between acceptance and answer already."""
        if self.node.closing or self.in_flight() >= MAX_PENDING:
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_cancel(self, _goal_handle: ServerGoalHandle) -> CancelResponse:
        return CancelResponse.ACCEPT

    def _on_accepted(self, goal_handle: ServerGoalHandle) -> None:
        """Take the serving state and joint_states now (acceptance), then execute."""
        msg, age = self.node.latest_joint_state()
        acc = Accepted(self.node._take_state(), time.monotonic(), time.time_ns(), msg, age)
        with self._lock:
            self._accepted[bytes(goal_handle.goal_id.uuid)] = acc
            self._in_flight += 1
        goal_handle.execute()

    def in_flight(self) -> int:
        """Goals accepted and not yet answered."""
        with self._lock:
            return self._in_flight

    def _execute(self, goal_handle: ServerGoalHandle) -> Any:
        with self._lock:
            acc = self._accepted.pop(bytes(goal_handle.goal_id.uuid))
        result = R()
        try:
            self._answer(goal_handle, acc, result)
            self._log(goal_handle, acc, result)
            self._finish(goal_handle, result)
        finally:
            if acc.state.log is not None:
                acc.state.log.release()
            with self._lock:
                self._in_flight -= 1
        diagnostics = getattr(self.node, "diagnostics", None)  # /diagnostics (diagnostics.py)
        if diagnostics is not None:
            diagnostics.count_path(bool(result.success), result.status == R.STATUS_BUSY)
        text = f"path goal {_short_id(goal_handle)}: status {result.status}: {result.message}"
        if result.success:
            self.node.get_logger().info(text[:600])
        else:
            self.node.get_logger().warning(text[:600])
        return result

    def _answer(self, goal_handle: ServerGoalHandle, acc: Accepted, result: Any) -> None:
        """Fill ``result``: BUSY, or the path, or the error; never raises."""
        if not self._busy.acquire(blocking=False):
            path_conversions.error_result(
                result,
                R.STATUS_BUSY,
                f"busy: path goal {self._running_id} is running (paths run one at a time); "
                "try again later",
            )
            return
        self._running_id = _short_id(goal_handle)
        try:
            self._solve(goal_handle, acc, result)
        except LoadoptError as exc:
            path_conversions.error_result(result, R.STATUS_INVALID_INPUT, str(exc))
        except Exception as exc:  # noqa: BLE001 - a goal never kills the node
            self.node.get_logger().error(f"path goal: {type(exc).__name__}: {exc}")
            self.node.get_logger().debug(traceback.format_exc())
            path_conversions.error_result(
                result, R.STATUS_INTERNAL_ERROR, f"internal error: {type(exc).__name__}: {exc}"
            )
        finally:
            self._running_id = ""
            self._busy.release()

    def _solve(self, goal_handle: ServerGoalHandle, acc: Accepted, result: Any) -> None:
        goal, state = goal_handle.request, acc.state
        values, n = state.values, _n_waypoints(goal)
        progress = self._feedback(goal_handle, acc)  # made first: one visit per ros/ module
        conversions.check_goal_limits(goal, conversions.name_limit(values))
        # refused at once: the budget and the waypoint count are known before any conversion
        acc.time_budget = conversions.goal_budget(goal, float(values["path_time_budget"]))
        check_path_budget(acc.time_budget, n, time.monotonic() - acc.arrival)
        if state.serving is None:
            path_conversions.error_result(
                result, R.STATUS_MODEL_ERROR, f"no robot model: {state.model_error}"
            )
            return
        read = conversions.read_goal(goal, values, state.cell, {"time_budget": acc.time_budget})
        serving = state.serving
        model = serving.path_model  # never the pool's models: their pinocchio Data is in use
        if model is None:
            raise RuntimeError("the serving state has no path model copy (path_copy=False)")
        model, variant = variants.model_for(model, goal.group, acc.joint_state)
        acc.notes += [variant] if variant else []
        weights = variants.default_weights(serving, model)
        js = acc.joint_state
        js = None if js is None else (js.name, js.position)
        stale = float(values["stale_joint_states_s"])
        names = model.joint_names
        q0, source, note = start_configuration(
            read.initial, js, acc.joint_state_age, names, stale, START
        )
        acc.notes += [note] if note else []
        if q0 is not None:
            acc.source = source
            acc.notes.insert(0, f"start: {source}")
            acc.start_msg = JointState(name=list(names), position=[float(v) for v in q0])
            acc.start_msg.header.stamp = self.node.get_clock().now().to_msg()
        pt, notes = path_task_for(read, model, q0, weights)
        acc.notes += notes
        acc.time_budget = pt.template.time_budget
        path_dict = path_to_dict(model, pt)
        path_dict["robot"].pop("urdf_xml", None)  # the ModelRecord holds the URDF once
        acc.path_dict = path_dict
        # the budget counts from acceptance and covers what follows the solve too (clearance,
        # result, log record: POST_S_PER_WAYPOINT per waypoint, docs/path.md "Time budget")
        # and the trajectory's timing (TIMING_S_PER_WAYPOINT), together at most POST_SHARE of it
        post = min(POST_SHARE * acc.time_budget, n * (POST_S_PER_WAYPOINT + TIMING_S_PER_WAYPOINT))
        pt.template.time_budget = max(
            MIN_BUDGET, acc.time_budget - (time.monotonic() - acc.arrival) - post
        )
        cancel = lambda: goal_handle.is_cancel_requested or self.node.closing  # noqa: E731
        res = solve_path(model, pt, progress=progress, cancel=cancel)
        self._answer_path(acc, result, model, pt, res)

    def _answer_path(
        self, acc: Accepted, result: Any, model: RobotModel, pt: PathTask, res: PathResult
    ) -> None:
        """The result of a solved path: notes, clearance, timing, result fields, ghosts."""
        if res.status == PathStatus.TIME_BUDGET_REACHED and not res.complete:
            acc.notes.append(_prefix_note(res, pt.n, acc.time_budget))
        if self.node.closing and res.status == PathStatus.CANCELLED:
            acc.notes.append("stopped: the node is shutting down")
        clearance = path_clearance(model, pt, res.q) if pt.template.collision else None
        # the trajectory's timing (path/timing.py); not during shutdown (its grace is short)
        timed = None if self.node.closing else time_path(model, pt, res)
        path_conversions.fill_result(
            result, res, clearance, "; ".join(acc.notes), timed, model, pt.free_joints_only
        )
        if res.q is not None and len(res.q):
            prefix = str(acc.state.values.get("marker_frame_prefix", ""))
            self.node.ghosts.path(model, res.q, res.utilization, prefix)

    def _feedback(
        self, goal_handle: ServerGoalHandle, acc: Accepted
    ) -> Callable[[Progress], None]:
        """The solver's progress callback: feedback at most FEEDBACK_HZ, and the last one."""
        last = [-1.0]

        def progress(p: Progress) -> None:
            now = time.monotonic()
            if p.stage != "done" and now - last[0] < 1.0 / FEEDBACK_HZ:
                return
            last[0] = now
            fb = ComputeBestPath.Feedback()
            fb.waypoints_done, fb.n_waypoints = int(p.waypoints_done), int(p.n_waypoints)
            fb.best_cost, fb.stage = float(p.best_cost), str(p.stage)
            fb.elapsed = now - acc.arrival
            try:
                goal_handle.publish_feedback(fb)
                acc.feedback += 1
            except Exception as exc:  # noqa: BLE001 - feedback never stops the path
                self.node.get_logger().warning(f"path feedback not sent: {exc}")

        return progress

    # ------------------------------------------------------------------ log and end
    def _log(self, goal_handle: ServerGoalHandle, acc: Accepted, result: Any) -> None:
        handle = acc.state.log
        if handle is None:
            result.logged, result.log_message = False, acc.state.log_error or "solve log not open"
            return
        from ..solve_log.path_log import log_path, path_record
        from ..solve_log.tf_records import log_path_poses

        log = handle.log
        stats = {
            "wall_time_s": time.monotonic() - acc.arrival,
            "solve_time_s": result.solve_time,
            "status": int(result.status),
            "time_budget": acc.time_budget,
            "n_waypoints": _n_waypoints(goal_handle.request),
            "feedback_messages": acc.feedback,
            "cancel_requested": bool(goal_handle.is_cancel_requested),
        }
        serving = acc.state.serving
        try:
            record = path_record(
                acc.stamp_ns,
                bytes(goal_handle.goal_id.uuid),
                serving.model_id if serving else "",
                acc.start_msg,
                acc.source,
                acc.path_dict,
                result,
                stats,
            )
            ok = log_path(log, goal_handle.request, result, record, acc.stamp_ns)
            if ok and serving is not None:  # the waypoints on /tf (solve_log.tf_records)
                log_path_poses(log, serving.model_id, result, acc.stamp_ns, time.time_ns())
        except Exception as exc:  # noqa: BLE001 - the log never stops a goal
            ok = False
            log.message = f"solve log: path not logged: {type(exc).__name__}: {exc}"
        result.logged = bool(ok)
        result.log_message = "" if ok else (log.message or "not logged")
        if not ok:
            self.node.get_logger().error(f"path goal not logged: {result.log_message}")

    def _finish(self, goal_handle: ServerGoalHandle, result: Any) -> None:
        """The goal's terminal state: CANCELED for a cancelled path, SUCCEEDED for a success,
        ABORTED otherwise."""
        try:
            if result.status == R.STATUS_CANCELLED and goal_handle.is_cancel_requested:
                goal_handle.canceled()
            elif result.success:
                goal_handle.succeed()
            else:
                goal_handle.abort()
        except Exception as exc:  # noqa: BLE001 - e.g. a state transition refused at shutdown
            self.node.get_logger().warning(f"path goal state not set: {exc}")


FEEDBACK_DEPTH = 100  # feedback messages held per reader (10 per second: 10 s of them)


def _prefix_note(res: PathResult, n: int, budget: float) -> str:
    """The note of a result that is a prefix only: how many waypoints, and the budget a complete
    path would roughly need (``COMPLETE_S_PER_WAYPOINT`` per waypoint), so that a prefix is never
    mistaken for the path."""
    k = 0 if res.q is None else len(res.q)
    need = n * COMPLETE_S_PER_WAYPOINT
    return (
        f"INCOMPLETE: {k} of {n} waypoints within time_budget {budget:g} s; a complete path of "
        f"{n} waypoints needs about {need:.3g} s ({1000 * COMPLETE_S_PER_WAYPOINT:g} ms per "
        "waypoint at nominal speed, docs/path.md \"Time budget\")"
    )


def action_qos(depth: int) -> Dict[str, QoSProfile]:
    """The action server's QoS keyword arguments (README's interface table): the goal, result
    and cancel services reliable, volatile, keep last ``depth`` (``service_queue_depth``, 1000)
    so that a burst of goals, result requests or cancels is held by DDS until the executor takes
    it (rclpy's default, keep last 10, dropped the rest); feedback reliable, keep
    last ``FEEDBACK_DEPTH``; status reliable, transient local, keep last 1 (each status message
    is the complete list of goals, so the latest one is all a late client needs)."""

    def profile(n: int, durability: DurabilityPolicy = DurabilityPolicy.VOLATILE) -> QoSProfile:
        return QoSProfile(
            depth=int(n),
            history=HistoryPolicy.KEEP_LAST,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=durability,
        )

    return {
        "goal_service_qos_profile": profile(depth),
        "result_service_qos_profile": profile(depth),
        "cancel_service_qos_profile": profile(depth),
        "feedback_pub_qos_profile": profile(FEEDBACK_DEPTH),
        "status_pub_qos_profile": profile(1, DurabilityPolicy.TRANSIENT_LOCAL),
    }


def _queue_depth(node: PathNode) -> int:
    """The node's ``service_queue_depth`` parameter (read-only), 1000 if it is not declared."""
    try:
        return int(node.get_parameter("service_queue_depth").value)
    except Exception:  # noqa: BLE001 - a node without the parameter (tests) gets the default
        return 1000


def _n_waypoints(goal: Any) -> int:
    return len(goal.waypoints) or len(goal.path.poses)


def _short_id(goal_handle: ServerGoalHandle) -> str:
    return bytes(goal_handle.goal_id.uuid).hex()[:8]
