"""Path solve logs recorded by the project's own node (test/data/path_<robot>.mcap, re-recorded on
purpose with ``scripts/record_fixtures.py --paths``): both readers read every record, the logged
path task is the goal the node was sent, and replaying them with today's solver reproduces every
logged path. A path solver change that alters a result fails here until they are re-recorded."""

import re
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys.msg import normalize_msgtype

from loadopt_ros import cli
from loadopt_ros.path.pathfile import path_from_dict
from loadopt_ros.solve_log import (
    MODEL_RECORD_TYPE,
    PATH_GOAL_TYPE,
    PATH_RECORD_TYPE,
    PATH_RESULT_TYPE,
    read_solve_log,
)
from loadopt_ros.solve_log.path_replay import logged_joint_path
from loadopt_ros.statics import joint_loads

DATA = Path(__file__).resolve().parent / "data"
ROBOTS = ["yumi_right", "ur5e_track"]


def logged_loads(lp) -> np.ndarray:
    """The waypoints' loads of a logged result, in either result schema."""
    names = list(getattr(lp.result, "load_joint_names", None) or [])
    if names:
        return np.array(lp.result.waypoint_loads, dtype=float).reshape(-1, len(names))
    return np.array([list(p.effort) for p in lp.result.trajectory.points], dtype=float)


@pytest.mark.parametrize("robot", ROBOTS)
def test_path_fixture_read_by_both_readers(robot):
    path = DATA / f"path_{robot}.mcap"
    contents = read_solve_log(path)
    assert contents.complete and not contents.problems and not contents.solves
    (model,) = contents.models.values()
    assert model.parameters["robot_model"] == robot
    assert [p.status for p in contents.paths] == [0, 0, 11]
    first, second, bad = contents.paths
    assert first.record.start_source == "goal.initial"
    assert second.record.start_source.startswith("joint_states (age ")
    assert len(first.goal.waypoints) == len(second.goal.path.poses) > 0
    assert second.goal.path_objective == "max" and not len(second.goal.waypoints)
    assert "fixed_axes has 7 values" in bad.result.message and bad.path is None
    for lp in (first, second):
        # every waypoint's logged load is the load at its configuration: tau = G + J^T w, here;
        # the loads are the trajectory points' effort in fixtures of the result schema before
        # the timed trajectory, and waypoint_loads after it
        m, pt = path_from_dict(lp.path)
        Q = logged_joint_path(lp)
        assert len(Q) == pt.n == lp.record.waypoints_covered
        for q, tau_logged, task in zip(Q, logged_loads(lp), pt.tasks):
            tau = joint_loads(m, q, np.asarray(task.wrench))
            assert np.allclose(tau_logged, tau, rtol=0, atol=1e-9)
        steps = np.abs(np.diff(Q, axis=0))
        assert np.all(steps <= pt.max_joint_step + 1e-9)
    counts = {}
    with AnyReader([path]) as reader:
        for con, _t, raw in reader.messages():
            reader.deserialize(raw, normalize_msgtype(con.msgtype))
            counts[con.msgtype] = counts.get(con.msgtype, 0) + 1
    assert counts == {
        MODEL_RECORD_TYPE: 1,
        PATH_GOAL_TYPE: 3,
        PATH_RESULT_TYPE: 3,
        PATH_RECORD_TYPE: 3,
        # the Foxglove channels: the URDF once, one /tf per waypoint of the two answered paths
        "std_msgs/msg/String": 1,
        "tf2_msgs/msg/TFMessage": first.record.waypoints_covered + second.record.waypoints_covered,
    }


@pytest.mark.parametrize("robot", ROBOTS)
def test_path_fixture_replays_exactly(robot, capsys):
    assert cli.main(["replay", str(DATA / f"path_{robot}.mcap")]) == 0
    out = capsys.readouterr().out.splitlines()
    m = re.match(
        r"3 paths: (\d) same answer, (\d) equivalent answer, 0 mismatch, 0 not reproducible, "
        r"1 skipped$",
        out[-2],
    )
    assert m and int(m.group(1)) + int(m.group(2)) == 2, out[-2]
