"""Follow mode on the wire: loadopt_node's ``~/follow`` at its rate, seen from a robot's process.

    source env.sh && python -m bench.follow_node_bench [--seconds 60] [--robot yumi_right]
        [--rate 100] [--json bench/follow_node_bench.json] [--write]

``loadopt_node`` runs in its own process (the robot's shipped parameter file, solve log on in a
temporary folder, loopback Fast DDS, a private ROS_DOMAIN_ID). This process is the robot: a
simulated position-controlled arm that publishes ``joint_states`` (stamped) from the latest
command, the target pose (the TCP pose of the start) and a force/torque reading (20 N pushing
up on the tool: the tool presses down) at 100 Hz each, and sends one Follow goal of
``--seconds`` s (objective rms, pose fully held, URDF velocities). Figures:

- cycles lost: 1 - commands received / (seconds x rate), and the node's own result.cycles;
- command inter-arrival at this process (``time.monotonic`` of each ``~/joint_commands``):
  median, p99, max (ms);
- the node's whole process CPU per cycle (user + system from /proc/<pid>/stat over the goal,
  divided by the cycles), and its CPU share with the three streams running and no goal (the
  3 s before the goal);
- the node's result (median / max compute time of the cycle, overruns, held cycles);
- where the node's CPU goes: each of its threads' CPU per cycle (/proc/<pid>/task; Python
  threads show as the interpreter's name, DDS threads by their own names).

``--json`` writes them (default bench/follow_node_bench.json); ``--write`` also puts the table
into docs/benchmarks.md ("Follow mode over DDS"). The figures mean something only on a machine
with nothing else running (or say what ran beside it): the machine is printed with them.
"""

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
DOC = REPO / "docs" / "benchmarks.md"
BEGIN, END = "<!-- follow-node-bench:begin -->", "<!-- follow-node-bench:end -->"
NS = "/follow_bench"
IDLE_S = 3.0  # s of streams without a goal, for the node's stream cost
FORCE = (0.0, 0.0, 20.0)  # N, the sensor reading (the environment pushes the tool up)


def proc_cpu(pid: int) -> float:
    """User + system CPU time (s) of process pid so far (/proc/<pid>/stat, fields 14 and 15)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def thread_cpu(pid: int) -> dict:
    """{thread id: (name, user + system CPU s)} of process pid (/proc/<pid>/task)."""
    out = {}
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{tid}/comm") as f:
                name = f.read().strip()
            with open(f"/proc/{pid}/task/{tid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:  # the thread ended
            continue
        out[tid] = (name, (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK"))
    return out


def thread_shares(before: dict, after: dict, cycles: int) -> list:
    """The threads' CPU per cycle (ms) over the goal, largest first (name, ms)."""
    rows = []
    for tid, (name, t1) in after.items():
        t0 = before.get(tid, (name, 0.0))[1]
        rows.append((name, 1000.0 * (t1 - t0) / max(cycles, 1)))
    return sorted(rows, key=lambda r: -r[1])[:8]


def start_node(robot: str, log_dir: str):
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "loadopt_ros.ros.node",
            "--ros-args",
            "--params-file",
            str(REPO / "config" / f"{robot}.yaml"),
            "-p",
            f"log_dir:={log_dir}",
            "-r",
            f"__ns:={NS}",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


class Robot:
    """The simulated robot and the recorders (one node, one single-threaded executor)."""

    def __init__(self, node, model, q0, rate):
        from geometry_msgs.msg import PoseStamped, WrenchStamped
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray

        self.node, self.q = node, [float(v) for v in q0]
        self.arrivals = []
        p, quat = model.tcp_pose(q0)
        self.js = JointState()
        self.js.name = list(model.joint_names)
        self.pose = PoseStamped()
        pp, o = self.pose.pose.position, self.pose.pose.orientation
        pp.x, pp.y, pp.z = (float(v) for v in p)
        o.x, o.y, o.z, o.w = (float(v) for v in quat)
        self.wrench = WrenchStamped()
        f = self.wrench.wrench.force
        f.x, f.y, f.z = FORCE
        self.pub_js = node.create_publisher(JointState, f"{NS}/joint_states", 10)
        self.pub_pose = node.create_publisher(PoseStamped, f"{NS}/target_pose", 10)
        self.pub_wrench = node.create_publisher(WrenchStamped, f"{NS}/wrench", 10)
        node.create_subscription(
            Float64MultiArray,
            f"{NS}/loadopt_node/joint_commands",
            self._on_command,
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE),
        )
        # a monitor as an application has one: the status every cycle (the node publishes it
        # either way; ~/joint_trajectory has no reader here, the robot takes ~/joint_commands)
        from loadopt_interfaces.msg import FollowStatus

        self.statuses = 0
        node.create_subscription(
            FollowStatus, f"{NS}/loadopt_node/follow_status", self._on_status, 100
        )
        node.create_timer(1.0 / rate, self._tick)

    def _on_status(self, _msg):
        self.statuses += 1

    def _on_command(self, msg):
        self.arrivals.append(time.monotonic())
        self.q = list(msg.data)

    def _tick(self):
        stamp = self.node.get_clock().now().to_msg()
        self.js.header.stamp = stamp
        self.js.position = self.q
        self.pub_js.publish(self.js)
        self.pose.header.stamp = stamp
        self.pub_pose.publish(self.pose)
        self.wrench.header.stamp = stamp
        self.pub_wrench.publish(self.wrench)


def run(robot: str, seconds: float, rate: float) -> dict:
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.executors import SingleThreadedExecutor

    from loadopt_interfaces.action import Follow

    from .solver_bench import load_robot

    model = load_robot(robot)
    q0 = (
        model.neutral()
        if robot != "yumi_right"
        else np.array([-0.5882, -1.199, -0.5882, -0.7348, -1.0123, 0.0419, -0.7994])
    )
    log_dir = tempfile.mkdtemp(prefix="loadopt-follow-bench-")
    proc = start_node(robot, log_dir)
    rclpy.init()
    node = rclpy.create_node("follow_bench_robot")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        sim = Robot(node, model, q0, rate)
        ac = ActionClient(node, Follow, f"{NS}/loadopt_node/follow")
        deadline = time.monotonic() + 60
        while not ac.wait_for_server(timeout_sec=0.5):
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("loadopt_node did not offer ~/follow")
        _spin(ex, 1.0)  # discovery of the streams both ways
        c0 = proc_cpu(proc.pid)
        _spin(ex, IDLE_S)
        idle_share = (proc_cpu(proc.pid) - c0) / IDLE_S
        goal = Follow.Goal()
        goal.objective, goal.rate_hz, goal.duration = "rms", float(rate), float(seconds)
        fut = ac.send_goal_async(goal)
        ex.spin_until_future_complete(fut, timeout_sec=60)
        gh = fut.result()
        assert gh is not None and gh.accepted, "the follow goal was not accepted"
        c0, n0, th0 = proc_cpu(proc.pid), len(sim.arrivals), thread_cpu(proc.pid)
        res_fut = gh.get_result_async()
        ex.spin_until_future_complete(res_fut, timeout_sec=seconds + 60)
        cpu, th1 = proc_cpu(proc.pid) - c0, thread_cpu(proc.pid)
        result = res_fut.result().result
        arrivals = np.array(sim.arrivals[n0:])
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown()
        shutil.rmtree(log_dir, ignore_errors=True)
    f = figures(robot, seconds, rate, arrivals, cpu, idle_share, result)
    f["threads_ms_per_cycle"] = thread_shares(th0, th1, int(result.cycles))
    return f


def _spin(ex, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.01)


def figures(robot, seconds, rate, arrivals, cpu, idle_share, result) -> dict:
    from .solver_bench import machine

    expected = seconds * rate
    gaps = np.diff(arrivals) * 1000 if arrivals.size > 1 else np.array([np.nan])
    cycles = int(result.cycles)
    return {
        "robot": robot,
        "seconds": seconds,
        "rate_hz": rate,
        "machine": machine(),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "commands_received": int(arrivals.size),
        "cycles_lost_pct": 100.0 * max(0.0, 1.0 - arrivals.size / expected),
        "node_cycles": cycles,
        "node_cycles_lost_pct": 100.0 * max(0.0, 1.0 - cycles / expected),
        "inter_arrival_median_ms": float(np.median(gaps)),
        "inter_arrival_p99_ms": float(np.percentile(gaps, 99)),
        "inter_arrival_max_ms": float(np.max(gaps)),
        "node_cpu_per_cycle_ms": 1000.0 * cpu / max(cycles, 1),
        "node_cpu_share_streams_only": idle_share,
        "result_status": int(result.status),
        "result_message": result.message,
        "held_cycles": int(result.held_cycles),
        "overruns": int(result.overruns),
        "cycle_compute_median_ms": 1000.0 * result.compute_time_median,
        "cycle_compute_max_ms": 1000.0 * result.compute_time_max,
    }


def table(f: dict, command: str) -> str:
    ok = (
        f["cycles_lost_pct"] <= 1.0
        and f["inter_arrival_median_ms"] <= 10.5
        and f["inter_arrival_p99_ms"] <= 20.0
        and f["node_cpu_per_cycle_ms"] <= 2.0
    )
    return "\n".join(
        [
            BEGIN,
            "### Follow mode over DDS (the node, not the library)",
            "",
            f"Command: `{command}` ({f['date']}). Machine: {f['machine']}.",
            "",
            f"{f['robot']}, {f['rate_hz']:g} Hz for {f['seconds']:g} s; the robot (joint_states "
            "from the last command, pose and wrench, 100 Hz each) in the bench's process, "
            "loadopt_node in its own, Fast DDS on loopback, solve log on.",
            "",
            "| figure | value | target |",
            "|---|---|---|",
            f"| cycles lost (commands received) | {f['cycles_lost_pct']:.2f} % | <= 1 % |",
            f"| cycles lost (node's count) | {f['node_cycles_lost_pct']:.2f} % | |",
            f"| command inter-arrival median | {f['inter_arrival_median_ms']:.2f} ms "
            "| <= 10.5 ms |",
            f"| command inter-arrival p99 | {f['inter_arrival_p99_ms']:.2f} ms | <= 20 ms |",
            f"| command inter-arrival max | {f['inter_arrival_max_ms']:.1f} ms | |",
            f"| node process CPU per cycle | {f['node_cpu_per_cycle_ms']:.2f} ms | <= 2 ms |",
            f"| node CPU, streams only (no goal) | {100 * f['node_cpu_share_streams_only']:.1f} "
            "% of a core | |",
            f"| cycle compute median / max | {f['cycle_compute_median_ms']:.2f} / "
            f"{f['cycle_compute_max_ms']:.1f} ms | |",
            "",
            f"Targets: {'met' if ok else 'NOT met'}.",
            END,
        ]
    )


def write_doc(section: str) -> None:
    text = DOC.read_text()
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        text = head + section + rest.split(END, 1)[1]
    else:
        text = text.rstrip() + "\n\n" + section + "\n"
    DOC.write_text(text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--robot", default="yumi_right")
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--json", default=str(REPO / "bench" / "follow_node_bench.json"))
    ap.add_argument("--write", action="store_true", help="also into docs/benchmarks.md")
    args = ap.parse_args(argv)
    if "ROS_DOMAIN_ID" in os.environ:
        f = run(args.robot, args.seconds, args.rate)
    else:  # a private domain id in 1..100
        import domain_coordinator

        with domain_coordinator.domain_id() as domain:
            os.environ["ROS_DOMAIN_ID"] = str(domain)
            f = run(args.robot, args.seconds, args.rate)
    command = "python -m bench.follow_node_bench " + " ".join(argv or sys.argv[1:])
    print(json.dumps(f, indent=1))
    section = table(f, command.strip())
    print(section)
    Path(args.json).write_text(json.dumps(f, indent=1) + "\n")
    if args.write:
        write_doc(section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
