"""path/basins.py: the local minima against a brute force written out here, the line search's
points against the waypoint's own admissibility and a dense scan of the cost along the
self-motion, and ``solve_path`` with basin points on against off on the logged YuMi paths."""

from dataclasses import replace

import numpy as np
import pytest

from bench.solver_bench import load_robot
from loadopt_ros.path import solve_path
from loadopt_ros.path.basins import basin_points, local_minima
from loadopt_ros.path.pathfile import path_from_dict
from loadopt_ros.path.settings import DEFAULT_PATH
from loadopt_ros.path.solver import _admissible_cost
from loadopt_ros.search.problem import Problem
from loadopt_ros.solve_log import reader
from loadopt_ros.task import LoadTask


def _brute_minima(Q, C, radius, periodic, k, within):
    out = []
    for i in range(len(Q)):
        if C[i] > C.min() + within * abs(C.min()):
            continue
        d = Q - Q[i]
        d[:, periodic] = np.arctan2(np.sin(d[:, periodic]), np.cos(d[:, periodic]))
        near = np.sqrt(np.sum(d * d, axis=1)) <= radius
        if C[i] <= C[near].min():
            out.append(i)
    return sorted(out, key=lambda i: (C[i], i))[:k]


@pytest.mark.parametrize("seed", range(10))
def test_local_minima_are_the_brute_force_ones(seed):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 60))
    Q = rng.uniform(-3.0, 3.0, size=(k, 4))
    C = np.round(rng.uniform(1.0, 2.0, k), 1)  # ties
    periodic = np.array([True, False, False, True])
    for within in (0.0, 0.2, 10.0):
        got = local_minima(Q, C, 1.2, periodic, 5, within)
        assert got == _brute_minima(Q, C, 1.2, periodic, 5, within)


def test_basin_points_are_admissible_and_near_the_scanned_minimum():
    """On a Panda pose, a candidate a little off a cost minimum of the self-motion: the line
    search's point holds the pose, is admissible, cheaper than the start and within 2 % of the
    least cost of a dense scan (step 0.01) of the self-motion through it."""
    m = load_robot("panda")
    q0 = np.array([0.3, 0.4, -0.2, -1.8, 0.1, 2.0, 0.5])
    p, quat = m.tcp_pose(q0)
    task = LoadTask(position=p, orientation=quat, wrench=[0, 0, -20, 0, 0, 0])
    prob = Problem(m, task, np.inf)
    # the scan: walk the self-motion both ways from q0 by small projected steps
    scan = [q0]
    for sign in (1.0, -1.0):
        q, v_prev = q0.copy(), None
        for _ in range(60):
            _, Je, _ = prob.man.error_jacobian(q)
            v = np.linalg.svd(Je)[2][-1]
            v = sign * v if v_prev is None else (v if v @ v_prev >= 0 else -v)
            v_prev = v
            p1 = prob.man.project_many((q + 0.01 * v)[None], 30)[0]
            if not p1.ok:
                break
            q = p1.q
            scan.append(q)
    costs = np.array([prob.evaluate(q)[0] for q in scan])
    start = scan[int(np.argmin(costs))]
    # a start 0.1 off the scanned minimum along the self-motion
    _, Je, _ = prob.man.error_jacobian(start)
    q1 = prob.man.project_many((start + 0.1 * np.linalg.svd(Je)[2][-1])[None], 30)[0].q
    c1 = prob.evaluate(q1)[0]
    Q, C = basin_points(prob, q1[None], np.array([c1]), 0.3, 1, 0.05, 0.5, 10, _admissible_cost)
    assert len(Q) == 1  # one candidate per line search (one minimum, a 1-D self-motion)
    for q, c in zip(Q, C):
        cc, _, _, ok = prob.evaluate(q)
        assert ok and cc == pytest.approx(c, rel=1e-12)
    assert C.min() < c1
    assert C.min() <= costs.min() + 0.02 * abs(costs.min())


@pytest.mark.parametrize("which", [0, 1])
def test_basin_points_on_logged_yumi_paths_no_worse(which):
    """The two logged YuMi paths (test/data/path_yumi_right.mcap): with basin points (and the
    second opinion) the path is complete, within the steps, and costs no more than without
    (measured: 49.218 and 5.013 both)."""
    lps = [lp for lp in reader.read_solve_log("test/data/path_yumi_right.mcap").paths if lp.path]
    res = {}
    for k in (0, 6):
        model, pt = path_from_dict(lps[which].path)
        res[k] = solve_path(model, pt, replace(DEFAULT_PATH, basin_points=k))
    on, off = res[6], res[0]
    assert on.status.name == "SUCCESS" and on.complete
    steps = np.abs(np.diff(on.q, axis=0))
    assert np.all(steps <= on.max_joint_step * (1 + 1e-9))
    assert on.path_cost <= off.path_cost * (1 + 1e-9)
