"""RobotModel: URDF path or XML, locked joints, continuous joints, limits and their overrides,
frames."""

import os

import numpy as np
import pytest

from loadopt_ros.exceptions import FrameNotFound, JointNotFound, ModelError
from loadopt_ros.model import RobotModel

from solver_common import DATA, PANDA_LOCKED, panda, panda_urdf, rrc

RRC = os.path.join(DATA, "solver_rrc.urdf")


def test_path_and_xml_give_the_same_model():
    with open(RRC) as f:
        xml = f.read()
    a = RobotModel.from_urdf(RRC, "tool", base_frame="base")
    b = RobotModel.from_urdf(xml, "tool", base_frame="base")
    assert a.joint_names == b.joint_names == ["j_cont", "j_unal", "j_pris", "j_wrist"]
    assert a.joint_types == ["continuous", "revolute", "prismatic", "revolute"]
    assert a.nq == 4 and a.urdf_xml == xml
    q = np.array([2.5, 0.3, 0.1, -1.0])
    pa, xa = a.tcp_pose(q)
    pb, xb = b.tcp_pose(q)
    assert np.allclose(pa, pb) and np.allclose(xa, xb)
    assert abs(np.linalg.norm(xa) - 1) < 1e-12


def test_continuous_joint_is_one_angle():
    m = rrc()
    q = np.array([0.4, 0.2, 0.05, 0.3])
    p1, x1 = m.tcp_pose(q)
    p2, x2 = m.tcp_pose(q + [2 * np.pi, 0, 0, 0])
    assert np.allclose(p1, p2)
    assert np.isinf(m.lower[0]) and np.isinf(m.upper[0])
    assert np.allclose(m.from_pinocchio(m.to_pinocchio(q)), q)
    assert m.wrap([3 * np.pi / 2, 0, 0, 0])[0] == pytest.approx(-np.pi / 2)


def test_base_frame_pose_is_relative_to_base():
    world = RobotModel.from_urdf(RRC, "tool")
    base = rrc()
    assert world.base_frame == "world"
    q = np.array([0.4, 0.2, 0.05, 0.3])
    pw, _ = world.tcp_pose(q)
    pb, _ = base.tcp_pose(q)
    assert not np.allclose(pw, pb)
    p_base_in_world, _ = world.frame_pose(q, "base")
    assert np.allclose(p_base_in_world, [0.3, -0.2, 0.5])
    # a base frame on a moving link: the joints above it are off the chain, so they are held
    # (at 0 clipped into the limits, loadopt_ros.groups) and the chain below it is free
    below = RobotModel.from_urdf(RRC, "tool", base_frame="l2")
    assert set(below.held_joints) | set(below.joint_names) == set(world.joint_names)
    assert below.held_joints and not set(below.held_joints) & set(below.joint_names)


def test_locked_joints_are_reduced_away():
    m = panda()
    assert m.nq == 7 and "panda_finger_joint1" not in m.joint_names
    assert m.locked_joints == PANDA_LOCKED
    with pytest.raises(JointNotFound, match="panda_joint1"):
        RobotModel.from_urdf(panda_urdf(), "panda_hand_tcp", locked_joints={"nope": 0.0})


def test_unknown_frames_name_the_valid_ones():
    with pytest.raises(FrameNotFound, match="'tool0' is not a frame.*panda_hand_tcp"):
        RobotModel.from_urdf(panda_urdf(), "tool0", locked_joints=PANDA_LOCKED)
    with pytest.raises(FrameNotFound, match="base_frame 'nope'"):
        RobotModel.from_urdf(
            panda_urdf(), "panda_hand_tcp", base_frame="nope", locked_joints=PANDA_LOCKED
        )


def test_effort_limits_unknown_and_overrides():
    m = rrc()
    # continuous joint without <limit>: unknown; effort="0": unknown
    assert np.isinf(m.effort_limit[0]) and np.isinf(m.effort_limit[1])
    assert m.effort_limit[2] == 200 and m.effort_limit[3] == 20
    m2 = rrc(effort_limits={"j_cont": 30.0, "j_unal": 25.0})
    assert list(m2.effort_limit) == [30.0, 25.0, 200.0, 20.0]
    m3 = rrc(effort_limits=[1, 2, 3, 4], position_limits={"j_wrist": [-1.0, 1.0]})
    assert list(m3.effort_limit) == [1, 2, 3, 4] and m3.lower[3] == -1.0 and m3.upper[3] == 1.0
    with pytest.raises(JointNotFound, match="free joints are"):
        rrc(effort_limits={"j_bogus": 1.0})
    with pytest.raises(ModelError, match="4 free joints"):
        rrc(effort_limits=[1.0, 2.0])
    with pytest.raises(ModelError, match="must be > 0"):
        rrc(effort_limits={"j_cont": -1.0})


def test_bad_urdf_is_a_model_error():
    with pytest.raises(ModelError):
        RobotModel.from_urdf("<robot name='x'><link name='a'/><joint/></robot>", "a")
    with pytest.raises(ModelError, match="does not exist"):
        RobotModel.from_urdf("/nonexistent/robot.urdf", "tool")


def test_tcp_link_named_like_a_joint():
    """Z1's URDF names a link and the fixed joint to it ``gripperStator``: the link is the
    frame (pinocchio alone says "Several frames match")."""
    xml = (
        '<robot name="r"><link name="base"/><link name="arm"/><link name="tool"/>'
        '<joint name="j" type="revolute"><parent link="base"/><child link="arm"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        '<joint name="tool" type="fixed"><parent link="arm"/><child link="tool"/>'
        '<origin xyz="0.5 0 0"/></joint></robot>'
    )
    m = RobotModel.from_urdf(xml, "tool")
    p, _ = m.tcp_pose([np.pi / 2])
    np.testing.assert_allclose(p, [0.0, 0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(m.frame_pose([0.0], "tool")[0], [0.5, 0.0, 0.0], atol=1e-12)
