"""Unit checks of the node's bounds and conversions (no DDS): request limits, bounded messages,
the frames a request may name, the alternatives mapping (with a stubbed SolveResult until the
solver returns alternatives), URDF limits, the log-folder probe, parameter coercion."""

import os
from collections import namedtuple

import numpy as np
import pytest

from loadopt_interfaces.srv import ComputeBestConfiguration as Srv
from loadopt_ros.exceptions import InvalidTask, ModelError
from loadopt_ros.result import SolveResult, Status
from loadopt_ros.ros import conversions as C
from loadopt_ros import model_checks as MC
from loadopt_ros import urdf_bounds as U
from loadopt_ros.ros import param_files as PF
from loadopt_ros.ros import params as P
from loadopt_ros import echo as T
from loadopt_ros.model_parameters import model_from_parameters
from loadopt_ros.ros.requests import request_message
from loadopt_ros.ros.task_options import Defaults
from loadopt_ros.robots import load_parameters


def test_busy_status_matches_the_srv():
    assert int(Status.BUSY) == Srv.Response.STATUS_BUSY == 13
    assert not Status.BUSY.success


def test_request_limits_look_at_lengths_only():
    req = Srv.Request()
    req.joint_weights = [1.0] * (C.MAX_NAMES + 1)
    with pytest.raises(InvalidTask, match="joint_weights has 257 entries: at most 256"):
        C.check_request_limits(req)
    req = Srv.Request()
    req.initial.name = ["a" * (C.MAX_TEXT + 5)]
    with pytest.raises(InvalidTask, match=r"initial.name\[0\] has 261 characters"):
        C.check_request_limits(req)
    req = Srv.Request()
    req.max_alternatives = 17
    with pytest.raises(InvalidTask, match="max_alternatives is 17"):
        C.check_request_limits(req)
    C.check_request_limits(Srv.Request())


def test_messages_are_bounded_and_plain():
    assert T.shown(list(range(20))) == "[0, 1, 2, 3, 4, 5, 6, 7, …(12 more)]"
    assert T.shown([np.float64(0.5), np.int64(2)]) == "[0.5, 2]"
    text = C.bounded_message("x" * 5000)
    assert len(text) < 4100 and text.endswith("…(1000 more characters)")
    assert C.bounded_message(f"{[np.float64(0.25), np.True_]}") == "[0.25, True]"


def test_frames_offered_are_the_models_links_not_pinocchio_internals():
    model = model_from_parameters(load_parameters("yumi_right"))
    frames = C.model_frames(model)
    assert "universe" not in frames and not set(frames) & set(model.joint_names)
    assert model.base_frame in frames and model.tcp_frame in frames
    pos, quat = model.tcp_pose(model.neutral())
    req = request_message(pos, quat, pose_frame="world")
    with pytest.raises(InvalidTask, match="TF is not consulted") as exc:
        C.request_to_task(
            req,
            model,
            defaults=Defaults({"objective": "rms", "zeta1": 0.05, "zeta2": 0.0}),
            q_start=None,
        )
    assert "universe" not in str(exc.value)


def test_alternatives_mapped_into_the_response():
    """A stubbed result carrying ``alternatives`` (the agreed NamedTuple fields q, tau, cost):
    the solver side is the log engineer's branch."""
    Alt = namedtuple("Alternative", "q tau cost")
    res = SolveResult(Status.SUCCESS, "ok", joint_names=["a", "b"], q=np.zeros(2), tau=np.ones(2))
    res.alternatives = [Alt(np.array([0.1, 0.2]), np.array([1.0, 2.0]), 3.5)]
    resp = C.fill_response(Srv.Response(), res, Srv.Response().configuration.header.stamp)
    assert list(resp.alternative_costs) == [3.5]
    assert list(resp.alternatives[0].name) == ["a", "b"]
    assert list(resp.alternatives[0].position) == [0.1, 0.2]
    assert list(resp.alternatives[0].effort) == [1.0, 2.0]
    plain = C.fill_response(
        Srv.Response(), SolveResult(Status.SUCCESS, "ok"), resp.configuration.header.stamp
    )
    assert list(plain.alternatives) == [] and list(plain.alternative_costs) == []


def test_urdf_limits_before_any_model_is_built():
    joint = '<joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint>'
    ok = f'<robot name="r"><link name="a"/><link name="b"/>{joint}</robot>'
    U.check_urdf_text(ok, 10**6, 1, "x")
    with pytest.raises(ModelError, match="more than max_joints 1"):
        U.check_urdf_text(ok.replace("</robot>", joint + "</robot>"), 10**6, 1, "x")
    with pytest.raises(ModelError, match="more than max_urdf_bytes 50"):
        U.check_urdf_text(ok, 50, 10, "x")
    with pytest.raises(ModelError, match="not URDF XML"):
        U.check_urdf_text("/tmp/robot.urdf", 10**6, 10, "robot_description")
    laughs = '<!DOCTYPE r [<!ENTITY a "aa"><!ENTITY b "&a;&a;">]><robot>&b;</robot>'
    with pytest.raises(ModelError, match="entities"):
        U.check_urdf_text(laughs, 10**6, 10, "x")


def test_log_dir_probe(tmp_path):
    assert PF.probe_log_dir(str(tmp_path / "new" / "dir")) == ""
    f = tmp_path / "file"
    f.write_text("x")
    assert "is not a folder" in PF.probe_log_dir(str(f))
    if os.geteuid() != 0:  # root may write anywhere but /proc
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o500)
        assert "not writable" in PF.probe_log_dir(str(ro))
    assert "cannot be created" in PF.probe_log_dir("/proc/forbidden")


def test_parameter_coercion():
    assert P.coerce("time_budget", 2) == (2.0, "")
    assert isinstance(P.coerce("time_budget", 2)[0], float)
    assert "must be a number" in P.coerce("time_budget", True)[1]
    assert "within [0.001, 3600]" in P.coerce("time_budget", 0.0)[1]
    assert P.coerce("payload_com", [0, 0, 1]) == ([0.0, 0.0, 1.0], "")
    assert "must be an integer" in P.coerce("max_queue", 2.5)[1]
    assert "not one of" in P.coerce("objective", "least")[1]
    values, problems = P.check_values({"zeta1": float("nan"), "gravity": 1})
    assert len(problems) == 2 and "zeta1" in problems[0] and "gravity" in problems[1]


def test_zeta1_that_leaves_no_range_is_refused():
    model = model_from_parameters(load_parameters("yumi_right"))
    MC.check_zeta1(model, 0.05)
    half = float(np.min(model.upper - model.lower)) / 2
    with pytest.raises(Exception, match="leaves no position range"):
        MC.check_zeta1(model, half)


@pytest.mark.parametrize(
    "weights, names, error",
    [
        ([1.0, 2.0], ["yumi_joint_1_r"], "joint_weight_names has 1 names but joint_weights has 2"),
        ([1.0, 2.0], ["yumi_joint_1_r"] * 2, "joint_weight_names"),
        ([1.0], ["nope"], "'nope' is not a free joint of the model"),
        ([1.0, 2.0], [], "joint_weights has 2 values, the model has 7 free joints"),
        ([1.0], ["yumi_joint_3_r"], None),
    ],
)
def test_request_weights_by_name(weights, names, error):
    """The service's joint_weights / joint_weight_names (conversions.weights_by_name, shared with
    the path action): a named weight lands on its joint, every other joint gets 0."""
    model = model_from_parameters(load_parameters("yumi_right"))
    pos, quat = model.tcp_pose(model.neutral())
    req = request_message(pos, quat, joint_weights=weights, joint_weight_names=names)
    kw = dict(defaults=Defaults({"objective": "rms", "zeta1": 0.05, "zeta2": 0.0}), q_start=None)
    if error is not None:
        with pytest.raises(InvalidTask, match=error):
            C.request_to_task(req, model, **kw)
        return
    task = C.request_to_task(req, model, **kw)[0]
    expected = np.zeros(model.nq)
    expected[list(model.joint_names).index("yumi_joint_3_r")] = 1.0
    assert np.array_equal(task.joint_weights, expected)
