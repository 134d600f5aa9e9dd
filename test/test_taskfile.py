"""Task files: round trip, shipped-model resolution, and a clear error for each bad value."""

import os

import numpy as np
import pytest
import yaml

from loadopt_ros.exceptions import FrameNotFound, InvalidTask, JointNotFound, LoadoptError
from loadopt_ros.taskfile import dump_task_file, load_task_file, task_from_dict, task_to_dict

from solver_common import DATA

RRC = os.path.join(DATA, "solver_rrc.urdf")


def _reachable_position():
    from solver_common import rrc

    return [float(x) for x in rrc().tcp_pose([0.3, 0.4, 0.05, 0.5])[0]]


def base_dict():
    return {
        "robot": {
            "urdf": "solver_rrc.urdf",
            "tcp_frame": "tool",
            "base_frame": "base",
            "gravity": True,
            "payload": {"mass": 0.1, "com": [0, 0, 0.01]},
        },
        "pose": {"position": _reachable_position(), "orientation": [0, 0, 0, 1]},
        "fixed_axes": [1, 1, 1, 0, 0, 0],
        "wrench": [0, 0, -5, 0, 0, 0],
        "joint_weights": [1, 1, 1, 1],
        "objective": "rms",
        "q_init": [0.1, 0.2, 0.0, 0.3],
        "zeta1": 0.02,
        "time_budget": 0.5,
    }


def test_relative_urdf_and_round_trip(tmp_path):
    model, task = task_from_dict(base_dict(), DATA)
    assert model.joint_names == ["j_cont", "j_unal", "j_pris", "j_wrist"]
    assert (
        model.payload_mass == 0.1
        and task.zeta1 == 0.02
        and list(task.fixed_axes) == [1, 1, 1, 0, 0, 0]
    )
    path = tmp_path / "task.yaml"
    dump_task_file(path, model, task)
    assert "urdf_xml" in yaml.safe_load(path.read_text())["robot"]
    m2, t2 = load_task_file(path)
    assert m2.joint_names == model.joint_names and m2.base_frame == "base"
    assert np.allclose(t2.position, task.position) and np.allclose(t2.q_init, task.q_init)
    assert task_to_dict(m2, t2) == task_to_dict(model, task)
    # the other export form: URDF written next to the task file
    dump_task_file(tmp_path / "t2.yaml", model, task, urdf_path="robot.urdf")
    assert yaml.safe_load((tmp_path / "t2.yaml").read_text())["robot"]["urdf"] == "robot.urdf"
    m3, _ = load_task_file(tmp_path / "t2.yaml")
    assert m3.joint_names == model.joint_names


def test_shipped_model_name():
    d = base_dict()
    d["robot"] = {"model": "yumi_right"}
    d.pop("joint_weights"), d.pop("q_init")
    model, task = task_from_dict(d, DATA)
    assert model.nq == 7 and model.tcp_frame == "yumi_tcp_r"
    d["robot"] = {"model": "no_such_robot"}
    with pytest.raises(LoadoptError, match="no_such_robot"):
        task_from_dict(d, DATA)


@pytest.mark.parametrize(
    "change, error, text",
    [
        (lambda d: d["robot"].update(tcp_frame="tool0"), FrameNotFound, "tool0"),
        (lambda d: d["robot"].update(locked_joints={"elbow": 0.0}), JointNotFound, "elbow"),
        (lambda d: d.update(wrench=[0, 0, 1]), InvalidTask, "wrench must have 6 values"),
        (lambda d: d.update(q_init=[0, 0]), InvalidTask, "q_init has 2 values"),
        (
            lambda d: d.update(joint_weights=[1, 1, 1, 1, 1]),
            InvalidTask,
            "joint_weights has 5 values",
        ),
        (
            lambda d: d["pose"].update(position=[0.1, float("nan"), 0]),
            InvalidTask,
            r"pose.position\[1\]",
        ),
        (lambda d: d["pose"].update(orientation=[0, 0, 0, 0]), InvalidTask, "zero quaternion"),
        (lambda d: d.update(objective="min"), InvalidTask, "'min'"),
        (lambda d: d.update(fixed_axes=[1, 1, 1, 2, 0, 0]), InvalidTask, r"fixed_axes\[3\]"),
        (lambda d: d.update(colour="red"), InvalidTask, "'colour'"),
        (lambda d: d["robot"].update(urdf="missing.urdf"), LoadoptError, "missing.urdf"),
    ],
)
def test_bad_values_are_named(change, error, text):
    d = base_dict()
    change(d)
    with pytest.raises(error, match=text):
        task_from_dict(d, DATA)
