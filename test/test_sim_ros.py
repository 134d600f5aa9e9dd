"""The MuJoCo robot as a ROS 2 process (loadopt_ros/ros/sim_robot.py) over DDS on loopback: it
publishes joint_states (efforts: MuJoCo's actuator forces) and the F/T wrench, follows
~/joint_commands and presses with ~/force_target; a bad command is ignored with a message."""

import os
import subprocess
import sys
import time

import numpy as np
import pytest

from loadopt_ros.sim.scenarios import SCENARIOS

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def sim_node(ros, tmp_path_factory):
    log = tmp_path_factory.mktemp("simrobot") / "node.log"
    out = open(log, "w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "loadopt_ros.ros.sim_robot", "--ros-args", "-r", "__ns:=/simr"],
        stdout=out, stderr=subprocess.STDOUT, env=dict(os.environ), cwd=ROOT,
    )  # fmt: skip
    yield proc, log
    proc.send_signal(2)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
    out.close()


@pytest.fixture(scope="module")
def probe(ros, sim_node):
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, Float64MultiArray

    from loadopt_ros.ros import qos

    node = ros.create_node(f"sim_probe_{os.getpid()}")
    latest = {}
    node.create_subscription(
        JointState, "/simr/joint_states", lambda m: latest.__setitem__("js", m), qos.sensor()
    )
    node.create_subscription(
        WrenchStamped, "/simr/loadopt_sim_robot/wrench", lambda m: latest.__setitem__("w", m),
        qos.sensor(),
    )  # fmt: skip
    ns = "/simr/loadopt_sim_robot/"
    pubs = {
        "cmd": node.create_publisher(Float64MultiArray, ns + "joint_commands", 10),
        "force": node.create_publisher(Float64, ns + "force_target", 10),
        "tilt": node.create_publisher(Float64, ns + "surface_tilt", 10),
    }

    def spin(seconds, until=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            ros.spin_once(node, timeout_sec=0.05)
            if until is not None and until():
                return True
        return until() if until is not None else True

    assert spin(60, lambda: "js" in latest and "w" in latest), "no joint_states / wrench"
    yield latest, pubs, spin
    node.destroy_node()


def test_joint_states_carry_mujocos_efforts(probe):
    latest, _, _ = probe
    js = latest["js"]
    model = SCENARIOS["yumi_right"].load()
    assert list(js.name)[: model.nq] == list(model.joint_names)
    assert len(js.effort) == len(js.name) and np.any(np.abs(js.effort) > 1.0)  # gravity


def test_joint_commands_are_followed(probe):
    from std_msgs.msg import Float64MultiArray

    latest, pubs, spin = probe
    q = np.array(latest["js"].position[:7])
    # joint 1 by -0.05 rad moves the tool away from the surface (+0.05 would press into it:
    # the robot pushes back, and the servo stays short of the command)
    target = q + np.array([-0.05, 0, 0, 0, 0, 0, 0])
    pubs["cmd"].publish(Float64MultiArray(data=target.tolist()))

    def reached():
        return np.max(np.abs(np.array(latest["js"].position[:7]) - target)) < 2e-3

    assert spin(20, reached), (latest["js"].position, target)


def test_it_presses_with_the_force_target(probe):
    from std_msgs.msg import Float64

    latest, pubs, spin = probe
    pubs["force"].publish(Float64(data=20.0))
    d = np.array(SCENARIOS["yumi_right"].direction)

    def pressing():
        f = latest["w"].wrench.force
        # the sensor reading: the environment's push on the tool, against d
        return abs(np.array([f.x, f.y, f.z]) @ -d - 20.0) < 0.5

    assert spin(30, pressing), latest["w"].wrench.force


def test_the_surface_tilt_turns_the_wrench(probe):
    """~/surface_tilt 0.3 rad: the published F/T force turns by 0.3 rad from the press axis (the
    force loop presses along the turned normal) and keeps the target's magnitude."""
    from std_msgs.msg import Float64

    latest, pubs, spin = probe
    pubs["force"].publish(Float64(data=20.0))
    pubs["tilt"].publish(Float64(data=0.3))
    d = np.array(SCENARIOS["yumi_right"].direction)

    def turned():
        f = latest["w"].wrench.force
        f = -np.array([f.x, f.y, f.z])  # the tool's push
        n = np.linalg.norm(f)
        return abs(n - 20.0) < 0.5 and abs(np.arccos(f @ d / n) - 0.3) < 0.01

    assert spin(30, turned), latest["w"].wrench.force
    pubs["tilt"].publish(Float64(data=0.0))


def test_a_bad_command_is_ignored_with_its_value(probe, sim_node):
    from std_msgs.msg import Float64, Float64MultiArray

    _, pubs, spin = probe
    proc, log = sim_node
    pubs["cmd"].publish(Float64MultiArray(data=[1.0, 2.0]))
    assert spin(10, lambda: "joint command ignored" in log.read_text())
    assert proc.poll() is None
    assert "needs 7 finite values" in log.read_text()
    pubs["tilt"].publish(Float64(data=float("nan")))
    assert spin(10, lambda: "surface tilt ignored" in log.read_text())
    assert proc.poll() is None
