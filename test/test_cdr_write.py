"""The follow loop's per-cycle messages written as bytes (cdr_write.py) against rclpy's own
serializer for many random messages (names of every length mod 8 for the alignment, empty
arrays, NaN, infinities, big values, non-ASCII text), the fallback for what the writer does not
take, and a separate rclpy node receiving exactly the values over DDS.

Byte for byte where it means something: rclpy's serializer leaves its buffer's old contents in
the alignment padding and sizes its bytes by an estimate (up to a few bytes more at the end), so
the comparison is (1) every byte outside the writer's padding equal to rclpy's, the padding
zeros and rclpy's bytes at most SLACK longer, and (2) rclpy's deserializer reading the writer's
bytes back into exactly the fields (bit for bit: NaN, -0.0)."""

import math
import time
from typing import Any, List, Sequence, Tuple

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from loadopt_interfaces.msg import FollowStatus
from loadopt_ros.online import Cycle
from loadopt_ros.ros.cdr_write import (
    StatusBytes,
    duration_parts,
    split_ns,
    status_bytes,
    status_writer,
)
from loadopt_ros.ros.follow_loop import _Commands, command_bytes, status_msg

SLACK = 16  # bytes rclpy's size estimate may add after the last field

ALPHABET = list("abcdefghijklmnopqrstuvwxyz_0123456789") + ["é", "ß", "轴", " ", "/"]


def _text(rng: np.random.Generator, longest: int = 23) -> str:
    return "".join(rng.choice(ALPHABET, size=int(rng.integers(0, longest + 1))))


def _values(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.normal(size=n) * 10.0 ** rng.integers(-300, 300, size=n)
    specials = [np.nan, np.inf, -np.inf, -0.0, 5e-324, 1.7976931348623157e308]
    for i in range(n):
        if rng.random() < 0.15:
            v[i] = specials[int(rng.integers(len(specials)))]
    return v


def _stamp(rng: np.random.Generator) -> Tuple[int, int]:
    return int(rng.integers(-(2**31), 2**31)), int(rng.integers(0, 10**9))


def _commands(names: Sequence[str], dt: float, q: Any, sec: int, ns: int) -> Tuple[Any, Any]:
    """The two command messages as rclpy messages, built independently of the writer."""
    return _Commands(names, dt).fill(q, sec, ns)


def _same_bytes(mine: bytes, pads: List[Tuple[int, int]], rclpy_bytes: bytes) -> None:
    """``mine`` is rclpy's bytes but for the padding (zeros in mine) and rclpy's slack."""
    assert len(mine) <= len(rclpy_bytes) <= len(mine) + SLACK
    theirs = bytearray(rclpy_bytes[: len(mine)])
    for a, b in pads:
        assert mine[a:b] == b"\x00" * (b - a)
        theirs[a:b] = b"\x00" * (b - a)
    assert mine == bytes(theirs)


def _bits(values: Any) -> bytes:
    return np.asarray(list(values), dtype="<f8").tobytes()


def _same_fields(a: Any, b: Any) -> None:
    """Two rosidl messages field by field, float64 arrays and floats bit for bit."""
    for name in a.get_fields_and_field_types():
        x, y = getattr(a, name), getattr(b, name)
        if hasattr(x, "get_fields_and_field_types"):
            _same_fields(x, y)
        elif isinstance(x, float):
            assert _bits([x]) == _bits([y]), name
        elif isinstance(x, list) and x and hasattr(x[0], "get_fields_and_field_types"):
            assert len(x) == len(y)
            for u, v in zip(x, y):
                _same_fields(u, v)
        elif hasattr(x, "typecode") or isinstance(x, np.ndarray):
            assert _bits(x) == _bits(y), name
        else:
            assert x == y, name


def test_command_bytes_match_rclpy() -> None:
    rng = np.random.default_rng(7)
    for trial in range(300):
        n = trial % 10  # 0 joints: empty arrays
        names = [_text(rng) for _ in range(n)]
        dt = float(rng.choice([0.01, 0.001, 0.02, 1.0, 2.5]))
        writer = command_bytes(names, dt)
        assert writer.traj is not None
        for _ in range(3):  # a template refilled
            q, (sec, ns) = _values(rng, n), _stamp(rng)
            cmd, traj = writer.fill(q, sec, ns, True)
            want_cmd, want_traj = _commands(names, dt, q, sec, ns)
            _same_bytes(cmd, writer.cmd.pads, serialize_message(want_cmd))
            _same_bytes(traj, writer.traj.pads, serialize_message(want_traj))
            _same_fields(deserialize_message(cmd, Float64MultiArray), want_cmd)
            _same_fields(deserialize_message(traj, JointTrajectory), want_traj)
            assert writer.fill(q, sec, ns, False) == (cmd, b"")


def test_command_values_survive_the_bytes() -> None:
    names = ["a", "bcd", "joint_7"]
    q = np.array([np.nan, -0.0, 1e308])
    cmd, traj = command_bytes(names, 0.01).fill(q, 12, 345, True)
    m = deserialize_message(cmd, Float64MultiArray)
    assert np.array_equal(np.array(m.data), q, equal_nan=True) and np.signbit(m.data[1])
    t = deserialize_message(traj, JointTrajectory)
    assert list(t.joint_names) == names and (t.header.stamp.sec, t.header.stamp.nanosec) == (
        12,
        345,
    )
    (point,) = t.points
    assert np.array_equal(np.array(point.positions), q, equal_nan=True)
    assert (point.time_from_start.sec, point.time_from_start.nanosec) == (0, 10_000_000)
    assert list(point.velocities) == [] and list(point.effort) == []


def test_commands_fall_back_to_rclpy() -> None:
    """A name with a NUL (rclpy cuts it there), positions of another count, a stamp out of
    int32: the bytes are rclpy's."""
    q = np.array([0.5, -0.25])
    for names, qq, sec in (
        (["a\x00b", "c"], q, 5),
        (["a", "b"], np.array([1.0, 2.0, 3.0]), 5),
        (["a", "b"], q, 2**31),
    ):
        writer = command_bytes(names, 0.01)
        cmd, traj = writer.fill(qq, sec, 7, True)
        want_cmd, want_traj = _commands(names, 0.01, qq, sec, 7)
        if sec >= 2**31:  # whatever rclpy makes of it (it does not check the range)
            want = deserialize_message(serialize_message(want_traj), JointTrajectory)
            _same_fields(deserialize_message(traj, JointTrajectory), want)
        _same_fields(deserialize_message(cmd, Float64MultiArray), want_cmd)
        got_traj = deserialize_message(traj, JointTrajectory)
        assert _bits(got_traj.points[0].positions) == _bits(qq)
        assert got_traj.header.stamp.sec == sec - (2**32 if sec >= 2**31 else 0)  # rclpy wraps
    got = deserialize_message(
        command_bytes(["a\x00b", "c"], 0.01).fill(q, 1, 2, True)[1], JointTrajectory
    )
    assert list(got.joint_names) == ["a", "c"]  # what rclpy puts on the wire


def _cycle(rng: np.random.Generator) -> Cycle:
    e = _values(rng, 6)
    overloaded = tuple(_text(rng, 9) for _ in range(int(rng.integers(0, 4))))
    return Cycle(
        None,
        bool(rng.random() < 0.5),
        _text(rng, 40) if rng.random() < 0.7 else "x" * 1003,  # cut to 1000
        str(rng.choice(["follow", "hold", "switch", "wait", "unreachable"])),
        e[0],
        bool(rng.random() < 0.5),
        _text(rng),
        e[1],
        e[2],
        overloaded,
        e[3],
        None,
        None,
        e[4],
    )


def test_status_bytes_match_rclpy() -> None:
    rng = np.random.default_rng(11)
    for _ in range(500):
        c, (sec, ns) = _cycle(rng), _stamp(rng)
        k, overruns = int(rng.integers(0, 2**63)) * 2 + 1, int(rng.integers(0, 2**40))
        msg = status_msg(c, k, overruns, Time(sec=sec, nanosec=ns))
        w = status_writer(c, k, overruns, sec, ns)
        assert w is not None  # not the fallback
        mine = status_bytes(c, k, overruns, sec, ns, lambda: None)
        assert mine == w.bytes()
        _same_bytes(mine, w.pads, serialize_message(msg))
        _same_fields(deserialize_message(mine, FollowStatus), msg)


def test_status_bytes_in_place_match_the_writer() -> None:
    """StatusBytes (the loop's: the strings' layout kept, the other fields rewritten) gives
    status_bytes' bytes whether the strings change from one cycle to the next or not, and
    falls back to rclpy's serializer as status_bytes does."""
    rng = np.random.default_rng(17)
    sb = StatusBytes()
    base = _cycle(rng)
    for i in range(600):
        if rng.random() < 0.2:
            base = _cycle(rng)  # new strings: a new layout
        e = _values(rng, 6)
        c = base._replace(
            held=bool(rng.random() < 0.5),
            cost=e[0],
            at_optimum=bool(rng.random() < 0.5),
            position_error=e[1],
            rotation_error=e[2],
            tracking_error=e[3],
            compute_time=e[4],
        )
        sec, ns = _stamp(rng)
        k, overruns = int(rng.integers(0, 2**63)) * 2 + 1, int(rng.integers(0, 2**40))
        if i % 97 == 5:
            sec = 2**31  # out of int32: rclpy's bytes, then the layout again
        msg = status_msg(c, k, overruns, Time(sec=sec, nanosec=ns))
        got = sb(c, k, overruns, sec, ns, lambda: msg)
        want = status_bytes(c, k, overruns, sec, ns, lambda: msg)
        if sec < 2**31:
            assert got == want
            _same_fields(deserialize_message(got, FollowStatus), msg)
        else:  # rclpy's serializer (its padding bytes differ from call to call)
            _same_fields(
                deserialize_message(got, FollowStatus), deserialize_message(want, FollowStatus)
            )
    nul = base._replace(reason="held: a\x00b")
    msg = status_msg(nul, 4, 0, Time(sec=1, nanosec=2))
    assert deserialize_message(sb(nul, 4, 0, 1, 2, lambda: msg), FollowStatus).reason == "held: a"


def test_status_falls_back_to_rclpy() -> None:
    rng = np.random.default_rng(3)
    c = _cycle(rng)._replace(reason="held: a\x00b", overloaded=("j1",))
    called: List[int] = []

    def fallback() -> FollowStatus:
        called.append(1)
        return status_msg(c, 4, 0, Time(sec=1, nanosec=2))

    got = status_bytes(c, 4, 0, 1, 2, fallback)
    assert called and status_writer(c, 4, 0, 1, 2) is None
    assert deserialize_message(got, FollowStatus).reason == "held: a"  # rclpy cuts at the NUL


def test_time_parts() -> None:
    assert split_ns(1_700_000_000_123_456_789) == (1_700_000_000, 123_456_789)
    assert split_ns(0) == (0, 0)
    assert duration_parts(0.01) == (0, 10_000_000)
    assert duration_parts(2.5) == (2, 500_000_000)
    assert duration_parts(math.nextafter(1.0, 0.0)) == (1, 0)


def _receive(node: Any, executor: Any, pubs: List[Any], data: List[bytes], got: List[List[Any]]):
    deadline = time.monotonic() + 20.0
    while not all(got) and time.monotonic() < deadline:
        for pub, d in zip(pubs, data):
            pub.publish(d)
        executor.spin_once(timeout_sec=0.05)


def test_a_separate_node_receives_the_values() -> None:
    """The bytes published by one rclpy node (the follow loop's publishers: reliable depth 10)
    and received as messages by a node of another context over DDS."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    ctx_pub, ctx_sub = Context(), Context()
    rclpy.init(context=ctx_pub)
    rclpy.init(context=ctx_sub)
    try:
        pub_node = rclpy.create_node("cdr_write_pub", context=ctx_pub)
        sub_node = rclpy.create_node("cdr_write_sub", context=ctx_sub)
        types = (Float64MultiArray, JointTrajectory, FollowStatus)
        got: List[List[Any]] = [[] for _ in types]
        for T, box, topic in zip(types, got, ("cmd", "traj", "status")):
            sub_node.create_subscription(T, f"cdr_write_{topic}", box.append, 10)
        pubs = [
            pub_node.create_publisher(T, f"cdr_write_{t}", 10)
            for T, t in zip(types, ("cmd", "traj", "status"))
        ]
        names = ["joint_1", "j2", "yumi_joint_3_r"]
        q = np.array([0.125, -1e-300, np.nan])
        cmd, traj = command_bytes(names, 0.01).fill(q, 1_700_000_000, 999_999_999, True)
        c = _cycle(np.random.default_rng(5))._replace(overloaded=("j2", "joint_1"))
        status = status_bytes(c, 123, 4, 1_700_000_000, 1, lambda: None)
        executor = SingleThreadedExecutor(context=ctx_sub)
        executor.add_node(sub_node)
        _receive(sub_node, executor, pubs, [cmd, traj, status], got)
        assert all(got), "not every message arrived over DDS within 20 s"
        assert np.array_equal(np.array(got[0][0].data), q, equal_nan=True)
        t = got[1][0]
        assert list(t.joint_names) == names and t.header.stamp.nanosec == 999_999_999
        assert np.array_equal(np.array(t.points[0].positions), q, equal_nan=True)
        s = got[2][0]
        assert (s.cycle, s.overruns, s.mode, s.reason) == (123, 4, c.mode, c.reason[:1000])
        assert list(s.overloaded) == ["j2", "joint_1"] and s.held == c.held
        for name in ("cost", "position_error", "rotation_error", "tracking_error"):
            assert np.array_equal(getattr(s, name), getattr(c, name), equal_nan=True)
        executor.shutdown()
        pub_node.destroy_node()
        sub_node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx_pub)
        rclpy.shutdown(context=ctx_sub)


def test_clock_ns_reads_the_node_clock() -> None:
    import rclpy
    from rclpy.clock import ClockType
    from rclpy.context import Context
    from rclpy.time import Time as RclpyTime

    from loadopt_ros.ros.cdr_write import clock_ns

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("clock_ns_test", context=ctx)
        clock = node.get_clock()
        before = clock.now().nanoseconds
        mid = clock_ns(clock)
        assert before <= mid <= clock.now().nanoseconds
        assert abs(mid - time.time_ns()) < 5e9  # the system clock, no sim time
        clock._set_ros_time_is_active(True)  # what use_sim_time does with a /clock message
        clock.set_ros_time_override(RclpyTime(seconds=12.5, clock_type=ClockType.ROS_TIME))
        assert clock_ns(clock) == 12_500_000_000 == clock.now().nanoseconds
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
