"""A timed path executed in MuJoCo while the tool presses along it (docs/sim.md "Paths").

The trajectory is what the path action returns (``path.timing.time_path``: positions and
velocities per point, the approach from the start first), sampled as a ros2_controllers
JointTrajectoryController samples such points: cubic Hermite between consecutive points from
their positions and velocities (``hermite``). The run:

1. the robot stands at the trajectory's first point (surface contacts off); the force loop's
   offset is the withdrawn ``standoff`` (m) along the press axis d (every reference below is the
   trajectory's plus J^+ d s, MuJoCo's Jacobian, orientation held);
2. the approach part (up to the first waypoint's point) is executed; then, at rest there, the
   surface's contacts go on and the force loop presses (approach, ramp to waypoint 1's force,
   ``hold_time`` / 2 held) with the trajectory's clock stopped;
3. the clock runs on: the path part is executed with the force loop on, the target force the
   waypoints' |w| linear in time between their points; ``settle_time`` at the end.

Recorded along the path part (every ``log_every`` steps): MuJoCo's actuator torques, the
predicted loads (the timed path's ``loads``, linear in time between its points; the times
where they step, ``step_times``: the time-optimal timing's acceleration jumps, the path part's
start and end), the joint
tracking error (|q - r| of the trajectory, without the force loop's offset; rad | m), the TCP's
distance from the waypoints' polyline (m) and the contact force error (N).
The surface is the plane through the first waypoint's TCP position normal to its force; the
path must lie in it (the waypoints within ``PLANE_TOLERANCE`` of it, the force's direction the
same at every waypoint), else ``ValueError`` names the waypoint.
"""

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, List, Tuple

import mujoco
import numpy as np

from .force_loop import ForceLoop
from .mjmodel import Surface, build
from .runs import _full, _withdrawn
from .servo import JointServos
from .settings import SimSettings

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..path.spec import PathTask
    from ..path.timed import TimedPath

PLANE_TOLERANCE = 1e-3  # m: the waypoints' distance from the surface plane, at most
STEP_SHARE = 0.01  # a predicted load that changes by more than this share of a limit between
# two consecutive points is a step (the timing's acceleration jumps there)
STEP_WINDOW = 0.05  # s: "away from the steps" = farther than this from every step time


def hermite(
    times: np.ndarray, P: np.ndarray, V: np.ndarray
) -> Callable[[float], Tuple[np.ndarray, np.ndarray]]:
    """(r(t), r'(t)): the cubic Hermite interpolation of the points (times s, positions P,
    velocities V; rows: points), held at rest at the ends outside [times[0], times[-1]]."""

    def at(t: float) -> Tuple[np.ndarray, np.ndarray]:
        if t <= times[0]:
            return P[0].copy(), np.zeros_like(P[0])
        if t >= times[-1]:
            return P[-1].copy(), np.zeros_like(P[-1])
        k = int(np.searchsorted(times, t, side="right")) - 1
        h = times[k + 1] - times[k]
        x = (t - times[k]) / h
        h00, h10 = 2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x
        h01, h11 = -2 * x**3 + 3 * x**2, x**3 - x**2
        r = h00 * P[k] + h10 * h * V[k] + h01 * P[k + 1] + h11 * h * V[k + 1]
        d00, d10 = (6 * x**2 - 6 * x) / h, 3 * x**2 - 4 * x + 1
        d01, d11 = (-6 * x**2 + 6 * x) / h, 3 * x**2 - 2 * x
        rd = d00 * P[k] + d10 * V[k] + d01 * P[k + 1] + d11 * V[k + 1]
        return r, rd

    return at


def quintic(
    times: np.ndarray, P: np.ndarray, V: np.ndarray, A: np.ndarray
) -> Callable[[float], Tuple[np.ndarray, np.ndarray]]:
    """(r(t), r'(t)): the quintic Hermite interpolation of the points (positions P, velocities
    V, accelerations A): what a JointTrajectoryController samples when the points carry
    accelerations; held at rest at the ends outside [times[0], times[-1]]."""

    def at(t: float) -> Tuple[np.ndarray, np.ndarray]:
        if t <= times[0]:
            return P[0].copy(), np.zeros_like(P[0])
        if t >= times[-1]:
            return P[-1].copy(), np.zeros_like(P[-1])
        k = int(np.searchsorted(times, t, side="right")) - 1
        h = times[k + 1] - times[k]
        x = (t - times[k]) / h
        x2, x3, x4, x5 = x**2, x**3, x**4, x**5
        c = (P[k], h * V[k], h * h * A[k], h * h * A[k + 1], h * V[k + 1], P[k + 1])
        H = (
            1 - 10 * x3 + 15 * x4 - 6 * x5,
            x - 6 * x3 + 8 * x4 - 3 * x5,
            0.5 * (x2 - 3 * x3 + 3 * x4 - x5),
            0.5 * (x3 - 2 * x4 + x5),
            -4 * x3 + 7 * x4 - 3 * x5,
            10 * x3 - 15 * x4 + 6 * x5,
        )
        dH = (
            -30 * x2 + 60 * x3 - 30 * x4,
            1 - 18 * x2 + 32 * x3 - 15 * x4,
            0.5 * (2 * x - 9 * x2 + 12 * x3 - 5 * x4),
            0.5 * (3 * x2 - 8 * x3 + 5 * x4),
            -12 * x2 + 28 * x3 - 15 * x4,
            30 * x2 - 60 * x3 + 30 * x4,
        )
        r = sum(hi * ci for hi, ci in zip(H, c))
        rd = sum(di * ci for di, ci in zip(dH, c)) / h
        return r, rd

    return at


@dataclass
class PathRun:
    """What the path run measured along the path part (rows: log times)."""

    joint_names: List[str]
    times: np.ndarray  # s, the trajectory's clock (0 = its first point)
    torque: np.ndarray  # N m | N, MuJoCo's actuator forces
    predicted: np.ndarray  # N m | N, the timed path's loads at those times
    # s: where the predicted loads step (more than STEP_SHARE of a limit between two points:
    # an acceleration jump of the time-optimal timing), and the path part's start and end
    step_times: np.ndarray
    effort: np.ndarray  # N m | N
    tracking_error: np.ndarray  # rad | m, max over joints of |q - r(t)|
    path_error: np.ndarray  # m, the TCP's distance from the waypoints' polyline
    force: np.ndarray  # N, measured along d
    force_target: np.ndarray  # N
    saturated: bool  # an actuator reached its limit on the path part

    @property
    def utilization(self) -> np.ndarray:
        return np.abs(self.torque) / self.effort

    @property
    def predicted_utilization(self) -> np.ndarray:
        return np.abs(self.predicted) / self.effort


def surface_of_path(robot: "RobotModel", path_task: "PathTask", settings: SimSettings):
    """(Surface, d base axes): the plane through waypoint 1's TCP position normal to its force;
    ``ValueError`` when the path does not lie in it (module docstring)."""
    tasks = path_task.tasks
    F0 = np.asarray(tasks[0].wrench[:3], dtype=float)
    if np.linalg.norm(F0) < 1e-9:
        raise ValueError("waypoint 1 has no force: there is nothing to press")
    d = F0 / np.linalg.norm(F0)
    p0 = np.asarray(tasks[0].position, dtype=float)
    for i, t in enumerate(tasks):
        F = np.asarray(t.wrench[:3], dtype=float)
        if np.linalg.norm(np.cross(F, d)) > 1e-6 * max(1.0, np.linalg.norm(F)) or F @ d <= 0:
            raise ValueError(f"waypoint {i + 1}'s force {F.tolist()} is not along waypoint 1's")
        off = abs(float((np.asarray(t.position) - p0) @ d))
        if off > PLANE_TOLERANCE:
            raise ValueError(
                f"waypoint {i + 1} is {off:.4g} m off the plane of waypoint 1 normal to the "
                f"force (at most {PLANE_TOLERANCE} m): no one flat surface carries the path"
            )
    # the face's centre: the waypoints' centroid on the plane; big enough for every waypoint
    pts = np.array([np.asarray(t.position, dtype=float) for t in tasks])
    c = pts.mean(axis=0)
    c = c - ((c - p0) @ d) * d
    half = float(np.max(np.linalg.norm(pts - c, axis=1))) + settings.surface_size
    R, t0 = robot.oMb.rotation, robot.oMb.translation
    point = t0 + R @ c + settings.tip_radius * (R @ d)
    return Surface(point=point, normal=-(R @ d), half_size=half), d


def _polyline_distance(p: np.ndarray, pts: np.ndarray) -> float:
    best = np.inf
    for a, b in zip(pts[:-1], pts[1:]):
        ab = b - a
        s = float(np.clip((p - a) @ ab / max(ab @ ab, 1e-18), 0.0, 1.0))
        best = min(best, float(np.linalg.norm(p - (a + s * ab))))
    return best if len(pts) > 1 else float(np.linalg.norm(p - pts[0]))


def _force_target(timed: "TimedPath", path_task: "PathTask", d: np.ndarray):
    k = timed.waypoint_points
    tw = timed.times[k]
    fw = np.array([float(np.asarray(t.wrench[:3]) @ d) for t in path_task.tasks[: len(k)]])
    return lambda t: float(np.interp(t, tw, fw))


class _PathSim:
    """The simulated robot, servos and force loop of one path run."""

    def __init__(self, robot, path_task, timed, s: SimSettings) -> None:
        surface, self.d = surface_of_path(robot, path_task, s)
        self.sim = build(robot, s, surface)
        self.loop = ForceLoop(self.sim, s, self.d)
        self.s, self.timed, self.robot = s, timed, robot
        full = np.array([_full(self.sim, q) for q in timed.positions])
        vel = np.hstack((timed.velocities, np.zeros((len(full), full.shape[1] - robot.nq))))
        if s.sampling == "quintic":
            acc = np.hstack((timed.accelerations, np.zeros_like(vel[:, robot.nq :])))
            self.ref = quintic(timed.times, full, vel, acc)
        else:
            self.ref = hermite(timed.times, full, vel)
        self.rest_loads = _rest_loads(robot, timed)
        self.sim.surface_contact(False)
        self.sim.set_q(full[0])
        self.servos = JointServos(self.sim, s)
        self.servos.set_gains()
        self.loop.offset = -s.standoff
        self.sim.set_q(_withdrawn(self.sim, self.loop, full[0], s.standoff))

    def step(self, rv: Tuple[np.ndarray, np.ndarray], t_clock: float, pressing: bool) -> None:
        """One step towards r + J^+ d s (rv = (r, r'); s: the force loop's offset, advanced when
        ``pressing``; J at the current state, so the offset stays along d as the arm moves)."""
        r, rd = rv
        if pressing:
            self.loop.step(r, t_clock)
        offset_q = self.loop.joint_step(self.loop.offset)
        contact = self.loop.contact_load() if pressing else None
        self.servos.command(r + offset_q, contact, rd)
        mujoco.mj_step(self.sim.model, self.sim.data)


def _run_approach_and_press(ps: _PathSim, t_wp0: float, force: float) -> float:
    """Steps the approach part and the press at waypoint 1 (``force`` N); returns the press
    clock's end (s)."""
    s = ps.s
    for k in range(int(round((t_wp0 + s.settle_time) / s.timestep))):
        ps.step(ps.ref(k * s.timestep), 0.0, False)
    ps.sim.surface_contact(True)
    ps.loop.settings = _with_target(s, force)
    r0 = (ps.ref(t_wp0)[0], np.zeros(ps.sim.model.nv))
    press = 2 * s.standoff / s.approach_speed + s.ramp_time + s.hold_time / 2
    steps = int(round(press / s.timestep))
    for k in range(steps):
        ps.step(r0, k * s.timestep, True)
    return steps * s.timestep


def run_path(
    robot: "RobotModel",
    path_task: "PathTask",
    timed: "TimedPath",
    settings: SimSettings = SimSettings(),
    log_every: int = 10,
) -> PathRun:
    """Executes the timed path in MuJoCo (module docstring)."""
    if not timed.timed or timed.positions is None or timed.loads is None:
        raise ValueError(f"the path is not timed: {timed.message}")
    s = settings.check()
    ps = _PathSim(robot, path_task, timed, s)
    k0 = int(timed.waypoint_points[0])
    t_wp0, t_end = float(timed.times[k0]), float(timed.times[-1])
    target = _force_target(timed, path_task, ps.d)
    t_press = _run_approach_and_press(ps, t_wp0, target(t_wp0))
    tcp_pts = np.array([np.asarray(t.position, dtype=float) for t in path_task.tasks])
    rows: dict = {k: [] for k in ("t", "tau", "pred", "trk", "pth", "f", "ft")}
    sat = False
    n_steps = int(round((t_end - t_wp0 + s.settle_time) / s.timestep))
    ps.loop.contact_time = -np.inf  # in contact: the target follows the path's forces
    for k in range(n_steps):
        t = t_wp0 + k * s.timestep
        ps.loop.settings = _with_target(s, target(t))
        ps.step(ps.ref(t), t_press + k * s.timestep, True)
        tau = ps.servos.torques()[: robot.nq]
        sat = sat or bool(np.any(np.abs(tau) >= ps.servos.effort[: robot.nq] * (1 - 1e-9)))
        if k % log_every == 0:
            _log(rows, ps, t, tau, tcp_pts, target(t), robot)
    return _path_result(rows, robot, timed, sat)


def _with_target(s: SimSettings, force: float) -> SimSettings:
    from dataclasses import replace

    return replace(s, force_target=max(force, 1e-9))


def _log(rows, ps: _PathSim, t: float, tau, tcp_pts, f_target: float, robot) -> None:
    sim = ps.sim
    r = ps.ref(t)[0][: robot.nq]
    R, t0 = robot.oMb.rotation, robot.oMb.translation
    p_base = R.T @ (sim.tcp_position() - t0)
    rows["t"].append(t)
    rows["tau"].append(tau)
    rows["pred"].append(_loads_at(ps.timed, t, ps.rest_loads))
    rows["trk"].append(float(np.max(np.abs(sim.q()[: robot.nq] - r))))
    rows["pth"].append(_polyline_distance(p_base, tcp_pts))
    rows["f"].append(ps.loop.force())
    rows["ft"].append(f_target)


def _loads_at(timed: "TimedPath", t: float, rest: np.ndarray) -> np.ndarray:
    """The timed path's loads at t, linear between its points; after the end the robot stands:
    ``rest``, the last point's loads without its inertial term."""
    assert timed.loads is not None
    if t > timed.times[-1]:
        return rest
    return np.array(
        [np.interp(t, timed.times, timed.loads[:, j]) for j in range(timed.loads.shape[1])]
    )


def _rest_loads(robot, timed: "TimedPath") -> np.ndarray:
    """The last point's loads minus M(q) a there (its velocity is 0): the load at rest after the
    end (the time-optimal timing reaches the last point still decelerating)."""
    from ..path.dynamics import InverseDynamics

    assert timed.loads is not None and timed.positions is not None
    assert timed.accelerations is not None
    ids, q = InverseDynamics(robot), timed.positions[-1]
    zero = np.zeros(robot.nq)
    inertial = ids.rnea(q, zero, timed.accelerations[-1]) - ids.rnea(q, zero, zero)
    return np.asarray(timed.loads[-1], dtype=float) - inertial


def _step_times(timed: "TimedPath") -> np.ndarray:
    assert timed.loads is not None
    T = np.asarray(timed.times, dtype=float)
    eff = np.asarray(timed.limits.effort, dtype=float)
    jump = np.max(np.abs(np.diff(timed.loads, axis=0)) / eff, axis=1) > STEP_SHARE
    k0 = int(timed.waypoint_points[0])
    return np.unique(np.r_[T[k0], T[:-1][jump], T[-1]])


def _path_result(rows, robot, timed, sat: bool) -> PathRun:
    a = {k: np.array(v) for k, v in rows.items()}
    return PathRun(
        joint_names=list(robot.joint_names),
        times=a["t"],
        torque=a["tau"],
        predicted=a["pred"],
        step_times=_step_times(timed),
        effort=np.asarray(timed.limits.effort, dtype=float),
        tracking_error=a["trk"],
        path_error=a["pth"],
        force=a["f"],
        force_target=a["ft"],
        saturated=sat,
    )


def summary(run: PathRun) -> Tuple[str, dict]:
    """One line and its figures: peak utilisation measured / predicted, tracking error, TCP
    distance from the path, force error (max and rms)."""
    diff = np.abs(run.torque - run.predicted) / run.effort
    near = np.min(np.abs(run.times[:, None] - run.step_times[None, :]), axis=1) <= STEP_WINDOW
    figs = {
        "peak_utilization_measured": float(np.max(run.utilization)),
        "peak_utilization_predicted": float(np.max(run.predicted_utilization)),
        "max_torque_difference_share": float(
            np.max(np.abs(run.torque - run.predicted) / run.effort)
        ),
        "median_torque_difference_share": float(
            np.median(np.max(np.abs(run.torque - run.predicted) / run.effort, axis=1))
        ),
        # farther than STEP_WINDOW from every step of the predicted loads
        "max_torque_difference_off_steps_share": float(np.max(diff[~near]))
        if np.any(~near)
        else 0.0,
        "load_steps": int(len(run.step_times)),
        "max_tracking_error": float(np.max(run.tracking_error)),
        "max_path_error": float(np.max(run.path_error)),
        "max_force_error": float(np.max(np.abs(run.force - run.force_target))),
        "rms_force_error": float(np.sqrt(np.mean((run.force - run.force_target) ** 2))),
        "saturated": bool(run.saturated),
    }
    text = (
        f"path in MuJoCo: peak utilisation {100 * figs['peak_utilization_measured']:.1f} % "
        f"(predicted {100 * figs['peak_utilization_predicted']:.1f} %), largest |MuJoCo - "
        f"predicted| {100 * figs['max_torque_difference_share']:.2f} % of a limit (median "
        f"{100 * figs['median_torque_difference_share']:.2f} %; "
        f"{100 * figs['max_torque_difference_off_steps_share']:.2f} % farther than "
        f"{1000 * STEP_WINDOW:.0f} ms from the {figs['load_steps']} steps of the predicted "
        f"loads); tracking "
        f"error <= {figs['max_tracking_error']:.2e} rad | m, TCP <= "
        f"{1000 * figs['max_path_error']:.2f} mm from the path; force error <= "
        f"{figs['max_force_error']:.2f} N (rms {figs['rms_force_error']:.2f} N)"
    )
    return text, figs
