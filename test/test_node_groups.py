"""loadopt_node with a mobile manipulator over real DDS on loopback: TIAGo of example-robot-data
(its URDF without <collision> elements, an SRDF with an ``arm`` group written here). By default
the torso and the arm move and the wheels and head are held at their joint_states values; a
request's ``group`` moves the arm only, the torso then held at its joint_states value. Each answer
is checked against an independent FK of the full pinocchio model with the held joints at the
values the message names."""

import re
import threading
import time

import numpy as np
import pinocchio as pin
import pytest
from sensor_msgs.msg import JointState

from loadopt_ros.ros.requests import request_message
from test_groups import ARM, SRDF, tiago_urdf

TCP = "arm_tool_link"


@pytest.fixture(scope="module")
def tiago_files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("tiago")
    xml = re.sub(r"<collision>.*?</collision>", "", open(tiago_urdf()).read(), flags=re.S)
    (tmp / "tiago.urdf").write_text(xml)
    (tmp / "tiago.srdf").write_text(SRDF)
    return tmp / "tiago.urdf", tmp / "tiago.srdf"


@pytest.fixture(scope="module")
def tiago_node(start_node, tiago_files):
    urdf, srdf = tiago_files
    return start_node(
        "--ros-args",
        "-p", f"robot_model:={urdf}",
        "-p", f"robot_description_semantic:={srdf}",
        "-p", f"tcp_frame:={TCP}",
        "-p", "collision:=false",
        "-p", "time_budget:=3.0",
    )  # fmt: skip


def _tcp(full, values):
    qf = pin.neutral(full)
    for name, v in values.items():
        jm = full.joints[full.getJointId(name)]
        if jm.nq == 2:
            qf[jm.idx_q : jm.idx_q + 2] = [np.cos(v), np.sin(v)]
        else:
            qf[jm.idx_q] = v
    data = full.createData()
    pin.framesForwardKinematics(full, data, qf)
    M = data.oMf[full.getFrameId(TCP)]
    return M.translation.copy(), pin.Quaternion(M.rotation).coeffs()


def _publishing(ros, node, values):
    pub_node = ros.create_node(f"test_js_{abs(hash(tuple(values)))}")
    pub = pub_node.create_publisher(JointState, node.topic("joint_states"), 10)
    msg = JointState(name=list(values), position=[float(v) for v in values.values()])
    stop = threading.Event()

    def publish():
        while not stop.is_set():
            msg.header.stamp = pub_node.get_clock().now().to_msg()
            pub.publish(msg)
            time.sleep(0.02)

    th = threading.Thread(target=publish, daemon=True)
    th.start()
    return pub_node, stop, th


def _held(message):
    """{name: value} the message says were held."""
    part = message.split("held (not in ", 1)[1].split("): ", 1)[1].split(";")[0]
    return {n: float(v) for n, v in (item.rsplit(" ", 1) for item in part.split(", "))}


def test_tiago_moves_the_chain_and_holds_wheels_and_head_at_joint_states(tiago_node, ros):
    full = pin.buildModelFromUrdf(tiago_urdf())
    q_arm = dict(zip(ARM, [0.5, 0.3, -1.0, 1.2, 0.3, 0.4, 0.1]))
    states = {"head_1_joint": 0.4, "head_2_joint": -0.3, "torso_lift_joint": 0.2, **q_arm}
    target = _tcp(full, states)
    pub_node, stop, th = _publishing(ros, tiago_node, states)
    try:
        time.sleep(1.0)
        req = request_message(target[0], target[1], wrench=(0, 0, -5, 0, 0, 0))
        default = tiago_node.call(req)
        req.group = "arm"
        arm = tiago_node.call(req)
        req.group = "gripper"
        bad = tiago_node.call(req)
    finally:
        stop.set()
        th.join()
        pub_node.destroy_node()
    # default: torso + arm free, wheels and head held (the head at its joint_states values)
    assert default.success, default.message
    assert list(default.configuration.name) == ["torso_lift_joint"] + ARM
    held = _held(default.message)
    assert set(held) == {"head_1_joint", "head_2_joint", "wheel_left_joint", "wheel_right_joint"}
    assert held["head_1_joint"] == pytest.approx(0.4) and held["head_2_joint"] == -0.3
    got = _tcp(
        full, {**held, **dict(zip(default.configuration.name, default.configuration.position))}
    )
    assert np.allclose(got[0], target[0], atol=1e-5)
    # group arm: the torso is held at its joint_states value, only the arm moves
    assert arm.success, arm.message
    assert list(arm.configuration.name) == ARM
    held = _held(arm.message)
    assert held["torso_lift_joint"] == pytest.approx(0.2) and "group 'arm'" in arm.message
    got = _tcp(full, {**held, **dict(zip(arm.configuration.name, arm.configuration.position))})
    assert np.allclose(got[0], target[0], atol=1e-5)
    # an unknown group: INVALID_INPUT naming it and the groups, the node serves on
    assert not bad.success and "'gripper' is not a planning group" in bad.message
