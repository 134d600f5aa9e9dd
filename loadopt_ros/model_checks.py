"""The checks of a robot model against the node's parameter values before it serves (the node
runs them when the model or the parameter changes; tests and tools call them without DDS), so
that a value that would fail every later request is refused where it is set:

- the gravity loads are finite (``check_finite_loads``: e.g. payload_mass 1e308);
- ``zeta1`` leaves every joint a position range (``check_zeta1``);
- ``arm_angle_limits`` needs a shoulder-elbow-wrist structure (``check_arm_angle``);
- with collision on, some sampled configuration keeps every checked pair at least
  ``collision_margin`` apart (``check_some_admissible``, ``collision.always``).

Refusals name the value and the joints or pair (``LoadoptError``, ``InvalidTask``).
"""

from typing import Any, List, Mapping, Optional

import numpy as np

from . import options, rules
from .collision.always import SAMPLES, always_closer
from .constraints.arm_angle import STRUCTURES, find_structure
from .echo import plain, shown
from .exceptions import InvalidTask, LoadoptError
from .model import RobotModel
from .statics import joint_loads


def _node_default(name: str) -> Any:
    """The default of the node parameter ``name`` of a task option (``options.py``)."""
    return next(
        options.parameter_default(o, p) for o, p in options.node_parameters() if p.name == name
    )


def check_finite_loads(model: RobotModel) -> None:
    """Refuse a model whose gravity loads are not finite at the neutral configuration and at 25,
    50 and 75 % of every joint range (e.g. payload_mass 1e308)."""
    configs = [model.neutral()]
    for frac in (0.25, 0.5, 0.75):
        q = model.lower + frac * (model.upper - model.lower)
        configs.append(np.where(np.isfinite(q), q, frac))
    for q in configs:
        tau = joint_loads(model, q, np.zeros(6))
        if not np.all(np.isfinite(tau)):
            raise LoadoptError(
                f"the joint loads are not finite (G(q) = {shown(tau.tolist())} at q = "
                f"{shown(q.tolist())}): check payload_mass {model.payload_mass} and payload_com"
            )


def check_zeta1(model: RobotModel, zeta1: float) -> None:
    """Refuse a zeta1 that leaves a joint no admissible range (``rules.joints_without_range``:
    upper - lower <= 2 zeta1); LoadoptError naming the joints and their range (rad | m)."""
    span = model.upper - model.lower
    bad = [
        f"{model.joint_names[i]} ({span[i]:.4g})"
        for i in rules.joints_without_range(model.lower, model.upper, zeta1)
    ]
    if bad:
        raise LoadoptError(
            f"zeta1 {zeta1} leaves no position range on the joints {shown(bad)} "
            "(their range, rad | m, must exceed 2 zeta1)"
        )


def check_some_admissible(model: RobotModel, values: Mapping[str, Any], cell: tuple) -> None:
    """LoadoptError if, with collision on, a checked pair (self, or against the cell's
    obstacles) is closer than ``collision_margin`` in every sampled configuration
    (``collision.always``): every later request would fail. Names the pair and the way out."""
    if not values.get("collision", True):
        return
    margin = float(values.get("collision_margin", _node_default("collision_margin")))
    pair = always_closer(model, margin, cell)
    if pair is None:
        return
    a, b = (plain(x) for x in pair)
    is_obstacle = b in {ob.id for ob in cell}
    way_out = (
        f"add {a!r} to the touch_links of obstacle {b!r} (cell_obstacles_file) or move it"
        if is_obstacle
        else "disable the pair in the SRDF (robot_description_semantic, disable_collisions) if "
        "the links may touch"
    )
    raise LoadoptError(
        f"{a!r} and {b!r} are closer than collision_margin {margin:g} m in all {SAMPLES} sampled "
        f"configurations within the joint limits, so every request would fail: {way_out}, or "
        "lower collision_margin"
    )


def check_arm_angle(model: RobotModel, limits: Optional[List[float]]) -> None:
    """InvalidTask if ``limits`` (the arm_angle_limits parameter) is not empty and the model has
    no known shoulder-elbow-wrist structure among its free joints."""
    if not limits:
        return
    if find_structure(model.joint_names) is None:
        raise InvalidTask(
            f"arm_angle_limits {shown(limits)}: the robot has no shoulder-elbow-wrist structure "
            f"among its free joints (known: {[list(s) for s in STRUCTURES]}); leave it empty"
        )
