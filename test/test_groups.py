"""Which joints move (loadopt_ros.groups): the chain base_frame -> tcp_frame by default, an SRDF
planning group instead, locked_joints on top; the other joints held and reported. TIAGo of
example-robot-data (tiago_no_hand.urdf: wheels, torso, arm, head; no SRDF there) is the mobile
manipulator. Poses are checked against an independent FK of the FULL pinocchio model with the
held joints at their reported values."""

import importlib.metadata

import numpy as np
import pinocchio as pin
import pytest

from loadopt_ros import groups, search
from loadopt_ros.exceptions import ModelError
from loadopt_ros.model import RobotModel
from loadopt_ros.task import LoadTask
from loadopt_ros.taskfile import task_from_dict, task_to_dict

ARM = [f"arm_{i}_joint" for i in range(1, 8)]
OFF_CHAIN = {"head_1_joint", "head_2_joint", "wheel_left_joint", "wheel_right_joint"}

SRDF = """<robot name="tiago">
  <group name="arm"><chain base_link="torso_lift_link" tip_link="arm_tool_link"/></group>
  <group name="torso"><joint name="torso_lift_joint"/></group>
  <group name="arm_torso"><group name="arm"/><group name="torso"/></group>
  <group name="head"><link name="head_1_link"/><link name="head_2_link"/>
    <joint name="base_footprint_joint"/></group>
  <group name="loop"><group name="loop2"/></group>
  <group name="loop2"><group name="loop"/></group>
</robot>"""


def tiago_urdf():
    for f in importlib.metadata.files("example-robot-data"):
        if str(f).endswith("tiago_description/robots/tiago_no_hand.urdf"):
            return str(f.locate())
    raise FileNotFoundError("example-robot-data has no tiago_no_hand.urdf")


@pytest.fixture(scope="module")
def full():
    return pin.buildModelFromUrdf(tiago_urdf())


def _full_tcp(full, model, q, held):
    """TCP position in base_footprint (the root) from the full model: free joints at q, held
    joints at ``held``, nothing else moved."""
    qf = pin.neutral(full)
    values = {**held, **dict(zip(model.joint_names, q))}
    for name, v in values.items():
        jm = full.joints[full.getJointId(name)]
        if jm.nq == 2:
            qf[jm.idx_q : jm.idx_q + 2] = [np.cos(v), np.sin(v)]
        else:
            qf[jm.idx_q] = v
    data = full.createData()
    pin.framesForwardKinematics(full, data, qf)
    return data.oMf[full.getFrameId("arm_tool_link")].translation.copy()


def test_tiago_by_default_moves_the_chain_and_holds_wheels_and_head(full):
    model = RobotModel.from_urdf(tiago_urdf(), "arm_tool_link")
    assert model.base_frame == "base_footprint"
    assert model.joint_names == ["torso_lift_joint"] + ARM  # the torso is on the chain
    assert set(model.held_joints) == OFF_CHAIN
    assert all(v == 0.0 for v in model.held_joints.values())
    rng = np.random.default_rng(7)
    margin = 0.2 * (model.upper - model.lower)  # torso: 0 .. 0.35 m
    q = rng.uniform(model.lower + margin, model.upper - margin)
    p, quat = model.tcp_pose(q)
    task = LoadTask(position=p, orientation=quat, wrench=[0, 0, -10, 0, 0, 0], collision=False)
    res = search.solve(model, task)
    assert res.success, res.message
    assert res.joint_names == ["torso_lift_joint"] + ARM and res.q.shape == (8,)
    assert set(res.held_joints) == OFF_CHAIN and set(res.to_dict()["held_joints"]) == OFF_CHAIN
    assert "held (not in the chain base_frame -> tcp_frame)" in res.message
    assert "wheel_left_joint" in res.message and "head_2_joint" in res.message
    assert np.allclose(_full_tcp(full, model, res.q, res.held_joints), p, atol=1e-6)


def test_held_values_move_the_model(full):
    """base_frame on the torso link: the torso is off the chain and held at the given value
    (the node: joint_states); the TCP pose in base_footprint follows it."""
    model = RobotModel.from_urdf(
        tiago_urdf(),
        "arm_tool_link",
        base_frame="base_footprint",
        group="arm",
        srdf=SRDF,
        held_values={"torso_lift_joint": 0.3, "head_1_joint": 0.5, "wheel_left_joint": 2.0},
    )
    assert model.joint_names == ARM
    assert model.held_joints["torso_lift_joint"] == pytest.approx(0.3)
    assert model.held_joints["head_1_joint"] == pytest.approx(0.5)
    q = np.array([0.5, 0.3, -1.0, 1.2, 0.3, 0.4, 0.1])
    p, _ = model.tcp_pose(q)
    assert np.allclose(p, _full_tcp(full, model, q, model.held_joints), atol=1e-9)
    low = RobotModel.from_urdf(
        tiago_urdf(), "arm_tool_link", group="arm", srdf=SRDF, held_values={}
    )
    assert p[2] - low.tcp_pose(q)[0][2] == pytest.approx(0.3)  # 0.3 m of torso lift
    # a held value outside the limits is clipped into them (torso 0 .. 0.35 m)
    high = RobotModel.from_urdf(
        tiago_urdf(),
        "arm_tool_link",
        group="arm",
        srdf=SRDF,
        held_values={"torso_lift_joint": 5.0},
    )
    assert high.held_joints["torso_lift_joint"] == pytest.approx(0.35)


def test_srdf_group_forms(full):
    assert groups.group_names(SRDF)[:3] == ["arm", "torso", "arm_torso"]
    names = lambda g: [full.names[j] for j in groups.group_joint_ids(full, SRDF, g)]  # noqa: E731
    assert names("arm") == ARM  # <chain>
    assert names("torso") == ["torso_lift_joint"]  # <joint>
    assert names("arm_torso") == ["torso_lift_joint"] + ARM  # nested, model order
    assert names("head") == ["head_1_joint", "head_2_joint"]  # <link>; a fixed <joint> ignored
    with pytest.raises(ModelError, match="contains itself"):
        groups.group_joint_ids(full, SRDF, "loop")
    with pytest.raises(ModelError, match=r"'gripper' is not a planning group.*'arm_torso'"):
        groups.group_joint_ids(full, SRDF, "gripper")
    with pytest.raises(ModelError, match="needs an SRDF"):
        RobotModel.from_urdf(tiago_urdf(), "arm_tool_link", group="arm")


def test_locked_joints_still_override_the_selection():
    model = RobotModel.from_urdf(
        tiago_urdf(), "arm_tool_link", locked_joints={"arm_7_joint": 0.4, "head_1_joint": 0.2}
    )
    assert model.joint_names == ["torso_lift_joint"] + ARM[:-1]
    assert model.locked_joints == {"arm_7_joint": 0.4, "head_1_joint": 0.2}
    assert set(model.held_joints) == OFF_CHAIN - {"head_1_joint"}


def test_task_file_keys_group_and_held_joints_round_trip(tmp_path):
    srdf = tmp_path / "tiago.srdf"
    srdf.write_text(SRDF)
    d = {
        "robot": {
            "urdf": tiago_urdf(),
            "srdf": str(srdf),
            "tcp_frame": "arm_tool_link",
            "group": "arm",
            "held_joints": {"torso_lift_joint": 0.2},
        },
        "pose": {"position": [0.6, -0.2, 0.8], "orientation": [0, 0, 0, 1]},
        "wrench": [0, 0, -5, 0, 0, 0],
    }
    model, _ = task_from_dict(d)
    assert model.joint_names == ARM and model.group == "arm"
    assert model.held_joints["torso_lift_joint"] == pytest.approx(0.2)
    model2, task2 = task_from_dict(task_to_dict(*task_from_dict(d)))
    assert model2.joint_names == ARM and model2.held_joints == model.held_joints
    with pytest.raises(Exception, match="robot.held_joints.torso_lift_joint"):
        task_from_dict({**d, "robot": {**d["robot"], "held_joints": {"torso_lift_joint": "x"}}})
    with pytest.raises(Exception, match="held_values: 'nope' is not a joint"):
        task_from_dict({**d, "robot": {**d["robot"], "held_joints": {"nope": 0.0}}})


def test_cli_json_names_the_held_joints(tmp_path, capsys):
    """``loadopt solve --json`` and ``loadopt path --json`` carry ``held_joints``."""
    import json

    import yaml

    from loadopt_ros import cli

    model = RobotModel.from_urdf(tiago_urdf(), "arm_tool_link")
    q = 0.5 * (model.lower + model.upper) + 0.1
    p, quat = model.tcp_pose(q)
    robot = {
        "urdf": tiago_urdf(),
        "tcp_frame": "arm_tool_link",
        "held_joints": {"head_1_joint": 0.3},
    }
    task = {
        "robot": robot,
        "pose": {"position": [float(x) for x in p], "orientation": [float(x) for x in quat]},
        "wrench": [0, 0, -5, 0, 0, 0],
        "collision": False,
    }
    (tmp_path / "t.yaml").write_text(yaml.safe_dump(task))
    assert cli.main(["solve", str(tmp_path / "t.yaml"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["held_joints"]) == OFF_CHAIN and out["held_joints"]["head_1_joint"] == 0.3
    assert out["joint_names"] == ["torso_lift_joint"] + ARM
    path = {
        "robot": robot,
        "orientation": [float(x) for x in quat],
        "line": {
            "from": [float(x) for x in p],
            "to": [float(p[0]), float(p[1]) + 0.02, float(p[2])],
            "count": 3,
        },
        "wrench": [0, 0, -5, 0, 0, 0],
        "collision": False,
    }
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(path))
    assert cli.main(["path", str(tmp_path / "p.yaml"), "--json"]) in (0, 1)
    out = json.loads(capsys.readouterr().out)
    assert set(out["held_joints"]) == OFF_CHAIN and "held (not in the chain" in out["message"]
