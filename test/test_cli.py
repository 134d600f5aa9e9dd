"""``loadopt solve``: table and JSON output, exit codes, bad task files give a message, not a
traceback."""

import json
import os
import subprocess
import sys

import pytest
import yaml

from loadopt_ros import cli

from test_taskfile import base_dict

from solver_common import DATA

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def write(tmp_path, d, name="task.yaml"):
    d = dict(d)
    d["robot"] = dict(d["robot"], urdf=os.path.join(DATA, "solver_rrc.urdf"))
    path = tmp_path / name
    path.write_text(yaml.safe_dump(d))
    return str(path)


def run(*args):
    """The console script as a user runs it (a subprocess, so that a traceback would show)."""
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run(
        [sys.executable, "-m", "loadopt_ros.cli", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )


def test_solve_json_and_table(tmp_path, capsys):
    path = write(tmp_path, base_dict())
    assert cli.main(["solve", path, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {
        "status",
        "success",
        "message",
        "joint_names",
        "q",
        "tau",
        "cost",
        "initial_cost",
        "worst_cost",
        "reduction",
        "utilization",
        "force_scale",
        "pose_error",
        "solve_time_s",
        "evaluations",
        "min_distance",  # issue 14: the collision report
        "closest_pair",
        "start_min_distance",
        "start_closest_pair",
    }
    assert out["success"] and out["cost"] <= out["initial_cost"]
    assert out["utilization"][0] is None  # unknown effort limit -> null, not NaN
    assert cli.main(["solve", path]) == 0
    table = capsys.readouterr().out
    assert "status:" in table and "j_wrist" in table


def bad(d, what):
    if what == "frame":
        d["robot"]["tcp_frame"] = "tool0"
    elif what == "joint":
        d["robot"]["locked_joints"] = {"elbow": 0.0}
    elif what == "length":
        d["wrench"] = [0, 0, 1]
    elif what == "nan":
        d["pose"]["position"] = [0.1, float("nan"), 0.0]
    elif what == "quaternion":
        d["pose"]["orientation"] = [0, 0, 0, 0]
    elif what == "unreachable":
        d["pose"]["position"] = [5.0, 0.0, 0.0]
    return d


@pytest.mark.parametrize(
    "what, text",
    [
        ("frame", "tool0"),
        ("joint", "elbow"),
        ("length", "wrench"),
        ("nan", "pose.position[1]"),
        ("quaternion", "zero quaternion"),
        ("unreachable", "no admissible configuration"),
    ],
)
def test_bad_task_file_exits_nonzero_with_message(tmp_path, what, text):
    path = write(tmp_path, bad(base_dict(), what))
    r = run("solve", path)
    assert r.returncode != 0
    assert text in r.stdout + r.stderr
    assert "Traceback" not in r.stdout + r.stderr


def test_unreadable_file(tmp_path):
    r = run("solve", str(tmp_path / "nope.yaml"))
    assert r.returncode == 2 and "nope.yaml" in r.stderr and "Traceback" not in r.stderr
