"""A follow session in the MCAP solve log without ROS: the three channels' schemas resolve as
Foxglove and rosbag2 read them, an independent reader (rosbags) decodes every record, and the
session replays from the log alone to the same commands."""

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

import solver_common as sc
from loadopt_ros.online import FollowSession, FollowSettings
from loadopt_ros.online import simulate as sim
from loadopt_ros.online.replay import inputs_to_dict
from loadopt_ros.solve_log import SolveLog, complete_definition
from loadopt_ros.solve_log.follow_log import (
    PROPOSAL_TYPE,
    RECORD_TYPE,
    STATUS_TYPE,
    FollowLogWriter,
    read_follow_records,
    replay_follow_log,
    session_inputs,
)
from loadopt_ros.task import LoadTask
from test_log_schemas import expected_definition, foxglove_resolves
from test_online import Q0, W1, W2

TYPES = (RECORD_TYPE, STATUS_TYPE, PROPOSAL_TYPE)


@pytest.mark.parametrize("type_name", TYPES)
def test_follow_schemas_resolve(type_name):
    text = complete_definition(type_name)
    assert text == expected_definition(type_name)
    assert foxglove_resolves(text) == []


def test_follow_session_logged_read_independently_and_replayed(tmp_path):
    model = sc.shipped("yumi_right")
    p, quat = model.tcp_pose(Q0)
    opts = LoadTask(position=p, orientation=quat, wrench=np.zeros(6))
    settings = FollowSettings()
    session = FollowSession(model, opts, settings)
    log = SolveLog(tmp_path)
    w = FollowLogWriter(log, "model-1")
    st = {f: getattr(settings, f) for f in settings.__dataclass_fields__}
    w.record(
        "s1",
        "session",
        0,
        dict(st, measured_wrench=True),
        session_inputs(model, opts),
        None,
        False,
        "",
    )
    robot = sim.PositionRobot(model.joint_names, Q0, lag=1)
    pose, wrench = sim.constant_pose("", p, quat), sim.step_wrench("", W1, W2, 0.2)
    for k in range(60):
        t = k * settings.dt
        before = session.state()
        inp = sim.CycleInputs(t, tuple(model.joint_names), tuple(robot.q), t, pose(t), wrench(t))
        c = session.cycle(inp)
        robot.command(c.q)
        if k % 2 == 0:
            w.record("s1", "cycle", k + 1, before, inputs_to_dict(inp), list(c.q), c.held, "")
            w.put("status", STATUS_TYPE, {"cycle": k + 1, "mode": c.mode, "cost": c.cost})
    w.put(
        "proposal",
        PROPOSAL_TYPE,
        {"joint_names": model.joint_names, "positions": list(Q0), "cost": 1.0, "gain": 0.2},
    )
    ok, msg = w.close()
    assert ok, msg
    log.close()
    files = sorted(str(f) for f in tmp_path.glob("*.mcap"))
    sessions, cycles = read_follow_records(files)
    assert len(sessions) == 1 and len(cycles) == 30
    [(sid, res)] = replay_follow_log(files)
    assert sid == "s1" and res.cycles == 30 and not res.mismatches and res.max_difference == 0.0
    counts = {}
    with AnyReader([__import__("pathlib").Path(f) for f in files]) as reader:
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.msgtype.endswith("FollowRecord") and msg.kind == "cycle":
                assert len(msg.command) == model.nq
    assert counts == {
        "/loadopt_node/follow/record": 31,
        "/loadopt_node/follow/status": 30,
        "/loadopt_node/follow/proposal": 1,
    }
