"""The rules of a request's values, each written once: what a service request, a path goal and a
Follow goal of the node may say, checked on plain values (the ROS messages are read into these
by ``ros/conversions.py``; tests and tools call them without DDS).

- Bounds (any peer may send a request): at most ``MAX_NAMES`` entries per array (or the node's
  ``max_joints`` when larger: ``name_limit``), ``MAX_TEXT`` characters per name, frame and
  objective; obstacles: ``MAX_OBSTACLES`` (cell and request together), ids of at most ``MAX_ID``
  characters, frame and touch_links names of at most ``MAX_NAME``, ``MAX_OBSTACLES`` touch_links
  each. Only lengths are looked at, so a huge request costs nothing more than its transport.
- Defaults by rule (``options.py``'s ``request=``): the collision switch (``COLLISION_DEFAULT``,
  ``COLLISION_ON``, ``COLLISION_OFF``: the .srv constants), the margin (negative: the node's;
  within [0, 1] m), the arm-angle limits (none, or [min, max] rad: ``rules.arm_angle_range``;
  [-pi, pi] or wider is no bound), the weights (by name or one per free joint, each >= 0).
- A path goal's budget: at least ``MIN_S_PER_WAYPOINT`` per waypoint.
- Obstacles on the model: frames and touch_links of the model (``check_obstacles``), the pairs
  they add within the model's ``max_collision_pairs`` (``check_pair_count``).

Every refusal is an ``InvalidTask`` naming the field and the value (``echo``: bounded).
"""

import math
from typing import Any, Mapping, Optional, Sequence, Tuple

import numpy as np

from . import rules
from .arrays import Floats
from .collision import MAX_OBSTACLES, Obstacle, meshfiles
from .echo import duplicates, plain, shown
from .exceptions import InvalidTask
from .options import PATH, NodeParam, Option, parameter_default

MAX_NAMES = 256  # entries of any array in a request (joint names, weights, positions)
MAX_TEXT = 256  # characters of a joint or frame name, and of the objective
MAX_ID = 128  # characters of an obstacle id
MAX_NAME = 256  # characters of an obstacle's frame or touch_links name
MAX_TIME_BUDGET = 3600.0  # s: a goal's time budget at most (the path_time_budget range too)
MIN_S_PER_WAYPOINT = 0.002  # s per waypoint: a smaller path budget is refused (it cannot be held)
COLLISION_DEFAULT, COLLISION_ON, COLLISION_OFF = 0, 1, 2  # the .srv constants


def name_limit(values: Mapping[str, Any]) -> int:
    """Returns the entries allowed in a request's name arrays for the node's parameter
    ``values``: ``MAX_NAMES``, or ``max_joints`` when that is larger (a model of 300 joints takes
    requests naming all of them)."""
    return max(MAX_NAMES, int(values.get("max_joints", 0) or 0))


def check_lengths(arrays: Mapping[str, Tuple[int, int]], texts: Mapping[str, str]) -> None:
    """InvalidTask for the first of ``arrays`` ({field: (entries, at most)}) over its bound, then
    the first of ``texts`` ({field: text}) over ``MAX_TEXT`` characters."""
    for name, (n, limit) in arrays.items():
        if n > limit:
            raise InvalidTask(f"{name} has {n} entries: at most {limit}")
    for name, text in texts.items():
        if len(text) > MAX_TEXT:
            raise InvalidTask(f"{name} has {len(text)} characters: at most {MAX_TEXT}")


def check_obstacle_limits(obstacles: Sequence[Any], what: str = "obstacles") -> None:
    """Lengths only: InvalidTask if ``obstacles`` (Obstacle messages: ``id``, ``frame_id``,
    ``touch_links``, ``primitive.dimensions``) or a text or list of one exceeds the bounds."""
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


def finite(name: str, values: Sequence[float]) -> np.ndarray:
    """Returns ``values`` as a float array; InvalidTask naming ``name[i]`` of the first
    non-finite one."""
    arr = np.asarray(list(values), dtype=float)
    for i, v in enumerate(arr):
        if not np.isfinite(v):
            raise InvalidTask(f"{name}[{i}] is {v}: every value must be finite")
    return arr


def no_duplicates(what: str, names: Sequence[str]) -> None:
    """InvalidTask if ``names`` (of field ``what``) names a joint more than once."""
    dup = duplicates(names)
    if dup:
        raise InvalidTask(f"{what} names a joint more than once: {shown(dup)}")


def weights_by_name(
    values: np.ndarray, weight_names: Sequence[str], names: Sequence[str]
) -> np.ndarray:
    """Returns the weight of each of ``names`` (the model's free joints) from ``values``
    (finite), given for ``weight_names``: one each, no duplicates, every one a free joint (a
    joint not named gets 0); with no ``weight_names``, one value per joint in model order."""
    names = list(names)
    if len(weight_names) == 0:
        if len(values) != len(names):
            raise InvalidTask(
                f"joint_weights has {len(values)} values, the model has {len(names)} free "
                f"joints {shown(names)} (or name them in joint_weight_names)"
            )
        return values
    if len(weight_names) != len(values):
        raise InvalidTask(
            f"joint_weight_names has {len(weight_names)} names but "
            f"joint_weights has {len(values)} values"
        )
    no_duplicates("joint_weight_names", weight_names)
    weights = np.zeros(len(names))
    for jn, v in zip(weight_names, values):
        if jn not in names:
            raise InvalidTask(
                f"joint_weight_names: {shown([jn])[1:-1]} is not a free joint of the "
                f"model {shown(names)}"
            )
        weights[names.index(jn)] = v
    return weights


def joint_weights(
    values: Sequence[float],
    weight_names: Sequence[str],
    names: Sequence[str],
    default_weights: Optional[Floats],
) -> Optional[np.ndarray]:
    """Returns the weights of a request or goal (``joint_weights`` ``values`` by
    ``joint_weight_names``), or the node's ``default_weights`` when none are given (None: every
    joint 1); InvalidTask for a bad or negative one."""
    weights = None
    if len(values):
        weights = weights_by_name(finite("joint_weights", values), weight_names, names)
    elif len(weight_names):
        raise InvalidTask("joint_weight_names given without joint_weights")
    elif default_weights is not None and len(default_weights):
        weights = np.asarray(default_weights, dtype=float)
    if weights is not None:
        neg = [(names[i], float(v)) for i, v in enumerate(weights) if v < 0]
        if neg:
            raise InvalidTask(
                f"joint_weights: weight of {neg[0][0]!r} is {neg[0][1]}: weights must be >= 0"
            )
    return weights


def positions_by_name(
    names: Sequence[str], positions: Sequence[float], joint_names: Sequence[str], what: str
) -> np.ndarray:
    """Returns the positions of ``joint_names`` out of a joint state's ``names`` and
    ``positions`` (any order, extra joints ignored); InvalidTask naming the missing joints or a
    bad value."""
    if len(positions) != len(names):
        raise InvalidTask(f"{what}: {len(names)} names but {len(positions)} positions")
    no_duplicates(what, names)
    index = {n: i for i, n in enumerate(names)}
    missing = [n for n in joint_names if n not in index]
    if missing:
        raise InvalidTask(
            f"{what} lacks the model joints {shown(missing)} (it has {shown(names)})"
        )
    q = np.array([positions[index[n]] for n in joint_names], dtype=float)
    for n, v in zip(joint_names, q):
        if not np.isfinite(v):
            raise InvalidTask(f"{what}: position of {n!r} is {v}")
    return q


def node_parameter(opt: Option, scope: str) -> NodeParam:
    """Returns the node parameter that holds ``opt``'s default in ``scope`` (its own for the
    scope, else the task's)."""
    own = [p for p in opt.node if p.scope == scope]
    return (own or list(opt.node))[0]


def node_value(opt: Option, scope: str, values: Mapping[str, Any]) -> Any:
    """Returns the node's value of ``opt`` in ``scope``: its parameter in ``values``, else the
    parameter's default."""
    p = node_parameter(opt, scope)
    return values.get(p.name, parameter_default(opt, p))


def budget(value: float, opt: Option, scope: str, values: Mapping[str, Any]) -> float:
    """Returns the time budget (s) of a request (``scope`` task) or goal (path: at most
    ``MAX_TIME_BUDGET``): ``value``, or the node's parameter for 0 (``rules.time_budget``)."""
    maximum, name = None, "default"  # a request's refusal says "the node's default"
    if scope == PATH:
        maximum, name = MAX_TIME_BUDGET, node_parameter(opt, scope).name
    return rules.time_budget(value, float(node_value(opt, scope, values)), maximum, name)


def switch(value: int, default: bool, name: str) -> bool:
    """Returns the collision switch: ``default`` for COLLISION_DEFAULT, else ON / OFF."""
    if value == COLLISION_DEFAULT:
        return bool(default)
    if value in (COLLISION_ON, COLLISION_OFF):
        return value == COLLISION_ON
    raise InvalidTask(
        f"{name} is {value}: must be COLLISION_DEFAULT ({COLLISION_DEFAULT}), "
        f"COLLISION_ON ({COLLISION_ON}) or COLLISION_OFF ({COLLISION_OFF})"
    )


def margin(value: float, default: float, name: str) -> float:
    """Returns the margin (m): ``default`` for a negative ``value``, else within [0, 1] m."""
    if math.isnan(value):
        raise InvalidTask(f"{name} is nan: give [0, 1] m, or -1 for the node's default")
    if value < 0:
        return float(default)
    if value > 1.0:
        raise InvalidTask(
            f"{name} is {value}: must be within [0, 1] m (negative = the node's {name} parameter)"
        )
    return value


def arm_angle_bounds(values: Sequence[float], what: str) -> Optional[Tuple[float, float]]:
    """Returns None (no bound) or (min, max) rad from ``values`` (empty / 2 numbers); [-pi, pi]
    or wider is no bound, otherwise ``rules.arm_angle_range``. InvalidTask naming ``what``."""
    lim = tuple(float(v) for v in finite(what, values))
    if not lim:
        return None
    if len(lim) != 2:
        raise InvalidTask(
            f"{what} has {len(lim)} values {shown(lim)}: give none or [min, max] (rad)"
        )
    lo, hi = rules.arm_angle_range(*lim, what=what, shown=shown)
    return None if rules.is_whole_circle(lo, hi) else (lo, hi)


def check_obstacle_count(n_own: int, n_cell: int) -> None:
    """InvalidTask if a request's ``n_own`` and the cell's ``n_cell`` obstacles exceed
    ``MAX_OBSTACLES`` together."""
    if n_cell + n_own > MAX_OBSTACLES:
        raise InvalidTask(
            f"{n_own} request obstacles and {n_cell} cell obstacles: at most "
            f"{MAX_OBSTACLES} in all"
        )


def merged_obstacles(own: Sequence[Obstacle], cell: Sequence[Obstacle]) -> Tuple[Obstacle, ...]:
    """Returns the cell's obstacles, then the request's ``own``; InvalidTask if an id of
    ``own`` repeats or is already an id of the cell's."""
    dup = duplicates([ob.id for ob in own])
    if dup:
        raise InvalidTask(f"obstacles: the ids {shown(dup)} are used more than once")
    cell_ids = {ob.id for ob in cell}
    clash = [ob.id for ob in own if ob.id in cell_ids]
    if clash:
        raise InvalidTask(
            f"obstacles: the ids {shown(clash)} are already ids of the cell's obstacles "
            "(parameter cell_obstacles_file): request ids must differ from the cell's"
        )
    return tuple(cell) + tuple(own)


def check_obstacles(model: Any, obstacles: Sequence[Obstacle], what: str = "obstacle") -> None:
    """InvalidTask if an obstacle's frame or one of its touch_links is not a frame or link of
    ``model`` (a RobotModel)."""
    names = [f.name for f in model.pin_model.frames if f.name != "universe"]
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


def check_pair_count(model: Any, n_obstacles: int, what: str = "obstacles") -> None:
    """InvalidTask if the self pairs and the robot geometries x ``n_obstacles`` obstacles (an
    upper bound of the obstacle pairs: touch_links are not taken off) exceed the model's
    ``max_collision_pairs`` (its ``mesh_limits.max_pairs``); ``model`` a RobotModel."""
    if not n_obstacles:
        return
    cm = model.collision_model()
    if cm is None:
        return
    bound = (getattr(model, "mesh_limits", None) or meshfiles.DEFAULT).max_pairs
    n = len(cm.self_pairs) + cm.geom.ngeoms * n_obstacles
    if n > bound:
        raise InvalidTask(
            f"{n_obstacles} {what} give {n} collision pairs to check ({len(cm.self_pairs)} self "
            f"pairs + {cm.geom.ngeoms} robot geometries x {n_obstacles} obstacles): more than "
            f"max_collision_pairs {bound}"
        )


def check_path_budget(budget: float, n: int, elapsed: Optional[float] = None) -> None:
    """Refuse (InvalidTask) a path budget (s) below ``MIN_S_PER_WAYPOINT`` per waypoint: the
    goal's conversion, the result and the log record alone take ~0.75 ms per waypoint
    (docs/path.md "Time budget"), so such a budget could not be held. ``elapsed`` (s since
    acceptance) is said in the refusal, so that the node's share of the time to the answer is
    told apart from rclpy's (de)serialisation and DDS."""
    need = n * MIN_S_PER_WAYPOINT
    if budget < need:
        when = f"; refused {elapsed:.4f} s after acceptance" if elapsed is not None else ""
        raise InvalidTask(
            f"time_budget {budget:g} s is too short for {n} waypoints: a path goal needs at "
            f"least {MIN_S_PER_WAYPOINT * 1000:g} ms per waypoint ({need:g} s){when}"
        )
