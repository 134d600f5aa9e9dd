"""Node round-trip benchmark: service round trip minus the bare solve time.

    source env.sh && python -m bench.node_bench [--quick] [--no-write]

For every task of the solver benchmark suite on a shipped robot (bench/solver_bench.py; panda is
left out: it is not a shipped model), the request goes from a client node in this process to
``loadopt_node`` in its own process over Fast DDS on loopback. Overhead = the client's wall-clock
round trip minus the ``solve_time`` the node reports (the solver's own time): it covers DDS
transport both ways, (de)serialisation, request conversion, the solve log (MCAP write + flush) and
the result topic. Results go into docs/benchmarks.md, section "Node round trip".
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

import numpy as np

REPO = Path(__file__).resolve().parent.parent
DOC = REPO / "docs" / "benchmarks.md"
BEGIN, END = "<!-- node-bench:begin -->", "<!-- node-bench:end -->"


def run(quick=False, log=True, fsync=True):
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rcl_interfaces.srv import SetParameters

    from loadopt_interfaces.srv import ComputeBestConfiguration as Srv

    from loadopt_ros.ros.requests import request_from_task

    from .solver_bench import load_robot, suite

    tasks = [t for t in suite(quick=quick) if t[0] != "panda"]
    rclpy.init()
    client_node = rclpy.create_node("node_bench_client")
    ex = SingleThreadedExecutor()
    ex.add_node(client_node)
    rows = []
    try:
        for robot in sorted({t[0] for t in tasks}):
            log_dir = tempfile.mkdtemp(prefix="loadopt-node-bench-")
            proc = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "loadopt_ros.ros.node",
                    "--ros-args",
                    "--params-file",
                    str(REPO / "config" / f"{robot}.yaml"),
                    "-p",
                    f"log_dir:={log_dir}",
                    "-p",
                    f"log_enabled:={str(log).lower()}",
                    "-p",
                    f"log_fsync:={str(fsync).lower()}",
                    "-r",
                    f"__ns:=/bench_{robot}",
                ],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            try:
                cli = client_node.create_client(
                    Srv, f"/bench_{robot}/loadopt_node/compute_best_configuration"
                )
                par = client_node.create_client(
                    SetParameters, f"/bench_{robot}/loadopt_node/set_parameters"
                )
                deadline = time.monotonic() + 60
                while not cli.wait_for_service(timeout_sec=0.5):
                    if proc.poll() is not None or time.monotonic() > deadline:
                        raise RuntimeError(f"loadopt_node for {robot} did not come up")
                time.sleep(0.5)  # the node must discover our response reader too
                gravity_now = True
                names = load_robot(robot).joint_names
                for k, (_, gravity, mask, task) in enumerate(
                    sorted((t for t in tasks if t[0] == robot), key=lambda t: not t[1])
                ):
                    if gravity != gravity_now:
                        req = SetParameters.Request()
                        req.parameters = [
                            Parameter("gravity", Parameter.Type.BOOL, gravity).to_parameter_msg()
                        ]
                        par.wait_for_service(timeout_sec=10)
                        fut = par.call_async(req)
                        ex.spin_until_future_complete(fut, timeout_sec=30)
                        assert fut.result().results[0].successful
                        gravity_now = gravity
                    req = request_from_task(task, names)
                    t0 = time.perf_counter()
                    fut = cli.call_async(req)
                    ex.spin_until_future_complete(fut, timeout_sec=60)
                    rt = time.perf_counter() - t0
                    r = fut.result()
                    rows.append(
                        {
                            "robot": robot,
                            "gravity": gravity,
                            "mask": mask,
                            "objective": task.objective,
                            "round_trip_s": rt,
                            "solve_s": r.solve_time,
                            "overhead_s": rt - r.solve_time,
                            "status": int(r.status),
                            "logged": bool(r.logged),
                        }
                    )
            finally:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(10)
                except subprocess.TimeoutExpired:
                    proc.kill()
                shutil.rmtree(log_dir, ignore_errors=True)  # the bench leaves no folder behind
    finally:
        ex.shutdown()
        client_node.destroy_node()
        rclpy.shutdown()
    return rows


def summarise(rows, quick):
    from .solver_bench import machine

    ov = np.array([r["overhead_s"] for r in rows]) * 1000
    rt = np.array([r["round_trip_s"] for r in rows]) * 1000
    logged = sum(r["logged"] for r in rows)
    lines = [
        BEGIN,
        "## Node round trip",
        "",
        f"Command: `source env.sh && python -m bench.node_bench{' --quick' if quick else ''}` "
        f"({time.strftime('%Y-%m-%d')}). Machine: {machine()}.",
        "",
        f"{len(rows)} requests (the solver suite's tasks on the shipped robots), client in one "
        "process, "
        "loadopt_node in another, Fast DDS on loopback, MCAP solve log on "
        f"({logged}/{len(rows)} responses report logged=true).",
        "",
        "| figure | median | p95 | max |",
        "|---|---|---|---|",
        f"| round trip minus solve time (ms) | {np.median(ov):.2f} | {np.percentile(ov, 95):.2f} "
        f"| {ov.max():.2f} |",
        f"| round trip (ms) | {np.median(rt):.1f} | {np.percentile(rt, 95):.1f} | {rt.max():.1f} "
        "|",
        "",
        f"Target: overhead median <= 5 ms: {'met' if np.median(ov) <= 5 else 'NOT met'} "
        f"(measured {np.median(ov):.2f} ms).",
        "",
        "Per robot (overhead, ms):",
        "",
        "| robot | requests | median | p95 |",
        "|---|---|---|---|",
    ]
    for robot in sorted({r["robot"] for r in rows}):
        o = np.array([r["overhead_s"] for r in rows if r["robot"] == robot]) * 1000
        lines.append(f"| {robot} | {o.size} | {np.median(o):.2f} | {np.percentile(o, 95):.2f} |")
    lines.append(END)
    return "\n".join(lines)


def write_doc(section):
    text = DOC.read_text() if DOC.exists() else "# Benchmarks\n"
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        tail = rest.split(END, 1)[1]
        text = head + section + tail
    else:
        text = text.rstrip() + "\n\n" + section + "\n"
    DOC.write_text(text)


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--quick", action="store_true", help="the solver suite's quick subset")
    ap.add_argument("--no-log", action="store_true", help="solve log off (to see its share)")
    ap.add_argument(
        "--no-fsync", action="store_true", help="log written to the OS only (log_fsync:=false)"
    )
    ap.add_argument(
        "--no-write", action="store_true", help="print only, leave docs/benchmarks.md alone"
    )
    args = ap.parse_args(argv)
    if "ROS_DOMAIN_ID" in os.environ:
        rows = run(args.quick, log=not args.no_log, fsync=not args.no_fsync)
    else:  # a private domain id in 1..100 (inside the documented 0-101 range)
        import domain_coordinator

        with domain_coordinator.domain_id() as domain:
            os.environ["ROS_DOMAIN_ID"] = str(domain)
            rows = run(args.quick, log=not args.no_log, fsync=not args.no_fsync)
    section = summarise(rows, args.quick)
    print(section)
    if not args.no_write:
        write_doc(section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
