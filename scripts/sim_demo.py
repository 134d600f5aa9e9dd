"""Demo: the service on a robot that pushes back (docs/sim.md "As a ROS robot").

    make sim-demo                      # offline runs and the YuMi edge path, then this demo
    python scripts/sim_demo.py [--scenario yumi_right]

Starts ``loadopt_sim_robot`` (MuJoCo, the scenario's robot and surface) and ``loadopt_node``
(the scenario's shipped parameter file) in their own processes, in one namespace, so that the
node's start is the simulated ``joint_states``. Then, over ROS only: the robot presses with the
scenario's force in its start posture (a); the service is asked for the scenario's task (its
start: the latest joint_states); the tool withdraws, a JointTrajectory takes the robot to the
answer, and it presses again (b). Prints per joint the efforts the simulated robot published
(MuJoCo's actuator forces) in (a) and (b) and the loads the project predicts at the answer.
With ``--follow``: the start presses the force turned by ``--turn-deg`` (a'), then the node's
``~/follow`` runs 8 s from the start while the force ramps from a quarter and the surface
(``~/surface_tilt``) turns over the first 4 s (c); prints (a') and (c) per joint, the follow
result (cycles, held cycles by reason, overruns, compute times) and the joint_states rate.
Loopback-only DDS, a private domain id (``domain_coordinator``).
"""

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
NS = "/simdemo"


def _start(cmd, log):
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ))


class Client:
    """The demo's ROS side: joint_states in; force target and trajectory out; the service."""

    def __init__(self, rclpy):
        from loadopt_interfaces.srv import ComputeBestConfiguration
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64
        from trajectory_msgs.msg import JointTrajectory

        from loadopt_ros.ros import qos

        self.rclpy = rclpy
        self.node = rclpy.create_node("sim_demo_client")
        self.js = None
        self.node.create_subscription(JointState, f"{NS}/joint_states", self._on_js, qos.sensor())
        self.force = self.node.create_publisher(
            Float64, f"{NS}/loadopt_sim_robot/force_target", 10
        )
        self.tilt = self.node.create_publisher(Float64, f"{NS}/loadopt_sim_robot/surface_tilt", 10)
        self.traj = self.node.create_publisher(
            JointTrajectory, f"{NS}/loadopt_sim_robot/joint_trajectory", 10
        )
        self.srv = self.node.create_client(
            ComputeBestConfiguration, f"{NS}/loadopt_node/compute_best_configuration"
        )
        from geometry_msgs.msg import PoseStamped
        from rclpy.action import ActionClient

        from loadopt_interfaces.action import Follow

        self.pose_pub = self.node.create_publisher(PoseStamped, f"{NS}/target_pose", 10)
        self.pose = None  # PoseStamped published every spin while set
        self.follow = ActionClient(self.node, Follow, f"{NS}/loadopt_node/follow")
        from std_msgs.msg import Float64MultiArray

        self.commands = 0  # the follow mode's joint commands seen on the sim robot's topic
        from loadopt_interfaces.msg import FollowStatus

        self.holds = {}  # the follow status's hold reasons (first 60 characters) -> cycles
        self.js_count = 0  # joint_states received (their rate: the simulated robot's)
        self.record = None  # a list: every joint_states' efforts are appended
        self.node.create_subscription(
            FollowStatus, f"{NS}/loadopt_node/follow_status", self._on_status, 100
        )
        self.node.create_subscription(
            Float64MultiArray, f"{NS}/loadopt_sim_robot/joint_commands", self._on_cmd, 10
        )

    def _on_cmd(self, msg):
        self.commands += 1
        self.last_command = np.array(msg.data)

    def _on_js(self, msg):
        self.js = msg
        self.js_count += 1
        if self.record is not None:
            self.record.append(list(msg.effort))

    def _on_status(self, msg):
        if msg.held:
            key = f"{msg.mode}: {msg.reason[:60]}"
            self.holds[key] = self.holds.get(key, 0) + 1

    def spin(self, seconds, ramp=None, turn=0.0):
        """Spins ``seconds``; ``ramp`` (F0, F1 N): the force target goes linearly F0 -> F1 and
        the surface turns 0 -> ``turn`` rad over the first half, then they stay."""
        from std_msgs.msg import Float64

        t0 = time.monotonic()
        end = t0 + seconds
        while time.monotonic() < end:
            self.rclpy.spin_once(self.node, timeout_sec=0.02)
            if self.pose is not None:
                self.pose_pub.publish(self.pose)
            if ramp is not None:
                x = min(1.0, (time.monotonic() - t0) / (0.5 * seconds))
                self.press(ramp[0] + x * (ramp[1] - ramp[0]))
                self.tilt.publish(Float64(data=float(x * turn)))

    def efforts(self, n, seconds=0.5):
        """Mean of the published efforts of the first n joints over ``seconds``."""
        rows, end = [], time.monotonic() + seconds
        while time.monotonic() < end:
            self.rclpy.spin_once(self.node, timeout_sec=0.02)
            rows.append(list(self.js.effort[:n]))
        return np.mean(rows, axis=0)

    def press(self, force):
        from std_msgs.msg import Float64

        self.force.publish(Float64(data=float(force)))


def _request(model, task):
    from loadopt_interfaces.srv import ComputeBestConfiguration

    req = ComputeBestConfiguration.Request()
    p, o = req.tcp_pose.pose.position, req.tcp_pose.pose.orientation
    p.x, p.y, p.z = (float(v) for v in task.position)
    o.x, o.y, o.z, o.w = (float(v) for v in task.orientation)
    f, t = req.wrench.wrench.force, req.wrench.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in task.wrench)
    req.fixed_axes = [True] * 6
    req.time_budget = 5.0
    return req


def _move(client, names, q0, q1, vmax):
    """A two-point JointTrajectory q0 -> q1 (rest to rest: the controller's cubic), its peak
    speed (1.5 |dq| / T) within half the velocity limits; returns its duration (s)."""
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    T = max(1.0, float(np.max(1.5 * np.abs(q1 - q0) / (0.5 * vmax))))
    msg = JointTrajectory(joint_names=list(names))
    for t, q in ((0.0, q0), (T, q1)):
        pt = JointTrajectoryPoint(positions=[float(v) for v in q], velocities=[0.0] * len(q))
        pt.time_from_start.sec, pt.time_from_start.nanosec = int(t), int((t % 1) * 1e9)
        msg.points.append(pt)
    client.traj.publish(msg)
    return T


def demo(args, logs):
    import rclpy

    from loadopt_ros.sim.scenarios import scenario_task
    from loadopt_ros.statics import joint_loads

    sc, model, task = scenario_task(args.scenario)
    rclpy.init()
    client = Client(rclpy)
    while client.js is None or not client.srv.service_is_ready():
        client.spin(0.2)
    n = model.nq
    client.press(sc.force)
    client.spin(4.0)
    tau_a = client.efforts(n)
    fut = client.srv.call_async(_request(model, task))
    rclpy.spin_until_future_complete(client.node, fut, timeout_sec=30.0)
    resp = fut.result()
    print(f"[sim-demo] service: {resp.message if resp is not None else 'no answer'}")
    if resp is None or not resp.success:
        return 1
    names = list(resp.configuration.name)
    q_star = np.array([resp.configuration.position[names.index(j)] for j in model.joint_names])
    tau_b = _move_and_press(client, model, q_star, sc.force)
    tau_c = tau_a2 = None
    if args.follow:  # (a'): the start presses the turned force; (c): the follow mode
        turn = np.deg2rad(args.turn_deg)
        _tilt(client, turn)
        tau_a2 = _move_and_press(client, model, np.asarray(task.q_init), sc.force)
        _tilt(client, 0.0)
        tau_c = _follow(client, task, sc.force, n, args.switch, turn)
    pred = joint_loads(model, q_star, task.wrench)
    _table(model, tau_a, tau_b, pred)
    if tau_c is not None:
        _table_follow(model, tau_a2, tau_c)
    if args.path:
        _path(client, model, args.path)
    client.node.destroy_node()
    rclpy.shutdown()
    return 0


def _move_and_press(client, model, q_target, force):
    """Withdraw, a trajectory to q_target, press with ``force`` (0: none); returns the
    published efforts of the free joints after 4 s."""
    from loadopt_ros.path.timing import velocity_limits

    n = model.nq
    client.press(0.0)
    client.spin(1.0)
    q_now = np.array(client.js.position[:n])
    T = _move(client, model.joint_names, q_now, q_target, velocity_limits(model))
    client.spin(T + 1.0)
    client.press(force)
    client.spin(4.0)
    return client.efforts(n)


def _tilt(client, angle):
    from std_msgs.msg import Float64

    client.tilt.publish(Float64(data=float(angle)))
    client.spin(0.2)


def _follow(client, task, force, n, switch=False, turn=0.0):
    """Run (c): the follow mode over ROS from the start posture while the force ramps from a
    quarter of ``force`` to it and the surface turns by ``turn`` rad (the sim's force loop
    presses along its normal, its F/T reading is the node's ``wrench``); returns the published
    efforts at the end (mean over 0.5 s)."""
    from geometry_msgs.msg import PoseStamped

    from loadopt_interfaces.action import Follow

    ps = PoseStamped()
    p, o = ps.pose.position, ps.pose.orientation
    p.x, p.y, p.z = (float(v) for v in task.position)
    o.x, o.y, o.z, o.w = (float(v) for v in task.orientation)
    client.pose = ps
    client.press(0.25 * force)
    client.spin(2.0)
    if not client.follow.wait_for_server(timeout_sec=10.0):
        raise RuntimeError("no ~/follow action server")
    goal = Follow.Goal()
    goal.duration = 8.0
    goal.global_view = goal.allow_switch = bool(switch)
    sent = client.follow.send_goal_async(goal)
    client.rclpy.spin_until_future_complete(client.node, sent, timeout_sec=10.0)
    handle = sent.result()
    if handle is None or not handle.accepted:
        raise RuntimeError("the follow goal was not accepted")
    result = handle.get_result_async()
    js0, t0 = client.js_count, time.monotonic()
    client.spin(8.0, ramp=(0.25 * force, force), turn=turn)
    js_rate = (client.js_count - js0) / (time.monotonic() - t0)
    client.rclpy.spin_until_future_complete(client.node, result, timeout_sec=10.0)
    res = result.result().result
    print(
        f"[sim-demo] follow: {res.message} ({res.cycles} cycles, {res.proposals} proposals, "
        f"final cost "
        f"{res.final_cost:.4g}, {res.held_cycles} held, {res.overruns} overruns, cycle compute "
        f"time median {1e3 * res.compute_time_median:.1f} ms, max "
        f"{1e3 * res.compute_time_max:.0f} ms; "
        f"{client.commands} joint commands reached the robot)"
    )
    print(
        f"[sim-demo] follow: joint_states arrived at {js_rate:.0f} Hz (the robot's 100 Hz); "
        f"held cycles by reason: {client.holds or 'none'}"
    )
    client.pose = None
    client.spin(1.0)
    off = np.max(np.abs(np.array(client.js.position[:n]) - client.last_command))
    print(f"[sim-demo] follow: the robot stands within {off:.2g} rad of the last command")
    return client.efforts(n)


def _path(client, model, path_file):
    """The path action over ROS on the simulated robot: a ComputeBestPath goal for the path file
    with the start left empty (the node takes the simulated joint_states, so the trajectory's
    approach begins where the robot stands); its trajectory is sent to the robot's
    ``~/joint_trajectory`` and executed in free motion (the ROS robot's surface is the
    scenario's, its contacts off during a trajectory: no pressing along the path here)."""
    from rclpy.action import ActionClient
    from sensor_msgs.msg import JointState

    from loadopt_interfaces.action import ComputeBestPath
    from loadopt_ros.path.pathfile import load_path_file
    from loadopt_ros.ros.path_conversions import goal_from_path_task

    n = model.nq
    _, pt = load_path_file(str(REPO / path_file))
    goal = goal_from_path_task(pt, model.joint_names, time_budget=10.0)
    goal.initial = JointState()  # the start: the latest joint_states
    ac = ActionClient(client.node, ComputeBestPath, f"{NS}/loadopt_node/compute_best_path")
    if not ac.wait_for_server(timeout_sec=10.0):
        raise RuntimeError("no ~/compute_best_path action server")
    client.press(0.0)
    client.spin(1.0)
    q_now = np.array(client.js.position[:n])
    sent = ac.send_goal_async(goal)
    client.rclpy.spin_until_future_complete(client.node, sent, timeout_sec=10.0)
    result = sent.result().get_result_async()
    client.rclpy.spin_until_future_complete(client.node, result, timeout_sec=90.0)
    res = result.result().result
    traj = res.trajectory
    print(f"[sim-demo] path: {res.message} ({len(traj.points)} points, approach "
          f"{res.approach_duration:.2f} s)")  # fmt: skip
    if not traj.points:
        return
    cols = [list(traj.joint_names).index(j) for j in model.joint_names]
    first = np.array([traj.points[0].positions[c] for c in cols])
    last = np.array([traj.points[-1].positions[c] for c in cols])
    end = traj.points[-1].time_from_start
    duration = end.sec + 1e-9 * end.nanosec
    client.record = []
    client.traj.publish(traj)
    client.spin(duration)
    deadline = (
        time.monotonic() + 3 * duration + 5.0
    )  # the simulation may run slower than real time
    while time.monotonic() < deadline:
        client.spin(0.5)
        if np.max(np.abs(np.array(client.js.position[:n]) - last)) < 1e-3:
            break
    client.spin(1.0)
    eff = np.abs(np.array(client.record)[:, :n]) / np.asarray(model.effort_limit)
    client.record = None
    off = np.max(np.abs(np.array(client.js.position[:n]) - last))
    print(
        f"[sim-demo] path: first point {np.max(np.abs(first - q_now)):.2g} rad from where the "
        f"robot stood; executed {duration:.2f} s; peak measured |effort| / limit "
        f"{100 * eff.max():.1f} % ({model.joint_names[int(np.argmax(eff.max(axis=0)))]}; free "
        f"motion); at the end {off:.2g} rad from the last point"
    )


def _table(model, tau_a, tau_b, pred):
    print(f"{'joint':<22}{'limit':>7}{'(a) start':>11}{'(b) answer':>12}{'predicted (b)':>15}")
    for i, j in enumerate(model.joint_names):
        print(
            f"{j:<22}{model.effort_limit[i]:>7g}{tau_a[i]:>11.3f}{tau_b[i]:>12.3f}{pred[i]:>15.3f}"
        )
    ra, rb = (float(np.linalg.norm(t)) for t in (tau_a, tau_b))
    print(f"[sim-demo] rms of the published efforts: (a) {ra:.3f} (b) {rb:.3f} "
          f"({100 * (ra - rb) / ra:.1f} % lower)")  # fmt: skip


def _table_follow(model, tau_a2, tau_c):
    head = "(a') start"
    print(f"{'joint':<22}{'limit':>7}{head:>11}{'(c) follow':>12}")
    for i, j in enumerate(model.joint_names):
        print(f"{j:<22}{model.effort_limit[i]:>7g}{tau_a2[i]:>11.3f}{tau_c[i]:>12.3f}")
    ra, rc = (float(np.linalg.norm(t)) for t in (tau_a2, tau_c))
    print(f"[sim-demo] rms at the turned force: (a') {ra:.3f} (c) {rc:.3f} "
          f"({100 * (ra - rc) / ra:.1f} % lower)")  # fmt: skip


def run(args):
    logs = {k: open(f"/tmp/loadopt-sim-demo-{k}-{os.getpid()}.log", "w") for k in ("sim", "node")}
    sim_args = ["-r", f"__ns:={NS}", "-p", f"scenario:={args.scenario}"]
    sim = _start(["loadopt_sim_robot", "--ros-args", *sim_args], logs["sim"])
    params = REPO / "config" / f"{args.scenario}.yaml"
    node = _start(
        ["loadopt_node", "--ros-args", "--params-file", str(params), "-r", f"__ns:={NS}",
         "-p", "log_enabled:=false",
         "-r", f"wrench:={NS}/loadopt_sim_robot/wrench",
         "-r", f"loadopt_node/joint_commands:={NS}/loadopt_sim_robot/joint_commands"],
        logs["node"],
    )  # fmt: skip
    try:
        return demo(args, logs)
    finally:
        for p in (node, sim):
            p.send_signal(signal.SIGINT)
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()


def main():
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    ap.add_argument("--scenario", default="yumi_right", help="yumi_right or ur5e_track (a "
                    "shipped model with its config/ file)")  # fmt: skip
    ap.add_argument(
        "--follow",
        action="store_true",
        help="also run (c): the start presses the turned force (a'), then the follow mode over "
        "ROS from the start while the force ramps and turns (docs/sim.md \"Run (c)\")",
    )
    ap.add_argument(
        "--turn-deg",
        type=float,
        default=20.0,
        help="with --follow: the surface's (the force's) turn, degrees (|.| <= 60)",
    )
    ap.add_argument(
        "--path",
        metavar="PATHFILE",
        help="at the end: the path action over ROS for this path file (the scenario's robot), "
        "its trajectory executed by the simulated robot from where it stands (free motion)",
    )
    ap.add_argument(
        "--switch",
        action="store_true",
        help="with --follow: the goal's global_view and allow_switch (move to a better branch)",
    )
    args = ap.parse_args()
    if not (np.isfinite(args.turn_deg) and abs(args.turn_deg) <= 60):
        print(f"sim_demo: --turn-deg {args.turn_deg} is not within +-60", file=sys.stderr)
        return 2
    if not (REPO / "config" / f"{args.scenario}.yaml").is_file():
        print(
            f"sim_demo: no config/{args.scenario}.yaml (yumi_right, ur5e_track)", file=sys.stderr
        )
        return 2
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = os.environ.get(
        "ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"
    )
    if "ROS_DOMAIN_ID" in os.environ:
        return run(args)
    import domain_coordinator

    with domain_coordinator.domain_id() as domain:
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        return run(args)


if __name__ == "__main__":
    sys.exit(main())
