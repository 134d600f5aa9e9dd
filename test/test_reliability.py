"""The attack of docs/reliability.md, reproduced over loopback DDS and shown fixed: every
numbered failure it found (except #3, the full-disk log, which is the log writer's), with the
node in its own process.

Heavier tests are marked ``slow`` (still run by ``make test``, as CI does)."""

import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile

from conftest import REPO, NodeProcess
from loadopt_interfaces.srv import ComputeBestConfiguration as Srv
from loadopt_ros.ros.requests import request_message
from loadopt_ros.model_parameters import model_from_parameters
from loadopt_ros.robots import load_parameters

YUMI = str(REPO / "config" / "yumi_right.yaml")
GANTRY = str(REPO / "config" / "gantry.yaml")
S = Srv.Response


def yumi():
    return model_from_parameters(load_parameters("yumi_right"))


def request_for(model, frac=0.4, budget=0.0, **kw):
    q0 = model.lower + frac * (model.upper - model.lower)
    q0 = np.where(np.isfinite(q0), q0, 0.3)
    pos, quat = model.tcp_pose(q0)
    req = request_message(pos, quat, (5.0, 0, 0, 0, 0, 0), initial=(model.joint_names, q0))
    req.time_budget = float(budget)
    for k, v in kw.items():
        setattr(req, k, v)
    return req


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise AssertionError("no VmRSS")


def chain_urdf(n: int) -> str:
    """A serial chain of ``n`` revolute joints (independent of the shipped models)."""
    links = ['<link name="l0"/>']
    joints = []
    for i in range(1, n + 1):
        links.append(
            f'<link name="l{i}"><inertial><mass value="1"/><origin xyz="0 0 0.05"/>'
            f'<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
            "</link>"
        )
        joints.append(
            f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
            f'<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>'
            f'<limit lower="-2" upper="2" effort="100" velocity="1"/></joint>'
        )
    return '<robot name="chain">' + "".join(links + joints) + "</robot>"


class Caller:
    """A client with its own node and executor (one per thread); response queue depth 1000 so
    that a burst of answers is not dropped on the client's side either."""

    def __init__(self, ros, srv_name: str, tag: str):
        self.node = ros.create_node(f"rel_caller_{tag}_{os.getpid()}")
        self.client = self.node.create_client(Srv, srv_name, qos_profile=QoSProfile(depth=1000))
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)
        assert self.client.wait_for_service(timeout_sec=20)
        time.sleep(1.0)  # the node discovers our response reader
        self.resent = 0

    def call(self, req, timeout=30.0, resend_after=10.0):
        """The answer, or None. Like conftest's NodeHandle.call, a request is sent once more if
        no answer came within ``resend_after`` s (Fast DDS can drop a response while the node has
        not yet discovered this client's response reader); ``resent`` counts it."""
        fut = self.client.call_async(req)
        self.ex.spin_until_future_complete(fut, timeout_sec=min(timeout, resend_after))
        if not fut.done() and timeout > resend_after:
            self.resent += 1
            print("no answer within 10 s: sent once more")
            self.client.remove_pending_request(fut)
            fut = self.client.call_async(req)
            self.ex.spin_until_future_complete(fut, timeout_sec=timeout - resend_after)
        return fut.result() if fut.done() else None

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()


# ---------------------------------------------------------------------------- #1 log_dir race
@pytest.mark.slow
def test_1_log_dir_race_three_clients_for_ten_seconds(start_node, ros, tmp_path):
    node = start_node("--params-file", YUMI)
    model = yumi()
    dirs = [tmp_path / "a", tmp_path / "b"]
    # the first switch before the first request: a client that is ready before the switcher's
    # first answer would otherwise log into the node's start-up folder (the old flake:
    # 38 records in a/ and b/ for 41 answers, 3 of them, one per client, in node.tmp/log)
    assert node.set_parameters([Parameter("log_dir", value=str(dirs[1]))])[0].successful
    stop = threading.Event()
    answers, lost = [], []

    def client(i):
        c = Caller(ros, node.srv_name, f"race{i}")
        while not stop.is_set():
            r = c.call(request_for(model, 0.3 + 0.05 * i, budget=1.0))
            (answers if r is not None else lost).append(r)
        c.close()

    threads = [threading.Thread(target=client, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    switches, t_end = 0, time.monotonic() + 10.0
    while time.monotonic() < t_end:
        node.set_parameters([Parameter("log_dir", value=str(dirs[switches % 2]))])
        switches += 1
        time.sleep(0.02)
    stop.set()
    for t in threads:
        t.join(60)
    print(f"log_dir race: {switches} switches, {len(answers)} answers, {len(lost)} lost")
    assert node.proc.alive(), node.proc.output()
    assert not lost
    assert "Traceback" not in node.proc.output() and "AttributeError" not in node.proc.output()
    # on a loaded machine (load average 40 seen) some budgets run out in the queue: those are
    # answered BUSY and not logged (nothing was solved); every solved one must be logged
    busy = [r for r in answers if r.status == Srv.Response.STATUS_BUSY]
    assert all("spent waiting" in r.message for r in busy), [r.message for r in busy][:3]
    answers = [r for r in answers if r.status != Srv.Response.STATUS_BUSY]
    assert len(answers) >= 3, (len(answers), len(busy))  # 9-12 answers at load average 30
    assert all(r.success for r in answers), [r.message for r in answers if not r.success][:3]
    # budget 1 s; the node's measured overshoot under load: docs/reliability.md (N10)
    assert all(r.queue_wait + r.solve_time < 1.5 for r in answers)
    logged = sum(r.logged for r in answers)
    assert logged == len(answers), [r.log_message for r in answers if not r.logged][:3]
    from loadopt_ros.solve_log import read_solve_log

    # read while the node runs (live files without a summary): every committed solve is there
    files = sorted(dirs[0].glob("*.mcap")) + sorted(dirs[1].glob("*.mcap"))
    solves = sum(len(read_solve_log(f).solves) for f in files)
    assert solves == len(answers), (solves, len(answers))
    assert not read_solve_log(node.tmp / "log").solves  # none before the first switch


# ---------------------------------------------------------------------------- #2 burst
@pytest.mark.slow
def test_2_burst_of_100_all_answered_or_refused_busy(start_node, ros):
    node = start_node("--params-file", GANTRY, "-p", "max_queue:=10")
    model = model_from_parameters(load_parameters("gantry"))
    c = Caller(ros, node.srv_name, "burst")
    futures = [c.client.call_async(request_for(model, budget=0.2)) for _ in range(100)]
    deadline = time.monotonic() + 60
    while not all(f.done() for f in futures) and time.monotonic() < deadline:
        c.ex.spin_once(timeout_sec=0.1)
    results = [f.result() for f in futures if f.done()]
    c.close()
    busy = [r for r in results if r.status == S.STATUS_BUSY]
    solved = [r for r in results if r.success]
    print(f"burst 100: {len(results)} answered, {len(solved)} solved, {len(busy)} BUSY")
    assert len(results) == 100
    assert len(solved) + len(busy) == 100
    assert busy and solved  # the queue bound is reached and said so
    full = [r for r in busy if "max_queue 10" in r.message and "busy" in r.message]
    spent = [r for r in busy if "spent waiting" in r.message]  # budget gone in the queue
    assert full and len(full) + len(spent) == len(busy), [r.message for r in busy[:3]]


# ---------------------------------------------------------------------------- #4 large URDF
def test_4_large_urdf_refused_fast_without_memory(start_node):
    node = start_node("--params-file", YUMI)
    assert node.set_parameters([Parameter("time_budget", value=1.0)])[0].successful  # warm-up
    before = rss_mb(node.proc.proc.pid)
    t0 = time.monotonic()
    res = node.set_parameters([Parameter("robot_description", value=chain_urdf(2000))])[0]
    dt = time.monotonic() - t0
    after = rss_mb(node.proc.proc.pid)
    print(f"2000-joint URDF: refused in {dt:.3f} s, RSS {before:.0f} -> {after:.0f} MB")
    assert not res.successful and "max_joints 64" in res.reason, res.reason
    assert dt < 1.0 and after - before < 50.0
    assert node.call(request_for(yumi())).success  # the old model keeps serving
    res = node.set_parameters([Parameter("robot_description", value=chain_urdf(6))])[0]
    assert not res.successful and "tcp_frame" in res.reason  # within the limit: built


def test_4_urdf_size_limit_and_entities(start_node):
    node = start_node("--params-file", YUMI, "-p", "max_urdf_bytes:=100000")
    big = chain_urdf(6).replace("</robot>", "<!--" + "x" * 200000 + "--></robot>")
    res = node.set_parameters([Parameter("robot_description", value=big)])[0]
    assert not res.successful and "max_urdf_bytes 100000" in res.reason
    bomb = '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaa">]><robot name="r">&a;</robot>'
    res = node.set_parameters([Parameter("robot_description", value=bomb)])[0]
    assert not res.successful and "entities" in res.reason
    ro = node.set_parameters([Parameter("max_joints", value=100000)])[0]
    assert not ro.successful  # limits are read-only: a peer cannot raise them


# ---------------------------------------------------------------------------- #5 paths
def test_5_description_is_xml_only_and_robot_model_reads_regular_files_only(start_node, tmp_path):
    node = start_node("--params-file", YUMI)
    urdf = REPO / "robots" / "gantry.urdf"
    res = node.set_parameters([Parameter("robot_description", value=str(urdf))])[0]
    assert not res.successful and "not URDF XML" in res.reason
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    huge = tmp_path / "huge.urdf"
    with open(huge, "wb") as f:
        f.truncate(2**30)  # 1 GiB, sparse
    reasons = []
    for path in ("/no/such/file.urdf", "/proc/kmsg", str(fifo), str(tmp_path), str(huge)):
        t0 = time.monotonic()
        r = node.set_parameters([Parameter("robot_model", value=path)])[0]
        assert not r.successful and time.monotonic() - t0 < 2.0, path
        reasons.append(r.reason.replace(repr(path), "PATH"))
    assert len(set(reasons)) == 1, reasons  # one text: nothing learned about which files exist
    assert "readable regular URDF file" in reasons[0]
    assert node.call(request_for(yumi())).success


# ---------------------------------------------------------------------------- #6 all-free mask
def test_6_all_free_mask_is_invalid_input(start_node):
    node = start_node("--params-file", YUMI)
    r = node.call(request_for(yumi(), fixed_axes=[False] * 6))
    assert r.status == S.STATUS_INVALID_INPUT and "fixed_axes holds no component" in r.message


def test_6_all_free_mask_in_a_task_file_is_a_clear_cli_error(tmp_path):
    src = (REPO / "examples" / "yumi_push.yaml").read_text()
    import yaml

    doc = yaml.safe_load(src)
    doc["fixed_axes"] = [0] * 6
    path = tmp_path / "free.yaml"
    path.write_text(yaml.safe_dump(doc))
    out = subprocess.run(["loadopt", "solve", str(path)], capture_output=True, text=True)
    assert out.returncode not in (0, 3), out
    assert "fixed_axes holds no component" in out.stdout + out.stderr
    assert "Traceback" not in out.stderr


# ---------------------------------------------------------------------------- #7 duplicates
def test_7_duplicate_names_are_errors(start_node):
    node = start_node("--params-file", YUMI)
    model = yumi()
    req = request_for(model)
    req.initial.name = list(req.initial.name) + [model.joint_names[0]]
    req.initial.position = list(req.initial.position) + [0.0]
    r = node.call(req)
    assert r.status == S.STATUS_INVALID_INPUT and "more than once" in r.message, r.message
    req = request_for(
        model, joint_weight_names=[model.joint_names[0]] * 2, joint_weights=[1.0, 2.0]
    )
    r = node.call(req)
    assert r.status == S.STATUS_INVALID_INPUT and "more than once" in r.message, r.message
    names = ["gripper_r_joint", "gripper_r_joint"]
    res = node.set_parameters(
        [
            Parameter("locked_joints.names", value=names),
            Parameter("locked_joints.positions", value=[0.0, 0.01]),
        ],
        atomically=True,
    )[0]
    assert not res.successful and "duplicates" in res.reason


# ---------------------------------------------------------------------------- #8 #10 #11 poison
POISON = {
    "log_dir_in_proc": ("log_dir", "/proc/forbidden", "log_dir '/proc/forbidden'"),
    "log_dir_is_a_file": ("log_dir", str(REPO / "README.md"), "not a folder"),
    "payload_1e308": ("payload_mass", 1e308, "payload_mass"),
    "zeta1_no_range": ("zeta1", 10.0, "leaves no position range"),
    "zeta1_negative": ("zeta1", -1.0, "zeta1"),
    "time_budget_string": ("time_budget", "fast", "time_budget"),
}


@pytest.fixture(scope="module")
def poison_node(start_node):
    return start_node("--params-file", YUMI)


@pytest.mark.parametrize("case", sorted(POISON))
def test_8_10_11_poisonous_parameters_rejected_when_set(poison_node, case):
    name, value, text = POISON[case]
    res = poison_node.set_parameters([Parameter(name, value=value)])[0]
    assert not res.successful and text in res.reason, res.reason
    r = poison_node.call(request_for(yumi()))
    assert r.success and np.isfinite(r.cost) and r.logged, (r.message, r.log_message)


def test_10_loads_checked_at_several_configurations():
    """Independent of the node: a 10 kg payload gives
    finite loads, while 1e308 kg (outside the descriptor's range, built directly) does not."""
    from loadopt_ros.exceptions import LoadoptError
    from loadopt_ros.model import RobotModel
    from loadopt_ros.model_checks import check_finite_loads

    from loadopt_ros.robots import model_info

    info = model_info("yumi_right")
    urdf = str(info.urdf_path)
    kw = dict(
        tcp_frame=info.tcp_frame, base_frame=info.base_frame, locked_joints=info.locked_joints
    )
    check_finite_loads(RobotModel.from_urdf(urdf, payload_mass=10.0, **kw))
    with pytest.raises(LoadoptError, match="not finite"):
        check_finite_loads(RobotModel.from_urdf(urdf, payload_mass=1e308, **kw))


# ---------------------------------------------------------------------------- #9 log changes
def test_9_three_log_changes_in_one_second_keep_logging(start_node, tmp_path):
    node = start_node("--params-file", YUMI, "-p", f"log_dir:={tmp_path / 'x'}")
    results = []
    for i in range(3):
        results += node.set_parameters([Parameter("log_max_file_mb", value=50.0 + i)])
    r = node.call(request_for(yumi()))
    assert r.logged, (r.log_message, [x.reason for x in results])
    for x in results:  # accepted, or rejected with the reason while the old log stays open
        assert x.successful or "previous log stays open" in x.reason, x.reason


# ---------------------------------------------------------------------------- #12 signals
@pytest.mark.slow
def test_12_sigint_after_200_solves_exits_0_within_5_s_ten_times(ros, tmp_path):
    model = model_from_parameters(load_parameters("gantry"))
    req = request_for(model, budget=0.05)
    times, resent_total = [], 0
    for run in range(10):
        sig = signal.SIGTERM if run == 9 else signal.SIGINT
        ns = f"sig{run}"
        proc = NodeProcess(
            [
                "--params-file",
                GANTRY,
                "-p",
                f"log_dir:={tmp_path / 'log'}",
                "-p",
                "log_fsync:=false",
            ]
            + ["-r", f"__ns:=/{ns}"],
            tmp_path / f"node{run}.log",
        )
        c = Caller(ros, f"/{ns}/loadopt_node/compute_best_configuration", f"sig{run}")
        answered = sum(c.call(req) is not None for _ in range(200))
        resent = c.resent
        resent_total += resent
        c.close()
        t0 = time.monotonic()
        proc.proc.send_signal(sig)
        try:
            code = proc.proc.wait(5.0)
        except subprocess.TimeoutExpired:
            code = None
        times.append(time.monotonic() - t0)
        out = proc.output()
        proc.stop()
        assert answered == 200 and resent <= 1, (answered, resent)
        assert code == 0, f"run {run}: exit {code} after {times[-1]:.2f} s\n{out}"
        assert "Traceback" not in out and "RCLError" not in out, out
    print(f"exit after SIGINT/SIGTERM: max {max(times):.2f} s over 10 runs of 200 solves")
    from loadopt_ros.solve_log import read_solve_log

    files = sorted((tmp_path / "log").glob("*.mcap"))
    # every log closed readable; a resent request (a dropped response) is solved twice
    assert sum(len(read_solve_log(f).solves) for f in files) == 2000 + resent_total


# ---------------------------------------------------------------------------- #13 bounds
def test_13_oversized_requests_are_refused_and_bounded_in_log_and_message(start_node):
    node = start_node("--params-file", YUMI)
    model = yumi()
    logs = lambda: sum(f.stat().st_size for f in (node.tmp / "log").glob("*.mcap"))  # noqa: E731
    before = logs()
    r = node.call(request_for(model, joint_weights=[1.0] * 10**6))
    assert r.status == S.STATUS_INVALID_INPUT and "at most 256" in r.message, r.message[:200]
    r2 = node.call(request_for(model, objective="x" * 700000))
    assert r2.status == S.STATUS_INVALID_INPUT and len(r2.message) < 500, len(r2.message)
    r3 = node.call(request_for(model, objective="y" * 200))  # within the limit, echoed cut
    assert r3.status == S.STATUS_INVALID_INPUT and len(r3.message) < 500
    assert "…(" in r3.message  # the echo is cut and says so
    grown = logs() - before
    print(f"log growth for 3 oversized requests: {grown} bytes")
    assert r.logged and grown < 100000


# ---------------------------------------------------------------------------- #14 budget
@pytest.mark.slow
def test_14_budget_counts_from_arrival(start_node, ros):
    node = start_node("--params-file", "config/yumi.yaml", "-p", "search_mode:=reference")
    model = model_from_parameters(load_parameters("yumi"))
    # rotation free, rms, reference search: ~2.9 s of a 3 s budget on the test machine
    long_req = request_for(model, budget=3.0, fixed_axes=[True, True, True, False, False, False])
    long_req.objective = "rms"
    c1, c2 = Caller(ros, node.srv_name, "long"), Caller(ros, node.srv_name, "short")
    f_long = c1.client.call_async(long_req)
    time.sleep(0.2)
    t0 = time.monotonic()
    r_short = c2.call(request_for(model, budget=0.2), timeout=30)
    latency = time.monotonic() - t0
    c1.ex.spin_until_future_complete(f_long, timeout_sec=30)
    c1.close()
    c2.close()
    r_long = f_long.result()
    print(
        f"0.2 s request behind a {r_long.solve_time:.2f} s solve: answered after {latency:.3f} s: "
        f"{r_short.message}"
    )
    assert r_short.status == S.STATUS_BUSY and "spent waiting" in r_short.message
    # answered when its budget ran out, not when the long solve ended (before: 1.4 s after it
    # was sent); what bounds it (the GIL shared with the running solve, DDS): docs/reliability.md
    assert 0.15 < r_short.queue_wait < 0.4  # the node's account: the budget, then the answer
    # seen from the client: answered before the long solve ended (sent 0.2 s after it)
    assert latency + 0.2 < r_long.solve_time and latency < 2.0, (r_long.solve_time, latency)
    assert r_long.solve_time <= 3.0 + 0.3, r_long.solve_time


def test_log_messages_are_not_doubled(start_node, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the log folder should be")
    node = start_node("--params-file", YUMI, "-p", f"log_dir:={blocker / 'log'}")
    r = node.call(request_for(yumi()))
    assert r.success and not r.logged and "solve log off" in r.log_message
    out = node.proc.output()
    assert "solve log off" in out and "solve log off: solve log off" not in out, out
    assert "solve log off: solve log off" not in r.log_message


def test_13_log_folder_total_size_is_capped(start_node):
    node = start_node(
        "--params-file", YUMI, "-p", "log_max_file_mb:=0.02", "-p", "log_max_total_mb:=0.06"
    )
    model = yumi()
    for i in range(40):
        assert node.call(request_for(model, 0.3 + 0.01 * i, budget=0.2)).logged
    files = list((node.tmp / "log").glob("*.mcap"))
    total = sum(f.stat().st_size for f in files)
    print(f"log folder: {len(files)} files, {total} bytes (cap 0.06 MiB, files 0.02 MiB)")
    assert total <= 0.06 * 2**20 + 0.05 * 2**20, total  # the cap, plus the file being written
    assert not [f for f in files if f.name.endswith("_0.mcap")]  # rotated, the oldest removed
