"""Solve logs recorded by the project's own node on the shipped robots (test/data/<robot>.mcap,
re-recorded on purpose with scripts/record_fixtures.py): both readers read every record, and
replaying them with today's solver reproduces every logged result. A solver change that alters a
result fails here until the fixtures are re-recorded."""

from pathlib import Path

import math
import re

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys.msg import normalize_msgtype

from loadopt_ros import cli, search
from loadopt_ros.solve_log import replay
from loadopt_ros.solve_log import (
    MODEL_RECORD_TYPE,
    SERVICE_EVENT_TYPE,
    SOLVE_RECORD_TYPE,
    read_solve_log,
)

DATA = Path(__file__).resolve().parent / "data"
ROBOTS = ["yumi_right", "yumi", "gantry", "ur5e_track"]


@pytest.mark.parametrize("robot", ROBOTS)
def test_fixture_read_by_both_readers(robot):
    path = DATA / f"{robot}.mcap"
    contents = read_solve_log(path)
    assert contents.complete and not contents.problems
    assert len(contents.models) == 1
    (model,) = contents.models.values()
    assert model.urdf.lstrip().startswith("<") and model.parameters["robot_model"] == robot
    assert len(contents.solves) == 8
    sources = [s.start_source for s in contents.solves]
    assert sources[:4] == ["ik seeds", "request.initial", "request.initial", "request.initial"]
    assert sources[6:] == ["request.initial", "request.initial"]
    assert sources[4].startswith("joint_states (age ")
    assert [s.request.objective for s in contents.solves] == [
        "rms",
        "rms",
        "max",
        "force",
        "rms",
        "fastest",
        "rms",
        "rms",
    ]
    assert contents.solves[5].status == 11 and contents.solves[5].task is None
    # the geometry fields: a request obstacle with a 5 mm margin, then COLLISION_OFF
    box, off = contents.solves[6], contents.solves[7]
    assert [o.id for o in box.request.obstacles] == ["fixture_box"]
    assert box.request.collision_margin == 0.005 and box.task["collision_margin"] == 0.005
    assert [o["id"] for o in box.task["obstacles"]] == ["fixture_box"]
    assert box.task["obstacles"][0]["dimensions"] == [0.2, 0.3, 0.4]
    assert off.request.collision == 2 and off.task["collision"] is False
    assert not off.response.collision_checked and math.isnan(off.response.min_distance)
    model_has_geometry = box.response.collision_checked
    if model_has_geometry:
        assert box.response.min_distance >= 0.005 - 1e-5 and len(box.response.closest_pair) == 2
    for s in contents.solves[:5] + contents.solves[6:]:
        assert s.response.logged is False  # the response is logged before the node sets these
        # the logged start is the task's q_init (none when the solver used its IK seeds)
        assert s.task.get("q_init") == (s.start_positions or None)
        assert (s.start_source == "ik seeds") == (not s.start_positions)

    counts = {}
    with AnyReader([path]) as reader:
        for con, _t, raw in reader.messages():
            msg = reader.deserialize(raw, normalize_msgtype(con.msgtype))
            counts[con.msgtype] = counts.get(con.msgtype, 0) + 1
            if con.msgtype == SOLVE_RECORD_TYPE:
                assert msg.model_id == model.model_id
    # the Foxglove channels: the URDF once, and one /tf per solve that returned a configuration
    proposals = sum(1 for s in contents.solves if len(s.response.configuration.position))
    assert 0 < proposals < 8  # the invalid request has none
    assert counts == {
        MODEL_RECORD_TYPE: 1,
        SERVICE_EVENT_TYPE: 16,
        SOLVE_RECORD_TYPE: 8,
        "std_msgs/msg/String": 1,
        "tf2_msgs/msg/TFMessage": proposals,
    }


@pytest.mark.parametrize("robot", ROBOTS)
def test_fixture_replays_exactly(robot, capsys):
    assert cli.main(["replay", str(DATA / f"{robot}.mcap")]) == 0
    out = capsys.readouterr().out.splitlines()
    # the same answer on the recording machine; on another CPU a flat optimum may come back as
    # another admissible configuration of the same cost (replay.py: "equivalent answer")
    m = re.match(
        r"8 solves: (\d) same answer, (\d) equivalent answer, 0 mismatch, 0 not reproducible, "
        r"1 skipped$",
        out[-1],
    )
    assert m and int(m.group(1)) + int(m.group(2)) == 7, out[-1]
    # 5: under the compiled IK (loadopt_ros._native) solve 4 of ur5e_track.mcap comes back
    # 1.3e-9 rad away at the same cost (the Python IK: 6 same answers on the recording machine)
    assert int(m.group(1)) >= 5, out[-1]


def test_a_changed_solver_fails_the_fixture_replay(monkeypatch, capsys):
    real_solve = search.solve

    def shifted(model, task, **kw):  # a "solver change": the same search, answers moved by 1e-6
        res = real_solve(model, task, **kw)
        if res.q is not None:
            res.q = np.asarray(res.q) + 1e-6
        return res

    monkeypatch.setattr(search, "solve", shifted)
    assert cli.main(["replay", str(DATA / "yumi_right.mcap")]) == 1
    out = capsys.readouterr().out
    assert out.count(": MISMATCH: q[") == 7  # every solved request; the rejected one is skipped
    assert replay.EXIT_MISMATCH == 1
