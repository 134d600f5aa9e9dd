"""The node's 100 Hz input streams (``joint_states``, a Follow goal's ``target_pose`` and
``wrench``) on a reader of their own: a second, parameter-less rclpy node ``<name>_streams`` in
the same namespace and context whose subscriptions no executor waits on. They are taken on
demand (``poll``): by the follow loop at the start of each cycle and by
``LoadoptNode.latest_joint_state`` (a service call's start, a goal's start), so the reader costs
nothing between two takes and a take sees the newest message. Each subscription keeps only the
newest message (KEEP_LAST, depth 1, whatever depth the profile given says: an older one is
replaced, never blocks), so a take is one call (``Subscription.handle.take_message``).

Why: an rclpy executor costs far more per message than the message itself. The node's
multi-threaded executor waits on every entity of the node (the service, two actions, the
parameter services, ...) and hands each callback to a thread pool as a coroutine; for three
streams of 100 messages per second that took 44 % of a core with no goal running, a
single-threaded executor on the three subscriptions alone still 14 %, and a thread taking every
5 ms still woke 200 times a second (docs/benchmarks.md "Follow mode over DDS"). A take
(``Subscription.handle.take_message``, what rclpy's executor itself calls) of an empty queue
costs microseconds, and the middleware keeps each stream's newest message until then.

Arrival time: the middleware's reception time of the message (``received_timestamp`` of the
take's message info, ns on the system clock), as ``time.monotonic`` s; where the middleware
gives none (0), the time of the take. The callbacks get ``(message, arrival)`` of each stream's
newest message. The topic names are resolved by the main node (``Node.resolve_topic_name``: its
namespace and its remapping rules, ``--ros-args -r joint_states:=...`` included), so a stream
means the same topic as before; the reader node takes no command-line arguments of its own (a
rule is applied once).
"""

import threading
import time
from typing import Any, Callable, List, Optional, Tuple

import copy

import rclpy
from rclpy.exceptions import InvalidHandle
from rclpy.qos import HistoryPolicy

from .stream_cdr import UndecodableMessage, decode

Callback = Callable[[Any, float], None]


class StreamReader:
    """The reader node; ``subscribe`` adds a stream, ``poll`` takes what arrived, ``close``
    destroys it."""

    def __init__(self, node: Any) -> None:
        self.main = node
        self.node = rclpy.create_node(
            f"{node.get_name()}_streams",
            namespace=node.get_namespace(),
            context=node.context,
            use_global_arguments=False,
            start_parameter_services=False,
            enable_rosout=False,
        )
        self._subs: List[Tuple[Any, Callback]] = []
        self._lock = threading.Lock()
        self._closed = False

    def subscribe(
        self, msg_type: Any, topic: str, callback: Callback, qos: Any, raw: bool = False
    ) -> Any:
        """A subscription to ``topic`` as the main node resolves it (remapping included);
        ``callback(msg, arrival)`` gets the newest message of each poll (its serialized bytes
        if ``raw``) and its arrival (``time.monotonic`` s)."""
        name = self.main.resolve_topic_name(topic)
        newest_only = copy.copy(qos)
        newest_only.history, newest_only.depth = HistoryPolicy.KEEP_LAST, 1
        sub = self.node.create_subscription(msg_type, name, lambda _m: None, newest_only, raw=raw)
        with self._lock:
            self._subs.append((sub, callback))
        return sub

    def poll(self) -> None:
        """Take every message that arrived; each stream's newest goes to its callback."""
        with self._lock:
            if self._closed:
                return
            for sub, callback in self._subs:
                newest = _newest(sub)
                if newest is not None:
                    callback(*newest)

    def close(self) -> None:
        with self._lock:
            self._closed = True
        try:
            self.node.destroy_node()
        except Exception:  # noqa: BLE001 - teardown at shutdown is best effort
            pass


class LatestMessage:
    """The newest serialized message of one stream (a ``raw`` subscription's callback: ``put``)
    and its arrival; ``get`` decodes it with rclpy only for a caller that wants the message."""

    def __init__(self, msg_type: Any) -> None:
        self.msg_type = msg_type
        self._lock = threading.Lock()
        self._data: Optional[bytes] = None
        self._arrival = 0.0
        self.error = ""  # why the newest message did not decode ("" when it did)

    def put(self, data: bytes, arrival: float) -> None:
        with self._lock:
            self._data, self._arrival = data, arrival

    def get(self, raw: bool = False) -> Tuple[Any, float]:
        """(the newest message, its bytes if ``raw``, or None; s since its arrival)."""
        with self._lock:
            data, arrival = self._data, self._arrival
        age = time.monotonic() - arrival
        if data is None or raw:
            return data, age
        try:
            return decode(data, self.msg_type), age
        except UndecodableMessage as exc:  # a peer's malformed bytes: as if none had come
            self.error = str(exc)
            return None, age


def arrival_time(info: Optional[dict], now_mono: float, now_ns: int) -> float:
    """The ``time.monotonic`` s at which a message arrived: its ``received_timestamp`` (ns,
    system clock) taken back from the system clock ``now_ns`` at ``now_mono``; ``now_mono``
    when the middleware gave none (0 or missing). Never later than ``now_mono``."""
    received = int((info or {}).get("received_timestamp") or 0)
    if received <= 0:
        return now_mono
    return now_mono - max(now_ns - received, 0) * 1e-9


def _newest(sub: Any) -> Optional[Tuple[Any, float]]:
    """(the message waiting on ``sub``, its arrival), or None (depth 1: it is the newest)."""
    try:
        with sub.handle:
            newest = sub.handle.take_message(sub.msg_type, sub.raw)
    except InvalidHandle:  # destroyed at shutdown
        return None
    if newest is None:
        return None
    return newest[0], arrival_time(newest[1], time.monotonic(), time.time_ns())
