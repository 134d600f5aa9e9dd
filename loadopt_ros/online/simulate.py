"""A simulated position-controlled robot and input streams, for the tests, the benchmark and the
picture of docs/online.md (no ROS).

``PositionRobot``: joint positions that follow each command after ``lag`` cycles (0: reached by
the next cycle, as an ideal forward position controller). ``run``: a session driven by a pose and
a wrench given as functions of time, one cycle per dt, returning every cycle's command, cost and
errors (``Trace``).
"""

from typing import Callable, List, NamedTuple, Optional, Sequence

import numpy as np

from ..arrays import ArrayLike
from .session import Cycle, CycleInputs, FollowSession
from .streams import PoseInput, WrenchInput


class PositionRobot:
    """Joint positions (rad | m) that take each command ``lag`` cycles later."""

    def __init__(self, joint_names: Sequence[str], q0: ArrayLike, lag: int = 0) -> None:
        self.joint_names = tuple(joint_names)
        self.q = np.asarray(q0, dtype=float).copy()
        self._queue: List[np.ndarray] = []
        self.lag = int(lag)

    def command(self, q: Optional[ArrayLike]) -> None:
        if q is None:
            return
        self._queue.append(np.asarray(q, dtype=float).copy())
        while len(self._queue) > self.lag:
            self.q = self._queue.pop(0)


class Trace(NamedTuple):
    """Per cycle (k cycles): times (s), commands and measured positions (k x n, rad | m), costs,
    pose errors (m, rad), whether it held, and the cycles themselves."""

    t: np.ndarray
    q: np.ndarray
    cost: np.ndarray
    position_error: np.ndarray
    rotation_error: np.ndarray
    held: np.ndarray
    cycles: List[Cycle]
    inputs: List[CycleInputs]


def run(
    session: FollowSession,
    robot: PositionRobot,
    duration: float,
    pose: Callable[[float], Optional[PoseInput]],
    wrench: Callable[[float], Optional[WrenchInput]],
    joint_states: Optional[Callable[[float], bool]] = None,
) -> Trace:
    """Run ``session`` for ``duration`` s at its rate. ``pose(t)`` / ``wrench(t)`` give the
    latest stream value at t (None: none yet); ``joint_states(t)`` false: the robot's
    joint_states stop arriving (default: always). The robot takes every command."""
    dt = session.settings.dt
    steps = int(round(duration / dt))
    js_time = float("nan")
    js_q = robot.q.copy()
    out_t, out_q, cost, pe, re, held, cycles, inputs = [], [], [], [], [], [], [], []
    for k in range(steps):
        t = k * dt
        if joint_states is None or joint_states(t):
            js_time, js_q = t, robot.q.copy()
        inp = CycleInputs(t, robot.joint_names, tuple(js_q.tolist()), js_time, pose(t), wrench(t))
        c = session.cycle(inp)
        robot.command(c.q)
        out_t.append(t)
        out_q.append(robot.q.copy())
        cost.append(c.cost)
        pe.append(c.position_error)
        re.append(c.rotation_error)
        held.append(c.held)
        cycles.append(c)
        inputs.append(inp)
    return Trace(
        np.array(out_t),
        np.array(out_q),
        np.array(cost),
        np.array(pe),
        np.array(re),
        np.array(held),
        cycles,
        inputs,
    )


def constant_pose(
    frame: str, position: Sequence[float], orientation: Sequence[float]
) -> Callable[[float], PoseInput]:
    """A pose stream that sends one value at t = 0."""
    value = (frame, tuple(position), tuple(orientation))
    return lambda t: PoseInput(*value, 0.0)


def line_pose(
    frame: str,
    start: ArrayLike,
    end: ArrayLike,
    speed: float,
    orientation: Sequence[float],
) -> Callable[[float], PoseInput]:
    """A pose stream moving from ``start`` to ``end`` (m) at ``speed`` (m/s), sent every cycle."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    length = float(np.linalg.norm(end - start))

    def pose(t: float) -> PoseInput:
        s = min(1.0, speed * t / length) if length > 0 else 1.0
        return PoseInput(frame, tuple(start + s * (end - start)), tuple(orientation), t)

    return pose


def step_wrench(
    frame: str,
    before: Sequence[float],
    after: Sequence[float],
    t_step: float,
    period: float = 0.01,
) -> Callable[[float], WrenchInput]:
    """A wrench stream (N, N m: [F; M] in ``frame``) sent every ``period`` s, stepping from
    ``before`` to ``after`` at ``t_step``."""

    def wrench(t: float) -> WrenchInput:
        ts = np.floor(t / period) * period
        v = before if ts < t_step else after
        return WrenchInput(frame, tuple(v[:3]), tuple(v[3:]), ts)

    return wrench
