"""The robot zoo: every arm of six or more joints of example-robot-data, loaded from its
URDF alone (no SRDF), collision on by default, as a user would (``bench/zoo.py`` has the table).

Per robot: its collision geometry loads (every ``<collision>`` element of the URDF, meshes through
``package://``); reachable poses (the forward kinematics of seeded random configurations that are
collision-free) are answered; each answer holds the pose, stays within the limits and is
collision-free by the test's own check (``bench/zoo_check.py``: pinocchio + coal over the pairs
of its own MoveIt-like rule, not the product's); its loads and the reported reduction agree with
loads computed here on the full URDF model; a short path of 4 waypoints is solved. TIAGo also
goes through the node over DDS. A robot that cannot work is an entry with its reason, asserted.
"""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from bench.zoo import BY_NAME, ROBOTS, load, urdf_path
from bench.zoo_check import checker, reachable_configurations, sample_range
from loadopt_ros import LoadoptError, search
from loadopt_ros.path import PathStatus, path_task, Waypoint, solve_path
from loadopt_ros.result import Status
from loadopt_ros.task import LoadTask

POSES = 2  # per robot (the bench does the big numbers)
BUDGET = 1.0  # s per solve
PATH_BUDGET = 10.0  # s per path (an upper bound: a quiet machine needs far less)
ANSWERED = (Status.SUCCESS, Status.TIME_BUDGET_REACHED, Status.EFFORT_LIMIT_EXCEEDED)
CHECK_TOL = 1e-4  # m: GJK tolerance of the test's own distance
WORKING = [r for r in ROBOTS if r.expected_failure is None]
FAILING = [r for r in ROBOTS if r.expected_failure is not None]

_cache = {}


def _robot(robot):
    """(model, checker) of a zoo robot, built once per test run."""
    if robot.name not in _cache:
        model = load(robot)
        _cache[robot.name] = (model, checker(robot, model))
    return _cache[robot.name]


def _task(model, robot, q, **kw):
    p, quat = model.tcp_pose(q)
    return LoadTask(
        position=p, orientation=quat, wrench=[0, 0, -robot.push, 0, 0, 0], time_budget=BUDGET, **kw
    )


def _rotation_angle(R):
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))


def _check_answer(robot, model, check, task, q):
    """The answer q holds the task's pose, is within the limits and collision-free, by the
    test's own computations on the full URDF."""
    p, R = check.frame_pose(q, robot.tcp_frame, model.base_frame)
    x, y, z, w = task.orientation
    import pinocchio as pin

    R_target = pin.Quaternion(w, x, y, z).matrix()
    assert np.linalg.norm(p - task.position) < 1e-4, (robot.name, p, task.position)
    assert _rotation_angle(R_target.T @ R) < 1e-4, robot.name
    finite = np.isfinite(model.lower)
    assert np.all(q[finite] >= model.lower[finite] - 1e-9), robot.name
    assert np.all(q[finite] <= model.upper[finite] + 1e-9), robot.name
    d, pair = check.clearance(q)
    assert d >= -CHECK_TOL, f"{robot.name}: {pair} at {d * 1000:.2f} mm (the test's check)"
    return d


def _answers_reachable_poses(robot):
    model, check = _robot(robot)
    cm = model.collision_model()
    n_collision = sum(1 for _ in ET.parse(urdf_path(robot)).getroot().iter("collision"))
    assert cm is not None and cm.geom.ngeoms == n_collision, robot.name
    rng = np.random.default_rng(sum(map(ord, robot.name)))
    qs = reachable_configurations(check, model, rng, POSES, margin=0.01)
    assert len(qs) == POSES, f"{robot.name}: the sample has too few collision-free configurations"
    for q in qs:
        task = _task(model, robot, q)
        res = search.solve(model, task)
        assert res.status in ANSWERED, f"{robot.name}: {res.status.name}: {res.message}"
        _check_answer(robot, model, check, task, res.q)
        # loads and the reported reduction, recomputed on the full model
        tau = check.loads(res.q, task.wrench, robot.tcp_frame, model.base_frame)
        np.testing.assert_allclose(res.tau, tau, atol=1e-6 * max(1.0, np.abs(tau).max()))
        cost = float(np.sqrt(tau @ tau))
        start = check.loads(res.q_initial, task.wrench, robot.tcp_frame, model.base_frame)
        start_cost = float(np.sqrt(start @ start))
        assert res.cost == pytest.approx(cost, rel=1e-6, abs=1e-9)
        assert cost <= start_cost * (1 + 1e-9) + 1e-9, robot.name
        assert res.reduction == pytest.approx(
            100.0 * (start_cost - cost) / start_cost, abs=1e-6
        ), robot.name


def _path_configurations(check, model, q0, rng, count=4, step=0.04, tries=30):
    """``count`` configurations from q0 along one random joint direction, ``step`` rad (or m)
    per joint and waypoint at most, each collision-free by the test's check with 12 mm to spare
    on the pairs that are apart at q0 by more than that (see reachable_configurations)."""
    lo, hi = sample_range(model)
    need = np.where(check.distances(q0) >= 0.012, 0.012, 0.0)
    for _ in range(tries):
        dq = rng.uniform(-step, step, size=model.nq)
        qs = [np.clip(q0 + k * dq, lo, hi) for k in range(count)]
        if all(np.all(check.distances(q) >= need) for q in qs[1:]):
            return qs
    return None


def _solves_a_short_path(robot):
    model, check = _robot(robot)
    rng = np.random.default_rng(7 + sum(map(ord, robot.name)))
    # the path starts at the answer to a sample's pose (a configuration the product holds
    # admissible: on a 6-joint arm the sample itself may be within the margin of a pair the
    # product checks and the zoo's rule does not), then moves along a random joint direction
    for q in reachable_configurations(check, model, rng, 3, margin=0.01):
        first = search.solve(model, _task(model, robot, q))
        if first.q is not None:
            break
    assert first.q is not None, f"{robot.name}: {first.status.name}: {first.message}"
    qs = _path_configurations(check, model, first.q, rng)
    assert qs is not None, f"{robot.name}: no collision-free short path near the sample"
    waypoints = []
    for q in qs:
        p, quat = model.tcp_pose(q)
        waypoints.append(Waypoint(position=p, orientation=quat))
    task = path_task(waypoints, wrench=[0, 0, -robot.push, 0, 0, 0], time_budget=PATH_BUDGET)
    res = solve_path(model, task)
    # EFFORT_LIMIT_EXCEEDED is an answer too (PR2's URDF limits leave out its counterbalance)
    ok = res.success or res.status == PathStatus.EFFORT_LIMIT_EXCEEDED
    assert ok and res.complete, f"{robot.name}: {res.status.name}: {res.message}"
    steps = np.abs(np.diff(res.q, axis=0))
    assert np.all(steps <= task.max_joint_step + 1e-9), robot.name
    for wp_task, q in zip(task.tasks, res.q):
        _check_answer(robot, model, check, wp_task, q)


@pytest.mark.parametrize("robot", WORKING, ids=lambda r: r.name)
def test_zoo_robot_answers_reachable_poses(robot):
    _answers_reachable_poses(robot)


@pytest.mark.parametrize("robot", WORKING, ids=lambda r: r.name)
def test_zoo_robot_solves_a_short_path(robot):
    _solves_a_short_path(robot)


@pytest.mark.parametrize("robot", FAILING, ids=lambda r: r.name)
def test_zoo_robot_that_cannot_work_says_why(robot):
    """The same checks fail, with the message the entry names (when this test fails because
    the checks pass, the defect is fixed: drop the entry's expected_failure)."""
    assert robot.expected_failure and robot.match
    with pytest.raises((AssertionError, LoadoptError)) as err:
        _answers_reachable_poses(robot)
        _solves_a_short_path(robot)
    assert robot.match in str(err.value), (robot.expected_failure, str(err.value))


def test_zoo_table_names_real_frames():
    """Every entry's TCP frame is a link of its URDF, and the table has the robots the issue
    names."""
    for robot in ROBOTS:
        links = {el.get("name") for el in ET.parse(urdf_path(robot)).getroot().iter("link")}
        assert robot.tcp_frame in links, robot.name
    for name in ("panda", "ur3", "ur5", "ur10", "xarm7", "z1", "tiago", "tiago_pro"):
        assert name in BY_NAME
    assert any(n.startswith("kinova") for n in BY_NAME)
    assert any(n.startswith(("baxter", "pr2")) for n in BY_NAME)


def test_tiago_through_the_node_from_its_urdf_file(start_node):
    """TIAGo as a ROS user starts it: ``robot_model`` (the URDF file of example-robot-data, no
    SRDF), ``tcp_frame``, every other parameter at its default (collision on). Reachable poses are
    answered over DDS and the answers are collision-free by the test's own check."""
    from loadopt_ros.ros.requests import request_message

    robot = BY_NAME["tiago"]
    model, check = _robot(robot)
    handle = start_node(
        "-p", f"robot_model:={urdf_path(robot)}", "-p", f"tcp_frame:={robot.tcp_frame}"
    )
    rng = np.random.default_rng(1818)
    qs = reachable_configurations(check, model, rng, POSES, margin=0.01)
    assert len(qs) == POSES
    for q in qs:
        task = _task(model, robot, q)
        req = request_message(task.position, task.orientation, task.wrench, time_budget=2.0)
        resp = handle.call(req, timeout=60.0)
        assert resp.success, f"status {resp.status}: {resp.message}"
        assert resp.collision_checked, resp.message
        by_name = dict(zip(resp.configuration.name, resp.configuration.position))
        q_answer = np.array([by_name[n] for n in model.joint_names])
        _check_answer(robot, model, check, task, q_answer)
        assert np.isfinite(resp.reduction) and resp.cost <= resp.initial_cost + 1e-9
