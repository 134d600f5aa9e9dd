"""One request through the node: limits, the queue, the start, the solve, the proposal.

``solve_request(node, request, response, state, ctx)`` uses only the ``ServingState`` the request
took at its arrival (model copies, parameter values) and the node's slot and publish methods. The
time budget counts from arrival: the solver gets what the queue left of it, and a request whose
budget ran out in the queue is answered at once (STATUS_BUSY, the message says so).

Options: the request's budget and geometry (collision fields with the node's ``collision``,
``collision_margin`` and ``arm_angle_limits`` values and the state's cell obstacles) are
resolved at arrival (``early_options``), the other options with the model's weights when the
solve starts (``task_options.from_request``); all go into the LoadTask, so the logged task (and
its replay and export) holds every obstacle it was solved with.
"""

import time
from dataclasses import dataclass, field
from typing import Optional

from sensor_msgs.msg import JointState

from ..exceptions import InvalidTask, LoadoptError
from ..result import Status
from ..search import REFERENCE, solve
from ..taskfile import task_to_dict
from . import cell, conversions, task_options, variants
from .model_source import check_pair_count

MIN_BUDGET = 0.005  # s: a solve needs at least this much of its budget left to start


def _reference_settings():
    from dataclasses import replace

    return replace(REFERENCE, min_budget=0.0)  # the request's budget still holds


@dataclass
class RequestContext:
    """What the log needs about one request besides the request and the response."""

    arrival: float  # time.monotonic() when the executor took the request
    queue_wait: float = 0.0  # s until a solver took it
    start_msg: JointState = field(default_factory=JointState)
    source: str = ""
    task_dict: Optional[dict] = None
    time_budget: Optional[float] = None
    evaluations: int = 0
    logged_request: object = None  # a bounded copy when the request broke the limits
    log_note: str = ""
    joint_state: object = None  # the latest joint_states at arrival (or None)
    joint_state_age: float = 0.0  # its age at arrival (s)


def trimmed_request(req, max_names: int = conversions.MAX_NAMES):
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
        elif isinstance(value, str) and len(value) > conversions.MAX_TEXT:
            continue
        elif hasattr(value, "__len__") and not isinstance(value, str) and len(value) > max_names:
            continue
        setattr(out, name, value)
    for frame in (out.tcp_pose.header, out.wrench.header):
        if len(frame.frame_id) > conversions.MAX_TEXT:
            frame.frame_id = ""
    return out


def _kept_obstacles(obstacles) -> list:
    """The obstacle messages within their bounds (none when there are too many)."""
    if len(obstacles) > cell.MAX_OBSTACLES:
        return []
    kept = []
    for ob in obstacles:
        try:
            cell.check_obstacle_limits([ob])
        except InvalidTask:
            continue
        kept.append(ob)
    return kept


def early_options(request, state) -> dict:
    """The request's time budget (s; the node's default for 0) and geometry (collision,
    margin, obstacles after the cell's, arm-angle limits), resolved at arrival: the budget
    sets the deadline, the geometry is checked before the request waits for a solver."""
    defaults = task_options.Defaults(state.values, cell=state.cell)
    return task_options.from_request(request, defaults, ("time_budget", *task_options.GEOMETRY))


def solve_request(node, request, response, state, ctx: RequestContext) -> None:
    """Answer ``request`` into ``response`` with ``state``; raises LoadoptError for bad input."""
    max_names = conversions.name_limit(state.values)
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
    ctx.joint_state, ctx.joint_state_age = node.latest_joint_state()  # the start at arrival
    geometry = early_options(request, state)
    budget = geometry["time_budget"]
    cell.check_obstacles(state.serving.model, geometry["obstacles"][len(state.cell) :])
    if geometry["collision"]:
        check_pair_count(state.serving.model, len(geometry["obstacles"]))
    deadline = ctx.arrival + budget
    if not node.wait_for_solver(deadline - MIN_BUDGET):
        ctx.queue_wait = time.monotonic() - ctx.arrival
        conversions.error_response(response, Status.BUSY, _not_started(node, budget, ctx))
        return
    ctx.queue_wait = time.monotonic() - ctx.arrival
    model = state.pool.get(timeout=10.0)
    try:
        _solve(node, request, response, state, model, ctx, deadline, geometry)
    finally:
        state.pool.put(model)
        node.release_solver()


def _not_started(node, budget: float, ctx: RequestContext) -> str:
    if node.closing:
        return "not solved: the node is shutting down"
    return (
        f"not solved: the time budget {budget:g} s was spent waiting {ctx.queue_wait:.3f} s in "
        "the queue for a solver (the budget counts from arrival)"
    )


def start_configuration(ctx: RequestContext, request, model, stale_s: float):
    """(q or None, source text, note): request.initial, else the joint_states that were fresh at
    the request's arrival, else IK seeds."""
    if len(request.initial.name):
        q = conversions.joint_state_positions(request.initial, model.joint_names, "initial")
        return q, "request.initial", ""
    msg, age = ctx.joint_state, ctx.joint_state_age
    seeds = "started from the solver's own IK seeds"
    if msg is None:
        return None, "ik seeds", f"no joint_states received: {seeds}"
    if age > stale_s:
        return (
            None,
            "ik seeds",
            f"joint_states are stale ({age:.2f} s old > stale_joint_states_s {stale_s} s): "
            f"{seeds}",
        )
    try:
        q = conversions.joint_state_positions(msg, model.joint_names, "joint_states")
    except LoadoptError as exc:
        return None, "ik seeds", f"{exc}: {seeds}"
    return q, f"joint_states (age {age:.3f} s at arrival)", ""


def _solve(node, request, response, state, model, ctx: RequestContext, deadline, geometry):
    values, serving = state.values, state.serving
    # the request's group, the held joints at their joint_states values (variants.py)
    model, variant = variants.model_for(model, request.group, ctx.joint_state)
    q0, source, note = start_configuration(
        ctx, request, model, float(values["stale_joint_states_s"])
    )
    notes = [n for n in (variant, note) if n]
    task, conv_notes = conversions.request_to_task(
        request,
        model,
        defaults=task_options.Defaults(
            values, default_weights=variants.default_weights(serving, model)
        ),
        q_start=q0,
        given=geometry,
    )
    notes += conv_notes
    task.time_budget = max(MIN_BUDGET, deadline - time.monotonic())  # what the queue left
    stamp = node.get_clock().now().to_msg()
    if q0 is not None:
        ctx.start_msg = conversions.joint_state_msg(JointState, model.joint_names, q0, None, stamp)
    task_dict = task_to_dict(model, task)
    task_dict["robot"].pop("urdf_xml", None)  # the log's ModelRecord holds the URDF once
    ctx.source, ctx.task_dict, ctx.time_budget = source, task_dict, task.time_budget
    settings = _reference_settings() if values["search_mode"] == "reference" else None
    result = solve(model, task, settings=settings)
    ctx.evaluations = int(result.evaluations)
    notes.insert(0, f"start: {source}")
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


def _proposal(model, result, stamp) -> JointState:
    """The proposal on ~/best_configuration: free, locked and held joints (their loads NaN)."""
    fixed = {**model.locked_joints, **model.held_joints}
    names = list(model.joint_names) + list(fixed)
    pos = list(result.q) + [float(v) for v in fixed.values()]
    eff = None
    if result.tau is not None:
        eff = list(result.tau) + [float("nan")] * len(fixed)
    return conversions.joint_state_msg(JointState, names, pos, eff, stamp)
