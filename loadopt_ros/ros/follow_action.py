"""The ``~/follow`` action server (loadopt_interfaces/action/Follow): the follow mode over DDS.

Why an action and not a service pair: a follow session is a long-running goal with a stream of
state (the feedback is the per-cycle ``FollowStatus``), a clean stop (cancel: the session ends
after the cycle in flight, the command brakes to rest and stays) and a final report (the result);
an action gives all three with standard client tooling, and a second session can be refused
with a reason (``STATUS_BUSY``) rather than silently replacing the first.

Interfaces (relative names: remappable with ``--ros-args -r``):
- subscriptions ``target_pose`` (geometry_msgs/PoseStamped) and ``wrench``
  (geometry_msgs/WrenchStamped), best effort depth 1 (match reliable and sensor-data
  publishers), on the node's stream reader (follow_streams.py); conventions:
  ``loadopt_ros.online.streams``;
- publishers ``~/joint_commands`` (std_msgs/Float64MultiArray: the free joints in model order,
  rad | m: a forward position controller's ``commands``), ``~/joint_trajectory``
  (trajectory_msgs/JointTrajectory: one point, time_from_start = the cycle, joint_names set),
  ``~/follow_status`` (loadopt_interfaces/FollowStatus, every cycle while it has a
  subscriber: not built for nobody; the trajectory's and the status' subscriber counts are read
  every ``follow_loop.COUNT_PERIOD`` = 0.1 s), reliable depth 10, each cycle's command and status
  published as its CDR bytes (cdr_write.py: rclpy's serializer only for an unusual value);
  ``~/branch_proposal`` (loadopt_interfaces/BranchProposal), reliable volatile depth 10 (a new
  goal never receives an earlier goal's proposal).

The loop runs in the goal's executor thread at the goal's rate (a monotonic schedule; a cycle
that overruns is counted and the next starts at once, never two to catch up). It takes the
newest message of every stream first (``LoadoptNode.latest_joint_state``; joint_states read
from its bytes: stream_cdr.joint_fields); the cycle itself
is ``online.FollowSession`` on the action's own model copy (built from the serving state at the
goal's start). Feedback is every ``FEEDBACK_EVERY``-th status. The session's cycles go into the
solve log (``solve_log.follow_log``) every ``follow_log_every`` cycles, from a writer thread.
"""

import threading
import time
import traceback
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Tuple

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import ReentrantCallbackGroup
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from loadopt_interfaces.action import Follow
from loadopt_interfaces.msg import BranchProposal, FollowStatus

from ..exceptions import LoadoptError
from ..online import CycleInputs, PoseInput, WrenchInput
from . import qos
from .path_action import _queue_depth, action_qos
from .cdr_write import clock_ns
from .stream_cdr import (
    JointFields,
    UndecodableMessage,
    joint_fields,
    pose_fields,
    wrench_fields,
)

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..online import FollowSession
    from ..task import LoadTask
    from .serving import ServingState

FEEDBACK_EVERY = 10
GLOBAL_PERIOD = 1.0  # s between background global solves
R = Follow.Result


class FollowAction:
    """The follow action server, its topics and the running session (one at a time)."""

    # ``node``: the LoadoptNode (node.py imports this module: Any, not imported)
    def __init__(self, node: Any) -> None:
        self.node = node
        self.group = ReentrantCallbackGroup()
        self._lock = threading.Lock()
        self._busy = threading.Lock()
        self._pose: Optional[PoseInput] = None
        self._wrench: Optional[WrenchInput] = None
        self._models: Dict[str, "RobotModel"] = {}  # model_id -> the action's own RobotModel
        self._js_data: Optional[bytes] = None  # the joint_states last read, and its fields
        self._js_fields = JointFields(0, 0, (), ())
        self._js_names: List[Any] = []  # the names last read (stream_cdr.joint_fields)
        sensor = qos.sensor()
        # on the node's stream reader (follow_streams.py), not its executor
        # serialized: the two fixed layouts are read from their bytes (stream_cdr.py)
        node.streams.subscribe(PoseStamped, "target_pose", self._on_pose, sensor, raw=True)
        node.streams.subscribe(WrenchStamped, "wrench", self._on_wrench, sensor, raw=True)
        self.pub_cmd = node.create_publisher(Float64MultiArray, "~/joint_commands", 10)
        self.pub_traj = node.create_publisher(JointTrajectory, "~/joint_trajectory", 10)
        self.pub_status = node.create_publisher(FollowStatus, "~/follow_status", 10)
        # volatile: a later goal must never receive an earlier goal's proposal
        self.pub_proposal = node.create_publisher(BranchProposal, "~/branch_proposal", 10)
        self.server = ActionServer(
            node,
            Follow,
            "~/follow",
            execute_callback=self._execute,
            goal_callback=lambda _g: GoalResponse.REJECT if node.closing else GoalResponse.ACCEPT,
            cancel_callback=lambda _g: CancelResponse.ACCEPT,
            callback_group=self.group,
            result_timeout=60,
            **action_qos(_queue_depth(node)),
        )
        self._running = 0

    def in_flight(self) -> int:
        return self._running

    # ------------------------------------------------------------------ inputs
    def _on_pose(self, data: bytes, arrival: float) -> None:
        try:
            frame, v = pose_fields(data, PoseStamped)
        except UndecodableMessage as exc:  # dropped: the pose timeout reports a silent stream
            self._undecodable("target_pose", exc)
            return
        value = PoseInput(frame.lstrip("/"), v[:3], v[3:], arrival)
        with self._lock:
            self._pose = value

    def _on_wrench(self, data: bytes, arrival: float) -> None:
        try:
            frame, v = wrench_fields(data, WrenchStamped)
        except UndecodableMessage as exc:  # dropped: the wrench timeout reports it
            self._undecodable("wrench", exc)
            return
        value = WrenchInput(frame.lstrip("/"), v[:3], v[3:], arrival)
        with self._lock:
            self._wrench = value

    def _undecodable(self, topic: str, exc: Exception) -> None:
        """A stream message that did not decode: dropped, said at most every 5 s."""
        self.node.get_logger().warning(
            f"{topic}: message dropped: {exc}", throttle_duration_sec=5.0
        )

    def _joint_state(self, data: bytes) -> Optional[JointFields]:
        """The fields of joint_states ``data``, read once per message (a cycle with no new
        message reuses them); None for bytes that do not decode (as if none had come)."""
        if data is not self._js_data:
            try:
                self._js_fields = joint_fields(data, JointState, self._js_names)
            except UndecodableMessage as exc:
                self._undecodable("joint_states", exc)
                return None
            self._js_data = data
        return self._js_fields

    def _inputs(self, t0: float) -> CycleInputs:
        """The latest inputs, times relative to the session's start t0 (s)."""
        data, age = self.node.latest_joint_state(raw=True)  # takes every stream's newest first
        now = time.monotonic()
        with self._lock:
            pose, wrench = self._pose, self._wrench
        names: Tuple[str, ...] = ()
        positions: Tuple[float, ...] = ()
        js_t = float("nan")
        js = None if data is None else self._joint_state(data)
        if js is not None:
            age = max(age, self._stamp_age(js.sec, js.nanosec))
            names, positions, js_t = js.names, js.positions, now - age - t0
        return CycleInputs(
            now - t0,
            names,
            positions,
            js_t,
            None if pose is None else pose._replace(time=pose.time - t0),
            None if wrench is None else wrench._replace(time=wrench.time - t0),
        )

    def _stamp_age(self, sec: int, nanosec: int) -> float:
        """s since the joint_states header stamp (the node's clock); a zero stamp (a publisher
        that sets none): 0, so that the arrival time counts (docs/online.md)."""
        if sec == 0 and nanosec == 0:
            return 0.0
        return (clock_ns(self.node.get_clock()) - (sec * 1_000_000_000 + nanosec)) * 1e-9

    # ------------------------------------------------------------------ the goal
    def _execute(self, goal_handle: ServerGoalHandle) -> Any:  # a Follow result message
        result = R()
        if not self._busy.acquire(blocking=False):
            _error(result, R.STATUS_BUSY, "busy: a follow session is running (one at a time)")
            goal_handle.abort()
            return result
        self._running += 1
        state = self.node._take_state()
        try:
            self._run(goal_handle, state, result)
        except LoadoptError as exc:
            _error(result, R.STATUS_INVALID_INPUT, str(exc))
        except Exception as exc:  # noqa: BLE001 - a goal never kills the node
            self.node.get_logger().error(f"follow: {type(exc).__name__}: {exc}")
            self.node.get_logger().debug(traceback.format_exc())
            _error(result, R.STATUS_INTERNAL_ERROR, f"internal error: {type(exc).__name__}: {exc}")
        finally:
            if state.log is not None:
                state.log.release()
            self._running -= 1
            self._busy.release()
        _finish(goal_handle, result)
        self.node.get_logger().info(f"follow: status {result.status}: {result.message[:400]}")
        return result

    def _session(
        self, goal: Any, state: "ServingState"
    ) -> Tuple["FollowSession", "RobotModel", "LoadTask"]:
        """(FollowSession, model, task options) for the goal; LoadoptError for a bad option."""
        from .follow_setup import session_for_goal

        return session_for_goal(self, goal, state)

    def _run(self, goal_handle: ServerGoalHandle, state: "ServingState", result: Any) -> None:
        if state.serving is None:
            _error(result, R.STATUS_MODEL_ERROR, f"no robot model: {state.model_error}")
            return
        goal = goal_handle.request
        session, model, options = self._session(goal, state)
        from .follow_loop import run_loop

        run_loop(self, goal_handle, goal, state, session, model, options, result)


def _error(result: Any, status: int, message: str) -> None:
    result.success, result.status, result.message = False, int(status), str(message)[:2000]


def _finish(goal_handle: ServerGoalHandle, result: Any) -> None:
    """CANCELED for a cancelled goal, SUCCEEDED for a success, ABORTED otherwise (also a session
    that node shutdown stopped: the client did not cancel it)."""
    try:
        if result.status == R.STATUS_CANCELLED and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif result.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
    except Exception:  # noqa: BLE001 - e.g. a state transition refused at shutdown
        pass
