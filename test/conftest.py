"""Test harness: loopback-only DDS, a private ROS_DOMAIN_ID per test run, nodes in their own
process.

Every test run holds one domain id in 1..100 (``domain_coordinator``: a bound loopback port per
id), so parallel runs on one machine never see each other; ``LOADOPT_TEST_DOMAIN_ID`` forces one.
"""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
_domain = None  # the domain_coordinator context, held until this process exits


def _claim_domain_id() -> int:
    """A ROS_DOMAIN_ID in 1..100 (inside the documented 0-101 range) that no other process on this
    machine holds: ``domain_coordinator.domain_id()`` (from launch_testing) keeps a loopback port
    bound for as long as the id is in use."""
    global _domain
    forced = os.environ.get("LOADOPT_TEST_DOMAIN_ID")
    if forced:
        return int(forced)
    import domain_coordinator

    _domain = domain_coordinator.domain_id()
    return _domain.__enter__()


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: heavier reliability tests (run by make test and CI)")
    # Before any rclpy.init in this process or any node we start.
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(_claim_domain_id())
    os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")


def pytest_report_header(config):
    return (
        f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID')} "
        f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')}"
    )


def node_command():
    exe = shutil.which("loadopt_node")
    return [exe] if exe else [sys.executable, "-m", "loadopt_ros.ros.node"]


class NodeProcess:
    """``loadopt_node`` in its own process, stopped with SIGINT (then SIGKILL) at the end."""

    def __init__(self, ros_args, log_path: Path, name="loadopt_node"):
        self.log_path = log_path
        self.log = open(log_path, "w")
        self.proc = subprocess.Popen(
            node_command() + ["--ros-args"] + list(ros_args),
            stdout=self.log,
            stderr=subprocess.STDOUT,
            env=dict(os.environ),
            cwd=str(REPO),
        )
        self.name = name

    def output(self) -> str:
        if not self.log.closed:
            self.log.flush()
        return self.log_path.read_text()

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, sig=signal.SIGINT, timeout=10.0):
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self.log.close()
        return self.proc.returncode


@pytest.fixture(scope="session")
def ros():
    """rclpy initialised once for the test process; yields the rclpy module."""
    import rclpy

    rclpy.init()
    yield rclpy
    if rclpy.ok():
        rclpy.shutdown()


# every node handle start_node made, in order; nodes are stopped when the test (or the module,
# for a module fixture's node) that started them ends, so that a long run does not carry dozens
# of idle node processes and their DDS discovery traffic into later tests
_STARTED: list = []


def _close_from(n0: int) -> None:
    for h in _STARTED[n0:]:
        h.close()


@pytest.fixture(scope="module", autouse=True)
def _close_module_nodes():
    """Stops, at the end of a test module, the nodes its module fixtures started."""
    n0 = len(_STARTED)
    yield
    _close_from(n0)


@pytest.fixture(autouse=True)
def _close_test_nodes():
    """Stops, at the end of a test, the nodes the test itself started (module fixtures are set up
    before this fixture, so theirs are not counted here)."""
    n0 = len(_STARTED)
    yield
    _close_from(n0)


@pytest.fixture(scope="session")
def start_node(tmp_path_factory, ros):
    """Factory: start_node(*ros_args, ns=None) -> (NodeProcess, Client) with the service
    available."""
    from loadopt_interfaces.srv import ComputeBestConfiguration

    started = _STARTED

    def factory(*ros_args, ns=None, wait=45.0):
        # every node gets its own namespace, so that nodes of earlier tests never answer
        ns = ns or f"n{len(started)}"
        tmp = tmp_path_factory.mktemp("node")
        args = list(ros_args)
        if not any(str(a).startswith("log_dir:=") for a in args):
            args += ["-p", f"log_dir:={tmp / 'log'}"]
        args += ["-r", f"__ns:=/{ns}"]
        proc = NodeProcess(args, tmp / "node.log")
        client_node = ros.create_node(f"test_client_{len(started)}_{os.getpid()}")
        srv = f"/{ns}/loadopt_node/compute_best_configuration"
        client = client_node.create_client(ComputeBestConfiguration, srv)
        deadline = time.monotonic() + wait
        while not client.wait_for_service(timeout_sec=0.5):
            if not proc.alive() or time.monotonic() > deadline:
                out = proc.output()
                proc.stop()
                raise AssertionError(f"loadopt_node did not offer {srv}; its output:\n{out}")
        # wait_for_service sees the node's request reader; the node must also have discovered our
        # response reader, or Fast DDS drops the response ("failed to send response (timeout)"):
        # a parameter-service round trip shows the node's participant has discovered ours (under
        # load that takes longer than a fixed sleep), then a short sleep for the endpoints
        handle = NodeHandle(proc, client_node, client, srv, tmp, ns)
        handle.wait_until_answering(deadline)
        time.sleep(0.3)
        started.append(handle)
        return handle

    yield factory
    for h in started:
        h.close()


class NodeHandle:
    def __init__(self, proc, client_node, client, srv_name, tmp, ns):
        self.proc, self.client_node, self.client, self.srv_name, self.tmp = (
            proc,
            client_node,
            client,
            srv_name,
            tmp,
        )
        self.fqn = srv_name.rsplit("/", 1)[0]
        self.ns = ns
        from rclpy.executors import SingleThreadedExecutor

        self.executor = (
            SingleThreadedExecutor()
        )  # own executor: other tests' nodes never disturb it
        self.executor.add_node(client_node)
        self._param_clients = {}

    def wait_until_answering(self, deadline: float) -> None:
        """Until the node answers a ``list_parameters`` call from this client node."""
        from rcl_interfaces.srv import ListParameters

        cli = self.client_node.create_client(ListParameters, f"{self.fqn}/list_parameters")
        try:
            while time.monotonic() < deadline:
                if not cli.wait_for_service(timeout_sec=0.5):
                    continue
                fut = cli.call_async(ListParameters.Request())
                self.spin_until(fut, 1.0)
                if fut.done():
                    return
                cli.remove_pending_request(fut)
        finally:
            self.client_node.destroy_client(cli)

    def spin_until(self, future, timeout):
        self.executor.spin_until_future_complete(future, timeout_sec=timeout)

    def topic(self, name: str) -> str:
        """Absolute name of a topic the node resolves as ``name`` (relative) in its namespace."""
        return (
            f"/{self.ns}/{name.lstrip('~/')}"
            if not name.startswith("~/")
            else f"{self.fqn}/{name[2:]}"
        )

    def call(self, request, timeout=60.0, resend_after=10.0):
        """Call the service; if no answer comes within ``resend_after`` s (longer than any solve a
        test asks for), send the request once more: Fast DDS can drop a response when the node has
        not yet discovered this client's response reader (seen here under load)."""
        future = self.client.call_async(request)
        self.spin_until(future, min(timeout, resend_after))
        if not future.done() and timeout > resend_after:
            self.client.remove_pending_request(future)
            future = self.client.call_async(request)
            self.spin_until(future, timeout - resend_after)
        assert future.done(), (
            f"no answer from {self.srv_name} within {timeout} s; node "
            f"output:\n{self.proc.output()}"
        )
        return future.result()

    def set_parameters(self, params, timeout=30.0, atomically=False):
        """params: list of rclpy.parameter.Parameter -> list of SetParametersResult (one if
        atomically). One client per service, made once (a new client's first response can be
        dropped while the node has not discovered it), and the request sent once more if no
        answer came within 10 s, as ``call`` does."""
        from rcl_interfaces.srv import SetParameters, SetParametersAtomically

        srv_type, name = (
            (SetParametersAtomically, "set_parameters_atomically")
            if atomically
            else (SetParameters, "set_parameters")
        )
        if name not in self._param_clients:
            cli = self.client_node.create_client(srv_type, f"{self.fqn}/{name}")
            assert cli.wait_for_service(timeout_sec=10.0)
            time.sleep(0.5)  # the node discovers our response reader
            self._param_clients[name] = cli
        cli = self._param_clients[name]
        req = srv_type.Request()
        req.parameters = [p.to_parameter_msg() for p in params]
        fut = cli.call_async(req)
        self.spin_until(fut, min(timeout, 10.0))
        if not fut.done() and timeout > 10.0:
            cli.remove_pending_request(fut)
            fut = cli.call_async(req)
            self.spin_until(fut, timeout - 10.0)
        assert fut.done(), "set_parameters did not answer"
        result = fut.result()
        return [result.result] if atomically else result.results

    def close(self):
        if getattr(self, "_closed", False):
            return self.proc.proc.returncode
        self._closed = True
        code = self.proc.stop()
        try:
            self.executor.shutdown()
            self.client_node.destroy_node()
        except Exception:
            pass
        return code
