"""The loop of one Follow goal: cycles at the goal's rate, commands, status, feedback, the global
view and the log (follow_action.py has the interfaces)."""

import array
import math
import statistics
import time
from typing import TYPE_CHECKING, Any, List, Optional, Sequence, Tuple

import numpy as np
from action_msgs.msg import GoalStatus
from builtin_interfaces.msg import Duration, Time
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from loadopt_interfaces.action import Follow
from loadopt_interfaces.msg import BranchProposal, FollowStatus

from ..arrays import ArrayLike
from ..online.global_view import GlobalView, Proposal, recheck
from ..online.session import Cycle, CycleInputs, FollowSession
from ..task import LoadTask
from .cdr_write import CommandBytes, StatusBytes, clock_ns, duration_parts, split_ns
from .follow_setup import proposal_threshold

if TYPE_CHECKING:
    from builtin_interfaces.msg import Time
    from rclpy.action.server import ServerGoalHandle

    from ..model import RobotModel
    from .follow_log_writer import FollowLogger
    from .serving import ServingState

# ``action`` below: the FollowAction (follow_action.py imports this module: Any, not imported);
# ``goal`` / ``result``: the Follow goal and result messages (generated, untyped)

R = Follow.Result
FEEDBACK_EVERY = 10
COUNT_PERIOD = 0.1  # s between two reads of the trajectory's and the status' subscriber counts
_ACTIVE = (GoalStatus.STATUS_ACCEPTED, GoalStatus.STATUS_EXECUTING, GoalStatus.STATUS_CANCELING)


def status_msg(cycle: Cycle, k: int, overruns: int, stamp: "Time") -> FollowStatus:
    """The FollowStatus of cycle number k (``online.Cycle``)."""
    m = FollowStatus()
    m.header.stamp = stamp
    m.cycle, m.mode, m.held, m.reason = int(k), cycle.mode, bool(cycle.held), cycle.reason[:1000]
    m.cost, m.at_optimum = float(cycle.cost), bool(cycle.at_optimum)
    m.active_constraint = cycle.active
    m.position_error, m.rotation_error = float(cycle.position_error), float(cycle.rotation_error)
    m.tracking_error = float(cycle.tracking_error)
    m.overloaded = list(cycle.overloaded)
    m.compute_time, m.overruns = float(cycle.compute_time), int(overruns)
    return m


class _Commands:
    """The command messages of one goal as rclpy messages: what cdr_write.CommandBytes falls
    back to (and what its bytes are tested against)."""

    def __init__(self, names: Sequence[str], dt: float) -> None:
        self.cmd = Float64MultiArray()
        self.traj = JointTrajectory()
        self.traj.joint_names = list(names)
        self.point = JointTrajectoryPoint()
        sec, nanosec = duration_parts(dt)
        self.point.time_from_start = Duration(sec=sec, nanosec=nanosec)
        self.traj.points = [self.point]

    def fill(
        self, q: ArrayLike, sec: int, nanosec: int
    ) -> Tuple[Float64MultiArray, JointTrajectory]:
        data = array.array("d", np.asarray(q, dtype=float).tobytes())
        self.cmd.data = data
        self.point.positions = data
        self.traj.header.stamp = Time(sec=sec, nanosec=nanosec)
        return self.cmd, self.traj


def command_bytes(names: Sequence[str], dt: float) -> CommandBytes:
    """The goal's command writer (cdr_write.py), the rclpy messages as its fallback."""
    return CommandBytes(names, duration_parts(dt), _Commands(names, dt).fill)


def proposal_msg(
    names: Sequence[str], prop: Proposal, switching: bool, stamp: "Time"
) -> BranchProposal:
    m = BranchProposal()
    m.header.stamp = stamp
    m.joint_names = list(names)
    m.positions = [float(v) for v in prop.q]
    m.cost, m.current_cost, m.gain = float(prop.cost), float(prop.current_cost), float(prop.gain)
    m.distance, m.switching = float(prop.distance), bool(switching)
    return m


class _Global:
    """The goal's global view: a background solve every GLOBAL_PERIOD s."""

    PERIOD = 1.0

    def __init__(self, model: "RobotModel", options: LoadTask, threshold: float) -> None:
        # the threshold is applied by ``recheck`` at the task of the result's arrival, not at
        # the task the solve started from
        self.view = GlobalView(model, -np.inf)
        self.threshold = threshold
        self.options = options
        self.last = -1e9
        self.proposals = 0
        self.dropped = 0
        self.note = ""

    def tick(
        self, session: FollowSession, cycle: Cycle, inp: CycleInputs, t: float
    ) -> Optional[Proposal]:
        """A Proposal or None; submits the next solve when due."""
        prop = None
        if session.q_ref is not None and np.isfinite(cycle.cost):
            prop = self.view.poll(session.q_ref, cycle.cost)
        if t - self.last >= self.PERIOD and not self.view.busy and cycle.wrench is not None:
            man = session.follower.man
            pos = man.p_target
            import pinocchio as pin

            quat = np.array(pin.Quaternion(man.R_target).coeffs())
            task = LoadTask(
                **{
                    **self.options.__dict__,
                    "position": pos,
                    "orientation": quat,
                    "wrench": cycle.wrench,
                    "q_init": session.q_ref,
                }
            )
            if self.view.submit(task):
                self.last = t
        if prop is not None:
            # a proposal implies q_ref (poll); a held cycle's wrench is None, which recheck
            # turns into NaN costs and so a dropped proposal
            prop, why = recheck(
                prop,
                session.follower,
                session.q_ref,  # type: ignore[arg-type]
                cycle.wrench,  # type: ignore[arg-type]
                self.threshold,
            )

            why = why or (session.may_switch_to(prop.q) if prop is not None else "")
            if why:
                prop, self.note = None, why
                self.dropped += 1
        if prop is not None:
            self.proposals += 1
        return prop


class _Loop:
    """One goal's loop state: the session, its publishers' owner, the counters."""

    def __init__(
        self,
        action: Any,
        goal_handle: "ServerGoalHandle",
        goal: Any,
        state: "ServingState",
        session: FollowSession,
        model: "RobotModel",
        options: LoadTask,
    ) -> None:
        self.action, self.gh, self.goal, self.session = action, goal_handle, goal, session
        self.node = action.node
        self.dt = session.settings.dt
        self.names = list(model.joint_names)
        self.glob: Optional[_Global] = None
        if goal.global_view:
            threshold = proposal_threshold(goal, state.values)
            self.glob = _Global(model, options, threshold)
        self.logger: Optional["FollowLogger"] = None
        if state.log is not None:
            from .follow_log_writer import FollowLogger

            self.logger = FollowLogger(state, goal, session, model, options, self.node)
        self.k = self.overruns = 0
        self.times: List[float] = []
        self.last: Optional[Cycle] = None
        self.commands = command_bytes(self.names, self.dt)
        self.status_bytes = StatusBytes()  # the status' bytes, rewritten in place per cycle
        self.braking = 0  # the braking cycles after the loop (brake)
        self.counted, self.readers = -math.inf, (False, False)  # (see readers)

    def stop_reason(self, t0: float) -> Optional[Tuple[int, str]]:
        """(status, message) when the loop must end, else None."""
        status = self.gh.status  # one read of the goal's state (a lock and a call each)
        cancel_requested = status == GoalStatus.STATUS_CANCELING
        if self.node.closing and not cancel_requested:
            return R.STATUS_CANCELLED, "stopped: the node is shutting down"
        if cancel_requested or status not in _ACTIVE:
            return R.STATUS_CANCELLED, "cancelled"
        if self.goal.duration > 0 and time.monotonic() - t0 >= self.goal.duration:
            return R.STATUS_DONE, f"done: {self.goal.duration:g} s"
        return None

    def one_cycle(self, t0: float) -> None:
        """Inputs, the cycle, the command, status, feedback, the global view, the log."""
        session = self.session
        inp = self.action._inputs(t0)
        logged = self.logger is not None and self.logger.wants(self.k + 1)
        state_before = session.state() if logged else None
        c = session.cycle(inp)
        self.k += 1
        self.times.append(c.compute_time)
        if c.compute_time > self.dt:
            self.overruns += 1
        stamp_ns = clock_ns(self.node.get_clock())
        st = self.publish(c, stamp_ns, logged)
        if self.glob is not None:
            self.global_view(c, inp, stamp_ns)
        if logged:
            # logged: there is a logger and the state before the cycle
            self.logger.cycle(self.k, state_before, inp, c, st)  # type: ignore[union-attr, arg-type]
        self.last = c

    def publish(self, c: Cycle, stamp_ns: int, logged: bool = False) -> Optional[FollowStatus]:
        """The command (if any), the status and every FEEDBACK_EVERY-th feedback of cycle c,
        stamped ``stamp_ns`` (the node's clock, ns); the command and the status go out as their
        serialized bytes (cdr_write.py). Returns the status message, built only for a feedback
        or ``logged`` cycle (else None)."""
        action = self.action
        sec, nanosec = split_ns(stamp_ns)
        traj, status = self.subscribed()
        if c.q is not None:
            # a robot takes one of the two: a message nobody reads is not built into DDS
            cmd_bytes, traj_bytes = self.commands.fill(c.q, sec, nanosec, traj)
            action.pub_cmd.publish(cmd_bytes)
            if traj:
                action.pub_traj.publish(traj_bytes)
        feedback = self.k % FEEDBACK_EVERY == 1
        st = self._status(c, sec, nanosec) if feedback or logged else None
        if status:
            whole = lambda: st if st is not None else self._status(c, sec, nanosec)  # noqa: E731
            action.pub_status.publish(
                self.status_bytes(c, self.k, self.overruns, sec, nanosec, whole)
            )
        if feedback:
            fb = Follow.Feedback()
            fb.status = st
            self.gh.publish_feedback(fb)
        return st

    def subscribed(self) -> Tuple[bool, bool]:
        """Whether (~/joint_trajectory, ~/follow_status) have a subscriber, read every
        COUNT_PERIOD s (a new subscriber gets the messages from at most that much later)."""
        now = time.monotonic()
        if now - self.counted >= COUNT_PERIOD:
            action = self.action
            traj = action.pub_traj.get_subscription_count() > 0
            self.readers = traj, action.pub_status.get_subscription_count() > 0
            self.counted = now
        return self.readers

    def _status(self, c: Any, sec: int, nanosec: int) -> FollowStatus:
        return status_msg(c, self.k, self.overruns, Time(sec=sec, nanosec=nanosec))

    def brake(self) -> None:
        """At the session's end: braking commands at the acceleration limit until the robot is
        commanded to rest (session.stop), at the goal's rate; the last command is then held."""
        next_t = time.monotonic()
        while (c := self.session.stop()) is not None:
            self.k += 1
            self.braking += 1
            self.publish(c, clock_ns(self.node.get_clock()))
            next_t += self.dt
            sleep = next_t - time.monotonic()
            if sleep > 0:
                time.sleep(sleep)

    def global_view(self, c: Cycle, inp: CycleInputs, stamp_ns: int) -> None:
        # called with a global view only (one_cycle)
        prop = self.glob.tick(self.session, c, inp, inp.t)  # type: ignore[union-attr]
        if prop is None:
            return
        switching = bool(self.goal.allow_switch) and not self.session.switching
        if switching:
            self.session.switch_to(prop.q, inp.t)
        sec, nanosec = split_ns(stamp_ns)
        stamp = Time(sec=sec, nanosec=nanosec)
        self.action.pub_proposal.publish(proposal_msg(self.names, prop, switching, stamp))
        if self.logger is not None:
            self.logger.proposal(prop, switching)

    def close(self, result: Any) -> None:
        if self.glob is not None:
            self.glob.view.close()
        if self.logger is not None:
            result.logged, result.log_message = self.logger.close()

    def fill(self, result: Any) -> None:
        result.success = result.status == R.STATUS_DONE
        result.cycles, result.overruns = self.k - self.braking, self.overruns  # loop cycles
        result.held_cycles = int(self.session.state()["held"])
        result.final_cost = float(self.last.cost) if self.last is not None else float("nan")
        result.proposals = self.glob.proposals if self.glob is not None else 0
        if self.glob is not None and self.glob.dropped:
            result.message += (
                f"; {self.glob.dropped} global answers not proposed (last: {self.glob.note})"
            )
        if self.times:
            result.compute_time_median = float(statistics.median(self.times))
            result.compute_time_max = float(max(self.times))


def run_loop(
    action: Any,
    goal_handle: "ServerGoalHandle",
    goal: Any,
    state: "ServingState",
    session: FollowSession,
    model: "RobotModel",
    options: LoadTask,
    result: Any,
) -> None:
    """Cycle at the session's rate until the duration, a cancel or shutdown (a monotonic
    schedule: an overrun cycle is followed at once, never by two); fill ``result``."""
    loop = _Loop(action, goal_handle, goal, state, session, model, options)
    t0 = next_t = time.monotonic()
    try:
        while True:
            stop = loop.stop_reason(t0)
            if stop is not None:
                result.status, result.message = stop
                break
            loop.one_cycle(t0)
            next_t += loop.dt
            sleep = next_t - time.monotonic()
            if sleep > 0:
                time.sleep(sleep)
            else:
                next_t = time.monotonic()
        loop.brake()
    finally:
        loop.close(result)
    loop.fill(result)
