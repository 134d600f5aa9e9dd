"""path/candidates.dedupe against a brute-force greedy rule written out here: row i is kept when
its distance (joint-space norm of the real difference, continuous joints wrapped) to every row
kept before it exceeds the radius; the radius grows by half until at most ``cap`` rows remain."""

import numpy as np
import pytest

from loadopt_ros.path import candidates
from loadopt_ros.path.candidates import dedupe


def brute_force(Q, radius, continuous, cap):
    def dist(a, b):
        d = a - b
        d[continuous] = np.arctan2(np.sin(d[continuous]), np.cos(d[continuous]))
        return np.sqrt(np.sum(d * d))

    while True:
        keep = [0]
        for i in range(1, len(Q)):
            if min(dist(Q[i], Q[j]) for j in keep) > radius:
                keep.append(i)
        if len(keep) <= cap:
            return keep
        radius *= 1.5


@pytest.mark.parametrize("full_matrix", [True, False])
def test_dedupe_is_the_greedy_rule(monkeypatch, full_matrix):
    """Random rows with repeats and near-repeats, some continuous joints, radii and caps that
    make the radius grow: the same kept indices as the brute force, on both code paths (the full
    distance matrix and the rows-against-kept one)."""
    if not full_matrix:
        monkeypatch.setattr(candidates, "FULL_MATRIX_ROWS", 0)
    rng = np.random.default_rng(3)
    for _ in range(60):
        k = int(rng.integers(1, 80))
        Q = rng.uniform(-4.0, 4.0, size=(k, 7))
        Q[rng.integers(0, k, k // 3)] = Q[0] + rng.normal(scale=1e-3, size=7)
        continuous = rng.random(7) < 0.3
        radius, cap = float(rng.uniform(0.2, 5.0)), int(rng.integers(1, 30))
        got = dedupe(Q, radius, continuous, cap)
        assert got.tolist() == brute_force(Q, radius, continuous, cap)
    assert dedupe(np.zeros((0, 7)), 1.0, np.zeros(7, bool), 5).size == 0


def test_known_points_go_to_the_sampled_rotation_nearest_their_own():
    """A free-rz waypoint whose target is the TCP pose of q turned by theta about base z: q's
    free rotation is -theta, so ``_nearest_offsets`` picks the sampled angle nearest -theta
    modulo a turn (brute force over the samples here)."""
    import pinocchio as pin

    from bench.solver_bench import load_robot
    from loadopt_ros.search.problem import Problem
    from loadopt_ros.task import LoadTask

    m = load_robot("panda")
    rng = np.random.default_rng(5)
    for _ in range(8):
        q = rng.uniform(m.lower + 0.2, m.upper - 0.2)
        p, quat = m.tcp_pose(q)
        theta = rng.uniform(-np.pi, np.pi)
        R = pin.exp3(np.array([0.0, 0.0, theta])) @ pin.Quaternion(np.asarray(quat)).matrix()
        task = LoadTask(
            position=p,
            orientation=np.asarray(pin.Quaternion(R).coeffs()),
            wrench=[0, 0, -5.0, 0, 0, 0],
            fixed_axes=[1, 1, 1, 1, 1, 0],
        )
        prob = Problem(m, task, np.inf)
        offsets = candidates._offsets(task, 3)
        got = candidates._nearest_offsets(prob, q[None], offsets)[0]
        ang = [o[5] for o in offsets]
        diff = [abs(np.arctan2(np.sin(-theta - a), np.cos(-theta - a))) for a in ang]
        assert got == int(np.argmin(diff))
