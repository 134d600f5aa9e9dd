"""A simulated position-controlled robot for the follow-mode DDS test (its own process):
publishes ``joint_states`` at RATE Hz with the latest command taken from a Float64MultiArray
topic (the free joints in model order), like an ideal forward position controller. It exits
when the test process that started it is gone (a stray one would publish joint_states into a
later run that reuses the domain id).

    python test/online_sim_robot.py NAMESPACE COMMAND_TOPIC JOINT,... Q0,... [DELAY_S]

DELAY_S (default 0): joint_states report the position of DELAY_S seconds ago, stamped with the
time it was true (a controller and network that lag: the node's age comes from the stamp).
"""

import os
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

RATE = 100.0


def main():
    ns, topic, names, q0 = sys.argv[1], sys.argv[2], sys.argv[3].split(","), sys.argv[4]
    q = [float(v) for v in q0.split(",")]
    delay = float(sys.argv[5]) if len(sys.argv) > 5 else 0.0
    rclpy.init()
    node = rclpy.create_node("sim_robot", namespace=ns)
    pub = node.create_publisher(JointState, "joint_states", QoSProfile(depth=10))
    state = {"q": q}

    def on_command(msg):
        if len(msg.data) == len(names):
            state["q"] = list(msg.data)

    # best effort, newest only, like a real-time controller's command input: each command is an
    # absolute position, so a sample lost on a loaded machine is replaced by the next one 10 ms
    # later instead of stalling the later ones until a reliable repair (hundreds of ms under load)
    node.create_subscription(
        Float64MultiArray,
        topic,
        on_command,
        QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT),
    )

    parent = os.getppid()
    history = []  # (ns, q): what the robot stood at, for the delayed report

    def tick():
        if os.getppid() != parent:  # the test process is gone: never outlive it
            raise KeyboardInterrupt
        now = node.get_clock().now().nanoseconds
        history.append((now, list(state["q"])))
        while len(history) > 1 and history[1][0] <= now - delay * 1e9:
            history.pop(0)
        stamp_ns, q_then = history[0]
        js = JointState()
        js.header.stamp.sec, js.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        js.name, js.position = names, q_then
        pub.publish(js)

    node.create_timer(1.0 / RATE, tick)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


if __name__ == "__main__":
    main()
