"""Reliability N7 over DDS: ``kill -9`` of a node whose log holds a path goal leaves a file rosbags
reads as well as the project's reader. Solves answered while the path ran are written before the
goal's records; the goal's acceptance is its publish time and in its PathRecord, its log time is
when it was written (docs/logging.md "Times"), so the file without a summary is in log-time order
(before: the goal's log time was its acceptance, and rosbags refused the file with "Unindexed
MCAP messages are not in timestamp order")."""

import signal
import time

from rosbags.highlevel import AnyReader
from rosbags.typesys.msg import normalize_msgtype

from loadopt_ros.solve_log import PATH_RECORD_TYPE, SOLVE_RECORD_TYPE, read_solve_log
from test_node import REPO, generic_q, make_request, shipped_model
from test_path_action import Client, line_goal


def test_kill_9_after_a_path_goal_and_solves_leaves_a_log_both_readers_read(start_node):
    node = start_node("--params-file", str(REPO / "config" / "yumi_right.yaml"))
    model = shipped_model("yumi_right")
    client = Client(node)
    fb = []
    gh = client.send(line_goal(model, 200)[0], lambda m: fb.append(m))  # seconds of work
    end = time.monotonic() + 60
    while not fb and time.monotonic() < end:
        client.spin_for(0.05)
    q0 = generic_q(model)
    for _ in range(2):  # answered, and logged, while the path runs
        assert node.call(make_request(model, q0, initial=q0)).logged
    res = client.result(gh).result
    assert res.logged, res.log_message
    assert node.call(make_request(model, q0, initial=q0)).logged
    node.proc.stop(sig=signal.SIGKILL)
    (path,) = (node.tmp / "log").glob("*.mcap")
    own = read_solve_log(path)
    assert len(own.solves) == 3 and len(own.paths) == 1
    assert own.paths[0].goal is not None and own.paths[0].result is not None
    times, kinds = [], []
    with AnyReader([path]) as reader:
        for con, t, raw in reader.messages():
            reader.deserialize(raw, normalize_msgtype(con.msgtype))
            times.append(t)
            kinds.append(con.msgtype)
    assert times == sorted(times)
    assert kinds.count(SOLVE_RECORD_TYPE) == 3 and kinds.count(PATH_RECORD_TYPE) == 1
    # the goal's acceptance is still in its record: before the two solves answered while it ran
    accepted = own.paths[0].stamp_ns
    during = sorted(s.stamp_ns for s in own.solves)[:2]
    assert accepted < during[0], (accepted, during)
