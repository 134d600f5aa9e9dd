"""The node's process: signals, the executor thread, a bounded shutdown, the exit code.

``run(make_node, args)`` is ``loadopt_node``'s main loop: SIGINT and SIGTERM only set an event
(rclpy's own handlers are off); the executor spins in its own thread while the main thread
waits; at the signal (or if the executor stops) the node refuses new work, gives solves in
flight 2 s and closes its log with the summary, and the process exits even if ROS teardown
hangs. Exit code 0 after a signal, 1 if the executor stopped by itself, 2 on an invalid start-up
value (``StartupError``) or arguments rclpy refuses.
"""

import os
import signal
import sys
import threading
import traceback
from types import FrameType
from typing import Any, Callable, List, Optional

import rclpy
from rclpy.executors import MultiThreadedExecutor
from rclpy.signals import SignalHandlerOptions


class StartupError(Exception):
    """An invalid start-up parameter value: the node exits non-zero with this one line."""


def _spin(executor: MultiThreadedExecutor, done: threading.Event) -> None:
    try:
        executor.spin()
    except Exception:  # noqa: BLE001 - ExternalShutdownException, ShutdownException at exit
        traceback.print_exc(limit=3)
    finally:
        done.set()


def _install_signal_handlers(stop: threading.Event) -> None:
    def handler(signum: int, _frame: Optional[FrameType]) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


# ``node``: a LoadoptNode (node.py, which imports this module: named by what it has, not imported)
def _shutdown(node: Any, executor: MultiThreadedExecutor, spin_thread: threading.Thread) -> None:
    """Bounded: solves get 2 s, the log is closed with its summary, the executor stops; if ROS
    teardown still hangs after that, the process exits anyway (nothing is left to lose)."""
    left = node.begin_shutdown(grace_s=2.0)
    node.close_log()
    if left:
        node.get_logger().warning(f"{left} solves were still running at shutdown")
    watchdog = threading.Timer(3.0, lambda: os._exit(0))
    watchdog.daemon = True
    watchdog.start()
    try:
        executor.shutdown(timeout_sec=2.0)
        spin_thread.join(timeout=1.0)
        node.destroy_node()
    except Exception:  # noqa: BLE001 - teardown errors after the log is closed are not fatal
        pass
    rclpy.try_shutdown()


def run(make_node: Callable[[], Any], args: Optional[List[str]] = None) -> int:
    """Run the node ``make_node()`` builds (a ``LoadoptNode``: ``executor_threads``,
    ``begin_shutdown``, ``close_log``) until SIGINT or SIGTERM; the exit code (module docstring).
    ``args``: the command line for ``rclpy.init`` (None = ``sys.argv``)."""
    stop = threading.Event()
    _install_signal_handlers(stop)
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: BLE001 - e.g. an unreadable --params-file
        print(f"loadopt_node: {type(exc).__name__}: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    try:
        node = make_node()
    except StartupError as exc:
        print(f"loadopt_node: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    # waiting requests, BUSY answers and the executor get the GIL from a running (Python) solve
    # every 1 ms instead of 5 ms: docs/reliability.md measures what this bounds
    sys.setswitchinterval(0.001)
    executor = MultiThreadedExecutor(num_threads=node.executor_threads)
    executor.add_node(node)
    done = threading.Event()
    spin_thread = threading.Thread(target=_spin, args=(executor, done), daemon=True)
    spin_thread.start()
    while not stop.wait(0.2) and not done.is_set():
        pass
    crashed = done.is_set() and not stop.is_set()
    if crashed:
        node.get_logger().error("the executor stopped unexpectedly; shutting down")
    _shutdown(node, executor, spin_thread)
    return 1 if crashed else 0
