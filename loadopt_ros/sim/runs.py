"""The press runs: a configuration presses on the surface in MuJoCo; its joint torques measured.

One run (``press``), from a start configuration q_s to the press configuration q_p:

1. the robot stands still at q_s (surface contacts off);
2. a timed rest-to-rest move (``move_trajectory``: quintic in time, every joint at most
   ``move_speed`` x its URDF velocity limit) takes it to q_p withdrawn ``standoff`` (m) from the
   surface along the press axis; the tip's smallest signed distance from the surface plane on
   the way is recorded (``approach_clearance``: < 0 means the move would have crossed the
   surface, which is off during the move so that a joint-space move cannot strike it);
3. it settles for ``settle_time`` (s), the surface's contacts are switched on, and the force
   loop (``force_loop.ForceLoop``) advances the tool at ``approach_speed`` until contact, then
   brings the contact force to ``force_target`` (ramp ``ramp_time``, then held; the press
   lasts 2 standoff / approach_speed + ramp_time + hold_time);
4. the steady-contact figures are means over the last ``average_time`` (s): joint torques
   ``data.actuator_force`` (N m | N), the F/T wrench, MuJoCo's configuration.

Run (a): q_s = q_p = the task's start (``q_init``). Run (b): q_s = the start, q_p = the
service's answer (``search.solve``). Predicted loads: ``statics.joint_loads`` of the project's
model at q_p with the task's wrench; ``model_at_state``: the same at MuJoCo's configuration with
the F/T sensor's wrench (the project's model against MuJoCo's physics alone, without the servo's
and the force loop's errors).
"""

from dataclasses import dataclass
from typing import TYPE_CHECKING, Dict, List, Optional

import mujoco
import numpy as np

from ..statics import joint_loads
from .force_loop import ForceLoop, contact_wrench, ft_wrench
from .mjmodel import SimRobot, Surface, build
from .servo import JointServos
from .settings import SimSettings

if TYPE_CHECKING:
    from ..model import RobotModel

STANDOFF_STEPS = 5  # the withdrawn posture: this many Jacobian steps of standoff / STANDOFF_STEPS


@dataclass
class PressRun:
    """What one run measured (arrays over the free joints, model order, unless named)."""

    q_press: np.ndarray  # rad | m, the commanded press configuration
    q_measured: np.ndarray  # rad | m, MuJoCo's mean configuration in the steady window
    torque: np.ndarray  # N m | N, MuJoCo's actuator forces, steady-window mean
    torque_std: np.ndarray  # N m | N, their standard deviation in the window
    predicted: np.ndarray  # N m | N, statics.joint_loads at q_press with the task's wrench
    model_at_state: np.ndarray  # N m | N, joint_loads at q_measured with the measured wrench
    effort: np.ndarray  # N m | N, effort limits
    wrench: np.ndarray  # N, N m: the F/T sensor's mean (statics.py convention, base axes)
    contact: np.ndarray  # N, N m: the same from MuJoCo's contact list (independent check)
    force_target: float  # N
    approach_clearance: float  # m, tip vs surface plane during the move (nan: no move)
    move_time: float  # s, duration of the move q_s -> q_p
    saturated: bool  # an actuator was at its force limit in the steady window
    times: np.ndarray  # s, the log's times (every ``log_every`` steps)
    torque_log: np.ndarray  # N m | N, actuator forces (rows: times)
    force_log: np.ndarray  # N, measured force along the press axis (rows: times)

    @property
    def utilization(self) -> np.ndarray:
        """|torque| / effort limit (fraction)."""
        return np.abs(self.torque) / self.effort

    @property
    def difference(self) -> np.ndarray:
        """MuJoCo's torque minus the predicted load (N m | N)."""
        return self.torque - self.predicted


def move_trajectory(
    q0: np.ndarray, q1: np.ndarray, vmax: np.ndarray, speed: float, min_time: float = 0.0
):
    """(duration s, r(t)): a quintic rest-to-rest move q0 -> q1 whose peak speed
    (15/8 |dq| / T) is at most ``speed`` x vmax on every joint, lasting at least ``min_time``
    (s); T = 0 when q0 == q1."""
    dq = q1 - q0
    limit = speed * np.where(np.isfinite(vmax) & (vmax > 0), vmax, 1.0)
    T = float(np.max(15.0 / 8.0 * np.abs(dq) / limit)) if dq.size else 0.0
    if T > 0:
        T = max(T, min_time)

    def at(t: float) -> np.ndarray:
        if T <= 0 or t >= T:
            return q1.copy()
        x = max(t, 0.0) / T
        return q0 + dq * (10 * x**3 - 15 * x**4 + 6 * x**5)

    return T, at


def _withdrawn(sim: SimRobot, loop: ForceLoop, q: np.ndarray, dist: float) -> np.ndarray:
    """q moved back ``dist`` (m) along the press axis, orientation held (MuJoCo's Jacobian)."""
    for _ in range(STANDOFF_STEPS):
        sim.set_q(q)
        q = q + loop.joint_step(-dist / STANDOFF_STEPS)
    return q


def _full(sim: SimRobot, q_free: np.ndarray) -> np.ndarray:
    return np.concatenate([q_free, [sim.held[j] for j in sim.joint_names[sim.n_free :]]])


def _plane_distance(sim: SimRobot, surface: Surface, radius: float) -> float:
    p = sim.data.geom_xpos[sim.tip_geom]
    return float(np.dot(p - surface.point, surface.normal)) - radius


class _Recorder:
    """The log of a run: every ``every`` steps the time, torques and force; the steady window."""

    def __init__(self, every: int) -> None:
        self.every = every
        self.rows: Dict[str, List] = {"t": [], "tau": [], "f": []}
        self.window: Dict[str, List] = {"tau": [], "q": [], "w": [], "c": [], "sat": []}

    def log(self, k: int, t: float, tau: np.ndarray, f: float) -> None:
        if k % self.every == 0:
            self.rows["t"].append(t)
            self.rows["tau"].append(tau)
            self.rows["f"].append(f)

    def steady(self, sim: SimRobot, tau: np.ndarray, effort: np.ndarray) -> None:
        self.window["tau"].append(tau)
        self.window["q"].append(sim.q()[: sim.n_free])
        self.window["w"].append(ft_wrench(sim))
        self.window["c"].append(contact_wrench(sim))
        self.window["sat"].append(bool(np.any(np.abs(tau) >= effort * (1 - 1e-9))))


def _simulate_move(sim, servos, ref_at, T: float, surface: Surface, s: SimSettings, rec) -> float:
    """Steps the move and the settling; returns the tip's smallest plane distance (m)."""
    clearance = float("inf")
    steps = int(round((T + s.settle_time) / s.timestep))
    for k in range(steps):
        t = k * s.timestep
        servos.command(ref_at(t))
        mujoco.mj_step(sim.model, sim.data)
        clearance = min(clearance, _plane_distance(sim, surface, s.tip_radius))
        rec.log(k, t, servos.torques()[: sim.n_free], 0.0)
    return clearance


def _simulate_press(sim, servos, loop: ForceLoop, ref, t0: float, s: SimSettings, rec) -> None:
    """Steps the press: approach, ramp, hold; the last ``average_time`` is the steady window."""
    duration = 2 * s.standoff / s.approach_speed + s.ramp_time + s.hold_time
    steps = int(round(duration / s.timestep))
    window = int(round(s.average_time / s.timestep))
    effort = servos.effort[: sim.n_free]
    for k in range(steps):
        t = k * s.timestep
        ref = loop.step(ref, t)
        servos.command(ref, loop.contact_load())
        mujoco.mj_step(sim.model, sim.data)
        tau = servos.torques()[: sim.n_free]
        rec.log(k, t0 + t, tau, loop.force())
        if k >= steps - window:
            rec.steady(sim, tau, effort)


def press(
    robot: "RobotModel",
    position: np.ndarray,
    direction: np.ndarray,
    q_start: np.ndarray,
    q_press: np.ndarray,
    settings: Optional[SimSettings] = None,
    log_every: int = 10,
) -> PressRun:
    """One run (module docstring). ``position``: the task's TCP position (m, base axes);
    ``direction``: the way the tool pushes (base axes, any length); q's over the free joints."""
    s = (settings or SimSettings()).check()
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    R, p0 = robot.oMb.rotation, robot.oMb.translation
    point = p0 + R @ np.asarray(position, dtype=float) + s.tip_radius * (R @ d)
    surface = Surface(point=point, normal=-(R @ d))
    sim = build(robot, s, surface)
    loop = ForceLoop(sim, s, d)
    target = _withdrawn(sim, loop, _full(sim, np.asarray(q_press, float)), s.standoff)
    start = _full(sim, np.asarray(q_start, float))
    sim.surface_contact(False)
    sim.set_q(start)
    servos = JointServos(sim, s)
    servos.set_gains()
    vmax = _velocity_limits(robot, sim)
    T, ref_at = move_trajectory(start, target, vmax, s.move_speed, s.min_move_time)
    rec = _Recorder(log_every)
    clearance = _simulate_move(sim, servos, ref_at, T, surface, s, rec)
    sim.surface_contact(True)
    _simulate_press(sim, servos, loop, target, T + s.settle_time, s, rec)
    return _result(robot, q_press, direction, s, rec, T, clearance, servos.effort[: sim.n_free])


def _velocity_limits(robot: "RobotModel", sim: SimRobot) -> np.ndarray:
    """URDF velocity limits of ``sim.joint_names`` (rad/s | m/s; inf where none)."""
    m = robot.pin_model
    out = []
    for name in sim.joint_names:
        if m.existJointName(name):
            j = m.getJointId(name)
            v = float(m.velocityLimit[m.joints[j].idx_v])
            out.append(v if v > 0 else np.inf)
        else:
            out.append(np.inf)
    return np.array(out)


def _result(robot, q_press, direction, s: SimSettings, rec: _Recorder, T, clearance, effort):
    w_task = np.r_[s.force_target * np.asarray(direction) / np.linalg.norm(direction), 0, 0, 0]
    win = {k: np.array(v) for k, v in rec.window.items()}
    q_meas = win["q"].mean(axis=0)
    wrench = win["w"].mean(axis=0)
    return PressRun(
        q_press=np.asarray(q_press, float),
        q_measured=q_meas,
        torque=win["tau"].mean(axis=0),
        torque_std=win["tau"].std(axis=0),
        predicted=joint_loads(robot, q_press, w_task),
        model_at_state=joint_loads(robot, q_meas, wrench),
        effort=np.asarray(effort, float),
        wrench=wrench,
        contact=win["c"].mean(axis=0),
        force_target=s.force_target,
        approach_clearance=float(clearance) if T > 0 else float("nan"),
        move_time=float(T),
        saturated=bool(win["sat"].any()),
        times=np.array(rec.rows["t"]),
        torque_log=np.array(rec.rows["tau"]),
        force_log=np.array(rec.rows["f"]),
    )
