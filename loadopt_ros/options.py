"""The task options, each declared once: a field of ``TaskOptions`` with its ``Option``.

A task option is a setting of one solve that is not the pose, the mask or the wrench: the
objective and its joint weights, the joint margin zeta1, the singularity bound zeta2, the time
budget, the collision switch and margin, the obstacles, the arm-angle limits, the number of
alternatives. Everything that carries them derives from this one declaration:

- ``LoadTask`` (``task.py``) is a ``TaskOptions`` with a pose, mask, wrench and start; a
  ``PathTask`` (``path/spec.py``) holds a ``TaskOptions`` template that every waypoint's task
  gets. The validators below run in ``TaskOptions.__post_init__``.
- Task and path files (``taskfile.py``, ``path/pathfile.py``): the key is the option's name;
  ``read_file`` and ``write_file`` convert every option (``Option.read``, ``Option.write``).
- The node (``ros/params.py``): ``Option.node`` declares its parameter (name, type, range, text);
  the service and the action (``ros/task_options.py``) take a request's field of the option's
  name with the rule ``Option.request`` (how the request says "the node's default").
- Studies read their base task as a task file; a sweep's objectives use ``objective_names``.

The validators, readers and writers themselves are in ``option_checks.py``.

Adding an option: one field below (type, default, unit, validator, request rule, node
parameter), plus its field in the ``.srv`` / ``.action`` when a request may set it.
"""

import math
from dataclasses import MISSING, Field, dataclass, field, fields
from typing import Any, Callable, Dict, NamedTuple, Optional, Tuple

from . import option_checks as checks
from . import rules
from .arrays import Vector
from .exceptions import InvalidTask
from .option_checks import (  # noqa: F401  (re-exported: the front ends use them from here)
    MAX_ALTERNATIVES,
    OMIT,
    UNSET,
    check_objective,
    file_list,
    finite_number,
    objective_names,
    vector,
)

TASK, PATH = "task", "path"  # the two scopes: one solve, a whole path
PATH_TIME_BUDGET = 30.0  # s: a path's default time budget (the whole path)


class NodeParam(NamedTuple):
    """The node parameter of an option: its name, type (``double``, ``bool``, ``string``,
    ``double_array``), inclusive range (numbers; None: none), description with units, the scope
    whose default it is (``task`` or ``path``) and its default (None: the option's default)."""

    name: str
    kind: str
    text: str
    lo: Optional[float] = None
    hi: Optional[float] = None
    scope: str = TASK
    default: Any = None


class Option(NamedTuple):
    """One task option (a field of ``TaskOptions``; ``name`` is the field's, filled in by
    ``OPTIONS``).

    ``check(value)`` returns the value normalised, or raises InvalidTask naming it. ``read(value,
    key)`` turns a file's value into the constructor's (``UNSET``: the default), ``write(value)``
    turns an option's value into the file's (``OMIT``: left out). ``request``: the rule by which
    a request or goal field of the option's name gives the value, or says "the node's default"
    (``ros/task_options.py``); ``node``: its node parameters; ``path``: a path option too (its
    default ``path_default`` when not None)."""

    unit: str
    text: str
    check: Callable[[Any], Any]
    read: Callable[[Any, str], Any]
    write: Callable[[Any], Any]
    request: str
    node: Tuple[NodeParam, ...] = ()
    path: bool = True
    path_default: Any = None
    name: str = ""


def option(default: Any, **kw: Any) -> Any:
    """Returns a dataclass field of ``TaskOptions`` with this ``default`` and its ``Option(**kw)``
    (kept in the field's metadata)."""
    return field(default=default, metadata={"option": Option(**kw)})


# --- the declaration ---------------------------------------------------------------------------


@dataclass(kw_only=True)
class TaskOptions:
    """The options of one solve (module docstring); every field is validated on construction."""

    objective: str = option(
        "rms",
        unit="-",
        text="the objective: rms | max | force (objectives.REGISTRY)",
        check=check_objective,
        read=checks.as_is,
        write=str,
        request="text",
        node=(NodeParam("objective", "string", "default objective: rms | max | force"),),
    )
    zeta1: float = option(
        0.05,
        unit="rad | m",
        text="margin to the joint position limits",
        check=checks.non_negative("zeta1"),
        read=checks.number_or_unset,
        write=float,
        request="node",
        node=(
            NodeParam(
                "zeta1",
                "double",
                "margin to the joint position limits (rad | m); must leave every joint a range",
                0.0,
                10.0,
            ),
        ),
    )
    zeta2: float = option(
        0.0,
        unit="-",
        text="lower bound on sigma_min(J), the singularity distance",
        check=checks.non_negative("zeta2"),
        read=checks.number_or_unset,
        write=float,
        request="node",
        node=(
            NodeParam(
                "zeta2",
                "double",
                "lower bound on sigma_min(J) (singularity distance, -)",
                0.0,
                1e3,
            ),
        ),
    )
    time_budget: float = option(
        1.0,
        unit="s",
        text="time budget of the solve (of the whole path)",
        check=checks.check_budget,
        read=checks.number_or_unset,
        write=float,
        request="budget",
        path_default=PATH_TIME_BUDGET,
        node=(
            NodeParam(
                "time_budget",
                "double",
                "default time budget of a solve, from arrival (s)",
                0.001,
                3600.0,
            ),
            NodeParam(
                "path_time_budget",
                "double",
                "default time budget of a ComputeBestPath goal (its time_budget 0), from "
                "acceptance (s)",
                0.01,
                3600.0,
                PATH,
            ),
        ),
    )
    collision: bool = option(
        True,
        unit="-",
        text="check self-collision and obstacles",
        check=checks.check_switch,
        read=checks.unless_none,
        write=bool,
        request="switch",
        node=(
            NodeParam(
                "collision",
                "bool",
                "check self-collision and obstacles (the cell's and the request's) whenever the "
                "model has <collision> geometry; a request's collision field may override it",
            ),
        ),
    )
    collision_margin: float = option(
        0.01,
        unit="m",
        text="smallest signed distance every checked pair keeps",
        check=checks.check_margin,
        read=checks.number_or_unset,
        write=float,
        request="margin",
        node=(
            NodeParam(
                "collision_margin",
                "double",
                "smallest signed distance (m) every checked pair keeps; a request's "
                "collision_margin >= 0 overrides it",
                0.0,
                1.0,
            ),
        ),
    )
    obstacles: Tuple[Any, ...] = option(
        (),
        unit="m",
        text="the cell: collision.Obstacle objects",
        check=checks.check_obstacles,
        read=checks.read_obstacles,
        write=lambda v: [ob.to_dict() for ob in v] if v else OMIT,
        request="obstacles",
    )
    arm_angle_limits: Optional[Tuple[float, float]] = option(
        None,
        unit="rad",
        text="bounds (min, max) on the elbow swivel angle (constraints/arm_angle.py)",
        check=checks.check_arm_angle,
        read=checks.list_or_unset(2),
        write=checks.write_list_or_omit,
        request="limits",
        node=(
            NodeParam(
                "arm_angle_limits",
                "double_array",
                "bounds [min, max] (rad, -pi <= min < max <= pi) on the elbow's swivel angle of "
                "a shoulder-elbow-wrist arm; empty = none; a request's arm_angle_limits "
                "overrides it",
                -math.pi - rules.ARM_ANGLE_SLACK,  # rules.arm_angle_range: every front end's
                math.pi + rules.ARM_ANGLE_SLACK,
                default=[],
            ),
        ),
    )
    joint_weights: Optional[Vector] = option(
        None,
        unit="-",
        text="lambda_i >= 0 per free joint in model order (None: all 1)",
        check=checks.check_weights,
        read=checks.list_or_unset(None),
        write=checks.write_list_or_omit,
        request="weights",
    )
    max_alternatives: int = option(
        0,
        unit="-",
        text="distinct other local optima to return (0..16)",
        check=checks.check_count,
        read=checks.unless_none,
        write=lambda v: int(v) if v else OMIT,
        request="count",
        path=False,
    )

    def __post_init__(self) -> None:
        for opt in OPTIONS:
            setattr(self, opt.name, opt.check(getattr(self, opt.name)))


def _declared() -> Tuple[Option, ...]:
    out = []
    for f in fields(TaskOptions):
        out.append(f.metadata["option"]._replace(name=f.name))
    return tuple(out)


OPTIONS: Tuple[Option, ...] = _declared()  # every option, in declaration order
NAMES: Tuple[str, ...] = tuple(o.name for o in OPTIONS)
BY_NAME: Dict[str, Option] = {o.name: o for o in OPTIONS}


def scoped(scope: str) -> Tuple[Option, ...]:
    """Returns the options of ``scope`` (``task``: all; ``path``: those a path has)."""
    return tuple(o for o in OPTIONS if scope == TASK or o.path)


def default(name: str, scope: str = TASK) -> Any:
    """Returns the default of option ``name`` in ``scope`` (a path's may differ: time_budget)."""
    opt = BY_NAME[name]
    if scope == PATH and opt.path_default is not None:
        return opt.path_default
    f: Field[Any] = TaskOptions.__dataclass_fields__[name]
    return f.default if f.default is not MISSING else None


def make(scope: str = TASK, **given: Any) -> TaskOptions:
    """Returns the ``TaskOptions`` of ``given`` (option names), the others at their defaults in
    ``scope``; InvalidTask for an option ``scope`` does not have."""
    extra = [k for k in given if k not in BY_NAME or (scope == PATH and not BY_NAME[k].path)]
    if extra:
        raise InvalidTask(f"{extra[0]!r} is not an option of a {scope}")
    return TaskOptions(
        **{o.name: given.get(o.name, default(o.name, scope)) for o in scoped(scope)}
    )


def values(opts: TaskOptions, scope: str = TASK) -> Dict[str, Any]:
    """Returns the option values of ``opts`` (a TaskOptions, a LoadTask) in ``scope``, by
    name: the keyword arguments of another TaskOptions or LoadTask."""
    return {o.name: getattr(opts, o.name) for o in scoped(scope)}


def split(kw: Dict[str, Any]) -> Tuple[Dict[str, Any], Dict[str, Any]]:
    """Returns (the option entries of ``kw``, the others)."""
    own = {k: v for k, v in kw.items() if k in BY_NAME}
    return own, {k: v for k, v in kw.items() if k not in BY_NAME}


def read_file(d: Dict[str, Any], scope: str) -> Dict[str, Any]:
    """Returns the constructor arguments of the options a task or path file ``d`` gives (the key
    is the option's name; ``Option.read`` converts it, InvalidTask naming the key)."""
    kw: Dict[str, Any] = {}
    for opt in scoped(scope):
        if opt.name in d:
            v = opt.read(d[opt.name], opt.name)
            if v is not UNSET:
                kw[opt.name] = v
    return kw


def write_file(opts: TaskOptions, scope: str) -> Dict[str, Any]:
    """Returns the file entries of every option of ``opts`` in ``scope`` (``read_file`` reads
    them back to the same values), in declaration order; an option at its empty default may be
    left out (``Option.write``)."""
    out: Dict[str, Any] = {}
    for opt in scoped(scope):
        v = opt.write(getattr(opts, opt.name))
        if v is not OMIT:
            out[opt.name] = v
    return out


def file_keys(scope: str) -> Tuple[str, ...]:
    """Returns the file keys of the options of ``scope`` (their names)."""
    return tuple(o.name for o in scoped(scope))


def node_parameters() -> Tuple[Tuple[Option, NodeParam], ...]:
    """Returns every (option, node parameter) pair, in declaration order."""
    return tuple((o, p) for o in OPTIONS for p in o.node)


def parameter_default(opt: Option, param: NodeParam) -> Any:
    """Returns the node parameter's default: its own, else the option's in the parameter's
    scope."""
    return param.default if param.default is not None else default(opt.name, param.scope)
