"""``loadopt_sim_robot``: the MuJoCo robot of a sim scenario as a ROS 2 process (docs/sim.md
"As a ROS robot"); the simulation itself is ``loadopt_ros.sim.live``.

Parameters (read-only, at start-up): ``scenario`` (a name of ``sim.scenarios.SCENARIOS``,
default ``yumi_right``), ``rate_hz`` (publish and step rate, default 100 Hz: every cycle steps
MuJoCo by 1 / rate_hz s, so the simulation runs at wall-clock speed when the cycles keep up).

Publishes: ``joint_states`` (sensor_msgs/JointState: every joint, positions rad | m, velocities,
efforts = MuJoCo's actuator forces N m | N), ``~/wrench`` (geometry_msgs/WrenchStamped: the F/T
sensor's reading, the wrench the environment exerts on the tool, base axes, about the TCP, frame
id "" as the follow mode reads that (docs/online.md "Inputs and conventions"): what
the follow mode's ``wrench`` topic takes with ``wrench_is_exerted`` false).
Subscribes: ``~/joint_commands`` (std_msgs/Float64MultiArray: the free joints, model order; the
follow mode's ``~/joint_commands``), ``~/joint_trajectory`` (trajectory_msgs/JointTrajectory:
positions and velocities by joint name, started on arrival), ``~/force_target`` (std_msgs/Float64,
N: the force loop's target along the scenario's press axis; 0 = off), ``~/surface_tilt``
(std_msgs/Float64, rad within +-pi/2: the surface turned about the tip's centre at the task
pose, about base x, or base z for a press along x; the force loop presses along the turned
normal, so the contact force turns). A bad command is logged
with the bad value and ignored; it never stops the process.
"""

import sys
import threading
from typing import List, Optional

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from . import lifecycle, qos


class SimRobotNode(Node):
    """The node (module docstring)."""

    executor_threads = 2

    def __init__(self) -> None:
        super().__init__("loadopt_sim_robot")
        from ..sim.live import LiveRobot
        from ..sim.scenarios import SCENARIOS

        scenario = str(self.declare_parameter("scenario", "yumi_right").value)
        rate = float(self.declare_parameter("rate_hz", 100.0).value)
        if scenario not in SCENARIOS:
            raise lifecycle.StartupError(
                f"scenario {scenario!r} is not one of {sorted(SCENARIOS)}"
            )
        if not (1.0 <= rate <= 1000.0):
            raise lifecycle.StartupError(f"rate_hz must be in [1, 1000] Hz, got {rate:g}")
        self.robot = LiveRobot(scenario)
        self.dt = 1.0 / rate
        self.lock = threading.Lock()
        self.base_frame = self.robot.model.base_frame
        self.pub_js = self.create_publisher(JointState, "joint_states", qos.sensor())
        self.pub_w = self.create_publisher(WrenchStamped, "~/wrench", qos.sensor())
        self.create_subscription(Float64MultiArray, "~/joint_commands", self._on_command, 10)
        self.create_subscription(JointTrajectory, "~/joint_trajectory", self._on_trajectory, 10)
        self.create_subscription(Float64, "~/force_target", self._on_force, 10)
        self.create_subscription(Float64, "~/surface_tilt", self._on_tilt, 10)
        self.create_timer(self.dt, self._cycle)
        self.get_logger().info(
            f"ready: scenario {scenario}, joints {self.robot.free_joints}, {rate:g} Hz"
        )

    def _on_command(self, msg: Float64MultiArray) -> None:
        try:
            with self.lock:
                self.robot.command_positions(np.array(msg.data, dtype=float))
        except ValueError as exc:
            self.get_logger().warning(f"joint command ignored: {exc}")

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        try:
            names = list(msg.joint_names)
            free = self.robot.free_joints
            missing = [j for j in free if j not in names]
            if missing or not msg.points:
                raise ValueError(f"needs points naming every free joint; missing {missing}")
            cols = [names.index(j) for j in free]
            T = [p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in msg.points]
            P = [[p.positions[c] for c in cols] for p in msg.points]
            V = [[p.velocities[c] if len(p.velocities) else 0.0 for c in cols] for p in msg.points]
            with self.lock:
                self.robot.command_trajectory(np.array(T), np.array(P), np.array(V))
        except (ValueError, IndexError) as exc:
            self.get_logger().warning(f"joint trajectory ignored: {exc}")

    def _on_force(self, msg: Float64) -> None:
        try:
            with self.lock:
                self.robot.set_force(float(msg.data))
        except ValueError as exc:
            self.get_logger().warning(f"force target ignored: {exc}")

    def _on_tilt(self, msg: Float64) -> None:
        from ..sim.live import default_turn_axis

        try:
            with self.lock:
                axis = default_turn_axis(self.robot.d)
                self.robot.tilt_surface(float(msg.data), axis)
        except ValueError as exc:
            self.get_logger().warning(f"surface tilt ignored: {exc}")

    def _cycle(self) -> None:
        with self.lock:
            self.robot.advance(self.dt)
            names, q, qd, eff = self.robot.joint_state()
            w = self.robot.sensor_wrench()
        stamp = self.get_clock().now().to_msg()
        js = JointState(name=names, position=q.tolist(), velocity=qd.tolist(), effort=eff.tolist())
        js.header.stamp = stamp
        self.pub_js.publish(js)
        ws = WrenchStamped()
        # frame "": base axes, about the TCP (a named frame would mean about its origin)
        ws.header.stamp, ws.header.frame_id = stamp, ""
        f, t = ws.wrench.force, ws.wrench.torque
        f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in w)
        self.pub_w.publish(ws)

    # what lifecycle.run asks of a node
    def begin_shutdown(self, grace_s: float = 2.0) -> int:
        return 0

    def close_log(self) -> None:
        pass


def main(args: Optional[List[str]] = None) -> int:
    """Run until SIGINT / SIGTERM (exit 0); 2 on a bad start-up parameter."""
    return lifecycle.run(SimRobotNode, args)


if __name__ == "__main__":
    sys.exit(main())
