"""The numbers of docs/reliability.md: load held, faults survived, bad inputs tried.

    source env.sh && python scripts/reliability_check.py            # every section (~3 min)
    source env.sh && python scripts/reliability_check.py load burst # some of them

Sections: ``load`` (clients x requests against yumi_right, 0.5 s budget, solver_workers 1 and 2),
``budget`` / ``budget_nofsync`` (4 x 100 requests, 0.5 s: where the time goes, reliability N10),
``mixed`` (4 x 50 mixed requests, 0.5 s, joint_states at 100 Hz, with the machine's slowdown
measured beside it: round 4 item 3),
``burst`` (100 requests at once, max_queue 32), ``faults`` (kill -9 under load, log_dir race,
rotation), ``inputs`` (bad requests and parameters by kind). Every node runs in its own process
on loopback DDS, a private domain id (domain_coordinator). Prints markdown rows and the machine.
"""

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
YUMI = str(REPO / "config" / "yumi_right.yaml")
GANTRY = str(REPO / "config" / "gantry.yaml")


def machine() -> str:
    """CPU model name, cores and load average, as the docs require with every figure."""
    model = next(
        (
            line.split(":", 1)[1].strip()
            for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.split(
                "\n"
            )
            if line.startswith("Model name")
        ),
        "?",
    )
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    return f"{model}, nproc {os.cpu_count()}, load average {load}"


class Node:
    """loadopt_node in its own process, in namespace ``ns``."""

    count = 0

    def __init__(self, tmp: Path, *args):
        Node.count += 1
        self.ns = f"rel{Node.count}"
        self.log_dir = tmp / f"log{Node.count}"
        cmd = ["loadopt_node", "--ros-args", "-p", f"log_dir:={self.log_dir}"]
        cmd += list(args) + ["-r", f"__ns:=/{self.ns}"]
        self.out = open(tmp / f"node{Node.count}.txt", "w")
        self.proc = subprocess.Popen(cmd, stdout=self.out, stderr=subprocess.STDOUT)
        self.srv = f"/{self.ns}/loadopt_node/compute_best_configuration"

    def stop(self, sig=signal.SIGINT) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.out.close()
        return self.proc.returncode

    def logged_solves(self) -> int:
        from loadopt_ros.solve_log import read_solve_log

        files = sorted(self.log_dir.glob("*.mcap"))
        return len(read_solve_log(*files).solves) if files else 0


class Caller:
    """A client with its own rclpy node and executor (one per thread)."""

    def __init__(self, rclpy, srv: str, tag: str):
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile

        from loadopt_interfaces.srv import ComputeBestConfiguration

        self.node = rclpy.create_node(f"relcheck_{tag}_{os.getpid()}")
        self.client = self.node.create_client(
            ComputeBestConfiguration, srv, qos_profile=QoSProfile(depth=1000)
        )
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)
        if not self.client.wait_for_service(timeout_sec=60):
            raise RuntimeError(f"{srv} did not come up")
        time.sleep(0.5)

    def call(self, req, timeout=30.0):
        fut = self.client.call_async(req)
        self.ex.spin_until_future_complete(fut, timeout_sec=timeout)
        return fut.result() if fut.done() else None

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()


def requests(model, n: int, budget: float):
    """``n`` requests for poses of configurations spread over the joint ranges."""
    from loadopt_ros.ros.requests import request_message

    out = []
    for i in range(n):
        frac = 0.3 + 0.4 * ((i * 0.137) % 1.0)
        q0 = model.lower + frac * (model.upper - model.lower)
        q0 = np.where(np.isfinite(q0), q0, 0.3)
        pos, quat = model.tcp_pose(q0)
        req = request_message(pos, quat, (5.0, 0, 0, 0, 0, 0), initial=(model.joint_names, q0))
        req.time_budget = budget
        out.append(req)
    return out


def run_clients(rclpy, srv, model, clients, per_client, budget):
    """(latencies s, responses, lost) of ``clients`` threads each calling ``per_client`` times."""
    lat, resps, lost, lock = [], [], [0], threading.Lock()
    callers = [Caller(rclpy, srv, f"c{i}_{time.monotonic_ns()}") for i in range(clients)]

    def work(c):
        for req in requests(model, per_client, budget):
            t0 = time.monotonic()
            r = c.call(req)
            with lock:
                if r is None:
                    lost[0] += 1
                else:
                    lat.append(time.monotonic() - t0)
                    resps.append(r)

    threads = [threading.Thread(target=work, args=(c,)) for c in callers]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for c in callers:
        c.close()
    return np.array(lat), resps, lost[0]


def section_load(rclpy, tmp, model):
    """Latency from send to answer (s), and how far queue wait + solve time went past the
    budget; ``reference`` search runs every solve to its budget."""
    print(
        "\n| clients x requests (budget 0.5 s) | workers | answered | lost | BUSY |"
        " p50 / p95 / max latency (s) | max(queue_wait + solve_time) - budget (s) |"
    )
    print("|---|---|---|---|---|---|---|")
    rows = [(1, 50, 1, "default"), (4, 50, 1, "default"), (4, 50, 2, "default")]
    rows += [(1, 20, 1, "reference"), (4, 20, 1, "reference"), (4, 20, 2, "reference")]
    for clients, per, workers, mode in rows:
        args = ["-p", f"solver_workers:={workers}", "-p", f"search_mode:={mode}"]
        node = Node(tmp, "--params-file", YUMI, *args)
        lat, resps, lost = run_clients(rclpy, node.srv, model, clients, per, 0.5)
        node.stop()
        busy = sum(r.status == 13 for r in resps)
        over = max(r.queue_wait + r.solve_time for r in resps) - 0.5
        p50, p95, pmax = np.percentile(lat, 50), np.percentile(lat, 95), lat.max()
        print(
            f"| {clients} x {per}, {mode} search | {workers} | {len(resps)} | {lost} | {busy} |"
            f" {p50:.3f} / {p95:.3f} / {pmax:.3f} | {over:+.3f} |"
        )


def section_burst(rclpy, tmp, _model):
    from loadopt_ros.model_parameters import model_from_parameters
    from loadopt_ros.robots import load_parameters

    gantry = model_from_parameters(load_parameters("gantry"))
    node = Node(tmp, "--params-file", GANTRY)
    c = Caller(rclpy, node.srv, "burst")
    futs = [c.client.call_async(r) for r in requests(gantry, 100, 0.2)]
    deadline = time.monotonic() + 120
    while not all(f.done() for f in futs) and time.monotonic() < deadline:
        c.ex.spin_once(timeout_sec=0.1)
    res = [f.result() for f in futs if f.done()]
    c.close()
    node.stop()
    busy = sum(r.status == 13 for r in res)
    print(
        f"\nburst: 100 requests at once (call_async), max_queue 32: {len(res)} answered "
        f"({len(res) - busy} solved, {busy} BUSY), {100 - len(res)} lost"
    )


def section_faults(rclpy, tmp, model):
    from rclpy.parameter import Parameter  # noqa: F401 - set below through the service

    # kill -9 under load: every answered, logged solve is in the log
    node = Node(tmp, "--params-file", YUMI)
    c = Caller(rclpy, node.srv, "kill")
    answered = 0
    for i, req in enumerate(requests(model, 30, 0.2)):
        r = c.call(req)
        answered += bool(r is not None and r.logged)
    c.close()
    node.proc.kill()
    node.proc.wait()
    node.out.close()
    print(f"\nkill -9 after {answered} logged answers: {node.logged_solves()} solves read back")
    # log_dir race: 3 clients for 10 s, log_dir switched every 20 ms
    node = Node(tmp, "--params-file", YUMI)
    setter = Caller(rclpy, node.srv, "setter")
    stop = threading.Event()
    counts = {"answers": 0, "lost": 0}

    def client(i):
        cc = Caller(rclpy, node.srv, f"race{i}")
        reqs = requests(model, 20, 1.0)
        k = 0
        while not stop.is_set():
            r = cc.call(reqs[k % len(reqs)])
            counts["answers" if r is not None else "lost"] += 1
            k += 1
        cc.close()

    threads = [threading.Thread(target=client, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    switches = _switch_log_dir(rclpy, setter, node, tmp, 10.0)
    stop.set()
    for t in threads:
        t.join()
    setter.close()
    alive = node.proc.poll() is None
    code = node.stop()
    print(
        f"log_dir race: {switches} switches in 10 s, {counts['answers']} answers, "
        f"{counts['lost']} lost, node alive {alive}, exit code {code}"
    )
    # rotation
    node = Node(tmp, "--params-file", YUMI, "-p", "log_max_file_mb:=0.05")
    c = Caller(rclpy, node.srv, "rot")
    n = sum(bool(c.call(r).logged) for r in requests(model, 60, 0.1))
    c.close()
    node.stop()
    files = len(list(node.log_dir.glob("*.mcap")))
    print(f"rotation at 0.05 MiB: {n} logged, {files} files, {node.logged_solves()} read back")


def _switch_log_dir(rclpy, setter, node, tmp, seconds):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    cli = setter.node.create_client(SetParameters, f"/{node.ns}/loadopt_node/set_parameters")
    cli.wait_for_service(timeout_sec=10)
    switches, t_end = 0, time.monotonic() + seconds
    while time.monotonic() < t_end:
        req = SetParameters.Request()
        folder = tmp / f"race{switches % 2}"
        req.parameters = [Parameter("log_dir", value=str(folder)).to_parameter_msg()]
        fut = cli.call_async(req)
        setter.ex.spin_until_future_complete(fut, timeout_sec=5)
        switches += 1
        time.sleep(0.02)
    return switches


BAD_REQUESTS = {
    "nan position": lambda r: setattr(r.tcp_pose.pose.position, "x", float("nan")),
    "inf wrench": lambda r: setattr(r.wrench.wrench.force, "y", float("inf")),
    "zero quaternion": lambda r: [setattr(r.tcp_pose.pose.orientation, a, 0.0) for a in "xyzw"],
    "all-free mask": lambda r: setattr(r, "fixed_axes", [False] * 6),
    "10^6 weights": lambda r: setattr(r, "joint_weights", [1.0] * 10**6),
    "700,000-char objective": lambda r: setattr(r, "objective", "x" * 700000),
    "duplicate initial names": lambda r: (
        setattr(r.initial, "name", list(r.initial.name) * 2),
        setattr(r.initial, "position", list(r.initial.position) * 2),
    ),
    "frame 'world' (TF)": lambda r: setattr(r.tcp_pose.header, "frame_id", "world"),
    "negative budget": lambda r: setattr(r, "time_budget", -1.0),
    "max_alternatives 200": lambda r: setattr(r, "max_alternatives", 200),
}
BAD_PARAMETERS = {
    "zeta1 = 10 (no range)": ("zeta1", 10.0),
    "zeta1 = -1": ("zeta1", -1.0),
    "payload_mass = 1e308": ("payload_mass", 1e308),
    "log_dir /proc/forbidden": ("log_dir", "/proc/forbidden"),
    "log_dir = a file": ("log_dir", str(REPO / "README.md")),
    "robot_description = a path": ("robot_description", str(REPO / "robots" / "gantry.urdf")),
    "robot_model /proc/kmsg": ("robot_model", "/proc/kmsg"),
    "robot_model missing file": ("robot_model", "/no/such.urdf"),
    "time_budget = 'fast'": ("time_budget", "fast"),
    "max_joints raised (read-only)": ("max_joints", 100000),
}


def section_inputs(rclpy, tmp, model):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    node = Node(tmp, "--params-file", YUMI)
    c = Caller(rclpy, node.srv, "inputs")
    good = requests(model, 1, 0.2)[0]
    named = ok_after = 0
    for kind, mutate in BAD_REQUESTS.items():
        req = requests(model, 1, 0.2)[0]
        mutate(req)
        r = c.call(req)
        named += bool(r is not None and r.status == 11 and len(r.message) < 4100)
        ok_after += bool(c.call(good).success)
    print(
        f"\nbad requests: {len(BAD_REQUESTS)} kinds, {named} answered INVALID_INPUT with a "
        f"bounded message, valid request answered after {ok_after}"
    )
    cli = c.node.create_client(SetParameters, f"/{node.ns}/loadopt_node/set_parameters")
    cli.wait_for_service(timeout_sec=10)
    rejected = ok_after = 0
    for kind, (name, value) in BAD_PARAMETERS.items():
        req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        fut = cli.call_async(req)
        c.ex.spin_until_future_complete(fut, timeout_sec=30)
        rejected += bool(fut.done() and not fut.result().results[0].successful)
        r = c.call(good)
        ok_after += bool(r.success and r.logged and np.isfinite(r.cost))
    c.close()
    node.stop()
    print(
        f"bad parameters: {len(BAD_PARAMETERS)} kinds, {rejected} rejected with a reason, "
        f"valid and logged request after {ok_after}"
    )


def section_budget(rclpy, tmp, model, clients=4, per_client=100, budget=0.5, fsync="true"):
    """Reliability N10: where a 0.5 s budget's time goes with 4 clients on 1 worker (yumi_right,
    collision on as its config has it). Per answer: the node's account (queue_wait +
    solve_time), the log's wall time (arrival to the record, ``stats.wall_time_s``) and the
    client's latency (send to answer); the differences are the solver's overshoot, the work
    after the solve before the log (result, message), and the log write + response + DDS +
    the client's own thread."""
    from loadopt_ros.solve_log import read_solve_log

    print(f"\n{clients} clients x {per_client} requests, budget {budget} s, log_fsync {fsync}:")
    node = Node(tmp, "--params-file", YUMI, "-p", f"log_fsync:={fsync}")
    lat, resps, lost = run_clients(rclpy, node.srv, model, clients, per_client, budget)
    node.stop()
    walls = [s.stats.get("wall_time_s", np.nan) for s in read_solve_log(node.log_dir).solves]
    account = np.array([r.queue_wait + r.solve_time for r in resps if r.status != 13])
    wall = np.array(walls)
    busy = sum(r.status == 13 for r in resps)
    over = lambda a, t: int(np.sum(a > t))  # noqa: E731
    print(f"answered {len(resps)}, lost {lost}, BUSY {busy}")
    print(
        f"| measure | p50 | p95 | max | over {budget + 0.1:g} s |\n|---|---|---|---|---|\n"
        + "\n".join(
            f"| {name} | {np.percentile(a, 50):.3f} | {np.percentile(a, 95):.3f} |"
            f" {a.max():.3f} | {over(a, budget + 0.1)} of {len(a)} |"
            for name, a in (
                ("node: queue_wait + solve_time (s)", account),
                ("node: arrival to log record (s)", wall),
                ("client: send to answer (s)", lat),
            )
            if len(a)
        )
    )


def section_budget_nofsync(rclpy, tmp, model):
    section_budget(rclpy, tmp, model, fsync="false")


def mixed_requests(model, n: int, budget: float, seed: int):
    """``n`` requests of four kinds in turn: a plain solve from ``initial``; one from the
    node's joint_states (no ``initial``); collision off; 3 alternatives asked for."""
    out = requests(model, n, budget)
    for i, req in enumerate(out):
        kind = (i + seed) % 4
        if kind == 1:
            req.initial.name, req.initial.position = [], []
        elif kind == 2:
            req.collision = req.COLLISION_OFF
        elif kind == 3:
            req.max_alternatives = 3
    return out


class JointStates:
    """``joint_states`` published at ``rate`` Hz (a mid-range configuration of ``model``) from
    its own rclpy node and thread, as a robot driver would while clients call the service."""

    def __init__(self, rclpy, model, ns: str, rate=100.0):
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import JointState

        self.node = rclpy.create_node(f"relcheck_js_{os.getpid()}_{time.monotonic_ns()}")
        self.pub = self.node.create_publisher(JointState, f"/{ns}/joint_states", 10)
        q = np.where(np.isfinite(model.lower), 0.5 * (model.lower + model.upper), 0.3)
        self.msg = JointState(name=list(model.joint_names), position=[float(v) for v in q])
        self.count = 0
        self.timer = self.node.create_timer(1.0 / rate, self._tick)
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)
        self.thread = threading.Thread(target=self.ex.spin, daemon=True)
        self.thread.start()

    def _tick(self):
        self.msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(self.msg)
        self.count += 1

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()


PROBE = """
import sys, time
while True:
    time.sleep(float(sys.argv[1]))
    t0 = time.perf_counter()
    x = 0
    for i in range(int(sys.argv[2])):
        x += i
    print(time.perf_counter() - t0, flush=True)
"""


class CpuProbe:
    """The machine's share for one thread, measured beside the run in a process of its own (so
    that it shares the cores, not an interpreter lock, with the node and the clients): every
    ``period`` s a fixed piece of pure-Python work (``WORK`` loop steps) is timed;
    ``close()`` returns each piece's wall time over the fastest piece's. A node that overshoots
    while the probe shows the machine at nominal speed is the node's fault; an overshoot that
    follows the probe's slowdown is the machine's (docs/reliability.md "Under load")."""

    WORK = 200_000

    def __init__(self, period=0.05):
        cmd = [sys.executable, "-c", PROBE, str(period), str(self.WORK)]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)

    def close(self) -> np.ndarray:
        self.proc.terminate()
        out, _ = self.proc.communicate(timeout=10)
        t = np.array([float(x) for x in out.split()])
        return t / t.min() if len(t) else np.ones(1)


def section_mixed(rclpy, tmp, model, clients=4, per_client=50, budget=0.5):
    """Reliability round 4, item 3: 4 clients x 50 mixed requests (``mixed_requests``), budget
    0.5 s, 1 worker, joint_states at 100 Hz, yumi_right with collision on. Per answer the node's
    account (queue_wait + solve_time) against budget + 0.15 s, the client's latency, and the
    machine's slowdown during the run (``CpuProbe``, in this process: it shares the cores with
    the node and the clients)."""
    print(f"\n{clients} clients x {per_client} mixed requests, budget {budget} s, joint_states")
    node = Node(tmp, "--params-file", YUMI)
    js = JointStates(rclpy, model, node.ns)
    time.sleep(1.0)  # the node has a fresh joint state before the first request
    probe = CpuProbe()
    lat, resps, lost = run_mixed(rclpy, node.srv, model, clients, per_client, budget)
    slow = probe.close()
    js.close()
    node.stop()
    solved = [r for r in resps if r.status != 13]
    account = np.array([r.queue_wait + r.solve_time for r in solved])
    over = account - budget
    print(
        f"answered {len(resps)}, lost {lost}, BUSY {len(resps) - len(solved)}, joint_states "
        f"sent {js.count}; node's account: p50 {np.percentile(account, 50):.3f} s, max "
        f"{account.max():.3f} s, {int(np.sum(over > 0.15))} of {len(account)} over budget + "
        f"0.15 s; client: p50 {np.percentile(lat, 50):.3f} s, max {lat.max():.3f} s, "
        f"{int(np.sum(lat > budget + 0.1))} of {len(lat)} over {budget + 0.1:g} s; machine "
        f"slowdown (CpuProbe) p50 {np.percentile(slow, 50):.2f}x, p95 "
        f"{np.percentile(slow, 95):.2f}x, max {slow.max():.2f}x"
    )
    return account, lat, slow


def run_mixed(rclpy, srv, model, clients, per_client, budget):
    """``run_clients`` with ``mixed_requests`` (each client starts at another kind)."""
    lat, resps, lost, lock = [], [], [0], threading.Lock()
    callers = [Caller(rclpy, srv, f"m{i}_{time.monotonic_ns()}") for i in range(clients)]

    def work(i, c):
        for req in mixed_requests(model, per_client, budget, i):
            t0 = time.monotonic()
            r = c.call(req)
            with lock:
                if r is None:
                    lost[0] += 1
                else:
                    lat.append(time.monotonic() - t0)
                    resps.append(r)

    threads = [threading.Thread(target=work, args=(i, c)) for i, c in enumerate(callers)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for c in callers:
        c.close()
    return np.array(lat), resps, lost[0]


SECTIONS = {
    "load": section_load,
    "budget": section_budget,
    "budget_nofsync": section_budget_nofsync,
    "mixed": section_mixed,
    "burst": section_burst,
    "faults": section_faults,
    "inputs": section_inputs,
}


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("sections", nargs="*", help=f"some of {list(SECTIONS)} (default: all)")
    ap.add_argument(
        "--per-client", type=int, default=50, help="requests per client of ``mixed`` (50)"
    )
    args = ap.parse_args()
    if args.per_client < 1:
        ap.error(f"--per-client {args.per_client}: at least 1")
    SECTIONS["mixed"] = lambda r, t, m: section_mixed(r, t, m, per_client=args.per_client)
    bad = [x for x in args.sections if x not in SECTIONS]
    if bad:
        ap.error(f"unknown sections {bad}; choose from {list(SECTIONS)}")
    args.sections = args.sections or list(SECTIONS)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import domain_coordinator

    with domain_coordinator.domain_id() as domain:
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        import rclpy

        from loadopt_ros.model_parameters import model_from_parameters
        from loadopt_ros.robots import load_parameters

        rclpy.init()
        model = model_from_parameters(load_parameters("yumi_right"))
        print(f"machine: {machine()}")
        with tempfile.TemporaryDirectory(prefix="loadopt-reliability-") as tmp:
            for name in args.sections:
                SECTIONS[name](rclpy, Path(tmp), model)
        print(f"\nafter: {machine()}")
        rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
