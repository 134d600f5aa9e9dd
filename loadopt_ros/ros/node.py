"""loadopt_node: the ROS 2 front end of the solver.

Interfaces (all names relative, so remappable with ``--ros-args -r``):
- service ``~/compute_best_configuration`` (loadopt_interfaces/srv/ComputeBestConfiguration)
- subscription ``joint_states`` (sensor_msgs/JointState): the starting configuration, by name
- publisher ``~/best_configuration`` (sensor_msgs/JointState): every solve's proposal, free and
  locked joints, so that a robot_state_publisher on it lets RViz show it

Parameters: declared in ``PARAMETERS`` below (name, default, description with units); the model is
rebuilt and swapped atomically when a model parameter changes, an invalid value is rejected with a
reason and the previous model keeps serving. The math lives in the solver modules; this node only
converts (ros/conversions.py), calls ``search.solve`` and logs.
"""

import sys
import threading
import time
import traceback
from dataclasses import replace
from typing import Optional

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_system_default
from sensor_msgs.msg import JointState

from loadopt_interfaces.srv import ComputeBestConfiguration

from ..exceptions import LoadoptError
from ..model import RobotModel
from ..result import Status
from ..search import REFERENCE, solve
from ..taskfile import task_to_dict
from . import conversions
from .params import (
    LOG_PARAMETERS,
    MODEL_PARAMETERS,
    NODE_NAME,
    PARAMETERS,
    ServingModel,
    _values,
    build_serving_model,
    check_scalars,
    model_from_parameters,
)

REFERENCE_WITHIN_BUDGET = replace(REFERENCE, min_budget=0.0)  # the request's budget still holds
__all__ = ["LoadoptNode", "main", "model_from_parameters", "build_serving_model", "PARAMETERS"]


class LoadoptNode(Node):
    """Parameters, joint_states, the service and the result topic around ``search.solve``."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        for name, (ptype, default, text) in PARAMETERS.items():
            if isinstance(default, list) and not default:
                # ROS cannot type an empty list (it becomes a byte array): such parameters are
                # dynamically typed and checked when the model is built
                desc = ParameterDescriptor(description=text, dynamic_typing=True)
            else:
                desc = ParameterDescriptor(type=ptype, description=text)
            self.declare_parameter(name, default, desc)
        self._serving: Optional[ServingModel] = None
        self._model_error = ""
        self._solve_lock = threading.Lock()
        self._js_lock = threading.Lock()
        self._joint_state: Optional[JointState] = None
        self._joint_state_time = 0.0
        self._log = None
        self._log_error = ""
        values = _values({n: self.get_parameter(n) for n in PARAMETERS})
        for problem in check_scalars(values):
            self.get_logger().error(f"bad parameter: {problem}")
        try:
            self._serving = build_serving_model(values)
            self.get_logger().info(f"serving {self._serving.model!r}")
        except LoadoptError as exc:
            self._model_error = str(exc)
            self.get_logger().error(
                f"no robot model: {exc}; requests get status MODEL_ERROR until a "
                f"parameter change fixes it"
            )
        self._open_log(values)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._js_group = MutuallyExclusiveCallbackGroup()
        self._srv_group = ReentrantCallbackGroup()
        self.create_subscription(
            JointState, "joint_states", self._on_joint_states, 50, callback_group=self._js_group
        )
        self._pub = self.create_publisher(JointState, "~/best_configuration", 10)
        self._srv = self.create_service(
            ComputeBestConfiguration,
            "~/compute_best_configuration",
            self._on_request,
            callback_group=self._srv_group,
        )
        self._configure_introspection(str(values["service_introspection"]))
        self.get_logger().info(
            f"ready: {self.get_fully_qualified_name()}/compute_best_configuration"
        )

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params):
        values = _values({n: self.get_parameter(n) for n in PARAMETERS})
        changed = {p.name for p in params}
        values.update(_values({p.name: p for p in params}))
        problems = check_scalars(values)
        if problems:
            return SetParametersResult(successful=False, reason="; ".join(problems))
        if changed & set(MODEL_PARAMETERS):
            try:
                serving = build_serving_model(values)
            except LoadoptError as exc:
                self.get_logger().warning(
                    f"parameter change rejected, previous model keeps serving: {exc}"
                )
                return SetParametersResult(successful=False, reason=str(exc))
            except Exception as exc:  # a model library failure must not kill the node
                return SetParametersResult(
                    successful=False, reason=f"model could not be built: {exc}"
                )
            self._serving = serving  # atomic swap: a solve in flight keeps its own reference
            self._model_error = ""
            self.get_logger().info(f"model rebuilt: {serving.model!r}")
            if self._log is not None:
                self._log_model(serving)
        if changed & set(LOG_PARAMETERS):
            self._open_log(values)
        if "service_introspection" in changed:
            self._configure_introspection(str(values["service_introspection"]))
        return SetParametersResult(successful=True)

    def _configure_introspection(self, mode: str):
        try:
            from rclpy.service_introspection import ServiceIntrospectionState as S
        except ImportError:  # pragma: no cover - older rclpy
            return
        state = {"off": S.OFF, "metadata": S.METADATA, "contents": S.CONTENTS}[mode]
        self._srv.configure_introspection(self.get_clock(), qos_profile_system_default, state)

    # ------------------------------------------------------------------ log
    def _open_log(self, values):
        if self._log is not None:
            try:
                self._log.close()
            except Exception:
                pass
            self._log = None
        self._log_error = ""
        if not values["log_enabled"]:
            self._log_error = "logging disabled (log_enabled=false)"
            return
        try:
            from ..solve_log import SolveLog, default_log_dir
        except ImportError as exc:
            self._log_error = f"solve log unavailable: {exc}"
            return
        log_dir = str(values["log_dir"]) or default_log_dir()
        try:
            self._log = SolveLog(
                log_dir,
                max_file_bytes=int(float(values["log_max_file_mb"]) * 2**20),
                node_name=self.get_fully_qualified_name(),
                fsync=bool(values["log_fsync"]),
            )
        except Exception as exc:  # the log never stops the service
            self._log = None
            self._log_error = f"solve log off: {exc}"
            self.get_logger().error(self._log_error)
            return
        if not self._log.ok:
            self.get_logger().error(f"solve log off: {self._log.message}")
        else:
            self.get_logger().info(f"logging solves to {self._log.path}")
        if self._serving is not None:
            self._log_model(self._serving)

    def _log_model(self, serving: ServingModel):
        try:
            self._log.log_model(serving.model_id, serving.model.urdf_xml, serving.parameters)
        except Exception as exc:
            self.get_logger().error(f"solve log: could not write the model record: {exc}")

    # ------------------------------------------------------------------ joint states
    def _on_joint_states(self, msg: JointState):
        with self._js_lock:
            self._joint_state = msg
            self._joint_state_time = time.monotonic()

    def _start_from_joint_states(self, model: RobotModel, stale_s: float):
        """(q or None, source text, problem text)."""
        with self._js_lock:
            msg, t = self._joint_state, self._joint_state_time
        if msg is None:
            return (
                None,
                "ik seeds",
                "no joint_states received: started from the solver's own IK seeds",
            )
        age = time.monotonic() - t
        if age > stale_s:
            return (
                None,
                "ik seeds",
                (
                    f"joint_states are stale ({age:.2f} s old > stale_joint_states_s "
                    f"{stale_s} s): started from the solver's own IK seeds"
                ),
            )
        try:
            q = conversions.joint_state_positions(msg, model.joint_names, "joint_states")
        except LoadoptError as exc:
            return None, "ik seeds", f"{exc}: started from the solver's own IK seeds"
        return q, f"joint_states (age {age:.3f} s)", ""

    # ------------------------------------------------------------------ service
    def _on_request(self, request, response):
        t0 = time.perf_counter()
        ctx = {"start_msg": JointState(), "source": "", "task_dict": None}
        serving = self._serving
        try:
            if serving is None:
                conversions.error_response(
                    response, Status.MODEL_ERROR, f"no robot model: {self._model_error}"
                )
            else:
                self._solve(request, response, serving, ctx)
        except LoadoptError as exc:
            conversions.error_response(response, Status.INVALID_INPUT, str(exc))
        except Exception as exc:  # never die on a request; one line to the user, details at debug
            self.get_logger().error(f"internal error: {type(exc).__name__}: {exc}")
            self.get_logger().debug(traceback.format_exc())
            conversions.error_response(
                response, Status.INTERNAL_ERROR, f"internal error: {type(exc).__name__}: {exc}"
            )
        self._write_log(request, response, ctx, serving, time.perf_counter() - t0)
        text = f"status {response.status}: {response.message}"
        if response.success:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)
        return response

    def _solve(self, request, response, serving: ServingModel, ctx: dict):
        """Solve one request into ``response``; ``ctx`` receives the start and task for the log."""
        model = serving.model
        values = _values(
            {
                n: self.get_parameter(n)
                for n in (
                    "objective",
                    "zeta1",
                    "zeta2",
                    "time_budget",
                    "stale_joint_states_s",
                    "search_mode",
                )
            }
        )
        notes = []
        if len(request.initial.name):
            q0 = conversions.joint_state_positions(request.initial, model.joint_names, "initial")
            source = "request.initial"
        else:
            q0, source, note = self._start_from_joint_states(
                model, float(values["stale_joint_states_s"])
            )
            if note:
                notes.append(note)
        task, conv_notes = conversions.request_to_task(
            request,
            model,
            default_weights=serving.default_weights,
            default_objective=values["objective"],
            zeta1=float(values["zeta1"]),
            zeta2=float(values["zeta2"]),
            default_time_budget=float(values["time_budget"]),
            q_start=q0,
        )
        notes += conv_notes
        start_msg = JointState()
        if q0 is not None:
            start_msg = conversions.joint_state_msg(
                JointState, model.joint_names, q0, None, self.get_clock().now().to_msg()
            )
        task_dict = task_to_dict(model, task)
        # the log's ModelRecord (model_id) holds the URDF once; readers put it back
        task_dict["robot"].pop("urdf_xml", None)
        ctx.update(
            start_msg=start_msg, source=source, task_dict=task_dict, time_budget=task.time_budget
        )
        with self._solve_lock:  # the model's pinocchio data is not shared between threads
            settings = REFERENCE_WITHIN_BUDGET if values["search_mode"] == "reference" else None
            result = solve(model, task, settings=settings)
        ctx["evaluations"] = result.evaluations
        notes.insert(0, f"start: {source}")
        conversions.fill_response(
            response, result, self.get_clock().now().to_msg(), "; ".join(notes)
        )
        if result.q is not None:
            names = list(model.joint_names) + list(model.locked_joints)
            pos = list(result.q) + [float(v) for v in model.locked_joints.values()]
            eff = (
                list(result.tau) + [float("nan")] * len(model.locked_joints)
                if result.tau is not None
                else None
            )
            self._pub.publish(
                conversions.joint_state_msg(
                    JointState, names, pos, eff, self.get_clock().now().to_msg()
                )
            )

    def _write_log(self, request, response, ctx, serving, wall_s):
        if self._log is None:
            response.logged = False
            response.log_message = self._log_error or "solve log not open"
            return
        stats = {
            "wall_time_s": wall_s,
            "solve_time_s": response.solve_time,
            "status": int(response.status),
            "evaluations": int(ctx.get("evaluations", 0)),
            "time_budget": ctx.get("time_budget"),
        }
        try:
            ok = self._log.log_solve(
                request,
                response,
                ctx["start_msg"],
                ctx["source"],
                ctx["task_dict"],
                stats,
                serving.model_id if serving else "",
            )
        except Exception as exc:
            ok = False
            self.get_logger().error(f"solve log: {exc}")
        response.logged = bool(ok)
        response.log_message = "" if ok else (self._log.message or "not logged")
        if not ok and self._log is not None and not self._log.ok:
            self.get_logger().error(f"solve log off: {self._log.message}")

    def destroy_node(self):
        if self._log is not None:
            try:
                self._log.close()
            except Exception:
                pass
        return super().destroy_node()


def main(args=None):
    rclpy.init(args=args)
    node = None
    try:
        node = LoadoptNode()
        executor = MultiThreadedExecutor(num_threads=4)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
