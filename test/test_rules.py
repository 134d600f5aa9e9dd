"""The input rules of ``loadopt_ros/rules.py``: every front end (task file, path file, the node's
request, goal and parameter conversions, studies) gives the same verdict on the same boundary
values; the frame geometry of ``loadopt_ros/frames.py`` against forward kinematics."""

import copy
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest
import yaml

from loadopt_ros import frames, request, request_rules, rules, task
from loadopt_ros.collision import obstacle_from_dict
from loadopt_ros.constraints.arm_angle import STRUCTURES, find_structure
from loadopt_ros.exceptions import InvalidTask, LoadoptError
from loadopt_ros.manifold import TaskManifold
from loadopt_ros.path.pathfile import path_from_dict
from loadopt_ros import model_checks
from loadopt_ros.ros import conversions, params, task_options
from loadopt_ros.ros.requests import request_message
from loadopt_ros.study import StudyError, geometry, sweeps
from loadopt_ros.taskfile import task_from_dict
from solver_common import shipped

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
TASK_FILE = yaml.safe_load((EXAMPLES / "yumi_push.yaml").read_text())
PATH_FILE = yaml.safe_load((EXAMPLES / "yumi_path_press_edge.yaml").read_text())
PATH_FILE["line"]["count"] = 2
TOL = rules.QUATERNION_TOLERANCE
Q0 = np.array(TASK_FILE["pose"]["orientation"]) / np.linalg.norm(TASK_FILE["pose"]["orientation"])
# norms just inside and just outside 1 +- the tolerance
INSIDE = (1.0 - 0.999 * TOL, 1.0, 1.0 + 0.999 * TOL)
OUTSIDE = (1.0 - 1.001 * TOL, 1.0 + 1.001 * TOL, 0.5)


@pytest.fixture(scope="module")
def yumi():
    return task_from_dict(copy.deepcopy(TASK_FILE), str(EXAMPLES))[0]


def _verdict(call) -> bool:
    """True if ``call()`` accepts, False if it refuses with a front end's input error."""
    try:
        call()
    except (InvalidTask, StudyError, LoadoptError):
        return False
    return True


def _quaternion_front_ends(q, model):
    """name -> callable: the quaternion ``q`` through each front end."""
    d = copy.deepcopy(TASK_FILE)
    d["pose"]["orientation"] = q.tolist()
    p = copy.deepcopy(PATH_FILE)
    p["orientation"] = q.tolist()
    ob = {"id": "b", "shape": "box", "dimensions": [0.1, 0.1, 0.1]}
    ob["pose"] = {"position": [1.0, 0.0, 0.0], "orientation": q.tolist()}
    msg = task_options.obstacle_to_msg(
        obstacle_from_dict({**ob, "pose": {"position": [1.0, 0, 0]}})
    )
    msg.pose.orientation.x, msg.pose.orientation.y = float(q[0]), float(q[1])
    msg.pose.orientation.z, msg.pose.orientation.w = float(q[2]), float(q[3])
    req = request_message(d["pose"]["position"], q.tolist())
    defaults = task_options.Defaults({"objective": "rms", "zeta1": 0.05, "zeta2": 0.0})
    return {
        "task file": lambda: task_from_dict(d, str(EXAMPLES)),
        "path file": lambda: path_from_dict(p, str(EXAMPLES)),
        "task-file obstacle": lambda: obstacle_from_dict(ob),
        "service request": lambda: conversions.request_to_task(
            req, model, defaults=defaults, q_start=None
        ),
        "path goal pose": lambda: conversions.pose_to_arrays(req.tcp_pose.pose, "poses[0]"),
        "request obstacle": lambda: task_options.obstacle_from_msg(msg),
        "study placement": lambda: geometry.rotation_from(quaternion=q),
        "study orientations": lambda: sweeps.orientations([q.tolist()]),
    }


@pytest.mark.parametrize("norm", INSIDE + OUTSIDE)
def test_unit_quaternion_same_verdict_in_every_front_end(norm, yumi):
    q = norm * Q0
    expected = norm in INSIDE
    assert rules.is_unit_norm(rules.quaternion_norm(q)) is expected
    verdicts = {k: _verdict(f) for k, f in _quaternion_front_ends(q, yumi).items()}
    assert verdicts == {k: expected for k in verdicts}


def test_the_axes_are_one_tuple():
    assert rules.AXES == ("x", "y", "z", "rx", "ry", "rz")
    assert task.AXES is conversions.AXES is rules.AXES


def _limited(model, zeta1):
    return TaskManifold(model, task.LoadTask([0.3, -0.5, 1.0], Q0, np.zeros(6), zeta1=zeta1))


def test_zeta1_of_half_a_range_is_refused_by_the_solver_and_the_node():
    # the joint keeps [lower + zeta1, upper - zeta1]: at zeta1 = half its range that is one
    # position and no motion. The solver used to accept exactly that (lo > hi refused only),
    # the node refused it (span <= 2 zeta1): both refuse it now.
    model = shipped("yumi_right", position_limits={"yumi_joint_1_r": (-0.5, 0.5)})
    assert rules.joints_without_range(model.lower, model.upper, 0.5).tolist() == [0]
    for zeta1, ok in ((0.5 - 1e-9, True), (0.5, False), (0.6, False)):
        assert _verdict(lambda: _limited(model, zeta1)) is ok, zeta1
        assert _verdict(lambda: model_checks.check_zeta1(model, zeta1)) is ok, zeta1
    with pytest.raises(InvalidTask, match="leaves no range for joint 'yumi_joint_1_r'"):
        _limited(model, 0.5)
    with pytest.raises(LoadoptError, match=r"leaves no position range on the joints \['yumi_j"):
        model_checks.check_zeta1(model, 0.5)
    free = np.array([-np.inf, -1.0]), np.array([np.inf, np.inf])
    assert rules.joints_without_range(*free, 10.0).size == 0  # an unlimited side: always a range


ARM_LIMITS = [
    ([-1.0, 0.5], True),
    ([-math.pi, math.pi], True),
    ([-math.pi - 0.5e-9, 0.0], True),  # within ARM_ANGLE_SLACK: taken as -pi
    ([0.0, rules.MIN_ARM_ANGLE_WIDTH - 0.5e-9], True),
    ([-math.pi - 2e-9, 0.0], False),
    ([0.0, math.pi + 2e-9], False),
    ([0.0, rules.MIN_ARM_ANGLE_WIDTH - 2e-9], False),
    ([0.5, 0.5], False),
    ([1.0, 0.5], False),
]


@pytest.mark.parametrize("lim, ok", ARM_LIMITS)
def test_arm_angle_range_same_verdict_in_every_front_end(lim, ok):
    lim = [float(v) for v in lim]
    verdicts = {
        "task": _verdict(lambda: task.LoadTask([0, 0, 0], Q0, np.zeros(6), arm_angle_limits=lim)),
        "request": _verdict(lambda: request_rules.arm_angle_bounds(lim, "arm_angle_limits")),
        "parameter": not params.check_values({"arm_angle_limits": lim})[1],
    }
    assert verdicts == {"task": ok, "request": ok, "parameter": ok}


def test_arm_angle_clipped_and_the_whole_circle():
    lo, hi = rules.arm_angle_range(-math.pi - 0.5e-9, 0.0)
    assert lo == -math.pi and hi == 0.0
    t = task.LoadTask([0, 0, 0], Q0, np.zeros(6), arm_angle_limits=(-math.pi - 0.5e-9, 0.0))
    assert t.arm_angle_limits == (-math.pi, 0.0)
    # a request's [-pi, pi] is no bound (the message's way to say none), a task keeps it
    assert request_rules.arm_angle_bounds([-math.pi, math.pi], "arm_angle_limits") is None
    assert task.LoadTask([0, 0, 0], Q0, np.zeros(6), arm_angle_limits=(-math.pi, math.pi))
    with pytest.raises(InvalidTask, match=r"arm_angle_limits \[1.0, 0.5\] must be \[min, max\]"):
        rules.arm_angle_range(1.0, 0.5)


def test_arm_angle_structure_one_search(yumi):
    assert find_structure(yumi.joint_names) == STRUCTURES[0]
    model_checks.check_arm_angle(yumi, [-1.0, 0.5])
    names = ["yumi_joint_2_r", "yumi_joint_3_r"]  # no wrist joint
    assert find_structure(names) is None
    ur = shipped("ur5e_track")
    assert find_structure(ur.joint_names) is None
    with pytest.raises(InvalidTask, match="shoulder-elbow-wrist"):
        model_checks.check_arm_angle(ur, [-1.0, 0.5])
    t = task.LoadTask([0.4, 0.1, 0.4], [1, 0, 0, 0], np.zeros(6), arm_angle_limits=(-1.0, 0.5))
    with pytest.raises(InvalidTask, match="shoulder-elbow-wrist"):
        TaskManifold(ur, t)


@pytest.mark.parametrize(
    "budget, request_answer, goal_answer",
    [
        (0.0, 7.0, 7.0),
        (2.5, 2.5, 2.5),
        (request_rules.MAX_TIME_BUDGET, 3600.0, 3600.0),
        (request_rules.MAX_TIME_BUDGET + 1e-9, 3600.0 + 1e-9, None),
        (-1e-12, None, None),
        (math.inf, None, None),
        (math.nan, None, None),
    ],
)
def test_time_budget_same_rule_for_requests_and_goals(budget, request_answer, goal_answer, yumi):
    req = request_message(TASK_FILE["pose"]["position"], Q0.tolist(), time_budget=budget)
    goal = SimpleNamespace(time_budget=budget)

    def answer(call):
        try:
            return call()
        except InvalidTask as e:
            assert str(e).startswith(f"time_budget is {float(budget)}: must be ")
            return None

    values = {"time_budget": 7.0, "objective": "rms", "zeta1": 0.05, "zeta2": 0.0}
    defaults = task_options.Defaults(values)

    def service():
        return conversions.request_to_task(req, yumi, defaults=defaults, q_start=None)[
            0
        ].time_budget

    only = ("time_budget",)
    at_arrival = lambda: task_options.from_request(req, defaults, only)["time_budget"]  # noqa: E731
    assert answer(at_arrival) == request_answer
    assert answer(service) == request_answer
    assert answer(lambda: conversions.goal_budget(goal, 7.0)) == goal_answer
    assert answer(lambda: rules.time_budget(budget, 7.0)) == request_answer


def test_time_budget_messages_stay_the_same():
    with pytest.raises(InvalidTask) as e:
        rules.time_budget(-1.0, 1.0)
    assert str(e.value) == "time_budget is -1.0: must be >= 0 s (0 = the node's default)"
    with pytest.raises(InvalidTask) as e:
        conversions.goal_budget(SimpleNamespace(time_budget=5000.0), 1.0)
    assert str(e.value) == (
        "time_budget is 5000.0: must be within [0, 3600] s (0 = the node's path_time_budget)"
    )


def _transform(model, q, frame):
    p, quat = model.frame_pose(q, frame)
    return pin.XYZQUATToSE3(np.concatenate([p, quat]))


def test_pose_and_wrench_in_a_moving_frame_into_base(yumi):
    q = np.array(TASK_FILE["q_init"])
    look = frames.Frames(yumi, q)
    frame = "yumi_link_4_r"
    base_T_frame, base_T_tcp = _transform(yumi, q, frame), _transform(yumi, q, yumi.tcp_frame)
    frame_T_tcp = base_T_frame.actInv(base_T_tcp)
    given = pin.SE3ToXYZQUAT(frame_T_tcp)
    p, quat = frames.pose_in_base(given[:3], given[3:], frame, look, "pose")
    assert np.allclose(p, base_T_tcp.translation, atol=1e-12)
    assert np.allclose(pin.XYZQUATToSE3(np.r_[p, quat]).rotation, base_T_tcp.rotation, atol=1e-12)
    assert look.is_moving(frame) and frames.model_frames(yumi) == look.names
    w = frames.wrench_in_base(np.r_[0, 0, 2.0, 0, 0, 0], frame, look, quat, "wrench")
    assert np.allclose(w[:3], 2.0 * base_T_frame.rotation[:, 2], atol=1e-12)
    position = given[:3]
    assert frames.pose_in_base(position, given[3:], "", look, "pose")[0] is position


def test_unknown_frame_refused_in_the_core_and_bounded_in_the_node(yumi):
    with pytest.raises(InvalidTask, match="pose 'world2' is not a frame of the model") as core:
        frames.Frames(yumi, None).transform("world2", "pose")
    with pytest.raises(InvalidTask, match="more") as node:
        request.bounded_frames(yumi, None).transform("world2", "pose")
    assert str(core.value).startswith(str(node.value).split(", or one of")[0])


def test_unknown_frame_lists_the_likely_frames_first(yumi):
    """The node shows 8 of the model's frames: the TCP and base frames and the names close
    to the wrong one come first, not the first links of the model."""
    with pytest.raises(InvalidTask) as exc:
        request.bounded_frames(yumi, None).transform("world", "pose")
    listed = str(exc.value).split("or one of [")[1]
    assert listed.startswith(f"{yumi.tcp_frame!r}, {yumi.base_frame!r}"), listed
    assert "more)" in listed  # still bounded
    with pytest.raises(InvalidTask) as exc:
        request.bounded_frames(yumi, None).transform("yumi_link_7", "pose")
    listed = str(exc.value).split("or one of [")[1].split(", ")
    assert "'yumi_link_7_r'" in listed[:3], listed  # the close name among the first
    everything = frames.frames_for_message(yumi, frames.model_frames(yumi), "x")
    assert sorted(everything) == sorted(frames.model_frames(yumi))  # each frame once
