"""The follow mode's library (loadopt_ros.online): convergence after a wrench step against the
offline solver's local optimum from the same start, pose tracking on a moving pose, velocity
limits read independently from the URDF, overload, bad streams, the sensor wrench convention
against pinocchio's own frame Jacobian, replay."""

import time
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

import solver_common as sc
from loadopt_ros.online import FollowSession, FollowSettings, PoseInput, WrenchInput
from loadopt_ros.online import simulate as sim
from loadopt_ros.online import tool_wrench
from loadopt_ros.online.replay import cycle_record, replay
from loadopt_ros.search.problem import Problem
from loadopt_ros.search.refine import refine
from loadopt_ros.task import LoadTask

Q0 = np.array([-0.5882, -1.199, -0.5882, -0.7348, -1.0123, 0.0419, -0.7994])  # yumi_push
W1 = np.array([-5.0, 0, 0, 0, 0, 0])  # sensor readings: the environment pushes on the tool
W2 = np.array([0.0, 0, 20.0, 0, 0, 0])
T_STEP = 0.5


@pytest.fixture(scope="module")
def yumi():
    return sc.shipped("yumi_right")


def _options(model, q0, **kw):
    p, quat = model.tcp_pose(q0)
    return LoadTask(position=p, orientation=quat, wrench=np.zeros(6), **kw), p, quat


def urdf_velocities(model):
    """<limit velocity=> of each free joint, read from the URDF text (not through pinocchio)."""
    root = ET.fromstring(model.urdf_xml)
    v = {
        j.get("name"): float(j.find("limit").get("velocity"))
        for j in root.iter("joint")
        if j.find("limit") is not None and j.find("limit").get("velocity")
    }
    return np.array([v[n] for n in model.joint_names])


def local_optimum(model, p, quat, wrench, q_start, **kw):
    """The offline solver's local refinement (SLSQP on the manifold) from q_start."""
    task = LoadTask(position=p, orientation=quat, wrench=wrench, q_init=q_start, **kw)
    prob = Problem(model, task, time.perf_counter() + 30)
    r = refine(prob, q_start, maxiter=300)
    assert r.ok
    return r.cost, r.q


def test_wrench_step_converges_on_its_branch(yumi):
    opts, p, quat = _options(yumi, Q0)
    session = FollowSession(yumi, opts, FollowSettings())
    robot = sim.PositionRobot(yumi.joint_names, Q0)
    tr = sim.run(
        session,
        robot,
        T_STEP + 2.0,
        sim.constant_pose("", p, quat),
        sim.step_wrench("", W1, W2, T_STEP),
    )
    k_step = int(T_STEP * 100)
    assert not tr.held.any()
    best, q_best = local_optimum(yumi, p, quat, -W2, tr.q[k_step - 1])
    # the cost right after the step is well above the branch optimum: the test can fail
    assert tr.cost[k_step + 1] > 1.01 * best
    assert tr.cost[-1] <= 1.01 * best
    assert abs(tr.cost[-1] - best) <= 1e-3 * best  # it gets there, not near
    assert tr.cycles[-1].at_optimum
    assert np.max(tr.position_error) < 1e-3 and np.max(tr.rotation_error) < 0.01
    dq = np.diff(np.vstack((Q0, tr.q)), axis=0) / session.settings.dt
    assert np.all(np.abs(dq) <= urdf_velocities(yumi) * (1 + 1e-9))
    # the held pose, checked by forward kinematics of the final configuration
    pf, qf = yumi.tcp_pose(tr.q[-1])
    assert np.linalg.norm(pf - p) < 1e-4


def test_moving_pose_is_tracked(yumi):
    opts, p, quat = _options(yumi, Q0)
    session = FollowSession(yumi, opts, FollowSettings())
    robot = sim.PositionRobot(yumi.joint_names, Q0)
    end = p + np.array([0.0, 0.1, 0.0])
    tr = sim.run(
        session,
        robot,
        2.5,
        sim.line_pose("", p, end, 0.05, quat),
        sim.step_wrench("", W2, W2, 0.0),
    )
    assert not tr.held.any()
    assert np.max(tr.position_error) < 1e-3 and np.max(tr.rotation_error) < 0.01
    # at its rate the tool hardly turns (test_moving_pose_starved_loop: a starved loop's turn)
    assert max(_rotation_angle(yumi, q, quat) for q in tr.q) < 1e-3
    pf, _ = yumi.tcp_pose(tr.q[-1])
    assert np.linalg.norm(pf - end) < 1e-3
    dq = np.diff(np.vstack((Q0, tr.q)), axis=0) / session.settings.dt
    assert np.all(np.abs(dq) <= urdf_velocities(yumi) * (1 + 1e-9))
    # downhill while moving: the load ends below holding the start posture's branch still
    assert tr.cost[-1] < tr.cost[1]


def _rotation_angle(model, q, quat):
    """rad between the TCP orientation at q and quat (forward kinematics, quaternion angle)."""
    _, qq = model.tcp_pose(q)
    return 2.0 * float(np.arccos(min(1.0, abs(float(np.dot(qq, quat))))))


def test_moving_pose_starved_loop(yumi):
    """The 10 cm line at 5 cm/s with a starved loop: every other cycle starts 50 ms after the
    previous one instead of 10 ms (a loop on a loaded machine; the joints still move at most
    v_max x the nominal cycle). The target then advances up to 2.5 mm per cycle and the
    acceleration-limited catch-up turns the tool: about 0.010 rad at the line's start, where a
    loop at its rate stays below 0.001 rad (test_moving_pose_is_tracked). This is why the
    DDS test (test_online_node.py::test_follow_moving_pose) holds 0.01 rad only where the loop
    kept its rate and 0.02 rad elsewhere. Checked by forward kinematics of the commands."""
    opts, p, quat = _options(yumi, Q0)
    session = FollowSession(yumi, opts, FollowSettings())
    end = p + np.array([0.0, 0.1, 0.0])
    wrench = WrenchInput("", tuple(W2[:3]), (0.0, 0.0, 0.0), 0.0)
    q, t, k, rot, pos, steps = Q0.copy(), 0.0, 0, [], [], []
    while t < 3.5:
        target = p + min(1.0, 0.05 * t / 0.1) * (end - p)
        pose = PoseInput("", tuple(target), tuple(quat), t)
        c = session.cycle(_inputs(yumi, q, t, pose, wrench._replace(time=t)))
        assert not c.held, c.reason
        steps.append(np.abs(c.q - q))
        q = c.q
        rot.append(_rotation_angle(yumi, q, quat))
        pos.append(float(np.linalg.norm(yumi.tcp_pose(q)[0] - target)))
        t += (0.05, 0.01)[k % 2]
        k += 1
    rot = np.array(rot)
    assert rot.max() > 0.002  # the starvation shows (a loop at its rate: < 0.001 rad)
    assert rot.max() < 0.02
    assert pos[-1] < 1e-4 and rot[-1] < 1e-3  # the line's end, held
    dt = session.settings.dt
    assert np.all(np.array(steps) <= urdf_velocities(yumi) * dt * (1 + 1e-9))


def test_overload_is_reported_not_failed(yumi):
    opts, p, quat = _options(yumi, Q0)
    session = FollowSession(yumi, opts, FollowSettings())
    robot = sim.PositionRobot(yumi.joint_names, Q0)
    big = np.array([0.0, 0.0, 2000.0, 0, 0, 0])
    tr = sim.run(
        session, robot, 0.3, sim.constant_pose("", p, quat), sim.step_wrench("", big, big, 0.0)
    )
    last = tr.cycles[-1]
    assert not last.held and last.overloaded
    assert "effort limit exceeded" in last.reason
    assert np.all(np.isfinite(tr.q))
    tau = np.abs(last.tau)
    assert np.any(tau > yumi.effort_limit)


def _inputs(model, q, t, pose, wrench, js_time=None):
    from loadopt_ros.online import CycleInputs

    return CycleInputs(
        t, tuple(model.joint_names), tuple(q), t if js_time is None else js_time, pose, wrench
    )


@pytest.mark.parametrize(
    "bad, why",
    [
        ("nan_pose", "pose.position[1] is nan"),
        ("frame", "not a frame of the model"),
        ("moving_frame", "moves with the robot"),
        ("stale_wrench", "wrench stale"),
        ("nan_wrench", "wrench.force[0] is nan"),
        ("js_stop", "joint_states stopped"),
        ("js_nan", "is nan"),
        ("quat", "not a unit quaternion"),
    ],
)
def test_bad_streams_hold_the_last_command(yumi, bad, why):
    opts, p, quat = _options(yumi, Q0)
    session = FollowSession(yumi, opts, FollowSettings())
    pose = PoseInput("", tuple(p), tuple(quat), 0.0)
    wrench = WrenchInput("", tuple(W2[:3]), (0.0, 0.0, 0.0), 0.0)
    q = Q0.copy()
    prev = Q0.copy()
    for k in range(5):
        c = session.cycle(_inputs(yumi, q, k * 0.01, pose, wrench._replace(time=k * 0.01)))
        assert not c.held
        prev, q = q, c.q
    last = c.q.copy()
    t = 0.05
    js_time = t
    q_in = q.copy()
    if bad == "nan_pose":
        pose = pose._replace(position=(p[0], float("nan"), p[2]))
    elif bad == "frame":
        pose = pose._replace(frame="world_of_someone_else")
    elif bad == "moving_frame":
        pose = pose._replace(frame="yumi_link_3_r")
    elif bad == "quat":
        pose = pose._replace(orientation=(0.0, 0.0, 0.0, 2.0))
    elif bad == "nan_wrench":
        wrench = wrench._replace(force=(float("nan"), 0.0, 0.0))
    elif bad == "js_stop":
        js_time = t - 0.5
    elif bad == "js_nan":
        q_in[2] = float("nan")
    wrench = wrench._replace(time=t - 1.0 if bad == "stale_wrench" else t)
    c = session.cycle(_inputs(yumi, q_in, t, pose, wrench, js_time))
    assert c.held and c.mode == "hold"
    assert why in c.reason, c.reason
    # a hold brakes (docs/online.md): the step shrinks towards 0, never grows or turns, by at
    # most the acceleration limit (URDF velocity / 0.1 s) x cycle^2, until the command stands
    d_prev, d = last - prev, c.q - last
    assert np.all(np.abs(d) <= np.abs(d_prev) + 1e-15) and np.all(d * d_prev >= 0)
    assert np.all(np.abs(d - d_prev) <= urdf_velocities(yumi) / 0.1 * 1e-4 + 1e-12)
    for k in range(30):
        last, c = c.q, session.cycle(_inputs(yumi, q_in, t + 0.01 * k, pose, wrench, js_time))
    assert c.held and np.array_equal(c.q, last)


def test_no_command_before_the_first_good_cycle(yumi):
    opts, p, quat = _options(yumi, Q0)
    session = FollowSession(yumi, opts, FollowSettings())
    from loadopt_ros.online import CycleInputs

    c = session.cycle(CycleInputs(0.0))
    assert c.q is None and c.mode == "wait" and "no joint_states" in c.reason
    pose = PoseInput("", tuple(p), tuple(quat), 0.0)
    c = session.cycle(_inputs(yumi, Q0, 0.0, pose, None))
    assert c.q is None and "no wrench" in c.reason


def test_sensor_wrench_convention_against_frame_jacobian(yumi):
    """Loads of a sensor reading in a moving frame: tool_wrench's w through the TCP Jacobian
    equals minus the reading through pinocchio's LOCAL Jacobian of the sensor frame."""
    q = Q0 + 0.1
    F, M = np.array([3.0, -2.0, 7.0]), np.array([0.2, 0.5, -0.1])
    w = tool_wrench(yumi, q, WrenchInput("yumi_link_7_r", tuple(F), tuple(M), 0.0))
    _, J = __import__("loadopt_ros.statics", fromlist=["x"]).loads_and_jacobian(yumi, q, w)
    via_tcp = J.T @ w
    m = yumi.pin_model
    d = m.createData()
    qp = yumi.to_pinocchio(q)
    pin.computeJointJacobians(m, d, qp)
    pin.updateFramePlacements(m, d)
    Js = pin.getFrameJacobian(m, d, m.getFrameId("yumi_link_7_r"), pin.LOCAL)
    direct = -(Js.T @ np.concatenate((F, M)))
    assert np.allclose(via_tcp, direct, atol=1e-9)
    # the exerted convention is the negative
    w2 = tool_wrench(yumi, q, WrenchInput("yumi_link_7_r", tuple(F), tuple(M), 0.0), False)
    assert np.allclose(w2, -w)


@pytest.mark.parametrize("objective", ["max", "force"])
def test_other_objectives_descend(yumi, objective):
    opts, p, quat = _options(yumi, Q0, objective=objective)
    session = FollowSession(yumi, opts, FollowSettings())
    robot = sim.PositionRobot(yumi.joint_names, Q0)
    tr = sim.run(
        session, robot, 2.0, sim.constant_pose("", p, quat), sim.step_wrench("", W2, W2, 0.0)
    )
    best, _ = local_optimum(yumi, p, quat, -W2, Q0, objective=objective)
    assert tr.cost[-1] < tr.cost[0]
    assert tr.cost[-1] <= best + 0.02 * abs(best)
    assert np.max(tr.position_error) < 1e-3


def test_replay_gives_the_same_commands(yumi):
    opts, p, quat = _options(yumi, Q0)
    settings = FollowSettings()
    session = FollowSession(yumi, opts, settings)
    robot = sim.PositionRobot(yumi.joint_names, Q0, lag=2)
    pose_fn = sim.line_pose("", p, p + [0.0, 0.05, 0.0], 0.05, quat)
    wrench_fn = sim.step_wrench("", W1, W2, 0.3)
    records = []
    for k in range(80):
        t = k * settings.dt
        state = session.state()
        inp = _inputs(yumi, robot.q, t, pose_fn(t), wrench_fn(t))
        c = session.cycle(inp)
        robot.command(c.q)
        if k % 3 == 0:  # a decimated log still replays exactly
            records.append(cycle_record(state, inp, c))
    res = replay(yumi, opts, settings, records)
    assert res.cycles == len(records) and not res.mismatches and res.max_difference == 0.0
    # a changed input gives another command, and replay says so
    rec = records[10]
    rec["inputs"]["pose"][1] = [v + 0.001 for v in rec["inputs"]["pose"][1]]
    res = replay(yumi, opts, settings, records)
    assert res.mismatches == [10]


def test_panda_with_a_floor_keeps_the_margin_and_converges():
    """Another 7-joint arm, collision on (SRDF, a floor plane): the wrench step converges on its
    branch and every command keeps every pair >= the margin (coal's exact distances)."""
    from loadopt_ros.collision import Obstacle

    srdf = sc.panda_srdf()
    panda = sc.panda(srdf=srdf)
    floor = (Obstacle("floor", "plane", (0, 0, 1, 0.0), touch_links=("panda_link0",)),)
    q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])
    opts, p, quat = _options(panda, q0, obstacles=floor)
    session = FollowSession(panda, opts, FollowSettings())
    robot = sim.PositionRobot(panda.joint_names, q0)
    down, side = np.array([0.0, 0, 20.0, 0, 0, 0]), np.array([0.0, 15.0, 0, 0, 0, 0])
    tr = sim.run(
        session, robot, 2.5, sim.constant_pose("", p, quat), sim.step_wrench("", down, side, 0.5)
    )
    assert not tr.held.any()
    best, _ = local_optimum(panda, p, quat, -side, tr.q[49], obstacles=floor)
    assert tr.cost[-1] <= 1.01 * best
    assert np.max(tr.position_error) < 1e-3 and np.max(tr.rotation_error) < 0.01
    dq = np.diff(np.vstack((q0, tr.q)), axis=0) / session.settings.dt
    assert np.all(np.abs(dq) <= urdf_velocities(panda) * (1 + 1e-9))
    man = session.follower.man
    pairs = [c for c in man.constraints if hasattr(c, "closest")]
    assert pairs  # self-collision and the floor are checked
    for q in tr.q[::10]:
        for c in pairs:
            assert c.closest(q).distance >= opts.collision_margin - 1e-5
