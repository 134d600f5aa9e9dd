"""The MCAP solve log: round trip through both readers, rosbag2 layout, rotation, durability under
SIGKILL, failures that switch logging off without raising, concurrent writers.

Two independent readers check every file: the project's own (``read_solve_log``: mcap +
mcap_ros2) and the ``rosbags`` library (``AnyReader``). rclpy's own deserialiser checks that the
CDR bytes are what ROS itself reads (what ``ros2 bag play`` would publish).
"""

import errno
import os
import signal
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import pytest
from mcap.records import Channel, Header, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.highlevel import AnyReader
from rosbags.typesys.msg import normalize_msgtype

from loadopt_interfaces.srv import ComputeBestConfiguration
from sensor_msgs.msg import JointState

from loadopt_ros import solve_log
from loadopt_ros.solve_log.definitions import STRING_TYPE
from loadopt_ros.solve_log import (
    MODEL_RECORD_TYPE,
    SERVICE_EVENT_TYPE,
    SOLVE_RECORD_TYPE,
    SolveLog,
    complete_definition,
    read_solve_log,
)

REPO = Path(__file__).resolve().parent.parent


def make_request(i=0):
    req = ComputeBestConfiguration.Request()
    req.tcp_pose.header.frame_id = "base_link"
    req.tcp_pose.pose.position.x = 0.4 + 1e-3 * i
    req.tcp_pose.pose.orientation.w = 1.0
    req.fixed_axes = [True, True, True, False, False, True]
    req.axis_tolerance = [0.0, 0.0, 0.0, 0.2, 0.2, 0.0]
    req.wrench.wrench.force.z = -20.0
    req.joint_weight_names = ["j1", "j2"]
    req.joint_weights = [1.0, 0.5]
    req.objective = "max"
    req.initial = JointState(name=["j1", "j2"], position=[0.1, -0.2])
    req.time_budget = 0.25
    return req


def make_response(i=0):
    res = ComputeBestConfiguration.Response()
    res.success = True
    res.status = 0
    res.message = f"solve {i}"
    res.configuration = JointState(
        name=["j1", "j2"], position=[0.1 + i / 3.0, 2.0 / 3.0], effort=[12.5, -3.25]
    )
    res.cost = 0.1234567890123456789 + i
    res.initial_cost = 0.9
    res.utilization = [0.3, 0.7]
    res.solve_time = 0.0421
    return res


TASK = {
    "robot": {"urdf": "robots/yumi_right.urdf"},
    "pose": {"position": [0.4, 0.1, 0.3], "orientation": [0.0, 0.0, 0.0, 1.0]},
    "fixed_axes": [1, 1, 1, 0, 0, 1],
    "wrench": [0.0, 0.0, -20.0, 0.0, 0.0, 0.0],
    "q_init": [0.1, 1.0 / 3.0],
}
PARAMS = {
    "robot_model": "yumi_right",
    "zeta1": 0.05,
    "default_joint_weights": [1.0, 0.5],
    "gravity": True,
    "locked_joints.names": [],
}


def log_solves(log, n, model_id="m0", offset=0):
    for i in range(offset, offset + n):
        ok = log.log_solve(
            make_request(i),
            make_response(i),
            (["j1", "j2"], [0.1, 1.0 / 3.0]),
            "request.initial",
            dict(TASK, index=i),
            {"evaluations": 100 + i, "solve_time": 0.0421, "status": 0, "time_budget": 0.25},
            model_id,
        )
        assert ok, log.message


def rosbags_messages(path):
    """(topic, msgtype, deserialised message) of every message, read by rosbags."""
    out = []
    with AnyReader([Path(path)]) as reader:
        for con, _t, raw in reader.messages():
            # rosbags keys service types as pkg/srv/msg/Name; normalize_msgtype maps the channel's
            # pkg/srv/Name to that key (message types are unchanged by it).
            out.append(
                (con.topic, con.msgtype, reader.deserialize(raw, normalize_msgtype(con.msgtype)))
            )
    return out


def test_round_trip_both_readers(tmp_path):
    log = SolveLog(tmp_path, node_name="loadopt_node")
    assert log.ok and log.status == "ok", log.message
    assert log.path.parent == tmp_path and log.path.name.startswith("loadopt_")
    assert log.log_model("m0", "<robot name='r'/>", PARAMS)
    log_solves(log, 3)

    for closed in (False, True):  # before close (provisional end) and after (full summary)
        if closed:
            log.close()
            assert log.status == "closed"
        contents = read_solve_log(log.path)
        assert contents.complete and not contents.problems
        assert list(contents.models) == ["m0"]
        model = contents.models["m0"]
        assert model.urdf == "<robot name='r'/>" and model.parameters == PARAMS
        assert model.node_name == "/loadopt_node"
        assert [s.sequence_number for s in contents.solves] == [1, 2, 3]
        s = contents.solves[2]
        assert s.model_id == "m0" and s.start_source == "request.initial"
        assert s.start_names == ["j1", "j2"] and s.start_positions == [0.1, 1.0 / 3.0]
        assert s.task == dict(TASK, index=2)  # floats exact through the YAML text
        assert s.evaluations == 102 and s.time_budget == 0.25 and s.status == 0 and s.success
        assert s.stats["evaluations"] == 102
        assert s.request.objective == "max" and list(s.request.fixed_axes) == [
            True,
            True,
            True,
            False,
            False,
            True,
        ]
        assert (
            s.request.initial.name == ["j1", "j2"]
            and s.request.tcp_pose.header.frame_id == "base_link"
        )
        assert s.response.cost == 0.1234567890123456789 + 2
        assert list(s.response.configuration.position) == [0.1 + 2 / 3.0, 2.0 / 3.0]
        assert list(s.response.configuration.effort) == [12.5, -3.25]

        msgs = rosbags_messages(log.path)
        assert len(msgs) == 2 + 3 * 3  # the model, its /robot_description, 3 solves
        by_type = {}
        for topic, msgtype, msg in msgs:
            by_type.setdefault(msgtype, []).append((topic, msg))
        assert [t for t, _ in by_type[MODEL_RECORD_TYPE]] == ["/loadopt_node/solve_log/model"]
        assert by_type[MODEL_RECORD_TYPE][0][1].urdf == "<robot name='r'/>"
        assert [(t, m.data) for t, m in by_type[STRING_TYPE]] == [
            ("/robot_description", "<robot name='r'/>")
        ]  # and no /tf: that URDF has no link
        events = [m for _, m in by_type[SERVICE_EVENT_TYPE]]
        assert {t for t, _ in by_type[SERVICE_EVENT_TYPE]} == {
            "/loadopt_node/compute_best_configuration/_service_event"
        }
        assert [
            (e.info.event_type, e.info.sequence_number, len(e.request), len(e.response))
            for e in events
        ] == [(1, 1, 1, 0), (2, 1, 0, 1), (1, 2, 1, 0), (2, 2, 0, 1), (1, 3, 1, 0), (2, 3, 0, 1)]
        assert events[4].request[0].joint_weights.tolist() == [1.0, 0.5]
        assert events[5].response[0].cost == 0.1234567890123456789 + 2
        solves = [m for _, m in by_type[SOLVE_RECORD_TYPE]]
        assert [m.evaluations for m in solves] == [100, 101, 102]
        assert solves[1].start.name == ["j1", "j2"] and solves[1].start_source == "request.initial"


def test_rosbag2_layout_and_ros_deserialisation(tmp_path):
    """Profile ros2, ros2msg schemas with complete definitions, CDR, one channel per record kind;
    rclpy deserialises the bytes to the generated classes (what ros2 bag play publishes)."""
    from rclpy.serialization import deserialize_message
    from loadopt_interfaces.msg import ModelRecord, SolveRecord
    from std_msgs.msg import String

    with SolveLog(tmp_path) as log:
        log.log_model("m0", "<robot/>", PARAMS)
        log_solves(log, 2)
    records = list(StreamReader(open(log.path, "rb")).records)
    header = next(r for r in records if isinstance(r, Header))
    assert header.profile == "ros2"
    schemas = {r.id: r for r in records if isinstance(r, Schema)}
    channels = {r.id: r for r in records if isinstance(r, Channel)}
    assert {s.encoding for s in schemas.values()} == {"ros2msg"}
    assert sorted({s.name for s in schemas.values()}) == sorted(
        [MODEL_RECORD_TYPE, SERVICE_EVENT_TYPE, SOLVE_RECORD_TYPE, STRING_TYPE]
    )
    assert {c.message_encoding for c in channels.values()} == {"cdr"}
    topics = {c.topic: schemas[c.schema_id].name for c in channels.values()}
    assert len(topics) == 4 and len(set(topics.values())) == 4
    for c in channels.values():
        assert "reliability: reliable" in c.metadata["offered_qos_profiles"]
    event_text = next(s.data.decode() for s in schemas.values() if s.name == SERVICE_EVENT_TYPE)
    for dep in (  # named as the fields spell them (rosbag2's rule)
        "service_msgs/ServiceEventInfo",
        "loadopt_interfaces/srv/ComputeBestConfiguration_Request",
        "loadopt_interfaces/srv/ComputeBestConfiguration_Response",
        "geometry_msgs/PoseStamped",
        "geometry_msgs/WrenchStamped",
        "sensor_msgs/JointState",
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Vector3",
    ):
        assert event_text.count(f"\nMSG: {dep}\n") == 1, dep
    cls = {
        MODEL_RECORD_TYPE: ModelRecord,
        SOLVE_RECORD_TYPE: SolveRecord,
        SERVICE_EVENT_TYPE: ComputeBestConfiguration.Event,
        STRING_TYPE: String,
    }
    decoded = [
        deserialize_message(m.data, cls[schemas[channels[m.channel_id].schema_id].name])
        for m in records
        if isinstance(m, Message)
    ]
    assert len(decoded) == 2 + 2 * 3
    assert decoded[1].data == "<robot/>"  # /robot_description after the model record
    req_event = decoded[5]  # model, URDF, (request, response, record) of solve 1, then solve 2
    assert req_event.info.event_type == 1 and req_event.request[0].objective == "max"
    assert list(req_event.request[0].axis_tolerance) == [0.0, 0.0, 0.0, 0.2, 0.2, 0.0]
    assert decoded[6].response[0].configuration.name == ["j1", "j2"]
    # the task text is JSON (a YAML subset), decoded here with rclpy's own types and json
    import json

    assert json.loads(decoded[7].task)["robot"] == {"urdf": "robots/yumi_right.urdf"}
    assert decoded[7].evaluations == 101


def test_complete_definition_matches_installed_types():
    text = complete_definition(SOLVE_RECORD_TYPE)
    assert text.startswith("# Solve log")
    for dep in ("sensor_msgs/JointState", "std_msgs/Header", "builtin_interfaces/Time"):
        assert text.count(f"\nMSG: {dep}\n") == 1
    assert (
        "================================================================================\nMSG: "
        in text
    )
    with pytest.raises(FileNotFoundError):
        complete_definition("no_such_pkg/msg/Nothing")


def test_rotation_by_size(tmp_path):
    log = SolveLog(tmp_path, max_file_bytes=6000)
    log.log_model("m0", "<robot>" + "x" * 3000 + "</robot>", PARAMS)
    log_solves(log, 12)
    log.close()
    files = solve_log.log_files([tmp_path])
    assert len(files) >= 3 and files == log.paths
    assert [f.name.rsplit("_", 1)[1] for f in files] == [f"{i}.mcap" for i in range(len(files))]
    total = 0
    for f in files:
        contents = read_solve_log(f)
        assert contents.complete and "m0" in contents.models  # every file stands alone
        assert all(s.model_id in contents.models for s in contents.solves)
        n = len(contents.solves)
        assert n >= 1
        assert sum(1 for _, t, _ in rosbags_messages(f) if t == SOLVE_RECORD_TYPE) == n
        total += n
    assert total == 12
    assert [s.sequence_number for s in read_solve_log(tmp_path).solves] == list(range(1, 13))


CHILD = textwrap.dedent("""
    import sys, time
    sys.path[:0] = [{test_dir!r}]
    from test_solve_log import SolveLog, log_solves
    log = SolveLog(sys.argv[1], node_name="loadopt_node")
    log.log_model("m0", "<robot/>" * 500, {{"robot_model": "x"}})
    n = int(sys.argv[2])
    i = 0
    while n < 0 or i < n:
        log_solves(log, 1, offset=i)
        i += 1
        print(i, flush=True)
    print("done", flush=True)
    time.sleep(60)
""")


def _child(tmp_path, n):
    script = tmp_path / "child.py"
    script.write_text(CHILD.format(test_dir=str(Path(__file__).parent)))
    return subprocess.Popen(
        [sys.executable, str(script), str(tmp_path / "log"), str(n)],
        stdout=subprocess.PIPE,
        text=True,
    )


def _count_both(path):
    own = read_solve_log(path)
    theirs = sum(1 for _, t, _ in rosbags_messages(path) if t == SOLVE_RECORD_TYPE)
    return own, theirs


def test_sigkill_after_solves_loses_nothing(tmp_path):
    proc = _child(tmp_path, 25)
    try:
        lines = [proc.stdout.readline().strip() for _ in range(26)]
        assert lines[-1] == "done"
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        proc.kill()
    (path,) = (tmp_path / "log").glob("*.mcap")
    own, theirs = _count_both(path)
    assert len(own.solves) == 25 and theirs == 25
    assert own.complete  # the provisional end: a valid MCAP without summary
    assert [s.sequence_number for s in own.solves] == list(range(1, 26))


def test_sigkill_during_a_run(tmp_path):
    """Killed while solves are being written: every solve whose log_solve had returned (printed)
    is read back by both readers; at most the one in flight is missing."""
    proc = _child(tmp_path, -1)
    try:
        reported = 0
        while reported < 40:
            reported = int(proc.stdout.readline())
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        proc.kill()
    (path,) = (tmp_path / "log").glob("*.mcap")
    own, theirs = _count_both(path)
    assert reported <= len(own.solves) <= reported + 2
    assert theirs == len(own.solves)


def test_truncated_file_own_reader_keeps_the_prefix(tmp_path):
    with SolveLog(tmp_path) as log:
        log.log_model("m0", "<robot/>", PARAMS)
        log_solves(log, 5)
    data = log.path.read_bytes()
    counts = []
    for cut in range(200, len(data), max(1, len(data) // 37)):
        cut_path = tmp_path / "cut.mcap"
        cut_path.write_bytes(data[:cut])
        contents = read_solve_log(cut_path)  # never raises
        assert not contents.complete and contents.problems
        counts.append(len(contents.solves))
    assert counts == sorted(counts) and counts[0] == 0 and counts[-1] == 5


def test_unwritable_log_dir_switches_logging_off(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    log = SolveLog(blocker / "loadopt")  # a path below a regular file can never be created
    assert not log.ok and log.status == "failed"
    assert "cannot open the solve log" in log.message and str(blocker) in log.message
    assert log.path is None
    assert log.log_model("m0", "<robot/>", PARAMS) is False
    assert (
        log.log_solve(make_request(), make_response(), None, "ik seeds", TASK, {}, "m0") is False
    )
    log.close()  # no exception either


def test_disk_full_switches_logging_off_and_keeps_the_file(tmp_path, monkeypatch):
    log = SolveLog(tmp_path)
    log.log_model("m0", "<robot/>", PARAMS)
    log_solves(log, 2)

    def full(fd, data, offset):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(solve_log.files, "_pwrite", full)
    assert (
        log.log_solve(make_request(), make_response(), None, "ik seeds", TASK, {}, "m0") is False
    )
    assert not log.ok and "No space left on device" in log.message
    assert (
        log.log_solve(make_request(), make_response(), None, "ik seeds", TASK, {}, "m0") is False
    )
    log.close()
    own, theirs = _count_both(log.path)  # the two solves before the failure are intact
    assert len(own.solves) == 2 and theirs == 2


def test_disabled_and_bad_record(tmp_path):
    off = SolveLog(tmp_path / "off", enabled=False)
    assert off.status == "disabled" and not off.ok and "disabled" in off.message
    assert not (tmp_path / "off").exists()
    assert off.log_solve(make_request(), make_response()) is False

    log = SolveLog(tmp_path / "on")
    # A task that YAML cannot represent loses this solve only; logging stays on.
    assert (
        log.log_solve(
            make_request(), make_response(), None, "ik seeds", {"bad": object()}, {}, "m0"
        )
        is False
    )
    assert log.ok and "solve not logged" in log.message
    assert log.log_solve(make_request(), make_response(), None, "ik seeds", None, {}, "m0") is True
    log.close()
    (s,) = read_solve_log(log.path).solves
    assert s.task is None and s.start_names == [] and s.start_source == "ik seeds"


def test_concurrent_writers(tmp_path):
    log = SolveLog(tmp_path, max_file_bytes=40_000)
    log.log_model("m0", "<robot/>", PARAMS)
    errors = []

    def worker(k):
        try:
            log_solves(log, 15, offset=100 * k)
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    log.close()
    assert not errors
    contents = read_solve_log(tmp_path)
    assert sorted(s.sequence_number for s in contents.solves) == list(range(1, 61))
    assert sorted(s.task["index"] for s in contents.solves) == sorted(
        100 * k + i for k in range(4) for i in range(15)
    )
    for s in contents.solves:  # request, response and record of one call stay together
        assert s.request.tcp_pose.pose.position.x == pytest.approx(
            0.4 + 1e-3 * s.task["index"], abs=0
        )
        assert s.response.message == f"solve {s.task['index']}"
    assert (
        sum(sum(1 for _, t, _ in rosbags_messages(f) if t == SOLVE_RECORD_TYPE) for f in log.paths)
        == 60
    )


def test_default_log_dir(monkeypatch, tmp_path):
    monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "rl"))
    assert solve_log.default_log_dir() == tmp_path / "rl" / "loadopt"
    monkeypatch.delenv("ROS_LOG_DIR")
    monkeypatch.setenv("ROS_HOME", str(tmp_path / "home"))
    assert solve_log.default_log_dir() == tmp_path / "home" / "log" / "loadopt"
    monkeypatch.delenv("ROS_HOME")
    monkeypatch.setenv("HOME", str(tmp_path))
    assert solve_log.default_log_dir() == tmp_path / ".ros" / "log" / "loadopt"


def test_read_solve_log_expands_the_home_folder(tmp_path, monkeypatch):
    """``read_solve_log("~/...")`` as docs/logging.md writes it: ``~`` is the home folder."""
    monkeypatch.setenv("HOME", str(tmp_path))
    with SolveLog(tmp_path / "logs") as log:
        log.log_model("m0", "<robot/>", PARAMS)
        log_solves(log, 1)
    assert len(read_solve_log(f"~/logs/{log.path.name}").solves) == 1
    assert len(read_solve_log("~/logs").solves) == 1  # a folder too
