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
- Every command goes through ``limiter.CommandLimiter`` (velocity and acceleration limits and
  braking before the joint limits) from the previous command: a resynchronisation ramps to the
  measured position, a hold or a stop brakes at the acceleration limit instead of stopping dead.
- UNREACHABLE (``mode`` "unreachable", the command brakes and holds) when the commanded position
  lies outside the arm's reach sphere (reach.py), or the held pose error stays above
  ``STALL_POSITION`` m / ``STALL_ROTATION`` rad without shrinking by ``STALL_PROGRESS`` for
  ``STALL_TIME`` s (the arm is at the nearest it gets); a new target ends it.
- ``at_optimum`` also needs the pose reached (within ``STALL_POSITION`` and ``STALL_ROTATION``).
- ``switch_to(q)``: move along the self-motion towards q (a better branch's configuration from
  the global view, global_view.py) with the objective ``target``; the switch ends when q is
  reached (``SWITCH_DONE`` rad | m), or is given up when the distance has not shrunk by
  ``SWITCH_PROGRESS`` within ``SWITCH_STALL`` s (q is on another branch: not reachable while
  holding the pose); then the load objective resumes. ``may_switch_to`` refuses a new switch
  towards (nearly) the configuration given up while the pose and the wrench stay the same.

Everything a cycle depends on is in ``CycleInputs`` and ``SessionState`` (``state()`` /
``restore()``), never the wall clock: replay.py runs the logged cycles again and gets the same
commands.
"""

import math
import operator
import time
from dataclasses import asdict
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Tuple, Union

import numpy as np

from ..arrays import ArrayLike
from .cycle_data import Cycle, CycleInputs, SessionState
from .follower import Follower
from .limiter import CommandLimiter
from .reach import reach_sphere
from .settings import FollowSettings
from .streams import StreamError, joint_positions, pose_in_base
from .streams import tool_wrench

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..task import LoadTask

# good inputs of a cycle: (q measured, pose position m, quaternion x y z w, joint_states age s)
Checked = Tuple[np.ndarray, np.ndarray, np.ndarray, float]

LAG_CYCLES = 5  # cycles a position controller and the network may lag the command by
SWITCH_DONE = 1e-3
SWITCH_PROGRESS = 0.01
SWITCH_STALL = 1.0
STALL_POSITION = 1e-3  # m
STALL_ROTATION = 1e-2  # rad
STALL_PROGRESS = 0.05  # the relative shrink of the pose error that counts as progress
STALL_TIME = 1.0  # s
TARGET_CHANGE = 1e-6  # m | rad: a target that moves by more is a new one
# a given-up switch is not tried again towards a configuration within GIVEN_UP_RADIUS (rad | m)
# of it until the pose moves by TASK_POSE (m | quaternion components) or the wrench by TASK_WRENCH
GIVEN_UP_RADIUS = 0.05
TASK_POSE = 1e-3
TASK_WRENCH = 0.5  # N | N m


class FollowSession:
    """One follow session over a ``Follower`` (the task options) and its settings."""

    def __init__(
        self,
        model: "RobotModel",
        options: "LoadTask",
        settings: Optional[FollowSettings] = None,
        measured_wrench: bool = True,
    ) -> None:
        self.model = model
        self.settings = settings or FollowSettings()
        self.follower = Follower(model, options, self.settings)
        self.measured_wrench = bool(measured_wrench)
        self._state = SessionState()
        self.switch_note = ""
        f = self.follower
        vmax = f.vmax
        self.limiter = CommandLimiter(
            vmax, self.settings.joint_accelerations(model), f.lo, f.hi, self.settings.dt
        )
        self.reach = reach_sphere(model)
        # (q, task key) of the last switch given up
        self.given_up: Optional[Tuple[np.ndarray, Optional[np.ndarray]]] = None
        # (position, quaternion, wrench) of the last cycle that stepped
        self._task: Optional[Tuple[np.ndarray, np.ndarray, np.ndarray]] = None
        # (q_ref, its array, d_prev, its array)
        self._arrays: Tuple[
            Optional[List[float]],
            Optional[np.ndarray],
            Optional[List[float]],
            Optional[np.ndarray],
        ] = (None, None, None, None)
        # the follower's target orientation (set when it changes)
        self._target_quat: Optional[List[float]] = None
        self._lag_time = LAG_CYCLES * self.settings.dt  # s
        self._vmax_list = f.vmax.tolist()  # rad/s | m/s (the resync test in plain floats)
        held = set(int(k) for k in f.man.fixed)
        self._position_held = {0, 1, 2} <= held

    # ------------------------------------------------------------------ state
    def state(self) -> Dict[str, Any]:
        """The session's state as plain values (the log keeps it; ``restore`` takes it)."""
        return asdict(self._state)

    def restore(self, state: Dict[str, Any]) -> None:
        self._state = SessionState(**state)

    @property
    def q_ref(self) -> Optional[np.ndarray]:
        q = self._as_arrays()[0]
        return None if q is None else q.copy()

    def _as_arrays(self) -> Tuple[Optional[np.ndarray], Optional[np.ndarray]]:
        """(q_ref, d_prev) of the state as arrays (None where the state has none), made once
        per command (the state keeps plain lists; these are read-only views of them)."""
        s, (q_list, q, d_list, d) = self._state, self._arrays
        if q_list is not s.q_ref or d_list is not s.d_prev:
            q = None if s.q_ref is None else np.array(s.q_ref)
            d = None if s.d_prev is None else np.array(s.d_prev)
            for a in (q, d):
                if a is not None:
                    a.flags.writeable = False
            self._arrays = (s.q_ref, q, s.d_prev, d)
        return q, d

    @property
    def _task_key(self) -> Optional[np.ndarray]:
        """Position, quaternion, wrench of the last cycle that stepped (14 values)."""
        return None if self._task is None else np.concatenate(self._task)

    def switch_to(self, q_target: ArrayLike, t: float) -> None:
        """Start moving along the self-motion towards q_target (rad | m, model order)."""
        s = self._state
        s.switch_target = [float(v) for v in np.asarray(q_target, dtype=float)]
        s.switch_best, s.switch_since = float("inf"), float(t)

    def may_switch_to(self, q_target: ArrayLike) -> str:
        """Returns "" if a switch towards q_target may start, else why not: one towards (nearly)
        the same configuration was given up and the task (pose, wrench) has not changed since."""
        if self.given_up is None or self._task_key is None:
            return ""
        q_given, key = self.given_up
        if float(np.max(np.abs(np.asarray(q_target) - q_given))) > GIVEN_UP_RADIUS:
            return ""
        d = np.abs(self._task_key - key)
        if np.any(d[:7] > TASK_POSE) or np.any(d[7:] > TASK_WRENCH):
            return ""
        return (
            "a switch towards this configuration was given up at this pose and wrench; not "
            "tried again until the task changes"
        )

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
        except (np.linalg.LinAlgError, FloatingPointError, OverflowError) as exc:
            out = self._hold(f"numerical failure ({type(exc).__name__}: {exc}); holding")
        if out.held:
            s.held += 1
        # the two times in place of the last two fields (Cycle._replace costs more)
        return Cycle(*out[:-2], time.perf_counter() - t0, time.thread_time() - c0)

    def stop(self) -> Optional[Cycle]:
        """One braking command towards a stop (the end of a session: cancel, duration, shutdown),
        or None when the last command already stopped (or there is none)."""
        s = self._state
        if s.q_ref is None or s.d_prev is None or self.limiter.stopped(s.d_prev):
            return None
        return self._hold("stopping")

    def _checked(self, inp: CycleInputs) -> Union[str, Checked]:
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
        p_age = inp.t - inp.pose.time
        if cfg.pose_timeout > 0 and not p_age <= cfg.pose_timeout:
            return (
                f"pose stream stopped: the last is {p_age:.3f} s old > pose_timeout "
                f"{cfg.pose_timeout:g} s"
            )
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

    def _start_point(
        self, q_meas: np.ndarray, q: np.ndarray, off: List[float], age: float, notes: List[str]
    ) -> np.ndarray:
        """The configuration the step starts from: the last command q, or the measured one at the
        start and when the robot did not follow (a resynchronisation, said in ``notes``); off:
        |q_meas - q| per joint (rad | m)."""
        if self._state.q_ref is None:
            return q_meas
        # the command may run ahead of joint_states that are ``age`` old by the joints' speed
        # (plain floats over the joints: the same products and sums as in arrays)
        lag, tol = (age if age > 0.0 else 0.0) + self._lag_time, self.settings.resync_tolerance
        if any([o > tol + v * lag for o, v in zip(off, self._vmax_list)]):
            notes.append(
                f"resynchronised to joint_states ({max(off):.3g} off the command; "
                "the command ramps there within the limits)"
            )
            return q_meas
        return q

    def _cycle(self, inp: CycleInputs) -> Cycle:
        s = self._state
        checked = self._checked(inp)
        if isinstance(checked, str):
            return self._hold(checked)
        q_meas, p, quat, age = checked
        self._new_target(p, quat, inp.t)
        why = s.unreachable or self._outside_reach(p)
        if why:
            return self._hold(why, "unreachable")
        notes: List[str] = []
        q_prev = q_meas if s.q_ref is None else self._as_arrays()[0]
        assert q_prev is not None and inp.wrench is not None  # _checked: both are there
        # |q_meas - q_prev| per joint (0 at the first command, which starts from q_meas)
        off = [abs(a - b) for a, b in zip(q_meas.tolist(), s.q_ref or q_meas.tolist())]
        tracking = max(off)
        q = self._start_point(q_meas, q_prev, off, age, notes)
        w = tool_wrench(self.model, q, inp.wrench, self.measured_wrench)
        self._task = (p, quat, w)
        self._set_target(p, quat)
        mode, objective, target = "follow", None, None
        if s.switch_target is not None:
            mode, objective, target = "switch", "target", np.array(s.switch_target)
        step = self.follower.step(q, w, objective, target)
        qn = step.q_next
        if not math.isfinite(qn.dot(qn)) and not np.isfinite(qn).all():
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
        r = q + step.remaining - q_prev
        want = q_prev + self.limiter.approach(step.q_next - q_prev, r)
        Jf = self.follower.held_jacobian if q is q_prev else self._held_jacobian(q_prev)
        q_cmd = self._command(q_meas, want, Jf)
        pe, re = step.position_error, step.rotation_error
        # |q_cmd - q_next| > 1e-12 for a joint (plain floats: the same differences)
        if any([abs(a - b) > 1e-12 for a, b in zip(q_cmd.tolist(), qn.tolist())]):
            pe, re = self._pose_errors(q_cmd)
            notes.append("the command is limited by the acceleration limits")
        self._watch_stall(pe, re, inp.t)
        at_pose = pe <= STALL_POSITION and re <= STALL_ROTATION
        return Cycle(
            q_cmd,
            False,
            "; ".join(filter(None, notes)),
            mode,
            step.cost,
            step.at_optimum and mode == "follow" and at_pose,
            step.active,
            pe,
            re,
            step.overloaded,
            tracking,
            w,
            step.tau,
            0.0,
        )

    def _set_target(self, p: np.ndarray, quat: np.ndarray) -> None:
        """The follower's target pose (its rotation matrix made again only when the orientation
        changed)."""
        f, key = self.follower, quat.tolist()
        if key != self._target_quat:
            f.set_target(p, quat)
            self._target_quat = key
        else:
            f.man.p_target = p  # this cycle's own array (pose_in_base makes a new one)

    def _held_jacobian(self, q: np.ndarray) -> np.ndarray:
        """The held rows of the task Jacobian at q (the limiter keeps the pose by them)."""
        man = self.follower.man
        return man.error_jacobian(q)[1][man.fixed]

    def _command(
        self, q_meas: Optional[np.ndarray], q_wanted: ArrayLike, J: Optional[np.ndarray] = None
    ) -> np.ndarray:
        """The limited command towards q_wanted (from the last command, or from the measured
        position at rest for the first); it becomes the last command."""
        s = self._state
        q_ref, d_ref = self._as_arrays()
        q_prev = q_meas if q_ref is None else q_ref
        assert q_prev is not None  # the first command starts from a measured position
        d_prev = np.zeros(q_prev.size) if d_ref is None else d_ref
        q_cmd, d = self.limiter.limit(q_prev, d_prev, q_wanted, J)
        s.q_ref, s.d_prev = q_cmd.tolist(), d.tolist()
        return q_cmd

    def _pose_errors(self, q: np.ndarray) -> Tuple[float, float]:
        """(position m, rotation rad) of the held components of the pose error at q."""
        man = self.follower.man
        e = man.error_jacobian(q)[0]
        f = man.fixed
        pos, rot = [k for k in f if k < 3], [k for k in f if k >= 3]
        return (
            float(np.linalg.norm(e[pos])) if pos else 0.0,
            float(np.linalg.norm(e[rot])) if rot else 0.0,
        )

    def _new_target(self, p: np.ndarray, quat: np.ndarray, t: float) -> None:
        """A target that moved ends an unreachable state and restarts the stall watch."""
        s = self._state
        key = p.tolist() + quat.tolist()
        old = s.target
        if old is not None and max(map(abs, map(operator.sub, key, old))) <= TARGET_CHANGE:
            return
        s.target, s.unreachable = key, ""
        s.stall_best, s.stall_since = float("inf"), float(t)

    def _outside_reach(self, p: np.ndarray) -> str:
        if not self._position_held:
            return ""
        r = self.reach
        d = np.asarray(p) - r.center
        dist = math.sqrt(d.dot(d))  # np.linalg.norm's formula
        if dist <= r.radius:
            return ""
        return (
            f"target unreachable: {dist:.4g} m from the arm's first joint, which reaches at "
            f"most {r.radius:.4g} m; holding until a new target comes"
        )

    def _watch_stall(self, pe: float, re: float, t: float) -> None:
        """Unreachable when the pose error stays large without shrinking (module docstring)."""
        s = self._state
        err = max(pe / STALL_POSITION, re / STALL_ROTATION)
        if err <= 1.0 or err < (1.0 - STALL_PROGRESS) * s.stall_best:
            s.stall_best, s.stall_since = min(err, s.stall_best), float(t)
        elif t - s.stall_since > STALL_TIME:
            s.unreachable = (
                f"target unreachable: the pose error stays at {pe:.4g} m, {re:.4g} rad "
                f"(no progress for {STALL_TIME:g} s: the nearest the arm gets); holding until a "
                "new target comes"
            )

    def _switch_progress(self, q_next: np.ndarray, t: float) -> str:
        s = self._state
        dist = float(np.max(np.abs(q_next - np.array(s.switch_target))))
        if dist <= SWITCH_DONE:
            s.switch_target = None
            self.switch_note = "switch done: the proposed configuration is reached"
            return self.switch_note
        if dist < s.switch_best - SWITCH_PROGRESS:
            s.switch_best, s.switch_since = dist, t
        elif t - s.switch_since > SWITCH_STALL:
            self.given_up = (np.array(s.switch_target), self._task_key)
            s.switch_target = None
            self.switch_note = (
                f"switch given up: {dist:.3g} rad | m from the proposal with no progress for "
                f"{SWITCH_STALL:g} s (another self-motion branch: not reachable holding the pose)"
            )
            return self.switch_note
        return f"switching: {dist:.3g} rad | m to go"

    def _hold(self, why: str, mode: str = "hold") -> Cycle:
        """The last command again, braked to a stop at the acceleration limit."""
        s = self._state
        if s.q_ref is None:
            mode, text, q = "wait", why, None
        else:
            q_ref = self.q_ref
            assert q_ref is not None  # s.q_ref is set
            q = self._command(None, q_ref)

            text = why if mode == "unreachable" else f"holding the last command: {why}"
        nan = float("nan")
        return Cycle(q, True, text, mode, nan, False, "", nan, nan, (), nan, None, None, 0.0)
