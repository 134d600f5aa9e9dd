"""The trajectory begins where the robot stands (path/approach.py): the timed, collision-checked
approach from q_start to the first waypoint, on by default; refused (with the pair named) when
the straight joint line collides; off on request. The executed approach is checked against every
limit by the independent computation of test/trajectory_checks.py (dense sampling of the
controller's interpolation, finite differences, pinocchio RNEA of its own) with no wrench."""

import numpy as np
import pytest

from loadopt_ros.collision.obstacles import Obstacle
from loadopt_ros.exceptions import InvalidTask
from loadopt_ros.path import approach, path_task, solve_path
from loadopt_ros.path.timing import time_path, timing_limits

from test_node import shipped_model
from test_path_timing import Q_START, TOL, WRENCH, edge_task
from trajectory_checks import executed_utilisation, validate


def task(**kw):
    """test_path_timing's edge path, approach on, collision off unless given."""
    kw.setdefault("collision", False)
    kw.setdefault("q_start", Q_START)
    return path_task(waypoints=edge_task().waypoints, wrench=WRENCH, **kw)


@pytest.fixture(scope="module")
def yumi():
    return shipped_model("yumi_right")


@pytest.fixture(scope="module")
def solved(yumi):
    pt = task()
    res = solve_path(yumi, pt)
    assert res.success and res.complete, res.message
    return pt, res


def test_the_trajectory_begins_at_the_start_and_the_approach_is_within_the_limits(yumi, solved):
    pt, res = solved
    tp = time_path(yumi, pt, res)
    assert tp.timed and tp.approach_duration > 0, tp.message
    assert "approach from the start" in tp.message
    assert np.array_equal(tp.positions[0], Q_START) and tp.times[0] == 0.0
    assert np.all(tp.velocities[0] == 0)
    k0 = tp.waypoint_points[0]
    assert k0 > 0 and tp.times[k0] == pytest.approx(tp.approach_duration)
    assert np.all(tp.velocities[k0] == 0)  # at rest at waypoint 1
    for i, k in enumerate(tp.waypoint_points):
        assert np.array_equal(tp.positions[k], res.q[i])
    assert validate(yumi.joint_names, _points(tp)) == []
    for part, w in ((slice(0, k0 + 1), np.zeros(6)), (slice(k0, None), WRENCH)):
        T = tp.times[part] - tp.times[part][0]
        util = executed_utilisation(yumi, T, tp.positions[part], tp.velocities[part], w, tp.limits)
        for kind, u in util.items():
            assert np.all(u[np.isfinite(u)] <= 1 + TOL), (kind, u)
    # the approach is time-optimal too: some limit binds on it
    util = executed_utilisation(
        yumi, tp.times[: k0 + 1], tp.positions[: k0 + 1], tp.velocities[: k0 + 1],
        np.zeros(6), tp.limits,
    )  # fmt: skip
    assert max(np.nanmax(u) for u in util.values()) > 0.98
    # the bindings cover the whole duration; the approach's runs from the start (-1) to 0
    assert sum(b.share for b in tp.bindings) == pytest.approx(1.0)
    assert any(b.first_waypoint == -1 for b in tp.bindings)


def test_the_path_part_is_the_path_without_approach_shifted(yumi, solved):
    pt, res = solved
    with_a = time_path(yumi, pt, res)
    pt.approach = False
    try:
        without = time_path(yumi, pt, res)
    finally:
        pt.approach = True
    assert without.approach_duration == 0.0 and without.waypoint_points[0] == 0
    assert np.array_equal(without.positions[0], res.q[0])
    k0 = with_a.waypoint_points[0]
    np.testing.assert_array_equal(with_a.positions[k0:], without.positions)
    np.testing.assert_allclose(with_a.times[k0:] - with_a.approach_duration, without.times)
    np.testing.assert_array_equal(with_a.loads[k0:], without.loads)
    assert with_a.duration == pytest.approx(without.duration + with_a.approach_duration)


def test_no_start_no_approach_and_it_says_so(yumi, solved):
    _, res = solved
    pt = task(q_start=None)
    tp = time_path(yumi, pt, res)
    assert tp.timed and tp.approach_duration == 0.0 and tp.waypoint_points[0] == 0
    assert "no approach: no start configuration" in tp.message


def test_a_colliding_line_is_refused_naming_the_obstacle(yumi, solved):
    """An obstacle where the TCP passes halfway along the straight joint line (the start and the
    waypoints are clear of it): the approach is refused, the trajectory begins at waypoint 1."""
    _, res = solved
    mid = 0.5 * (Q_START + res.q[0])
    p_mid = yumi.tcp_pose(mid).position
    ball = Obstacle("ball", "sphere", (0.03,), tuple(float(v) for v in p_mid))
    pt = task(collision=True, obstacles=(ball,))
    # the obstacle is far from the start and from waypoint 1's configuration
    for q in (Q_START, res.q[0]):
        assert np.linalg.norm(yumi.tcp_pose(q).position - p_mid) > 0.1
    check = approach.check_approach(yumi, pt, Q_START, res.q[0])
    assert not check.ok and "ball" in check.problem and 0.2 < check.at < 0.8
    assert check.distance < 0
    tp = time_path(yumi, pt, res)
    assert tp.approach_duration == 0.0 and tp.waypoint_points[0] == 0
    assert "no approach: the straight joint line" in tp.message and "ball" in tp.message


def test_the_line_is_checked_densely():
    q0, q1 = np.zeros(3), np.array([0.5, -0.2, 0.0])
    line = approach.approach_line(q0, q1)
    assert np.array_equal(line[0], q0) and np.allclose(line[-1], q1)
    assert np.max(np.abs(np.diff(line, axis=0))) <= approach.CHECK_STEP + 1e-15


def test_approach_must_be_a_bool():
    with pytest.raises(InvalidTask, match="approach"):
        task(approach="yes")


def test_the_goal_field(yumi):
    from loadopt_interfaces.action import ComputeBestPath

    from test_path_conversions import convert, goal

    for value, expected in ((0, True), (1, True), (2, False)):
        pt, _ = convert(yumi, goal(3, approach=value))
        assert pt.approach is expected
    with pytest.raises(InvalidTask, match="approach 7 is not one of 0"):
        convert(yumi, goal(3, approach=7))
    from loadopt_ros.ros.path_conversions import goal_from_path_task

    pt = task(approach=False)
    g = goal_from_path_task(pt, yumi.joint_names)
    assert g.approach == ComputeBestPath.Goal.APPROACH_OFF
    assert timing_limits(yumi).velocity.size == yumi.nq


def _points(tp):
    return [
        {"positions": list(p), "velocities": list(v), "time_from_start": float(t)}
        for p, v, t in zip(tp.positions, tp.velocities, tp.times)
    ]
