"""Solve logs recorded by the project's own node on the shipped robots (test/data/<robot>.mcap,
re-recorded on purpose with scripts/record_fixtures.py): both readers read every record, and
replaying them with today's solver reproduces every logged result. A solver change that alters a
result fails here until the fixtures are re-recorded."""

from pathlib import Path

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
    assert len(contents.solves) == 6
    sources = [s.start_source for s in contents.solves]
    assert sources[:4] == ["ik seeds", "request.initial", "request.initial", "request.initial"]
    assert sources[4].startswith("joint_states (age ")
    assert [s.request.objective for s in contents.solves] == [
        "rms",
        "rms",
        "max",
        "force",
        "rms",
        "fastest",
    ]
    assert contents.solves[5].status == 11 and contents.solves[5].task is None
    for s in contents.solves[:5]:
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
    assert counts == {MODEL_RECORD_TYPE: 1, SERVICE_EVENT_TYPE: 12, SOLVE_RECORD_TYPE: 6}


@pytest.mark.parametrize("robot", ROBOTS)
def test_fixture_replays_exactly(robot, capsys):
    assert cli.main(["replay", str(DATA / f"{robot}.mcap")]) == 0
    out = capsys.readouterr().out.splitlines()
    # the same answer on the recording machine; on another CPU a flat optimum may come back as
    # another admissible configuration of the same cost (replay.py: "equivalent answer")
    m = re.match(
        r"6 solves: (\d) same answer, (\d) equivalent answer, 0 mismatch, 0 not reproducible, "
        r"1 skipped$",
        out[-1],
    )
    assert m and int(m.group(1)) + int(m.group(2)) == 5, out[-1]
    assert int(m.group(1)) >= 4, out[-1]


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
    assert out.count(": MISMATCH: q[") == 5  # every solved request; the rejected one is skipped
    assert replay.EXIT_MISMATCH == 1
