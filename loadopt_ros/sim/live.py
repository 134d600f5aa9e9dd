"""The simulated robot as a live process steps it (ROS-free; the ROS node is
``loadopt_ros/ros/sim_robot.py``): commands in, joint states and the F/T reading out.

``LiveRobot(scenario)`` builds the scenario's robot (``scenarios``) with its surface at the
scenario's press pose and stands it at the scenario's start, 3 mm withdrawn. Commands:

- ``command_positions(q)``: the free joints' reference (rad | m, model order), held;
- ``command_trajectory(times, P, V)``: a trajectory from now (cubic Hermite, as a
  JointTrajectoryController samples positions and velocities; ``path_run.hermite``); the
  surface's contacts are off until it has ended and settled (``settle_time``), as in the runs;
- ``tilt_surface(angle, axis)``: turns the surface about the tip's centre at the task pose
  (rad; ``default_turn_axis``): the contact normal, and with it the force, turns;
- ``set_force(F)``: the force loop's target along the scenario's press axis (N); 0 switches the
  loop off and withdraws the tool ``standoff`` from the commanded pose (as it stands at the
  start) until the next command, which is then followed as given.

``advance(dt)`` steps MuJoCo by dt (s). Readings: ``joint_state()`` (names, positions,
velocities, efforts = MuJoCo's actuator forces, N m | N) and ``sensor_wrench()``: the F/T
sensor's reading as a sensor reports it, the wrench the environment exerts on the tool (N, N m;
base axes, about the TCP) = minus the task convention's w.
"""

from dataclasses import replace
from typing import List, Optional, Tuple

import mujoco
import numpy as np

from .force_loop import ForceLoop, ft_wrench
from .mjmodel import Surface, build
from .path_run import hermite
from .runs import _full, _withdrawn
from .scenarios import scenario_task
from .servo import JointServos
from .settings import SimSettings


def default_turn_axis(direction) -> np.ndarray:
    """The axis a scenario's surface turns about (base axes): base x, or base z when the press
    axis is along x."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    return np.array([0.0, 0.0, 1.0]) if abs(d[0]) > 0.9 else np.array([1.0, 0.0, 0.0])


class LiveRobot:
    """A scenario's robot stepped on demand (module docstring)."""

    def __init__(self, scenario: str, settings: Optional[SimSettings] = None) -> None:
        sc, self.model, task = scenario_task(scenario)
        s = (settings or SimSettings(force_target=sc.force)).check()
        d = np.asarray(sc.direction, dtype=float)
        self.d = d / np.linalg.norm(d)
        R, p0 = self.model.oMb.rotation, self.model.oMb.translation
        self.centre = p0 + R @ task.position  # m, world: the tip sphere's centre at the task pose
        point = self.centre + s.tip_radius * (R @ self.d)
        self.sim = build(self.model, s, Surface(point=point, normal=-(R @ self.d)))
        self.loop = ForceLoop(self.sim, s, self.d)
        assert task.q_init is not None
        q = _withdrawn(self.sim, self.loop, _full(self.sim, task.q_init), s.standoff)
        self.sim.set_q(q)
        self.servos = JointServos(self.sim, s)
        self.servos.set_gains()
        self.settings = s
        self.time = 0.0
        self._hold = _full(self.sim, task.q_init)
        self.loop.offset = -s.standoff
        # (start time s, sampler, duration s) of the trajectory being followed
        self._traj: Optional[Tuple[float, object, float]] = None
        self.force_target = 0.0

    @property
    def free_joints(self) -> List[str]:
        return list(self.model.joint_names)

    def command_positions(self, q: np.ndarray) -> None:
        """Hold the free joints at q (rad | m, model order); raises ValueError on a bad length
        or value, naming it."""
        q = np.asarray(q, dtype=float).ravel()
        if q.size != self.model.nq or not np.all(np.isfinite(q)):
            raise ValueError(
                f"a joint command needs {self.model.nq} finite values (the free joints "
                f"{self.free_joints}), got {q.tolist()[:8]}"
            )
        self._traj = None
        self._hold = _full(self.sim, q)
        if self.force_target == 0:
            self.loop.offset = 0.0  # not pressing: the command itself, not withdrawn

    def command_trajectory(self, times: np.ndarray, P: np.ndarray, V: np.ndarray) -> None:
        """Follow the points (times s from now, strictly increasing; P, V rows over the free
        joints) from now on."""
        times = np.asarray(times, dtype=float)
        if len(times) == 0 or np.any(np.diff(times) <= 0):
            raise ValueError("a trajectory needs points with strictly increasing times")
        P = np.array([_full(self.sim, p) for p in np.asarray(P, dtype=float)])
        extra = P.shape[1] - self.model.nq
        V = np.hstack((np.asarray(V, dtype=float), np.zeros((len(P), extra))))
        self._traj = (self.time, hermite(times, P, V), float(times[-1]))
        self._hold = P[-1].copy()
        self.sim.surface_contact(False)  # a joint-space move may cross the surface (runs.py)
        if self.force_target == 0:
            self.loop.offset = 0.0

    def set_force(self, force: float) -> None:
        """The force loop's target (N, >= 0 and finite; 0: off)."""
        if not (np.isfinite(force) and 0 <= force <= 1000):
            raise ValueError(f"force target must be in [0, 1000] N, got {force!r}")
        if force > 0 and self.force_target == 0:
            self.loop.contact_time = None  # approach, then ramp, as in the runs
        if force == 0:
            self.loop.offset = -self.settings.standoff  # off: the tool withdraws
        self.force_target = float(force)
        self.loop.settings = replace(self.settings, force_target=max(force, 1e-9))

    def tilt_surface(self, angle: float, axis_base: np.ndarray) -> np.ndarray:
        """Turns the surface by ``angle`` (rad) from the scenario's, about ``axis_base`` (base
        axes, perpendicular to the press axis) through the tip sphere's centre: the tip stays
        on the face, the contact normal (and so the force on a frictionless face) turns by
        ``angle``; the force loop presses along the new normal. Returns the new press axis
        (unit, base axes)."""
        if not np.isfinite(angle) or abs(angle) > 0.5 * np.pi:
            raise ValueError(f"surface tilt must be within +-pi/2 rad, got {angle!r}")
        a = np.asarray(axis_base, dtype=float)
        a = a - (a @ self.d) * self.d
        if np.linalg.norm(a) < 1e-9:
            raise ValueError(f"tilt axis {axis_base!r} is along the press axis")
        a = a / np.linalg.norm(a)
        # Rodrigues: the press axis turned about a
        d = self.d * np.cos(angle) + np.cross(a, self.d) * np.sin(angle)
        R = self.sim.base_rotation()
        s = self.settings
        self.sim.place_surface(self.centre + s.tip_radius * (R @ d), -(R @ d), s.surface_thickness)
        self.loop.d_base = d
        return d

    def _reference(self) -> Tuple[np.ndarray, np.ndarray]:
        if self._traj is None:
            return self._hold, np.zeros_like(self._hold)
        t0, at, duration = self._traj
        if self.time - t0 > duration + self.settings.settle_time:
            self._traj = None  # arrived and settled: the surface is there again
            self.sim.surface_contact(True)
            return self._hold, np.zeros_like(self._hold)
        return at(self.time - t0)  # type: ignore[operator]

    def advance(self, dt: float) -> None:
        """Steps MuJoCo by dt (s, rounded to whole steps)."""
        s = self.settings
        for _ in range(max(1, int(round(dt / s.timestep)))):
            r, rd = self._reference()
            pressing = self.force_target > 0
            if pressing:
                self.loop.step(r, self.time)
            offset = self.loop.joint_step(self.loop.offset)
            contact = self.loop.contact_load() if pressing else None
            self.servos.command(r + offset, contact, rd)
            mujoco.mj_step(self.sim.model, self.sim.data)
            self.time += s.timestep

    def joint_state(self) -> Tuple[List[str], np.ndarray, np.ndarray, np.ndarray]:
        """(names, positions rad | m, velocities rad/s | m/s, efforts N m | N) of every joint."""
        return (
            list(self.sim.joint_names),
            self.sim.q(),
            self.sim.qd(),
            self.servos.torques(),
        )

    def sensor_wrench(self) -> np.ndarray:
        """The environment's wrench on the tool (N, N m; base axes, about the TCP)."""
        return -ft_wrench(self.sim)
