"""The follow loop's per-cycle messages written straight as their serialized bytes, which
rclpy's ``Publisher.publish`` hands to the middleware as they are (``publish_raw``): the
commands (``std_msgs/Float64MultiArray``, ``trajectory_msgs/JointTrajectory``) and the status
(``loadopt_interfaces/FollowStatus``). Building the rclpy message and converting it to its C
struct costs several times the bytes (``python -m bench.follow_cycle_cost``), at 100 Hz.

The encoding is the one stream_cdr.py reads: OMG CDR (XCDR1), here always little-endian (the
encapsulation ``00 01 00 00``, whatever the CPU), each primitive aligned to its size relative to
the encapsulation's end, a string as uint32 length with the NUL, the UTF-8 bytes, the NUL, a
sequence as uint32 count then its elements. The two commands have a layout fixed by the joint
names: their bytes are built once per goal and only the stamp and the positions are rewritten
per cycle. The status has strings of their own per cycle and is written field by field.
Anything this writer does not take as it is (a string with a NUL, which rclpy cuts, an integer
out of its type's range, a different number of positions) goes through rclpy's serializer
(``rclpy.serialization.serialize_message``) on the rclpy message, so the bytes on the wire are
always rclpy's.
"""

import math
import struct
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
from rclpy.serialization import serialize_message

ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR little-endian, no options
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time: int32 sec, uint32 nanosec
_U64_MAX = 2**64 - 1


class Writer:
    """A CDR little-endian body, alignment counted from the encapsulation's end; ``pads``: the
    (start, end) of every alignment padding (zeros here; rclpy's serializer leaves whatever its
    buffer held there)."""

    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)
        self.pads: List[Tuple[int, int]] = []
        self.at: Dict[str, int] = {}  # named field offsets, where the writer's user records them

    def _align(self, size: int) -> None:
        pad = -(len(self.buf) - 4) % size
        if pad:
            self.pads.append((len(self.buf), len(self.buf) + pad))
            self.buf += b"\x00" * pad

    def offset(self) -> int:
        """The next byte's index in ``bytes()`` (the encapsulation included)."""
        return len(self.buf)

    def u32(self, v: int) -> None:
        self._align(4)
        self.buf += _U32.pack(v)

    def stamp(self, sec: int, nanosec: int) -> None:
        self._align(4)
        self.buf += _STAMP.pack(sec, nanosec)

    def u64(self, v: int) -> None:
        self._align(8)
        self.buf += struct.pack("<Q", v)

    def f64(self, v: float) -> None:
        self._align(8)
        self.buf += struct.pack("<d", v)

    def boolean(self, v: bool) -> None:
        self.buf.append(1 if v else 0)

    def string(self, s: str) -> None:
        raw = s.encode("utf-8")
        self.u32(len(raw) + 1)
        self.buf += raw
        self.buf.append(0)

    def strings(self, items: Sequence[str]) -> None:
        self.u32(len(items))
        for s in items:
            self.string(s)

    def f64s(self, values: Sequence[float]) -> None:
        self.u32(len(values))
        if len(values):
            self._align(8)
            self.buf += np.asarray(values, dtype="<f8").tobytes()

    def bytes(self) -> bytes:
        return bytes(self.buf)


def plain(s: str) -> bool:
    """Whether the writer puts string ``s`` on the wire as rclpy does (no NUL in it)."""
    return "\x00" not in s


class _Template:
    """Serialized bytes of a fixed layout whose stamp (at ``stamp_at``, or None) and ``n``
    float64 (at ``data_at``) are rewritten per message."""

    def __init__(self, w: Writer, stamp_at: Optional[int], data_at: int, n: int) -> None:
        self.buf, self.pads = bytearray(w.buf), list(w.pads)
        self.stamp_at, self.data_at, self.end = stamp_at, data_at, data_at + 8 * n

    def fill(self, q_le: bytes, sec: int, nanosec: int) -> bytes:
        if self.stamp_at is not None:
            _STAMP.pack_into(self.buf, self.stamp_at, sec, nanosec)
        self.buf[self.data_at : self.end] = q_le
        return bytes(self.buf)


def _cmd_template(n: int) -> _Template:
    """Float64MultiArray: an empty layout (no dims, data_offset 0), ``n`` data."""
    w = Writer()
    w.u32(0)  # layout.dim: empty
    w.u32(0)  # layout.data_offset
    w.f64s([0.0] * n)
    return _Template(w, None, w.offset() - 8 * n, n)


def _traj_template(names: Sequence[str], dt: Tuple[int, int]) -> _Template:
    """JointTrajectory: header (stamp, frame ""), the names, one point (positions, empty
    velocities, accelerations and effort, time_from_start ``dt`` = (sec, nanosec))."""
    n = len(names)
    w = Writer()
    stamp_at = w.offset()
    w.stamp(0, 0)
    w.string("")
    w.strings(names)
    w.u32(1)  # one point
    w.f64s([0.0] * n)
    data_at = w.offset() - 8 * n
    for _ in range(3):
        w.u32(0)  # velocities, accelerations, effort
    w.stamp(*dt)  # builtin_interfaces/Duration has Time's layout
    return _Template(w, stamp_at, data_at, n)


class CommandBytes:
    """The two command messages of one goal's joints as bytes; ``fallback(q, sec, nanosec)``
    gives the (Float64MultiArray, JointTrajectory) rclpy messages for what the templates do not
    take."""

    def __init__(
        self,
        names: Sequence[str],
        dt: Tuple[int, int],
        fallback: Callable[[Any, int, int], Tuple[Any, Any]],
    ) -> None:
        self.n = len(names)
        self.fast = all(plain(s) for s in names)
        self.cmd = _cmd_template(self.n)
        self.traj = _traj_template(names, dt) if self.fast else None
        self.fallback = fallback

    def fill(self, q: Any, sec: int, nanosec: int, trajectory: bool) -> Tuple[bytes, bytes]:
        """(command bytes, trajectory bytes or b"" when not ``trajectory``)."""
        q_le = np.asarray(q, dtype="<f8").tobytes()
        if self.traj is None or len(q_le) != 8 * self.n or not _int32(sec):
            cmd, traj = self.fallback(q, sec, nanosec)
            return serialize_message(cmd), serialize_message(traj) if trajectory else b""
        traj_bytes = self.traj.fill(q_le, sec, nanosec) if trajectory else b""
        return self.cmd.fill(q_le, 0, 0), traj_bytes


def _int32(v: int) -> bool:
    return -(2**31) <= v < 2**31


def status_bytes(
    cycle: Any, k: int, overruns: int, sec: int, nanosec: int, fallback: Callable[[], Any]
) -> bytes:
    """A FollowStatus of cycle number ``k`` (``online.Cycle``) as bytes, the same fields as
    follow_loop.status_msg; ``fallback()`` gives that rclpy message for what the writer does
    not take."""
    w = status_writer(cycle, k, overruns, sec, nanosec)
    return serialize_message(fallback()) if w is None else w.bytes()


def status_writer(cycle: Any, k: int, overruns: int, sec: int, nanosec: int) -> Optional[Writer]:
    """The Writer of status_bytes, or None for what it does not take; ``at`` of the writer: the
    offset of each field that is not a string (StatusBytes rewrites them in place)."""
    reason = cycle.reason[:1000]
    texts: List[str] = [cycle.mode, reason, cycle.active, *cycle.overloaded]
    if not (
        all(isinstance(s, str) and plain(s) for s in texts)
        and 0 <= k <= _U64_MAX
        and 0 <= overruns <= _U64_MAX
        and _int32(sec)
    ):
        return None
    w = Writer()
    at = w.at
    w.stamp(sec, nanosec)
    at["stamp"] = w.offset() - 8
    w.string("")  # frame_id
    w.u64(int(k))
    at["cycle"] = w.offset() - 8
    w.string(cycle.mode)
    at["held"] = w.offset()
    w.boolean(bool(cycle.held))
    w.string(reason)
    w.f64(float(cycle.cost))
    at["cost"] = w.offset() - 8
    at["at_optimum"] = w.offset()
    w.boolean(bool(cycle.at_optimum))
    w.string(cycle.active)
    for v in (cycle.position_error, cycle.rotation_error, cycle.tracking_error):
        w.f64(float(v))
    at["errors"] = w.offset() - 24  # the three are contiguous (8-aligned each)
    w.strings(list(cycle.overloaded))
    w.f64(float(cycle.compute_time))
    at["tail"] = w.offset() - 8  # compute_time, then overruns at the next 8-aligned byte
    w.u64(int(overruns))
    return w


_F64 = struct.Struct("<d")
_U64 = struct.Struct("<Q")
_ERRORS = struct.Struct("<3d")
_TAIL = struct.Struct("<dQ")


class StatusBytes:
    """status_bytes for one goal's cycles (``__call__`` takes its arguments): the bytes of the
    last status are kept with the offsets of its fields that are not strings, and while the
    strings (mode, reason, active, overloaded) stay the same, as they do cycle after cycle while
    the robot follows, only those fields are rewritten in place (the same bytes as
    status_writer's: the layout depends on the strings alone)."""

    def __init__(self) -> None:
        self._key: Optional[Tuple[Any, ...]] = None
        self._buf = bytearray()
        self._at: Dict[str, int] = {}

    def __call__(
        self,
        cycle: Any,
        k: int,
        overruns: int,
        sec: int,
        nanosec: int,
        fallback: Callable[[], Any],
    ) -> bytes:
        key = (cycle.mode, cycle.reason, cycle.active, cycle.overloaded)
        ok = 0 <= k <= _U64_MAX and 0 <= overruns <= _U64_MAX and _int32(sec)
        if not ok or key != self._key:
            w = status_writer(cycle, k, overruns, sec, nanosec)
            if w is None:
                return serialize_message(fallback())
            self._key, self._buf, self._at = key, w.buf, w.at
            return w.bytes()
        buf, at = self._buf, self._at
        _STAMP.pack_into(buf, at["stamp"], sec, nanosec)
        _U64.pack_into(buf, at["cycle"], k)
        buf[at["held"]] = 1 if cycle.held else 0
        _F64.pack_into(buf, at["cost"], cycle.cost)
        buf[at["at_optimum"]] = 1 if cycle.at_optimum else 0
        e = (cycle.position_error, cycle.rotation_error, cycle.tracking_error)
        _ERRORS.pack_into(buf, at["errors"], *e)
        _TAIL.pack_into(buf, at["tail"], cycle.compute_time, overruns)
        return bytes(buf)


def split_ns(ns: int) -> Tuple[int, int]:
    """(sec, nanosec) of a time in ns (rclpy's ``Time.to_msg``: floor division)."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return sec, nanosec


def duration_parts(dt: float) -> Tuple[int, int]:
    """(sec, nanosec) of a duration in s >= 0, as the follow loop's JointTrajectory point."""
    sec = int(math.floor(dt))
    nanosec = int(round((dt - sec) * 1e9))
    return (sec + 1, 0) if nanosec >= 1_000_000_000 else (sec, nanosec)


def clock_ns(clock: Any) -> int:
    """``clock.now().nanoseconds`` of an rclpy Clock (sim time included) without the Time
    object it builds (several times the clock's read, twice per follow cycle)."""
    with clock.handle:
        return int(clock.handle.get_now().nanoseconds)
