"""Every bash and python code block of README.md and docs/*.md runs, and the repository cites no
issue tracker it does not have.

Blocks run in a temporary copy of the repository's tracked files (outputs such as Parquet files
land there), with ``HOME`` a temporary folder (``~`` and the node's default log folder stay out of
the user's home), ``source env.sh`` first (the venv of this checkout), and this test run's private
``ROS_DOMAIN_ID`` on loopback (test/conftest.py). A block may be preceded by HTML comments that
say how to run it (invisible in the rendered page):

- ``<!-- docs-test: skip: REASON -->``: not run, reported as skipped with the reason (needs a ROS
  workspace, a real network or cluster, or runs for minutes);
- ``<!-- docs-test: setup: SHELL -->``: run first (e.g. copy a fixture log to the name the
  block reads);
- ``<!-- docs-test: node: ARGS -->``: a ``loadopt_node ARGS`` runs in the background while the
  block runs (client examples), stopped with SIGINT afterwards;
- ``<!-- docs-test: servers: SECONDS -->``: each line runs on its own; one still running after
  SECONDS is a server (the node) and passes if it printed ``ready:``, then gets SIGINT;
- ``<!-- docs-test: timeout: SECONDS -->``: the block's limit (default ``DEFAULT_TIMEOUT``).

A block fails when it exits non-zero, prints a Python traceback, or runs past its limit.
"""

import os
import re
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
DEFAULT_TIMEOUT = 120.0
RUNNABLE = ("bash", "python")
FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```[ \t]*$", re.S | re.M)
MARKER = re.compile(r"<!--\s*docs-test:\s*(\w+)\s*(?::\s*(.*?))?\s*-->", re.S)
TRACKER = re.compile(r"\bissues?\s+#?\d", re.I)


def blocks():
    """[(id, language, code, {marker: value})] of every runnable fenced block."""
    out = []
    for doc in DOCS:
        text = doc.read_text(encoding="utf-8")
        for m in FENCE.finditer(text):
            lang, code = m.group(1), m.group(2)
            if lang not in RUNNABLE:
                continue
            line = text[: m.start()].count("\n") + 1
            before = text[: m.start()].rstrip("\n").split("\n")
            markers = {}
            while before and MARKER.fullmatch(before[-1].strip()):
                key, value = MARKER.fullmatch(before.pop().strip()).groups()
                markers[key] = value or ""
            out.append((f"{doc.relative_to(REPO)}:{line}", lang, code, markers))
    return out


BLOCKS = blocks()


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A copy of the tracked files, this checkout's env.sh, a home folder."""
    root = tmp_path_factory.mktemp("docs") / "repo"
    files = subprocess.run(
        ["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True
    ).stdout.split(b"\0")
    for f in filter(None, files):
        src, dst = REPO / f.decode(), root / f.decode()
        if src.is_file():
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)
    shutil.copy2(REPO / "env.sh", root / "env.sh")
    home = root.parent / "home"
    home.mkdir()
    return root, home


def _env(home: Path) -> dict:
    env = dict(os.environ, HOME=str(home), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("ROS_LOG_DIR", None)
    env["MPLBACKEND"] = "Agg"
    return env


def _script(lang: str, code: str) -> str:
    if lang == "python":
        return "source env.sh\npython - <<'DOCS_TEST_PY'\n" + code + "DOCS_TEST_PY\n"
    return "set -e\nsource env.sh\n" + code


def _run(script: str, cwd: Path, env: dict, timeout: float):
    proc = subprocess.Popen(
        ["bash", "-c", script],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        out, _ = proc.communicate(timeout=timeout)
        return proc.returncode, out, False
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            out, _ = proc.communicate()
        return proc.returncode, out, True


def _check(name, rc, out, timed_out, limit):
    assert not timed_out, f"{name}: still running after {limit} s:\n{out[-3000:]}"
    assert rc == 0, f"{name}: exit code {rc}:\n{out[-3000:]}"
    assert "Traceback (most recent call last)" not in out, f"{name}:\n{out[-3000:]}"


def _servers(name, code, cwd, env, seconds):
    """Each command line on its own: it ends with exit code 0, or it is a server that prints
    ``ready:`` within ``seconds`` (then it gets SIGINT and must stop with exit code 0)."""
    lines = [ln for ln in code.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    for ln in lines:
        if ln.strip() == "source env.sh":
            continue
        log = cwd.parent / "server.log"
        with open(log, "w") as f:
            proc = subprocess.Popen(
                ["bash", "-c", _script("bash", ln + "\n")],
                cwd=cwd,
                env=env,
                stdout=f,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
            deadline = time.monotonic() + seconds
            while proc.poll() is None and time.monotonic() < deadline:
                if "ready:" in log.read_text():
                    break
                time.sleep(0.2)
            server = proc.poll() is None
            if server:
                os.killpg(proc.pid, signal.SIGINT)
                try:
                    proc.wait(15)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
        out = log.read_text()
        if server:
            assert "ready:" in out, (
                f"{name}: {ln!r} never said ready: in {seconds} s:\n{out[-3000:]}"
            )
        _check(f"{name}: {ln!r}", proc.returncode, out, False, seconds)


@pytest.mark.parametrize("block", BLOCKS, ids=[b[0] for b in BLOCKS])
def test_doc_block_runs(block, workdir):
    name, lang, code, markers = block
    if "skip" in markers:
        pytest.skip(markers["skip"] or "marked skip")
    root, home = workdir
    env = _env(home)
    if "setup" in markers:
        rc, out, _ = _run(_script("bash", markers["setup"] + "\n"), root, env, 60)
        assert rc == 0, f"{name}: setup failed:\n{out}"
    if "servers" in markers:
        _servers(name, code, root, env, float(markers["servers"]))
        return
    node = None
    if "node" in markers:
        node = subprocess.Popen(
            ["bash", "-c", f"source env.sh && exec loadopt_node --ros-args {markers['node']}"],
            cwd=root,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        time.sleep(1.0)
    limit = float(markers.get("timeout", DEFAULT_TIMEOUT))
    try:
        rc, out, timed_out = _run(_script(lang, code), root, env, limit)
    finally:
        if node is not None:
            os.killpg(node.pid, signal.SIGINT)
            try:
                node.communicate(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(node.pid, signal.SIGKILL)
                node.communicate()
    _check(name, rc, out, timed_out, limit)


def test_every_runnable_block_is_found_and_skips_say_why():
    assert len(BLOCKS) >= 15
    for name, _lang, _code, markers in BLOCKS:
        if "skip" in markers:
            assert len(markers["skip"]) > 10, f"{name}: a skip needs its reason"


def test_no_issue_tracker_is_cited():
    """The repository has no issue tracker: no 'issue N' in any tracked text file (docs,
    comments, code, tests); say what is meant instead."""
    files = subprocess.run(
        ["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True
    ).stdout.split()
    found = []
    for f in files:
        path = REPO / f
        if path.suffix in (".mcap", ".png", ".parquet", ".stl", ".dae") or not path.is_file():
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            if TRACKER.search(line):
                found.append(f"{f}:{n}: {line.strip()[:100]}")
    assert not found, "\n".join(found)
