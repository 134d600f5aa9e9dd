"""The log's schemas as Foxglove / Lichtblick and rosbag2 read them.

- Foxglove's message-definition parser (``@foxglove/rosmsg``, ``parse(text, {ros2: true})``)
  resolves a field type by matching it against the ``MSG:`` headers: a name with a ``/`` must end
  the header exactly, a bare name must end it after a ``/``, and exactly one header may match
  (else "Expected 1 top level type definition for '...' but found 0"). ``foxglove_resolves``
  below is that rule, written here from its description, applied to every schema of the log.
- rosbag2 (rosbag2_cpp ``LocalMessageDefinitionSource``) names each dependency as the field
  spells it, a bare name prefixed with the package of the definition using it, in sorted order,
  depth first. ``expected_definition`` builds the complete text from the installed .msg/.srv
  files with its own small code path; ``ROSBAG2_*`` are texts written by hand in rosbag2's layout
  (the first is rosbag2's own test case).
- The encoder (rosbags' public API) writes the same bytes as mcap_ros2's dynamic encoder.
- A log decoded by independent readers: rosbags AnyReader and mcap's own reader.
"""

import os
import re
from pathlib import Path

import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys.msg import normalize_msgtype

from loadopt_ros.solve_log import (
    MODEL_RECORD_TYPE,
    SERVICE_EVENT_TYPE,
    SOLVE_RECORD_TYPE,
    complete_definition,
    read_solve_log,
    replay,
)
from loadopt_ros.solve_log.definitions import STRING_TYPE, TF_TYPE
from loadopt_ros.solve_log.encoding import Encoders, for_mcap_ros2

from test_solve_log import make_request, make_response

DATA = Path(__file__).resolve().parent / "data"
TYPES = (MODEL_RECORD_TYPE, SERVICE_EVENT_TYPE, SOLVE_RECORD_TYPE)
VIEW_TYPES = (STRING_TYPE, TF_TYPE)  # /robot_description and /tf (solve_log/tf_records.py)
SHIPPED_DEFS = Path(__file__).resolve().parent.parent / "loadopt_ros" / "solve_log" / "interfaces"
SEP = "=" * 80
PRIMITIVE = set(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 "
    "string wstring".split()
)

ROSBAG2_COMPLEX = (  # rosbag2_cpp test_local_message_definition_source.cpp, can_find_msg_deps
    "rosbag2_test_msgdefs/BasicMsg b\n"
    "\n"
    "================================================================================\n"
    "MSG: rosbag2_test_msgdefs/BasicMsg\n"
    "float32 c\n"
)
ROSBAG2_NESTED = (  # a bare name, an array of a type whose own dependency is already listed
    "# a bare name and a nested type\n"
    "BasicMsg first\n"
    "rosbag2_test_msgdefs/ComplexMsg[] nested\n"
    "uint8 KIND=3\n"
    "string note\n"
    "\n"
    "================================================================================\n"
    "MSG: rosbag2_test_msgdefs/BasicMsg\n"
    "float32 c\n"
    "\n"
    "================================================================================\n"
    "MSG: rosbag2_test_msgdefs/ComplexMsg\n"
    "rosbag2_test_msgdefs/BasicMsg b\n"
)


def sections(text):
    """[(header name or None for the root, body)] of a complete definition."""
    out, name, body = [], None, []
    lines = text.split("\n")
    i = 0
    while i < len(lines):
        if lines[i] == SEP and i + 1 < len(lines) and lines[i + 1].startswith("MSG: "):
            out.append((name, "\n".join(body)))
            name, body = lines[i + 1][5:], []
            i += 2
            continue
        body.append(lines[i])
        i += 1
    out.append((name, "\n".join(body)))
    return out


def field_types(body):
    """The complex field types of a .msg body (comments and constants skipped)."""
    types = []
    for line in body.split("\n"):
        line = line.split("#", 1)[0].strip()
        if not line or "=" in "".join(line.split()[1:]):  # empty, or a constant NAME=value
            continue
        typ = re.sub(r"\[.*\]$", "", line.split()[0])
        typ = re.sub(r"<=\d+$", "", typ)
        if typ not in PRIMITIVE:
            types.append(typ)
    return types


def foxglove_resolves(text):
    """Foxglove's rule: every complex field type matches exactly one MSG header. Returns the
    list of problems (empty when the whole definition resolves)."""
    secs = sections(text)
    headers = [name for name, _ in secs if name is not None]
    problems = []
    for owner, body in secs:
        for typ in field_types(body):
            end = typ if "/" in typ else "/" + typ
            matches = [h for h in headers if h.endswith(end)]
            if len(matches) != 1:
                problems.append(f"{owner or 'root'}: {typ!r} matches {matches}")
    return problems


def rosbag2_name(typ, package):
    return typ if "/" in typ else f"{package}/{typ}"


def expected_definition(type_name):
    """The complete definition built here from the interface files (own code path)."""
    share = [Path(p) / "share" for p in os.environ["AMENT_PREFIX_PATH"].split(os.pathsep) if p]
    share.append(Path(__file__).resolve().parent.parent / "srv_defs")  # the source tree
    share.append(SHIPPED_DEFS)  # tf2_msgs, which the ROS wheels lack

    def text_of(name):
        parts = name.split("/")
        pkg, base = parts[0], parts[-1]
        for srv_part in ("_Request", "_Response"):
            if base.endswith(srv_part):
                srv = base[: -len(srv_part)]
                for s in share:
                    for f in (s / pkg / "srv" / f"{srv}.srv", s / "srv" / f"{srv}.srv"):
                        if f.is_file():
                            req, res = f.read_text().split("\n---\n", 1)
                            return (req if srv_part == "_Request" else res).strip("\n") + "\n"
        for s in share:
            for f in (s / pkg / "msg" / f"{base}.msg", s / "msg" / f"{base}.msg"):
                if f.is_file() and (f.parent.parent.name == pkg or s.name == "srv_defs"):
                    return f.read_text()
        raise FileNotFoundError(name)

    pkg, kind, base = type_name.split("/")
    if base.endswith("_Event"):
        srv = base[: -len("_Event")]
        root = (
            f"service_msgs/ServiceEventInfo info\n{pkg}/srv/{srv}_Request[<=1] request\n"
            f"{pkg}/srv/{srv}_Response[<=1] response\n"
        )
    else:
        root = text_of(type_name)
    seen = set()

    def grow(body, package):
        out = body
        for dep in sorted({rosbag2_name(t, package) for t in field_types(body)}):
            if dep not in seen:
                seen.add(dep)
                out += f"\n{SEP}\nMSG: {dep}\n" + grow(text_of(dep), dep.split("/")[0])
        return out

    return grow(root, pkg)


@pytest.mark.parametrize("type_name", TYPES + VIEW_TYPES)
def test_every_header_is_named_as_its_field_spells_it(type_name):
    text = complete_definition(type_name)
    assert text == expected_definition(type_name)
    assert foxglove_resolves(text) == []
    secs = sections(text)
    spelled = {
        rosbag2_name(t, (owner or type_name).split("/")[0])
        for owner, body in secs
        for t in field_types(body)
    }
    headers = [name for name, _ in secs if name is not None]
    assert sorted(headers) == sorted(spelled) and len(set(headers)) == len(headers)
    assert not [h for h in headers if "/msg/" in h]


def test_rosbag2_layout_fixtures_written_by_hand(monkeypatch):
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(DATA / "rosbag2_layout"))
    assert complete_definition("rosbag2_test_msgdefs/msg/ComplexMsg") == ROSBAG2_COMPLEX
    assert complete_definition("rosbag2_test_msgdefs/msg/NestedMsg") == ROSBAG2_NESTED
    assert foxglove_resolves(ROSBAG2_NESTED) == []


def test_the_old_headers_break_the_foxglove_rule_and_the_new_ones_do_not():
    """The fixture recorded before the change (``MSG: pkg/msg/Name`` headers) fails the rule
    exactly as Foxglove reported ("found 0"); today's fixtures pass it for every schema."""
    with open(DATA / "old_headers" / "ur5e_track_2026_12_13.mcap", "rb") as f:
        old = {s.name: s.data.decode() for s in make_reader(f).get_summary().schemas.values()}
    assert any(
        "'service_msgs/ServiceEventInfo' matches []" in p
        for p in foxglove_resolves(old[SERVICE_EVENT_TYPE])
    )
    assert any(
        "'sensor_msgs/JointState' matches []" in p
        for p in foxglove_resolves(old[SOLVE_RECORD_TYPE])
    )
    for robot in ("yumi_right", "yumi", "gantry", "ur5e_track"):
        with open(DATA / f"{robot}.mcap", "rb") as f:
            schemas = make_reader(f).get_summary().schemas.values()
            # the three record types; /robot_description and /tf once re-recorded
            assert set(TYPES) <= {s.name for s in schemas} <= set(TYPES + VIEW_TYPES)
            for s in schemas:
                assert foxglove_resolves(s.data.decode()) == [], (robot, s.name)
                # comment lines aside: the fixtures keep the comments of the interface files
                # they were recorded with (a corrected channel name in a .msg comment)
                logged = _without_comment_lines(s.data.decode())
                assert logged == _without_comment_lines(complete_definition(s.name))


def _without_comment_lines(definition: str) -> str:
    """A message definition without its whole-line ``#`` comments (fields, constants, the
    ``MSG:`` headers and separators stay)."""
    return "\n".join(ln for ln in definition.split("\n") if not ln.lstrip().startswith("#"))


def test_old_logs_stay_readable_and_replay():
    path = DATA / "old_headers" / "ur5e_track_2026_12_13.mcap"
    contents = read_solve_log(path)
    assert contents.complete and len(contents.solves) == 6
    assert contents.solves[3].request.objective == "force"
    outcomes = [replay.replay_solve(s) for s in contents.solves]
    verdicts = [o.verdict for o in outcomes]
    # solve 4 was recorded on another CPU before the tie-break: an equal-cost other optimum
    assert verdicts[3] == replay.EQUIVALENT, outcomes[3].detail
    assert verdicts[5] == replay.SKIPPED and replay.MISMATCH not in verdicts


def test_rosbags_encoder_writes_mcap_ros2_bytes():
    from mcap_ros2._dynamic import serialize_dynamic

    from loadopt_ros.solve_log.encoding import message_to_dict

    enc = Encoders()
    req, res = make_request(3), make_response(3)
    res.utilization = [0.25, float("nan")]
    values = {
        SERVICE_EVENT_TYPE: {
            "info": {
                "event_type": 1,
                "stamp": {"sec": 5, "nanosec": 7},
                "sequence_number": 9,
                "client_gid": list(range(16)),
            },
            "request": [message_to_dict(req)],
            "response": [message_to_dict(res)],
        },
        SOLVE_RECORD_TYPE: {
            "stamp": {"sec": 1, "nanosec": 2},
            "sequence_number": 3,
            "model_id": "m0",
            "start": {
                "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
                "name": ["a", "b"],
                "position": [0.5, -1 / 3],
                "velocity": [],
                "effort": [],
            },
            "start_source": "ik seeds",
            "task": "{}",
            "status": 2,
            "success": True,
            "cost": 1.25,
            "evaluations": 77,
            "solve_time": 0.5,
            "time_budget": 1.0,
            "stats": "{}",
        },
        MODEL_RECORD_TYPE: {
            "stamp": {"sec": 1, "nanosec": 2},
            "model_id": "m0",
            "node_name": "/n",
            "urdf": "<robot name='ü'/>",
            "parameters": "a: 1\n",
        },
    }
    for type_name, value in values.items():
        name, text = for_mcap_ros2(type_name, complete_definition(type_name))
        reference = serialize_dynamic(name, text)[name](value)
        assert enc.encode(type_name, value) == bytes(reference), type_name


def test_a_log_decoded_by_independent_readers():
    """The closing figure: every message of a node-written log decoded by rosbags, every record
    and schema read by mcap's own reader, and every schema passing the Foxglove rule."""
    path = DATA / "yumi_right.mcap"
    counts = {}
    with AnyReader([path]) as reader:
        for con, _t, raw in reader.messages():
            msg = reader.deserialize(raw, normalize_msgtype(con.msgtype))
            counts[con.msgtype] = counts.get(con.msgtype, 0) + 1
            if con.msgtype == SERVICE_EVENT_TYPE and msg.request:
                assert len(msg.request[0].fixed_axes) == 6
            if con.msgtype == SOLVE_RECORD_TYPE:
                assert msg.model_id
    records = {k: v for k, v in counts.items() if k in TYPES}
    assert records == {MODEL_RECORD_TYPE: 1, SERVICE_EVENT_TYPE: 16, SOLVE_RECORD_TYPE: 8}
    assert set(counts) <= set(TYPES + VIEW_TYPES)  # a fixture recorded with /tf has those too
    total = sum(counts.values())
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary.statistics.message_count == total
        for schema in summary.schemas.values():
            assert schema.encoding == "ros2msg" and foxglove_resolves(schema.data.decode()) == []
        assert sum(1 for _ in reader.iter_messages()) == total
