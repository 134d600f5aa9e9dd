"""The path task: a sequence of tool poses (waypoints) to hold one after the other.

Conventions are those of one task (``loadopt_ros.task``): poses in the model's base frame (m, unit
quaternion x y z w), mask ``fixed_axes`` over (x, y, z, rx, ry, rz), ``axis_tolerance`` (m | rad)
for bounded free components, wrench [F, M] (N, N m, base axes, about the TCP) that the tool exerts.

A ``Waypoint`` is one pose with its mask, tolerances and (optionally) its own wrench; the
``PathTask`` holds the waypoints and what they share: the ``template`` (a ``TaskOptions``,
``loadopt_ros/options.py``: objective, joint weights, zeta1, zeta2, the time budget of the whole
path, collision, margin, obstacles, arm-angle limits) that every waypoint's ``LoadTask`` gets,
the default wrench, the optional start, the maximum joint step between consecutive waypoints
and the path objective (``sum`` of the waypoints' costs, or ``max``). ``path_task(waypoints,
**kw)`` builds one from option and path keywords together.

``max_joint_step`` (per free joint, rad | m) default: ``default_max_step(model)`` =
``STEP_FRACTION`` (5 %) of each joint's range (upper - lower), and 5 % of a full turn
(0.314 rad) for a joint without finite limits (continuous) or 0.1 m for an unlimited prismatic
joint.
"""

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, List, Optional, Sequence

import numpy as np

from .. import options
from ..arrays import ArrayLike, Vector
from ..exceptions import InvalidTask
from ..options import TaskOptions
from ..task import LoadTask

if TYPE_CHECKING:
    from ..model import RobotModel

PATH_OBJECTIVES = ("sum", "max")
MAX_WAYPOINTS = 5000  # a request bound: memory and time grow linearly with the waypoints
# rad/s^2 | m/s^2: a max_acceleration's range (the node's path_max_acceleration has the same):
# 1e-7 gave a 7,190 s trajectory, 1e-9 a 72,700 s one
ACCELERATION_RANGE = (1e-6, 1e6)
STEP_FRACTION = 0.05  # default max_joint_step: this fraction of each joint's range
UNLIMITED_STEP = {"revolute": 2 * np.pi * STEP_FRACTION, "prismatic": 0.1}  # rad, m


def default_max_step(model: "RobotModel") -> Vector:
    """Returns the default ``max_joint_step`` of ``model`` (rad | m per free joint): STEP_FRACTION
    of each joint's range; joints without a finite range: ``UNLIMITED_STEP`` by joint type."""
    rng = model.upper - model.lower
    kind = ["prismatic" if t == "prismatic" else "revolute" for t in model.joint_types]
    unlimited = np.array([UNLIMITED_STEP[k] for k in kind])
    return np.where(np.isfinite(rng) & (rng > 0), STEP_FRACTION * rng, unlimited)


@dataclass
class Waypoint:
    """One tool pose of the path. ``wrench`` None: the path's wrench."""

    position: np.ndarray
    orientation: np.ndarray
    fixed_axes: np.ndarray = field(default_factory=lambda: np.ones(6, dtype=bool))
    axis_tolerance: np.ndarray = field(default_factory=lambda: np.zeros(6))
    wrench: Optional[np.ndarray] = None


@dataclass
class PathTask:
    """A least-load joint path request, independent of ROS; ``validate(model)`` checks it against
    a model and fills ``max_joint_step`` when it is None. ``template``: the task options every
    waypoint's ``LoadTask`` gets (a ``TaskOptions``; a ``LoadTask`` serves too, its pose unused),
    ``tasks``: those LoadTasks, one per waypoint."""

    waypoints: List[Waypoint]
    # the options every waypoint's task gets (time_budget: s for the whole path)
    template: TaskOptions = field(default_factory=lambda: options.make(options.PATH))
    wrench: Optional[np.ndarray] = None  # N, N m: every waypoint without its own wrench
    q_start: Optional[np.ndarray] = None  # rad | m: the start (seeds, follower baseline)
    connect_start: bool = False  # the first waypoint must be within max_joint_step of q_start
    max_joint_step: Optional[np.ndarray] = None  # rad | m per free joint
    path_objective: str = "sum"
    # timing of the returned trajectory (path/timing.py): acceleration limits (rad/s^2 | m/s^2;
    # None = the defaults by joint type, 1 value = every free joint, or one per free joint) and
    # whether the trajectory lists the free joints only (else every joint, locked ones held)
    max_acceleration: Optional[np.ndarray] = None
    free_joints_only: bool = False
    # the trajectory begins with the timed, checked approach from q_start to waypoint 0
    # (path/approach.py); without q_start it begins at waypoint 0 whatever this says
    approach: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.waypoints, (list, tuple)) or not self.waypoints:
            raise InvalidTask("waypoints must be a non-empty list")
        if len(self.waypoints) > MAX_WAYPOINTS:
            raise InvalidTask(
                f"{len(self.waypoints)} waypoints: at most {MAX_WAYPOINTS} per path (split it)"
            )
        if not isinstance(self.template, TaskOptions):
            raise InvalidTask(
                f"template must be a TaskOptions, got {type(self.template).__name__}"
            )
        for opt in options.OPTIONS:
            if not opt.path and getattr(self.template, opt.name) != options.default(opt.name):
                raise InvalidTask(f"{opt.name} is not an option of a path")
        if self.path_objective not in PATH_OBJECTIVES:
            raise InvalidTask(
                f"path_objective {self.path_objective!r} is not one of {list(PATH_OBJECTIVES)}"
            )
        if not isinstance(self.connect_start, bool):
            raise InvalidTask(f"connect_start is {self.connect_start!r}: must be true or false")
        self.tasks = [self._task(i) for i in range(len(self.waypoints))]
        self.q_start = self.tasks[0].q_init  # validated by LoadTask (an array or None)
        if self.connect_start and self.q_start is None:
            raise InvalidTask("connect_start is true but q_start is not given")
        if self.max_joint_step is not None:
            self.max_joint_step = _positive("max_joint_step", self.max_joint_step)
        if self.max_acceleration is not None:
            acc = _positive("max_acceleration", self.max_acceleration)
            lo, hi = ACCELERATION_RANGE
            bad = [i for i, v in enumerate(acc) if not lo <= v <= hi]
            if bad:
                raise InvalidTask(
                    f"max_acceleration[{bad[0]}] is {acc[bad[0]]}: must be within [{lo:g}, "
                    f"{hi:g}] rad/s^2 | m/s^2"
                )
            self.max_acceleration = acc
        if not isinstance(self.approach, bool):
            raise InvalidTask(f"approach is {self.approach!r}: must be true or false")
        if not isinstance(self.free_joints_only, bool):
            raise InvalidTask(
                f"free_joints_only is {self.free_joints_only!r}: must be true or false"
            )

    def _task(self, i: int) -> LoadTask:
        """Waypoint i as a LoadTask (its validation names the waypoint)."""
        wp = self.waypoints[i]
        if not isinstance(wp, Waypoint):
            raise InvalidTask(f"waypoints[{i}] must be a Waypoint, got {type(wp).__name__}")
        wrench = wp.wrench if wp.wrench is not None else self.wrench
        if wrench is None:
            raise InvalidTask(f"waypoints[{i}] has no wrench and the path has none")
        try:
            return LoadTask(
                position=wp.position,
                orientation=wp.orientation,
                wrench=wrench,
                fixed_axes=wp.fixed_axes,
                axis_tolerance=wp.axis_tolerance,
                q_init=self.q_start,
                **options.values(self.template, options.PATH),
            )
        except InvalidTask as exc:
            raise InvalidTask(f"waypoints[{i}]: {exc}") from None

    def validate(self, model: "RobotModel") -> None:
        """Returns None; checks lengths against the model's free joints; default
        ``max_joint_step``."""
        names = model.joint_names
        self.tasks[0].validate(names)
        if self.max_joint_step is None:
            self.max_joint_step = default_max_step(model)
        elif self.max_joint_step.size == 1:
            self.max_joint_step = np.full(len(names), float(self.max_joint_step[0]))
        elif self.max_joint_step.size != len(names):
            raise InvalidTask(
                f"max_joint_step has {self.max_joint_step.size} values, the model has "
                f"{len(names)} free joints {list(names)}"
            )
        if self.max_acceleration is not None and self.max_acceleration.size not in (1, len(names)):
            raise InvalidTask(
                f"max_acceleration has {self.max_acceleration.size} values: give 1 (every joint) "
                f"or one per free joint ({len(names)}: {list(names)}), rad/s^2 | m/s^2"
            )

    @property
    def n(self) -> int:
        """Returns the number of waypoints."""
        return len(self.waypoints)


def path_task(waypoints: List[Waypoint], **kw: Any) -> PathTask:
    """Returns the PathTask of ``waypoints`` and keywords ``kw``: the option names
    (``options.NAMES``: zeta1, collision, time_budget, ...) go into its template (the others at
    a path's defaults), the rest are PathTask's own (wrench, q_start, max_joint_step, ...)."""
    given, own = options.split(kw)
    return PathTask(waypoints=waypoints, template=options.make(options.PATH, **given), **own)


def _positive(name: str, value: ArrayLike) -> Vector:
    """A vector of finite numbers > 0 (the message names the bad entry)."""
    try:
        arr = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        raise InvalidTask(f"{name} must be a number or a list of numbers, got {value!r}") from None
    bad = [i for i, v in enumerate(arr) if not (np.isfinite(v) and v > 0)]
    if arr.size == 0 or bad:
        i = bad[0] if bad else 0
        raise InvalidTask(f"{name}[{i}] is {arr[i] if arr.size else 'missing'}: must be > 0")
    return arr


def line_waypoints(
    start: Sequence[float], end: Sequence[float], count: int, orientation: ArrayLike, **kw: Any
) -> List[Waypoint]:
    """Returns ``count`` >= 2 waypoints evenly spaced on the straight line start -> end (m), all
    with the same orientation and the keyword fields of ``Waypoint`` (fixed_axes, axis_tolerance,
    wrench)."""
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 2:
        raise InvalidTask(f"line.count is {count!r}: must be an integer >= 2")
    if count > MAX_WAYPOINTS:
        raise InvalidTask(f"line.count is {count}: at most {MAX_WAYPOINTS} waypoints per path")
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    return [
        Waypoint(position=a + s * (b - a), orientation=np.asarray(orientation, float), **kw)
        for s in np.linspace(0.0, 1.0, count)
    ]
