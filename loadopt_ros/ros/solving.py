"""One request through the node: limits, the queue, the start, the solve, the proposal.

``solve_request(node, request, response, state, ctx)`` uses only the ``ServingState`` the request
took at its arrival (model copies, parameter values) and the node's slot and publish methods. The
time budget counts from arrival: the solver gets what the queue left of it, and a request whose
budget ran out in the queue is answered at once (STATUS_BUSY, the message says so).

The request is read whole at arrival (``conversions.read_request``: its budget, every value
and option, the geometry with the node's ``collision``, ``collision_margin`` and
``arm_angle_limits`` values and the state's cell obstacles, checked before the request waits for a
solver); its task is made on the model it solves on when a solver takes it
(``loadopt_ros/request.py``). All options go into the LoadTask, so the logged task (and its replay
and export) holds every obstacle it was solved with.
"""

import queue
import time
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Protocol, Sequence, Tuple

from rclpy.clock import Clock
from sensor_msgs.msg import JointState

from .. import request_rules
from ..collision import MAX_OBSTACLES
from ..exceptions import InvalidTask
from ..model import RobotModel
from ..request import start_configuration, task_for
from ..result import SolveResult, Status
from ..search import REFERENCE, SearchSettings, solve
from ..taskfile import task_to_dict
from .. import variants
from . import conversions
from .markers import GhostPublisher
from .task_options import ServingView

MIN_BUDGET = 0.005  # s: a solve needs at least this much of its budget left to start
_SEEDS = "started from the solver's own IK seeds"
START = ("request.initial", "arrival", _SEEDS, _SEEDS)  # request.start_configuration


class SolvingNode(Protocol):
    """What a request uses of the LoadoptNode (node.py imports this module): the solver slots,
    the clock, the proposal publisher and the ghost markers."""

    @property
    def closing(self) -> bool: ...

    @property
    def ghosts(self) -> GhostPublisher: ...

    def wait_for_solver(self, deadline: float) -> bool: ...

    def release_solver(self) -> None: ...

    def publish_proposal(self, msg: JointState) -> None: ...

    def get_clock(self) -> Clock: ...


class SolvingState(ServingView, Protocol):
    """What a request's solve reads of a ``serving.ServingState`` (not imported: serving imports
    this module through node_log): the conversion's view, the model copies and the model error."""

    @property
    def model_error(self) -> str: ...

    @property
    def pool(self) -> Optional["queue.Queue[RobotModel]"]: ...


def _reference_settings() -> SearchSettings:
    from dataclasses import replace

    return replace(REFERENCE, min_budget=0.0)  # the request's budget still holds


@dataclass
class RequestContext:
    """What the log needs about one request besides the request and the response."""

    arrival: float  # time.monotonic() when the executor took the request
    queue_wait: float = 0.0  # s until a solver took it
    start_msg: JointState = field(default_factory=JointState)
    source: str = ""
    task_dict: Optional[Dict[str, Any]] = None
    time_budget: Optional[float] = None
    evaluations: int = 0
    logged_request: Any = None  # a bounded copy when the request broke the limits (a message)
    log_note: str = ""
    joint_state: Optional[JointState] = None  # the latest joint_states at arrival
    joint_state_age: float = 0.0  # its age at arrival (s)

    @classmethod
    def at(
        cls, arrival: float, joint_state: Tuple[Optional[JointState], float]
    ) -> "RequestContext":
        """The context of a request that arrived at ``arrival`` (time.monotonic()) when the
        latest joint_states were ``joint_state`` (message or None, its age in s)."""
        return cls(arrival=arrival, joint_state=joint_state[0], joint_state_age=joint_state[1])


def trimmed_request(req: Any, max_names: int = request_rules.MAX_NAMES) -> Any:  # a request
    """A copy of ``req`` without the arrays and texts that exceed the limits (for the log): every
    field of the request is copied (a field added to the .srv too) but a text over
    ``MAX_TEXT`` characters, an array over ``max_names`` entries, an obstacle over its bounds and
    a frame id over ``MAX_TEXT``; of ``initial`` the names and positions."""
    out = type(req)()
    for name in type(req).get_fields_and_field_types():
        value = getattr(req, name)
        if name == "obstacles":
            value = _kept_obstacles(value)
        elif name == "initial":
            if max(len(value.name), len(value.position)) <= max_names:
                out.initial.name, out.initial.position = value.name, value.position
            continue
        elif isinstance(value, str) and len(value) > request_rules.MAX_TEXT:
            continue
        elif hasattr(value, "__len__") and not isinstance(value, str) and len(value) > max_names:
            continue
        setattr(out, name, value)
    for frame in (out.tcp_pose.header, out.wrench.header):
        if len(frame.frame_id) > request_rules.MAX_TEXT:
            frame.frame_id = ""
    return out


def _kept_obstacles(obstacles: Sequence[Any]) -> List[Any]:  # Obstacle messages
    """The obstacle messages within their bounds (none when there are too many)."""
    if len(obstacles) > MAX_OBSTACLES:
        return []
    kept: List[Any] = []
    for ob in obstacles:
        try:
            request_rules.check_obstacle_limits([ob])
        except InvalidTask:
            continue
        kept.append(ob)
    return kept


def solve_request(
    node: SolvingNode, request: Any, response: Any, state: SolvingState, ctx: RequestContext
) -> None:  # a ComputeBestConfiguration request and response (generated messages)
    """Answer ``request`` into ``response`` with ``state``; raises LoadoptError for bad input.

    The request is read whole at arrival (``conversions``: bounds, values, options, its
    obstacles against the model), waits for a solver with the time its budget leaves, and gets
    its task on the model it solves on (``variants``; ``loadopt_ros.request``: start, frames,
    weights). Each ros/ module is entered once on the way (``scripts/request_way.py``)."""
    values = state.values
    settings = _reference_settings() if values["search_mode"] == "reference" else None
    max_names = conversions.name_limit(values)
    try:
        conversions.check_request_limits(request, max_names)
    except InvalidTask:
        ctx.logged_request = trimmed_request(request, max_names)
        ctx.log_note = "the request's oversized fields were left out of the log"
        raise
    if state.serving is None:
        conversions.error_response(
            response, Status.MODEL_ERROR, f"no robot model: {state.model_error}"
        )
        return
    read = conversions.read_request(request, state)
    budget = read.options["time_budget"]
    deadline = ctx.arrival + budget
    if not node.wait_for_solver(deadline - MIN_BUDGET):
        ctx.queue_wait = time.monotonic() - ctx.arrival
        conversions.error_response(response, Status.BUSY, _not_started(node, budget, ctx))
        return
    ctx.queue_wait = time.monotonic() - ctx.arrival
    assert state.pool is not None  # a serving state has its model copies (serving.py)
    worker = state.pool.get(timeout=10.0)
    try:
        # the request's group, the held joints at their joint_states values (variants.py)
        model, variant = variants.model_for(worker, request.group, ctx.joint_state)
        weights = variants.default_weights(state.serving, model)
        js = ctx.joint_state
        js = None if js is None else (js.name, js.position)
        stale = float(values["stale_joint_states_s"])
        q0, source, note = start_configuration(
            read.initial, js, ctx.joint_state_age, model.joint_names, stale, START
        )
        task, notes = task_for(read, model, q0, weights)
        notes = [n for n in (variant, note) if n] + notes
        task.time_budget = max(MIN_BUDGET, deadline - time.monotonic())  # what the queue left
        task_dict = task_to_dict(model, task)
        task_dict["robot"].pop("urdf_xml", None)  # the log's ModelRecord holds the URDF once
        ctx.source, ctx.task_dict = source or "ik seeds", task_dict
        ctx.time_budget = task.time_budget
        if q0 is not None:  # the start for the log (a JointState: no ros/ module entered)
            ctx.start_msg = JointState(
                name=list(model.joint_names), position=[float(v) for v in q0]
            )
            ctx.start_msg.header.stamp = node.get_clock().now().to_msg()
        result = solve(model, task, settings=settings)
        _answer(node, response, values, model, result, notes, ctx)
    finally:
        state.pool.put(worker)
        node.release_solver()


def _not_started(node: SolvingNode, budget: float, ctx: RequestContext) -> str:
    if node.closing:
        return "not solved: the node is shutting down"
    return (
        f"not solved: the time budget {budget:g} s was spent waiting {ctx.queue_wait:.3f} s in "
        "the queue for a solver (the budget counts from arrival)"
    )


def _answer(
    node: SolvingNode,
    response: Any,
    values: Dict[str, Any],
    model: RobotModel,
    result: SolveResult,
    notes: List[str],
    ctx: RequestContext,
) -> None:
    """The response, the start's message for the log, the proposal and the ghost markers."""
    ctx.evaluations = int(result.evaluations)
    notes.insert(0, f"start: {ctx.source}")
    if ctx.queue_wait > 0.01:
        notes.append(f"waited {ctx.queue_wait:.3f} s in the queue")
    checked = result.collision_checked
    stamp = node.get_clock().now().to_msg()
    conversions.fill_response(response, result, stamp, "; ".join(notes), checked)
    if result.q is not None:
        node.publish_proposal(_proposal(model, result, node.get_clock().now().to_msg()))
        node.ghosts.configuration(
            model, result.q, result.utilization, str(values.get("marker_frame_prefix", ""))
        )


def _proposal(model: RobotModel, result: SolveResult, stamp: Any) -> JointState:
    """The proposal on ~/best_configuration: free, locked and held joints (their loads NaN)."""
    assert result.q is not None  # proposed only when solved (_answer)
    fixed = {**model.locked_joints, **model.held_joints}
    names = list(model.joint_names) + list(fixed)
    pos = list(result.q) + [float(v) for v in fixed.values()]
    eff = None
    if result.tau is not None:
        eff = list(result.tau) + [float("nan")] * len(fixed)
    return conversions.joint_state_msg(JointState, names, pos, eff, stamp)
