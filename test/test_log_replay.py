"""``loadopt replay`` / ``loadopt export`` on logs written with the real solver: matches, a
tampered log that must mismatch, a budget-limited solve, a rejected request, exported task files
that solve to the logged configuration."""

import numpy as np
import pytest
import yaml

from loadopt_interfaces.srv import ComputeBestConfiguration
from sensor_msgs.msg import JointState

from loadopt_ros import cli
from loadopt_ros.ros import conversions
from loadopt_ros.solve_log import replay
from loadopt_ros.result import Status
from loadopt_ros.search import solve
from loadopt_ros.solve_log import SolveLog, read_solve_log
from loadopt_ros.taskfile import load_task_file, task_from_dict, task_to_dict


def reachable_task(name, offset=0.1, **extra):
    """A task file dict for shipped model ``name`` whose pose is the TCP pose at a mid-range q."""
    d = {
        "robot": {"model": name},
        "pose": {"position": [0.0, 0.0, 0.0], "orientation": [0.0, 0.0, 0.0, 1.0]},
        "wrench": [0.0, 0.0, -10.0, 0.0, 0.0, 0.0],
    }
    model, _ = task_from_dict(d)
    q = 0.5 * (np.clip(model.lower, -3, 3) + np.clip(model.upper, -3, 3)) + offset
    p, o = model.tcp_pose(q)
    d.update(
        pose={"position": p.tolist(), "orientation": o.tolist()},
        q_init=q.tolist(),
        time_budget=2.0,
    )
    d.update(extra)
    return task_from_dict(d)


def log_real_solve(log, model, task, tamper=None, source="request.initial"):
    """Solve, fill the service response as the node does, log it; returns the SolveResult."""
    result = solve(model, task)
    response = conversions.fill_response(
        ComputeBestConfiguration.Response(), result, JointState().header.stamp
    )
    if tamper:
        tamper(response)
    start = (model.joint_names, task.q_init) if task.q_init is not None else None
    assert log.log_solve(
        ComputeBestConfiguration.Request(),
        response,
        start,
        source,
        task_to_dict(model, task),
        {
            "evaluations": result.evaluations,
            "solve_time": result.solve_time_s,
            "status": int(result.status),
            "time_budget": task.time_budget,
        },
        "m0",
    ), log.message
    return result


@pytest.fixture(scope="module")
def solved_log(tmp_path_factory):
    folder = tmp_path_factory.mktemp("log")
    log = SolveLog(folder)
    log.log_model("m0", "<robot/>", {"robot_model": "yumi_right"})
    results = []
    for name, offset in (
        ("yumi_right", 0.1),
        ("yumi_right", -0.2),
        ("ur5e_track", 0.1),
        ("gantry", 0.1),
    ):
        model, task = reachable_task(name, offset)
        results.append(log_real_solve(log, model, task))
    log.close()
    return log.path, results


def test_replay_matches_real_solves(solved_log, capsys):
    path, results = solved_log
    assert {r.status for r in results} >= {Status.SUCCESS, Status.CONFIGURATION_INDEPENDENT}
    assert cli.main(["replay", str(path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert sum(": SAME ANSWER:" in line for line in out) == 4
    assert out[-1] == (
        "4 solves: 4 same answer, 0 equivalent answer, 0 mismatch, 0 not reproducible, 0 skipped"
    )


def test_replay_detects_a_changed_result(tmp_path, capsys):
    log = SolveLog(tmp_path)
    model, task = reachable_task("yumi_right")
    log_real_solve(log, model, task)
    model, task = reachable_task("yumi_right")

    def shift_q(resp):  # as if the solver of the time had answered something else
        resp.configuration.position = [p + 1e-7 for p in resp.configuration.position]

    log_real_solve(log, model, task, tamper=shift_q)
    model, task = reachable_task("yumi_right")
    log_real_solve(log, model, task, tamper=lambda r: setattr(r, "cost", r.cost * (1 + 1e-6)))
    log.close()
    assert cli.main(["replay", str(log.path)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert ": SAME ANSWER:" in out[0]
    # a configuration 1e-7 away has another cost there: not an equivalent answer
    assert ": MISMATCH: q[" in out[1] and "|dq| 1e-07" in out[1]
    assert "(costs " in out[1] and "(logged) and " in out[1]
    assert ": MISMATCH: cost" in out[2]
    assert out[-1].startswith("3 solves: 1 same answer, 0 equivalent answer, 2 mismatch")
    # a looser tolerance accepts the shifted configuration
    assert cli.main(["replay", "--tol", "1e-5", str(log.path)]) == 0


def _turned(model, response, k):
    """The logged configuration with joint k turned by a whole turn inside its limits."""
    q = list(response.configuration.position)
    turn = 2 * np.pi if q[k] + 2 * np.pi < model.upper[k] - 0.05 else -2 * np.pi
    q[k] += turn
    assert model.lower[k] + 0.05 < q[k] < model.upper[k] - 0.05
    response.configuration.position = q


def test_replay_tells_equivalent_answers_from_mismatches(tmp_path, capsys):
    """The UR5e's shoulder pan has limits +-2 pi: the same answer turned by a whole turn is
    another configuration of the same pose and loads (an equal-cost optimum). Replay calls it an
    equivalent answer, checked independently: admissible, and its cost recomputed there."""
    log = SolveLog(tmp_path)
    model, task = reachable_task("ur5e_track", 0.1)
    k = model.joint_names.index("shoulder_pan_joint")
    log_real_solve(log, model, task, tamper=lambda r: _turned(model, r, k))
    model, task = reachable_task("ur5e_track", 0.1)

    def outside(resp):  # a configuration beyond the joint limits is never equivalent
        q = list(resp.configuration.position)
        q[k] = float(model.upper[k]) + 1.0
        resp.configuration.position = q

    log_real_solve(log, model, task, tamper=outside)
    log.close()
    assert cli.main(["replay", str(log.path)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert ": EQUIVALENT ANSWER: q[shoulder_pan_joint]" in out[0], out
    assert "both configurations admissible" in out[0]
    assert ": MISMATCH: q[shoulder_pan_joint]" in out[1]
    assert "logged configuration not admissible" in out[1]
    assert out[-1].startswith("2 solves: 0 same answer, 1 equivalent answer, 1 mismatch")


def test_budget_limited_and_rejected_solves(tmp_path, capsys):
    log = SolveLog(tmp_path)
    model, task = reachable_task("ur5e_track", time_budget=1e-4)
    result = log_real_solve(log, model, task)
    assert result.status == Status.TIME_BUDGET_REACHED
    bad = conversions.error_response(
        ComputeBestConfiguration.Response(),
        Status.INVALID_INPUT,
        "objective 'fast' is not one of ['rms', 'max', 'force']",
    )
    assert log.log_solve(
        ComputeBestConfiguration.Request(),
        bad,
        None,
        "",
        None,
        {"status": int(Status.INVALID_INPUT)},
        "m0",
    )
    log.close()
    assert cli.main(["replay", str(log.path)]) == 0
    out = capsys.readouterr().out.splitlines()
    # replayed with the evaluation cap at the logged count: the very same answer
    assert ": SAME ANSWER: logged TIME_BUDGET_REACHED" in out[0], out
    assert ": SKIPPED: no task logged (the request was answered INVALID_INPUT" in out[1]


def test_replay_bad_input(tmp_path, capsys):
    assert cli.main(["replay", str(tmp_path / "missing.mcap")]) == 2
    empty = SolveLog(tmp_path / "empty")
    empty.log_model("m0", "<robot/>", {})
    empty.close()
    assert cli.main(["replay", str(empty.path)]) == 2
    assert "no logged solves" in capsys.readouterr().err


def test_export_task_files_solve_to_the_logged_configuration(solved_log, tmp_path, capsys):
    path, results = solved_log
    out_dir = tmp_path / "tasks"
    assert cli.main(["export", str(path), str(out_dir)]) == 0
    files = sorted(out_dir.glob("*.yaml"))
    assert len(files) == 4
    logged = read_solve_log(path).solves
    for f, result, s in zip(files, results, logged):
        text = f.read_text()
        assert text.startswith("# Exported from ") and "# start: request.initial" in text
        assert yaml.safe_load(text) == s.task  # exactly the logged task, as a task file
        model, task = load_task_file(f)
        again = solve(model, task)
        assert again.status == result.status
        assert np.array_equal(again.q, result.q) and again.cost == result.cost

    linked = tmp_path / "linked"
    assert cli.main(["export", "--urdf-files", str(path), str(linked)]) == 0
    urdfs = sorted(linked.glob("*.urdf"))
    assert len(urdfs) == 3  # yumi_right, ur5e_track, gantry: each written once
    first = sorted(linked.glob("*.yaml"))[0]
    d = yaml.safe_load(first.read_text())
    assert "urdf_xml" not in d["robot"] and (linked / d["robot"]["urdf"]).is_file()
    model, task = load_task_file(first)
    assert np.array_equal(solve(model, task).q, results[0].q)


def test_replay_uses_the_node_search_mode_and_the_logged_count():
    """The settings replay solves with: the ModelRecord's search_mode (reference as the node runs
    it, within the request's budget), and for a solve that hit its budget the cap at the logged
    evaluations; an old log without a count cannot be capped."""
    from loadopt_ros import search
    from loadopt_ros.solve_log.reader import LoggedSolve

    def logged(status, evaluations):
        return LoggedSolve(
            1, 0, "m0", [], [], "", "", status, True, 1.0, evaluations, 0.1, 1.0, {}
        )

    done, hit, old = logged(0, 500), logged(2, 321), logged(2, 0)
    assert replay._settings(done, {"search_mode": "default"}, False) == search.DEFAULT
    ref = replay._settings(done, {"search_mode": "reference"}, False)
    assert ref.n_seeds == search.REFERENCE.n_seeds and ref.min_budget == 0.0
    assert ref.max_evaluations is None
    assert replay._settings(hit, None, True).max_evaluations == 321
    assert replay._settings(hit, {"search_mode": "reference"}, True).n_multistart == (
        search.REFERENCE.n_multistart
    )
    assert replay._settings(old, None, True) is None  # reported NOT REPRODUCIBLE


def test_urdf_file_of_a_solve_read_from_no_file(tmp_path):
    """``with_urdf_file`` names the URDF after the run when the solve came from a file, after the
    model alone when it did not (``log_file`` None: it used to fail on ``None.stem``), and writes
    each distinct URDF once."""
    urdfs = {}
    d = {"robot": {"urdf_xml": "<robot name='a'/>", "tcp_frame": "tool0"}, "pose": {}}
    out = replay.with_urdf_file(d, None, "m1", urdfs, tmp_path)
    assert out["robot"] == {"urdf": "m1.urdf", "tcp_frame": "tool0"}
    assert (tmp_path / "m1.urdf").read_text(encoding="utf-8") == "<robot name='a'/>"
    run = tmp_path / "loadopt_2026_01_01-00_00_00_3.mcap"
    again = replay.with_urdf_file(d, run, "m2", urdfs, tmp_path)
    assert again["robot"]["urdf"] == "m1.urdf"  # the same URDF text: the same file
    other = {"robot": {"urdf_xml": "<robot name='b'/>"}}
    named = replay.with_urdf_file(other, run, "m2", urdfs, tmp_path)
    assert named["robot"] == {"urdf": "loadopt_2026_01_01-00_00_00_m2.urdf"}
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "loadopt_2026_01_01-00_00_00_m2.urdf",
        "m1.urdf",
    ]
