"""loadopt_node: the ROS 2 front end of the solver.

Interfaces (all names relative, so remappable with ``--ros-args -r``):
- service ``~/compute_best_configuration`` (loadopt_interfaces/srv/ComputeBestConfiguration),
  QoS reliable, keep last ``service_queue_depth`` (default 1000): a burst is held by DDS, taken
  by the executor at once, and waits in the node's own bounded queue (``max_queue``); beyond it
  the answer is STATUS_BUSY
- subscription ``joint_states`` (sensor_msgs/JointState), best effort: matches reliable and
  best-effort (sensor-data) publishers alike; the starting configuration, by name; taken by the
  node's stream reader ``<name>_streams`` (follow_streams.py), not the executor
- subscription ``robot_description`` (std_msgs/String), reliable + transient local, depth 1 (as
  robot_state_publisher publishes it): the URDF when the robot_description parameter is empty
- publisher ``~/best_configuration`` (sensor_msgs/JointState), reliable + transient local,
  depth 1: every solve's proposal, free and locked joints (a late RViz still gets the last one)
- publishers ``~/best_configuration_markers`` and ``~/best_path_markers``
  (visualization_msgs/MarkerArray), latched like ``~/best_configuration``: ghosts of the
  proposal and of a path, coloured by joint utilisation (``markers``)
- action ``~/compute_best_path`` (loadopt_interfaces/action/ComputeBestPath): one least-load
  joint path at a time, its own callback group (``path_action``)

Concurrency: every parameter change (and a robot_description message) builds one immutable
``ServingState`` (model and worker copies, log handle, solve parameter values, the cell's
obstacles read from ``cell_obstacles_file``; built and checked in ``serving``) and publishes it
with one assignment; a request takes the state at its start and uses nothing else. A replaced
log is closed only when the last solve that took it has written its record (``LogHandle``,
``node_log``). One request's solve is ``solving``; signals and shutdown are ``lifecycle``.
"""

import sys
import threading
import time
import traceback
from dataclasses import replace
from typing import Any, Dict, List, Optional, Tuple

from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_system_default
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from loadopt_interfaces.srv import ComputeBestConfiguration

from .. import optional
from ..exceptions import LoadoptError
from ..result import Status
from . import conversions, lifecycle, node_log, param_types, qos
from .lifecycle import StartupError
from .diagnostics import NodeDiagnostics, over_budget
from .markers import GhostPublisher
from ..model_parameters import read_cell
from .model_source import ServingModel, build_serving_model
from .node_log import LogHandle
from .params import NODE_NAME, PARAMETERS, check_values, raw_values
from .follow_action import FollowAction
from .follow_streams import LatestMessage, StreamReader
from .path_action import PathAction
from .serving import ServingState, checked, next_state, try_model, with_pool
from .solving import RequestContext, solve_request

__all__ = [
    "LoadoptNode",
    "main",
    "build_serving_model",
    "PARAMETERS",
    "ServingState",
    "LogHandle",
    "StartupError",
]


class LoadoptNode(param_types.NamedTypeRefusals):  # an rclpy Node
    """Parameters, joint_states, robot_description, the service and the result topic."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        # static types (param_types): an integer start-up value of a double is taken as it
        param_types.retype_overrides(getattr(self, "_parameter_overrides", {}))
        try:
            for name in PARAMETERS:
                self.declare_parameter(
                    name, param_types.default_value(name), param_types.descriptor(name)
                )
        except Exception as exc:  # rclpy's type/range refusal of a start-up value
            raise StartupError(f"invalid parameter: {exc}") from None
        self.add_pre_set_parameters_callback(param_types.retyped)
        self._unset_to_defaults()
        values, problems = check_values(raw_values(self._parameters_now()))
        if problems:
            raise StartupError("invalid parameter: " + "; ".join(problems))
        self.workers = int(values["solver_workers"])
        self.max_queue = int(values["max_queue"])
        self._slots = threading.Semaphore(self.workers)
        self._admit_lock = threading.Lock()
        self._in_service = 0  # requests between arrival and answer
        self._closing = threading.Event()
        self._state_lock = threading.Lock()  # held only to swap or take the state
        self._change_lock = threading.RLock()  # held while a change is built and checked
        self._joint_state = LatestMessage(JointState)  # joint_states, as bytes
        self._topic_description = ""
        self._topic_semantic = ""  # the last robot_description_semantic message
        self._state = ServingState(None, "not built yet", None, None, "")
        for name in optional.missing(optional.NODE_OPTIONAL):  # one warning each, at start-up
            self.get_logger().warning(optional.warning(name))
        self._start_state(values)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._create_interfaces(values)
        self.get_logger().info(
            f"ready: {self.get_fully_qualified_name()}/compute_best_configuration "
            f"(solver_workers {self.workers}, max_queue {self.max_queue})"
        )

    def _unset_to_defaults(self) -> None:
        """A parameter rcl hands over unset (a parameter file's ``[]``, as ``ros2 param dump``
        writes empty arrays; an empty-array default) takes its default, typed, so that
        get_parameters shows what is used (``param_types.fill_unset``)."""
        param_types.fill_unset(self)

    def _parameters_now(self) -> Dict[str, Parameter]:
        return {n: self.get_parameter(n) for n in PARAMETERS}

    def _start_state(self, values: Dict[str, Any]) -> None:
        try:
            cell = read_cell(values, detail=True)  # the operator's own start-up values
        except LoadoptError as exc:
            raise StartupError(f"invalid parameter: {exc}") from None
        serving, error = self._try_model(values)
        if serving is None:
            self.get_logger().error(
                f"no robot model: {error}; requests get status MODEL_ERROR until a "
                "parameter change (or a robot_description message) fixes it"
            )
        else:
            try:
                serving = checked(serving, values, cell)
            except LoadoptError as exc:
                raise StartupError(f"invalid parameter: {exc}") from None
        # an unusable log folder at start-up keeps the service up with logging off (the log
        # never stops the service; every response says why it was not logged); a change to one
        # at run time is refused
        log, log_error = self._open_log(values, serving)
        error = error if serving is None else ""
        self._state = with_pool(ServingState(serving, error, None, log, log_error, values, cell))

    def _try_model(self, values: Dict[str, Any]) -> Tuple[Optional[ServingModel], str]:
        """(ServingModel or None, error text) from the values and the last robot_description."""
        return try_model(values, self._topic_description, self.workers - 1, self._topic_semantic)

    def _open_log(
        self, values: Dict[str, Any], serving: Optional[ServingModel]
    ) -> Tuple[Optional[LogHandle], str]:
        """(LogHandle or None, the reason there is none): ``node_log.open_log``."""
        return node_log.open_log(
            values, serving, self.get_fully_qualified_name(), self.get_logger()
        )

    def _create_interfaces(self, values: Dict[str, Any]) -> None:
        self._srv_group = ReentrantCallbackGroup()
        best_effort, latched = qos.sensor(), qos.latched()
        # the 100 Hz streams on a reader of their own (follow_streams.py: not this executor)
        self.streams = StreamReader(self)
        js = self._joint_state
        self.streams.subscribe(JointState, "joint_states", js.put, best_effort, raw=True)
        self.create_subscription(
            String,
            "robot_description",
            self._on_robot_description,
            latched,
            callback_group=MutuallyExclusiveCallbackGroup(),
        )
        self.create_subscription(
            String,
            "robot_description_semantic",
            self._on_robot_description_semantic,
            qos.latched(),
            callback_group=MutuallyExclusiveCallbackGroup(),
        )
        self._pub = self.create_publisher(JointState, "~/best_configuration", latched)
        self.ghosts = GhostPublisher(self, latched)  # ~/best_configuration_markers, path markers
        service_qos = qos.service(values["service_queue_depth"])
        self._srv = self.create_service(
            ComputeBestConfiguration,
            "~/compute_best_configuration",
            self._on_request,
            qos_profile=service_qos,
            callback_group=self._srv_group,
        )
        self._configure_introspection(str(values["service_introspection"]))
        self._paths = PathAction(self)  # ~/compute_best_path, its own callback group
        self._follow = FollowAction(self)  # ~/follow (follow_action.py)
        self.diagnostics = NodeDiagnostics(self)  # /diagnostics at 1 Hz (diagnostics.py)

    @property
    def executor_threads(self) -> int:
        """Threads the executor needs: every admitted request may block one (waiting for a
        solver), plus spares that answer BUSY, parameters and joint_states at once, plus the
        running path goal and one answering a second goal BUSY."""
        return self.workers + self.max_queue + 4 + 2 + 2  # + the follow loop and its BUSY

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params: List[Parameter]) -> SetParametersResult:
        """Validate everything, then publish the new state; never raises into the executor."""
        try:
            return self._set_parameters(params)
        except Exception as exc:  # noqa: BLE001 - a bad value never kills the node
            text = conversions.bounded_message(f"{type(exc).__name__}: {exc}", 1000)
            self.get_logger().error(f"parameter change failed: {text}")
            return SetParametersResult(successful=False, reason=f"internal error: {text}")

    def _set_parameters(self, params: List[Parameter]) -> SetParametersResult:
        with self._change_lock:  # changes one at a time; requests keep taking the old state
            if self._closing.is_set():
                return SetParametersResult(successful=False, reason="the node is shutting down")
            old = self._state
            raw = dict(old.values)
            raw.update(raw_values({p.name: p for p in params}))
            values, problems = check_values(raw)
            if problems:
                reason = conversions.bounded_message("; ".join(problems))
                return SetParametersResult(successful=False, reason=reason)
            changed = {p.name for p in params}
            new, reason = next_state(old, values, changed, self._try_model, self._open_log)
            if new is None:
                reason = conversions.bounded_message(reason)  # a peer's 100 kB name stays cut
                self.get_logger().warning(f"parameter change rejected, nothing changed: {reason}")
                return SetParametersResult(successful=False, reason=reason)
            self._publish(old, new)
        if "service_introspection" in changed:
            self._configure_introspection(str(values["service_introspection"]))
        return SetParametersResult(successful=True)

    def _publish(self, old: ServingState, new: ServingState) -> None:
        """Make ``new`` the serving state; retire the old log if it was replaced."""
        with self._state_lock:
            self._state = new
        if new.serving is not old.serving and new.serving is not None:
            if old.serving is not None and new.serving.model is old.serving.model:
                self.get_logger().info(
                    f"cell: {len(new.cell)} obstacles {[o.id for o in new.cell][:8]}"
                )
            else:
                self.get_logger().info(f"model rebuilt: {new.serving.model!r}")
            if new.log is not None and new.log is old.log:
                node_log.log_model(new.log, new.serving, self.get_logger())
        if old.log is not None and old.log is not new.log:
            old.log.retire()

    def _configure_introspection(self, mode: str) -> None:
        try:
            from rclpy.service_introspection import ServiceIntrospectionState as S
        except ImportError:  # pragma: no cover - older rclpy
            return
        state = {"off": S.OFF, "metadata": S.METADATA, "contents": S.CONTENTS}[mode]
        self._srv.configure_introspection(self.get_clock(), qos_profile_system_default, state)

    # ------------------------------------------------------------------ robot_description topic
    def _on_robot_description(self, msg: String) -> None:
        """A URDF on the topic: used when the robot_description parameter is empty (the
        parameter wins); a change rebuilds the model like a parameter change."""
        try:
            self._take_robot_description(msg, "robot_description")
        except Exception as exc:  # noqa: BLE001 - a bad message never kills the node
            self.get_logger().error(f"robot_description topic: {type(exc).__name__}: {exc}")

    def _on_robot_description_semantic(self, msg: String) -> None:
        """An SRDF on the topic (latched, as MoveIt's move_group publishes it): used when the
        robot_description_semantic parameter is empty, with the same checks and rebuild."""
        try:
            self._take_robot_description(msg, "robot_description_semantic")
        except Exception as exc:  # noqa: BLE001 - a bad message never kills the node
            self.get_logger().error(
                f"robot_description_semantic topic: {type(exc).__name__}: {exc}"
            )

    def _take_robot_description(self, msg: String, topic: str) -> None:
        with self._change_lock:
            old = self._state
            # kept: a later parameter change builds with it
            if topic == "robot_description":
                self._topic_description = msg.data
            else:
                self._topic_semantic = msg.data
            if str(old.values.get(topic) or "").strip():
                self.get_logger().info(f"{topic} topic received; the parameter wins")
                return
            serving, error = self._try_model(old.values)
            if serving is not None:
                try:
                    serving = checked(serving, old.values, old.cell)
                except LoadoptError as exc:
                    serving, error = None, str(exc)
            if serving is None:
                self.get_logger().error(
                    f"{topic} topic: model not rebuilt, the previous one keeps serving: {error}"
                )
                return
            new = with_pool(replace(old, serving=serving, model_error="", pool=None))
            self._publish(old, new)

    # ------------------------------------------------------------------ joint states
    def latest_joint_state(self, raw: bool = False) -> Tuple[Any, float]:
        """(the latest joint_states message, its serialized bytes if ``raw``, or None; its age
        in s); takes what arrived first."""
        self.streams.poll()
        return self._joint_state.get(raw)

    # ------------------------------------------------------------------ service
    def _admit(self) -> str:
        """ "" if the request may wait for a solver, else why it is refused (BUSY)."""
        with self._admit_lock:
            if self._closing.is_set():
                return "the node is shutting down"
            if self._in_service >= self.workers + self.max_queue:
                return (
                    f"busy: {self._in_service} requests are solving or waiting (solver_workers "
                    f"{self.workers} + max_queue {self.max_queue}); try again later"
                )
            self._in_service += 1
            return ""

    def _leave(self) -> None:
        with self._admit_lock:
            self._in_service -= 1

    def in_service(self) -> int:
        with self._admit_lock:
            return self._in_service

    def _take_state(self) -> ServingState:
        with self._state_lock:
            state = self._state
            if state.log is not None:
                state.log.acquire()
        return state

    def _on_request(self, request: Any, response: Any) -> Any:  # the service's messages
        arrival = time.monotonic()
        refused = self._admit()
        if refused:
            conversions.error_response(response, Status.BUSY, refused)
            response.log_message = "not logged: refused before solving"
            self.diagnostics.count_solve(int(Status.BUSY), False)
            self.get_logger().warning(f"status {int(Status.BUSY)}: {refused}")
            return response
        try:
            state = self._take_state()
            try:
                self._serve(request, response, state, arrival)
            finally:
                if state.log is not None:
                    state.log.release()
        finally:
            self._leave()
        text = f"status {response.status}: {response.message}"
        if response.success:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)
        return response

    def _serve(self, request: Any, response: Any, state: ServingState, arrival: float) -> None:
        ctx = RequestContext.at(arrival, self.latest_joint_state())  # the start at arrival
        try:
            solve_request(self, request, response, state, ctx)
        except LoadoptError as exc:
            conversions.error_response(response, Status.INVALID_INPUT, str(exc))
        except Exception as exc:  # noqa: BLE001 - never die on a request; details at debug
            self.get_logger().error(f"internal error: {type(exc).__name__}: {exc}")
            self.get_logger().debug(traceback.format_exc())
            conversions.error_response(
                response, Status.INTERNAL_ERROR, f"internal error: {type(exc).__name__}: {exc}"
            )
        response.queue_wait = float(ctx.queue_wait)
        response.message = conversions.bounded_message(response.message)
        late = over_budget(time.monotonic() - arrival, ctx.queue_wait, ctx.time_budget)
        self.diagnostics.count_solve(int(response.status), late)
        if response.status == Status.BUSY:  # not solved: answered at once, like a full queue
            response.logged, response.log_message = False, "not logged: refused before solving"
            return
        wall_s = time.monotonic() - arrival
        node_log.write_log(request, response, ctx, state, wall_s, self.get_logger())

    def wait_for_solver(self, deadline: float) -> bool:
        """Take a solver slot before ``deadline`` (monotonic s); False if the budget ran out in
        the queue or the node is shutting down."""
        while not self._closing.is_set():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            if self._slots.acquire(timeout=min(left, 0.05)):
                return True
        return False

    @property
    def closing(self) -> bool:
        return self._closing.is_set()

    def release_solver(self) -> None:
        self._slots.release()

    def publish_proposal(self, msg: JointState) -> None:
        self._pub.publish(msg)

    # ------------------------------------------------------------------ shutdown
    def destroy_node(self) -> None:
        self.streams.close()
        return super().destroy_node()

    def begin_shutdown(self, grace_s: float) -> int:
        """Refuse new requests, let queued ones give up, wait up to ``grace_s`` for solves in
        flight; returns how many were still in flight."""
        self._closing.set()
        deadline = time.monotonic() + grace_s
        while self._busy_count() and time.monotonic() < deadline:
            time.sleep(0.02)
        return self._busy_count()

    def _busy_count(self) -> int:
        """Requests and path goals between arrival and answer."""
        return self.in_service() + self._paths.in_flight() + self._follow.in_flight()

    def close_log(self) -> None:
        """Close the log (its summary written); no change can reopen one afterwards."""
        changing = self._change_lock.acquire(timeout=2.0)  # a change being built finishes first
        with self._state_lock:
            state = self._state
            self._state = replace(state, log=None, log_error="node shut down")
        if changing:
            self._change_lock.release()
        if state.log is not None:
            state.log.retire()
            if self._busy_count():  # a solve past the grace period: its record is lost, not torn
                state.log.close_now()


def main(args: Optional[List[str]] = None) -> int:
    """Run the node until SIGINT or SIGTERM; exit 0 then, 2 on an invalid start-up value
    (``lifecycle.run``)."""
    return lifecycle.run(LoadoptNode, args)


if __name__ == "__main__":
    sys.exit(main())
