"""The follow streams' messages straight from their serialized bytes: the frame id and the
numbers of a ``geometry_msgs/PoseStamped`` (position x y z m, orientation x y z w) or a
``geometry_msgs/WrenchStamped`` (force x y z N, torque x y z N m), and the stamp, names and
positions of a ``sensor_msgs/JointState``, without building the rclpy message (a nested Python
object per field, several times the take of the bytes: ``python -m bench.follow_cycle_cost``;
the follow loop takes one of each every cycle). cdr_write.py writes the same encoding.

The layout is the OMG CDR (XCDR1) encoding ROS 2's middlewares use: a 4-byte encapsulation
header (``00 01`` little-endian, ``00 00`` big-endian, then 2 option bytes), then relative to its
end the header's stamp (int32 sec, uint32 nanosec), the frame id (uint32 length with the NUL,
the bytes, the NUL) and, aligned to 8 bytes, the float64 fields in message order. Anything else
(another encapsulation, a length that does not fit) is decoded by rclpy
(``rclpy.serialization.deserialize_message``), so the result never depends on this reader
recognising the bytes.
"""

import struct
from typing import Any, List, NamedTuple, Optional, Tuple

from rclpy.serialization import deserialize_message

HEADER = 4  # encapsulation bytes
Decoded = Tuple[str, Tuple[float, ...]]


class UndecodableMessage(ValueError):
    """Bytes on a stream that do not decode as its message type (a peer's malformed message)."""


def decode(data: bytes, msg_type: Any) -> Any:
    """``data`` decoded by rclpy as ``msg_type``; UndecodableMessage naming the type, the size
    and rclpy's error where it does not decode."""
    try:
        return deserialize_message(data, msg_type)
    except Exception as exc:  # noqa: BLE001 - rclpy raises RMWError (and others) on bad bytes
        name = getattr(msg_type, "__name__", str(msg_type))
        raise UndecodableMessage(
            f"a {name} message of {len(data)} bytes does not decode ({type(exc).__name__})"
        ) from exc


def _fields(data: bytes, count: int) -> Optional[Decoded]:
    """(frame id, ``count`` float64 after the header) of CDR bytes, or None if not XCDR1 or the
    lengths do not fit."""
    if len(data) < HEADER + 12 or data[0] != 0 or data[1] not in (0, 1):
        return None
    order = "<" if data[1] == 1 else ">"
    (length,) = struct.unpack_from(order + "I", data, HEADER + 8)
    start = 12 + length  # relative to the encapsulation's end
    start += -start % 8
    if length < 1 or HEADER + start + 8 * count != len(data) or data[HEADER + 11 + length]:
        return None
    try:
        frame = data[HEADER + 12 : HEADER + 11 + length].decode("utf-8")
    except UnicodeDecodeError:  # rclpy's decoding decides (and names the fault)
        return None
    return frame, struct.unpack_from(f"{order}{count}d", data, HEADER + start)


def pose_fields(data: bytes, msg_type: Any) -> Decoded:
    """(frame id, (px, py, pz, qx, qy, qz, qw)) of a serialized PoseStamped (m, -)."""
    out = _fields(data, 7)
    if out is not None:
        return out
    msg = decode(data, msg_type)
    p, o = msg.pose.position, msg.pose.orientation
    return msg.header.frame_id, (p.x, p.y, p.z, o.x, o.y, o.z, o.w)


def wrench_fields(data: bytes, msg_type: Any) -> Decoded:
    """(frame id, (fx, fy, fz, tx, ty, tz)) of a serialized WrenchStamped (N, N m)."""
    out = _fields(data, 6)
    if out is not None:
        return out
    msg = decode(data, msg_type)
    f, t = msg.wrench.force, msg.wrench.torque
    return msg.header.frame_id, (f.x, f.y, f.z, t.x, t.y, t.z)


# bytes after a JointState's last field that are read as its end, not as another layout:
# ``rclpy.serialization.serialize_message`` (rmw_serialize) sizes its bytes by an estimate that
# counts the alignment of the three float64 sequences even when they are empty (up to 12 bytes)
SLACK = 16


class JointFields(NamedTuple):
    """What the follow loop reads of a JointState: the header stamp (int32 s, uint32 ns), the
    names and the positions (rad | m)."""

    sec: int
    nanosec: int
    names: Tuple[str, ...]
    positions: Tuple[float, ...]


class _Cursor:
    """A CDR reader over ``data`` (offsets relative to the encapsulation's end); IndexError /
    struct.error / UnicodeDecodeError / ValueError when the bytes do not fit."""

    def __init__(self, data: bytes) -> None:
        self.data, self.pos = data, 0
        self.order = "<" if data[1] == 1 else ">"
        self.u32s = struct.Struct(self.order + "I")

    def u32(self) -> int:
        self.pos += -self.pos % 4
        (v,) = self.u32s.unpack_from(self.data, HEADER + self.pos)
        self.pos += 4
        return int(v)

    def skip_string(self) -> int:
        """Steps over a string; its first byte's index in ``data``."""
        length = self.u32()
        start = HEADER + self.pos
        if length < 1 or start + length > len(self.data) or self.data[start + length - 1]:
            raise ValueError("not a CDR string")
        self.pos += length
        return start

    def string(self) -> str:
        start = self.skip_string()
        return self.data[start : HEADER + self.pos - 1].decode("utf-8")

    def names(self, known: List[Any]) -> Tuple[str, ...]:
        """A string sequence; ``known`` = [(byte order, offset), its bytes, the strings] of the
        last one read, reused (and not decoded again) when these bytes are the same at the
        same offset, else replaced."""
        key, begin = (self.order, self.pos), HEADER + self.pos
        if known and known[0] == key and self.data.startswith(known[1], begin):
            self.pos += len(known[1])
            return known[2]
        count = self.u32()
        if 4 * count > len(self.data):
            raise ValueError("a count that does not fit")
        names = tuple(self.string() for _ in range(count))
        known[:] = [key, self.data[begin : HEADER + self.pos], names]
        return names

    def f64s(self) -> Tuple[float, ...]:
        n = self.u32()
        if n == 0:
            return ()
        self.pos += -self.pos % 8
        if HEADER + self.pos + 8 * n > len(self.data):
            raise ValueError("sequence past the end")
        out = struct.unpack_from(f"{self.order}{n}d", self.data, HEADER + self.pos)
        self.pos += 8 * n
        return out


def _joint_fields(data: bytes, known: Optional[List[Any]] = None) -> Optional[JointFields]:
    """The JointFields of XCDR1 bytes, or None if they are not XCDR1, do not fit or leave more
    than SLACK bytes after the last field; ``known``: the names last read (``_Cursor.names``)."""
    if len(data) < HEADER + 12 or data[0] != 0 or data[1] not in (0, 1):
        return None
    try:
        c = _Cursor(data)
        sec, nanosec = struct.unpack_from(c.order + "iI", data, HEADER)
        c.pos = 8
        c.skip_string()  # frame_id (not used)
        names = c.names([] if known is None else known)
        positions = c.f64s()
        c.f64s()  # velocity
        c.f64s()  # effort
    except (IndexError, ValueError, struct.error):  # UnicodeDecodeError is a ValueError
        return None
    if not 0 <= len(data) - HEADER - c.pos <= SLACK:
        return None
    return JointFields(sec, nanosec, names, positions)


def joint_fields(data: bytes, msg_type: Any, known: Optional[List[Any]] = None) -> JointFields:
    """The stamp, names and positions of a serialized JointState (``msg_type``'s bytes);
    ``known``: a list kept by the caller between messages, the names last read (a stream's
    joint names rarely change: bytes equal to the last ones are not decoded again)."""
    out = _joint_fields(data, known)
    if out is not None:
        return out
    msg = decode(data, msg_type)
    st = msg.header.stamp
    return JointFields(st.sec, st.nanosec, tuple(msg.name), tuple(msg.position))
