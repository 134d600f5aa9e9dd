"""The solve log of the running node: every answered call is on disk when its response arrives,
``kill -9`` of the node loses at most the solve in flight (counted by both readers), and a log that
cannot be written never stops the service."""

import signal
import threading
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.typesys.msg import normalize_msgtype


from loadopt_ros.ros.requests import request_message
from loadopt_ros.model_parameters import model_from_parameters
from loadopt_ros.robots import load_parameters
from loadopt_ros.solve_log import SOLVE_RECORD_TYPE, read_solve_log

REPO = Path(__file__).resolve().parent.parent
CONFIG = str(REPO / "config" / "yumi_right.yaml")


def served_model():
    return model_from_parameters(load_parameters("yumi_right"))


def request(model, frac):
    q = model.lower + frac * (model.upper - model.lower)
    pos, quat = model.tcp_pose(q)
    return request_message(
        pos, quat, (0, 0, -10.0, 0, 0, 0), initial=(model.joint_names, q), time_budget=5.0
    )


def rosbags_solve_count(path):
    with AnyReader([path]) as reader:
        return sum(
            1
            for con, _t, raw in reader.messages()
            if con.msgtype == SOLVE_RECORD_TYPE
            and reader.deserialize(raw, normalize_msgtype(con.msgtype))
        )


def test_node_killed_during_a_run_loses_at_most_the_solve_in_flight(start_node):
    node = start_node("--params-file", CONFIG, "-p", "log_enabled:=true")
    model = served_model()
    answered = []
    for i in range(4):  # answered before the kill: each response says it is on disk
        resp = node.call(request(model, 0.35 + 0.05 * i))
        assert resp.logged, resp.log_message
        answered.append(resp)
    # one more request in flight, then kill -9 while the node may be solving or logging it
    fut = node.client.call_async(request(model, 0.6))
    threading.Event().wait(0.05)
    node.proc.stop(sig=signal.SIGKILL)
    (path,) = (node.tmp / "log").glob("*.mcap")
    own = read_solve_log(path)
    assert 4 <= len(own.solves) <= 5
    assert rosbags_solve_count(path) == len(own.solves)
    seen = [
        (s.sequence_number, s.start_positions[:2], list(s.response.configuration.position[:2]))
        for s in own.solves
    ]
    for logged, resp in zip(own.solves, answered):
        assert list(logged.response.configuration.position) == list(resp.configuration.position), (
            seen,
            [list(r.configuration.position[:2]) for r in answered],
            node.proc.output()[-3000:],
        )
        assert logged.response.cost == resp.cost and logged.start_source == "request.initial"
    del fut


def test_unwritable_log_dir_keeps_the_service_answering(start_node, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the log folder should be")
    node = start_node(
        "--params-file", CONFIG, "-p", "log_enabled:=true", "-p", f"log_dir:={blocker / 'log'}"
    )
    model = served_model()
    for frac in (0.4, 0.5):
        resp = node.call(request(model, frac))
        assert resp.success and resp.status == 0, resp.message
        assert resp.logged is False
        assert "solve log" in resp.log_message and str(blocker) in resp.log_message
    assert node.proc.alive()
    assert "solve log off" in node.proc.output()
