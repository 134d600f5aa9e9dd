"""The follow mode's command stream as a robot takes it (loadopt_ros.online, no ROS): in every mode
(start, resynchronisation to lagging joint_states, a target jump, a branch switch, a stream loss,
the stop at the end) every command step is within the URDF velocity limits x cycle, read from the
URDF text (not through pinocchio), and consecutive steps differ by at most the documented
acceleration limit (URDF velocity / 0.1 s) x cycle^2; the goal's limits only lower them. Also the
stamp-based joint_states age, the unreachable target, absurd wrenches and poses, the pose
timeout, the settings' bounds."""

import numpy as np
import pinocchio as pin
import pytest

import solver_common as sc
from loadopt_ros.exceptions import InvalidTask
from loadopt_ros.online import FollowSession, FollowSettings, PoseInput, WrenchInput
from loadopt_ros.online.limiter import CommandLimiter
from loadopt_ros.online.session import CycleInputs
from loadopt_ros.task import LoadTask
from test_online import Q0, local_optimum, urdf_velocities

DT = 0.01
RAMP = 0.1  # s, docs/online.md: the default acceleration limit is the URDF velocity / 0.1 s
EPS = 1e-12


@pytest.fixture(scope="module")
def yumi():
    return sc.shipped("yumi_right")


def _session(model, q0=Q0, **kw):
    p, quat = model.tcp_pose(q0)
    task = LoadTask(position=p, orientation=quat, wrench=np.zeros(6))
    return FollowSession(model, task, FollowSettings(**kw)), p, quat


class Robot:
    """A position-controlled robot whose joint_states lag its commands by ``lag`` cycles and whose
    stamps say so (joint_time = when the position was true)."""

    def __init__(self, q0, lag=0):
        self.hist = [(0.0, np.array(q0, dtype=float))]
        self.lag = lag
        self.q = np.array(q0, dtype=float)

    def command(self, t, q):
        if q is not None:
            self.q = np.array(q)
        self.hist.append((t, self.q.copy()))

    def joint_states(self):
        return self.hist[max(0, len(self.hist) - 1 - self.lag)]


def _run(session, robot, names, steps, pose_at, wrench_at, t0=0.0, js_ok=lambda t: True):
    cmds, cycles = [], []
    js = robot.joint_states()
    for k in range(steps):
        t = t0 + k * DT
        if js_ok(t):
            js = robot.joint_states()
        inp = CycleInputs(t, names, tuple(js[1]), js[0], pose_at(t), wrench_at(t))
        c = session.cycle(inp)
        robot.command(t, c.q)
        cycles.append(c)
        if c.q is not None:
            cmds.append(np.array(c.q))
    return cmds, cycles


def assert_steps(cmds, model, start=Q0, scale=1.0):
    """Every step within v dt, every change of step within a dt^2 (the first from rest at
    ``start``, where the robot stood)."""
    v = urdf_velocities(model) * scale
    a = urdf_velocities(model) / RAMP
    q = np.vstack((start, np.array(cmds)))
    d = np.diff(q, axis=0)
    assert np.all(np.abs(d) <= v * DT + EPS), float(np.max(np.abs(d) / (v * DT)))
    dd = np.diff(np.vstack((np.zeros(q.shape[1]), d)), axis=0)
    assert np.all(np.abs(dd) <= a * DT * DT + EPS), float(np.max(np.abs(dd) / (a * DT * DT)))


def _pose(p, quat, t_sent=None):
    return lambda t: PoseInput("", tuple(p), tuple(quat), t if t_sent is None else t_sent)


def _wrench(f):
    return lambda t: WrenchInput("", tuple(f[:3]), tuple(f[3:]), t)


def test_limiter_property_random_wants():
    """Random wanted positions, limits and starts: each step within v dt, each change within
    a dt^2, never past a joint limit from a start inside at rest."""
    rng = np.random.default_rng(7)
    for _ in range(40):
        n = 7
        v, a = rng.uniform(0.5, 4, n), rng.uniform(2, 30, n)
        lo, hi = -rng.uniform(0.2, 3, n), rng.uniform(0.2, 3, n)
        lim = CommandLimiter(v, a, lo, hi, DT)
        q, d = rng.uniform(lo, hi), np.zeros(n)
        for k in range(300):
            want = q + rng.normal(0, 1.0, n) if k % 37 else q  # jumps, and holds now and then
            q1, d1 = lim.limit(q, d, want)
            assert np.all(np.abs(d1) <= v * DT + EPS)
            assert np.all(np.abs(d1 - d) <= a * DT * DT + EPS)
            assert np.all(q1 >= lo - EPS) and np.all(q1 <= hi + EPS)
            q, d = q1, d1
        # a hold brakes to a stop within v / a + 2 cycles
        for _ in range(int(np.max(v / a) / DT) + 3):
            q, d = lim.limit(q, d, q)
        assert lim.stopped(d)


@pytest.mark.parametrize("lag", [10, 20, 30])  # 0.1, 0.2, 0.3 s
def test_lagging_joint_states_no_jumps_and_settle(yumi, lag):
    """joint_states 0.1-0.3 s old (their stamps say so), a 5 cm target jump: the command stream
    stays within the limits, is never resynchronised, and the pose settles."""
    session, p, quat = _session(yumi, joint_states_timeout=0.5)
    robot = Robot(Q0, lag)
    names = tuple(yumi.joint_names)
    p2 = p + np.array([-0.03, 0.02, -0.02])
    pose = lambda t: PoseInput("", tuple(p if t < 0.5 else p2), tuple(quat), t)  # noqa: E731
    cmds, cycles = _run(session, robot, names, 400, pose, _wrench([0, 0, -10.0, 0, 0, 0]))
    assert_steps(cmds, yumi)
    assert not [c.reason for c in cycles if "resynchronised" in c.reason]
    got, _ = yumi.tcp_pose(cmds[-1])
    assert np.linalg.norm(got - p2) < 1e-4


def test_every_mode_within_limits(yumi):
    """Start, a target jump, a resync (the robot is pushed off its command), a stream loss, a
    branch switch, the stop: one stream, every step within the limits."""
    session, p, quat = _session(yumi)
    robot = Robot(Q0, 2)
    names = tuple(yumi.joint_names)
    w = _wrench([0, 0, 20.0, 0, 0, 0])
    p2 = p + np.array([0.0, 0.14, 0.0])  # the 14 cm jump of the issue
    all_cmds = []
    c, cyc = _run(session, robot, names, 60, _pose(p, quat), w)
    all_cmds += c
    c, cyc = _run(session, robot, names, 80, _pose(p2, quat), w, 0.6)
    all_cmds += c
    robot.q = robot.q + 0.3  # pushed: the next joint_states are far off the command
    robot.hist.append((1.4, robot.q.copy()))
    robot.lag = 0
    c, cyc = _run(session, robot, names, 80, _pose(p2, quat), w, 1.41)
    all_cmds += c
    assert any("resynchronised" in x.reason for x in cyc)
    c, cyc = _run(session, robot, names, 60, _pose(p2, quat), w, 2.3, js_ok=lambda t: t < 2.5)
    all_cmds += c
    assert any("joint_states stopped" in x.reason for x in cyc)
    session.switch_to(np.array(all_cmds[-1]) + 0.2, 3.0)
    c, cyc = _run(session, robot, names, 60, _pose(p2, quat), w, 3.0)
    all_cmds += c
    while (s := session.stop()) is not None:
        all_cmds.append(np.array(s.q))
    assert_steps(all_cmds, yumi)
    assert np.max(np.abs(all_cmds[-1] - all_cmds[-2])) <= EPS  # stopped


def test_goal_velocity_limits_only_lower_the_urdf(yumi):
    """velocity_limits [1e6] x 7 and a 14 cm pose jump: steps within the URDF limits."""
    session, p, quat = _session(yumi, velocity_limits=[1e6] * 7)
    assert np.allclose(session.follower.vmax, urdf_velocities(yumi))
    robot = Robot(Q0)
    p2 = p + np.array([0.0, 0.14, 0.0])
    cmds, _ = _run(session, robot, tuple(yumi.joint_names), 200, _pose(p2, quat), _wrench([0] * 6))
    assert_steps(cmds, yumi)
    slow, _, _ = _session(yumi, velocity_limits=[0.1] * 7, acceleration_limits=[1.0] * 7)
    assert np.allclose(slow.limiter.vdt, 0.1 * DT)
    assert np.allclose(slow.limiter.adt2, 1.0 * DT * DT)


@pytest.mark.parametrize("offset", [5.0, 1e300])
def test_unreachable_target_holds(yumi, offset):
    """A target 5 m or 1e300 m away: the session holds (brakes) and says why; never at_optimum,
    never driving on."""
    session, p, quat = _session(yumi)
    robot = Robot(Q0)
    names = tuple(yumi.joint_names)
    w = _wrench([0] * 6)
    _run(session, robot, names, 30, _pose(p, quat), w)
    far = p + np.array([offset, 0, 0])
    cmds, cycles = _run(session, robot, names, 100, _pose(far, quat), w, 0.3)
    assert all(c.held and not c.at_optimum for c in cycles)
    assert "unreachable" in cycles[-1].reason or "not a physical value" in cycles[-1].reason
    assert np.max(np.abs(cmds[-1] - cmds[-2])) <= EPS


def test_unreachable_inside_the_reach_sphere_stalls_then_holds(yumi):
    """A target inside the reach sphere that no configuration reaches (behind the base, pointing
    through it): the pose error stalls, the mode becomes "unreachable" within 1.5 s of stalling,
    the arm stops; a reachable target resumes."""
    session, p, quat = _session(yumi)
    robot = Robot(Q0)
    names = tuple(yumi.joint_names)
    w = _wrench([0] * 6)
    r = session.reach
    target = r.center + 0.97 * r.radius * np.array([0.0, 0.0, -1.0])  # through the table
    cmds, cycles = _run(session, robot, names, 500, _pose(target, quat), w)
    modes = [c.mode for c in cycles]
    assert modes[-1] == "unreachable", cycles[-1].reason
    assert not any(c.at_optimum for c in cycles)
    assert np.max(np.abs(cmds[-1] - cmds[-2])) <= EPS
    assert_steps(cmds, yumi)
    c2, cyc2 = _run(session, robot, names, 300, _pose(p, quat), w, 5.0)
    assert cyc2[-1].mode == "follow"
    assert_steps(cmds + c2, yumi)


@pytest.mark.parametrize(
    "force, field", [([1e200, 0, 0], "wrench.force"), ([0, 0, 2e5], "wrench.force")]
)
def test_absurd_wrench_is_held_with_a_reason(yumi, force, field):
    session, p, quat = _session(yumi)
    robot = Robot(Q0)
    names = tuple(yumi.joint_names)
    _run(session, robot, names, 20, _pose(p, quat), _wrench([0] * 6))
    _, cycles = _run(session, robot, names, 5, _pose(p, quat), _wrench(force + [0, 0, 0]), 0.2)
    assert all(c.held for c in cycles)
    assert field in cycles[-1].reason and "not a physical value" in cycles[-1].reason


def test_pose_timeout(yumi):
    session, p, quat = _session(yumi, pose_timeout=0.1)
    robot = Robot(Q0)
    cmds, cycles = _run(
        session, robot, tuple(yumi.joint_names), 40, _pose(p, quat, 0.0), _wrench([0] * 6)
    )
    assert not cycles[5].held
    assert cycles[-1].held and "pose stream stopped" in cycles[-1].reason


@pytest.mark.parametrize(
    "kw, word",
    [
        ({"rate_hz": 2000.0}, "rate_hz"),
        ({"rate_hz": float("nan")}, "rate_hz"),
        ({"velocity_scale": 0.0}, "velocity_scale"),
        ({"pose_timeout": -1.0}, "pose_timeout"),
    ],
)
def test_settings_bounds(kw, word):
    with pytest.raises(InvalidTask, match=word):
        FollowSettings(**kw)


def test_acceleration_limits_refused_naming_the_joint(yumi):
    s = FollowSettings(acceleration_limits=[1.0] * 6 + [float("nan")])
    with pytest.raises(InvalidTask, match=r"acceleration_limits\[6\]"):
        s.joint_accelerations(yumi)


@pytest.mark.parametrize("robot, tight", [("yumi_right", 0.8), ("ur5e_track", 0.7)])
def test_reach_sphere_holds_every_sampled_tcp(robot, tight):
    """Brute force: 2000 random configurations within the joint limits; every TCP lies inside
    the reach sphere, and the sphere is not loose (the farthest sample reaches ``tight`` of it;
    less on the track, whose sphere is centred at the track's origin)."""
    from loadopt_ros.online.reach import reach_sphere

    model = sc.shipped(robot)
    r = reach_sphere(model)
    rng = np.random.default_rng(3)
    lo = np.where(np.isfinite(model.lower), model.lower, -np.pi)
    hi = np.where(np.isfinite(model.upper), model.upper, np.pi)
    far = 0.0
    for _ in range(2000):
        p, _ = model.tcp_pose(rng.uniform(lo, hi))
        far = max(far, float(np.linalg.norm(p - r.center)))
    assert far <= r.radius + 1e-9, (far, r.radius)
    assert far >= tight * r.radius, (far, r.radius)


def _tcp_position_error(model, q, p_target) -> float:
    """|p_tcp(q) - p_target| (m) by pinocchio's forward kinematics directly (base frame)."""
    pm = model.pin_model
    data = pm.createData()
    pin.framesForwardKinematics(pm, data, model.to_pinocchio(q))
    bMt = model.oMb.inverse() * data.oMf[model.tcp_id]
    return float(np.linalg.norm(bMt.translation - p_target))


def test_joint_at_its_limit_does_not_stall_the_pose():
    """The UR5e on its track presses 40 N down; the load step drives track_joint to
    its limit minus zeta1. The pose must still be held by the other joints (the offline answer
    holds it with the same track value): the error falls below 0.1 mm (pinocchio's forward
    kinematics), the session never says unreachable, and every command keeps the velocity and
    acceleration limits and the joint limits."""
    from loadopt_ros.online import simulate as sim
    from loadopt_ros.sim.scenarios import scenario_task

    _, model, task = scenario_task("ur5e_track")
    q0 = np.asarray(task.q_init, dtype=float)
    opts = LoadTask(position=task.position, orientation=task.orientation, wrench=np.zeros(6))
    session = FollowSession(model, opts, FollowSettings())
    robot = sim.PositionRobot(model.joint_names, q0)
    pose = sim.constant_pose("", task.position, task.orientation)
    reading = np.array([0.0, 0.0, 40.0, 0.0, 0.0, 0.0])  # F/T: the surface pushes up
    wrench = sim.step_wrench("", np.zeros(6), reading, 0.2)
    tr = sim.run(session, robot, 3.0, pose, wrench)
    modes = {c.mode for c in tr.cycles}
    assert modes == {"follow"}, (modes, tr.cycles[-1].reason)
    np.testing.assert_allclose(tr.cycles[-1].wrench[:3], [0.0, 0.0, -40.0], atol=1e-9)
    track = model.joint_names.index("track_joint")
    cmds = np.array([c.q for c in tr.cycles])
    lo_track = model.lower[track] + task.zeta1
    assert np.min(cmds[:, track]) <= lo_track + 1e-3, "the scenario no longer reaches the limit"
    assert np.all(cmds >= model.lower - EPS) and np.all(cmds <= model.upper + EPS)
    assert_steps(list(cmds), model, start=q0)
    p_target = np.asarray(task.position, dtype=float)
    at_limit = np.flatnonzero(cmds[:, track] <= lo_track + 1e-3)
    late = [_tcp_position_error(model, q, p_target) for q in cmds[at_limit[0] + 100 :]]
    assert len(late) > 50 and max(late) < 1e-4, max(late, default=None)
    # and it settles on the optimum the offline SLSQP refinement finds from the start, which
    # holds the track at the same limit: the status says so
    best, q_best = local_optimum(model, p_target, task.orientation, task.wrench, q0)
    assert abs(q_best[track] - lo_track) < 1e-6, q_best
    assert abs(tr.cost[-1] - best) <= 1e-3 * best, (tr.cost[-1], best)
    last = tr.cycles[-1]
    assert last.at_optimum and "track_joint" in last.active, (last.active, last.reason)


def test_pose_correction_solves_again_without_a_joint_at_its_limit():
    """One cycle (``Follower.step``) at the track's limit minus zeta1 with the target 2 mm
    further along the track: the track may not move past its limit, so the other joints must
    take the whole correction (before: the correction was scaled to nothing). The error at the
    command, by pinocchio's forward kinematics, is second order small."""
    from loadopt_ros.online.follower import Follower
    from loadopt_ros.sim.scenarios import scenario_task

    _, model, task = scenario_task("ur5e_track")
    track = model.joint_names.index("track_joint")
    q = np.array([0.0, 0.0, -1.4377, 2.4567, -2.589, -1.57, 0.0])
    q[track] = model.lower[track] + task.zeta1
    p, quat = model.tcp_pose(q)
    q_down = q.copy()
    q_down[track] -= 1e-3
    along = model.tcp_pose(q_down)[0] - p  # the TCP's motion per mm of track towards the limit
    target = p + 2.0 * along
    opts = LoadTask(position=target, orientation=quat, wrench=np.zeros(6))
    follower = Follower(model, opts, FollowSettings())
    assert _tcp_position_error(model, q, target) > 1.9e-3
    step = follower.step(q, np.zeros(6))
    assert step.q_next[track] >= q[track] - EPS, step.q_next[track] - q[track]
    assert not step.pose_limited
    assert _tcp_position_error(model, step.q_next, target) < 1e-5


def _goal(**kw):
    from types import SimpleNamespace

    fields = dict(rate_hz=0.0, velocity_scale=1.0, velocity_limits=[], acceleration_limits=[])
    return SimpleNamespace(**{**fields, **kw})


FOLLOW_VALUES = {
    "follow_rate_hz": 50.0,
    "follow_joint_states_timeout": 0.2,
    "follow_wrench_timeout": 0.3,
    "follow_pose_timeout": 0.0,
}


def test_goal_settings_take_the_parameters_and_name_a_bad_field():
    """A Follow goal's values -> FollowSettings without DDS: 0 takes the node's rate, the
    timeouts are the node's, an empty limit list is None; every bad number is refused naming
    the field and the value."""
    from loadopt_ros.online.settings import MAX_VELOCITY_VALUES, settings_for_goal

    s = settings_for_goal(_goal(), FOLLOW_VALUES)
    assert (s.rate_hz, s.velocity_limits, s.acceleration_limits) == (50.0, None, None)
    assert (s.joint_states_timeout, s.wrench_timeout, s.pose_timeout) == (0.2, 0.3, 0.0)
    goal = _goal(rate_hz=250.0, velocity_scale=0.5, velocity_limits=[1.0])
    s = settings_for_goal(goal, FOLLOW_VALUES)
    assert (s.rate_hz, s.velocity_scale, list(s.velocity_limits)) == (250.0, 0.5, [1.0])
    refused = [
        (dict(rate_hz=float("nan")), "rate_hz is nan: must be within [1, 1000], or 0"),
        (dict(rate_hz=0.5), "rate_hz is 0.5: must be within [1, 1000]"),
        (dict(velocity_scale=0.0), "velocity_scale is 0.0: must be within (0, 1]"),
        (dict(velocity_scale=float("inf")), "velocity_scale is inf"),
        (
            dict(acceleration_limits=[1.0] * (MAX_VELOCITY_VALUES + 1)),
            f"acceleration_limits has {MAX_VELOCITY_VALUES + 1} values: at most",
        ),
    ]
    for fields, text in refused:
        with pytest.raises(InvalidTask) as err:
            settings_for_goal(_goal(**fields), FOLLOW_VALUES)
        assert text in str(err.value), (fields, str(err.value))
