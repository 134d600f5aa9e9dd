"""What the follow node's cycle costs in the conditions the node runs it, ROS-free, and what a
stream message costs to take:

    source env.sh && python -m bench.follow_cycle_cost [--cycles 400] [--json PATH]

1. The library cycle (``FollowSession.cycle``, yumi_right from bench/follow_node_bench's start,
   its pose held, a 20 N sensor reading, the config's options: objective rms, collision as
   shipped): the CPU time of its thread (``time.thread_time``) per cycle, median and mean, when
   the cycles run back to back, with a 9 ms sleep between them (as at 100 Hz in the node) and
   with a 9 ms busy wait between them (the core kept, no sleep): the difference between the
   first and the other two is what the core's caches lose between two cycles.
2. The Python-level function calls per cycle (``cProfile``'s count, back to back).
3. A take (``Subscription.handle.take_message``, what the node's stream reader calls) of one
   ``PoseStamped``, ``WrenchStamped`` and ``JointState`` (7 joints) over Fast DDS on loopback,
   as an rclpy message and as serialized bytes (``raw``), in microseconds: publish + take minus
   publish alone, each the median of ``--takes`` rounds.
4. A publish of each per-cycle message of the follow loop (``~/joint_commands``
   Float64MultiArray, ``~/joint_trajectory`` JointTrajectory, ``~/follow_status`` FollowStatus;
   7 joints) with a subscriber matched, as the loop built it before (the rclpy message filled,
   then published) and as it does now (its CDR bytes written by ``loadopt_ros.ros.cdr_write``,
   then published), in microseconds per message: the median of ``--takes`` rounds.

No figure here is a target: they explain bench/follow_node_bench's (docs/benchmarks.md "Follow
mode over DDS"). On a shared machine the cold figures depend on what else runs.
"""

import argparse
import cProfile
import json
import os
import pstats
import sys
import time
from typing import Any, Callable, Dict, List, Optional

import numpy as np

from bench.solver_bench import load_robot, machine

Q0 = np.array([-0.5882, -1.199, -0.5882, -0.7348, -1.0123, 0.0419, -0.7994])  # rad
FORCE = (0.0, 0.0, 20.0)  # N, the sensor reading of bench/follow_node_bench
GAP_S = 0.009  # s between two cycles at 100 Hz (the cycle itself takes the rest)


def _session(model: Any) -> Any:
    from loadopt_ros.online import FollowSession, FollowSettings
    from loadopt_ros.task import LoadTask

    p, quat = model.tcp_pose(Q0)
    task = LoadTask(position=p, orientation=quat, wrench=np.zeros(6), q_init=Q0)
    return FollowSession(model, task, FollowSettings(), measured_wrench=True)


def _busy(seconds: float) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def cycle_costs(model: Any, cycles: int, gap: Optional[Callable[[], None]]) -> List[float]:
    """The thread CPU time (ms) of each cycle of a session on an ideal position-controlled robot
    (joint_states = the last command), ``gap()`` between two cycles; the first 5 left out."""
    from loadopt_ros.online import CycleInputs, PoseInput, WrenchInput

    session = _session(model)
    p, quat = (tuple(float(v) for v in a) for a in model.tcp_pose(Q0))
    names, q = tuple(model.joint_names), tuple(float(v) for v in Q0)
    out = []
    for k in range(cycles):
        t = 0.01 * k
        inp = CycleInputs(
            t,
            names,
            q,
            t - 0.002,
            PoseInput("", p, quat, t - 0.003),
            WrenchInput("", FORCE, (0.0, 0.0, 0.0), t - 0.003),
        )
        c0 = time.thread_time()
        c = session.cycle(inp)
        out.append(1000.0 * (time.thread_time() - c0))
        if c.q is not None:
            q = tuple(float(v) for v in c.q)
        if gap is not None:
            gap()
    return out[5:]


def calls_per_cycle(model: Any, cycles: int) -> float:
    prof = cProfile.Profile()
    prof.enable()
    cycle_costs(model, cycles + 5, None)
    prof.disable()
    return pstats.Stats(prof).total_calls / (cycles + 5)  # type: ignore[attr-defined]


def take_costs(rounds: int) -> Dict[str, Dict[str, float]]:
    """{type: {"message": us, "bytes": us}} of one take (publish + take minus publish)."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from rclpy.context import Context
    from sensor_msgs.msg import JointState

    from loadopt_ros.ros import qos

    ctx = Context()
    rclpy.init(context=ctx)
    out: Dict[str, Dict[str, float]] = {}
    try:
        node = rclpy.create_node("follow_cycle_cost", context=ctx)
        for T in (PoseStamped, WrenchStamped, JointState):
            msg = T()
            if T is JointState:
                msg.name = [f"joint_{i}" for i in range(7)]
                msg.position = [0.1] * 7
            out[T.__name__] = {
                kind: _take_us(node, T, msg, raw, rounds, qos.sensor())
                for kind, raw in (("message", False), ("bytes", True))
            }
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    return out


def _take_us(node: Any, T: Any, msg: Any, raw: bool, rounds: int, profile: Any) -> float:
    topic = f"follow_cycle_cost_{T.__name__}_{int(raw)}"
    sub = node.create_subscription(T, topic, lambda _m: None, profile, raw=raw)
    pub = node.create_publisher(T, topic, 10)
    deadline = time.monotonic() + 10.0
    while sub.handle.take_message(sub.msg_type, sub.raw) is None:  # matched: one arrives
        if time.monotonic() > deadline:
            raise RuntimeError(f"no {T.__name__} over DDS within 10 s")
        pub.publish(msg)
        time.sleep(0.05)
    both, alone = [], []
    for _ in range(rounds):
        t0 = time.perf_counter()
        pub.publish(msg)
        t1 = time.perf_counter()
        pub.publish(msg)
        with sub.handle:
            while sub.handle.take_message(sub.msg_type, sub.raw) is not None:
                pass  # the first publish's message, then the second's
        t2 = time.perf_counter()
        alone.append(t1 - t0)
        both.append(t2 - t1)
    node.destroy_subscription(sub)
    node.destroy_publisher(pub)
    # two takes followed the second publish: per take, what is left after its publish
    return 1e6 * (float(np.median(both)) - float(np.median(alone))) / 2.0


def publish_costs(rounds: int) -> Dict[str, Dict[str, float]]:
    """{message: {"message": us, "bytes": us}} of one fill + publish of the loop's messages."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from builtin_interfaces.msg import Time
    from rclpy.context import Context

    from loadopt_interfaces.msg import FollowStatus
    from loadopt_ros.online import Cycle
    from loadopt_ros.ros.cdr_write import status_bytes
    from loadopt_ros.ros.follow_loop import _Commands, command_bytes, status_msg

    names = [f"yumi_joint_{i}_r" for i in range(7)]
    q = np.array(Q0)
    c = Cycle(
        q,
        False,
        "",
        "follow",
        12.5,
        False,
        "velocity limit of yumi_joint_2_r",
        1e-6,
        2e-6,
        (),
        3e-4,
        None,
        None,
        4e-4,
    )
    msgs, writer = _Commands(names, 0.01), command_bytes(names, 0.01)
    ways: Dict[str, Dict[str, Callable[[], Any]]] = {
        "Float64MultiArray": {
            "message": lambda: msgs.fill(q, 5, 6)[0],
            "bytes": lambda: writer.fill(q, 5, 6, False)[0],
        },
        "JointTrajectory": {
            "message": lambda: msgs.fill(q, 5, 6)[1],
            "bytes": lambda: writer.fill(q, 5, 6, True)[1],
        },
        "FollowStatus": {
            "message": lambda: status_msg(c, 9, 0, Time(sec=5, nanosec=6)),
            "bytes": lambda: status_bytes(c, 9, 0, 5, 6, lambda: None),
        },
    }
    types = {
        "Float64MultiArray": type(msgs.cmd),
        "JointTrajectory": type(msgs.traj),
        "FollowStatus": FollowStatus,
    }
    ctx = Context()
    rclpy.init(context=ctx)
    out: Dict[str, Dict[str, float]] = {}
    try:
        node = rclpy.create_node("follow_publish_cost", context=ctx)
        for name, T in types.items():
            topic = f"follow_publish_cost_{name}"
            node.create_subscription(T, topic, lambda _m: None, 10, raw=True)
            pub = node.create_publisher(T, topic, 10)
            deadline = time.monotonic() + 10.0
            while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
                time.sleep(0.05)
            out[name] = {kind: _publish_us(pub, make, rounds) for kind, make in ways[name].items()}
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    return out


def _publish_us(pub: Any, make: Callable[[], Any], rounds: int) -> float:
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        pub.publish(make())
        times.append(time.perf_counter() - t0)
    return 1e6 * float(np.median(times))


def _ros_figures(f: Dict[str, Any], takes: int) -> None:
    f["take_us"] = take_costs(takes)
    f["publish_us"] = publish_costs(takes)


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--cycles", type=int, default=400)
    ap.add_argument("--takes", type=int, default=2000)
    ap.add_argument("--json", default="", help="also write the figures to this file")
    args = ap.parse_args(argv)
    model = load_robot("yumi_right")
    f: Dict[str, Any] = {"machine": machine(), "cycles": args.cycles}
    for name, gap in (
        ("back_to_back", None),
        ("sleep_9ms", lambda: time.sleep(GAP_S)),
        ("busy_9ms", lambda: _busy(GAP_S)),
    ):
        ms = cycle_costs(model, args.cycles + 5, gap)
        f[f"cycle_cpu_ms_{name}"] = {"median": float(np.median(ms)), "mean": float(np.mean(ms))}
    f["python_calls_per_cycle"] = calls_per_cycle(model, min(args.cycles, 200))
    if "ROS_DOMAIN_ID" in os.environ:
        _ros_figures(f, args.takes)
    else:  # a private domain id in 1..100
        import domain_coordinator

        with domain_coordinator.domain_id() as domain:
            os.environ["ROS_DOMAIN_ID"] = str(domain)
            _ros_figures(f, args.takes)
    text = json.dumps(f, indent=1)
    print(text)
    if args.json:
        with open(args.json, "w") as fh:
            fh.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
