"""The node's 100 Hz input streams (``joint_states``, a Follow goal's ``target_pose`` and ``wrench``)
on a reader of their own: a second, parameter-less rclpy node ``<name>_streams`` in the same
namespace and context, spun by a single-threaded executor in its own thread.

Why: the node's multi-threaded executor waits on every entity of the node (the service, two
actions, the parameter services, ...) and hands each ready callback to a thread pool; for three
streams of 100 messages per second that cost a quarter of a core with no goal running
(docs/benchmarks.md "Follow mode over DDS" measures it). Here a message costs one wait on three
subscriptions and a callback that only stores it.

The topic names are resolved by the main node (``Node.resolve_topic_name``: its namespace and its
remapping rules, ``--ros-args -r joint_states:=...`` included), so a stream means the same topic
as before; the reader node takes no command-line arguments of its own (a rule is applied once).
"""

import threading

import rclpy
from rclpy.executors import SingleThreadedExecutor

SPIN_TIMEOUT = 0.1  # s: how often the reader thread looks at its stop flag


class StreamReader:
    """The reader node and its thread; ``subscribe`` adds a stream, ``close`` stops it."""

    def __init__(self, node):
        self.main = node
        self.node = rclpy.create_node(
            f"{node.get_name()}_streams",
            namespace=node.get_namespace(),
            context=node.context,
            use_global_arguments=False,
            start_parameter_services=False,
            enable_rosout=False,
        )
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="loadopt-streams", daemon=True)
        self._thread.start()

    def subscribe(self, msg_type, topic: str, callback, qos):
        """A subscription to ``topic`` as the main node resolves it (remapping included)."""
        name = self.main.resolve_topic_name(topic)
        return self.node.create_subscription(msg_type, name, callback, qos)

    def _spin(self) -> None:
        while not self._stop.is_set() and self.node.context.ok():
            try:
                self.executor.spin_once(timeout_sec=SPIN_TIMEOUT)
            except Exception:  # noqa: BLE001 - shutdown of the context while waiting
                if not self.node.context.ok() or self._stop.is_set():
                    return
                raise

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2 * SPIN_TIMEOUT + 1.0)
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        except Exception:  # noqa: BLE001 - teardown at shutdown is best effort
            pass
