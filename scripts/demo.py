"""Demo: start loadopt_node in its own process, make one ComputeBestConfiguration call, print it.

    make demo                         # yumi_right
    make demo ROBOT=ur5e_track

The call asks for the TCP pose of a fixed, generic start configuration (40 % of every joint range),
the start itself as ``initial``, and a push of 5 N along base x. Loopback-only DDS, a private
domain id in 1..100 (``domain_coordinator``), the parameter file read as rcl reads it
(``rclpy.parameter.parameter_dict_from_yaml_file``; a ``ros2 param dump`` file keyed
``/<ns>/loadopt_node`` starts the node in that namespace), and the demo's temporary log folder
removed at the end (``--keep-log`` keeps it).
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


def main():
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--params-file", default=str(REPO / "config" / "yumi_right.yaml"))
    ap.add_argument("--push", type=float, default=5.0, help="force along base x (N)")
    ap.add_argument("--keep-log", action="store_true", help="keep the temporary log folder")
    args = ap.parse_args()

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = os.environ.get(
        "ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"
    )
    if "ROS_DOMAIN_ID" in os.environ:
        return run(args)
    import domain_coordinator

    with domain_coordinator.domain_id() as domain:
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        return run(args)


def run(args):
    log_dir = tempfile.mkdtemp(prefix="loadopt-demo-")
    try:
        return demo(args, log_dir)
    finally:
        if args.keep_log:
            print(f"[demo] log kept in {log_dir}")
        else:
            shutil.rmtree(log_dir, ignore_errors=True)


def demo(args, log_dir):

    import numpy as np
    import rclpy

    from loadopt_interfaces.srv import ComputeBestConfiguration
    from loadopt_ros.ros.requests import request_message
    from loadopt_ros.model_parameters import model_from_parameters
    from loadopt_ros.ros.param_files import parameters_from_yaml

    values, namespace = parameters_from_yaml(args.params_file)
    model = model_from_parameters(values)
    q0 = model.lower + 0.4 * (model.upper - model.lower)
    q0 = np.where(np.isfinite(q0), q0, 0.3)
    pos, quat = model.tcp_pose(q0)

    exe = shutil.which("loadopt_node")
    cmd = (
        ([exe] if exe else [sys.executable, "-m", "loadopt_ros.ros.node"])
        + [
            "--ros-args",
            "--params-file",
            args.params_file,
            "-p",
            f"log_dir:={log_dir}",
        ]
        + (["-r", f"__ns:={namespace}"] if namespace else [])
    )
    print(
        f"[demo] starting: {' '.join(cmd)}  (ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}, "
        f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']})",
        flush=True,
    )
    node_proc = subprocess.Popen(cmd)
    rclpy.init()
    code = 1
    try:
        client_node = rclpy.create_node("loadopt_demo_client")
        cli = client_node.create_client(
            ComputeBestConfiguration, f"{namespace}/loadopt_node/compute_best_configuration"
        )
        deadline = time.monotonic() + 60
        while not cli.wait_for_service(timeout_sec=0.5):
            if node_proc.poll() is not None or time.monotonic() > deadline:
                print("[demo] the node did not come up", file=sys.stderr)
                return 1
        time.sleep(
            0.5
        )  # let the node discover our response reader too (Fast DDS drops early responses)
        req = request_message(
            pos, quat, wrench=(args.push, 0, 0, 0, 0, 0), initial=(model.joint_names, q0)
        )
        t0 = time.perf_counter()
        fut = cli.call_async(req)
        rclpy.spin_until_future_complete(client_node, fut, timeout_sec=10)
        if not fut.done():
            # Fast DDS can drop a response sent before the node discovered our response reader
            # ("failed to send response (timeout)" in the node's output): ask once more
            print("[demo] no answer within 10 s; asking once more", file=sys.stderr)
            t0 = time.perf_counter()
            fut = cli.call_async(req)
            rclpy.spin_until_future_complete(client_node, fut, timeout_sec=50)
        rt = time.perf_counter() - t0
        if not fut.done():
            print("[demo] no answer within 60 s", file=sys.stderr)
            return 1
        r = fut.result()
        print(
            f"[demo] answer in {rt * 1000:.1f} ms (solve {r.solve_time * 1000:.1f} ms): "
            f"success={r.success} "
            f"status={r.status}\n  message: {r.message}"
        )
        print(
            f"  cost {r.cost:.4f}  initial {r.initial_cost:.4f}  worst {r.worst_cost:.4f}  "
            f"reduction {r.reduction:.1f} %  force scale {r.force_scale:.3g}  pose error "
            f"{r.pose_error:.2e}"
        )
        print(f"  {'joint':<18}{'start':>10}{'best':>10}{'load':>10}{'util':>8}")
        for i, name in enumerate(r.configuration.name):
            print(
                f"  {name:<18}{q0[i]:>10.4f}{r.configuration.position[i]:>10.4f}"
                f"{r.configuration.effort[i]:>10.4f}{r.utilization[i]:>8.2f}"
            )
        print(f"  logged: {r.logged} {r.log_message}  (log folder {log_dir}, removed at the end)")
        code = 0 if r.success or r.status == r.STATUS_EFFORT_LIMIT_EXCEEDED else 1
    finally:
        node_proc.send_signal(signal.SIGINT)
        try:
            node_proc.wait(10)
        except subprocess.TimeoutExpired:
            node_proc.kill()
        rclpy.shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
