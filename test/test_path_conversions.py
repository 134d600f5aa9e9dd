"""ComputeBestPath goal -> PathTask and PathResult -> result (ros/path_conversions.py), without
DDS: frames against an own transform, per-waypoint masks and wrenches, bounds and the messages
that name the bad value."""

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Path as PathMsg
from scipy.spatial.transform import Rotation

from loadopt_interfaces.action import ComputeBestPath
from loadopt_interfaces.msg import Obstacle as ObstacleMsg
from loadopt_ros.exceptions import InvalidTask
from loadopt_ros.path import PathTask, line_waypoints, solve_path
from loadopt_ros.path.spec import MAX_WAYPOINTS
from loadopt_ros.path.timing import time_path
from loadopt_ros.ros import path_conversions as pc

from solver_common import shipped

VALUES = {"objective": "rms", "zeta1": 0.05, "zeta2": 0.0, "path_time_budget": 12.5}
Q_START = np.array([-0.5882, -1.199, -0.5882, -0.7348, -1.0123, 0.0419, -0.7994])


@pytest.fixture(scope="module")
def yumi():
    return shipped("yumi_right")


def pose(p, q=(1.0, 0.0, 0.0, 0.0), frame=""):
    ps = PoseStamped()
    ps.header.frame_id = frame
    ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = p
    o = ps.pose.orientation
    o.x, o.y, o.z, o.w = q
    return ps


def wrench(w, frame=""):
    ws = WrenchStamped()
    ws.header.frame_id = frame
    f, t = ws.wrench.force, ws.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = w
    return ws


def goal(n=3, **fields):
    g = ComputeBestPath.Goal()
    g.waypoints = [pose((0.40, -0.10 - 0.01 * i, 0.20)) for i in range(n)]
    g.wrenches = [wrench((0, 0, -10.0, 0, 0, 0))]
    for k, v in fields.items():
        setattr(g, k, v)
    return g


def convert(model, g, q_start=Q_START, cell=()):
    return pc.goal_to_path_task(
        g, model, values=VALUES, default_weights=None, cell_obstacles=cell, q_start=q_start
    )


def test_defaults_and_per_waypoint_fields(yumi):
    pt, notes = convert(yumi, goal(3))
    assert pt.n == 3 and pt.template.objective == "rms" and pt.path_objective == "sum"
    assert pt.template.time_budget == 12.5 and pt.template.collision and notes == []
    assert np.array_equal(pt.max_joint_step, pt.max_joint_step)  # filled by validate
    assert all(t.fixed_axes.all() and not t.axis_tolerance.any() for t in pt.tasks)
    masks = [True] * 6 + [True] * 5 + [False] + [False] + [True] * 5
    tols = [0.0] * 11 + [0.3] + [0.0] * 6
    ws = [wrench((0, 0, -float(i), 0, 0, 0)) for i in range(3)]
    pt, _ = convert(
        yumi,
        goal(3, fixed_axes=masks, axis_tolerance=tols, wrenches=ws, max_joint_step=[0.2]),
    )
    assert [list(map(bool, t.fixed_axes)) for t in pt.tasks] == [
        masks[0:6],
        masks[6:12],
        masks[12:18],
    ]
    assert pt.tasks[1].axis_tolerance[5] == 0.3
    assert [t.wrench[2] for t in pt.tasks] == [0.0, -1.0, -2.0]
    assert np.array_equal(pt.max_joint_step, np.full(yumi.nq, 0.2))


def test_frames_are_turned_into_the_base_frame(yumi):
    frame = "yumi_link_1_r"  # moves with joint 1: taken at the start, and the notes say so
    p_local, q_local = np.array([0.1, 0.02, 0.3]), Rotation.from_euler("x", 0.4).as_quat()
    g = goal(1)
    g.waypoints = [pose(p_local, q_local, frame)]
    g.wrenches = [wrench((1.0, 2.0, 3.0, 0.1, 0.2, 0.3), "yumi_tcp_r")]
    pt, notes = convert(yumi, g)
    fp, fq = yumi.frame_pose(Q_START, frame)  # the frame in the base frame, at the start
    R = Rotation.from_quat(fq)
    assert np.allclose(pt.tasks[0].position, R.apply(p_local) + fp, atol=1e-12)
    want = (R * Rotation.from_quat(q_local)).as_quat()
    got = pt.tasks[0].orientation
    assert np.allclose(got, want, atol=1e-12) or np.allclose(got, -want, atol=1e-12)
    # TCP axes at the waypoint's pose
    Rt = R * Rotation.from_quat(q_local)
    assert np.allclose(pt.tasks[0].wrench[:3], Rt.apply([1.0, 2.0, 3.0]), atol=1e-12)
    assert np.allclose(pt.tasks[0].wrench[3:], Rt.apply([0.1, 0.2, 0.3]), atol=1e-12)
    assert any(frame in n and "at the start" in n for n in notes)


def test_a_nav_msgs_path_with_its_header_frame(yumi):
    g = goal(0)
    g.path = PathMsg(poses=[pose((0.40, -0.10, 0.20)), pose((0.40, -0.11, 0.20))])
    g.path.header.frame_id = yumi.base_frame
    pt, _ = convert(yumi, g)
    assert pt.n == 2 and pt.tasks[1].position[1] == pytest.approx(-0.11)
    g.waypoints = [pose((0.4, -0.1, 0.2))]
    with pytest.raises(InvalidTask, match="either waypoints .1. or path .2 poses., not both"):
        convert(yumi, g)


@pytest.mark.parametrize(
    "fields, named",
    [
        ({"waypoints": []}, "no waypoints: waypoints and path.poses are both empty"),
        ({"fixed_axes": [True] * 7}, "fixed_axes has 7 values"),
        ({"axis_tolerance": [0.1] * 13}, "axis_tolerance has 13 values"),
        ({"axis_tolerance": [float("nan")] * 6}, "axis_tolerance[0] is nan"),
        ({"wrenches": []}, "wrenches has 0 entries"),
        ({"max_joint_step": [0.1, 0.2]}, "max_joint_step has 2 values"),
        ({"max_joint_step": [0.0]}, "max_joint_step[0] is 0.0: must be > 0"),
        ({"path_objective": "mean"}, "path_objective 'mean' is not one of ['sum', 'max']"),
        ({"objective": "fastest"}, "objective 'fastest'"),
        ({"time_budget": 4000.0}, "time_budget is 4000.0: must be within [0, 3600] s"),
        ({"joint_weights": [1.0, 2.0]}, "joint_weights has 2 values, the model has 7"),
        ({"joint_weight_names": ["a"]}, "joint_weight_names given without joint_weights"),
        ({"collision": 7}, "collision is 7"),
        ({"arm_angle_limits": [1.0]}, "arm_angle_limits has 1 values"),
        ({"objective": "x" * 300}, "objective has 300 characters: at most 256"),
    ],
)
def test_bad_goals_name_the_value(yumi, fields, named):
    with pytest.raises(InvalidTask) as exc:
        convert(yumi, goal(2, **fields))
    assert named in str(exc.value)


def test_more_bad_goals(yumi):
    g = goal(3)
    g.waypoints[1].header.frame_id = "world"
    with pytest.raises(InvalidTask, match=r"waypoints\[1\]\.header\.frame_id 'world' is not a"):
        convert(yumi, g)
    g = goal(2)
    g.waypoints[1].pose.orientation.w = 2.0
    with pytest.raises(InvalidTask, match=r"waypoints\[1\]\.pose\.orientation .* not normalised"):
        convert(yumi, g)
    g = goal(2)
    g.waypoints = [g.waypoints[0]] * (MAX_WAYPOINTS + 1)
    with pytest.raises(InvalidTask, match=f"waypoints has {MAX_WAYPOINTS + 1} entries"):
        convert(yumi, g)
    with pytest.raises(InvalidTask, match="connect_start is true but there is no start"):
        convert(yumi, goal(2, connect_start=True), q_start=None)
    g = goal(2, joint_weight_names=["yumi_joint_1_r", "nope"], joint_weights=[1.0, 2.0])
    with pytest.raises(InvalidTask, match="'nope' is not a free joint"):
        convert(yumi, g)


def test_weights_by_name_geometry_and_obstacles(yumi):
    g = goal(2, joint_weight_names=["yumi_joint_3_r"], joint_weights=[2.5], collision=2)
    pt, _ = convert(yumi, g)
    assert pt.template.joint_weights[yumi.joint_names.index("yumi_joint_3_r")] == 2.5
    assert pt.template.joint_weights.sum() == 2.5 and not pt.template.collision
    ob = ObstacleMsg(id="box")
    ob.primitive.type, ob.primitive.dimensions = 1, [0.1, 0.1, 0.1]
    ob.pose.position.x, ob.pose.orientation.w = 0.4, 1.0
    pt, _ = convert(yumi, goal(2, obstacles=[ob], collision_margin=0.02))
    assert [o.id for o in pt.template.obstacles] == [
        "box"
    ] and pt.template.collision_margin == 0.02


def test_the_goal_of_a_path_task_converts_back_to_it(yumi):
    wps = line_waypoints([0.40, -0.10, 0.20], [0.40, -0.12, 0.20], 3, [1, 0, 0, 0])
    pt = PathTask(waypoints=wps, wrench=[0, 0, -10.0, 0, 0, 0], q_start=Q_START)
    back, _ = convert(yumi, pc.goal_from_path_task(pt, yumi.joint_names, 5.0))
    for a, b in zip(pt.tasks, back.tasks):
        assert np.allclose(a.position, b.position) and np.allclose(a.wrench, b.wrench)
    assert (
        back.template.time_budget == 5.0
        and back.template.collision_margin == pt.template.collision_margin
    )


def test_fill_result_and_error_result(yumi):
    wps = line_waypoints([0.40, -0.10, 0.20], [0.40, -0.12, 0.20], 3, [1, 0, 0, 0])
    pt = PathTask(waypoints=wps, wrench=[0, 0, -10.0, 0, 0, 0], q_start=Q_START)
    res = solve_path(yumi, pt)
    timed = time_path(yumi, pt, res)
    msg = pc.fill_result(
        ComputeBestPath.Result(), res, None, "start: goal.initial", timed, yumi, False
    )
    assert msg.status == 0 and msg.success and msg.message.endswith("; start: goal.initial")
    points = msg.trajectory.points
    assert [list(points[k].positions) for k in msg.waypoint_points] == res.q.tolist()
    assert all(not len(p.effort) and not len(p.accelerations) for p in points)
    assert np.array(msg.waypoint_positions).reshape(-1, 7).tolist() == res.q.tolist()
    assert np.array(msg.waypoint_loads).reshape(-1, 7).tolist() == res.tau.tolist()
    assert list(msg.load_joint_names) == yumi.joint_names == list(msg.trajectory.joint_names)
    assert len(msg.point_loads) == 7 * len(points) and msg.timing_status == msg.TIMING_OK
    assert msg.duration == pytest.approx(timed.duration) and msg.limited_by == "acceleration"
    assert msg.limited_by_joint in yumi.joint_names and 0 < msg.limited_by_share <= 1
    # ns resolution, strictly increasing
    ns = [p.time_from_start.sec * 10**9 + p.time_from_start.nanosec for p in points]
    assert ns[0] == 0 and all(b > a for a, b in zip(ns, ns[1:]))
    untimed = pc.fill_result(ComputeBestPath.Result(), res, None, "")
    assert untimed.timing_status == untimed.TIMING_NOT_TIMED and not untimed.trajectory.points
    assert list(msg.utilization) == pytest.approx(res.utilization.ravel().tolist(), nan_ok=True)
    assert msg.largest_step_at == res.step.at and not msg.collision_checked
    assert np.isnan(msg.min_distance) and msg.min_distance_waypoint == -1
    err = pc.error_result(ComputeBestPath.Result(), 13, "busy: x" * 1000)
    assert err.status == 13 and not err.success and len(err.message) < 4100
    assert np.isnan(err.path_cost) and err.worst_waypoint == -1 and not err.trajectory.points
    assert err.timing_status == err.TIMING_NOT_TIMED and np.isnan(err.duration)


def test_the_cell_obstacles_come_first_and_ids_must_differ(yumi):
    from loadopt_ros.collision import Obstacle

    cell = (
        Obstacle(id="table", shape="box", dimensions=(1.0, 1.0, 0.05), position=(0.5, 0, -0.1)),
    )
    ob = ObstacleMsg(id="fixture")
    ob.primitive.type, ob.primitive.dimensions = 2, [0.05]
    ob.pose.position.x, ob.pose.orientation.w = 0.45, 1.0
    pt, _ = convert(yumi, goal(2, obstacles=[ob]), cell=cell)
    assert [o.id for o in pt.template.obstacles] == ["table", "fixture"]
    assert all([o.id for o in t.obstacles] == ["table", "fixture"] for t in pt.tasks)
    ob.id = "table"
    with pytest.raises(InvalidTask, match="already ids of the cell's obstacles"):
        convert(yumi, goal(2, obstacles=[ob]), cell=cell)
    ob.id, ob.frame_id = "fixture", "no_such_link"
    with pytest.raises(InvalidTask, match="'no_such_link' is not a frame of the model"):
        convert(yumi, goal(2, obstacles=[ob]), cell=cell)


def test_the_result_status_constants_are_the_path_statuses():
    from loadopt_ros.path import PathStatus
    from loadopt_ros.result import Status

    R = ComputeBestPath.Result
    for status in PathStatus:
        assert getattr(R, f"STATUS_{status.name}") == int(status), status
    for name in ("MODEL_ERROR", "BUSY"):  # node-side statuses, as in the service
        assert getattr(R, f"STATUS_{name}") == int(Status[name])


def test_the_timing_fields_of_a_goal(yumi):
    pt, _ = convert(yumi, goal(3))
    assert pt.max_acceleration is None and not pt.free_joints_only
    g = goal(3)
    g.max_acceleration, g.free_joints_only = [4.0], True
    pt, _ = convert(yumi, g)
    assert list(pt.max_acceleration) == [4.0] and pt.free_joints_only
    back, _ = convert(yumi, pc.goal_from_path_task(pt, yumi.joint_names))
    assert list(back.max_acceleration) == [4.0] and back.free_joints_only
    node_default = dict(VALUES, path_max_acceleration=[3.0] * 7)
    pt, _ = pc.goal_to_path_task(
        goal(3), yumi, values=node_default, default_weights=None, q_start=Q_START
    )
    assert list(pt.max_acceleration) == [3.0] * 7
    wrong = dict(VALUES, path_max_acceleration=[3.0] * 3)
    with pytest.raises(InvalidTask, match="the node's path_max_acceleration has 3 values"):
        pc.goal_to_path_task(goal(3), yumi, values=wrong, default_weights=None, q_start=Q_START)
    for bad, text in (([0.0], r"max_acceleration\[0\] is 0.0"), ([1.0, 2.0], "2 values")):
        g.max_acceleration = bad
        with pytest.raises(InvalidTask, match=text):
            convert(yumi, g)
    g.max_acceleration = [1.0] * 300
    with pytest.raises(InvalidTask, match="max_acceleration has 300 entries"):
        pc.check_goal_limits(g)
