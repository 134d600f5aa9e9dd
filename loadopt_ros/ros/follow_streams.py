"""The node's 100 Hz input streams (``joint_states``, a Follow goal's ``target_pose`` and
``wrench``) on a reader of their own: a second, parameter-less rclpy node ``<name>_streams`` in
the same namespace and context whose subscriptions no executor waits on: a thread takes what
arrived every ``POLL_PERIOD`` s, and the follow loop takes it at the start of each cycle
(``poll``), so a cycle sees the newest message without waiting for the thread (which pauses
while a loop takes: at most ``LOOP_QUIET`` s of joint_states for a service call during a
session).

Why: an rclpy executor costs far more per message than the message itself. The node's
multi-threaded executor waits on every entity of the node (the service, two actions, the
parameter services, ...) and hands each callback to a thread pool as a coroutine; for three
streams of 100 messages per second that took 44 % of a core with no goal running, a
single-threaded executor on the three subscriptions alone still 14 % (docs/benchmarks.md
"Follow mode over DDS"). A take (``Subscription.handle.take_message``, what rclpy's executor
itself calls) of an empty queue costs microseconds.

The callbacks only store the message (the newest wins; a stream's depth is 10, at least 50 ms
of messages at 100 Hz, more than one poll period). The topic names are resolved by the main node
(``Node.resolve_topic_name``: its namespace and its remapping rules, ``--ros-args -r
joint_states:=...`` included), so a stream means the same topic as before; the reader node takes
no command-line arguments of its own (a rule is applied once).
"""

import threading
import time
from typing import Any, Callable, List, Optional, Tuple

import rclpy
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

POLL_PERIOD = 0.005  # s between the reader thread's takes
LOOP_QUIET = 0.015  # s: the thread does not take while a follow loop took within this time


class StreamReader:
    """The reader node and its thread; ``subscribe`` adds a stream, ``poll`` takes what arrived,
    ``close`` stops it."""

    def __init__(self, node: Node) -> None:
        self.main = node
        self.node = rclpy.create_node(
            f"{node.get_name()}_streams",
            namespace=node.get_namespace(),
            context=node.context,
            use_global_arguments=False,
            start_parameter_services=False,
            enable_rosout=False,
        )
        self._subs: List[Tuple[Subscription, Callable[[Any], None]]] = []  # Any: a message
        self._loop_poll = 0.0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="loadopt-streams", daemon=True)
        self._thread.start()

    def subscribe(
        self, msg_type: type, topic: str, callback: Callable[[Any], None], qos: QoSProfile
    ) -> Subscription:
        """A subscription to ``topic`` as the main node resolves it (remapping included);
        ``callback(msg)`` gets the newest message of each poll."""
        name = self.main.resolve_topic_name(topic)
        sub = self.node.create_subscription(msg_type, name, lambda _m: None, qos)
        with self._lock:
            self._subs.append((sub, callback))
        return sub

    def poll(self, loop: bool = True) -> None:
        """Take every message that arrived; each stream's newest goes to its callback. ``loop``:
        a follow loop's take (the thread then leaves the takes to it)."""
        with self._lock:
            if loop:
                self._loop_poll = time.monotonic()
            for sub, callback in self._subs:
                newest = _newest(sub)
                if newest is not None:
                    callback(newest)

    def _run(self) -> None:
        while not self._stop.wait(POLL_PERIOD):
            if not self.node.context.ok():
                return
            if time.monotonic() - self._loop_poll < LOOP_QUIET:
                continue  # a follow loop takes them every cycle
            try:
                self.poll(loop=False)
            except Exception:  # noqa: BLE001 - the context shut down between the check and the take
                if not self.node.context.ok():
                    return
                raise

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        try:
            self.node.destroy_node()
        except Exception:  # noqa: BLE001 - teardown at shutdown is best effort
            pass


def _newest(sub: Subscription) -> Optional[Any]:  # Any: a message of the sub's type
    """The newest message waiting on ``sub`` (the older ones are dropped), or None."""
    newest = None
    try:
        with sub.handle:
            while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                newest = taken[0]
    except InvalidHandle:  # destroyed at shutdown
        return None
    return newest
