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
from typing import Optional, Sequence

import numpy as np

from . import objectives, rules
from .arrays import Mask, Vector
from .exceptions import InvalidTask
from .options import MAX_ALTERNATIVES, TaskOptions, vector  # noqa: F401  (re-exported)
from .rules import AXES, MIN_ARM_ANGLE_WIDTH  # noqa: F401  (MIN_ARM_ANGLE_WIDTH: re-exported)

OBJECTIVES = objectives.NAMES  # the registered objectives (objectives.REGISTRY)


@dataclass
class LoadTask(TaskOptions):
    """One load-minimisation request, independent of ROS: a pose, its mask and tolerances, the
    wrench and the start, with the options of ``TaskOptions`` (``loadopt_ros/options.py``:
    objective, joint_weights, zeta1, zeta2, time_budget, collision, collision_margin,
    obstacles, arm_angle_limits, max_alternatives; keyword-only). ``validate(names)`` checks it
    against a model."""

    position: Vector  # TCP position, base axes (3; m)
    orientation: Vector  # TCP orientation, unit quaternion (x, y, z, w)
    wrench: Vector  # w = [F; M] the tool exerts (6; N, N m), base axes
    fixed_axes: Mask = field(default_factory=lambda: np.ones(6, dtype=bool))
    axis_tolerance: Vector = field(default_factory=lambda: np.zeros(6))  # (6; m | rad)
    q_init: Optional[Vector] = None  # (n; rad | m)

    def __post_init__(self) -> None:
        self.position = vector("pose.position", self.position, 3)
        self.orientation = vector("pose.orientation", self.orientation, 4)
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
        self.wrench = vector("wrench", self.wrench, 6)
        self._check_mask()
        super().__post_init__()  # the options (options.py validators)
        if self.q_init is not None:
            self.q_init = vector("q_init", self.q_init)

    def _check_mask(self) -> None:
        """fixed_axes (6 flags, at least one held) and axis_tolerance (6 values >= 0)."""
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
        self.axis_tolerance = vector("axis_tolerance", self.axis_tolerance, 6)
        if np.any(self.axis_tolerance < 0):
            i = int(np.argmax(self.axis_tolerance < 0))
            raise InvalidTask(
                f"axis_tolerance[{i}] ({AXES[i]}) is {self.axis_tolerance[i]}: must be >= 0"
            )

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
