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
- Studies read their base task as a task file; a sweep's objectives use ``Option.check``.

Adding an option: one field below (type, default, unit, validator, request rule, node
parameter), plus its field in the ``.srv`` / ``.action`` when a request may set it.
"""

import math
from dataclasses import MISSING, Field, dataclass, field, fields
from typing import Any, Callable, Dict, List, NamedTuple, Optional, Tuple

import numpy as np

from . import objectives, rules
from .arrays import Vector
from .exceptions import InvalidTask

TASK, PATH = "task", "path"  # the two scopes: one solve, a whole path
PATH_TIME_BUDGET = 30.0  # s: a path's default time budget (the whole path)
MAX_ALTERNATIVES = 16  # the most alternatives one task may ask for
OMIT = object()  # Option.write: the file leaves the key out (the value is the default)
UNSET = object()  # Option.read: the file leaves the option at its default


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


# --- readers, writers and validators ---------------------------------------------------------


def finite_number(v: Any, where: str) -> float:
    """Returns ``v`` as a float if it is a finite number (not a bool); else InvalidTask naming
    ``where``."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise InvalidTask(f"{where} is {v!r}: must be a finite number")
    return float(v)


def file_list(v: Any, where: str, length: Optional[int] = None, flags: bool = False) -> Any:
    """Returns a file's list of finite numbers (0/1/true/false with ``flags``) named ``where``,
    as a list; None stays None. InvalidTask naming the bad entry."""
    if v is None:
        return None
    if not isinstance(v, (list, tuple)):
        raise InvalidTask(f"{where} must be a list, got {v!r}")
    if length is not None and len(v) != length:
        raise InvalidTask(f"{where} must have {length} values, got {len(v)}: {list(v)}")
    for i, x in enumerate(v):
        if not (flags and isinstance(x, bool)):
            finite_number(x, f"{where}[{i}]")
    return list(v)


def vector(name: str, value: Any, length: Optional[int] = None) -> Vector:
    """Returns ``value`` as a float vector (of ``length`` values when given); InvalidTask naming
    ``name`` for a non-number, a wrong length or a non-finite entry."""
    try:
        arr = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        raise InvalidTask(f"{name} must be a list of numbers, got {value!r}") from None
    if length is not None and arr.size != length:
        raise InvalidTask(f"{name} must have {length} values, got {arr.size}: {arr.tolist()}")
    bad = [i for i, v in enumerate(arr) if not np.isfinite(v)]
    if bad:
        raise InvalidTask(f"{name}[{bad[0]}] is {arr[bad[0]]}: every value must be finite")
    return arr


def _floats(a: Any) -> List[float]:
    return [float(x) for x in np.asarray(a, dtype=float).ravel()]


def _as_is(v: Any, key: str) -> Any:
    return v


def _unless_none(v: Any, key: str) -> Any:
    return UNSET if v is None else v


def _number_or_unset(v: Any, key: str) -> Any:
    return UNSET if v is None else finite_number(v, key)


def _list_or_unset(length: Optional[int]) -> Callable[[Any, str], Any]:
    def read(v: Any, key: str) -> Any:
        got = file_list(v, key, length)
        return UNSET if got is None else got

    return read


def _non_negative(name: str) -> Callable[[Any], float]:
    def check(v: Any) -> float:
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise InvalidTask(f"{name} must be a number, got {v!r}") from None
        if not np.isfinite(v) or v < 0:
            raise InvalidTask(f"{name} is {v}: must be finite and >= 0")
        return v

    return check


def _check_budget(v: Any) -> float:
    v = _non_negative("time_budget")(v)
    if v == 0:
        raise InvalidTask("time_budget is 0: must be > 0 s")
    return v


def objective_names() -> Tuple[str, ...]:
    """Returns the registered objectives' names, read at call time (``objectives.REGISTRY``: an
    objective registered after import is accepted by tasks, files and studies alike)."""
    return tuple(objectives.REGISTRY)


def check_objective(v: Any) -> str:
    """Returns ``v`` if it names a registered objective (``objective_names``); InvalidTask
    otherwise."""
    names = objective_names()
    if not isinstance(v, str) or v not in names:
        echo = repr(rules.cut_text(v)) if isinstance(v, str) else repr(v)
        raise InvalidTask(f"objective {echo} is not one of {list(names)}")
    return v


def _check_weights(v: Any) -> Optional[Vector]:
    if v is None:
        return None
    w = vector("joint_weights", v)
    if np.any(w < 0):
        i = int(np.argmax(w < 0))
        raise InvalidTask(f"joint_weights[{i}] is {w[i]}: weights must be >= 0")
    return w


def _check_switch(v: Any) -> bool:
    if not isinstance(v, (bool, np.bool_)):
        raise InvalidTask(f"collision is {v!r}: must be true or false")
    return bool(v)


def _check_margin(m: Any) -> float:
    if isinstance(m, bool) or not isinstance(m, (int, float, np.floating)):
        raise InvalidTask(f"collision_margin must be a number (m), got {m!r}")
    if not np.isfinite(m) or not 0 <= m <= 1.0:
        raise InvalidTask(f"collision_margin is {m}: must be within [0, 1] m")
    return float(m)


def _check_obstacles(v: Any) -> Tuple[Any, ...]:
    from .collision import MAX_OBSTACLES, Obstacle

    obs = tuple(v or ())
    if len(obs) > MAX_OBSTACLES:
        raise InvalidTask(f"{len(obs)} obstacles: at most {MAX_OBSTACLES}")
    for i, ob in enumerate(obs):
        if not isinstance(ob, Obstacle):
            raise InvalidTask(f"obstacles[{i}] must be an Obstacle, got {ob!r}")
    ids = [ob.id for ob in obs]
    dup = sorted({x for x in ids if ids.count(x) > 1})
    if dup:
        raise InvalidTask(f"obstacle id {dup[0]!r} is used twice: ids must be unique")
    return obs


def _read_obstacles(v: Any, key: str) -> Any:
    from .collision import obstacle_from_dict

    if v is None:
        return UNSET
    if not isinstance(v, (list, tuple)):
        raise InvalidTask(f"obstacles must be a list of mappings, got {v!r}")
    return tuple(obstacle_from_dict(o, i) for i, o in enumerate(v))


def _check_arm_angle(v: Any) -> Optional[Tuple[float, float]]:
    if v is None:
        return None
    lim = vector("arm_angle_limits", v, 2)
    return rules.arm_angle_range(lim[0], lim[1])


def _check_count(v: Any) -> int:
    """``v`` as an int in 0..MAX_ALTERNATIVES (bools and fractions are refused)."""
    most = MAX_ALTERNATIVES
    if isinstance(v, bool) or not isinstance(v, (int, np.integer, float, np.floating)):
        raise InvalidTask(f"max_alternatives must be an integer 0..{most}, got {v!r}")
    if not float(v).is_integer() or not 0 <= v <= most:
        raise InvalidTask(f"max_alternatives is {v!r}: must be an integer 0..{most}")
    return int(v)


def _write_list_or_omit(v: Any) -> Any:
    return OMIT if v is None else _floats(v)


# --- the declaration ---------------------------------------------------------------------------


@dataclass(kw_only=True)
class TaskOptions:
    """The options of one solve (module docstring); every field is validated on construction."""

    objective: str = option(
        "rms",
        unit="-",
        text="the objective: rms | max | force (objectives.REGISTRY)",
        check=check_objective,
        read=_as_is,
        write=str,
        request="text",
        node=(NodeParam("objective", "string", "default objective: rms | max | force"),),
    )
    zeta1: float = option(
        0.05,
        unit="rad | m",
        text="margin to the joint position limits",
        check=_non_negative("zeta1"),
        read=_number_or_unset,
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
        check=_non_negative("zeta2"),
        read=_number_or_unset,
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
        check=_check_budget,
        read=_number_or_unset,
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
        check=_check_switch,
        read=_unless_none,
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
        check=_check_margin,
        read=_number_or_unset,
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
        check=_check_obstacles,
        read=_read_obstacles,
        write=lambda v: [ob.to_dict() for ob in v] if v else OMIT,
        request="obstacles",
    )
    arm_angle_limits: Optional[Tuple[float, float]] = option(
        None,
        unit="rad",
        text="bounds (min, max) on the elbow swivel angle (constraints/arm_angle.py)",
        check=_check_arm_angle,
        read=_list_or_unset(2),
        write=_write_list_or_omit,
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
        check=_check_weights,
        read=_list_or_unset(None),
        write=_write_list_or_omit,
        request="weights",
    )
    max_alternatives: int = option(
        0,
        unit="-",
        text="distinct other local optima to return (0..16)",
        check=_check_count,
        read=_unless_none,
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
