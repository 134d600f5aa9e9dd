"""``loadopt solve``: table and JSON output, exit codes, bad task files give a message, not a
traceback."""

import json
from pathlib import Path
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
        "status_code",
        "success",
        "message",
        "joint_names",
        "q",
        "q_initial",
        "tau",
        "cost",
        "initial_cost",
        "worst_cost",
        "reduction",
        "utilization",
        "force_scale",
        "pose_error",
        "solve_time",
        "solve_time_s",  # the same, under the key `loadopt path --json` uses
        "evaluations",
        "min_distance",  # the collision report
        "closest_pair",
        "start_min_distance",
        "start_closest_pair",
        "alternatives",
        "collision_checked",
        "held_joints",  # joints off the chain (none here)
    }
    # solver_rrc.urdf has no <collision> elements: collision (on by default) is not checked
    assert out["collision_checked"] is False
    assert "collision not checked: the robot model has no <collision> geometry" in out["message"]
    assert out["held_joints"] == {}
    assert out["success"] and out["cost"] <= out["initial_cost"]
    assert out["status"] == "SUCCESS" and out["status_code"] == 0  # the srv's STATUS_SUCCESS
    assert len(out["q_initial"]) == len(out["q"]) == len(out["joint_names"])
    assert out["utilization"][0] is None  # unknown effort limit -> null, not NaN
    assert out["solve_time"] > 0 and out["alternatives"] == []
    assert out["solve_time_s"] == out["solve_time"]
    assert cli.main(["solve", path]) == 0
    table = capsys.readouterr().out
    assert "status:" in table and "j_wrist" in table


def test_utilisation_is_a_fraction_in_json_table_and_srv(tmp_path, capsys):
    """One convention: |tau_i| / tau_max_i as a fraction (1 = at the limit), recomputed here from
    the printed loads and the URDF's effort limits."""
    from loadopt_interfaces.srv import ComputeBestConfiguration
    from loadopt_ros.ros import conversions
    from loadopt_ros.search import solve
    from loadopt_ros.taskfile import load_task_file

    path = write(tmp_path, base_dict())
    assert cli.main(["solve", path, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    model, task = load_task_file(path)
    limits = model.effort_limit
    for u, tau, limit in zip(out["utilization"], out["tau"], limits):
        if u is not None:
            assert u == pytest.approx(abs(tau) / limit, rel=1e-12)
    assert cli.main(["solve", path]) == 0
    lines = capsys.readouterr().out.splitlines()
    head = next(i for i, ln in enumerate(lines) if ln.startswith("joint"))
    assert lines[head].split()[-1] == "util"
    rows = [ln.split() for ln in lines[head + 1 : head + 1 + len(out["q"])]]
    assert [r[0] for r in rows] == out["joint_names"]
    for row, u in zip(rows, out["utilization"]):
        if u is None:
            assert row[-1] == "-"
        else:
            assert float(row[-1]) == pytest.approx(u, abs=5e-4)
    from builtin_interfaces.msg import Time

    resp = conversions.fill_response(
        ComputeBestConfiguration.Response(), solve(model, task), Time()
    )
    assert [v for v in resp.utilization if v == v] == pytest.approx(
        [u for u in out["utilization"] if u is not None], rel=1e-9
    )


def test_replay_into_a_closed_pipe_is_quiet(tmp_path):
    """`loadopt replay LOG | head -1`: the reader closes the pipe after one line; the command
    stops without a traceback or an 'internal error'."""
    logs = " ".join(
        os.path.join(ROOT, "test", "data", f"{r}.mcap") for r in ("gantry", "yumi_right", "yumi")
    )
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env["PYTHONUNBUFFERED"] = "1"  # every line is written at once: the pipe breaks mid-run
    cmd = f"{sys.executable} -m loadopt_ros.cli replay {logs} | head -1"
    r = subprocess.run(
        ["bash", "-o", "pipefail", "-c", cmd], capture_output=True, text=True, env=env, timeout=120
    )
    assert r.stdout.startswith("solve 1 ") and r.stdout.count("\n") == 1
    assert "internal error" not in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert r.returncode in (0, cli.EXIT_PIPE)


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


def test_a_closed_stdout_is_exit_141_without_a_message(monkeypatch, capsys):
    class ClosedPipe:
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

        def flush(self):
            pass

        def fileno(self):
            return os.open(os.devnull, os.O_WRONLY)

    monkeypatch.setattr(sys, "stdout", ClosedPipe())
    code = cli.main(["replay", os.path.join(ROOT, "test", "data", "gantry.mcap")])
    assert code == cli.EXIT_PIPE == 141
    assert capsys.readouterr().err == ""


def test_solver_and_logging_docs_stand_alone():
    """docs/solver.md and docs/logging.md cite no issue tracker (the repository has none) and
    no file outside the repository."""
    import re

    for name in ("solver.md", "logging.md"):
        text = open(os.path.join(ROOT, "docs", name), encoding="utf-8").read()
        assert not re.search(r"\bissue \d", text), name
        assert "../" not in text, name


@pytest.mark.parametrize(
    "verb, text, prefix",
    [
        ("solve", "robot: {model: nope}\n", "loadopt: model error in "),
        ("solve", "robot: {model: yumi}\nbogus: 1\n", "loadopt: invalid task in "),
        ("path", "robot: {model: nope}\n", "loadopt: model error "),
        ("path", "robot: {model: yumi}\nbogus: 1\n", "loadopt: invalid path file "),
    ],
)
def test_solving_verbs_name_bad_input_and_exit_2(tmp_path, capsys, verb, text, prefix):
    """The one end of both solving verbs (cli.common.solve_and_print): the kind of bad input,
    the file, the reason, exit 2, nothing on stdout."""
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert cli.main([verb, str(path)]) == 2
    out = capsys.readouterr()
    assert out.out == ""
    assert out.err.startswith(prefix + str(path) + ": "), out.err
    assert ("nope" in out.err) if "nope" in text else ("bogus" in out.err)


def test_version(capsys):
    """``loadopt --version``: the installed distribution's version, the one setup.py and
    package.xml declare."""
    import re
    import xml.etree.ElementTree as ET

    repo = Path(__file__).resolve().parent.parent
    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0
    declared = ET.parse(repo / "package.xml").getroot().findtext("version")
    assert re.search(r'version="([^"]+)"', (repo / "setup.py").read_text()).group(1) == declared
    assert capsys.readouterr().out.strip() == f"loadopt {declared}"
