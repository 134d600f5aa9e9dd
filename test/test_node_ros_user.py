"""What a ROS workspace user sees of the node, through the real ROS interfaces: parameters as
``ros2 param describe/get/set`` show them (the standard rcl_interfaces services: typed empty
arrays, the choices in ``additional_constraints``, doubles that stay doubles), ``/diagnostics``,
the latched ``robot_description_semantic`` topic, and a missing optional package (one warning
at start-up; the path untimed with the reason)."""

import subprocess
import sys
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters
from rclpy.parameter import Parameter, parameter_value_to_python
from std_msgs.msg import String

from loadopt_interfaces.srv import ComputeBestConfiguration as Srv
from loadopt_ros.ros import qos
from loadopt_ros.ros.params import CHOICES, PARAMETERS
from test_node import REPO, generic_q, make_request, shipped_model

EMPTY_ARRAYS = sorted(n for n, s in PARAMETERS.items() if s.default == [])


def _call(handle, srv_type, name, request, timeout=20.0):
    cli = handle.client_node.create_client(srv_type, f"{handle.fqn}/{name}")
    try:
        assert cli.wait_for_service(timeout_sec=10.0)
        fut = cli.call_async(request)
        handle.spin_until(fut, timeout)
        assert fut.done(), f"{name} did not answer"
        return fut.result()
    finally:
        handle.client_node.destroy_client(cli)


def _get(handle, *names):
    values = _call(handle, GetParameters, "get_parameters", GetParameters.Request(names=names))
    return [(v.type, parameter_value_to_python(v)) for v in values.values]


def _set(handle, *params):
    """The standard set_parameters service (what ``ros2 param set`` calls), one result each."""
    return handle.set_parameters(list(params))


@pytest.fixture(scope="module")
def node(start_node):
    return start_node("--params-file", str(REPO / "config" / "yumi_right.yaml"))


def test_describe_shows_each_declared_type_and_the_choices(node):
    req = DescribeParameters.Request(names=sorted(PARAMETERS))
    got = {
        d.name: d for d in _call(node, DescribeParameters, "describe_parameters", req).descriptors
    }
    assert set(got) == set(PARAMETERS)
    assert len(EMPTY_ARRAYS) >= 5, EMPTY_ARRAYS  # effort_limits, mesh_roots, locked_joints, ...
    for name, spec in PARAMETERS.items():
        assert got[name].type == spec.ptype, name  # an empty array is no byte array
        assert not got[name].dynamic_typing, name
    assert (
        got["mesh_roots"].read_only
        and got["mesh_roots"].type == ParameterType.PARAMETER_STRING_ARRAY
    )
    for name, values in CHOICES.items():
        constraint = got[name].additional_constraints
        assert all(v in constraint for v in values), (name, constraint)
    assert "rms" in got["objective"].additional_constraints
    # get: every empty array in its own type, not bytes
    for (kind, value), name in zip(_get(node, *EMPTY_ARRAYS), EMPTY_ARRAYS):
        assert kind == PARAMETERS[name].ptype and list(value) == [], name


def test_set_keeps_doubles_doubles(node):
    # `ros2 param set /loadopt_node time_budget 2`: the integer is taken as the double
    res = _set(node, Parameter("time_budget", Parameter.Type.INTEGER, 2))
    assert res[0].successful, res[0].reason
    assert _get(node, "time_budget") == [(ParameterType.PARAMETER_DOUBLE, 2.0)]
    # an integer array on a double array, an empty array of another element type
    res = _set(
        node,
        Parameter("payload_com", Parameter.Type.INTEGER_ARRAY, [0, 0, 0]),
        Parameter("effort_limits", Parameter.Type.BOOL_ARRAY, []),
    )
    assert all(r.successful for r in res), [r.reason for r in res]
    (k1, v1), (k2, v2) = _get(node, "payload_com", "effort_limits")
    assert k1 == k2 == ParameterType.PARAMETER_DOUBLE_ARRAY and list(v1) == [0.0] * 3 and not v2
    # another type is refused with the reason, the value unchanged
    res = _set(node, Parameter("time_budget", Parameter.Type.STRING, "fast"))
    assert not res[0].successful and "expected 'Type.DOUBLE'" in res[0].reason, res[0].reason
    res = _set(node, Parameter("objective", Parameter.Type.STRING, "least"))
    assert not res[0].successful and "objective 'least' is not one of" in res[0].reason
    assert _get(node, "time_budget", "objective") == [
        (ParameterType.PARAMETER_DOUBLE, 2.0),
        (ParameterType.PARAMETER_STRING, "rms"),
    ]
    _set(node, Parameter("time_budget", Parameter.Type.DOUBLE, 1.0))


def _diagnostics(handle, until, timeout=15.0):
    """The DiagnosticArrays of ``handle``'s node (other nodes' left out) until ``until(arrays)``
    or ``timeout`` s."""
    got = []

    def take(msg):
        if msg.status and msg.status[0].hardware_id == handle.fqn:
            got.append(msg)

    sub = handle.client_node.create_subscription(DiagnosticArray, "/diagnostics", take, 10)
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not until(got):
            handle.executor.spin_once(timeout_sec=0.1)
    finally:
        handle.client_node.destroy_subscription(sub)
    return list(got)


def _entry(array, part):
    (s,) = [s for s in array.status if s.name.endswith(": " + part)]
    return s, {kv.key: kv.value for kv in s.values}


def test_diagnostics_report_model_solves_log_paths_follow(node):
    model = shipped_model("yumi_right")
    q0 = generic_q(model)
    before = _diagnostics(node, lambda a: len(a) >= 1)
    served0 = int(_entry(before[-1], "solves")[1]["served"]) if before else 0
    assert node.call(make_request(model, q0, initial=q0)).success
    arrays = _diagnostics(
        node, lambda a: any(int(_entry(x, "solves")[1]["served"]) > served0 for x in a[-1:])
    )
    assert len(arrays) >= 1
    last = arrays[-1]
    assert [s.name.split(": ")[-1] for s in last.status] == [
        "model",
        "solves",
        "paths",
        "log",
        "follow",
    ]
    level, values = _entry(last, "model")
    assert level.level == DiagnosticStatus.OK and values["tcp_frame"] == "yumi_tcp_r"
    assert "robot_model 'yumi_right'" in values["source"] and values["joints"] == "7"
    level, values = _entry(last, "solves")
    assert int(values["served"]) == served0 + 1 and int(values["succeeded"]) >= 1
    level, values = _entry(last, "log")
    assert values["state"] == "ok" and values["file"].endswith(".mcap")
    assert float(values["free_mib"]) > 0
    assert _entry(last, "follow")[1]["state"] == "idle"
    assert _entry(last, "paths")[1]["in_flight"] == "0"


def test_robot_description_semantic_topic(start_node, ros):
    handle = start_node("--params-file", str(REPO / "config" / "yumi_right.yaml"))
    pub_node = ros.create_node("srdf_publisher")
    pub = pub_node.create_publisher(
        String, handle.topic("robot_description_semantic"), qos.latched()
    )
    srdf = (REPO / "robots" / "yumi_right.srdf").read_text()

    def source():
        arrays = _diagnostics(handle, lambda a: len(a) >= 2)
        return _entry(arrays[-1], "model")[1]["source"]

    try:
        assert "SRDF: the shipped robots/yumi_right.srdf" in source()
        pub.publish(String(data=srdf))  # latched, as move_group publishes it
        deadline = time.monotonic() + 20
        while "robot_description_semantic topic" not in source() and time.monotonic() < deadline:
            pass
        assert "SRDF: the robot_description_semantic topic" in source()
        # the same checks as the parameter: a path is no SRDF, an SRDF that disables nothing
        # leaves adjacent links closer than the margin: refused, the previous model serves
        for text, said in (
            ("/etc/hostname", "is not SRDF XML"),
            ("<robot name='r'/>", "closer than"),
        ):
            pub.publish(String(data=text))  # one at a time: the topic keeps the last one only
            deadline = time.monotonic() + 20
            while said not in handle.proc.output() and time.monotonic() < deadline:
                time.sleep(0.1)
            assert said in handle.proc.output(), handle.proc.output()[-3000:]
        model = shipped_model("yumi_right")
        q0 = generic_q(model)
        r = handle.call(make_request(model, q0, initial=q0))
        assert r.success, r.message
        # the parameter wins over the topic
        res = handle.set_parameters(
            [Parameter("robot_description_semantic", Parameter.Type.STRING, srdf)]
        )
        assert res[0].successful, res[0].reason
        assert "SRDF: the robot_description_semantic parameter" in source()
    finally:
        pub_node.destroy_node()


BLOCKER = """
import importlib.abc, os, sys
class _Blocked(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in os.environ.get("LOADOPT_TEST_BLOCK", "").split(","):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None
sys.meta_path.insert(0, _Blocked())
"""


def block(tmp_path, monkeypatch, module):
    """Python processes started from here cannot import ``module`` (a sitecustomize blocker)."""
    import os

    (tmp_path / "blocker").mkdir()
    (tmp_path / "blocker" / "sitecustomize.py").write_text(BLOCKER)
    monkeypatch.setenv("PYTHONPATH", f"{tmp_path / 'blocker'}:{os.environ.get('PYTHONPATH', '')}")
    monkeypatch.setenv("LOADOPT_TEST_BLOCK", module)


@pytest.fixture
def without_toppra(tmp_path, monkeypatch):
    block(tmp_path, monkeypatch, "toppra")


def test_missing_toppra_one_warning_and_an_untimed_path(without_toppra, start_node):
    probe = subprocess.run(
        [sys.executable, "-c", "import toppra"], capture_output=True, text=True, timeout=60
    )
    assert probe.returncode != 0 and "toppra" in probe.stderr  # the blocker works
    out = subprocess.run(
        ["loadopt", "path", str(REPO / "examples" / "yumi_path_press_edge.yaml"), "--quiet"],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=str(REPO),
    )
    assert out.returncode in (0, 1), out.stderr
    assert "internal error" not in out.stderr + out.stdout
    assert "not timed" in out.stdout and "needs toppra, which is not installed" in out.stdout
    handle = start_node("--params-file", str(REPO / "config" / "yumi_right.yaml"))
    lines = [x for x in handle.proc.output().splitlines() if "toppra is not installed" in x]
    assert len(lines) == 1 and "WARN" in lines[0], lines
    model = shipped_model("yumi_right")
    q0 = generic_q(model)
    r = handle.call(make_request(model, q0, initial=q0))
    assert r.status != Srv.Response.STATUS_INTERNAL_ERROR and r.success, r.message


def readme_interfaces():
    """(kind, name) of every row of the README's interface table, in order."""
    rows = []
    for line in (REPO / "README.md").read_text().splitlines():
        cells = [c.strip() for c in line.split("|")[1:-1]]
        kinds = ("service", "subscription", "publisher", "action", "service events")
        if len(cells) == 4 and cells[0] in kinds:
            for name in cells[1].split("` (")[0].split(","):
                rows.append((cells[0], name.strip().strip("`")))
    return rows


def test_readme_interface_table_one_row_per_interface_each_real(node):
    """No interface twice, and each one the README names is offered by the running node (the
    ROS graph: publishers, subscriptions, services of the node; an action by its services)."""
    rows = readme_interfaces()
    assert len(rows) == len(set(rows)) >= 14, rows
    n, fqn = node.client_node, node.fqn
    name, ns = fqn.rsplit("/", 1)[1], fqn.rsplit("/", 1)[0]
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        pubs = {t for t, _ in n.get_publisher_names_and_types_by_node(name, ns)}
        subs = {t for t, _ in n.get_subscriber_names_and_types_by_node(name, ns)}
        # the 100 Hz streams are held by the stream reader node <name>_streams (README)
        subs |= {t for t, _ in n.get_subscriber_names_and_types_by_node(f"{name}_streams", ns)}
        srvs = {t for t, _ in n.get_service_names_and_types_by_node(name, ns)}
        if (
            "/diagnostics" in pubs
            and f"{fqn}/follow/_action/send_goal" in srvs
            and node.topic("joint_states") in subs
        ):
            break
        time.sleep(0.2)

    def absolute(x):
        return x if x.startswith("/") else node.topic(x)

    for kind, x in rows:
        if kind == "service":
            assert absolute(x) in srvs, x
        elif kind == "action":
            assert absolute(x) + "/_action/send_goal" in srvs, x
        elif kind == "publisher":
            assert absolute(x) in pubs, (x, sorted(pubs))
        elif kind == "subscription":
            assert absolute(x) in subs, (x, sorted(subs))


def test_missing_rosbags_one_warning_and_each_response_says_why(tmp_path, monkeypatch, start_node):
    block(tmp_path, monkeypatch, "rosbags")
    handle = start_node("--params-file", str(REPO / "config" / "yumi_right.yaml"))
    lines = [x for x in handle.proc.output().splitlines() if "rosbags is not installed" in x]
    assert len(lines) == 1 and "WARN" in lines[0] and "solve log" in lines[0], lines
    model = shipped_model("yumi_right")
    q0 = generic_q(model)
    r = handle.call(make_request(model, q0, initial=q0))
    assert r.success and not r.logged, r.message
    assert "needs rosbags, which is not installed" in r.log_message, r.log_message
    arrays = _diagnostics(handle, lambda a: len(a) >= 1)
    level, values = _entry(arrays[-1], "log")
    assert level.level == DiagnosticStatus.WARN and values["state"] == "off"
    assert "rosbags" in level.message


def test_diagnostics_counting_rules(tmp_path):
    """The pure parts of ros/diagnostics.py: the overrun rule, the counters' periods, free space
    (checked against os.statvfs of the same file system)."""
    import os

    from loadopt_ros.ros import diagnostics as d

    assert not d.over_budget(1.05, 0.0, 1.0) and d.over_budget(1.2, 0.0, 1.0)
    assert d.over_budget(1.0, 0.5, 0.3) and not d.over_budget(5.0, 0.0, None)  # None: not solved
    c = d.Counts()
    c.add("served", "busy")
    c.add("served")
    assert c.take() == ({"served": 2, "busy": 1}, {"served": 2, "busy": 1})
    assert c.take() == ({"served": 2, "busy": 1}, {})  # a new period
    st = os.statvfs(tmp_path)
    free = d.free_mib(str(tmp_path / "not" / "yet"))  # the nearest existing folder's
    assert abs(free - st.f_bavail * st.f_frsize / 2**20) < 64
