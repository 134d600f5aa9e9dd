"""``loadopt path``: the example path files end to end (JSON checked by forward kinematics and
own step differences), the table, exit codes, and bad path files named by key."""

import json
import os

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from loadopt_ros import cli, statics
from loadopt_ros.path.pathfile import load_path_file

from solver_common import shipped

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
YUMI_EDGE = os.path.join(ROOT, "examples", "yumi_path_press_edge.yaml")
UR5E_SANDING = os.path.join(ROOT, "examples", "ur5e_track_path_sanding.yaml")


def test_yumi_edge_json_holds_every_pose_within_the_step(capsys):
    assert cli.main(["path", YUMI_EDGE, "--json"]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""  # not a terminal: no progress bar
    out = json.loads(captured.out)
    assert out["status"] == "SUCCESS" and out["complete"]
    model = shipped("yumi_right")
    Q = np.array(out["joint_path"])
    assert Q.shape == (41, 7) and out["n_waypoints"] == 41
    target = Rotation.from_quat([1, 0, 0, 0]).as_matrix()
    for i, q in enumerate(Q):
        p, R = model.fk(q)
        y = -0.10 - 0.20 * i / 40  # the edge: from y = -0.10 to -0.30 m at x = 0.40, z = 0.20
        assert np.allclose(p, [0.40, y, 0.20], atol=1e-6), i
        assert Rotation.from_matrix(R @ target.T).magnitude() <= 1e-6
        wp = out["waypoints"][i]
        tau = statics.joint_loads(model, q, [0, 0, -10.0, 0, 0, 0])
        assert np.allclose(wp["tau"], tau, atol=1e-9)
        assert wp["cost"] == pytest.approx(np.sqrt(tau @ tau))
    steps = np.abs(np.diff(Q, axis=0))
    assert np.all(steps <= np.array(out["max_joint_step"]) * (1 + 1e-9))
    assert out["largest_step"]["size"] == pytest.approx(steps.max())
    assert out["path_cost"] == pytest.approx(sum(w["cost"] for w in out["waypoints"]))
    assert out["path_cost"] <= out["follower_cost"]


def test_ur5e_sanding_moves_the_track_table_output(capsys):
    assert cli.main(["path", UR5E_SANDING, "--quiet"]) == 0
    table = capsys.readouterr().out
    assert "status:   SUCCESS (0)" in table and "largest step" in table
    rows = [ln.split() for ln in table.splitlines() if ln[:4].strip().isdigit()]
    assert len(rows) == 51
    track = np.array([float(r[-7]) for r in rows])  # q column 1: track_joint (m)
    assert track.max() - track.min() >= 1.0  # the 1.5 m board needs the track to move
    assert np.all(np.abs(np.diff(track)) <= 0.1 + 1e-9)


def write(tmp_path, d):
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(d))
    return str(path)


BASE = {
    "robot": {"model": "yumi_right"},
    "orientation": [1, 0, 0, 0],
    "line": {"from": [0.4, -0.1, 0.2], "to": [0.4, -0.12, 0.2], "count": 3},
    "wrench": [0, 0, -10, 0, 0, 0],
}


@pytest.mark.parametrize(
    "change, needle",
    [
        ({"speed": 1}, "unknown key 'speed' in the path file"),
        ({"line": {"from": [0.4, 0], "to": [0.4, 0, 0], "count": 3}}, "line.from must have 3"),
        ({"line": {"from": [0, 0, 0], "to": [0, 0, 0], "count": 1}}, "line.count is 1"),
        ({"line": {"from": [0, 0, 0], "to": [0, 0, 0]}}, "line.count is missing"),
        ({"waypoints": [{"position": [0.4, -0.1, 0.2]}]}, "exactly one of waypoints, line"),
        ({"path_objective": "mean"}, "path_objective 'mean'"),
        ({"max_joint_step": -1}, "max_joint_step[0] is -1.0"),
        ({"max_joint_step": [0.1, 0.2]}, "max_joint_step has 2 values"),
        ({"wrench": [0, 0, "x", 0, 0, 0]}, "wrench[2] is 'x'"),
        ({"connect_start": "yes"}, "connect_start is 'yes'"),
        ({"q_start": [0.0] * 3}, "q_init has 3 values"),
        ({"robot": {"model": "nope"}}, "'nope' is not a shipped robot model"),
        ({"zeta1": "big"}, "zeta1 is 'big'"),
    ],
)
def test_bad_path_files_name_the_key(tmp_path, capsys, change, needle):
    d = dict(BASE, **change)
    assert cli.main(["path", write(tmp_path, d)]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err, err


def test_bad_waypoint_entries_name_the_index(tmp_path, capsys):
    d = dict(BASE)
    del d["line"]
    d["waypoints"] = [{"position": [0.4, -0.1, 0.2]}, {"position": [0.4, -0.1], "wrench": [0] * 6}]
    assert cli.main(["path", write(tmp_path, d)]) == 2
    assert "waypoints[1].position must have 3 values" in capsys.readouterr().err
    d["waypoints"] = [{"position": [0.4, -0.1, 0.2], "fixed_axes": [1, 1, 1, 1, 1, 2]}]
    assert cli.main(["path", write(tmp_path, d)]) == 2
    err = capsys.readouterr().err
    assert "waypoints[0]: fixed_axes[5] (rz) is" in err and "must be 0/1" in err
    del d["orientation"]
    d["waypoints"] = [{"position": [0.4, -0.1, 0.2]}]
    assert cli.main(["path", write(tmp_path, d)]) == 2
    assert "waypoints[0].orientation is missing" in capsys.readouterr().err


def test_unreachable_path_exits_1_and_loads_waypoints(tmp_path, capsys):
    d = dict(BASE, line={"from": [0.4, -0.1, 0.2], "to": [3.4, -0.1, 0.2], "count": 4})
    assert cli.main(["path", write(tmp_path, d), "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "UNREACHABLE" and out["message"].startswith("waypoint 2 of 4")
    model, pt = load_path_file(YUMI_EDGE)
    assert pt.n == 41 and pt.path_objective == "sum" and model.nq == 7


def test_progress_bar_draws_on_one_line():
    import io

    from loadopt_ros.cli.path import ProgressBar
    from loadopt_ros.path import Progress

    s = io.StringIO()
    bar = ProgressBar(s)
    bar(Progress(5, 10, 12.5, 0.25, "candidates"))
    bar(Progress(10, 10, 11.0, 0.5, "done"))
    out = s.getvalue()
    assert out.startswith("\r[" + "#" * 15 + "." * 15 + "] 5/10 candidates best 12.5")
    assert out.count("\r") == 2 and out.endswith("\n") and "10/10" in out


def _stderr_on_a_terminal(argv):
    """Run ``loadopt`` with stderr on a pseudo-terminal; returns (exit code, what it wrote)."""
    import pty
    import subprocess
    import sys

    master, slave = pty.openpty()
    proc = subprocess.run(
        [sys.executable, "-m", "loadopt_ros.cli", *argv],
        stdout=subprocess.DEVNULL,
        stderr=slave,
        timeout=120,
    )
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 65536)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return proc.returncode, b"".join(chunks).decode()


def test_progress_bar_only_on_a_terminal_and_not_with_quiet(tmp_path):
    path = write(tmp_path, BASE)
    code, err = _stderr_on_a_terminal(["path", path])
    assert code == 0 and "[" + "#" * 30 + "] 3/3" in err, err
    code, err = _stderr_on_a_terminal(["path", path, "--quiet"])
    assert code == 0 and err == "", err


def test_path_file_round_trip_gives_the_same_path(tmp_path):
    from loadopt_ros.path import solve_path
    from loadopt_ros.path.pathfile import path_to_dict

    model, pt = load_path_file(YUMI_EDGE)
    again_path = tmp_path / "again.yaml"
    again_path.write_text(yaml.safe_dump(path_to_dict(model, pt), sort_keys=False))
    model2, pt2 = load_path_file(again_path)
    assert pt2.n == pt.n and model2.joint_names == model.joint_names
    for a, b in zip(pt.tasks, pt2.tasks):
        assert np.array_equal(a.position, b.position) and np.array_equal(a.wrench, b.wrench)
        assert np.array_equal(a.orientation, b.orientation) and np.array_equal(a.q_init, b.q_init)
    assert np.array_equal(pt.max_joint_step, pt2.max_joint_step)
    r1, r2 = solve_path(model, pt), solve_path(model2, pt2)
    assert r1.success and np.array_equal(r1.q, r2.q)


def test_too_many_waypoints_is_refused(tmp_path, capsys):
    d = dict(BASE, line={"from": [0, 0, 0], "to": [1, 0, 0], "count": 10**6})
    assert cli.main(["path", write(tmp_path, d)]) == 2
    assert "line.count is 1000000: at most 5000" in capsys.readouterr().err
