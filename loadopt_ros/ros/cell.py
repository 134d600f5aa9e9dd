"""The cell and the obstacles of requests: ``loadopt_interfaces/Obstacle`` <->
``collision.Obstacle``.

Conventions of the message (``srv_defs/msg/Obstacle.msg``) against the task file's
(``loadopt_ros.collision.Obstacle``, docs/collision.md):

- ``primitive.type`` BOX (dimensions x, y, z: full side lengths, m), SPHERE (radius) and
  CYLINDER (``[height, radius]`` in shape_msgs' order; the task file's cylinder is ``[r, h]``);
  CONE and PRISM are refused; type 0 is a plane, given by ``plane.coef``.
- The message's plane ``a x + b y + c z + d = 0`` with the solid ``a x + b y + c z + d <= 0``
  is the task file's ``[nx, ny, nz, d'] = [a, b, c, -d]`` (solid ``n . x <= d'``). The task
  file's ``[]`` (the pose's x-y plane, solid below) goes out as ``coef = [0, 0, 1, 0]``.
- An all-zero quaternion is the identity; any other must be a unit quaternion
  (``rules.is_unit_norm``).
- ``frame_id`` empty = the model's base frame (a leading "/" is dropped).

Bounds (any DDS peer may send a request): ids of at most ``MAX_ID`` characters, frame and link
names of at most ``MAX_NAME``, at most ``MAX_OBSTACLES`` obstacles (cell and request together)
and ``MAX_OBSTACLES`` touch_links per obstacle. Frames and touch_links are checked against the
model by ``check_obstacles`` (the solver checks them again when it builds the pairs).
"""

import math
from typing import Sequence, Tuple

from .. import rules
from ..collision import MAX_OBSTACLES, Obstacle
from ..collision.cellfile import CELL_KEYS, cell_file_refusal, read_cell_file  # noqa: F401
from ..exceptions import InvalidTask
from .text import plain, shown

MAX_ID = 128  # characters of an obstacle id
MAX_NAME = 256  # characters of a frame or touch_links name
COLLISION_DEFAULT, COLLISION_ON, COLLISION_OFF = 0, 1, 2  # the .srv constants
# shape_msgs/SolidPrimitive
BOX, SPHERE, CYLINDER, CONE, PRISM = 1, 2, 3, 4, 5
_TYPE_NAMES = {BOX: "BOX", SPHERE: "SPHERE", CYLINDER: "CYLINDER", CONE: "CONE", PRISM: "PRISM"}
_SHAPE_OF_TYPE = {BOX: "box", SPHERE: "sphere", CYLINDER: "cylinder"}
_DIM_TEXT = {BOX: "[x, y, z]", SPHERE: "[radius]", CYLINDER: "[height, radius]"}
_DIM_COUNT = {BOX: 3, SPHERE: 1, CYLINDER: 2}
QUATERNION_TOLERANCE = rules.QUATERNION_TOLERANCE


def _finite(where: str, values) -> Tuple[float, ...]:
    out = tuple(float(v) for v in values)
    for i, v in enumerate(out):
        if not math.isfinite(v):
            raise InvalidTask(f"{where}[{i}] is {v}: every value must be finite")
    return out


def check_obstacle_limits(obstacles: Sequence, what: str = "obstacles") -> None:
    """Lengths only (before any per-element work): InvalidTask if ``obstacles`` (messages) or an
    id, frame or touch_links list of one exceeds the bounds of the module docstring."""
    if len(obstacles) > MAX_OBSTACLES:
        raise InvalidTask(f"{what} has {len(obstacles)} entries: at most {MAX_OBSTACLES}")
    for i, msg in enumerate(obstacles):
        where = f"{what}[{i}]"
        if len(msg.id) > MAX_ID:
            raise InvalidTask(f"{where}.id has {len(msg.id)} characters: at most {MAX_ID}")
        if len(msg.frame_id) > MAX_NAME:
            raise InvalidTask(
                f"{where}.frame_id has {len(msg.frame_id)} characters: at most {MAX_NAME}"
            )
        if len(msg.touch_links) > MAX_OBSTACLES:
            raise InvalidTask(
                f"{where}.touch_links has {len(msg.touch_links)} entries: at most {MAX_OBSTACLES}"
            )
        for k, link in enumerate(msg.touch_links):
            if len(link) > MAX_NAME:
                raise InvalidTask(
                    f"{where}.touch_links[{k}] has {len(link)} characters: at most {MAX_NAME}"
                )
        if len(msg.primitive.dimensions) > 16:
            raise InvalidTask(
                f"{where}.primitive.dimensions has {len(msg.primitive.dimensions)} values: a "
                "box has 3, a sphere 1, a cylinder 2"
            )


def _shape(msg, where: str):
    """(shape name, dimensions) of an Obstacle message's primitive in the task file's form: a
    box [x, y, z], a sphere [r], a cylinder (r, h) in m, a plane (a, b, c, -d) from
    ``plane.coef``. Raises InvalidTask naming ``where`` for an unsupported type or bad sizes."""
    kind = int(msg.primitive.type)
    dims = _finite(f"{where}: primitive.dimensions", msg.primitive.dimensions)
    if kind == 0:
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
        shape, dimensions = "plane", (a, b, c, -d)
    elif kind in _SHAPE_OF_TYPE:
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
        shape = _SHAPE_OF_TYPE[kind]
        dimensions = (dims[1], dims[0]) if kind == CYLINDER else dims  # (r, h)
    elif kind in (CONE, PRISM):
        raise InvalidTask(
            f"{where}: primitive.type {kind} ({_TYPE_NAMES[kind]}) is not supported: use BOX, "
            "SPHERE, CYLINDER or 0 (a plane)"
        )
    else:
        raise InvalidTask(
            f"{where}: primitive.type {kind} is not a shape_msgs/SolidPrimitive type; use BOX "
            f"({BOX}), SPHERE ({SPHERE}), CYLINDER ({CYLINDER}) or 0 (a plane)"
        )
    return shape, dimensions


def obstacle_from_msg(msg, index: int = 0, what: str = "obstacles") -> Obstacle:
    """The ``collision.Obstacle`` of a ``loadopt_interfaces/Obstacle`` message (``index``: its
    place in the request, for the messages). Raises InvalidTask naming the obstacle and the bad
    value."""
    check_obstacle_limits([msg], what)
    where = f"{what}[{index}] {plain(msg.id)!r}"
    if not msg.id:
        raise InvalidTask(f"{what}[{index}].id is empty: every obstacle needs a unique id")
    shape, dimensions = _shape(msg, where)
    p, o = msg.pose.position, msg.pose.orientation
    position = _finite(f"{where}: pose.position", (p.x, p.y, p.z))
    quat = _finite(f"{where}: pose.orientation", (o.x, o.y, o.z, o.w))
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
            position=position,
            orientation=quat,
            frame=msg.frame_id.lstrip("/"),
            touch_links=tuple(msg.touch_links),
        )
    except InvalidTask as exc:
        raise InvalidTask(f"{what}[{index}]: {exc}") from None


def obstacle_to_msg(ob: Obstacle):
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


def check_obstacles(model, obstacles: Sequence[Obstacle], what: str = "obstacle") -> None:
    """InvalidTask if an obstacle's frame or one of its touch_links is not a frame or link of
    ``model`` (a RobotModel)."""
    m = model.pin_model
    names = [f.name for f in m.frames if f.name != "universe"]
    known = set(names)
    for ob in obstacles:
        frame = ob.frame or model.base_frame
        if frame not in known:
            raise InvalidTask(
                f"{what} {ob.id!r}: frame {plain(frame)!r} is not a frame of the model "
                f"{shown(names)}"
            )
        for link in ob.touch_links:
            if link not in known:
                raise InvalidTask(
                    f"{what} {ob.id!r}: touch_links names {plain(link)!r}, not a link of the "
                    f"model {shown(names)}"
                )


def arm_angle_bounds(values, what: str):
    """None (no bound) or (min, max) rad from ``values`` (empty / 2 numbers); [-pi, pi] or wider
    is no bound, otherwise ``rules.arm_angle_range``. InvalidTask naming ``what`` if bad."""
    lim = _finite(what, values)
    if not lim:
        return None
    if len(lim) != 2:
        raise InvalidTask(
            f"{what} has {len(lim)} values {shown(lim)}: give none or [min, max] (rad)"
        )
    lo, hi = rules.arm_angle_range(*lim, what=what, shown=shown)
    return None if rules.is_whole_circle(lo, hi) else (lo, hi)
