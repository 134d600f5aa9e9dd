"""The task options of a request or goal, and back: every option of ``loadopt_ros/options.py``
by its declared ``request`` rule.

A ComputeBestConfiguration request (and a Follow goal's options, which go through one) and a
ComputeBestPath goal carry an option in the field of the option's name; how that field says
"the node's default" is the option's rule:

- ``node``: no field; the node parameter (zeta1, zeta2).
- ``text``: an empty (or blank) string (objective).
- ``budget``: 0 (time_budget; a goal's at most ``MAX_TIME_BUDGET`` s). Path goals default to
  the node's ``path_time_budget``.
- ``switch``: COLLISION_DEFAULT (ON, OFF set it).
- ``margin``: a negative value; above 1 m is refused.
- ``limits``: an empty array; [-pi, pi] or wider means no bound (arm_angle_limits).
- ``obstacles``: the request's come after the cell's (parameter cell_obstacles_file).
- ``weights``: empty joint_weights (by name with joint_weight_names): the node's
  default_joint_weights for the model, else all 1.
- ``count``: the value itself, 0 = none (max_alternatives; its bound is checked with the
  request's lengths).

``from_request`` gives the LoadTask keyword arguments of every option (InvalidTask naming the
field), ``to_request`` writes options into a request or goal (the inverse, for clients and
tests).
"""

import math
from typing import Any, Callable, Dict, NamedTuple, Optional, Sequence

import numpy as np

from .. import options, rules
from ..exceptions import InvalidTask
from ..options import PATH, TASK, NodeParam, Option
from . import cell
from .text import duplicates, shown

MAX_TIME_BUDGET = 3600.0  # s: a goal's time budget at most (the path_time_budget range too)


class Defaults(NamedTuple):
    """What a request's options default to: the node's parameter ``values``, the ``scope``
    (``task`` for the service and Follow, ``path`` for ComputeBestPath), the model's free joint
    ``names``, the node's ``default_weights`` for the model (None: all 1) and the cell's
    obstacles."""

    values: Dict[str, Any]
    scope: str = TASK
    names: Sequence[str] = ()
    default_weights: Optional[Sequence[float]] = None
    cell: Sequence[Any] = ()


def parameter(opt: Option, scope: str) -> NodeParam:
    """Returns the node parameter that holds ``opt``'s default in ``scope`` (its own for the
    scope, else the task's)."""
    own = [p for p in opt.node if p.scope == scope]
    return (own or list(opt.node))[0]


def _node_value(opt: Option, d: Defaults) -> Any:
    p = parameter(opt, d.scope)
    return d.values.get(p.name, options.parameter_default(opt, p))


def _node(opt: Option, msg: Any, d: Defaults) -> Any:
    return float(_node_value(opt, d))


def _text(opt: Option, msg: Any, d: Defaults) -> Any:
    return getattr(msg, opt.name).strip() or str(_node_value(opt, d))


def _budget(opt: Option, msg: Any, d: Defaults) -> Any:
    maximum, name = None, "default"  # a request's refusal says "the node's default"
    if d.scope == PATH:
        maximum, name = MAX_TIME_BUDGET, parameter(opt, d.scope).name
    return rules.time_budget(getattr(msg, opt.name), float(_node_value(opt, d)), maximum, name)


def _switch(opt: Option, msg: Any, d: Defaults) -> Any:
    value, default = int(getattr(msg, opt.name)), _node_value(opt, d)
    if value == cell.COLLISION_DEFAULT:
        return bool(default)
    if value in (cell.COLLISION_ON, cell.COLLISION_OFF):
        return value == cell.COLLISION_ON
    raise InvalidTask(
        f"{opt.name} is {value}: must be COLLISION_DEFAULT ({cell.COLLISION_DEFAULT}), "
        f"COLLISION_ON ({cell.COLLISION_ON}) or COLLISION_OFF ({cell.COLLISION_OFF})"
    )


def _margin(opt: Option, msg: Any, d: Defaults) -> Any:
    margin = float(getattr(msg, opt.name))
    if math.isnan(margin):
        raise InvalidTask(f"{opt.name} is nan: give [0, 1] m, or -1 for the node's default")
    if margin < 0:
        return float(_node_value(opt, d))
    if margin > 1.0:
        raise InvalidTask(
            f"{opt.name} is {margin}: must be within [0, 1] m (negative = the node's "
            f"{opt.name} parameter)"
        )
    return margin


def _limits(opt: Option, msg: Any, d: Defaults) -> Any:
    given = getattr(msg, opt.name)
    values = given if len(given) else (_node_value(opt, d) or [])
    return cell.arm_angle_bounds(values, opt.name)


def _obstacles(opt: Option, msg: Any, d: Defaults) -> Any:
    own_msgs, cell_obs = getattr(msg, opt.name), tuple(d.cell)
    cell.check_obstacle_limits(own_msgs)
    if len(cell_obs) + len(own_msgs) > cell.MAX_OBSTACLES:
        raise InvalidTask(
            f"{len(own_msgs)} request obstacles and {len(cell_obs)} cell obstacles: at most "
            f"{cell.MAX_OBSTACLES} in all"
        )
    own = tuple(cell.obstacle_from_msg(o, i) for i, o in enumerate(own_msgs))
    dup = duplicates([ob.id for ob in own])
    if dup:
        raise InvalidTask(f"obstacles: the ids {shown(dup)} are used more than once")
    cell_ids = {ob.id for ob in cell_obs}
    clash = [ob.id for ob in own if ob.id in cell_ids]
    if clash:
        raise InvalidTask(
            f"obstacles: the ids {shown(clash)} are already ids of the cell's obstacles "
            "(parameter cell_obstacles_file): request ids must differ from the cell's"
        )
    return cell_obs + own


def _weights(opt: Option, msg: Any, d: Defaults) -> Any:
    from .conversions import joint_weights

    return joint_weights(msg, list(d.names), d.default_weights)


def _count(opt: Option, msg: Any, d: Defaults) -> Any:
    return int(getattr(msg, opt.name))


RULES: Dict[str, Callable[[Option, Any, Defaults], Any]] = {
    "node": _node,
    "text": _text,
    "budget": _budget,
    "switch": _switch,
    "margin": _margin,
    "limits": _limits,
    "obstacles": _obstacles,
    "weights": _weights,
    "count": _count,
}
GEOMETRY = ("collision", "collision_margin", "obstacles", "arm_angle_limits")


def from_request(
    msg: Any,
    defaults: Defaults,
    only: Optional[Sequence[str]] = None,
    given: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]:
    """Returns the LoadTask keyword arguments of the options of ``defaults.scope`` in request or
    goal ``msg`` (each by its rule; ``only``: these names alone; ``given``: values already
    resolved, taken as they are). Raises InvalidTask naming the field."""
    out: Dict[str, Any] = {}
    for opt in options.scoped(defaults.scope):
        if only is not None and opt.name not in only:
            continue
        if given is not None and opt.name in given:
            out[opt.name] = given[opt.name]
        else:
            out[opt.name] = RULES[opt.request](opt, msg, defaults)
    return out


def request_geometry(msg: Any, values: Dict[str, Any], cell_obstacles: Sequence[Any]) -> dict:
    """Returns the LoadTask keyword arguments ``collision``, ``collision_margin``, ``obstacles``
    and ``arm_angle_limits`` of a request or goal ``msg``, the node's parameter ``values`` and
    the cell's obstacles (``from_request`` of ``GEOMETRY``)."""
    return from_request(msg, Defaults(values, cell=cell_obstacles), GEOMETRY)


def _write(opt: Option, msg: Any, value: Any) -> None:
    """Sets ``msg``'s field of ``opt`` to ``value`` (an option value), by the option's rule."""
    rule = opt.request
    if rule == "switch":
        value = cell.COLLISION_ON if value else cell.COLLISION_OFF
    elif rule == "obstacles":
        value = [cell.obstacle_to_msg(ob) for ob in value]
    elif rule == "limits":
        value = [] if value is None else [float(v) for v in value]
    elif rule == "weights":
        value = [] if value is None else [float(v) for v in np.asarray(value).ravel()]
    elif rule == "count":
        value = int(value)
    elif rule in ("budget", "margin"):
        value = float(value)
    setattr(msg, opt.name, value)


def to_request(
    msg: Any, opts: Any, scope: str = TASK, skip: Sequence[str] = (), whole_circle: bool = False
) -> Any:
    """Returns ``msg`` (a request or goal) with the options of ``opts`` (a TaskOptions or
    LoadTask) in their fields, but those of ``skip`` and the node-only ones (zeta1, zeta2: the
    node's parameters apply). ``whole_circle``: no arm-angle bound goes out as [-pi, pi] (so the
    node's own bound does not apply), else as empty (the node's)."""
    for opt in options.scoped(scope):
        if opt.request == "node" or opt.name in skip:
            continue
        value = getattr(opts, opt.name)
        if opt.request == "limits" and value is None and whole_circle:
            value = (-np.pi, np.pi)
        _write(opt, msg, value)
    return msg
