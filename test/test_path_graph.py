"""The path's dynamic programme (loadopt_ros.path.graph) against brute-force enumeration of every
path on small random instances, and its documented tie-break."""

import itertools

import numpy as np
import pytest

from loadopt_ros.path.graph import LayeredGraph


def wrapped(d, periodic):
    """Independent wrap: arctan2 of sin/cos on the periodic columns."""
    d = np.array(d, dtype=float)
    d[..., periodic] = np.arctan2(np.sin(d[..., periodic]), np.cos(d[..., periodic]))
    return d


def brute_force(layers, costs, max_step, periodic, objective, start=None):
    """(objective value, indices) of the best feasible path by enumeration, or None. Order: the
    value (1e-9 relative ties), for max then the sum, then the largest step, then the indices
    compared from the last waypoint backwards."""
    rows = []
    for idx in itertools.product(*[range(len(c)) for c in costs]):
        Q = [layers[i][j] for i, j in enumerate(idx)]
        if start is not None:
            Q = [np.asarray(start)] + Q
        steps = [np.abs(wrapped(b - a, periodic)) for a, b in zip(Q, Q[1:])]
        if any(np.any(s > max_step * (1 + 1e-9)) for s in steps):
            continue
        c = [costs[i][j] for i, j in enumerate(idx)]
        big = max((s.max() for s in steps), default=0.0)
        rows.append((max(c) if objective == "max" else sum(c), sum(c), big, idx[::-1]))
    if not rows:
        return None
    for k in (0, 1) if objective == "max" else (0,):
        best = min(r[k] for r in rows)
        rows = [r for r in rows if r[k] <= best + 1e-9 * abs(best) + 1e-12]
    win = min(rows, key=lambda r: (r[2], r[3]))
    return win[0], win[3][::-1]


def instance(seed, n_layers=4, n=2):
    rng = np.random.default_rng(seed)
    layers = [rng.uniform(-3, 3, size=(rng.integers(2, 6), n)) for _ in range(n_layers)]
    costs = [rng.uniform(-2, 5, size=len(q)) for q in layers]
    return layers, costs


def run_dp(layers, costs, max_step, periodic, objective, start=None):
    g = LayeredGraph(max_step, periodic, objective, start)
    for Q, C in zip(layers, costs):
        if g.add(Q, C) is not None:
            return None
    end, value = g.best()
    return value, g.path()


@pytest.mark.parametrize("objective", ["sum", "max"])
@pytest.mark.parametrize("with_start", [False, True])
def test_dp_matches_brute_force(objective, with_start):
    periodic = np.array([True, False])
    max_step = np.array([2.0, 2.5])
    checked = feasible = 0
    for seed in range(150):
        layers, costs = instance(seed)
        start = np.array([0.5, -0.5]) if with_start else None
        ref = brute_force(layers, costs, max_step, periodic, objective, start)
        got = run_dp(layers, costs, max_step, periodic, objective, start)
        checked += 1
        if ref is None:
            # infeasible: the DP must report a gap somewhere (it never invents an edge)
            assert got is None, seed
            continue
        feasible += 1
        assert got is not None, seed
        value, idx = got
        assert value == pytest.approx(ref[0], rel=1e-12, abs=1e-12), seed
        assert tuple(idx) == ref[1], seed
    assert checked == 150 and 40 <= feasible <= 145  # both kinds of instance occurred


def test_tie_break_prefers_the_smaller_largest_step_then_the_lower_index():
    # two equal-cost paths through layer 1: candidate 0 needs a step of 0.9, candidate 1 of 0.4
    layers = [np.array([[0.0]]), np.array([[0.9], [0.4]]), np.array([[0.5]])]
    costs = [np.array([1.0]), np.array([2.0, 2.0]), np.array([1.0])]
    g = LayeredGraph([1.0], [False], "sum")
    for Q, C in zip(layers, costs):
        assert g.add(Q, C) is None
    assert g.path() == [0, 1, 0]
    # equal cost and equal largest step: the lower index
    layers[1] = np.array([[0.3], [0.3 + 1e-14]])
    g = LayeredGraph([1.0], [False], "sum")
    for Q, C in zip(layers, costs):
        g.add(Q, C)
    assert g.path() == [0, 0, 0]


def test_gap_names_the_smallest_step_and_its_joint():
    g = LayeredGraph([0.1, 0.1], [False, False], "sum")
    assert g.add(np.array([[0.0, 0.0], [1.0, 1.0]]), np.array([1.0, 1.0])) is None
    gap = g.add(np.array([[0.05, 0.5], [3.0, 3.0]]), np.array([1.0, 1.0]))
    assert gap is not None
    assert gap.joint == 1 and gap.size == pytest.approx(0.5) and gap.ratio == pytest.approx(5.0)
    assert g.n_waypoints == 1  # nothing added


def test_periodic_steps_wrap():
    g = LayeredGraph([0.2], [True], "sum")
    g.add(np.array([[np.pi - 0.05]]), np.array([1.0]))
    assert g.add(np.array([[-np.pi + 0.05]]), np.array([1.0])) is None  # 0.1 rad across pi
    g = LayeredGraph([0.2], [False], "sum")
    g.add(np.array([[np.pi - 0.05]]), np.array([1.0]))
    assert g.add(np.array([[-np.pi + 0.05]]), np.array([1.0])) is not None


def test_pair_steps_equal_numpy_reductions_of_the_steps():
    """graph.pair_steps (one pass per joint) gives, exactly, numpy's reductions of the |joint
    steps| (joints.steps, continuous joints wrapped): the largest per pair and every joint within
    its limit; empty layers included."""
    from loadopt_ros import joints
    from loadopt_ros.path.graph import pair_steps

    rng = np.random.default_rng(0)
    for _ in range(100):
        k, kp, n = (int(v) for v in (rng.integers(0, 20), rng.integers(1, 20), rng.integers(1, 9)))
        Q, P = rng.uniform(-7, 7, size=(k, n)), rng.uniform(-7, 7, size=(kp, n))
        P[: min(k, kp)] = Q[: min(k, kp)]  # zero steps too
        continuous = rng.random(n) < 0.4
        limit = rng.uniform(0.1, 4.0, size=n)
        D = np.abs(joints.steps(Q[:, None, :], P[None, :, :], continuous))
        W, ok = pair_steps(Q, P, continuous, limit)
        assert np.array_equal(W, D.max(axis=2)) if k else W.shape == (0, kp)
        assert np.array_equal(ok, np.all(D <= limit, axis=2))
