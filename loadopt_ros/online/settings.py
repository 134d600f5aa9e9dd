"""``FollowSettings``: the rate, the step limits and the stream timeouts of a follow session;
``settings_for_goal``: a Follow goal's values (and the node's ``follow_*`` parameters) -> the
settings, each number bounded, the bad field named.

Units: Hz, s, rad | m (per joint, model order of the free joints), rad/s | m/s, rad/s^2 | m/s^2.
"""

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, List, Mapping, Optional, Sequence

import numpy as np

from ..exceptions import InvalidTask

if TYPE_CHECKING:
    from ..model import RobotModel

DEFAULT_RATE_HZ = 100.0
DEFAULT_VELOCITY = 1.0  # rad/s | m/s for a joint whose URDF gives no (or a zero) velocity limit
RAMP_TIME = 0.1  # s: the default acceleration limit takes a joint from rest to its URDF velocity
MAX_RATE_HZ = 1000.0
MAX_VELOCITY_VALUES = 256  # values of a goal's velocity_limits / acceleration_limits


@dataclass
class FollowSettings:
    """How a follow session steps (docs/online.md "Each cycle").

    - ``rate_hz``: cycles per second; the cycle time dt = 1 / rate_hz is also the step's time
      (replay uses it, never the wall clock).
    - ``velocity_limits``: rad/s | m/s per free joint (None: the URDF's ``velocity``, a missing
      or zero one ``DEFAULT_VELOCITY``); a goal's value above the URDF's is lowered to it (a goal
      can only lower the limits); ``velocity_scale`` (0, 1] multiplies them. Every joint's
      command step is within velocity_scale * limit * dt.
    - ``acceleration_limits``: rad/s^2 | m/s^2 per free joint (None: the URDF velocity /
      ``RAMP_TIME``, which is also the upper bound of a given value). Consecutive command steps
      differ by at most limit * dt^2 (limiter.py).
    - ``pose_gain`` (0, 1]: the fraction of the held pose error corrected per cycle.
    - ``damping``: lambda^2 of the damped least squares pose correction (grows near
      singularities, see follower.py); ``step_damping``: the Levenberg term of the load step.
    - ``optimum_step``: rad | m; the load step (before the velocity limit) below which the local
      optimum counts as reached.
    - ``joint_states_timeout``, ``wrench_timeout``: s; older inputs make the cycle hold.
      ``pose_timeout``: s, the same for the pose stream (0: none, a pose sent once is a target
      held for good).
    - ``resync_tolerance``: rad | m; the cycle integrates its own last command (so that a
      controller's lag does not slow the loop) and starts again from the measured joint_states
      when they differ from it by more than this.
    - ``branch_tolerance``: m | rad; after a step the held pose error at the new configuration
      must stay within 2 x the predicted one + this (else the step is halved: the first-order
      model failed, the step could leave the branch).
    - ``sigma_floor``: the smallest sigma_min(J) the load step may move to when the task's zeta2
      is smaller (0: none); the pose correction is never held back by it.
    """

    rate_hz: float = DEFAULT_RATE_HZ
    velocity_limits: Optional[Sequence[float]] = None
    velocity_scale: float = 1.0
    acceleration_limits: Optional[Sequence[float]] = None
    pose_gain: float = 1.0
    damping: float = 1e-6
    step_damping: float = 1e-3
    optimum_step: float = 2e-5
    joint_states_timeout: float = 0.2
    wrench_timeout: float = 0.5
    pose_timeout: float = 0.0
    resync_tolerance: float = 0.05
    branch_tolerance: float = 1e-4
    sigma_floor: float = 0.01

    def __post_init__(self) -> None:
        for name, lo, hi in (
            ("rate_hz", 1.0, MAX_RATE_HZ),
            ("velocity_scale", 1e-6, 1.0),
            ("pose_gain", 1e-6, 1.0),
            ("damping", 0.0, 1.0),
            ("step_damping", 0.0, 1e6),
            ("optimum_step", 0.0, 1.0),
            ("joint_states_timeout", 1e-3, 3600.0),
            ("wrench_timeout", 1e-3, 3600.0),
            ("pose_timeout", 0.0, 3600.0),
            ("resync_tolerance", 1e-6, 10.0),
            ("branch_tolerance", 1e-9, 1.0),
            ("sigma_floor", 0.0, 1.0),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise InvalidTask(f"{name} must be a number, got {v!r}")
            if not np.isfinite(v) or not lo <= v <= hi:
                raise InvalidTask(f"{name} is {v}: must be within [{lo:g}, {hi:g}]")
            setattr(self, name, float(v))

    @property
    def dt(self) -> float:
        """The cycle time (s)."""
        return 1.0 / self.rate_hz

    def joint_velocities(self, model: "RobotModel") -> np.ndarray:
        """Velocity limits (rad/s | m/s, model order): the goal's, each at most the URDF's, times
        ``velocity_scale``; InvalidTask for a wrong count or a non-positive value."""
        urdf = urdf_velocities(model)
        v = _per_joint("velocity_limits", self.velocity_limits, model)
        return (urdf if v is None else np.minimum(v, urdf)) * self.velocity_scale

    def joint_accelerations(self, model: "RobotModel") -> np.ndarray:
        """Acceleration limits (rad/s^2 | m/s^2, model order): the given ones, each at most the
        default urdf velocity / RAMP_TIME (also used where none is given)."""
        top = urdf_velocities(model) / RAMP_TIME
        a = _per_joint("acceleration_limits", self.acceleration_limits, model)
        return top if a is None else np.minimum(a, top)


def _per_joint(
    name: str, values: Optional[Sequence[float]], model: "RobotModel"
) -> Optional[np.ndarray]:
    """values as a model-order array (None when not given); InvalidTask naming a wrong count or
    a value that is not finite and > 0."""
    if values is None or len(values) == 0:
        return None
    v = np.asarray(values, dtype=float).ravel()
    if v.size != model.nq:
        raise InvalidTask(
            f"{name} has {v.size} values, the model has {model.nq} free joints "
            f"{list(model.joint_names)}"
        )
    bad = np.flatnonzero(~np.isfinite(v) | (v <= 0))
    if bad.size:
        i = int(bad[0])
        raise InvalidTask(f"{name}[{i}] ({model.joint_names[i]}) is {v[i]}: must be > 0")
    return v


def urdf_velocities(model: "RobotModel") -> np.ndarray:
    """The URDF's ``<limit velocity=>`` per free joint (rad/s | m/s); ``DEFAULT_VELOCITY`` where it
    is missing or zero."""
    m = model.pin_model
    v = np.array([m.velocityLimit[m.joints[j].idx_v] for j in range(1, m.njoints)], dtype=float)
    return np.where(np.isfinite(v) & (v > 0), v, DEFAULT_VELOCITY)


def goal_number(
    goal: Any, name: str, lo: float, hi: float, zero_means: Optional[float] = None
) -> float:
    """The goal's field ``name`` as a float within [lo, hi] (``zero_means`` replaces 0);
    InvalidTask naming the field for NaN or a value out of range."""
    v = float(getattr(goal, name))
    if v == 0.0 and zero_means is not None:
        return float(zero_means)
    if not np.isfinite(v) or not lo <= v <= hi:
        unset = "" if zero_means is None else ", or 0 for the default"
        raise InvalidTask(f"{name} is {v}: must be within [{lo:g}, {hi:g}]{unset}")
    return v


def _goal_limits(goal: Any, name: str) -> Optional[List[float]]:
    """The goal's per-joint limits ``name`` (None when empty); InvalidTask for more than
    ``MAX_VELOCITY_VALUES`` values."""
    values = list(getattr(goal, name))
    if len(values) > MAX_VELOCITY_VALUES:
        raise InvalidTask(f"{name} has {len(values)} values: at most {MAX_VELOCITY_VALUES}")
    return values or None


def settings_for_goal(goal: Any, values: Mapping[str, Any]) -> FollowSettings:
    """The goal's FollowSettings: every number bounded as docs/online.md says, NaN refused with
    the field named (InvalidTask). ``goal``: a Follow goal (``loadopt_interfaces/action/Follow``)
    or any object with its fields; ``values``: the node's parameter values (``follow_*``), whose
    rate a goal's 0 takes and whose stream timeouts apply."""
    rate = goal_number(goal, "rate_hz", 1.0, MAX_RATE_HZ, values["follow_rate_hz"])
    scale = goal.velocity_scale
    if not np.isfinite(scale) or not 0.0 < scale <= 1.0:
        raise InvalidTask(f"velocity_scale is {scale}: must be within (0, 1]")
    return FollowSettings(
        rate_hz=rate,
        velocity_limits=_goal_limits(goal, "velocity_limits"),
        velocity_scale=float(scale),
        acceleration_limits=_goal_limits(goal, "acceleration_limits"),
        joint_states_timeout=float(values["follow_joint_states_timeout"]),
        wrench_timeout=float(values["follow_wrench_timeout"]),
        pose_timeout=float(values["follow_pose_timeout"]),
    )
