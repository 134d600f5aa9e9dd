"""loadopt_node and the robot's meshes over real DDS: a URDF file in a folder of its
own with relative mesh paths (the node looks in the URDF's folder, as ``loadopt solve`` does), a
missing mesh with collision off (the node serves; asking for collision then names the mesh),
and collision asked for on a model without ``<collision>`` geometry (said in the message and in
``collision_checked``)."""

import numpy as np
from rclpy.parameter import Parameter

from loadopt_interfaces.srv import ComputeBestConfiguration as Srv
from loadopt_ros.ros.requests import request_message
from solver_common import DATA
from test_mesh_paths import rrc_meshy, write_robot

OK = (Srv.Response.STATUS_SUCCESS, Srv.Response.STATUS_TIME_BUDGET_REACHED)
Q = np.array([0.3, 0.5, 0.05, 0.4])


def pose_request(model, **kw):
    p, R = model.tcp_pose(Q)
    return request_message(p, R, time_budget=5.0, **kw)


def test_relative_meshes_from_the_urdf_folder_and_a_model_without_geometry(start_node, tmp_path):
    urdf = write_robot(tmp_path / "my_robot")
    model = rrc_meshy(urdf)
    assert not model.collision_model().self_pair_set(0.01).collides(Q)
    node = start_node(
        "-p", f"robot_model:={urdf}", "-p", "tcp_frame:=tool", "-p", "base_frame:=base"
    )
    resp = node.call(pose_request(model))
    assert resp.status in OK and resp.collision_checked, resp.message
    assert np.isfinite(resp.min_distance) and resp.min_distance >= 0.01 - 1e-4
    # the same robot without <collision> elements: answered, not checked, and said so
    res = node.set_parameters([Parameter("robot_model", value=f"{DATA}/solver_rrc.urdf")])
    assert res[0].successful, res[0].reason
    resp = node.call(pose_request(model))
    assert resp.status in OK and not resp.collision_checked
    assert "collision not checked: the robot model has no <collision> geometry" in resp.message
    off = node.call(pose_request(model, collision=False))
    assert off.status in OK and "collision not checked" not in off.message


def test_a_missing_mesh_with_collision_off_is_no_error(start_node, tmp_path):
    urdf = write_robot(tmp_path / "robot", l4_mesh="meshes/gone.stl")
    model = rrc_meshy(urdf)
    node = start_node(
        "-p",
        f"robot_model:={urdf}",
        "-p",
        "tcp_frame:=tool",
        "-p",
        "base_frame:=base",
        "-p",
        "collision:=false",
    )
    resp = node.call(pose_request(model))
    assert resp.status in OK and not resp.collision_checked, resp.message
    on = node.call(pose_request(model, collision=True))
    assert not on.success and "'meshes/gone.stl' of link 'l4' is not a readable mesh" in on.message
    res = node.set_parameters([Parameter("collision", value=True)])
    assert not res[0].successful and "gone.stl" in res[0].reason
    assert node.call(pose_request(model)).status in OK  # still serving, collision off
