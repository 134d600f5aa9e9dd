"""The timed path: a trajectory a JointTrajectoryController executes, and what limited it.

Units: time s, q rad | m, qd rad/s | m/s, qdd rad/s^2 | m/s^2, loads N m | N. Rows are
trajectory points (``times`` strictly increasing, the first 0), columns the model's free joints
(model order). ``waypoint_points[i]`` is the point of waypoint i (its positions are the solved
q_i exactly).

Between grid points the parameterisation has a constant path acceleration (toppra's
``ParametrizeConstAccel``), so at point k: qd = p'(s_k) sd_k, qdd = p''(s_k) sd_k^2 + p'(s_k)
sdd_k (sdd of the step that starts there; the last point takes the last step's), and the time
step from k to k+1 is 2 (s_{k+1} - s_k) / (sd_k + sd_{k+1}). ``loads`` = M qdd + C qd + G +
J^T w(s) at every point (``path/dynamics.py``).

What limited the timing: on every time step the constraint with the highest utilisation
(|value| / limit, at both ends of the step with that step's path acceleration) binds it; a
binding is a (kind, joint) pair, kind ``velocity`` | ``acceleration`` | ``effort``.
``bindings`` lists them by the share of the duration they bind (fractions 0..1), each with the
waypoints it binds between (0-based); ``peaks`` the highest utilisation of each kind (fraction,
the joint, the time).
"""

import time
from dataclasses import dataclass, field
from enum import IntEnum
from typing import TYPE_CHECKING, Any, Dict, List, NamedTuple, Optional, Protocol, Sequence

import numpy as np

from ..arrays import ArrayLike, Matrix, NDArray, Vector

if TYPE_CHECKING:
    from ..model import RobotModel
    from .dynamics import InverseDynamics, WrenchAlongPath

KINDS = ("velocity", "acceleration", "effort")


class TimingStatus(IntEnum):
    OK = 0  # timed under every limit
    EFFORT_LIMIT_EXCEEDED = 1  # static loads exceed a limit: timed without that joint's effort
    NOT_TIMED = 2  # no path, or toppra found no timing: no trajectory


class TimingLimits(NamedTuple):
    """Per free joint; inf = no limit."""

    velocity: Vector  # rad/s | m/s (URDF)
    acceleration: Vector  # rad/s^2 | m/s^2
    effort: Vector  # N m | N


class Binding(NamedTuple):
    kind: str  # velocity | acceleration | effort
    joint: int  # free joint index
    share: float  # fraction of the duration it binds (0..1)
    first_waypoint: int  # 0-based waypoints between which it binds
    last_waypoint: int


class Peak(NamedTuple):
    """The highest utilisation of one kind along the trajectory."""

    utilization: float  # |value| / limit (fraction, 1 = at the limit)
    joint: int  # free joint index
    time_s: float  # s: the start of the step where it is reached


class TrajectoryRows(NamedTuple):
    """The trajectory's joints and points (rows: points; ``TimedPath.rows``); the arrays are
    None when the path is not timed."""

    joint_names: List[str]
    positions: Optional[Matrix]  # rad | m
    velocities: Optional[Matrix]  # rad/s | m/s
    accelerations: Optional[Matrix]  # rad/s^2 | m/s^2


class SplinePath(Protocol):
    """The geometric path p(s) (toppra's ``SplineInterpolator``, ``path/timing.py``)."""

    dof: int  # free joints

    def __call__(self, path_positions: ArrayLike, order: int = 0) -> Matrix:
        """Returns p(s) (rad | m), p'(s) or p''(s) (``order`` 1, 2) at s: one row per s of an
        array, a vector for one s."""
        ...


class Parameterisation(NamedTuple):
    """What toppra returned, on the grid (``path/timing.py``)."""

    path: SplinePath  # the geometric path p(s) (toppra SplineInterpolator)
    grid: Vector  # s of the grid points
    wp_grid: NDArray[np.int_]  # grid index of each distinct waypoint
    keep: NDArray[np.int_]  # waypoint index of each distinct waypoint
    sd: Vector  # path velocity at the grid points
    sdd: Vector  # path acceleration of each step
    wrench: "WrenchAlongPath"  # w(s)
    effort_joints: List[int]  # joints under the effort constraint


@dataclass
class TimedPath:
    status: TimingStatus
    message: str
    joint_names: List[str]
    limits: TimingLimits
    times: Vector = field(default_factory=lambda: np.zeros(0))  # s
    positions: Optional[Matrix] = None  # rad | m
    velocities: Optional[Matrix] = None  # rad/s | m/s
    accelerations: Optional[Matrix] = None  # rad/s^2 | m/s^2
    loads: Optional[Matrix] = None  # N m | N
    waypoint_points: NDArray[np.int_] = field(default_factory=lambda: np.zeros(0, dtype=int))
    bindings: List[Binding] = field(default_factory=list)
    peaks: Dict[str, Peak] = field(default_factory=dict)  # kind -> its peak
    effort_exceeded: List[int] = field(default_factory=list)  # joints: static load over limit
    effort_joints: List[int] = field(default_factory=list)  # joints under the effort constraint
    compute_time_s: float = 0.0
    # s: the approach from the start before waypoint 0 (path/approach.py; 0 = none)
    approach_duration: float = 0.0
    # the inverse dynamics, only while ``build_timed`` fills the path (then back to None)
    _ids: Optional["InverseDynamics"] = field(default=None, init=False, repr=False, compare=False)

    @classmethod
    def empty(cls, names: Sequence[str], limits: TimingLimits, message: str) -> "TimedPath":
        """Returns an untimed path (``NOT_TIMED``, no trajectory) saying ``message``."""
        return cls(TimingStatus.NOT_TIMED, message, list(names), limits)

    @property
    def timed(self) -> bool:
        """Returns whether the path has a trajectory."""
        return self.positions is not None

    @property
    def duration(self) -> float:
        """Returns the duration (s; nan without a trajectory)."""
        return float(self.times[-1]) if len(self.times) else float("nan")

    @property
    def effort_unconstrained(self) -> List[str]:
        """Returns the free joints without an effort limit (no effort constraint)."""
        return [n for n, e in zip(self.joint_names, self.limits.effort) if not np.isfinite(e)]

    def rows(self, model: "RobotModel", free_only: bool) -> TrajectoryRows:
        """Returns the ``TrajectoryRows`` (joint names, positions rad | m, velocities rad/s | m/s,
        accelerations rad/s^2 | m/s^2; rows: points): the free joints, then the model's locked
        joints held at their values (velocity and acceleration 0) unless ``free_only``."""
        names = list(self.joint_names)
        P, V, A = self.positions, self.velocities, self.accelerations
        locked = {} if free_only else dict(model.locked_joints)
        if locked:
            assert P is not None and V is not None and A is not None, "not timed"
            held = np.tile(np.array([float(v) for v in locked.values()]), (len(P), 1))
            zero = np.zeros_like(held)
            names += list(locked)
            P, V, A = np.hstack((P, held)), np.hstack((V, zero)), np.hstack((A, zero))
        return TrajectoryRows(names, P, V, A)

    def binding_text(self, b: Binding) -> str:
        """Returns one binding in words (its share in %, the duration in s, waypoints from 1)."""
        return (
            f"{b.kind} of {self.joint_names[b.joint]} for {100 * b.share:.0f} % of the "
            f"{self.duration:.3g} s (waypoints {b.first_waypoint + 1}-{b.last_waypoint + 1})"
        )

    def summary(self) -> str:
        """Returns one line: the duration (s) and what limited it (waypoints counted from 1)."""
        if not self.timed:
            return f"not timed: {self.message}"
        if not self.bindings:
            text = f"timed: {self.duration:.3g} s"
        else:
            text = f"timed: {self.duration:.3g} s, limited by " + "; ".join(
                self.binding_text(b) for b in self.bindings[:3]
            )
        if self.effort_unconstrained:
            text += "; no effort limit (no effort constraint): " + ", ".join(
                self.effort_unconstrained
            )
        return text + (f"; {self.message}" if self.message else "")

    def to_dict(self) -> Dict[str, Any]:
        """Returns plain values for the CLI's JSON (``trajectory`` and ``timing``; s, rad | m,
        N m | N, fractions)."""
        f = _rows
        return {
            "status": self.status.name,
            "summary": self.summary(),
            "duration_s": self.duration,
            "joint_names": list(self.joint_names),
            "times": [float(t) for t in self.times],
            "velocity_limits": [float(v) for v in self.limits.velocity],
            "acceleration_limits": [float(v) for v in self.limits.acceleration],
            "effort_limits": [float(v) for v in self.limits.effort],
            "effort_unconstrained": self.effort_unconstrained,
            "effort_exceeded": [self.joint_names[j] for j in self.effort_exceeded],
            "loads": f(self.loads),
            "waypoint_points": [int(i) for i in self.waypoint_points],
            "limited_by": [
                {
                    "kind": b.kind,
                    "joint": self.joint_names[b.joint],
                    "share": b.share,
                    "first_waypoint": b.first_waypoint,
                    "last_waypoint": b.last_waypoint,
                }
                for b in self.bindings
            ],
            "peaks": {
                k: {"utilization": u, "joint": self.joint_names[j], "time_s": t}
                for k, (u, j, t) in self.peaks.items()
            },
            "compute_time_s": self.compute_time_s,
            "approach_duration_s": self.approach_duration,
        }


def _rows(a: Optional[Matrix]) -> Optional[List[List[float]]]:
    return None if a is None else [[float(v) for v in row] for row in a]


def _utilisations(tp: TimedPath, par: Parameterisation) -> Dict[str, Matrix]:
    """Returns kind -> (steps x n) utilisation of each step (fraction), at its worse end."""
    p, grid, sd, u = par.path, par.grid, par.sd, par.sdd
    ps, pss = p(grid, 1), p(grid, 2)
    x = sd**2
    lim = tp.limits
    vel = np.abs(ps * sd[:, None]) / lim.velocity
    acc_l = np.abs(pss[:-1] * x[:-1, None] + ps[:-1] * u[:, None]) / lim.acceleration
    acc_r = np.abs(pss[1:] * x[1:, None] + ps[1:] * u[:, None]) / lim.acceleration
    out = {
        "velocity": np.maximum(vel[:-1], vel[1:]),
        "acceleration": np.maximum(acc_l, acc_r),
    }
    if par.effort_joints:
        ids = _Ids(tp, par)
        eff = np.zeros_like(acc_l)
        for k in range(len(u)):
            for end in (k, k + 1):
                qdd = pss[end] * x[end] + ps[end] * u[k]
                tau = ids.at(end, qdd)
                eff[k] = np.maximum(eff[k], np.abs(tau) / lim.effort)
        mask = np.zeros(len(tp.joint_names), dtype=bool)
        mask[par.effort_joints] = True
        out["effort"] = np.where(mask, eff, 0.0)
    return out


class _Ids:
    """Loads at grid point k with a given qdd (the point's q and qd)."""

    def __init__(self, tp: TimedPath, par: Parameterisation) -> None:
        assert tp._ids is not None and tp.positions is not None and tp.velocities is not None
        self.ids, self.P, self.V, self.par = tp._ids, tp.positions, tp.velocities, par

    def at(self, k: int, qdd: Vector) -> Vector:
        """Returns tau (N m | N) at grid point k with the path acceleration's qdd."""
        par = self.par
        return self.ids.torque(self.P[k], self.V[k], qdd, par.wrench(par.grid[k]))


def _bindings(tp: TimedPath, par: Parameterisation, util: Dict[str, Matrix]) -> List[Binding]:
    kinds = [k for k in KINDS if k in util]
    stack = np.stack([util[k] for k in kinds])  # (kinds, steps, n)
    steps, n = stack.shape[1:]
    flat = stack.transpose(1, 0, 2).reshape(steps, -1)
    best = np.argmax(flat, axis=1)
    dt = np.diff(tp.times)
    wp_of_grid = np.searchsorted(par.grid[par.wp_grid], par.grid[:-1], side="right") - 1
    wp_of_grid = par.keep[np.clip(wp_of_grid, 0, len(par.keep) - 1)]
    out = []
    for b in np.unique(best):
        steps_b = np.nonzero(best == b)[0]
        kind, joint = kinds[b // n], int(b % n)
        share = float(dt[steps_b].sum() / tp.duration)
        first, last = int(wp_of_grid[steps_b[0]]), int(wp_of_grid[steps_b[-1]])
        out.append(Binding(kind, joint, share, first, min(last + 1, int(par.keep[-1]))))
    return sorted(out, key=lambda b: (-b.share, b.kind, b.joint))


def _peaks(tp: TimedPath, util: Dict[str, Matrix]) -> Dict[str, Peak]:
    out = {}
    for kind, u in util.items():
        k, j = np.unravel_index(int(np.argmax(u)), u.shape)
        out[kind] = Peak(float(u[k, j]), int(j), float(tp.times[k]))
    return out


def build_timed(
    model: "RobotModel",
    Q: Matrix,
    W: Matrix,
    point_of: NDArray[np.int_],
    limits: TimingLimits,
    par: Optional[Parameterisation],
    ids: "InverseDynamics",
    status: TimingStatus,
    message: str,
    exceeded: Optional[Sequence[int]],
    t0: float,
) -> TimedPath:
    """Returns the TimedPath of the solved waypoints Q (k x n, rad | m; wrenches W k x 6, N and
    N m) and the parameterisation ``par`` (None: a single configuration, one point at time 0).
    ``point_of``: the distinct-waypoint index of every waypoint; ``exceeded``: joints whose
    static load exceeds the limit; ``t0``: the ``time.perf_counter()`` (s) the timing started."""
    tp = TimedPath(status, message, list(model.joint_names), limits)
    tp._ids = ids
    if par is None:
        zero = np.zeros((1, Q.shape[1]))
        tp.times, tp.positions = np.zeros(1), Q[:1].copy()
        tp.velocities, tp.accelerations = zero.copy(), zero.copy()
        tp.waypoint_points = np.zeros(len(Q), dtype=int)
        tp.loads = ids.torque(Q[0], zero[0], zero[0], W[0])[None, :]
    else:
        _fill(tp, Q, point_of, par)
        util = _utilisations(tp, par)
        tp.bindings, tp.peaks = _bindings(tp, par, util), _peaks(tp, util)
        tp.effort_joints = list(par.effort_joints)
    tp.effort_exceeded = list(exceeded or [])
    tp.compute_time_s = time.perf_counter() - t0
    del tp._ids  # back to the class default None: the path does not keep the model's data
    return tp


def _fill(tp: TimedPath, Q: Matrix, point_of: NDArray[np.int_], par: Parameterisation) -> None:
    ids = tp._ids
    assert ids is not None
    p, grid, sd, u = par.path, par.grid, par.sd, par.sdd
    x = sd**2
    P = np.asarray(p(grid), dtype=float).copy()
    P[par.wp_grid] = Q[par.keep]  # the solved configurations, bit-exact
    ps, pss = p(grid, 1), p(grid, 2)
    V = ps * sd[:, None]
    u_pt = np.concatenate((u, u[-1:]))
    A = pss * x[:, None] + ps * u_pt[:, None]
    tp.positions, tp.velocities, tp.accelerations = P, V, A
    dt = 2.0 * np.diff(grid) / (sd[:-1] + sd[1:])
    tp.times = np.concatenate(([0.0], np.cumsum(dt)))
    tp.waypoint_points = par.wp_grid[np.asarray(point_of)]
    tp.loads = np.array(
        [ids.torque(P[k], V[k], A[k], par.wrench(grid[k])) for k in range(len(grid))]
    )
