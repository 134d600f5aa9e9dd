"""The path action's records in the solve log (solve_log/path_log.py) and their replay/export
(solve_log/path_replay.py), without DDS: schemas, encoding, durability, bounds, verdicts."""

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys.msg import normalize_msgtype

from loadopt_interfaces.action import ComputeBestPath
from loadopt_ros import cli
from loadopt_ros.path import path_task, line_waypoints, solve_path
from loadopt_ros.path.clearance import path_clearance
from loadopt_ros.path.pathfile import path_from_dict, path_to_dict
from loadopt_ros.path.timing import time_path
from solver_common import shipped
from loadopt_ros.ros import path_conversions
from loadopt_ros.solve_log import (
    PATH_GOAL_TYPE,
    PATH_RECORD_TYPE,
    PATH_RESULT_TYPE,
    SolveLog,
    complete_definition,
    read_solve_log,
)
from loadopt_ros.solve_log import path_replay, replay
from loadopt_ros.solve_log.encoding import Encoders, for_mcap_ros2, message_to_dict
from loadopt_ros.solve_log.path_log import log_path, path_record

from test_log_schemas import field_types, foxglove_resolves, rosbag2_name, sections

REPO = Path(__file__).resolve().parent.parent
ACTION = REPO / "srv_defs" / "action" / "ComputeBestPath.action"
TYPES = (PATH_GOAL_TYPE, PATH_RESULT_TYPE, PATH_RECORD_TYPE)


def action_section(part):
    """The Goal / Result / Feedback text of the .action file, split here by its own rule."""
    goal, result, feedback = ACTION.read_text().split("\n---\n")
    text = {"Goal": goal, "Result": result, "Feedback": feedback}[part]
    return text.strip("\n")


@pytest.mark.parametrize(
    "type_name", TYPES + ("loadopt_interfaces/action/ComputeBestPath_Feedback",)
)
def test_action_schemas_are_complete_and_resolve(type_name):
    text = complete_definition(type_name)
    assert foxglove_resolves(text) == []
    secs = sections(text)
    root = secs[0][1].strip("\n")
    if "/action/" in type_name:
        assert root == action_section(type_name.rsplit("_", 1)[1])
    spelled = {
        rosbag2_name(t, (owner or type_name).split("/")[0])
        for owner, body in secs
        for t in field_types(body)
    }
    headers = [name for name, _ in secs if name is not None]
    assert sorted(headers) == sorted(spelled) and len(set(headers)) == len(headers)
    assert not [h for h in headers if "/msg/" in h]


@pytest.fixture(scope="module")
def yumi():
    return shipped("yumi_right")


def short_path(model, n=5, **kw):
    q0 = np.array([-0.5882, -1.199, -0.5882, -0.7348, -1.0123, 0.0419, -0.7994])
    wps = line_waypoints([0.40, -0.10, 0.20], [0.40, -0.14, 0.20], n, [1, 0, 0, 0])
    return path_task(waypoints=wps, wrench=[0, 0, -10.0, 0, 0, 0], q_start=q0, **kw)


def logged(tmp_path, model, pt, res, status=None, path_dict=True, max_record_bytes=None):
    """Log one goal as the node does (goal, result, PathRecord) and read it back."""
    goal = path_conversions.goal_from_path_task(pt, model.joint_names, 10.0)
    timed = time_path(model, pt, res)
    result = path_conversions.fill_result(
        ComputeBestPath.Result(), res, path_clearance(model, pt, res.q), "", timed, model
    )
    if status is not None:
        result.status = status
    d = path_to_dict(model, pt) if path_dict else None
    if d is not None:
        d["robot"].pop("urdf_xml")
    kw = {} if max_record_bytes is None else {"max_record_bytes": max_record_bytes}
    log = SolveLog(tmp_path / "log", **kw)
    log.log_model("m1", model.urdf_xml, {"robot_model": "yumi_right"})
    start = (model.joint_names, pt.q_start)
    stats = {"n_waypoints": pt.n, "time_budget": pt.template.time_budget}
    record = path_record(1, bytes(range(16)), "m1", start, "goal.initial", d, result, stats)
    assert log_path(log, goal, result, record)
    file = log.path
    contents = read_solve_log(file)  # before close: the provisional end is a valid file
    assert len(contents.paths) == 1
    log.close()
    return file, goal, result


def test_a_logged_path_reads_back_and_replays_the_same(tmp_path, yumi, capsys):
    pt = short_path(yumi)
    res = solve_path(yumi, pt)
    assert res.success, res.message
    file, goal, result = logged(tmp_path, yumi, pt, res)
    contents = read_solve_log(file)
    assert contents.complete and not contents.problems
    (lp,) = contents.paths
    assert bytes(lp.record.goal_id) == bytes(range(16)) and lp.model_id == "m1"
    assert lp.record.start_source == "goal.initial" and lp.record.waypoints_covered == pt.n
    assert len(lp.goal.waypoints) == pt.n
    assert len(lp.result.trajectory.points) == len(result.trajectory.points) > pt.n
    assert list(lp.result.waypoint_points) == list(result.waypoint_points)
    assert not any(len(p.effort) for p in lp.result.trajectory.points)
    assert np.allclose(path_replay.logged_joint_path(lp), res.q, atol=0, rtol=0)
    # the logged path file, with the model record's URDF, is the task that was solved
    model2, pt2 = path_from_dict(lp.path)
    assert model2.joint_names == yumi.joint_names
    assert np.array_equal(pt2.q_start, pt.q_start) and pt2.n == pt.n
    assert cli.main(["replay", str(file)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-2] == (
        "1 paths: 1 same answer, 0 equivalent answer, 0 mismatch, 0 not reproducible, 0 skipped"
    )
    assert out[-1].startswith("0 solves:")


def test_independent_readers_decode_the_path_records(tmp_path, yumi):
    pt = short_path(yumi, n=3)
    res = solve_path(yumi, pt)
    file, goal, result = logged(tmp_path, yumi, pt, res)
    seen = {}
    with AnyReader([file]) as reader:
        for con, _t, raw in reader.messages():
            seen[con.msgtype] = reader.deserialize(raw, normalize_msgtype(con.msgtype))
            seen[con.topic] = con.msgtype
    assert seen["/loadopt_node/compute_best_path/goal"] == PATH_GOAL_TYPE
    assert seen["/loadopt_node/compute_best_path/result"] == PATH_RESULT_TYPE
    assert seen["/loadopt_node/solve_log/path"] == PATH_RECORD_TYPE
    assert len(seen[PATH_GOAL_TYPE].waypoints) == 3
    assert seen[PATH_RESULT_TYPE].path_cost == result.path_cost
    with open(file, "rb") as f:
        for schema in make_reader(f).get_summary().schemas.values():
            assert schema.encoding == "ros2msg"
            assert foxglove_resolves(schema.data.decode()) == [], schema.name
            assert schema.data.decode() == complete_definition(schema.name)


def test_the_encoder_writes_mcap_ros2_bytes_for_the_action_parts(yumi):
    from mcap_ros2._dynamic import serialize_dynamic

    pt = short_path(yumi, n=2)
    goal = message_to_dict(path_conversions.goal_from_path_task(pt, yumi.joint_names, 3.0))
    result = ComputeBestPath.Result(path_cost=1.5, closest_pair=["a", "b"], utilization=[0.5])
    record = path_record(7, [1] * 16, "m", None, "none", None, result, {"n_waypoints": 2})
    enc = Encoders()
    for type_name, value in (
        (PATH_GOAL_TYPE, goal),
        (PATH_RESULT_TYPE, message_to_dict(result)),
        (PATH_RECORD_TYPE, record),
    ):
        name, text = for_mcap_ros2(type_name, complete_definition(type_name))
        assert enc.encode(type_name, value) == bytes(serialize_dynamic(name, text)[name](value))


def test_replay_verdicts(tmp_path, yumi, capsys, monkeypatch):
    pt = short_path(yumi, n=4)
    res = solve_path(yumi, pt)
    # a changed result: the logged path moved by 1e-6 rad -> the replay calls it a mismatch
    moved = solve_path(yumi, pt)
    moved.q = moved.q + 1e-6
    file, _, _ = logged(tmp_path / "a", yumi, pt, moved)
    (lp,) = read_solve_log(file).paths
    out = path_replay.replay_path(lp)
    assert out.verdict == replay.MISMATCH and "waypoint" in out.detail, out.detail
    # cancelled: not reproducible; no path task (a BUSY answer): skipped
    file, _, _ = logged(tmp_path / "b", yumi, pt, res, status=4)
    assert path_replay.replay_path(read_solve_log(file).paths[0]).verdict == (
        replay.NOT_REPRODUCIBLE
    )
    file, _, _ = logged(tmp_path / "c", yumi, pt, res, status=13, path_dict=False)
    out = path_replay.replay_path(read_solve_log(file).paths[0])
    assert out.verdict == replay.SKIPPED and "BUSY" in out.detail
    # another path of the same cost (a solver that returns an equal-cost twin): equivalent
    import loadopt_ros.path as path_pkg  # path_replay takes solve_path from it at call time

    def twin(model, task, **kw):
        out = solve_path(model, task, **kw)
        out.q = out.q + 1e-10  # below the fresh-evaluation tolerance, above --tol 1e-12
        return out

    file, _, _ = logged(tmp_path / "d", yumi, pt, res)
    monkeypatch.setattr(path_pkg, "solve_path", twin)
    out = path_replay.replay_path(read_solve_log(file).paths[0], tol=1e-12)
    assert out.verdict == replay.EQUIVALENT, out.detail


def test_export_writes_a_path_file_that_loadopt_path_runs(tmp_path, yumi, capsys):
    pt = short_path(yumi, n=3)
    res = solve_path(yumi, pt)
    file, _, _ = logged(tmp_path, yumi, pt, res)
    assert cli.main(["export", str(file), str(tmp_path / "out")]) == 0
    (exported,) = sorted((tmp_path / "out").glob("*_path*.yaml"))
    text = exported.read_text()
    assert text.startswith("# Exported from ") and "node answered: SUCCESS" in text
    capsys.readouterr()
    assert cli.main(["path", str(exported), "--json", "--quiet"]) == 0
    import json

    d = json.loads(capsys.readouterr().out)
    assert np.allclose(d["joint_path"], res.q, atol=1e-9)
    # --urdf-files: the URDF once next to the path file, referred to by name; the file still runs
    assert cli.main(["export", "--urdf-files", str(file), str(tmp_path / "linked")]) == 0
    (linked,) = sorted((tmp_path / "linked").glob("*_path*.yaml"))
    (urdf,) = sorted((tmp_path / "linked").glob("*.urdf"))
    assert f"urdf: {urdf.name}" in linked.read_text() and "urdf_xml" not in linked.read_text()
    assert urdf.read_text() == yumi.urdf_xml
    capsys.readouterr()
    assert cli.main(["path", str(linked), "--json", "--quiet"]) == 0
    assert np.allclose(json.loads(capsys.readouterr().out)["joint_path"], res.q, atol=1e-9)


def test_an_oversized_goal_is_logged_summarised(tmp_path, yumi):
    pt = short_path(yumi, n=70)  # 70 waypoints: every array over RECORD_MAX_ITEMS (64)
    res = solve_path(yumi, pt)
    file, _, result = logged(tmp_path, yumi, pt, res, max_record_bytes=20_000)
    (lp,) = read_solve_log(file).paths
    cut = lp.stats["log_truncated"]
    assert cut["goal.waypoints"] == 70
    assert cut["result.trajectory.points"] == len(result.trajectory.points) > 70
    assert cut["result.waypoint_positions"] == 70 * yumi.nq
    assert len(lp.goal.waypoints) == 64 and lp.path is None and "path" in cut
    out = path_replay.replay_path(lp)
    assert out.verdict == replay.SKIPPED and "summarised" in out.detail


def test_a_failed_log_loses_the_record_and_never_raises(tmp_path, yumi):
    log = SolveLog(tmp_path / "log")
    log.close()
    assert not log_path(log, {}, {}, {"model_id": ""})
    assert log_path(None, {}, {}, {}) is False
    log = SolveLog(tmp_path / "log2")
    bad = {"n_waypoints": "x"}  # not an int: the record cannot be built
    with pytest.raises(ValueError):
        path_record(0, [], "", None, "", None, {}, bad)
    assert not log_path(log, {"waypoints": "no"}, {}, {"model_id": ""})
    assert "path not logged" in log.message and log.ok  # the log itself stays usable


def test_path_clearance_is_the_least_of_the_waypoints_own_distances(yumi):
    from loadopt_ros.collision import SLACK
    from loadopt_ros.constraints.pair_distances import clearance
    from loadopt_ros.manifold import TaskManifold

    pt = short_path(yumi, n=4)
    res = solve_path(yumi, pt)
    got = path_clearance(yumi, pt, res.q)
    # each waypoint with its own task's manifold (the function uses the first one's constraints)
    own = [clearance(TaskManifold(yumi, t).constraints, q) for t, q in zip(pt.tasks, res.q)]
    k = int(np.argmin([c.distance for c in own]))
    # GJK's warm start (the guess left by the pair's previous query) moves a distance in its last
    # bits: the path's shared PairSet and a fresh one per waypoint agree to 1e-9 m, not bit for bit
    assert got.waypoint == k and abs(got.distance - own[k].distance) <= 1e-9
    assert (got.name_a, got.name_b) == (own[k].name_a, own[k].name_b)
    assert got.distance >= pt.template.collision_margin - SLACK  # the path is admissible
    off = short_path(yumi, n=4, collision=False)
    assert path_clearance(yumi, off, res.q) is None
    assert path_clearance(yumi, pt, None) is None


def test_a_torn_path_write_is_cut_back_and_the_goal_goes_on(tmp_path, yumi, monkeypatch):
    """A full disk while a goal's records are written: log_path returns False (the result says
    not logged, the goal is answered), the file is cut back to the last complete goal and every
    reader still opens it."""
    from loadopt_ros import solve_log

    from test_log_writer_faults import half_then_full

    pt = short_path(yumi, n=3)
    res = solve_path(yumi, pt)
    goal = path_conversions.goal_from_path_task(pt, yumi.joint_names, 10.0)
    result = path_conversions.fill_result(ComputeBestPath.Result(), res)
    log = SolveLog(tmp_path / "log")
    log.log_model("m1", yumi.urdf_xml, {"robot_model": "yumi_right"})
    record = path_record(1, [0] * 16, "m1", None, "none", None, result, {"n_waypoints": 3})
    assert log_path(log, goal, result, record)
    size = log.path.stat().st_size
    monkeypatch.setattr(solve_log.files, "_pwrite", half_then_full(0))
    assert not log_path(log, goal, result, record)
    assert not log.ok and "No space left on device" in log.message
    assert log.path.stat().st_size == size  # the half-written chunk is gone
    log.close()
    assert len(read_solve_log(log.path).paths) == 1
    with AnyReader([log.path]) as reader:
        topics = [c.topic for c, _, _ in reader.messages()]
    # model, its URDF, its fixed joints on /tf_static (once per model), one goal's 3 records
    assert len(topics) == 6 and topics.count("/tf_static") == 1, topics
