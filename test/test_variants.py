"""The model a request solves on (loadopt_ros/variants.py): the request's group, the held
joints at their joint_states values (quantised), the per-worker LRU cache; checked against
models built directly (RobotModel.from_urdf with the same selection and values)."""

from types import SimpleNamespace

import numpy as np
import pytest

from loadopt_ros import robots, search
from loadopt_ros.model import RobotModel
from loadopt_ros import variants
from loadopt_ros.model_parameters import model_from_parameters
from loadopt_ros.statics import joint_loads
from loadopt_ros.task import LoadTask
from test_groups import ARM, SRDF, tiago_urdf


def _js(**values):
    return SimpleNamespace(name=list(values), position=[float(v) for v in values.values()])


@pytest.fixture()
def tiago():
    xml = open(tiago_urdf()).read()
    return RobotModel.from_urdf(xml, "arm_tool_link", srdf=SRDF)


def test_no_group_and_no_joint_states_is_the_serving_model(tiago):
    assert variants.model_for(tiago, "", None) == (tiago, None)
    # joint_states of the free joints only, or equal held values: still the serving model
    js = _js(arm_1_joint=0.3, head_1_joint=0.0, wheel_left_joint=5.0)
    assert variants.model_for(tiago, "", js)[0] is tiago


def test_held_values_from_joint_states_build_a_variant_like_a_direct_build(tiago):
    js = _js(head_1_joint=0.40004, head_2_joint=-0.3, wheel_left_joint=12.0, arm_1_joint=0.1)
    model, note = variants.model_for(tiago, "", js)
    assert model is not tiago and "joint_states" in note
    assert model.joint_names == tiago.joint_names
    # quantised to HELD_STEP; the wheel (continuous) keeps its value
    assert model.held_joints["head_1_joint"] == pytest.approx(0.4, abs=1e-12)
    assert model.held_joints["head_2_joint"] == pytest.approx(-0.3)
    assert model.held_joints["wheel_left_joint"] == 0.0
    direct = RobotModel.from_urdf(
        open(tiago_urdf()).read(), "arm_tool_link", held_values=model.held_joints
    )
    q = direct.neutral() + 0.1
    assert np.allclose(model.tcp_pose(q)[0], direct.tcp_pose(q)[0])
    w = np.array([0, 0, -5.0, 0, 0, 0])
    assert np.allclose(joint_loads(model, q, w), joint_loads(direct, q, w))
    # the same values again: the cached model
    assert variants.model_for(tiago, "", js)[0] is model


def test_request_group_and_the_cache_bound(tiago):
    model, note = variants.model_for(tiago, "arm", None)
    assert model.joint_names == ARM and "group 'arm'" in note
    assert "torso_lift_joint" in model.held_joints
    for k in range(variants.MAX_VARIANTS + 3):
        variants.model_for(tiago, "arm", _js(torso_lift_joint=0.01 * (k + 1)))
    assert len(tiago.__dict__["_variants"]) == variants.MAX_VARIANTS
    held = variants.model_for(tiago, "arm", _js(torso_lift_joint=0.2))[0]
    assert held.held_joints["torso_lift_joint"] == pytest.approx(0.2)
    with pytest.raises(Exception, match="'gripper' is not a planning group"):
        variants.model_for(tiago, "gripper", None)


def test_shipped_configs_hold_nothing():
    """yumi (the other arm locked), yumi_right, gantry, ur5e_track: every joint is on the chain
    or locked, so no joint is held and the answers are those of before."""
    for name in robots.model_names():
        model = model_from_parameters(robots.load_parameters(name))
        assert model.held_joints == {}, name
        task = LoadTask(
            position=model.tcp_pose(model.neutral())[0],
            orientation=model.tcp_pose(model.neutral())[1],
            wrench=np.zeros(6),
            collision=False,
            time_budget=0.2,
        )
        assert "held" not in search.solve(model, task).message
