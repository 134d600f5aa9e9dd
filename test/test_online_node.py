"""The follow mode over DDS on loopback: the node's ~/follow action with a simulated
position-controlled robot in its own process (test/online_sim_robot.py) that integrates the
commands into joint_states. Timing assertions have margins for a shared 2-core machine (the exact
ones are in test_online.py): convergence after a wrench step within 2.2 s of loop time (220
cycles, however long the machine takes to run them), the pose error, every command step within
the URDF velocity limit times the cycle (of the previous command, or, where the session
resynchronised because the robot fell behind on a loaded machine, of a position the robot
reported; every such step said in the status and at most 10 of them), overload reported, bad
streams held with a reason, cancel, and the session in the MCAP log replaying to the same
commands."""

import gc
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.action import ActionClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

import solver_common as sc
from loadopt_interfaces.action import Follow
from loadopt_interfaces.msg import FollowStatus
from test_online import Q0, local_optimum, urdf_velocities

HERE = Path(__file__).resolve().parent
DT = 0.01
LAG_ALLOWANCE = 0.5  # s: a pose published late by a starved test process, delivered late


@pytest.fixture(scope="module")
def yumi():
    return sc.shipped("yumi_right")


class Rig:
    """The node, the simulated robot, the pose and wrench publishers, the recorders."""

    def __init__(self, handle, model, q0):
        self.h, self.model = handle, model
        ns = handle.ns
        self.start_sim(q0)
        node = handle.client_node
        self.pub_pose = node.create_publisher(PoseStamped, f"/{ns}/target_pose", 10)
        self.pub_wrench = node.create_publisher(WrenchStamped, f"/{ns}/wrench", 10)
        self.status, self.commands, self.joint_states, self.goals = [], [], [], []
        self.published = []  # wall-clock times (s, the status stamps' clock) of pose publications
        node.create_subscription(
            FollowStatus,
            f"{handle.fqn}/follow_status",
            lambda m: self.status.append((time.monotonic(), m)),
            100,
        )
        node.create_subscription(
            Float64MultiArray,
            f"{handle.fqn}/joint_commands",
            lambda m: self.commands.append((time.monotonic(), np.array(m.data))),
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE),
        )
        node.create_subscription(
            JointState,
            f"/{ns}/joint_states",
            lambda m: self.joint_states.append((time.monotonic(), np.array(m.position))),
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE),
        )
        self.ac = ActionClient(node, Follow, f"{handle.fqn}/follow")
        assert self.ac.wait_for_server(timeout_sec=30)
        time.sleep(0.5)

    def start_sim(self, q0, delay=0.0):
        """The simulated robot process, starting at q0 (a running one is stopped first); its
        joint_states ``delay`` s late, stamped when true (online_sim_robot.py)."""
        if getattr(self, "sim", None) is not None and self.sim.poll() is None:
            self.sim.terminate()
            self.sim.wait(10)
        self.sim = subprocess.Popen(
            [
                sys.executable,
                str(HERE / "online_sim_robot.py"),
                f"/{self.h.ns}",
                f"{self.h.fqn}/joint_commands",
                ",".join(self.model.joint_names),
                ",".join(str(v) for v in q0),
                str(delay),
            ]
        )

    def wait_for_sim(self, timeout=30.0):
        """Until the robot process subscribes to the commands and publishes joint_states (a
        robot that misses the first commands does not follow, and the session resynchronises)."""
        node, end = self.h.client_node, time.monotonic() + timeout
        while time.monotonic() < end:
            if (
                node.count_subscribers(f"{self.h.fqn}/joint_commands") >= 2
                and node.count_publishers(f"/{self.h.ns}/joint_states") >= 1
            ):
                time.sleep(0.5)
                return
            self.spin(0.1)
        raise AssertionError("the simulated robot did not come up")

    def publish(self, position, quat, force):
        ps = PoseStamped()
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = (float(v) for v in position)
        o = ps.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in quat)
        self.pub_pose.publish(ps)
        self.published.append(time.time())
        ws = WrenchStamped()
        ws.wrench.force.x, ws.wrench.force.y, ws.wrench.force.z = (float(v) for v in force)
        self.pub_wrench.publish(ws)

    def spin(self, seconds, stream=None):
        """Spin for ``seconds``; ``stream(t)`` publishes every 10 ms (t from the call). The
        garbage collector is off meanwhile: in the whole suite's process a full collection can
        stall the publisher for a fraction of a second, and the node would see the target jump."""
        t0 = time.monotonic()
        next_pub = t0
        collecting = gc.isenabled()
        gc.disable()
        try:
            while (now := time.monotonic()) - t0 < seconds:
                if stream is not None and now >= next_pub:
                    stream(now - t0)
                    next_pub += 0.01
                self.h.executor.spin_once(timeout_sec=0.002)
        finally:
            if collecting:
                gc.enable()

    def spin_until_commands(self, stream, timeout=20.0):
        """Spin (publishing) until the session commands (it waits for joint_states, the pose and
        the wrench first), then 0.5 s more."""
        end = time.monotonic() + timeout
        while not self.commands and time.monotonic() < end:
            self.spin(0.1, stream)
        assert self.commands, [m.reason for _, m in self.status[-3:]]
        self.spin(0.5, stream)

    def spin_until_reason(self, text, stream, timeout=10.0):
        """Spin (publishing) until a status says ``text``; that status (timing-tolerant: the
        node may lag on a loaded machine)."""
        n0, end = len(self.status), time.monotonic() + timeout
        while time.monotonic() < end:
            self.spin(0.05, stream)
            hits = [m for _, m in self.status[n0:] if text in m.reason]
            if hits:
                return hits[-1]
        raise AssertionError(f"no status said {text!r}: {[m.reason for _, m in self.status[-3:]]}")

    def send(self, goal):
        fut = self.ac.send_goal_async(goal)
        self.h.spin_until(fut, 20.0)
        assert fut.done() and fut.result().accepted
        self.goals.append(fut.result())
        return fut.result()

    def result(self, gh, timeout=30.0):
        fut = gh.get_result_async()
        self.h.spin_until(fut, timeout)
        assert fut.done(), self.h.proc.output()[-3000:]
        if gh in self.goals:
            self.goals.remove(gh)
        return fut.result().result

    def end_sessions(self):
        """Cancel the sessions a test left running (a failed assertion), so that the next test's
        goal is not refused busy."""
        while self.goals:
            gh = self.goals.pop()
            fut = gh.cancel_goal_async()
            self.h.spin_until(fut, 10.0)
            res = gh.get_result_async()
            self.h.spin_until(res, 30.0)

    def close(self):
        self.sim.terminate()
        self.sim.wait(10)


@pytest.fixture(scope="module")
def rig(start_node, yumi):
    h = start_node("-p", "follow_log_every:=1")
    r = Rig(h, yumi, Q0)
    yield r
    r.close()


@pytest.fixture(autouse=True)
def _sessions_end(rig):
    yield
    rig.end_sessions()


def assert_command_steps(rig, model):
    """Every command is within one cycle's velocity step of the previous command, or, where the
    session resynchronised (the robot fell behind its commands on a loaded machine), of a position
    the robot reported in joint_states within the second before: a command never moves the robot
    faster than its velocity limits. Returns the number of resynchronised commands."""
    limit = urdf_velocities(model) * DT * (1 + 1e-9)
    cmds = rig.commands
    resyncs = 0
    for (_, q_a), (t_b, q_b) in zip(cmds, cmds[1:]):
        if np.all(np.abs(q_b - q_a) <= limit):
            continue
        near = [q for t, q in rig.joint_states if t_b - 1.0 <= t <= t_b + 0.1]
        assert any(np.all(np.abs(q_b - q) <= limit) for q in near), (
            "a command step beyond the velocity limit, not from a measured position",
            np.abs(q_b - q_a) / limit,
        )
        resyncs += 1
    noted = [m for _, m in rig.status if "resynchronised" in m.reason]
    assert resyncs <= len(noted), (resyncs, len(noted))  # every such command was said
    return resyncs


def _commands_between(rig, t_a, t_b):
    return np.array([q for t, q in rig.commands if t_a <= t <= t_b])


def test_follow_wrench_step_overload_bad_streams_cancel(rig, yumi):
    p, quat = yumi.tcp_pose(Q0)
    w1, w2, big = np.array([-5.0, 0, 0]), np.array([0.0, 0, 20.0]), np.array([0.0, 0, 3000.0])
    rig.wait_for_sim()
    goal = Follow.Goal()
    goal.duration = 0.0
    gh = rig.send(goal)
    rig.spin_until_commands(lambda t: rig.publish(p, quat, w1))
    rig.spin(1.0, lambda t: rig.publish(p, quat, w1))
    q_step = rig.commands[-1][1]
    c_step = rig.status[-1][1].cycle
    t_step = rig.h.client_node.get_clock().now().nanoseconds * 1e-9  # the stamps' clock
    # 2 s of loop time after the step (200 cycles at 100 Hz; + 20 for the wrench's delivery),
    # however long a loaded machine takes to run them (the wall time is the benchmark's)
    end = time.monotonic() + 60.0
    while time.monotonic() < end and rig.status[-1][1].cycle < c_step + 240:
        rig.spin(0.1, lambda t: rig.publish(p, quat, w2))
    best, _ = local_optimum(yumi, p, quat, -np.r_[w2, 0, 0, 0], q_step)
    after = [m for _, m in rig.status if m.cycle >= c_step + 220 and not m.held]
    assert after, "no status 2.2 s of loop time after the step"
    assert after[0].cost <= 1.01 * best, (after[0].cost, best)
    _converged_within_2s_where_the_loop_kept_its_rate(rig, t_step, best)
    moving = [m for t, m in rig.status if not m.held]
    assert max(m.position_error for m in moving) < 1e-3
    assert max(m.rotation_error for m in moving) < 0.01
    assert assert_command_steps(rig, yumi) <= 10  # resynchronised only where the robot lagged
    # overload: reported, the loop goes on
    last = rig.spin_until_reason("effort limit exceeded", lambda t: rig.publish(p, quat, big))
    assert list(last.overloaded) and not last.held
    assert rig.h.proc.alive()
    # a NaN pose: held, with the reason, the same command
    held = rig.spin_until_reason(
        "pose.position[1] is nan", lambda t: rig.publish([p[0], float("nan"), p[2]], quat, w2)
    )
    assert held.held and held.mode == "hold"
    # a stale wrench: publish the pose only
    held = rig.spin_until_reason(
        "wrench stale", lambda t: rig.pub_pose.publish(_pose_msg(p, quat))
    )
    assert held.held
    # joint_states that stop: the robot process goes away
    rig.sim.terminate()
    rig.sim.wait(10)
    held = rig.spin_until_reason("joint_states stopped", lambda t: rig.publish(p, quat, w2))
    assert held.held
    rig.spin(0.3, lambda t: rig.publish(p, quat, w2))
    n_cmd = len(rig.commands)
    q_hold = rig.commands[-1][1]
    rig.spin(0.5, lambda t: rig.publish(p, quat, w2))
    assert len(rig.commands) > n_cmd  # still published while holding
    assert all(np.array_equal(q, q_hold) for _, q in rig.commands[n_cmd:])  # the very same
    fut = gh.cancel_goal_async()
    rig.h.spin_until(fut, 10.0)
    res = rig.result(gh)
    assert res.status == Follow.Result.STATUS_CANCELLED
    assert res.cycles > 100 and res.held_cycles > 0
    assert res.logged, res.log_message
    _replay_log(rig, yumi, res.cycles)


def _stamp(m):
    return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec


def _converged_within_2s_where_the_loop_kept_its_rate(rig, t_step, best):
    """Wall time: the first status within 1 % of the branch optimum comes at most 2 s after the
    step was published (status stamps and t_step are the same system clock), wherever the loop
    kept its 100 Hz rate from the step to that status (no two statuses more than 1.5 cycles
    apart). The new wrench has arrived once the cost first exceeds 1.01 x the optimum (the old
    posture under the new wrench); if it never does, nothing was to converge. A starved loop is
    held to the 220-cycle check above instead. Returns the convergence time in s or None."""
    moving = [m for _, m in rig.status if _stamp(m) >= t_step and not m.held]
    first_high = next((i for i, m in enumerate(moving) if m.cost > 1.01 * best), None)
    if first_high is None:
        return None
    conv = next((m for m in moving[first_high:] if m.cost <= 1.01 * best), None)
    assert conv is not None, "never within 1 % of the branch optimum after the step"
    stamps = [_stamp(m) for m in moving if _stamp(m) <= _stamp(conv)]
    kept_rate = len(stamps) > 1 and np.max(np.diff(stamps)) <= 1.5 * DT
    took = _stamp(conv) - t_step
    print(f"wrench step: within 1 % after {took:.3f} s (loop kept its rate: {kept_rate})")
    if kept_rate:
        assert took <= 2.0, f"converged {took:.3f} s after the step at the full loop rate"
    return took


def _pose_msg(p, quat):
    ps = PoseStamped()
    ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = (float(v) for v in p)
    o = ps.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in quat)
    return ps


def _replay_log(rig, yumi, res_cycles):
    from loadopt_ros.solve_log.follow_log import read_follow_records, replay_follow_log

    files = [str(f) for f in sorted((rig.h.tmp / "log").glob("*.mcap"))]
    assert files
    sessions, cycles = read_follow_records(files)
    assert len(sessions) == 1 and len(cycles) == res_cycles
    [(sid, res)] = replay_follow_log(files)
    assert sid == sessions[0]["session_id"]
    assert res.cycles == len(cycles) and not res.mismatches, res


def _publisher_lag(rig, moving, stamps, i):
    """For status i: None where the loop did not keep its 100 Hz rate for the 50 cycles before
    (two statuses more than 1.5 cycles apart), where a resynchronisation fell in them (a robot
    process that fell behind: the command restarts from the measured position) or where the
    test's pose publisher stalled in them for over 5 cycles; else how much longer than a cycle
    its largest gap between two pose publications there was (s; a publisher starved for that
    long hands the node a target that far ahead, 5 cm/s x that)."""
    t0, t1 = stamps[i - 50], stamps[i]
    if np.max(np.diff(stamps[i - 50 : i + 1])) > 1.5 * DT:
        return None
    if any("resynchronised" in m.reason for m in moving[i - 50 : i + 1]):
        return None
    pubs = np.array([t for t in rig.published if t0 - 0.1 <= t <= t1])
    if len(pubs) < 2 or pubs[0] > t0:
        return None
    extra = max(0.0, float(np.max(np.diff(pubs))) - DT)
    return extra if extra <= 5 * DT else None


def test_follow_moving_pose(rig, yumi):
    """A 10 cm line at 5 cm/s: the pose error stays below 1 mm / 0.01 rad where the loop keeps
    its rate (a starved loop's lag bounded by what it explains, its turn by 0.02 rad), the end
    pose held within 1 mm / 0.001 rad, velocity steps hold."""
    rig.start_sim(Q0)
    rig.status.clear()
    rig.commands.clear()
    rig.joint_states.clear()
    p, quat = yumi.tcp_pose(Q0)
    w = np.array([0.0, 0, 20.0])
    rig.wait_for_sim()
    goal = Follow.Goal()
    goal.duration = 0.0
    gh = rig.send(goal)
    rig.spin_until_commands(lambda t: rig.publish(p, quat, w))
    end = p + np.array([0.0, 0.1, 0.0])
    rig.spin(2.5, lambda t: rig.publish(p + min(1.0, 0.05 * t / 0.1) * (end - p), quat, w))
    rig.spin(0.5, lambda t: rig.publish(end, quat, w))
    fut = gh.cancel_goal_async()
    rig.h.spin_until(fut, 10.0)
    res = rig.result(gh)
    assert res.status == Follow.Result.STATUS_CANCELLED
    moving = [m for _, m in rig.status if not m.held]
    assert len(moving) > 30, (res, len(rig.status), sorted({m.reason[:60] for _, m in rig.status}))
    # tolerant timing: the target moves 5 cm/s and each cycle moves the joints at most v_max
    # times the nominal cycle, so a loop starved by a loaded machine falls behind the target; the
    # error must be what that lag explains: below 1 mm + 5 cm/s x (the time since the loop last
    # was within 1 mm + LAG_ALLOWANCE, the pose's delivery from a starved publisher); and below
    # 1 mm (plus what a late publication explains) wherever the loop kept its rate for the
    # previous 0.5 s
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in moving])
    last_ok, strict = stamps[0], 0
    for i, m in enumerate(moving):
        lag = stamps[i] - last_ok + LAG_ALLOWANCE
        assert m.position_error < 1e-3 + 0.05 * lag, (i, m.position_error)
        if m.position_error < 1e-3:
            last_ok = stamps[i]
        # the tool's turn: 0.01 rad where the loop kept its rate, 0.02 rad where it was starved
        # (the acceleration-limited catch-up of a target that advanced several cycles' worth:
        # 0.010 rad in the library with every other cycle 40 ms late,
        # test_online.py::test_moving_pose_starved_loop; 0.0005 rad at the rate)
        assert m.rotation_error < 0.02, (i, m.rotation_error)
        extra = _publisher_lag(rig, moving, stamps, i) if i >= 50 else None
        if extra is not None:
            # at the ideal rate the library's largest error on this line is 0.88 mm (the
            # acceleration-limited start behind a target that jumps to 5 cm/s); a cycle that
            # comes up to 0.5 DT late lets the target run 0.25 mm further, a publication
            # ``extra`` s late 5 cm/s x extra
            why, strict = (i, m.position_error, m.rotation_error, extra, m.reason), strict + 1
            assert m.position_error < 1e-3 + 0.05 * (0.5 * DT + extra), why
            assert m.rotation_error < 0.01, why
    print(f"moving pose: {strict} of {len(moving)} statuses checked at the full rate")
    assert moving[-1].position_error < 1e-3  # the line's end, held
    assert moving[-1].rotation_error < 1e-3
    assert assert_command_steps(rig, yumi) <= 10
    cmds = np.array([q for _, q in rig.commands])
    pf, _ = yumi.tcp_pose(cmds[-1])
    assert np.linalg.norm(pf - end) < 1e-3


def test_follow_global_view_proposes(rig, yumi):
    """global_view: the background solver (its own process in the node) publishes a
    BranchProposal on ~/branch_proposal for a case whose global optimum is on another branch,
    and the session's log holds it."""
    from loadopt_interfaces.msg import BranchProposal

    proposals = []
    rig.h.client_node.create_subscription(
        BranchProposal,
        f"{rig.h.fqn}/branch_proposal",
        proposals.append,
        QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
    )
    rig.start_sim(Q0)
    rig.status.clear()
    rig.commands.clear()
    rig.joint_states.clear()
    p, quat = yumi.tcp_pose(Q0)
    w = np.array([0.0, 0, 20.0])
    rig.wait_for_sim()
    goal = Follow.Goal()
    goal.global_view = True
    gh = rig.send(goal)
    rig.spin_until_commands(lambda t: rig.publish(p, quat, w))
    end = time.monotonic() + 90.0
    while not proposals and time.monotonic() < end:
        rig.spin(0.2, lambda t: rig.publish(p, quat, w))
    fut = gh.cancel_goal_async()
    rig.h.spin_until(fut, 10.0)
    res = rig.result(gh)
    assert proposals, (res, rig.h.proc.output()[-2000:])
    prop = proposals[0]
    assert prop.gain > 0.05 and prop.cost < prop.current_cost and not prop.switching
    assert list(prop.joint_names) == list(yumi.joint_names)
    pf, _ = yumi.tcp_pose(np.array(prop.positions))
    assert np.linalg.norm(pf - p) < 1e-4  # the proposal holds the commanded pose
    assert res.proposals >= 1
