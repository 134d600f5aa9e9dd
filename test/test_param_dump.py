"""A parameter file as ``ros2 param dump`` writes it starts the node (issue: its empty arrays
arrive through rcl as unset, PARAMETER_NOT_SET, and were refused). There is no ``ros2`` CLI
here, so the test does what ``ros2 param dump`` does: every parameter of a running node through
the standard ``list_parameters`` / ``get_parameters`` services, dotted names nested, written as
block YAML under ``/<node>:`` and ``ros__parameters:``; then a node at the root namespace is
started with that file (its entry ``/loadopt_node:``) and must serve, with the defaults for the
unset values."""

import time

import numpy as np
import yaml
from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.parameter import parameter_value_to_python

from conftest import NodeHandle, NodeProcess
from loadopt_interfaces.srv import ComputeBestConfiguration
from loadopt_ros.ros.params import PARAMETERS
from test_node import REPO, generic_q, make_request, shipped_model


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


def dump(handle) -> dict:
    """``ros2 param dump``'s dict of the node: {node: {ros__parameters: nested values}}."""
    names = sorted(
        _call(handle, ListParameters, "list_parameters", ListParameters.Request()).result.names
    )
    req = GetParameters.Request(names=names)
    values = _call(handle, GetParameters, "get_parameters", req).values
    params = {}
    for name, value in zip(names, values):
        v = parameter_value_to_python(value)
        v = list(v) if isinstance(v, (list, tuple)) or hasattr(v, "tolist") else v
        where = params
        *parents, leaf = name.split(".")
        for p in parents:
            where = where.setdefault(p, {})
        where[leaf] = v
    return {"/loadopt_node": {"ros__parameters": params}}


def test_a_param_dump_file_with_empty_arrays_starts_the_node(start_node, ros, tmp_path):
    first = start_node("--params-file", str(REPO / "config" / "yumi_right.yaml"))
    d = dump(first)
    params = d["/loadopt_node"]["ros__parameters"]
    params["log_dir"] = str(tmp_path / "log2")  # the second node's own log folder
    empty = sorted(
        k for k, v in params.items() if v == [] or (isinstance(v, dict) and [] in v.values())
    )
    assert len(empty) >= 5, empty  # arm_angle_limits, effort_limits, locked_joints, ...
    assert set(PARAMETERS) <= {
        f"{k}.{kk}" if isinstance(v, dict) else k
        for k, v in params.items()
        for kk in (v if isinstance(v, dict) else [None])
    }
    file = tmp_path / "dump.yaml"
    file.write_text(yaml.safe_dump(d, default_flow_style=False))
    text = file.read_text()
    assert text.startswith("/loadopt_node:\n  ros__parameters:\n")
    assert "  arm_angle_limits: []\n" in text and "    names: []\n" in text
    proc = NodeProcess(["--params-file", str(file)], tmp_path / "node.log")
    client_node = ros.create_node("param_dump_client")
    srv = "/loadopt_node/compute_best_configuration"
    handle = NodeHandle(
        proc,
        client_node,
        client_node.create_client(ComputeBestConfiguration, srv),
        srv,
        tmp_path,
        "",
    )
    try:
        deadline = time.monotonic() + 45.0
        while not handle.client.wait_for_service(timeout_sec=0.5):
            assert proc.alive(), f"the node exited: {proc.output()}"
            assert time.monotonic() < deadline, proc.output()
        handle.wait_until_answering(deadline)
        time.sleep(0.3)
        model = shipped_model("yumi_right")
        q = generic_q(model)
        r = handle.call(make_request(model, q, initial=q))
        assert r.success and list(r.configuration.name) == list(model.joint_names), r.message
        assert np.isfinite(r.cost) and r.logged, r.log_message
        assert (tmp_path / "log2").is_dir()
        # the unset values are the defaults, and get_parameters says so
        names = ["arm_angle_limits", "locked_joints.names", "effort_limits", "tcp_frame"]
        got = _call(handle, GetParameters, "get_parameters", GetParameters.Request(names=names))
        values = [parameter_value_to_python(v) for v in got.values]
        assert [list(v) for v in values[:3]] == [[], [], []] and values[3] == params["tcp_frame"]
        assert all(v.type != 0 for v in got.values)  # not PARAMETER_NOT_SET
    finally:
        handle.close()
