#!/usr/bin/env python3
"""Re-record the solve-log fixtures test/data/<robot>.mcap with the project's own node.

    source env.sh && python scripts/record_fixtures.py [--robots yumi_right gantry] [--out
    test/data]
    source env.sh && python scripts/record_fixtures.py --paths [--out test/data]

For each shipped robot, starts ``loadopt_node`` with ``--params-file config/<robot>.yaml`` (plus
``log_enabled:=true`` and a temporary ``log_dir``), sends a fixed set of requests (objectives rms /
max / force, a free rotation, starts from ``request.initial``, from published ``joint_states`` and
from the solver's IK seeds, one invalid request, then the geometry fields: one request with an
obstacle of its own (a box, with touch_links and a 5 mm collision_margin) and one with
COLLISION_OFF), stops the node with SIGINT so that its log is closed with a summary, and copies
the log to ``<out>/<robot>.mcap``.

With ``--paths`` it records the path fixtures instead, ``<out>/path_<robot>.mcap`` for
``PATH_ROBOTS`` (yumi_right, ur5e_track), each from its own node run: ComputeBestPath goals
(``path_goals``: a short stretch of the shipped example path with its start, the same from
published joint_states as a nav_msgs/Path with the ``max`` path objective, and one invalid goal).

Run it on purpose, when a solver change alters results intentionally: test/test_log_fixtures.py
replays these files and fails on any difference until they are re-recorded. Loopback-only DDS and
a private domain id (``--domain``, default 87) as everywhere in this project.
"""

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
ROBOTS = ("yumi_right", "yumi", "gantry", "ur5e_track")
BUDGET = (
    10.0  # s: far above what these solves need, so none is cut by time (replay compares exactly)
)


def node_command():
    exe = shutil.which("loadopt_node")
    return [exe] if exe else [sys.executable, "-m", "loadopt_ros.ros.node"]


def served_model(robot):
    """The RobotModel the node builds from config/<robot>.yaml (same code path as the node)."""
    from loadopt_ros.model_parameters import model_from_parameters
    from loadopt_ros.robots import load_parameters

    return model_from_parameters(load_parameters(robot))


def joint_state(names, q):
    from sensor_msgs.msg import JointState

    return JointState(name=list(names), position=[float(v) for v in q])


def request(
    model,
    q_pose,
    objective="rms",
    fixed=(True,) * 6,
    wrench=(5.0, 0.0, -10.0, 0.0, 0.0, 0.0),
    initial=None,
    **geometry,
):
    import numpy as np
    from loadopt_ros.ros.requests import request_message

    pos, quat = model.tcp_pose(np.asarray(q_pose, dtype=float))
    return request_message(
        pos,
        quat,
        wrench,
        fixed,
        objective,
        None if initial is None else (model.joint_names, initial),
        BUDGET,
        **geometry,
    )


def fixture_obstacle(model, q_pose):
    """A box 1.5 m from the TCP target along the base frame's -x (the geometry fields in the log,
    without making the pose infeasible), the TCP link allowed to touch it."""
    import numpy as np
    from loadopt_ros.collision import Obstacle

    pos, _ = model.tcp_pose(np.asarray(q_pose, dtype=float))
    centre = tuple(float(v) for v in pos + np.array([-1.5, 0.0, 0.0]))
    return Obstacle(
        "fixture_box",
        "box",
        (0.2, 0.3, 0.4),
        position=centre,
        orientation=(0.0, 0.0, 0.0, 1.0),
        touch_links=(model.tcp_frame,),
    )


def configurations(model):
    import numpy as np

    lo = np.where(np.isfinite(model.lower), model.lower, -1.0)
    hi = np.where(np.isfinite(model.upper), model.upper, 1.0)
    return [lo + frac * (hi - lo) for frac in (0.4, 0.55, 0.3, 0.6)]


PATH_ROBOTS = ("yumi_right", "ur5e_track")
PATH_EXAMPLES = {  # robot: (example path file, waypoints taken from its start)
    "yumi_right": ("yumi_path_press_edge.yaml", 10),
    "ur5e_track": ("ur5e_track_path_sanding.yaml", 12),
}
PATH_BUDGET = 60.0  # s: far above what these paths need (none is cut by time)


def start_node(robot, tmp: Path, ns: str):
    args = node_command() + [
        "--ros-args",
        "--params-file",
        str(REPO / "config" / f"{robot}.yaml"),
        "-p",
        "log_enabled:=true",
        "-p",
        f"log_dir:={tmp / 'log'}",
        "-r",
        f"__ns:=/{ns}",
    ]
    with open(tmp / "node.out", "w") as out:
        return subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT, cwd=str(REPO))


def stop_node(proc) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)  # the node closes its log (summary) on the way out
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def take_log(robot, tmp: Path, target: Path) -> Path:
    files = sorted((tmp / "log").glob("*.mcap"))
    if len(files) != 1:
        raise RuntimeError(f"{robot}: expected one log file in {tmp / 'log'}, found {files}")
    shutil.copyfile(files[0], target)
    shutil.rmtree(tmp, ignore_errors=True)
    return target


def path_goals(robot):
    """[(label, goal, joint_states to publish first or None)] of the path fixture of ``robot``."""
    from loadopt_ros.path import path_task
    from loadopt_ros.path.pathfile import load_path_file
    from loadopt_ros.ros.path_conversions import goal_from_path_task
    from nav_msgs.msg import Path as PathMsg

    name, count = PATH_EXAMPLES[robot]
    model, example = load_path_file(REPO / "examples" / name)
    pt = path_task(
        waypoints=example.waypoints[:count],
        wrench=example.wrench,
        objective=example.objective,
        q_start=example.q_start,
        max_joint_step=example.max_joint_step,
    )
    first = goal_from_path_task(pt, model.joint_names, PATH_BUDGET)
    first.collision = 0  # the node's default (COLLISION_DEFAULT)
    first.collision_margin = -1.0
    second = goal_from_path_task(pt, model.joint_names, PATH_BUDGET)
    second.collision, second.collision_margin = 0, -1.0
    second.path = PathMsg(poses=list(second.waypoints))
    second.path.header.frame_id = model.base_frame
    second.waypoints = []
    second.initial = type(second.initial)()  # the start from joint_states
    second.path_objective = "max"
    bad = goal_from_path_task(pt, model.joint_names, PATH_BUDGET)
    bad.fixed_axes = [True] * 7
    return [
        (f"{count} waypoints, sum, goal.initial", first, None),
        (f"{count} waypoints as nav_msgs/Path, max, joint_states start", second, pt.q_start),
        ("invalid: 7 fixed_axes values", bad, None),
    ], model


def record_paths(robot, out_dir: Path, rclpy, domain_ns: str) -> Path:
    from loadopt_interfaces.action import ComputeBestPath
    from rclpy.action import ActionClient
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    goals, model = path_goals(robot)
    tmp = Path(tempfile.mkdtemp(prefix=f"loadopt-path-fixture-{robot}-"))
    ns = f"{domain_ns}_path_{robot}"
    proc = start_node(robot, tmp, ns)
    node = rclpy.create_node(f"record_path_fixtures_{robot}")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    name = f"/{ns}/loadopt_node/compute_best_path"
    client = ActionClient(node, ComputeBestPath, name)
    pub = node.create_publisher(JointState, f"/{ns}/joint_states", 10)
    try:
        deadline = time.monotonic() + 60
        while not client.wait_for_server(timeout_sec=0.5):
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(
                    f"{name} not offered; node output:\n{(tmp / 'node.out').read_text()}"
                )
        time.sleep(1.0)  # the node discovers our readers (Fast DDS drops early responses)
        for label, goal, js in goals:
            if js is not None:  # published until the node has them, then the goal
                t_end = time.monotonic() + 2.0
                while time.monotonic() < t_end:
                    pub.publish(joint_state(model.joint_names, js))
                    executor.spin_once(timeout_sec=0.05)
                pub.publish(joint_state(model.joint_names, js))
            fut = client.send_goal_async(goal)
            executor.spin_until_future_complete(fut, timeout_sec=30)
            if not fut.done() or not fut.result().accepted:
                raise RuntimeError(f"{robot}: goal {label} not accepted")
            res_fut = fut.result().get_result_async()
            executor.spin_until_future_complete(res_fut, timeout_sec=PATH_BUDGET + 60)
            if not res_fut.done():
                raise RuntimeError(f"{robot}: no result for {label}")
            res = res_fut.result().result
            print(f"  {robot} {label}: status {res.status} logged {res.logged} {res.message[:90]}")
            if not res.logged:
                raise RuntimeError(f"{robot}: {label} was not logged: {res.log_message}")
    finally:
        client.destroy()
        node.destroy_node()
        stop_node(proc)
    return take_log(robot, tmp, out_dir / f"path_{robot}.mcap")


def record(robot, out_dir: Path, rclpy, domain_ns: str) -> Path:
    from loadopt_interfaces.srv import ComputeBestConfiguration
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    model = served_model(robot)
    qa, qb, qc, qd = configurations(model)
    tmp = Path(tempfile.mkdtemp(prefix=f"loadopt-fixture-{robot}-"))
    ns = f"{domain_ns}_{robot}"
    proc = start_node(robot, tmp, ns)
    node = rclpy.create_node(f"record_fixtures_{robot}")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    srv = f"/{ns}/loadopt_node/compute_best_configuration"
    client = node.create_client(ComputeBestConfiguration, srv)
    pub = node.create_publisher(JointState, f"/{ns}/joint_states", 10)
    try:
        deadline = time.monotonic() + 60
        while not client.wait_for_service(timeout_sec=0.5):
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(
                    f"{srv} not offered; node output:\n{(tmp / 'node.out').read_text()}"
                )
        time.sleep(
            0.5
        )  # the node must discover our response reader too (Fast DDS drops early responses)

        def call(req, label):
            fut = client.call_async(req)
            executor.spin_until_future_complete(fut, timeout_sec=120)
            if not fut.done():
                raise RuntimeError(f"{robot}: no answer to {label}")
            res = fut.result()
            print(f"  {robot} {label}: status {res.status} logged {res.logged} {res.message[:90]}")
            if not res.logged:
                raise RuntimeError(f"{robot}: {label} was not logged: {res.log_message}")
            return res

        # before any joint_states: the solver starts from its own IK seeds
        call(request(model, qa), "rms, no start (ik seeds)")
        call(request(model, qa, initial=qb), "rms, request.initial")
        call(
            request(
                model, qb, objective="max", fixed=(True, True, True, True, True, False), initial=qa
            ),
            "max, rz free",
        )
        call(request(model, qc, objective="force", initial=qd), "force")
        # joint_states at qd: published until the node has them, then the request without initial
        t_end = time.monotonic() + 2.0
        while time.monotonic() < t_end:
            pub.publish(joint_state(model.joint_names, qd))
            executor.spin_once(timeout_sec=0.05)
        pub.publish(joint_state(model.joint_names, qd))
        call(request(model, qc), "rms, joint_states start")
        bad = request(model, qa, initial=qb)
        bad.objective = "fastest"
        call(bad, "invalid objective")
        box = fixture_obstacle(model, qb)
        call(
            request(model, qb, initial=qa, obstacles=[box], collision_margin=0.005),
            "rms, an obstacle of the request",
        )
        call(request(model, qd, initial=qc, collision=False), "rms, COLLISION_OFF")
    finally:
        node.destroy_node()
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)  # the node closes its log (summary) on the way out
            try:
                proc.wait(20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
    files = sorted((tmp / "log").glob("*.mcap"))
    if len(files) != 1:
        raise RuntimeError(f"{robot}: expected one log file in {tmp / 'log'}, found {files}")
    target = out_dir / f"{robot}.mcap"
    shutil.copyfile(files[0], target)
    shutil.rmtree(tmp, ignore_errors=True)
    return target


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", nargs="+", default=list(ROBOTS), choices=ROBOTS)
    parser.add_argument("--out", default=str(REPO / "test" / "data"))
    parser.add_argument("--domain", type=int, default=87, help="ROS_DOMAIN_ID for the recording")
    parser.add_argument(
        "--paths",
        action="store_true",
        help="record the path fixtures path_<robot>.mcap (yumi_right, ur5e_track) instead",
    )
    args = parser.parse_args(argv)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(args.domain)
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)

    import rclpy
    from loadopt_ros.solve_log import read_solve_log

    rclpy.init()
    try:
        for robot in PATH_ROBOTS if args.paths else args.robots:
            rec = record_paths if args.paths else record
            path = rec(robot, out_dir, rclpy, f"fixtures{os.getpid()}")
            contents = read_solve_log(path)
            print(
                f"{path}: {len(contents.solves)} solves, {len(contents.paths)} paths, complete "
                f"{contents.complete}, {path.stat().st_size} bytes"
            )
    finally:
        rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
