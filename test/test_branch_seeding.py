"""Branch-neighbour seeding (search.flip_triples / _flip_seeds): the default search reaches
self-motion branches that its random IK seeds rarely reach.

Each case compares the default ``solve`` with the brute-force reference (``search.REFERENCE``,
which does not use branch-neighbour seeds) computed here, and checks that the default without
branch-neighbour seeds misses it (so the case still tests the seeding).
"""

import importlib.util
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from loadopt_ros import search
from loadopt_ros.task import LoadTask

from solver_common import shipped

REPO = Path(__file__).resolve().parent.parent
NO_FLIPS = replace(search.DEFAULT, flip_points=0)


def _seed_example():
    spec = importlib.util.spec_from_file_location(
        "seed_example", REPO / "scripts" / "seed_example.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _seed_example_task():
    se = _seed_example()
    model = se.build_model(True)
    q0 = se.choose_initial(se.build_model(False))["q"]
    return model, se.make_task(model, q0, [1, 1, 1, 1, 1, 1])


def _yumi_left_task():
    # a random fully fixed pose of the YuMi left arm (inputs, not results): its best branch is
    # one the 32 random seeds of the previous default did not reach (2.3 % off the reference)
    model = shipped("yumi")
    q = np.array([0.5134, 0.5092, -1.8583, -1.7328, -3.9277, 0.0791, -0.9628])
    q_init = np.array([0.5407, 0.5283, -1.9016, -1.6319, -3.853, 0.0711, -0.9069])
    p, quat = model.tcp_pose(q)
    return model, LoadTask(
        position=p,
        orientation=quat,
        wrench=[0, 0, -5, 0, 0, 0],
        objective="rms",
        q_init=q_init,
        time_budget=10.0,
    )


def _within(cost, ref):
    return cost <= ref + 0.005 * abs(ref)


@pytest.mark.parametrize(
    "make", [_seed_example_task, _yumi_left_task], ids=["seed_example", "yumi_left"]
)
def test_default_reaches_the_reference_branch(make):
    model, task = make()
    ref = search.solve(model, task, settings=search.REFERENCE)
    res = search.solve(model, task)
    assert res.status == ref.status
    assert res.pose_error <= 1e-6
    assert _within(res.cost, ref.cost), (res.cost, ref.cost)
    assert res.cost <= res.initial_cost + 1e-12
    # the case needs the branch-neighbour seeds: without them the default misses the branch
    assert not _within(search.solve(model, task, settings=NO_FLIPS).cost, ref.cost)


def test_flip_triples_are_the_spherical_ones():
    # YuMi: shoulder (joints 1, 2, 7) and wrist (5, 6, 7 in YuMi's names; chain 4..6) nearly
    # spherical; the UR5e on its track has none
    assert search.flip_triples(shipped("yumi_right")) == [[0], [4], [0, 4]]
    assert search.flip_triples(shipped("ur5e_track")) == []
    model = shipped("yumi_right")
    q = np.array([0.3, -0.5, 0.8, 0.6, -1.0, 0.7, 0.2])
    R0 = model.kinematics(q)[1]
    for sub in search.flip_triples(model):
        p1, R1 = model.kinematics(search.flip(q, sub))[:2]
        assert np.allclose(R1, R0, atol=1e-9)
        assert np.linalg.norm(p1 - model.kinematics(q)[0]) <= 2 * search.FLIP_OFFSET


def test_deterministic_with_branch_seeding():
    model, task = _seed_example_task()
    a, b = search.solve(model, task), search.solve(model, task)
    assert a.cost == b.cost and np.array_equal(a.q, b.q)
