"""The path bench's own paths and reference (bench/path_kinds.py, bench/path_reference.py).

The reference's dynamic programme is checked against a brute-force enumeration of every path of
small random ladders; its samples against the waypoints' own admissibility and step rule; the
path kinds against their geometric definition (docstring of bench/path_kinds.py).
"""

import itertools

import numpy as np
import pinocchio as pin
import pytest

from bench import path_kinds
from bench.path_reference import Density, _held_poses, reference, viterbi
from bench.solver_bench import load_robot
from loadopt_ros.path import PathTask
from loadopt_ros.search.problem import Problem


def _brute(layers, max_step, continuous):
    """The least sum over every path of the ladder (inf: none)."""
    best = np.inf
    for idx in itertools.product(*[range(len(C)) for _, C in layers]):
        ok = True
        for l in range(1, len(layers)):
            d = layers[l][0][idx[l]] - layers[l - 1][0][idx[l - 1]]
            d[continuous] = np.arctan2(np.sin(d[continuous]), np.cos(d[continuous]))
            ok &= bool(np.all(np.abs(d) <= max_step))
        if ok:
            best = min(best, sum(layers[l][1][i] for l, i in enumerate(idx)))
    return best


@pytest.mark.parametrize("seed", range(12))
def test_viterbi_is_the_least_path_of_brute_force(seed):
    rng = np.random.default_rng(seed)
    n = 3
    continuous = np.array([True, False, False])
    layers = []
    for _ in range(4):
        k = int(rng.integers(1, 5))
        Q = rng.uniform(-np.pi, np.pi, (k, n)) * np.array([1.0, 0.4, 0.4])
        layers.append((Q, rng.uniform(0.0, 10.0, k)))
    max_step = np.array([2.5, 0.5, 0.5])
    cost, idx = viterbi(layers, max_step, continuous)
    want = _brute(layers, max_step, continuous)
    if not np.isfinite(want):
        assert cost == np.inf and idx == []
        return
    assert cost == pytest.approx(want, rel=1e-12)
    assert sum(layers[l][1][i] for l, i in enumerate(idx)) == pytest.approx(cost, rel=1e-12)


def test_free_rz_held_poses_turn_about_base_z():
    pt = path_kinds.candidate("free_rz_row", "yumi_right", load_robot("yumi_right"), 1, 5)
    task = pt.tasks[0]
    assert list(task.fixed_axes) == [True] * 5 + [False]
    R0 = pin.Quaternion(np.asarray(task.orientation)).normalized().toRotationMatrix()
    for k, sub in enumerate(_held_poses(task, 8)):
        assert sub.fixed_axes.all()
        R = pin.Quaternion(np.asarray(sub.orientation)).normalized().toRotationMatrix()
        assert np.allclose(R @ R0.T, pin.exp3(np.array([0, 0, 2 * np.pi * k / 8])), atol=1e-12)


def test_path_kinds_follow_their_definition():
    m = load_robot("panda")
    grid = path_kinds.candidate("hole_grid", "panda", m, 1, 50)
    P = np.array([w.position for w in grid.waypoints])
    assert grid.n == 50
    # every hole and backed-off point is a waypoint: 2 x 3 holes, pitch 5 cm
    R = pin.Quaternion(np.asarray(grid.waypoints[0].orientation)).toRotationMatrix()
    p0 = P[0] + path_kinds.HOLE_DEPTH * R[:, 2]
    for r, c in itertools.product(range(2), range(3)):
        hole = p0 + path_kinds.HOLE_PITCH["panda"] * (c * R[:, 0] + r * R[:, 1])
        assert np.min(np.linalg.norm(P - hole, axis=1)) < 1e-12
    arc = path_kinds.candidate("turning_arc", "panda", m, 1, 30)
    A = np.array([w.position for w in arc.waypoints])
    a, b, c = A[0, :2], A[15, :2], A[-1, :2]  # the circumcentre of three of its points
    M = 2 * np.array([b - a, c - a])
    centre = np.linalg.solve(M, [b @ b - a @ a, c @ c - a @ a])
    assert np.allclose(np.linalg.norm(A[:, :2] - centre, axis=1), path_kinds.ARC_RADIUS["panda"])
    assert np.ptp(A[:, 2]) < 1e-12
    R0 = pin.Quaternion(np.asarray(arc.waypoints[0].orientation)).toRotationMatrix()
    for phi, w in zip(np.linspace(0, path_kinds.ARC_ANGLE, 30), arc.waypoints):
        R = pin.Quaternion(np.asarray(w.orientation)).toRotationMatrix()
        assert np.allclose(R @ R0.T, pin.exp3(np.array([0, 0, phi])), atol=1e-12)
    # the same candidate twice: the same path (deterministic)
    again = path_kinds.candidate("turning_arc", "panda", m, 1, 30)
    assert np.array_equal(A, np.array([w.position for w in again.waypoints]))


def test_reference_path_is_admissible_and_within_the_steps():
    m = load_robot("panda")
    full = path_kinds.candidate("turning_arc", "panda", m, 1, 50)
    pt = PathTask(waypoints=full.waypoints[:4], wrench=full.wrench, q_start=full.q_start)
    pt.validate(m)
    ref = reference(m, pt, Density(seeds=40, step=0.1, walk=1, radius=0.08, cap=200))
    assert np.isfinite(ref.cost) and ref.Q.shape == (4, m.nq)
    costs = []
    for task, q in zip(pt.tasks, ref.Q):
        c, _, _, ok = Problem(m, task, np.inf).evaluate(q)
        assert ok
        costs.append(c)
    assert sum(costs) == pytest.approx(ref.cost, rel=1e-12)
    assert np.all(np.abs(np.diff(ref.Q, axis=0)) <= pt.max_joint_step * (1 + 1e-9))


def test_dedupe_cap_grows_the_radius_and_keeps_coverage():
    """Over the cap the radius grows (1.25x) instead of the cheapest rows being kept: every row
    is within the radius used of a kept row, the kept rows pairwise farther than it (continuous
    joints wrapped), and the kept ones are the greedy rule's at that radius."""
    from bench.path_reference import _dedupe

    rng = np.random.default_rng(5)
    cont = np.array([True, False, False])
    Q = rng.uniform(-3.0, 3.0, (400, 3))
    C = rng.uniform(0.0, 1.0, 400)

    def dist(a, b):
        d = a - b
        d[..., cont] = np.arctan2(np.sin(d[..., cont]), np.cos(d[..., cont]))
        return np.sqrt(np.sum(d * d, axis=-1))

    Qk, Ck, r, kept = _dedupe(Q, C, 0.1, 50, cont)
    assert len(Qk) <= 50 and r > 0.1
    assert np.all(dist(Q[:, None, :], Qk[None, :, :]).min(axis=1) <= r + 1e-12)
    D = dist(Qk[:, None, :], Qk[None, :, :]) + np.eye(len(Qk)) * 1e9
    assert D.min() > r
    assert np.array_equal(Q[kept], Qk) and np.array_equal(C[kept], Ck)


def test_reference_on_multi_turn_joints_is_real_and_within_limits():
    """yumi_right (two multi-turn joints, sampled modulo a turn): the reference path of a short
    turning arc holds every pose admissibly at its real values, within the limits minus zeta1,
    its real steps within max_joint_step, its cost the sum of the waypoints' costs."""
    m = load_robot("yumi_right")
    full = path_kinds.candidate("turning_arc", "yumi_right", m, 0, 50)
    pt = PathTask(waypoints=full.waypoints[:4], wrench=full.wrench, q_start=full.q_start)
    pt.validate(m)
    ref = reference(m, pt, Density(seeds=40, step=0.1, walk=1, radius=0.08, cap=300, fill=5))
    assert np.isfinite(ref.cost) and ref.fits
    costs = []
    for task, q in zip(pt.tasks, ref.Q):
        prob = Problem(m, task, np.inf)
        c, _, _, ok = prob.evaluate(q)
        assert ok and np.all(q >= prob.man.lo - 1e-12) and np.all(q <= prob.man.hi + 1e-12)
        costs.append(c)
    assert sum(costs) == pytest.approx(ref.cost, rel=1e-12)
    assert np.all(np.abs(np.diff(ref.Q, axis=0)) <= pt.max_joint_step * (1 + 1e-9))
