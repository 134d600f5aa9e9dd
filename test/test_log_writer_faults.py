"""The solve log under faults and limits (attack items #3, #9, #13 of docs/reliability.md): a
full disk never tears the file (mcap's reader, rosbags and the project's reader all open it),
rotation names never collide, a total-size cap on the folder, and a bound on what one request can
put into the log."""

import contextlib
import errno
import os
import subprocess
import tempfile
from pathlib import Path

import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys.msg import normalize_msgtype

from loadopt_ros import solve_log
from loadopt_ros.solve_log import SOLVE_RECORD_TYPE, SolveLog, read_solve_log

from test_solve_log import PARAMS, TASK, log_solves, make_request, make_response


def solves_by_every_reader(path):
    """(mcap make_reader, rosbags AnyReader, read_solve_log) counts of the SolveRecords."""
    with open(path, "rb") as f:
        theirs = sum(
            1
            for schema, _c, _m in make_reader(f).iter_messages()
            if schema.name == SOLVE_RECORD_TYPE
        )
    with AnyReader([Path(path)]) as reader:
        rosbags = 0
        for con, _t, raw in reader.messages():
            msg = reader.deserialize(raw, normalize_msgtype(con.msgtype))
            rosbags += con.msgtype == SOLVE_RECORD_TYPE and msg.sequence_number > 0
    own = read_solve_log(path)
    return theirs, rosbags, len(own.solves), own


@contextlib.contextmanager
def small_disk(size="200k"):
    """A folder on a tmpfs of ``size`` (mounted as root, unmounted afterwards); None when this
    process may not mount (then the caller simulates the full disk)."""
    folder = Path(tempfile.mkdtemp(prefix="loadopt-full-"))
    mounted = False
    try:
        r = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
            capture_output=True,
        )
        mounted = r.returncode == 0
        yield folder if mounted else None
    finally:
        if mounted:
            subprocess.run(["umount", str(folder)], check=True)
        os.rmdir(folder)


def half_then_full(calls_before):
    """A _pwrite that works ``calls_before`` times, then writes half its data and fails with
    ENOSPC on the rest (what a filling disk does)."""
    state = {"n": 0}

    def pwrite(fd, data, offset):
        state["n"] += 1
        if state["n"] <= calls_before:
            return os.pwrite(fd, data, offset)
        if len(data) > 1 and state["n"] == calls_before + 1:
            return os.pwrite(fd, data[: len(data) // 2], offset)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    return pwrite


def fill_until_it_fails(log, limit=10_000):
    """Log solves until one is refused; returns how many were logged."""
    for i in range(limit):
        ok = log.log_solve(
            make_request(i),
            make_response(i),
            (["j1", "j2"], [0.1, 0.2]),
            "request.initial",
            dict(TASK, index=i, pad="x" * 3000),
            {"evaluations": i, "status": 0},
            "m0",
        )
        if not ok:
            return i
    raise AssertionError("the disk never filled")


def test_full_disk_leaves_a_file_every_reader_opens(monkeypatch):
    with small_disk() as folder:
        if folder is None:  # no mount here: the same fault, injected
            folder = Path(tempfile.mkdtemp(prefix="loadopt-full-sim-"))
            monkeypatch.setattr(solve_log.files, "_pwrite", half_then_full(30))
        log = SolveLog(folder, fsync=True)
        assert log.log_model("m0", "<robot/>", PARAMS), log.message
        logged = fill_until_it_fails(log)
        assert logged >= 3 and not log.ok
        assert "No space left on device" in log.message
        log.close()  # nothing more is written, nothing raises
        theirs, rosbags, own, contents = solves_by_every_reader(log.path)
        assert theirs == rosbags == own == logged
        assert [s.sequence_number for s in contents.solves] == list(range(1, logged + 1))


def test_a_torn_write_is_cut_back_to_the_last_solve(tmp_path, monkeypatch):
    log = SolveLog(tmp_path)
    log.log_model("m0", "<robot/>", PARAMS)
    log_solves(log, 3)
    size = log.path.stat().st_size
    monkeypatch.setattr(solve_log.files, "_pwrite", half_then_full(0))
    assert fill_until_it_fails(log) == 0
    assert log.path.stat().st_size == size  # the half-written chunk is gone
    assert solves_by_every_reader(log.path)[:3] == (3, 3, 3)


def test_a_failed_summary_at_close_keeps_the_file_readable(tmp_path, monkeypatch):
    log = SolveLog(tmp_path)
    log.log_model("m0", "<robot/>", PARAMS)
    log_solves(log, 4)
    monkeypatch.setattr(solve_log.files, "_pwrite", half_then_full(0))
    log.close()
    assert log.status == "failed" and "No space left" in log.message
    assert solves_by_every_reader(log.path)[:3] == (4, 4, 4)


def test_rotation_names_never_collide(tmp_path):
    """Three log-parameter changes in one second (three writers of one process), each rotating:
    every file has its own name, none fails."""
    logs = [SolveLog(tmp_path, max_file_bytes=4000) for _ in range(3)]
    for log in logs:
        assert log.ok, log.message
        log.log_model("m0", "<robot>" + "x" * 2000 + "</robot>", PARAMS)
        log_solves(log, 4)
        assert log.ok, log.message
    for log in logs:
        log.close()
    paths = [p for log in logs for p in log.paths]
    assert len(paths) == len(set(paths)) >= 6
    assert sorted(paths) == sorted(tmp_path.glob("*.mcap"))
    assert len(read_solve_log(tmp_path).solves) == 12


def test_total_size_cap_removes_the_oldest_files_first(tmp_path):
    foreign = [tmp_path / "notes.txt", tmp_path / "other_robot.mcap"]
    for f in foreign:
        f.write_bytes(b"z" * 50_000)  # not this writer's pattern: never touched
    # sizes relative to one closed file of one solve (mostly the schemas, which grow with the
    # interfaces): files rotate at that size, the cap is three of them, 80 solves overflow it
    probe_dir = tmp_path / "probe"
    with SolveLog(probe_dir) as probe:
        probe.log_model("m0", "<robot/>", PARAMS)
        log_solves(probe, 1)
    one = next(probe_dir.glob("*.mcap")).stat().st_size
    cap, max_file = 3 * one, one
    log = SolveLog(tmp_path, max_file_bytes=max_file, max_total_bytes=cap)
    log.log_model("m0", "<robot/>", PARAMS)
    for i in range(80):
        log_solves(log, 1, offset=i)
        own = [p for p in tmp_path.glob("loadopt_*.mcap")]
        assert sum(p.stat().st_size for p in own) <= cap + max_file  # a rotation may be pending
        if log.path is not None:
            assert log.path.exists()
    log.close()
    kept = sorted(tmp_path.glob("loadopt_*.mcap"), key=lambda p: p.stat().st_mtime_ns)
    assert sum(p.stat().st_size for p in kept) <= cap
    assert log.removed and all(not p.exists() for p in log.removed)
    assert log.removed == log.paths[: len(log.removed)]  # oldest first
    assert kept == log.paths[len(log.removed) :]
    assert all(f.stat().st_size == 50_000 for f in foreign)
    seqs = [s.sequence_number for s in read_solve_log(*kept).solves]
    assert seqs == list(range(seqs[0], 81))  # the newest solves are kept, in order


def test_a_huge_request_is_logged_summarised(tmp_path):
    """10^6 joint weights (attack item #13 put 8 MB into the log): the solve is logged within the
    bound, flagged, and both readers read it."""
    log = SolveLog(tmp_path, max_record_bytes=256_000)
    log.log_model("m0", "<robot/>", PARAMS)
    before = log.path.stat().st_size
    req = make_request()
    req.joint_weights = [1.0] * 1_000_000
    req.joint_weight_names = ["j"] * 1_000_000
    res = make_response()
    res.message = "m" * 700_000
    assert log.log_solve(req, res, None, "ik seeds", None, {"status": 11}, "m0"), log.message
    log_solves(log, 1, offset=1)  # a normal solve after it is logged whole
    log.close()
    assert log.path.stat().st_size - before < 256_000 + 20_000
    theirs, rosbags, own, contents = solves_by_every_reader(log.path)
    assert theirs == rosbags == own == 2
    big, normal = contents.solves
    cut = big.stats["log_truncated"]
    assert cut["request.joint_weights"] == 1_000_000
    assert cut["request.joint_weight_names"] == 1_000_000
    assert cut["response.message"] == 700_000
    assert len(big.request.joint_weights) == solve_log.definitions.RECORD_MAX_ITEMS
    assert len(big.response.message) == solve_log.definitions.RECORD_MAX_CHARS
    assert "log_truncated" not in normal.stats and normal.task == dict(TASK, index=1)


@pytest.mark.parametrize("bad", [0, 1])
def test_a_full_disk_at_the_first_write_switches_logging_off(tmp_path, monkeypatch, bad):
    monkeypatch.setattr(solve_log.files, "_pwrite", half_then_full(bad))
    log = SolveLog(tmp_path)
    if bad:
        assert log.ok
        assert log.log_model("m0", "<robot/>", PARAMS) is False
    assert not log.ok and "No space left" in log.message
    log.close()
