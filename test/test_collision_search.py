"""Collision in the search: answers are collision-free, checked by coal directly."""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
import yaml

import coal
from loadopt_ros import robots, search
from loadopt_ros.collision import Obstacle
from loadopt_ros.constraints import ArmAngle, Point
from loadopt_ros.exceptions import InvalidTask
from loadopt_ros.manifold import TaskManifold
from loadopt_ros.result import Status
from loadopt_ros.task import LoadTask
from loadopt_ros.taskfile import load_task_file, task_from_dict, task_to_dict
from solver_common import shipped

PUSH = [0.0, 0.0, -5.0, 0.0, 0.0, 0.0]
BUDGET = 60.0  # s: generous, so that no answer depends on the machine's load


def _srdf(name):
    return str(robots.model_info(name).urdf_path.with_suffix(".srdf"))


@pytest.fixture(scope="module")
def yumi():
    return shipped("yumi", srdf=_srdf("yumi"))


def _coal_shape(ob):
    if ob.shape == "box":
        return coal.Box(*ob.dimensions)
    if ob.shape == "sphere":
        return coal.Sphere(ob.dimensions[0])
    if ob.shape == "plane":
        n = np.array(ob.dimensions[:3])
        return coal.Halfspace(n / np.linalg.norm(n), ob.dimensions[3] / np.linalg.norm(n))
    raise AssertionError(ob.shape)


def min_distance_direct(model, q, obstacles=()):
    """Smallest signed distance over the self pairs and (link, obstacle) pairs at q, by coal
    called on each pair with pinocchio's joint placements (base-frame obstacles only)."""
    cm = model.collision_model()
    m = model.pin_model
    d = m.createData()
    pin.forwardKinematics(m, d, model.to_pinocchio(q))
    objs = cm.geom.geometryObjects

    def tf(o):
        M = d.oMi[o.parentJoint] * o.placement
        return coal.Transform3s(M.rotation, M.translation)

    def dist(g1, t1, g2, t2):
        return coal.distance(g1, t1, g2, t2, coal.DistanceRequest(), coal.DistanceResult())

    out = [
        dist(objs[i].geometry, tf(objs[i]), objs[j].geometry, tf(objs[j]))
        for i, j in cm.self_pairs
    ]
    for ob in obstacles:
        x, y, z, w = ob.orientation
        M = model.oMb * pin.SE3(pin.Quaternion(w, x, y, z).matrix(), np.array(ob.position))
        t_ob = coal.Transform3s(M.rotation, M.translation)
        for g, o in enumerate(objs):
            if cm.links[g] not in ob.touch_links and o.parentJoint != 0:
                out.append(dist(o.geometry, tf(o), _coal_shape(ob), t_ob))
    return min(out)


def test_yumi_forearm_into_the_locked_arm_constrained_answer_is_clean(yumi):
    """The unconstrained optimum puts the right forearm (link_4_r) into the locked left arm (on
    the body): -14 mm; the constrained answer keeps 10 mm and costs 1.3 % more (17.545 ->
    17.779 N m on this machine)."""
    quat = np.array([0.681047, -0.235904, -0.667593, 0.186666])
    t = LoadTask(
        position=[-0.3649, 0.2438, 0.7479],
        orientation=quat / np.linalg.norm(quat),
        wrench=PUSH,
        time_budget=BUDGET,
        fixed_axes=[1, 1, 1, 1, 1, 0],
    )
    free = search.solve(yumi, replace(t, collision=False))
    assert min_distance_direct(yumi, free.q) < -0.005
    res = search.solve(yumi, t)
    assert res.success, res.message
    assert min_distance_direct(yumi, res.q) >= 0.01 - 1e-5
    assert res.min_distance == pytest.approx(min_distance_direct(yumi, res.q), abs=1e-6)
    assert res.cost > free.cost
    assert res.cost < 1.05 * free.cost  # the constrained answer nearby, not a distant one


def test_ur5e_track_table_and_workpiece():
    model = shipped("ur5e_track", srdf=_srdf("ur5e_track"))
    table = Obstacle(
        "table", "plane", (0, 0, 1, 0.0), touch_links=("track_base", "track_carriage")
    )
    work = Obstacle(
        "workpiece", "box", (0.2, 0.2, 0.1), position=(0.5, -0.3, 0.05), touch_links=("tool",)
    )
    t = LoadTask(
        position=[0.5, -0.3, 0.1],
        orientation=[1, 0, 0, 0],
        wrench=[0, 0, -40, 0, 0, 0],
        time_budget=BUDGET,
        fixed_axes=[1, 1, 1, 1, 1, 0],
        obstacles=(table, work),
    )
    free = search.solve(model, replace(t, collision=False))
    assert min_distance_direct(model, free.q, t.obstacles) < 0  # the arm through the carriage
    res = search.solve(model, t)
    assert res.success, res.message
    assert min_distance_direct(model, res.q, t.obstacles) >= 0.01 - 1e-5
    assert res.closest_pair[0] and res.min_distance >= 0.01 - 1e-5


def test_no_collision_free_configuration_gets_its_status():
    model = shipped("yumi_right")
    p, quat = model.tcp_pose(model.neutral())
    ball = Obstacle("ball", "sphere", (0.12,), position=tuple(p))  # around the TCP itself
    res = search.solve(
        model,
        LoadTask(position=p, orientation=quat, wrench=PUSH, time_budget=BUDGET, obstacles=(ball,)),
    )
    assert res.status == Status.NO_ADMISSIBLE_CONFIGURATION == 14
    assert not res.success and res.q is None
    assert "ball" in res.message and "yumi_" in res.message and res.closest_pair[1] == "ball"
    assert res.to_dict()["status"] == "NO_ADMISSIBLE_CONFIGURATION"


def test_colliding_start_is_said_plainly(yumi):
    quat = np.array([-0.175374, -0.37408, 0.836808, -0.359249])
    t = LoadTask(
        position=[0.2477, -0.2251, 0.8227],
        orientation=quat / np.linalg.norm(quat),
        wrench=PUSH,
        time_budget=BUDGET,
    )
    q_bad = search.solve(yumi, replace(t, collision=False)).q  # link_5 in the gripper
    d_bad = min_distance_direct(yumi, q_bad)
    assert d_bad < 0
    res = search.solve(yumi, replace(t, q_init=q_bad))
    assert res.success
    assert "the start itself collides: yumi_link_5_r with yumi_gripper_r" in res.message
    assert res.start_min_distance == pytest.approx(d_bad, abs=1e-6)
    assert min_distance_direct(yumi, res.q) >= 0.01 - 1e-5
    js = res.to_dict()
    assert js["start_closest_pair"] == ["yumi_link_5_r", "yumi_gripper_r"]
    assert js["min_distance"] >= 0.01 - 1e-5


def test_collision_off_answers_are_the_plain_solver(yumi):
    t = LoadTask(
        position=[0.45, -0.1, 0.3],
        orientation=[0, 0.7071068, 0, 0.7071068],
        wrench=PUSH,
        time_budget=BUDGET,
    )
    res = search.solve(yumi, replace(t, collision=False))
    assert np.isnan(res.min_distance) and res.closest_pair == ("", "")


def test_arm_angle_matches_the_seed_example_definition_and_bounds_the_answer():
    import sys
    import os

    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "scripts"))
    import seed_example

    model = shipped("yumi_right")
    t = LoadTask(
        position=[0.45, -0.1, 0.3],
        orientation=[0, 0.7071068, 0, 0.7071068],
        wrench=PUSH,
        time_budget=BUDGET,
        fixed_axes=[1, 1, 1, 1, 1, 0],
        arm_angle_limits=(-1.2, -0.6),
        collision=False,
    )
    aa = next(c for c in TaskManifold(model, t).constraints if isinstance(c, ArmAngle))
    rng = np.random.default_rng(8)
    for q in rng.uniform(model.lower, model.upper, size=(50, model.nq)):
        assert np.degrees(aa.angle(q)) == pytest.approx(
            seed_example.swivel_deg(model, q), abs=1e-9
        )
        g, h = aa.jacobian(Point(q, None, None))[0], 1e-6
        for k in range(model.nq):
            dq = np.zeros(model.nq)
            dq[k] = h
            a, b = aa.angle(q + dq), aa.angle(q - dq)
            fd = np.arctan2(np.sin(a - b), np.cos(a - b)) / (2 * h)
            assert g[k] == pytest.approx(fd, abs=1e-6 * max(1.0, abs(fd)))
    res = search.solve(model, t)
    assert res.success
    assert -1.2 - 1e-5 <= aa.angle(res.q) <= -0.6 + 1e-5
    free = search.solve(model, replace(t, arm_angle_limits=None))
    assert not -1.2 <= aa.angle(free.q) <= -0.6  # the limits were active
    with pytest.raises(InvalidTask, match="shoulder-elbow-wrist"):
        TaskManifold(shipped("ur5e_track"), replace(t, position=[0.5, 0, 0.3]))


def test_task_file_round_trip_with_obstacles_and_solve(tmp_path):
    model = shipped("ur5e_track", srdf=_srdf("ur5e_track"))
    work = Obstacle("w", "box", (0.2, 0.2, 0.1), position=(0.5, -0.3, 0.05), touch_links=("tool",))
    t = LoadTask(
        position=[0.5, -0.3, 0.1],
        orientation=[1, 0, 0, 0],
        wrench=[0, 0, -40, 0, 0, 0],
        time_budget=BUDGET,
        obstacles=(work, Obstacle("table", "plane", (), touch_links=("track_base",))),
        collision_margin=0.02,
        arm_angle_limits=None,
    )
    d = task_to_dict(model, t)
    text = yaml.safe_dump(d, sort_keys=False)  # what the log writes and export reads back
    path = tmp_path / "task.yaml"
    path.write_text(text)
    m2, t2 = load_task_file(path)
    assert t2.obstacles == t.obstacles and t2.collision_margin == 0.02 and t2.collision
    assert m2.collision_model().disabled == model.collision_model().disabled
    a, b = search.solve(model, t), search.solve(m2, t2)
    assert a.status == b.status and np.array_equal(a.q, b.q)
    d["obstacles"][0]["touch_links"] = ["no_such_link"]
    m3, t3 = task_from_dict(d)
    res_err = pytest.raises(InvalidTask, match="no_such_link")
    with res_err:
        search.solve(m3, t3)
