"""The loop of one Follow goal: cycles at the goal's rate, commands, status, feedback, the global
view and the log (follow_action.py has the interfaces)."""

import statistics
import time

import numpy as np
from builtin_interfaces.msg import Duration
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from loadopt_interfaces.action import Follow
from loadopt_interfaces.msg import BranchProposal, FollowStatus

from ..online.global_view import GlobalView
from ..task import LoadTask

R = Follow.Result
FEEDBACK_EVERY = 10


def status_msg(cycle, k, overruns, stamp) -> FollowStatus:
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


def _command_msgs(names, q, dt):
    cmd = Float64MultiArray()
    cmd.data = [float(v) for v in q]
    traj = JointTrajectory()
    traj.joint_names = list(names)
    pt = JointTrajectoryPoint()
    pt.positions = cmd.data
    sec = int(dt)
    pt.time_from_start = Duration(sec=sec, nanosec=int(round((dt - sec) * 1e9)))
    traj.points = [pt]
    return cmd, traj


def proposal_msg(names, prop, switching, stamp) -> BranchProposal:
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

    def __init__(self, model, options, threshold):
        self.view = GlobalView(model, threshold)
        self.options = options
        self.last = -1e9
        self.proposals = 0

    def tick(self, session, cycle, inp, t):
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
            self.proposals += 1
        return prop


def run_loop(action, goal_handle, goal, state, session, model, options, result) -> None:
    """Cycle until the duration, a cancel or shutdown; fill ``result``."""
    node = action.node
    dt = session.settings.dt
    names = list(model.joint_names)
    glob = None
    if goal.global_view:
        threshold = goal.proposal_threshold or float(state.values["follow_proposal_threshold"])
        glob = _Global(model, options, threshold)
    logger = None
    if state.log is not None:
        from .follow_log_writer import FollowLogger

        logger = FollowLogger(state, goal, session, model, options, node)
    t0 = time.monotonic()
    next_t = t0
    k = overruns = 0
    times, last = [], None
    try:
        while True:
            if goal_handle.is_cancel_requested or node.closing or not goal_handle.is_active:
                result.status, result.message = R.STATUS_CANCELLED, "cancelled"
                break
            if goal.duration > 0 and time.monotonic() - t0 >= goal.duration:
                result.status, result.message = R.STATUS_DONE, f"done: {goal.duration:g} s"
                break
            inp = action._inputs(t0)
            state_before = session.state() if logger is not None else None
            c = session.cycle(inp)
            k += 1
            times.append(c.compute_time)
            if c.compute_time > dt:
                overruns += 1
            stamp = node.get_clock().now().to_msg()
            if c.q is not None:
                cmd, traj = _command_msgs(names, c.q, dt)
                traj.header.stamp = stamp
                action.pub_cmd.publish(cmd)
                action.pub_traj.publish(traj)
            st = status_msg(c, k, overruns, stamp)
            action.pub_status.publish(st)
            if k % FEEDBACK_EVERY == 1:
                fb = Follow.Feedback()
                fb.status = st
                goal_handle.publish_feedback(fb)
            if glob is not None:
                prop = glob.tick(session, c, inp, inp.t)
                if prop is not None:
                    switching = bool(goal.allow_switch) and not session.switching
                    if switching:
                        session.switch_to(prop.q, inp.t)
                    action.pub_proposal.publish(proposal_msg(names, prop, switching, stamp))
                    if logger is not None:
                        logger.proposal(prop, switching)
            if logger is not None:
                logger.cycle(k, state_before, inp, c, st)
            last = c
            next_t += dt
            sleep = next_t - time.monotonic()
            if sleep > 0:
                time.sleep(sleep)
            else:
                next_t = time.monotonic()
    finally:
        if glob is not None:
            glob.view.close()
        if logger is not None:
            result.logged, result.log_message = logger.close()
    result.success = result.status == R.STATUS_DONE
    result.cycles, result.overruns = k, overruns
    result.held_cycles = int(session.state()["held"])
    result.final_cost = float(last.cost) if last is not None else float("nan")
    result.proposals = glob.proposals if glob is not None else 0
    if times:
        result.compute_time_median = float(statistics.median(times))
        result.compute_time_max = float(max(times))
