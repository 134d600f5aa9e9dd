"""The follow streams' fixed-layout messages straight from their serialized bytes: the frame id
and the numbers of a ``geometry_msgs/PoseStamped`` (position x y z m, orientation x y z w) or a
``geometry_msgs/WrenchStamped`` (force x y z N, torque x y z N m), without building the rclpy
message (a nested Python object per field, several times the take of the bytes:
``python -m bench.follow_cycle_cost``; the follow loop takes one of each every cycle).

The layout is the OMG CDR (XCDR1) encoding ROS 2's middlewares use: a 4-byte encapsulation
header (``00 01`` little-endian, ``00 00`` big-endian, then 2 option bytes), then relative to its
end the header's stamp (int32 sec, uint32 nanosec), the frame id (uint32 length with the NUL,
the bytes, the NUL) and, aligned to 8 bytes, the float64 fields in message order. Anything else
(another encapsulation, a length that does not fit) is decoded by rclpy
(``rclpy.serialization.deserialize_message``), so the result never depends on this reader
recognising the bytes.
"""

import struct
from typing import Any, Optional, Tuple

from rclpy.serialization import deserialize_message

HEADER = 4  # encapsulation bytes
Decoded = Tuple[str, Tuple[float, ...]]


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
    frame = data[HEADER + 12 : HEADER + 11 + length].decode("utf-8")
    return frame, struct.unpack_from(f"{order}{count}d", data, HEADER + start)


def pose_fields(data: bytes, msg_type: Any) -> Decoded:
    """(frame id, (px, py, pz, qx, qy, qz, qw)) of a serialized PoseStamped (m, -)."""
    out = _fields(data, 7)
    if out is not None:
        return out
    msg = deserialize_message(data, msg_type)
    p, o = msg.pose.position, msg.pose.orientation
    return msg.header.frame_id, (p.x, p.y, p.z, o.x, o.y, o.z, o.w)


def wrench_fields(data: bytes, msg_type: Any) -> Decoded:
    """(frame id, (fx, fy, fz, tx, ty, tz)) of a serialized WrenchStamped (N, N m)."""
    out = _fields(data, 6)
    if out is not None:
        return out
    msg = deserialize_message(data, msg_type)
    f, t = msg.wrench.force, msg.wrench.torque
    return msg.header.frame_id, (f.x, f.y, f.z, t.x, t.y, t.z)
