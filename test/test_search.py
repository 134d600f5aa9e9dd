"""The global search: admissible, never worse than the start, deterministic, honest statuses."""

import os

import numpy as np
import pytest

from loadopt_ros import search, statics
from loadopt_ros.exceptions import InvalidTask
from loadopt_ros.model import RobotModel
from loadopt_ros.result import Status
from loadopt_ros.manifold import TaskManifold
from loadopt_ros.task import LoadTask

from solver_common import DATA, panda, rrc, shipped


def fk_task(model, q, **kw):
    p, quat = model.tcp_pose(q)
    kw.setdefault("wrench", [0, 0, -5, 0, 0, 0])
    return LoadTask(position=p, orientation=quat, q_init=q, **kw)


def assert_admissible(model, task, res):
    man = TaskManifold(model, task)
    assert res.pose_error <= 1e-6
    e = man.error(*model.kinematics(res.q)[:2])
    assert np.abs(e[task.fixed_axes]).max() <= 1e-6
    assert np.all(res.q >= man.lo - 1e-9) and np.all(res.q <= man.hi + 1e-9)


# the start of the branch test (inputs, not results): a YuMi right-arm pose whose start lies on
# a self-motion branch far from the best one
BRANCH_START = np.array([-0.995, 0.066, -1.043, -1.556, 1.97, 0.244, 2.33])


def test_fully_fixed_rms_fills_the_result_and_is_deterministic():
    model = shipped("yumi_right")
    task = fk_task(model, BRANCH_START)
    a = search.solve(model, task)
    b = search.solve(model, task)
    assert a.status == Status.SUCCESS and a.success
    assert np.array_equal(a.q, b.q) and a.cost == b.cost
    assert_admissible(model, task, a)
    assert a.cost <= a.initial_cost <= a.worst_cost
    assert a.reduction == pytest.approx(100 * (a.initial_cost - a.cost) / a.initial_cost)
    tau = statics.joint_loads(model, a.q, task.wrench)
    assert np.allclose(a.tau, tau)
    assert a.cost == pytest.approx(np.sqrt(tau @ tau))
    assert np.allclose(a.utilization, np.abs(tau) / model.effort_limit)
    assert a.q_initial is not None and a.q_worst is not None
    sm = a.self_motion
    assert len(sm["s"]) == len(sm["cost"]) == len(sm["q"]) > 5
    assert np.all(np.diff(sm["s"]) > 0)
    assert a.evaluations > 0 and a.solve_time_s > 0
    assert set(a.to_dict()) >= {
        "status",
        "q",
        "tau",
        "cost",
        "reduction",
        "force_scale",
        "pose_error",
    }


def test_optimum_on_another_branch_local_line_search_misses_it():
    model = shipped("yumi_right")
    task = fk_task(model, BRANCH_START)
    ours = search.solve(model, task)
    local = search.method_search(model, task)
    assert_admissible(model, task, ours)
    assert ours.cost < 0.8 * local.cost
    # the best configuration is not on the start's self-motion curve (the line search traced it)
    prob = search.Problem(model, task, deadline=1e9)
    _, Q, _, _ = search.trace_self_motion(prob, ours.q_initial, 0.02, 5000)
    assert np.min(np.linalg.norm(Q - ours.q, axis=1)) > 0.3


def test_purely_prismatic_robot_is_configuration_independent():
    model = RobotModel.from_urdf(os.path.join(DATA, "solver_prismatic.urdf"), "tool")
    task = fk_task(model, np.array([0.3, 0.4, -0.2]), fixed_axes=[1, 1, 0, 1, 1, 1])
    res = search.solve(model, task)
    assert res.status == Status.CONFIGURATION_INDEPENDENT and res.success
    assert res.message.startswith("the loads do not depend on the configuration here")
    assert res.reduction == 0.0 and res.cost == res.initial_cost


def test_unreachable_pose():
    model = panda()
    task = LoadTask(
        position=[3.0, 0, 0.5], orientation=[0, 0, 0, 1], wrench=np.zeros(6), time_budget=0.5
    )
    res = search.solve(model, task)
    assert res.status == Status.UNREACHABLE and not res.success
    assert "no admissible configuration" in res.message and res.q is None


def test_time_budget_returns_best_so_far():
    model = shipped("yumi_right")
    task = fk_task(model, BRANCH_START, time_budget=0.004)
    res = search.solve(model, task)
    assert res.status == Status.TIME_BUDGET_REACHED
    assert res.cost <= res.initial_cost
    assert_admissible(model, task, res)


def test_force_objective_is_the_largest_feasible_push():
    model = panda()
    q = np.array([0.3, -0.4, 0.2, -2.0, 0.1, 1.8, 0.6])
    task = fk_task(model, q, wrench=[0, 0, -10, 0, 0, 0], objective="force")
    res = search.solve(model, task)
    assert_admissible(model, task, res)
    s = res.force_scale
    assert s > 0 and res.cost == pytest.approx(-s) and res.cost <= res.initial_cost
    G = statics.gravity_loads(model, res.q)
    a = statics.joint_loads(model, res.q, task.wrench) - G
    T = model.effort_limit
    assert np.all(np.abs(G + s * a) <= T * (1 + 1e-9))
    assert np.any(np.abs(G + 1.001 * s * a) > T)


def test_max_objective_and_free_rotation_mask():
    model = panda()
    q = np.array([0.3, -0.4, 0.2, -2.0, 0.1, 1.8, 0.6])
    task = fk_task(
        model, q, wrench=[0, 0, -10, 0, 0, 0], objective="max", fixed_axes=[1, 1, 1, 1, 1, 0]
    )
    res = search.solve(model, task)
    assert_admissible(model, task, res)
    tau = statics.joint_loads(model, res.q, task.wrench)
    assert res.cost == pytest.approx(np.max(np.abs(tau) / model.effort_limit))
    assert res.cost <= res.initial_cost


def test_effort_limit_exceeded_is_reported():
    model = panda(effort_limits=[1.0] * 7)
    task = fk_task(model, np.array([0.3, -0.4, 0.2, -2.0, 0.1, 1.8, 0.6]))
    res = search.solve(model, task)
    assert res.status == Status.EFFORT_LIMIT_EXCEEDED and not res.success and res.exceeds_limits
    assert res.q is not None and "exceeds an effort limit" in res.message


def test_max_objective_needs_known_limits():
    model = rrc()
    task = fk_task(
        model, np.array([0.4, 0.2, 0.05, 0.3]), objective="max", fixed_axes=[1, 1, 1, 0, 0, 0]
    )
    with pytest.raises(InvalidTask, match="j_cont"):
        search.solve(model, task)


def test_bounded_free_component():
    model = panda()
    q = np.array([0.3, -0.4, 0.2, -2.0, 0.1, 1.8, 0.6])
    task = fk_task(model, q, fixed_axes=[1, 1, 1, 1, 1, 0], axis_tolerance=[0, 0, 0, 0, 0, 0.2])
    res = search.solve(model, task)
    man = TaskManifold(model, task)
    e = man.error(*model.kinematics(res.q)[:2])
    assert abs(e[5]) <= 0.2 + 1e-6 and np.abs(e[:5]).max() <= 1e-6
    assert res.cost <= res.initial_cost
