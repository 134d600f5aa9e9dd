"""The task: which TCP pose to hold, which of its components are fixed, and what the tool exerts.

Conventions (the one place they are written; docs/solver.md repeats them):

- Base frame: the model's base frame (URDF root unless the model says otherwise). Every vector of
  a task is in base-frame axes.
- Pose: ``position`` (m) and ``orientation`` (unit quaternion x, y, z, w) of the TCP frame in the
  base frame.
- Task error: e(q) = [p(q) - p*, log3(R(q) R*^T)] (m, rad), base axes.
- Mask Psi = diag(fixed_axes) over (x, y, z, rx, ry, rz): 1 = held (|e_k| <= 1e-6), 0 = free.
  A free component k with ``axis_tolerance[k] > 0`` is bounded, |e_k| <= axis_tolerance[k].
- Wrench w = [Fx, Fy, Fz, Mx, My, Mz] (N, N m): what the tool exerts on its environment, base
  axes, about the TCP origin.
- Joint weights lambda_i >= 0 in the model order of the free joints (default all 1).
- Collision (``loadopt_ros.collision``): with ``collision`` true (default) and a model with
  collision geometry, every active pair (self pairs, robot vs each of ``obstacles``) keeps a
  signed distance >= ``collision_margin`` (m, default 0.01).
- Arm angle (``constraints/arm_angle.py``): optional ``arm_angle_limits`` (min, max) rad on the
  elbow swivel angle of a shoulder-elbow-wrist arm, at least ``MIN_ARM_ANGLE_WIDTH`` wide (the
  range rule of every front end: ``loadopt_ros/rules.py``). A narrower band is almost never met
  by an IK seed: on examples/yumi_push.yaml 0.05 rad around the free optimum's angle gave
  UNREACHABLE, 0.2 rad SUCCESS at three centres.
- Axes, unit quaternion, zeta1 range, time budget: the rules in ``loadopt_ros/rules.py``.
"""

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Optional, Sequence, Tuple

import numpy as np

from . import objectives, rules
from .arrays import Mask, Vector
from .exceptions import InvalidTask
from .rules import AXES, MIN_ARM_ANGLE_WIDTH  # noqa: F401  (MIN_ARM_ANGLE_WIDTH: re-exported)

if TYPE_CHECKING:
    from .collision import Obstacle

OBJECTIVES = objectives.NAMES  # the registered objectives (objectives.REGISTRY)
MAX_ALTERNATIVES = 16  # the most alternatives one task may ask for


def _vector(name: str, value: Any, length: Optional[int] = None) -> Vector:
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


def _count(name: str, value: Any, most: int = MAX_ALTERNATIVES) -> int:
    """``value`` as an int in 0..most (bools and fractions are refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer, float, np.floating)):
        raise InvalidTask(f"{name} must be an integer 0..{most}, got {value!r}")
    if not float(value).is_integer() or not 0 <= value <= most:
        raise InvalidTask(f"{name} is {value!r}: must be an integer 0..{most}")
    return int(value)


@dataclass
class LoadTask:
    """One load-minimisation request, independent of ROS. ``validate(n)`` checks it against a
    model."""

    position: Vector  # TCP position, base axes (3; m)
    orientation: Vector  # TCP orientation, unit quaternion (x, y, z, w)
    wrench: Vector  # w = [F; M] the tool exerts (6; N, N m), base axes
    fixed_axes: Mask = field(default_factory=lambda: np.ones(6, dtype=bool))
    axis_tolerance: Vector = field(default_factory=lambda: np.zeros(6))  # (6; m | rad)
    joint_weights: Optional[Vector] = None
    objective: str = "rms"
    q_init: Optional[Vector] = None  # (n; rad | m)
    zeta1: float = 0.05
    zeta2: float = 0.0
    time_budget: float = 1.0
    collision: bool = True
    collision_margin: float = 0.01
    obstacles: Tuple["Obstacle", ...] = ()
    arm_angle_limits: Optional[Tuple[float, float]] = None
    max_alternatives: int = 0  # distinct other local optima to return (0..MAX_ALTERNATIVES)

    def __post_init__(self) -> None:
        self.position = _vector("pose.position", self.position, 3)
        self.orientation = _vector("pose.orientation", self.orientation, 4)
        norm = rules.quaternion_norm(self.orientation)
        if norm < 1e-9:
            raise InvalidTask(f"pose.orientation {self.orientation.tolist()} is a zero quaternion")
        if not rules.is_unit_norm(norm):
            raise InvalidTask(
                f"pose.orientation {self.orientation.tolist()} is not normalised (norm {norm:.6g})"
            )
        if abs(norm - 1.0) > 1e-12:
            # normalise only what is not already unit: re-normalising a unit quaternion changes its
            # last bits, and a log replay must see the very task the node solved
            self.orientation = self.orientation / norm
        self.wrench = _vector("wrench", self.wrench, 6)
        fixed = np.asarray(self.fixed_axes).ravel()
        if fixed.size != 6:
            raise InvalidTask(f"fixed_axes must have 6 values (x y z rx ry rz), got {fixed.size}")
        for i, flag in enumerate(fixed.tolist()):  # plain Python values for the message
            if flag not in (0, 1, True, False):
                raise InvalidTask(
                    f"fixed_axes[{i}] ({AXES[i]}) is {flag!r}: must be 0/1 or true/false"
                )
        self.fixed_axes = fixed.astype(bool)
        if not self.fixed_axes.any():
            raise InvalidTask(
                "fixed_axes holds no component (all six free): fix at least one of x y z rx ry rz"
            )
        self.axis_tolerance = _vector("axis_tolerance", self.axis_tolerance, 6)
        if np.any(self.axis_tolerance < 0):
            i = int(np.argmax(self.axis_tolerance < 0))
            raise InvalidTask(
                f"axis_tolerance[{i}] ({AXES[i]}) is {self.axis_tolerance[i]}: must be >= 0"
            )
        if self.joint_weights is not None:
            self.joint_weights = _vector("joint_weights", self.joint_weights)
            if np.any(self.joint_weights < 0):
                i = int(np.argmax(self.joint_weights < 0))
                raise InvalidTask(
                    f"joint_weights[{i}] is {self.joint_weights[i]}: weights must be >= 0"
                )
        if self.objective not in OBJECTIVES:
            raise InvalidTask(f"objective {self.objective!r} is not one of {list(OBJECTIVES)}")
        if self.q_init is not None:
            self.q_init = _vector("q_init", self.q_init)
        for name in ("zeta1", "zeta2", "time_budget"):
            v = getattr(self, name)
            try:
                v = float(v)
            except (TypeError, ValueError):
                raise InvalidTask(f"{name} must be a number, got {v!r}") from None
            if not np.isfinite(v) or v < 0:
                raise InvalidTask(f"{name} is {v}: must be finite and >= 0")
            setattr(self, name, v)
        if self.time_budget == 0:
            raise InvalidTask("time_budget is 0: must be > 0 s")
        self.max_alternatives = _count("max_alternatives", self.max_alternatives)
        self._check_geometry()

    def _check_geometry(self) -> None:
        """collision, collision_margin, obstacles, arm_angle_limits (see the module docstring)."""
        from .collision import MAX_OBSTACLES, Obstacle

        if not isinstance(self.collision, (bool, np.bool_)):
            raise InvalidTask(f"collision is {self.collision!r}: must be true or false")
        self.collision = bool(self.collision)
        m = self.collision_margin
        if isinstance(m, bool) or not isinstance(m, (int, float, np.floating)):
            raise InvalidTask(f"collision_margin must be a number (m), got {m!r}")
        if not np.isfinite(m) or not 0 <= m <= 1.0:
            raise InvalidTask(f"collision_margin is {m}: must be within [0, 1] m")
        self.collision_margin = float(m)
        obs = tuple(self.obstacles or ())
        if len(obs) > MAX_OBSTACLES:
            raise InvalidTask(f"{len(obs)} obstacles: at most {MAX_OBSTACLES}")
        for i, ob in enumerate(obs):
            if not isinstance(ob, Obstacle):
                raise InvalidTask(f"obstacles[{i}] must be an Obstacle, got {ob!r}")
        ids = [ob.id for ob in obs]
        dup = sorted({x for x in ids if ids.count(x) > 1})
        if dup:
            raise InvalidTask(f"obstacle id {dup[0]!r} is used twice: ids must be unique")
        self.obstacles = obs
        if self.arm_angle_limits is not None:
            lim = _vector("arm_angle_limits", self.arm_angle_limits, 2)
            self.arm_angle_limits = rules.arm_angle_range(lim[0], lim[1])

    def validate(self, joint_names: Sequence[str]) -> None:
        """Returns None; raises InvalidTask unless the lengths that depend on the model (weights,
        q_init) match its free joints."""
        n = len(joint_names)
        if self.joint_weights is not None and self.joint_weights.size != n:
            raise InvalidTask(
                f"joint_weights has {self.joint_weights.size} values, the model has {n} free "
                "joints "
                f"{list(joint_names)}"
            )
        if self.q_init is not None and self.q_init.size != n:
            raise InvalidTask(
                f"q_init has {self.q_init.size} values, the model has {n} free joints "
                f"{list(joint_names)}"
            )

    def weights(self, n: int) -> Vector:
        """Returns the joint weights lambda (n; dimensionless): ``joint_weights`` or ones."""
        return np.ones(n) if self.joint_weights is None else self.joint_weights
