"""ServingState: everything a solve uses, built whole for each change and swapped as one.

A parameter change (or a robot_description message) builds the next state here: the model and
its worker copies (``try_model``, ``with_pool``), the checks of ``zeta1``, ``arm_angle_limits``
and the cell's obstacles against the model, and the log when a ``log_*`` parameter changed
(``next_state``). Every check runs before anything changes: a refused change leaves the old
state serving. The node publishes the result with one assignment (``LoadoptNode._publish``).
"""

import queue
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Dict, Optional, Set, Tuple

from ..exceptions import LoadoptError
from ..request import check_path_max_acceleration
from ..model import RobotModel
from ..model_checks import check_arm_angle, check_some_admissible, check_zeta1
from ..model_parameters import read_cell
from .model_source import ServingModel, build_serving_model, with_cell
from .node_log import LogHandle
from .param_files import probe_log_dir
from .params import LOG_PARAMETERS, MODEL_PARAMETERS


# a change of these is checked to leave some configuration collision-free (check_some_admissible)
ADMISSIBILITY_PARAMETERS = (
    "collision",
    "collision_margin",
    "cell_obstacles_file",
    *MODEL_PARAMETERS,
)


@dataclass(frozen=True)
class ServingState:
    """Everything a solve uses, swapped as a whole: the model (None: ``model_error`` says why),
    one model per worker (``pool``), the log (None: ``log_error`` says why), the values and the
    cell's obstacles (``cell``: of ``cell_obstacles_file``, checked against the model)."""

    serving: Optional[ServingModel]
    model_error: str
    pool: Optional["queue.Queue[RobotModel]"]
    log: Optional[LogHandle]
    log_error: str
    values: Dict[str, Any] = field(default_factory=dict)  # parameter values (plain, any type)
    cell: tuple = ()


def with_pool(state: ServingState) -> ServingState:
    """``state`` with a pool holding its model and its worker copies (unchanged without model)."""
    if state.serving is None:
        return state
    pool: "queue.Queue[RobotModel]" = queue.Queue()
    for m in (state.serving.model,) + state.serving.copies:
        pool.put(m)
    return replace(state, model_error="", pool=pool)


def try_model(
    values: Dict[str, Any], topic_description: str, copies: int, topic_semantic: str = ""
) -> Tuple[Optional[ServingModel], str]:
    """(ServingModel or None, error text) for the parameter ``values`` (``topic_description``,
    ``topic_semantic``: the last robot_description / robot_description_semantic message, used
    when the parameter is empty; ``copies``: worker copies besides the model). zeta1 is checked
    by the caller (a bad value, not a bad model)."""
    try:
        serving = build_serving_model(
            values,
            topic_description,
            copies,
            check_zeta=False,
            cell=(),
            path_copy=True,
            topic_semantic=topic_semantic,
        )
    except LoadoptError as exc:
        text = str(exc)
        return None, text
    except Exception as exc:  # noqa: BLE001 - a model library failure must not kill the node
        return None, f"model could not be built: {type(exc).__name__}: {exc}"
    return serving, ""


def checked(serving: ServingModel, values: Dict[str, Any], cell: tuple) -> ServingModel:
    """``serving`` with the cell ``cell``, after every check of the values against the model:
    ``zeta1``, ``arm_angle_limits``, ``path_max_acceleration``'s length, the cell's frames
    (LoadoptError naming the bad value)."""
    check_zeta1(serving.model, float(values["zeta1"]))
    check_arm_angle(serving.model, values["arm_angle_limits"])
    check_path_max_acceleration(serving.model, values)
    check_some_admissible(serving.model, values, cell)
    return with_cell(serving, cell, values["cell_obstacles_file"])


def next_state(
    old: ServingState,
    values: Dict[str, Any],
    changed: Set[str],
    build: Callable[[Dict[str, Any]], Tuple[Optional[ServingModel], str]],
    open_log: Callable[[Dict[str, Any], Optional[ServingModel]], Tuple[Optional[LogHandle], str]],
) -> Tuple[Optional[ServingState], str]:
    """(the state for ``values``, "") or (None, reason): every check before anything
    changes. ``changed``: the names of the changed parameters; ``build(values)`` is
    ``try_model`` for the node, ``open_log(values, serving)`` its ``node_log.open_log``."""
    serving, pool, cell = old.serving, old.pool, old.cell
    try:
        if "cell_obstacles_file" in changed:
            cell = read_cell(values)
    except LoadoptError as exc:
        return None, f"{exc}; the previous cell stays"
    if changed & set(MODEL_PARAMETERS):
        serving, error = build(values)
        if serving is None:
            return None, error
        pool = None
    if serving is not None and "collision" in changed and values["collision"]:
        try:  # the collision model (meshes, SRDF) when collision is switched on
            for m in (serving.model,) + serving.copies + (serving.path_model,):
                if m is not None:
                    m.collision_model()
        except LoadoptError as exc:
            return None, f"collision cannot be switched on: {exc}"
    if serving is not None and changed & {"zeta1", *MODEL_PARAMETERS}:
        try:
            check_zeta1(serving.model, float(values["zeta1"]))
        except LoadoptError as exc:
            return None, str(exc)
    try:
        if serving is not None and changed & {"arm_angle_limits", *MODEL_PARAMETERS}:
            check_arm_angle(serving.model, values["arm_angle_limits"])
        if serving is not None and changed & {"path_max_acceleration", *MODEL_PARAMETERS}:
            check_path_max_acceleration(serving.model, values)
        if serving is not None and changed & {"cell_obstacles_file", *MODEL_PARAMETERS}:
            serving = with_cell(serving, cell, values["cell_obstacles_file"])
        if serving is not None and changed & set(ADMISSIBILITY_PARAMETERS):
            check_some_admissible(serving.model, values, cell)
    except LoadoptError as exc:
        return None, str(exc)
    log, log_error = old.log, old.log_error
    if changed & set(LOG_PARAMETERS):
        if values["log_enabled"] and values["log_dir"]:
            problem = probe_log_dir(str(values["log_dir"]))
            if problem:
                return None, problem
        log, log_error = open_log(values, serving)
        if values["log_enabled"] and log is None:
            return None, f"{log_error}; the previous log stays open"
    model_error = old.model_error if serving is None else ""
    state = ServingState(serving, model_error, pool, log, log_error, values, cell)
    return (state if pool is not None else with_pool(state)), ""
