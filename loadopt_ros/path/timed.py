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
from typing import Dict, List, NamedTuple, Optional

import numpy as np

KINDS = ("velocity", "acceleration", "effort")


class TimingStatus(IntEnum):
    OK = 0  # timed under every limit
    EFFORT_LIMIT_EXCEEDED = 1  # static loads exceed a limit: timed without that joint's effort
    NOT_TIMED = 2  # no path, or toppra found no timing: no trajectory


class TimingLimits(NamedTuple):
    """Per free joint; inf = no limit."""

    velocity: np.ndarray  # rad/s | m/s (URDF)
    acceleration: np.ndarray  # rad/s^2 | m/s^2
    effort: np.ndarray  # N m | N


class Binding(NamedTuple):
    kind: str  # velocity | acceleration | effort
    joint: int  # free joint index
    share: float  # fraction of the duration it binds (0..1)
    first_waypoint: int  # 0-based waypoints between which it binds
    last_waypoint: int


class Parameterisation(NamedTuple):
    """What toppra returned, on the grid (``path/timing.py``)."""

    path: object  # the geometric path p(s) (toppra SplineInterpolator)
    grid: np.ndarray  # s of the grid points
    wp_grid: np.ndarray  # grid index of each distinct waypoint
    keep: np.ndarray  # waypoint index of each distinct waypoint
    sd: np.ndarray  # path velocity at the grid points
    sdd: np.ndarray  # path acceleration of each step
    wrench: object  # w(s)
    effort_joints: list  # joints under the effort constraint


@dataclass
class TimedPath:
    status: TimingStatus
    message: str
    joint_names: List[str]
    limits: TimingLimits
    times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    positions: Optional[np.ndarray] = None
    velocities: Optional[np.ndarray] = None
    accelerations: Optional[np.ndarray] = None
    loads: Optional[np.ndarray] = None
    waypoint_points: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    bindings: List[Binding] = field(default_factory=list)
    peaks: Dict[str, tuple] = field(default_factory=dict)  # kind -> (util, joint, time)
    effort_exceeded: List[int] = field(default_factory=list)  # joints: static load over limit
    effort_joints: List[int] = field(default_factory=list)  # joints under the effort constraint
    compute_time_s: float = 0.0

    @classmethod
    def empty(cls, names, limits, message):
        return cls(TimingStatus.NOT_TIMED, message, list(names), limits)

    @property
    def timed(self) -> bool:
        return self.positions is not None

    @property
    def duration(self) -> float:
        return float(self.times[-1]) if len(self.times) else float("nan")

    @property
    def effort_unconstrained(self) -> List[str]:
        """Free joints without an effort limit (no effort constraint)."""
        return [n for n, e in zip(self.joint_names, self.limits.effort) if not np.isfinite(e)]

    def rows(self, model, free_only: bool):
        """(joint names, positions, velocities, accelerations) of the trajectory (rows:
        points): the free joints, then the model's locked joints held at their values (velocity
        and acceleration 0) unless ``free_only``."""
        names = list(self.joint_names)
        P, V, A = self.positions, self.velocities, self.accelerations
        locked = {} if free_only else dict(model.locked_joints)
        if locked:
            held = np.tile(np.array([float(v) for v in locked.values()]), (len(P), 1))
            zero = np.zeros_like(held)
            names += list(locked)
            P, V, A = np.hstack((P, held)), np.hstack((V, zero)), np.hstack((A, zero))
        return names, P, V, A

    def binding_text(self, b: Binding) -> str:
        return (
            f"{b.kind} of {self.joint_names[b.joint]} for {100 * b.share:.0f} % of the "
            f"{self.duration:.3g} s (waypoints {b.first_waypoint + 1}-{b.last_waypoint + 1})"
        )

    def summary(self) -> str:
        """One line: duration and what limited it (messages count waypoints from 1)."""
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

    def to_dict(self) -> dict:
        """Plain values for the CLI's JSON (``trajectory`` and ``timing``)."""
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
        }


def _rows(a):
    return None if a is None else [[float(v) for v in row] for row in a]


def _utilisations(tp: TimedPath, par: Parameterisation):
    """(kind -> (steps x n) utilisation of each step, at its worse end)."""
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

    def __init__(self, tp, par):
        self.tp, self.par = tp, par

    def at(self, k, qdd):
        par = self.par
        return self.tp._ids.torque(
            self.tp.positions[k], self.tp.velocities[k], qdd, par.wrench(par.grid[k])
        )


def _bindings(tp: TimedPath, par: Parameterisation, util) -> List[Binding]:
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


def _peaks(tp: TimedPath, util) -> dict:
    out = {}
    for kind, u in util.items():
        k, j = np.unravel_index(int(np.argmax(u)), u.shape)
        out[kind] = (float(u[k, j]), int(j), float(tp.times[k]))
    return out


def build_timed(model, Q, W, point_of, limits, par, ids, status, message, exceeded, t0):
    """The TimedPath of the solved waypoints Q (k x n, wrenches W k x 6) and the
    parameterisation ``par`` (None: a single configuration, one point at time 0).
    ``point_of``: the distinct-waypoint index of every waypoint; ``exceeded``: joints whose
    static load exceeds the limit."""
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
    del tp._ids
    return tp


def _fill(tp: TimedPath, Q, point_of, par: Parameterisation) -> None:
    p, grid, sd, u = par.path, par.grid, par.sd, par.sdd
    x = sd**2
    tp.positions = np.asarray(p(grid), dtype=float).copy()
    tp.positions[par.wp_grid] = Q[par.keep]  # the solved configurations, bit-exact
    ps, pss = p(grid, 1), p(grid, 2)
    tp.velocities = ps * sd[:, None]
    u_pt = np.concatenate((u, u[-1:]))
    tp.accelerations = pss * x[:, None] + ps * u_pt[:, None]
    dt = 2.0 * np.diff(grid) / (sd[:-1] + sd[1:])
    tp.times = np.concatenate(([0.0], np.cumsum(dt)))
    tp.waypoint_points = par.wp_grid[np.asarray(point_of)]
    tp.loads = np.array(
        [
            tp._ids.torque(
                tp.positions[k], tp.velocities[k], tp.accelerations[k], par.wrench(grid[k])
            )
            for k in range(len(grid))
        ]
    )
