"""``loadopt study --resume`` after a kill -9 of the driver finishes the rest, and the final file
equals an uninterrupted run; the CLI end to end (plot, Ctrl-C)."""

import os
import signal
import subprocess
import sys
import time


from loadopt_ros.study import RunSettings, load_study, run_study
from test_study_common import small_study, write_study

CLI = [sys.executable, "-m", "loadopt_ros.cli"]


def _env():
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
    env.pop("RAY_ADDRESS", None)
    return env


def _parts(out) -> list:
    d = str(out) + ".parts"
    return (
        [f for f in os.listdir(d) if f.startswith("part-") and f.endswith(".parquet")]
        if os.path.isdir(d)
        else []
    )


def _end_session(proc):
    """SIGKILL the process group of ``proc`` (its own session: the driver and its local Ray)."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        pass


def _start(args, log):
    return subprocess.Popen(
        CLI + args, stdout=log, stderr=subprocess.STDOUT, env=_env(), start_new_session=True
    )


def _wait_for_parts(proc, out, n, timeout=180.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if len(_parts(out)) >= n:
            return
        time.sleep(0.02)
    raise AssertionError(f"driver exited ({proc.poll()}) or timed out before {n} part files")


def test_resume_after_kill_9_equals_uninterrupted_run(tmp_path):
    study_path = write_study(tmp_path, small_study(nu=5, nv=4))  # 80 tasks
    n_tasks = load_study(study_path).n_tasks
    out = tmp_path / "out.parquet"
    args = [
        "study",
        study_path,
        "--output",
        str(out),
        "--workers",
        "2",
        "--chunk",
        "2",
        "--no-progress",
    ]
    with open(tmp_path / "run1.log", "w") as log:
        proc = _start(args, log)
        try:
            _wait_for_parts(proc, out, 5)
            os.kill(proc.pid, signal.SIGKILL)  # the driver only
            proc.wait(10)
        finally:
            _end_session(proc)  # its Ray processes
    done_before = len(_parts(out))
    assert proc.returncode == -signal.SIGKILL
    assert not out.exists() and 5 <= done_before < n_tasks // 2
    with open(tmp_path / "run2.log", "w") as log:
        proc = _start(args + ["--resume"], log)
        try:
            assert proc.wait(300) == 0, (tmp_path / "run2.log").read_text()
        finally:
            _end_session(proc)
    text = (tmp_path / "run2.log").read_text()
    resumed = int(text.split(" resumed)")[0].rsplit("(", 1)[1])
    assert resumed >= 2 * done_before and f"solved {n_tasks - resumed} tasks" in text, text
    assert not os.path.exists(str(out) + ".parts")
    run_study(
        load_study(study_path), tmp_path / "full.parquet", RunSettings(workers=0, progress=False)
    )
    assert out.read_bytes() == (tmp_path / "full.parquet").read_bytes()


def test_cli_run_summary_and_plot(tmp_path):
    study_path = write_study(tmp_path, small_study(nu=3, nv=3, objectives=["max", "force"]))
    out = tmp_path / "o.parquet"
    r = subprocess.run(
        CLI + ["study", study_path, "--output", str(out), "--workers", "0"],
        capture_output=True,
        text=True,
        env=_env(),
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0].startswith("study test_plate: 36 tasks = ")
    assert "force: best task" in r.stdout and (tmp_path / "o.summary.json").exists()
    r = subprocess.run(
        CLI + ["study", "plot", str(out), "--output", str(tmp_path / "img")],
        capture_output=True,
        text=True,
        env=_env(),
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    pngs = sorted(os.listdir(tmp_path / "img"))
    assert pngs == ["map_robot_base.png", "placements.png"]
    for p in pngs:
        assert (tmp_path / "img" / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = subprocess.run(
        CLI + ["study", "plot", study_path, "--output", str(tmp_path / "x")],
        capture_output=True,
        text=True,
        env=_env(),
        timeout=120,
    )
    assert r.returncode == 2 and "is not a Parquet file" in r.stderr
    assert "Traceback" not in r.stderr


def test_ctrl_c_keeps_finished_tasks(tmp_path):
    study_path = write_study(tmp_path, small_study(nu=5, nv=4))
    out = tmp_path / "out.parquet"
    with open(tmp_path / "run.log", "w") as log:
        proc = _start(
            ["study", study_path, "--output", str(out), "--workers", "0", "--no-progress"], log
        )
        try:
            _wait_for_parts(proc, out, 2)
            os.kill(proc.pid, signal.SIGINT)
            assert proc.wait(60) == 130
        finally:
            _end_session(proc)
    assert "rerun with --resume" in (tmp_path / "run.log").read_text()
    assert len(_parts(out)) >= 2 and not out.exists()


def test_unreachable_address_is_a_clear_error(tmp_path):
    import socket

    with socket.socket() as s:  # a loopback port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    study_path = write_study(tmp_path, small_study(nu=2, nv=1))
    r = subprocess.run(
        CLI
        + [
            "study",
            study_path,
            "--output",
            str(tmp_path / "o.parquet"),
            "--address",
            f"127.0.0.1:{port}",
        ],
        capture_output=True,
        text=True,
        env=_env(),
        timeout=120,
    )
    assert r.returncode == 2, r.stderr
    assert f"cannot reach the Ray cluster at --address 127.0.0.1:{port}" in r.stderr
    assert "Traceback" not in r.stderr
    assert not os.path.exists(tmp_path / "o.parquet.parts")


def test_node_does_not_import_ray_or_pyarrow():
    code = (
        "import sys, loadopt_ros.ros.node, loadopt_ros.cli; "
        "bad = [m for m in ('ray', 'pyarrow') if m in sys.modules]; print(bad); "
        "sys.exit(1 if bad else 0)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
