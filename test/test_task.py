"""LoadTask: the one place a task's fields are validated (task.py)."""

import numpy as np
import pytest

from loadopt_ros.exceptions import InvalidTask
from loadopt_ros.task import LoadTask

POSE = dict(
    position=[0.3, -0.2, 0.4], orientation=[0.0, 0.0, 0.0, 1.0], wrench=[0, 0, -5, 0, 0, 0]
)


def test_defaults_and_types():
    t = LoadTask(**POSE)
    assert t.fixed_axes.dtype == bool and t.fixed_axes.all()
    assert np.array_equal(t.axis_tolerance, np.zeros(6))
    assert t.objective == "rms" and t.joint_weights is None and t.q_init is None
    assert (t.zeta1, t.zeta2, t.time_budget) == (0.05, 0.0, 1.0)
    assert np.array_equal(t.weights(3), np.ones(3))


def test_unit_quaternion_kept_bit_for_bit_and_near_unit_normalised():
    q = np.array([0.1, 0.2, 0.3, 0.0])
    q[3] = np.sqrt(1.0 - np.sum(q[:3] ** 2))
    t = LoadTask(position=[0, 0, 0], orientation=q, wrench=np.zeros(6))
    assert np.array_equal(t.orientation, q)  # not re-normalised: a replay sees the same task
    t2 = LoadTask(position=[0, 0, 0], orientation=q * (1 + 5e-4), wrench=np.zeros(6))
    assert np.linalg.norm(t2.orientation) == pytest.approx(1.0, abs=1e-15)


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(orientation=[0, 0, 0, 0]), "zero quaternion"),
        (dict(orientation=[0, 0, 0, 2]), "not normalised"),
        (dict(position=[0, 0]), "pose.position must have 3 values"),
        (dict(position=[0, np.nan, 0]), r"pose.position\[1\] is nan"),
        (dict(wrench=[0] * 5), "wrench must have 6 values"),
        (dict(fixed_axes=[1, 1, 1, 1, 1]), "fixed_axes must have 6 values"),
        (dict(fixed_axes=[1, 1, 1, 1, 1, 2]), r"fixed_axes\[5\] \(rz\) is 2"),
        (dict(axis_tolerance=[0, 0, 0, 0, 0, -1]), r"axis_tolerance\[5\] \(rz\) is -1"),
        (dict(joint_weights=[1, -1]), r"joint_weights\[1\] is -1"),
        (dict(objective="fast"), "objective 'fast' is not one of"),
        (dict(zeta1=-0.1), "zeta1 is -0.1"),
        (dict(zeta2=np.inf), "zeta2 is inf"),
        (dict(time_budget=0), "time_budget is 0"),
        (dict(time_budget="soon"), "time_budget must be a number"),
    ],
)
def test_bad_values_are_named(change, message):
    with pytest.raises(InvalidTask, match=message):
        LoadTask(**{**POSE, **change})


def test_validate_checks_model_lengths():
    names = ["a", "b", "c"]
    LoadTask(**POSE, joint_weights=[1, 1, 1], q_init=[0, 0, 0]).validate(names)
    with pytest.raises(InvalidTask, match="joint_weights has 2 values, the model has 3"):
        LoadTask(**POSE, joint_weights=[1, 1]).validate(names)
    with pytest.raises(InvalidTask, match="q_init has 4 values, the model has 3"):
        LoadTask(**POSE, q_init=[0, 0, 0, 0]).validate(names)
