"""The task options of a request or goal message, and back: every option of
``loadopt_ros/options.py`` by its declared ``request`` rule, and the Obstacle message.

A ComputeBestConfiguration request (and a Follow goal's options, which go through one) and a
ComputeBestPath goal carry an option in the field of the option's name; how that field says
"the node's default" is the option's rule (the checks: ``loadopt_ros/request_rules.py``):

- ``node``: no field; the node parameter (zeta1, zeta2).
- ``text``: an empty (or blank) string (objective).
- ``budget``: 0 (time_budget; a goal's at most ``MAX_TIME_BUDGET`` s). Path goals default to
  the node's ``path_time_budget``.
- ``switch``: COLLISION_DEFAULT (ON, OFF set it).
- ``margin``: a negative value; above 1 m is refused.
- ``limits``: an empty array; [-pi, pi] or wider means no bound (arm_angle_limits).
- ``obstacles``: the request's come after the cell's (parameter cell_obstacles_file).
- ``weights``: empty joint_weights (by name with joint_weight_names): the node's
  default_joint_weights for the model, else all 1. They need the model's joint names: a
  request read at arrival leaves them to ``loadopt_ros/request.py`` (``DEFERRED``).
- ``count``: the value itself, 0 = none (max_alternatives; its bound is checked with the
  request's lengths).

The Obstacle message (``srv_defs/msg/Obstacle.msg``) against the task file's obstacle
(``loadopt_ros.collision.Obstacle``, docs/collision.md):

- ``primitive.type`` BOX (dimensions x, y, z: full side lengths, m), SPHERE (radius) and
  CYLINDER (``[height, radius]`` in shape_msgs' order; the task file's cylinder is ``[r, h]``);
  CONE and PRISM are refused; type 0 is a plane, given by ``plane.coef``.
- The message's plane ``a x + b y + c z + d = 0`` with the solid ``a x + b y + c z + d <= 0``
  is the task file's ``[nx, ny, nz, d'] = [a, b, c, -d]`` (solid ``n . x <= d'``). The task
  file's ``[]`` (the pose's x-y plane, solid below) goes out as ``coef = [0, 0, 1, 0]``.
- An all-zero quaternion is the identity; any other must be a unit quaternion
  (``rules.is_unit_norm``).
- ``frame_id`` empty = the model's base frame (a leading "/" is dropped). Bounds:
  ``request_rules.check_obstacle_limits``; frames and touch_links against the model:
  ``request_rules.check_obstacles``.

``from_request`` gives the LoadTask keyword arguments of every option (InvalidTask naming the
field), ``to_request`` writes options into a request or goal (the inverse, for clients and
tests).
"""

import math
from typing import Any, Callable, Dict, NamedTuple, Optional, Protocol, Sequence, Tuple

import numpy as np

from .. import options, request_rules, rules
from ..arrays import Floats
from ..collision import Obstacle
from ..echo import plain, shown
from ..exceptions import InvalidTask
from ..options import TASK, Option
from ..request_rules import (  # noqa: F401  (the .srv constants, re-exported)
    COLLISION_DEFAULT,
    COLLISION_OFF,
    COLLISION_ON,
    MAX_TIME_BUDGET,
)
from .model_source import ServingModel

DEFERRED = tuple(o.name for o in options.OPTIONS if o.request == "weights")
# shape_msgs/SolidPrimitive
BOX, SPHERE, CYLINDER, CONE, PRISM = 1, 2, 3, 4, 5
_TYPE_NAMES = {BOX: "BOX", SPHERE: "SPHERE", CYLINDER: "CYLINDER", CONE: "CONE", PRISM: "PRISM"}
_SHAPE_OF_TYPE = {BOX: "box", SPHERE: "sphere", CYLINDER: "cylinder"}
_DIM_TEXT = {BOX: "[x, y, z]", SPHERE: "[radius]", CYLINDER: "[height, radius]"}
_DIM_COUNT = {BOX: 3, SPHERE: 1, CYLINDER: 2}


class Defaults(NamedTuple):
    """What a request's options default to: the node's parameter ``values``, the ``scope``
    (``task`` for the service and Follow, ``path`` for ComputeBestPath), the model's free joint
    ``names``, the node's ``default_weights`` for the model (None: all 1) and the cell's
    obstacles."""

    values: Dict[str, Any]
    scope: str = TASK
    names: Sequence[str] = ()
    default_weights: Optional[Floats] = None
    cell: Sequence[Obstacle] = ()


class ServingView(Protocol):
    """What a request's conversion reads of a ``serving.ServingState`` (not imported: serving
    imports, through node_log and solving, the modules that convert a request): the model, the
    parameter values and the cell's obstacles."""

    @property
    def serving(self) -> Optional[ServingModel]: ...

    @property
    def values(self) -> Dict[str, Any]: ...

    @property
    def cell(self) -> Tuple[Obstacle, ...]: ...


parameter = request_rules.node_parameter


def _node_value(opt: Option, d: Defaults) -> Any:
    return request_rules.node_value(opt, d.scope, d.values)


def _node(opt: Option, msg: Any, d: Defaults) -> Any:
    return float(_node_value(opt, d))


def _text(opt: Option, msg: Any, d: Defaults) -> Any:
    return getattr(msg, opt.name).strip() or str(_node_value(opt, d))


def _budget(opt: Option, msg: Any, d: Defaults) -> Any:
    return request_rules.budget(getattr(msg, opt.name), opt, d.scope, d.values)


def _switch(opt: Option, msg: Any, d: Defaults) -> Any:
    return request_rules.switch(int(getattr(msg, opt.name)), _node_value(opt, d), opt.name)


def _margin(opt: Option, msg: Any, d: Defaults) -> Any:
    return request_rules.margin(float(getattr(msg, opt.name)), _node_value(opt, d), opt.name)


def _limits(opt: Option, msg: Any, d: Defaults) -> Any:
    given = getattr(msg, opt.name)
    values = given if len(given) else (_node_value(opt, d) or [])
    return request_rules.arm_angle_bounds(values, opt.name)


def _obstacles(opt: Option, msg: Any, d: Defaults) -> Any:
    own_msgs, cell_obs = getattr(msg, opt.name), tuple(d.cell)
    request_rules.check_obstacle_limits(own_msgs)
    request_rules.check_obstacle_count(len(own_msgs), len(cell_obs))
    own = tuple(obstacle_from_msg(o, i) for i, o in enumerate(own_msgs))
    return request_rules.merged_obstacles(own, cell_obs)


def _weights(opt: Option, msg: Any, d: Defaults) -> Any:
    given = (msg.joint_weights, msg.joint_weight_names)
    return request_rules.joint_weights(*given, list(d.names), d.default_weights)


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
    skip: Sequence[str] = (),
) -> Dict[str, Any]:
    """Returns the LoadTask keyword arguments of the options of ``defaults.scope`` in request or
    goal ``msg`` (each by its rule; ``only``: these names alone; ``skip``: not these; ``given``:
    values already resolved, taken as they are). Raises InvalidTask naming the field."""
    out: Dict[str, Any] = {}
    for opt in options.scoped(defaults.scope):
        if (only is not None and opt.name not in only) or opt.name in skip:
            continue
        if given is not None and opt.name in given:
            out[opt.name] = given[opt.name]
        else:
            out[opt.name] = RULES[opt.request](opt, msg, defaults)
    return out


def request_geometry(
    msg: Any, values: Dict[str, Any], cell_obstacles: Sequence[Obstacle]
) -> Dict[str, Any]:
    """Returns the LoadTask keyword arguments ``collision``, ``collision_margin``, ``obstacles``
    and ``arm_angle_limits`` of a request or goal ``msg``, the node's parameter ``values`` and
    the cell's obstacles (``from_request`` of ``GEOMETRY``)."""
    return from_request(msg, Defaults(values, cell=cell_obstacles), GEOMETRY)


def _finite(where: str, values: Sequence[float]) -> Tuple[float, ...]:
    return tuple(float(v) for v in request_rules.finite(where, values))


def _plane(msg: Any, where: str, dims: Tuple[float, ...]) -> Tuple[float, ...]:
    if dims:
        raise InvalidTask(
            f"{where}: primitive.type 0 (a plane, given by plane.coef) takes no "
            f"primitive.dimensions, got {shown(dims)}"
        )
    a, b, c, d = _finite(f"{where}: plane.coef", msg.plane.coef)
    if math.sqrt(a * a + b * b + c * c) < 1e-9:
        raise InvalidTask(
            f"{where}: plane.coef {shown([a, b, c, d])} has a zero normal (a, b, c): the "
            "plane a x + b y + c z + d = 0 needs (a, b, c) != 0"
        )
    return (a, b, c, -d)


def _shape(msg: Any, where: str) -> Tuple[str, Tuple[float, ...]]:
    """(shape name, dimensions) of an Obstacle message's primitive in the task file's form: a
    box [x, y, z], a sphere [r], a cylinder (r, h) in m, a plane (a, b, c, -d) from
    ``plane.coef``. Raises InvalidTask naming ``where`` for an unsupported type or bad sizes."""
    kind = int(msg.primitive.type)
    dims = _finite(f"{where}: primitive.dimensions", msg.primitive.dimensions)
    if kind == 0:
        return "plane", _plane(msg, where, dims)
    if kind in (CONE, PRISM):
        raise InvalidTask(
            f"{where}: primitive.type {kind} ({_TYPE_NAMES[kind]}) is not supported: use BOX, "
            "SPHERE, CYLINDER or 0 (a plane)"
        )
    if kind not in _SHAPE_OF_TYPE:
        raise InvalidTask(
            f"{where}: primitive.type {kind} is not a shape_msgs/SolidPrimitive type; use BOX "
            f"({BOX}), SPHERE ({SPHERE}), CYLINDER ({CYLINDER}) or 0 (a plane)"
        )
    n = _DIM_COUNT[kind]
    if len(dims) != n:
        raise InvalidTask(
            f"{where}: a {_TYPE_NAMES[kind]} has {n} primitive.dimensions "
            f"{_DIM_TEXT[kind]} (m), got {len(dims)}: {shown(dims)}"
        )
    if min(dims) <= 0:
        raise InvalidTask(
            f"{where}: {_TYPE_NAMES[kind]} primitive.dimensions {_DIM_TEXT[kind]} = "
            f"{shown(dims)}: every size must be > 0 m"
        )
    return _SHAPE_OF_TYPE[kind], ((dims[1], dims[0]) if kind == CYLINDER else dims)  # (r, h)


def obstacle_from_msg(msg: Any, index: int = 0, what: str = "obstacles") -> Obstacle:
    """The ``collision.Obstacle`` of a ``loadopt_interfaces/Obstacle`` message (``index``: its
    place in the request, for the messages). Raises InvalidTask naming the obstacle and the bad
    value."""
    request_rules.check_obstacle_limits([msg], what)
    where = f"{what}[{index}] {plain(msg.id)!r}"
    if not msg.id:
        raise InvalidTask(f"{what}[{index}].id is empty: every obstacle needs a unique id")
    shape, dimensions = _shape(msg, where)
    p, o = msg.pose.position, msg.pose.orientation
    x, y, z = _finite(f"{where}: pose.position", (p.x, p.y, p.z))
    qx, qy, qz, qw = _finite(f"{where}: pose.orientation", (o.x, o.y, o.z, o.w))
    quat = (qx, qy, qz, qw)
    norm = rules.quaternion_norm(quat)
    if norm == 0.0:
        quat = (0.0, 0.0, 0.0, 1.0)
    elif not rules.is_unit_norm(norm):
        raise InvalidTask(
            f"{where}: pose.orientation {shown(quat)} is not a unit quaternion (norm {norm:.6g}; "
            "all zero = the identity)"
        )
    try:
        return Obstacle(
            id=msg.id,
            shape=shape,
            dimensions=dimensions,
            position=(x, y, z),
            orientation=quat,
            frame=msg.frame_id.lstrip("/"),
            touch_links=tuple(msg.touch_links),
        )
    except InvalidTask as exc:
        raise InvalidTask(f"{what}[{index}]: {exc}") from None


def obstacle_to_msg(ob: Obstacle) -> Any:
    """The ``loadopt_interfaces/Obstacle`` message of ``ob`` (``obstacle_from_msg`` reads it
    back to the same obstacle; a ``[]`` plane comes back as ``(0, 0, 1, 0)``, the same solid)."""
    from loadopt_interfaces.msg import Obstacle as ObstacleMsg

    msg = ObstacleMsg()
    msg.id = ob.id
    msg.frame_id = ob.frame
    if ob.shape == "plane":
        msg.primitive.type = 0
        nx, ny, nz, d = ob.dimensions or (0.0, 0.0, 1.0, 0.0)
        msg.plane.coef = [float(nx), float(ny), float(nz), float(-d)]
    else:
        kind = {v: k for k, v in _SHAPE_OF_TYPE.items()}[ob.shape]
        msg.primitive.type = kind
        dims = ob.dimensions
        if kind == CYLINDER:
            dims = (dims[1], dims[0])  # [height, radius]
        msg.primitive.dimensions = [float(v) for v in dims]
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = (float(v) for v in ob.position)
    o.x, o.y, o.z, o.w = (float(v) for v in ob.orientation)
    msg.touch_links = list(ob.touch_links)
    return msg


def _write(opt: Option, msg: Any, value: Any) -> None:
    """Sets ``msg``'s field of ``opt`` to ``value`` (an option value), by the option's rule."""
    rule = opt.request
    if rule == "switch":
        value = COLLISION_ON if value else COLLISION_OFF
    elif rule == "obstacles":
        value = [obstacle_to_msg(ob) for ob in value]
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
    msg: Any,  # a request or goal (generated message, no type hints)
    opts: options.TaskOptions,
    scope: str = TASK,
    skip: Sequence[str] = (),
    whole_circle: bool = False,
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
