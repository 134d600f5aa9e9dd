"""Reliability N15: the project's reader decodes with rosbags' public API (``Decoders``:
``get_types_from_msg`` from each schema's text, ``deserialize_cdr``), not mcap_ros2's private
dynamic decoder. Shown by reading every committed fixture with mcap_ros2 blocked, and by the
decoded requests and responses equalling rosbags AnyReader's, field by field."""

import subprocess
import sys
import textwrap
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.typesys.msg import normalize_msgtype

from loadopt_ros.solve_log import SERVICE_EVENT_TYPE, read_solve_log

REPO = Path(__file__).resolve().parent.parent
FIXTURES = sorted((REPO / "test" / "data").glob("*.mcap")) + sorted(
    (REPO / "test" / "data" / "old_headers").glob("*.mcap")
)


def test_every_fixture_reads_without_mcap_ros2():
    code = textwrap.dedent(
        """
        import sys
        sys.modules["mcap_ros2"] = None  # any import of it fails
        sys.modules["mcap_ros2._dynamic"] = None
        from loadopt_ros.solve_log import read_solve_log
        for f in sys.argv[1:]:
            c = read_solve_log(f)
            print(len(c.solves), len(c.paths), sum(s.request is not None for s in c.solves),
                  len(c.problems))
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", code, *map(str, FIXTURES)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.split("\n")
    for f, line in zip(FIXTURES, lines):
        c = read_solve_log(f)
        expect = f"{len(c.solves)} {len(c.paths)} {sum(s.request is not None for s in c.solves)} 0"
        assert line == expect, (f.name, line, expect)
    assert sum(int(line.split()[0]) for line in lines if line) >= 30


def _ns_dict(ns):
    """A decoded SimpleNamespace message as plain dicts and lists."""
    if hasattr(ns, "__dict__"):
        return {k: _ns_dict(v) for k, v in vars(ns).items()}
    if isinstance(ns, list):
        return [_ns_dict(v) for v in ns]
    return ns


def _rosbags_dict(msg):
    fields = getattr(msg, "__dataclass_fields__", None)
    if fields is None:
        if hasattr(msg, "tolist"):
            return msg.tolist()
        if isinstance(msg, list):
            return [_rosbags_dict(v) for v in msg]
        return msg
    return {k: _rosbags_dict(getattr(msg, k)) for k in fields if k != "__msgtype__"}


def test_decoded_service_events_equal_rosbags_anyreader():
    compared = 0
    for path in FIXTURES:
        contents = read_solve_log(path)
        own = {}
        for s in contents.solves:
            if s.request is not None:
                own[(s.sequence_number, "request")] = _ns_dict(s.request)
            if s.response is not None:
                own[(s.sequence_number, "response")] = _ns_dict(s.response)
        theirs = {}
        with AnyReader([path]) as reader:
            for con, _t, raw in reader.messages():
                if con.msgtype != SERVICE_EVENT_TYPE:
                    continue
                ev = reader.deserialize(raw, normalize_msgtype(con.msgtype))
                for part in ("request", "response"):
                    if getattr(ev, part):
                        key = (ev.info.sequence_number, part)
                        theirs[key] = _rosbags_dict(getattr(ev, part)[0])
        assert own.keys() <= theirs.keys(), path.name
        compared += len(own)
        for key, value in own.items():
            assert repr(value) == repr(theirs[key]), (path.name, key)  # nan == nan here
    assert compared >= 60  # 31 + 2 replayed solves and more: requests and responses
