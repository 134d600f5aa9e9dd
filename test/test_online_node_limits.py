"""The follow action over DDS, the way a robot and a client use it: joint_states that lag 0.3 s
(stamped when true) with every command step within the URDF velocity x cycle and the
acceleration limit (URDF velocity / 0.1 s) x cycle^2 and no resynchronisation; every goal field
bounded with the field named (NaN included); 100 goals at once get 100 responses and 400 cancels
400 answers (the action keeps ``service_queue_depth``); SIGINT during a session: the result says
STATUS_CANCELLED "shutting down" and the goal ends ABORTED, as docs/online.md says."""

import signal
import time

import numpy as np
import pytest
from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient
from rclpy.qos import QoSProfile

from loadopt_interfaces.action import Follow
from test_online import Q0, urdf_velocities
from test_online_node import DT, Rig

R = Follow.Result
DEEP = QoSProfile(depth=1000)
RAMP = 0.1  # s: docs/online.md, the default acceleration limit is the URDF velocity / 0.1 s


@pytest.fixture(scope="module")
def lag_rig(start_node, yumi):
    h = start_node("-p", "follow_joint_states_timeout:=0.6")
    r = Rig(h, yumi, Q0)
    yield r
    r.end_sessions()
    r.close()


@pytest.fixture(scope="module")
def yumi():
    import solver_common as sc

    return sc.shipped("yumi_right")


def test_lagging_joint_states_commands_within_limits(lag_rig, yumi):
    """joint_states 0.3 s late (stamped when true), a 3 cm target jump and a wrench step: every
    received command step within v dt and a dt^2 (at most 2 per cent of the pairs may straddle a
    command lost in transport: they are then checked against two cycles' room), no
    resynchronisation, the pose settled at the end."""
    rig = lag_rig
    rig.start_sim(Q0, delay=0.3)
    rig.wait_for_sim()
    p, quat = yumi.tcp_pose(Q0)
    p2 = p + np.array([-0.03, 0.02, -0.02])
    gh = rig.send(Follow.Goal())
    rig.spin_until_commands(lambda t: rig.publish(p, quat, [0.0, 0, 0]))
    # 300 cycles of loop time after the jump (however long a loaded machine takes for them)
    k0, end = rig.status[-1][1].cycle, time.monotonic() + 60.0
    t_jump = time.monotonic()
    while rig.status[-1][1].cycle < k0 + 300 and time.monotonic() < end:
        rig.spin(
            0.2,
            lambda t: rig.publish(p2, quat, [0, 0, 10.0 if time.monotonic() > t_jump + 1 else 0]),
        )
    fut = gh.cancel_goal_async()
    rig.h.spin_until(fut, 10.0)
    res = rig.result(gh)
    rig.spin(0.3)
    assert res.status == R.STATUS_CANCELLED, res.message
    q = np.array([c for _, c in rig.commands])
    assert len(q) > 250, len(q)
    v, a = urdf_velocities(yumi) * DT, urdf_velocities(yumi) / RAMP * DT * DT
    d = np.diff(q, axis=0)
    dd = np.diff(d, axis=0)
    fast = np.any(np.abs(d) > v * (1 + 1e-9), axis=1)
    jerky = np.any(np.abs(dd) > a + 1e-12, axis=1)
    # a lost command joins two steps into one: at most 2 % of the pairs, within twice the room
    assert fast.sum() + jerky.sum() <= 0.02 * len(d), (fast.sum(), jerky.sum(), len(d))
    assert np.all(np.abs(d) <= 2 * v * (1 + 1e-9))
    assert not [m.reason for _, m in rig.status if "resynchronised" in m.reason]
    settled = [m for _, m in rig.status if not m.held][-1]
    assert settled.position_error < 1e-3, settled
    assert np.max(np.abs(q[-1] - q[-2])) < 1e-9  # braked to rest after the cancel


@pytest.mark.parametrize(
    "field, value, named",
    [
        ("rate_hz", float("nan"), "rate_hz is nan"),
        ("rate_hz", -5.0, "rate_hz is -5.0"),
        ("rate_hz", 2000.0, "rate_hz is 2000.0"),
        ("velocity_scale", 0.0, "velocity_scale is 0.0"),
        ("velocity_scale", float("nan"), "velocity_scale is nan"),
        ("proposal_threshold", float("nan"), "proposal_threshold is nan"),
        ("proposal_threshold", -1.0, "proposal_threshold is -1.0"),
        ("proposal_threshold", 5.0, "proposal_threshold is 5.0"),
        ("acceleration_limits", [1.0] * 6 + [float("nan")], "acceleration_limits[6]"),
        ("velocity_limits", [0.0] * 7, "velocity_limits[0]"),
        ("duration", float("nan"), "duration is nan"),
    ],
)
def test_goal_fields_bounded_and_named(lag_rig, field, value, named):
    goal = Follow.Goal()
    goal.global_view = field == "proposal_threshold"
    setattr(goal, field, value)
    gh = lag_rig.send(goal)
    res = lag_rig.result(gh)
    assert res.status == R.STATUS_INVALID_INPUT and named in res.message, res.message


def _spin_all(h, futures, timeout):
    end = time.monotonic() + timeout
    while not all(f.done() for f in futures) and time.monotonic() < end:
        h.executor.spin_once(timeout_sec=0.05)
    return [f for f in futures if f.done()]


def test_a_burst_of_100_goals_and_400_cancels_is_answered(start_node):
    h = start_node()
    ac = ActionClient(
        h.client_node,
        Follow,
        f"{h.fqn}/follow",
        goal_service_qos_profile=DEEP,
        result_service_qos_profile=DEEP,
        cancel_service_qos_profile=DEEP,
        feedback_sub_qos_profile=DEEP,
    )
    assert ac.wait_for_server(timeout_sec=20)
    goal = Follow.Goal()
    goal.duration = 3.0  # no streams: the first waits (no command) for 3 s, the rest are BUSY
    for _ in range(6):  # a probe: the node must have discovered our response readers
        probe = ac.send_goal_async(goal)
        if _spin_all(h, [probe], 10):
            gh = probe.result()
            if _spin_all(h, [gh.cancel_goal_async()], 10) and _spin_all(
                h, [gh.get_result_async()], 30
            ):
                break
    else:
        raise AssertionError("the node never answered a probe goal")
    sent = [ac.send_goal_async(goal) for _ in range(100)]
    answered = _spin_all(h, sent, 90)
    assert len(answered) == 100, f"{100 - len(answered)} goals got no response"
    handles = [f.result() for f in answered]
    cancels = [handles[i % len(handles)].cancel_goal_async() for i in range(400)]
    assert len(_spin_all(h, cancels, 90)) == 400
    results = _spin_all(h, [g.get_result_async() for g in handles if g.accepted], 120)
    assert len(results) == sum(g.accepted for g in handles)
    assert {r.result().result.status for r in results} <= {R.STATUS_CANCELLED, R.STATUS_BUSY}
    ac.destroy()
    assert h.proc.alive(), h.proc.output()


def test_sigint_during_a_session_ends_it_aborted_with_the_reason(start_node):
    h = start_node()
    ac = ActionClient(h.client_node, Follow, f"{h.fqn}/follow")
    assert ac.wait_for_server(timeout_sec=20)
    fut = ac.send_goal_async(Follow.Goal())
    h.spin_until(fut, 20.0)
    gh = fut.result()
    assert gh.accepted
    res_fut = gh.get_result_async()
    end = time.monotonic() + 5.0
    while time.monotonic() < end:  # the result request reaches the node before the signal
        h.executor.spin_once(timeout_sec=0.05)
    h.proc.proc.send_signal(signal.SIGINT)
    h.spin_until(res_fut, 20.0)
    assert res_fut.done(), h.proc.output()[-2000:]
    res = res_fut.result()
    assert res.status == GoalStatus.STATUS_ABORTED
    assert res.result.status == R.STATUS_CANCELLED and "shutting down" in res.result.message
    assert "Goal state not set" not in h.proc.output()


Q_START = np.array([0.0, -1.2, 0.0, 0.6, 0.0, 0.7, 0.0])  # the gravity-only start


def _gravity_rms(model, q):
    """sqrt(sum G_i^2) at q straight from pinocchio (rms, unit weights, no wrench)."""
    import pinocchio as pin

    m = model.pin_model
    G = pin.computeGeneralizedGravity(m, m.createData(), model.to_pinocchio(q))
    return float(np.sqrt(np.sum(G**2)))


def test_start_up_reaches_the_offline_optimum_by_a_switch(lag_rig, yumi):
    """yumi_right holding the TCP pose of (0, -1.2, 0, 0.6, 0, 0.7, 0) under gravity only, with
    global_view and allow_switch: the session ends at the offline optimum for that pose (the
    local descent alone stops 6 % above it), its load computed here with pinocchio; a goal
    started afterwards receives no proposal of this one."""
    from loadopt_interfaces.msg import BranchProposal
    from loadopt_ros import solve
    from loadopt_ros.task import LoadTask
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    rig = lag_rig
    rig.start_sim(Q_START)
    rig.status.clear()
    rig.commands.clear()
    rig.wait_for_sim()
    p, quat = yumi.tcp_pose(Q_START)
    goal = Follow.Goal()
    goal.global_view = goal.allow_switch = True
    gh = rig.send(goal)
    stream = lambda t: rig.publish(p, quat, [0.0, 0, 0])  # noqa: E731
    rig.spin_until_commands(stream)
    rig.spin_until_reason("switch done", stream, timeout=60.0)
    rig.spin(1.0, stream)
    fut = gh.cancel_goal_async()
    rig.h.spin_until(fut, 10.0)
    res = rig.result(gh)
    assert res.proposals >= 1, res
    q_end = rig.commands[-1][1]
    ref = solve(yumi, LoadTask(position=p, orientation=quat, wrench=np.zeros(6), q_init=Q_START))
    best = _gravity_rms(yumi, ref.q)
    assert _gravity_rms(yumi, q_end) <= 1.005 * best, (_gravity_rms(yumi, q_end), best)
    assert _gravity_rms(yumi, Q_START) > 1.05 * best  # the case is one where the switch matters
    pf, _ = yumi.tcp_pose(q_end)
    assert np.linalg.norm(pf - p) < 1e-3
    # a late reader of ~/branch_proposal (transient local, as the client) gets nothing:
    # the node publishes it volatile
    late = []
    rig.h.client_node.create_subscription(
        BranchProposal,
        f"{rig.h.fqn}/branch_proposal",
        late.append,
        QoSProfile(
            depth=10,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        ),
    )
    rig.spin(1.0)
    assert not late
    info = rig.h.client_node.get_publishers_info_by_topic(f"{rig.h.fqn}/branch_proposal")
    assert info and all(i.qos_profile.durability == DurabilityPolicy.VOLATILE for i in info)
