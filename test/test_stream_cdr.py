"""The follow streams' readers: stream_cdr (the bytes of PoseStamped, WrenchStamped and
JointState) against
rclpy's own serialization, the fallback for bytes it does not recognise, the bytes Fast DDS
delivers, and follow_streams' arrival time."""

import struct
import time
from typing import Any, List

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from loadopt_ros.ros.follow_streams import LatestMessage, arrival_time
from loadopt_ros.ros.stream_cdr import (
    SLACK,
    JointFields,
    UndecodableMessage,
    _fields,
    _joint_fields,
    decode,
    joint_fields,
    pose_fields,
    wrench_fields,
)

FRAMES = ["", "a", "ab", "abc", "abcd", "tool0", "yumi_body", "yumi_tcp_r_01", "/base", "é_frame"]


def _pose(frame: str, v: np.ndarray) -> PoseStamped:
    m = PoseStamped()
    m.header.frame_id, m.header.stamp.sec, m.header.stamp.nanosec = frame, 17, 123456789
    p, o = m.pose.position, m.pose.orientation
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = (float(x) for x in v)
    return m


def _wrench(frame: str, v: np.ndarray) -> WrenchStamped:
    m = WrenchStamped()
    m.header.frame_id = frame
    f, t = m.wrench.force, m.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = (float(x) for x in v)
    return m


@pytest.mark.parametrize("frame", FRAMES)
def test_pose_and_wrench_bytes_match_rclpy(frame: str) -> None:
    rng = np.random.default_rng(len(frame))
    for _ in range(20):
        v = rng.normal(size=7) * 10.0 ** rng.integers(-300, 300, size=7)
        data = serialize_message(_pose(frame, v))
        assert _fields(data, 7) is not None  # the fast path, not the fallback
        assert pose_fields(data, PoseStamped) == (frame, tuple(v))
        w = v[:6]
        data = serialize_message(_wrench(frame, w))
        assert _fields(data, 6) is not None
        assert wrench_fields(data, WrenchStamped) == (frame, tuple(w))


def test_special_values_pass_unchanged() -> None:
    v = np.array([np.nan, np.inf, -np.inf, -0.0, 5e-324, 1.7976931348623157e308, 1.0])
    frame, got = pose_fields(serialize_message(_pose("f", v)), PoseStamped)
    assert frame == "f"
    assert np.array_equal(np.array(got), v, equal_nan=True)
    assert np.signbit(got[3])


def test_big_endian_bytes() -> None:
    """CDR big-endian (encapsulation 00 00), written here by hand from the layout."""
    v = (1.25, -2.5, 3.0, 0.0, 0.0, 0.6, 0.8)
    frame = b"tool0\x00"
    body = struct.pack(">iI", 3, 4) + struct.pack(">I", len(frame)) + frame
    body += b"\x00" * (-len(body) % 8) + struct.pack(">7d", *v)
    assert pose_fields(b"\x00\x00\x00\x00" + body, PoseStamped) == ("tool0", v)


def test_unrecognised_bytes_go_through_rclpy() -> None:
    """Bytes with trailing padding, or a length that does not fit, are not read by the fast path;
    rclpy decodes what it can and refuses the rest as before."""
    v = np.arange(1.0, 8.0)
    data = serialize_message(_pose("frame", v)) + b"\x00" * 4
    assert _fields(data, 7) is None
    assert pose_fields(data, PoseStamped) == ("frame", tuple(v))
    short = serialize_message(_wrench("w", v[:6]))[:-8]
    assert _fields(short, 6) is None
    with pytest.raises(Exception):
        wrench_fields(short, WrenchStamped)


def test_bytes_fast_dds_delivers_take_the_fast_path() -> None:
    import rclpy
    from rclpy.context import Context

    from loadopt_ros.ros import qos

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("stream_cdr_test", context=ctx)
        sub = node.create_subscription(
            PoseStamped, "cdr_pose", lambda _m: None, qos.sensor(), raw=True
        )
        pub = node.create_publisher(PoseStamped, "cdr_pose", 10)
        v = np.array([0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0])
        taken = None
        deadline = time.monotonic() + 10.0
        while taken is None and time.monotonic() < deadline:
            pub.publish(_pose("yumi_body", v))
            time.sleep(0.05)
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
        assert taken is not None, "no message over DDS within 10 s"
        data, info = taken
        assert _fields(data, 7) == ("yumi_body", tuple(v))
        # the middleware's reception time: within the 10 s of this test, on the system clock
        assert 0 < time.time_ns() - info["received_timestamp"] < 10e9
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


def test_arrival_time() -> None:
    now_ns = 1_000_000_000_000
    assert arrival_time(
        {"received_timestamp": now_ns - 250_000_000}, 50.0, now_ns
    ) == pytest.approx(49.75, abs=1e-9)
    assert arrival_time({"received_timestamp": 0}, 50.0, now_ns) == 50.0  # none given: the take
    assert arrival_time(None, 50.0, now_ns) == 50.0
    assert arrival_time({"received_timestamp": now_ns + 5}, 50.0, now_ns) == 50.0  # never later


def _joint_state(rng: np.random.Generator, n: int) -> JointState:
    m = JointState()
    m.header.stamp.sec = int(rng.integers(-(2**31), 2**31))
    m.header.stamp.nanosec = int(rng.integers(0, 10**9))
    m.header.frame_id = FRAMES[int(rng.integers(len(FRAMES)))]
    m.name = [
        FRAMES[int(rng.integers(len(FRAMES)))] + "j" * int(rng.integers(0, 9)) for _ in range(n)
    ]
    m.position = [float(x) for x in rng.normal(size=n) * 10.0 ** rng.integers(-300, 300, size=n)]
    # velocity and effort: absent, or of any length (the reader skips them)
    m.velocity = [float(x) for x in rng.normal(size=int(rng.choice([0, n, 3])))]
    m.effort = [float(x) for x in rng.normal(size=int(rng.choice([0, n, 1])))]
    return m


def test_joint_state_bytes_match_rclpy() -> None:
    rng = np.random.default_rng(2)
    for trial in range(400):
        n = trial % 9
        m = _joint_state(rng, n)
        if trial % 7 == 3:
            m.position = []  # names without positions: passed on as they are
        want = JointFields(
            m.header.stamp.sec, m.header.stamp.nanosec, tuple(m.name), tuple(m.position)
        )
        data = serialize_message(m)
        assert _joint_fields(data) == want  # the fast path, not the fallback
        assert joint_fields(data, JointState) == want


def test_joint_state_special_values_and_big_endian() -> None:
    v = [np.nan, np.inf, -np.inf, -0.0, 5e-324, 1.7976931348623157e308, 1.0]
    m = JointState(name=[f"j{i}" for i in range(7)], position=v)
    got = _joint_fields(serialize_message(m))
    assert got is not None and np.array_equal(np.array(got.positions), v, equal_nan=True)
    assert np.signbit(got.positions[3])
    # big-endian (encapsulation 00 00), written by hand from the layout: stamp, frame "b",
    # names ["ab"], positions [1.5], velocity [], effort []
    body = struct.pack(">iI", 7, 9) + struct.pack(">I", 2) + b"b\x00" + b"\x00\x00"
    body += struct.pack(">I", 1) + struct.pack(">I", 3) + b"ab\x00" + b"\x00"
    body += struct.pack(">I", 1) + struct.pack(">d", 1.5) + struct.pack(">II", 0, 0)
    assert _joint_fields(b"\x00\x00\x00\x00" + body) == JointFields(7, 9, ("ab",), (1.5,))


def test_unrecognised_joint_state_bytes_go_through_rclpy() -> None:
    m = JointState(name=["a", "b"], position=[1.0, 2.0])
    m.header.stamp.sec = 3
    data = serialize_message(m)
    want = JointFields(3, 0, ("a", "b"), (1.0, 2.0))
    assert _joint_fields(data + b"\x00" * 4) == want  # within rclpy's slack
    assert _joint_fields(data + b"\x00" * (SLACK + 8)) is None  # more: not this layout
    assert joint_fields(data + b"\x00" * (SLACK + 8), JointState) == want
    for bad in (data[:40], data[:20], data[:1] + b"\x07" + data[2:]):  # cut, another kind
        assert _joint_fields(bad) is None
    huge = bytearray(data)
    huge[4 + 16 : 4 + 20] = struct.pack("<I", 2**31)  # a name count that does not fit
    assert _joint_fields(bytes(huge)) is None
    with pytest.raises(Exception):
        joint_fields(bytes(huge), JointState)


def test_latest_message_decodes_on_demand() -> None:
    box = LatestMessage(JointState)
    assert box.get()[0] is None and box.get(raw=True)[0] is None
    m = JointState(name=["a"], position=[0.5])
    data = serialize_message(m)
    box.put(data, time.monotonic() - 2.0)
    raw, age = box.get(raw=True)
    assert raw is data and 2.0 <= age < 60.0
    msg, _ = box.get()
    assert isinstance(msg, JointState) and list(msg.name) == ["a"] and list(msg.position) == [0.5]


def test_joint_state_bytes_fast_dds_delivers_take_the_fast_path() -> None:
    import rclpy
    from rclpy.context import Context

    from loadopt_ros.ros import qos

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("stream_cdr_js_test", context=ctx)
        sub = node.create_subscription(
            JointState, "cdr_js", lambda _m: None, qos.sensor(), raw=True
        )
        pub = node.create_publisher(JointState, "cdr_js", 10)
        m = _joint_state(np.random.default_rng(1), 7)
        taken = None
        deadline = time.monotonic() + 10.0
        while taken is None and time.monotonic() < deadline:
            pub.publish(m)
            time.sleep(0.05)
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
        assert taken is not None, "no message over DDS within 10 s"
        got = _joint_fields(taken[0])
        assert got is not None and got.names == tuple(m.name)
        assert got.positions == tuple(m.position)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


def test_joint_state_names_read_once_per_change() -> None:
    """A stream of messages read with the names kept between them gives what each alone gives,
    also when the names change (other names of the same byte length, another count, the other
    byte order)."""
    rng = np.random.default_rng(4)
    known: List[Any] = []
    base = _joint_state(rng, 7)
    renamed = [n[::-1] for n in base.name]  # the same lengths, other bytes
    for k in range(60):
        m = _joint_state(rng, 7)
        m.name = list(base.name) if k % 10 < 7 else (renamed if k % 10 == 7 else m.name[: k % 5])
        data = serialize_message(m)
        got = _joint_fields(data, known)
        assert got == _joint_fields(data) and got is not None
        assert got.names == tuple(m.name)
    # the same name bytes, read big-endian: not taken from the little-endian ones
    body = struct.pack(">iI", 0, 0) + struct.pack(">I", 1) + b"\x00" + b"\x00" * 3
    body += struct.pack(">I", 1) + struct.pack(">I", 2) + b"a\x00" + b"\x00" * 2
    body += struct.pack(">III", 0, 0, 0)
    known_le = [("<", 16), struct.pack(">I", 1) + struct.pack(">I", 2) + b"a\x00", ("z",)]
    assert _joint_fields(b"\x00\x00\x00\x00" + body, known_le) == JointFields(0, 0, ("a",), ())


def test_stream_reader_keeps_the_newest_only() -> None:
    """The reader's subscriptions are depth 1 whatever the profile says, and a poll after a burst
    gives the burst's last message."""
    import rclpy
    from rclpy.context import Context

    from loadopt_ros.ros import qos
    from loadopt_ros.ros.follow_streams import StreamReader

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("stream_reader_test", context=ctx)
        reader = StreamReader(node)
        got: List[Any] = []
        sub = reader.subscribe(
            JointState, "reader_js", lambda m, t: got.append(m), qos.sensor(), raw=True
        )
        assert sub.qos_profile.depth == 1
        pub = node.create_publisher(JointState, "reader_js", 10)
        deadline = time.monotonic() + 10.0
        while not got and time.monotonic() < deadline:
            pub.publish(JointState(name=["warm-up"]))
            time.sleep(0.05)
            reader.poll()
        assert got, "no message over DDS within 10 s"
        got.clear()
        for i in range(20):
            pub.publish(JointState(name=["a"], position=[float(i)]))
        time.sleep(0.5)
        reader.poll()
        reader.poll()  # nothing new: no callback
        assert len(got) == 1 and joint_fields(got[0], JointState).positions == (19.0,)
        reader.close()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


# bytes a raw publisher may send on a stream's topic: empty, a header alone, garbage after a
# valid header, a string length past the end
MALFORMED = [
    b"",
    b"\x00\x01\x00\x00",
    b"\x00\x01\x00\x00" + b"\xff" * 40,
    b"\x00\x01\x00\x00" + b"\x00" * 8 + b"\xff\xff\xff\x7f" + b"a" * 20,
]


@pytest.mark.parametrize("data", MALFORMED)
def test_malformed_bytes_are_named_not_an_internal_error(data: bytes) -> None:
    for read, msg_type in (
        (pose_fields, PoseStamped),
        (wrench_fields, WrenchStamped),
        (joint_fields, JointState),
    ):
        with pytest.raises(UndecodableMessage) as err:
            read(data, msg_type)
        assert f"a {msg_type.__name__} message of {len(data)} bytes does not decode" in str(err)
    with pytest.raises(UndecodableMessage):
        decode(data, JointState)


def test_a_frame_that_is_not_utf8_goes_to_rclpy() -> None:
    good = serialize_message(_pose("abc", np.arange(7.0)))
    bad = good.replace(b"abc", b"a\xffc", 1)
    assert _fields(bad, 7) is None  # the fast path leaves it to rclpy's decoding
    try:
        frame, _ = pose_fields(bad, PoseStamped)
    except UndecodableMessage:
        return  # rclpy refuses it: named
    assert isinstance(frame, str)


def test_latest_message_with_malformed_bytes_is_none_and_says_why() -> None:
    latest = LatestMessage(JointState)
    latest.put(MALFORMED[2], time.monotonic())
    msg, age = latest.get()
    assert msg is None and age >= 0.0
    assert "JointState message of 44 bytes does not decode" in latest.error
    raw, _ = latest.get(raw=True)
    assert raw == MALFORMED[2]
    latest.put(serialize_message(JointState(name=["a"], position=[0.5])), time.monotonic())
    msg, _ = latest.get()
    assert list(msg.position) == [0.5]
