"""A follow session: the stream checks around the cycle, the command it holds, its status.

``FollowSession.cycle(inputs)`` runs one cycle (``CycleInputs``: the cycle time, the latest
joint_states, pose and wrench with their arrival times) and returns a ``Cycle`` (the command and
the status). The rules (docs/online.md "Bad streams"):

- The cycle integrates its own last command (``q_ref``), so that a position controller's lag does
  not slow the loop; it takes the measured joint_states at the start and whenever a joint
  differs from ``q_ref`` by more than ``resync_tolerance`` + v_max (age + LAG_CYCLES dt) (a
  robot that did not follow; the command may lead joint_states of age ``age`` by that much).
- A cycle HOLDS (the command stays the last safe one; ``Cycle.held``, ``reason`` says why)
  when joint_states are missing, stale (older than ``joint_states_timeout``) or bad; when the
  pose is missing or bad (NaN, a frame not in the model, a moving frame, not a unit
  quaternion); when the wrench is missing, stale (``wrench_timeout``) or bad; or when the step
  itself is not finite. Before the first good cycle there is no command (``q`` None).
- A wrench that overloads a joint is no error: the cycle goes on (the least load it can reach is
  what helps) and ``overloaded`` names the joints.
- ``switch_to(q)``: move along the self-motion towards q (a better branch's configuration from
  the global view, global_view.py) with the objective ``target``; the switch ends when q is
  reached (``SWITCH_DONE`` rad | m), or is given up when the distance has not shrunk by
  ``SWITCH_PROGRESS`` within ``SWITCH_STALL`` s (q is on another branch: not reachable while
  holding the pose); then the load objective resumes.

Everything a cycle depends on is in ``CycleInputs`` and ``SessionState`` (``state()`` /
``restore()``), never the wall clock: replay.py runs the logged cycles again and gets the same
commands.
"""

import time
from dataclasses import asdict, dataclass
from typing import NamedTuple, Optional

import numpy as np

from .follower import Follower
from .settings import FollowSettings
from .streams import PoseInput, StreamError, WrenchInput, joint_positions, pose_in_base
from .streams import tool_wrench

LAG_CYCLES = 5  # cycles a position controller and the network may lag the command by
SWITCH_DONE = 1e-3
SWITCH_PROGRESS = 0.01
SWITCH_STALL = 1.0


class CycleInputs(NamedTuple):
    """What one cycle sees (times in s on the session's clock)."""

    t: float
    joint_names: tuple = ()
    joint_positions: tuple = ()
    joint_time: float = float("nan")
    pose: Optional[PoseInput] = None
    wrench: Optional[WrenchInput] = None


@dataclass
class SessionState:
    """The session's memory between cycles (rad | m, s)."""

    q_ref: Optional[list] = None  # last command
    cycles: int = 0
    held: int = 0  # cycles that held
    switch_target: Optional[list] = None
    switch_best: float = float("inf")
    switch_since: float = 0.0


class Cycle(NamedTuple):
    """One cycle's command and status (units as ``follower.Step``)."""

    q: Optional[np.ndarray]  # the command (None: nothing to command yet)
    held: bool
    reason: str  # why it held, or what else to know ("" when nothing)
    mode: str  # "follow" | "hold" | "switch" | "wait"
    cost: float
    at_optimum: bool
    active: str
    position_error: float
    rotation_error: float
    overloaded: tuple
    tracking_error: float  # max |q_measured - q_ref| (rad | m)
    wrench: Optional[np.ndarray]  # the solver's w used (N, N m)
    tau: Optional[np.ndarray]
    compute_time: float  # s of this cycle's computation, wall clock (not part of replay)
    cpu_time: float = 0.0  # s of CPU time of the cycle's thread (what a loaded machine hides)


class FollowSession:
    """One follow session over a ``Follower`` (the task options) and its settings."""

    def __init__(
        self,
        model,
        options,
        settings: Optional[FollowSettings] = None,
        measured_wrench: bool = True,
    ):
        self.model = model
        self.settings = settings or FollowSettings()
        self.follower = Follower(model, options, self.settings)
        self.measured_wrench = bool(measured_wrench)
        self._state = SessionState()
        self.switch_note = ""

    # ------------------------------------------------------------------ state
    def state(self) -> dict:
        """The session's state as plain values (the log keeps it; ``restore`` takes it)."""
        return asdict(self._state)

    def restore(self, state: dict) -> None:
        self._state = SessionState(**state)

    @property
    def q_ref(self) -> Optional[np.ndarray]:
        return None if self._state.q_ref is None else np.array(self._state.q_ref)

    def switch_to(self, q_target, t: float) -> None:
        """Start moving along the self-motion towards q_target (rad | m, model order)."""
        s = self._state
        s.switch_target = [float(v) for v in np.asarray(q_target, dtype=float)]
        s.switch_best, s.switch_since = float("inf"), float(t)

    @property
    def switching(self) -> bool:
        return self._state.switch_target is not None

    # ------------------------------------------------------------------ the cycle
    def cycle(self, inp: CycleInputs) -> Cycle:
        t0, c0 = time.perf_counter(), time.thread_time()
        s = self._state
        s.cycles += 1
        try:
            out = self._cycle(inp)
        except StreamError as exc:
            out = self._hold(str(exc))
        if out.held:
            s.held += 1
        return out._replace(
            compute_time=time.perf_counter() - t0, cpu_time=time.thread_time() - c0
        )

    def _checked(self, inp: CycleInputs):
        """(q_measured, pose position, quaternion, joint_states age) of good inputs, or the
        reason to hold (str); StreamError for a bad value."""
        cfg = self.settings
        if not len(inp.joint_names):
            return "no joint_states received"
        age = inp.t - inp.joint_time
        if not age <= cfg.joint_states_timeout:
            return (
                f"joint_states stopped: the last is {age:.3f} s old > "
                f"joint_states_timeout {cfg.joint_states_timeout:g} s"
            )
        q_meas = joint_positions(inp.joint_names, inp.joint_positions, self.model.joint_names)
        if inp.pose is None:
            return "no pose received"
        p, quat = pose_in_base(self.model, inp.pose)
        if inp.wrench is None:
            return "no wrench received"
        w_age = inp.t - inp.wrench.time
        if not w_age <= cfg.wrench_timeout:
            return (
                f"wrench stale: the last is {w_age:.3f} s old > wrench_timeout "
                f"{cfg.wrench_timeout:g} s"
            )
        return q_meas, p, quat, age

    def _cycle(self, inp: CycleInputs) -> Cycle:
        cfg, s = self.settings, self._state
        checked = self._checked(inp)
        if isinstance(checked, str):
            return self._hold(checked)
        q_meas, p, quat, age = checked
        q = self.q_ref
        notes = []
        tracking = 0.0 if q is None else float(np.max(np.abs(q_meas - q)))
        # the command may run ahead of joint_states that are ``age`` old by the joints' speed
        lead = self.follower.vmax * (max(age, 0.0) + LAG_CYCLES * cfg.dt)
        if q is None or np.any(np.abs(q_meas - q) > cfg.resync_tolerance + lead):
            if q is not None:
                notes.append(f"resynchronised to joint_states ({tracking:.3g} off the command)")
            q = q_meas
        w = tool_wrench(self.model, q, inp.wrench, self.measured_wrench)
        self.follower.set_target(p, quat)
        mode, objective, target = "follow", None, None
        if s.switch_target is not None:
            mode, objective, target = "switch", "target", np.array(s.switch_target)
        step = self.follower.step(q, w, objective, target)
        if not np.all(np.isfinite(step.q_next)):
            return self._hold("the step is not finite (numerical failure); holding")
        if mode == "switch":
            notes.append(self._switch_progress(step.q_next, inp.t))
        if step.overloaded:
            notes.append(
                f"effort limit exceeded at {list(step.overloaded)}: cannot hold the "
                "wrench within the limits here; reducing the load as far as it goes"
            )
        if step.pose_limited:
            notes.append("the pose correction is limited by the joint velocity or a constraint")
        s.q_ref = [float(v) for v in step.q_next]
        return Cycle(
            step.q_next,
            False,
            "; ".join(n for n in notes if n),
            mode,
            step.cost,
            step.at_optimum and mode == "follow",
            step.active,
            step.position_error,
            step.rotation_error,
            step.overloaded,
            tracking,
            w,
            step.tau,
            0.0,
        )

    def _switch_progress(self, q_next, t) -> str:
        s = self._state
        dist = float(np.max(np.abs(q_next - np.array(s.switch_target))))
        if dist <= SWITCH_DONE:
            s.switch_target = None
            self.switch_note = "switch done: the proposed configuration is reached"
            return self.switch_note
        if dist < s.switch_best - SWITCH_PROGRESS:
            s.switch_best, s.switch_since = dist, t
        elif t - s.switch_since > SWITCH_STALL:
            s.switch_target = None
            self.switch_note = (
                f"switch given up: {dist:.3g} rad | m from the proposal with no progress for "
                f"{SWITCH_STALL:g} s (another self-motion branch: not reachable holding the pose)"
            )
            return self.switch_note
        return f"switching: {dist:.3g} rad | m to go"

    def _hold(self, why: str) -> Cycle:
        q = self.q_ref
        mode = "wait" if q is None else "hold"
        text = why if q is None else f"holding the last command: {why}"
        nan = float("nan")
        return Cycle(q, True, text, mode, nan, False, "", nan, nan, (), nan, None, None, 0.0)
