"""The task manifold (manifold.py): the one IK, single seed and batch alike, its admissibility
test against direct checks, bounded free components, whole-turn moves of periodic joints."""

import numpy as np
import pytest

from loadopt_ros.manifold import POSE_TOL, TaskManifold, quat_to_matrix
from loadopt_ros.task import LoadTask

from solver_common import random_q, rrc, shipped


def _task(model, q, **kw):
    p, quat = model.tcp_pose(q)
    return LoadTask(position=p, orientation=quat, wrench=[0, 0, -5, 0, 0, 0], **kw)


def _pose_error_direct(model, q, task):
    """Position and rotation-angle error from forward kinematics alone (m, rad)."""
    p, quat = model.tcp_pose(q)
    R, Rt = quat_to_matrix(quat), quat_to_matrix(task.orientation)
    angle = np.arccos(np.clip((np.trace(R @ Rt.T) - 1) / 2, -1, 1))
    return np.abs(p - task.position).max(), angle


@pytest.mark.parametrize("name", ["yumi_right", "ur5e_track"])
def test_projections_reach_the_pose_within_the_limits(name):
    model = shipped(name)
    rng = np.random.default_rng(3)
    task = _task(model, random_q(model, rng, 0.2))
    man = TaskManifold(model, task)
    seeds = rng.uniform(man.seed_lo, man.seed_hi, size=(24, model.nq))
    results = man.project_many(seeds)
    assert sum(r.ok for r in results) >= 3
    for r in results:
        if r.ok:
            dp, dang = _pose_error_direct(model, r.q, task)
            assert dp <= 2 * POSE_TOL and dang <= 2 * POSE_TOL
            assert np.all(r.q >= man.lo - 1e-9) and np.all(r.q <= man.hi + 1e-9)


def test_one_seed_and_a_batch_give_the_same_projection():
    model = shipped("yumi_right")
    rng = np.random.default_rng(5)
    man = TaskManifold(model, _task(model, random_q(model, rng, 0.2)))
    seeds = rng.uniform(man.seed_lo, man.seed_hi, size=(16, model.nq))
    batch = man.project_many(seeds)
    for s, b in zip(seeds, batch):
        one = man.project(s)
        assert one.ok == b.ok
        if one.ok:
            assert np.allclose(one.q, b.q, atol=1e-9)


def test_admissible_many_agrees_with_admissible_and_with_direct_checks():
    model = shipped("yumi_right")
    rng = np.random.default_rng(9)
    q_ref = random_q(model, rng, 0.2)
    man = TaskManifold(model, _task(model, q_ref, zeta2=0.01))
    Q = np.array([q_ref] + [random_q(model, rng, -0.1) for _ in range(9)])  # some outside
    E, _, J = man.error_jacobian_many(Q)
    many = man.admissible_many(Q, E, J)
    for i, q in enumerate(Q):
        e, _, j = man.error_jacobian(q)
        direct = (
            np.abs(e).max() <= POSE_TOL
            and np.all(q >= man.lo - 1e-9)
            and np.all(q <= man.hi + 1e-9)
            and np.linalg.svd(j, compute_uv=False).min() >= 0.01
        )
        assert man.admissible(q, e, j) == many[i] == direct
    assert many[0]


def test_bounded_free_component_is_pulled_back_within_its_tolerance():
    model = shipped("yumi_right")
    rng = np.random.default_rng(11)
    q = random_q(model, rng, 0.2)
    tol = 0.05
    task = _task(model, q, fixed_axes=[1, 1, 1, 1, 1, 0], axis_tolerance=[0, 0, 0, 0, 0, tol])
    man = TaskManifold(model, task)
    seeds = rng.uniform(man.seed_lo, man.seed_hi, size=(16, model.nq))
    n_ok = 0
    for r in man.project_many(seeds):
        if r.ok:
            n_ok += 1
            e, _, _ = man.error_jacobian(r.q)
            assert abs(e[5]) <= tol + POSE_TOL and np.abs(e[:5]).max() <= POSE_TOL
    assert n_ok >= 2


def test_to_box_moves_periodic_joints_by_whole_turns_only():
    model = rrc()  # has a continuous joint
    man = TaskManifold(model, _task(model, np.zeros(model.nq)))
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = random_q(model, rng) + 2 * np.pi * rng.integers(-2, 3, size=model.nq) * man.periodic
        moved = man.to_box(q, ref=np.zeros(model.nq))
        turns = (moved - q) / (2 * np.pi)
        assert np.allclose(turns, np.round(turns), atol=1e-12)
        assert np.allclose(model.tcp_pose(moved)[0], model.tcp_pose(q)[0], atol=1e-12)
