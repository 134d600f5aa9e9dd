"""The ghost markers (ros/markers.py) and, over DDS, the node's latched marker topics and the
Foxglove-facing channels of a fresh log (read by rosbags).

Marker poses are checked against pinocchio on the full URDF, colours against the documented
scale, the TCP trace against the solver's forward kinematics.
"""

import math
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from rosbags.highlevel import AnyReader
from visualization_msgs.msg import Marker, MarkerArray

from loadopt_ros.model import RobotModel
from loadopt_ros.ros.markers import (
    GHOST_ALPHA,
    MAX_PATH_GHOSTS,
    chosen_waypoints,
    configuration_markers,
    frame_prefix_problem,
    path_markers,
    utilisation_colour,
)
from loadopt_ros.urdf_tree import UrdfTree

from solver_common import random_q, shipped
from test_log_tf import chain, pin_full, pin_pose, pin_q, read_tf, with_static

REPO = Path(__file__).resolve().parent.parent
MESH_URDF = """<robot name="meshy">
  <link name="base"><visual><geometry><box size="0.2 0.2 0.1"/></geometry></visual></link>
  <link name="arm"><visual><origin xyz="0 0 0.25"/>
    <geometry>
      <mesh filename="package://meshy_description/meshes/arm.dae" scale="0.001 0.001 0.001"/>
    </geometry></visual></link>
  <link name="hand"><visual><geometry><mesh filename="file:///opt/meshes/hand.stl"/></geometry>
    </visual><visual><geometry><sphere radius="0.03"/></geometry></visual></link>
  <link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <origin xyz="0 0 0.1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="arm"/><child link="hand"/><axis xyz="0 1 0"/>
    <origin xyz="0 0 0.5"/><limit lower="-3" upper="3" effort="5" velocity="1"/></joint>
  <joint name="tcp" type="fixed"><parent link="hand"/><child link="tool"/>
    <origin xyz="0 0 0.1"/></joint>
</robot>"""


def marker_matrix(m):
    T = np.eye(4)
    p, q = m.pose.position, m.pose.orientation
    T[:3, 3] = [p.x, p.y, p.z]
    T[:3, :3] = pin.Quaternion(q.w, q.x, q.y, q.z).toRotationMatrix()
    return T


def rgb(c):
    return (round(c.r, 5), round(c.g, 5), round(c.b, 5))  # ColorRGBA is float32


def test_colour_scale_and_prefix_rule():
    assert rgb(utilisation_colour(0.0)) == (0.0, 1.0, 0.0)
    assert rgb(utilisation_colour(0.25)) == (0.5, 1.0, 0.0)
    assert rgb(utilisation_colour(0.5)) == (1.0, 1.0, 0.0)
    assert rgb(utilisation_colour(0.75)) == (1.0, 0.5, 0.0)
    assert rgb(utilisation_colour(1.0)) == rgb(utilisation_colour(3.0)) == (1.0, 0.0, 0.0)
    assert rgb(utilisation_colour(math.nan)) == (0.6, 0.6, 0.6)
    assert frame_prefix_problem("") == frame_prefix_problem("loadopt/") == ""
    assert "only letters" in frame_prefix_problem("/abs/")
    assert "only letters" in frame_prefix_problem("a b")
    assert "at most 128" in frame_prefix_problem("x" * 200)


def test_mesh_and_primitive_ghost_at_the_configuration(tmp_path):
    path = tmp_path / "meshy.urdf"
    path.write_text(MESH_URDF)
    model = RobotModel.from_urdf(str(path), "tool", base_frame="base")
    q, util = np.array([0.4, -0.7]), np.array([0.2, 1.5])
    arr = configuration_markers(model, q, util, "ghost/", None)
    first, ghosts = arr.markers[0], arr.markers[1:]
    assert first.action == Marker.DELETEALL
    assert [m.type for m in ghosts] == [
        Marker.CUBE,
        Marker.MESH_RESOURCE,
        Marker.MESH_RESOURCE,
        Marker.SPHERE,
    ]
    assert {m.header.frame_id for m in arr.markers} == {"ghost/base"}
    assert ghosts[1].mesh_resource == "package://meshy_description/meshes/arm.dae"
    assert ghosts[2].mesh_resource == "file:///opt/meshes/hand.stl"
    assert (ghosts[1].scale.x, ghosts[2].scale.x, ghosts[3].scale.x) == (0.001, 1.0, 0.06)
    assert (ghosts[0].scale.x, ghosts[0].scale.z) == (0.2, 0.1)
    assert [rgb(m.color) for m in ghosts] == [
        (0.6, 0.6, 0.6),
        (0.4, 1.0, 0.0),
        (1, 0, 0),
        (1, 0, 0),
    ]
    full, data = pin_full(MESH_URDF)
    qp = pin_q(full, {"j1": 0.4, "j2": -0.7})
    offset = np.eye(4)
    offset[2, 3] = 0.25  # the arm's visual origin
    for m, link, T_vis in ((ghosts[1], "arm", offset), (ghosts[2], "hand", np.eye(4))):
        expected = pin_pose(full, data, qp, "base", link) @ T_vis
        assert np.allclose(marker_matrix(m), expected, atol=1e-9)
    assert len({m.id for m in ghosts}) == len(ghosts)


@pytest.mark.parametrize("name", ["yumi_right", "ur5e_track"])
def test_shipped_ghosts_match_pinocchio(name):
    model = shipped(name)
    q = random_q(model, np.random.default_rng(5))
    arr = configuration_markers(model, q, np.full(model.nq, 0.5), "", None)
    tree = UrdfTree.from_urdf(model.urdf_xml)
    assert len(arr.markers) == 1 + len(tree.visuals)
    full, data = pin_full(model.urdf_xml)
    qp = pin_q(full, dict(model.locked_joints, **dict(zip(model.joint_names, q))))
    for m, vis in zip(arr.markers[1:], tree.visuals):
        expected = pin_pose(full, data, qp, model.base_frame, vis.link) @ vis.origin
        assert np.allclose(marker_matrix(m), expected, atol=1e-9), vis.link
        moved = tree.moving_joint_of(vis.link) in model.joint_names
        assert rgb(m.color) == ((1.0, 1.0, 0.0) if moved else (0.6, 0.6, 0.6)), vis.link


def test_path_markers_trace_and_chosen_waypoints():
    model = shipped("yumi_right")
    rng = np.random.default_rng(9)
    qs = np.array([random_q(model, rng) for _ in range(6)])
    util = np.full((6, model.nq), 0.1)
    util[3, 2] = 0.9  # the worst waypoint: 4
    util[5, :] = np.nan  # no limits at the last one
    assert chosen_waypoints(util) == [0, 3, 5]
    assert chosen_waypoints(util[:1]) == [0] and chosen_waypoints(np.zeros((0, 7))) == []
    arr = path_markers(model, qs, util, "loadopt/", None)
    tcp = np.array([model.fk(q)[0] for q in qs])
    again = path_markers(model, qs, util, "loadopt/", None, tcp=tcp)
    assert [m.points for m in again.markers] == [m.points for m in arr.markers]
    trace = [m for m in arr.markers if m.ns == "path_trace"]
    assert len(trace) == 1 and trace[0].type == Marker.LINE_STRIP
    for pt, q in zip(trace[0].points, qs):
        assert np.allclose([pt.x, pt.y, pt.z], model.fk(q)[0], atol=1e-12)
    assert rgb(trace[0].colors[3]) == rgb(utilisation_colour(0.9))
    namespaces = {m.ns for m in arr.markers} - {"", "path_trace"}
    assert namespaces == {"waypoint_1", "waypoint_4", "waypoint_6"}
    assert len(namespaces) <= MAX_PATH_GHOSTS
    labels = [m.text for m in arr.markers if m.type == Marker.TEXT_VIEW_FACING]
    assert labels == [
        "waypoint 1: max utilisation 0.100",
        "waypoint 4: max utilisation 0.900",
        "waypoint 6: max utilisation -",
    ]


def test_marker_colours_survive_serialisation():
    """What RViz receives: every colour's alpha as sent (an int alpha is sent as 0)."""
    from builtin_interfaces.msg import Time
    from rclpy.serialization import deserialize_message, serialize_message

    model = shipped("yumi_right")
    qs = np.array([random_q(model, np.random.default_rng(3)) for _ in range(3)])
    arr = path_markers(model, qs, np.full((3, model.nq), 0.2), "", Time())
    back = deserialize_message(serialize_message(arr), MarkerArray)
    trace = next(m for m in back.markers if m.ns == "path_trace")
    assert trace.color.a == 1.0 and all(c.a == 1.0 for c in trace.colors)
    ghosts = [
        m for m in back.markers if m.ns.startswith("waypoint_") and m.type != m.TEXT_VIEW_FACING
    ]
    assert ghosts and all(abs(m.color.a - GHOST_ALPHA) < 1e-6 for m in ghosts)


# ------------------------------------------------------------------ over DDS, and a fresh log
def _latched(ros, handle, topic, msg_type, until, seconds=10.0):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    got = []
    sub = ros.create_node("test_markers_" + "".join(c for c in topic if c.isalnum()))
    qos = QoSProfile(
        depth=1,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        reliability=ReliabilityPolicy.RELIABLE,
    )
    sub.create_subscription(msg_type, handle.topic(topic), got.append, qos)
    ex = SingleThreadedExecutor()
    ex.add_node(sub)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and not (got and until(got[-1])):
        ex.spin_once(timeout_sec=0.05)
    ex.shutdown()
    sub.destroy_node()
    return got


def test_node_publishes_latched_ghosts_and_logs_tf_and_the_urdf(start_node, ros):
    from test_node import generic_q, make_request, shipped_model
    from test_path_action import Client, line_goal

    handle = start_node(
        "--params-file",
        str(REPO / "config" / "yumi_right.yaml"),
        "-p",
        "marker_frame_prefix:=loadopt/",
    )
    model = shipped_model("yumi_right")
    q0 = generic_q(model)
    resp = handle.call(make_request(model, q0, initial=q0))
    assert resp.success, resp.message
    got = _latched(ros, handle, "~/best_configuration_markers", MarkerArray, lambda m: True)
    assert got, "no latched MarkerArray on ~/best_configuration_markers"
    markers = got[-1].markers
    assert markers[0].action == Marker.DELETEALL
    assert {m.header.frame_id for m in markers} == {"loadopt/" + model.base_frame}
    tree = UrdfTree.from_urdf(model.urdf_xml)
    assert len(markers) == 1 + len(tree.visuals)
    util = dict(zip(model.joint_names, resp.utilization))
    for m, vis in zip(markers[1:], tree.visuals):
        joint = tree.moving_joint_of(vis.link)
        expected = utilisation_colour(util.get(joint, math.nan))
        assert rgb(m.color) == rgb(expected), vis.link

    client = Client(handle)
    goal, wps = line_goal(model, 4)
    res = client.result(client.send(goal)).result
    assert res.success, res.message
    got = _latched(ros, handle, "~/best_path_markers", MarkerArray, lambda m: True)
    assert got and any(m.ns == "path_trace" for m in got[-1].markers)
    trace = next(m for m in got[-1].markers if m.ns == "path_trace")
    assert len(trace.points) == 4
    assert handle.proc.stop() == 0  # the log is closed with its summary

    logs = sorted((handle.tmp / "log").glob("*.mcap"))
    assert len(logs) == 1
    tfs, descriptions = read_tf(logs[0])
    assert descriptions == [model.urdf_xml]
    assert len(tfs) == 1 + 4  # the solve, then the path's four waypoints
    base, tcp = "loadopt/" + model.base_frame, "loadopt/" + model.tcp_frame
    p, R = model.fk(np.asarray(resp.configuration.position))
    T = chain(with_static(logs[0], tfs[0][1]), base, tcp)
    assert np.allclose(T[:3, 3], p, atol=1e-9) and np.allclose(T[:3, :3], R, atol=1e-9)
    names = list(res.trajectory.joint_names)
    waypoints = [res.trajectory.points[i] for i in res.waypoint_points]  # timed: points between
    assert len(waypoints) == 4
    for (_t, transforms), point in zip(tfs[1:], waypoints):
        q = dict(zip(names, point.positions))
        p, _R = model.fk(np.array([q[n] for n in model.joint_names]))
        T = chain(with_static(logs[0], transforms), base, tcp)
        assert np.allclose(T[:3, 3], p, atol=1e-9)
    with AnyReader([logs[0]]) as reader:  # every message decodes, the topics are the viewer's
        topics = {c.topic: c.msgtype for c in reader.connections}
        assert sum(1 for _ in reader.messages()) > 0
    assert topics["/tf"] == topics["/tf_static"] == "tf2_msgs/msg/TFMessage"
    assert topics["/robot_description"] == "std_msgs/msg/String"
