"""The timed trajectory of a path (path/timing.py, path/timed.py, ros/trajectory.py' rules): a
JointTrajectoryController takes it (test/trajectory_checks.py, after ros2_controllers'
validate_trajectory_msg), and an independent computation (dense sampling of the controller's
interpolation, finite differences, pinocchio RNEA + J^T w of its own) finds it within every
velocity, acceleration and effort limit, up to TOL.

TOL: toppra enforces the constraints at its grid points; between them, and through the
controller's cubic interpolation of the points, the motion may exceed a limit slightly
(measured on these paths: at most 0.2 %). 1 % is the bound asserted here.
"""

import copy
import json

import numpy as np
import pytest

from loadopt_ros import cli
from loadopt_ros.exceptions import InvalidTask
from loadopt_ros.path import path_task, Waypoint, line_waypoints, solve_path
from loadopt_ros.path.report import PathResult, PathStatus
from loadopt_ros.path.timed import TimingStatus
from loadopt_ros.path.timing import acceleration_limits, time_path, timing_limits

from test_node import shipped_model
from trajectory_checks import (
    executed_utilisation,
    independent_torques,
    quintic_hermite,
    validate,
)

TOL = 0.01
Q_START = np.array([-0.5882, -1.199, -0.5882, -0.7348, -1.0123, 0.0419, -0.7994])
WRENCH = np.array([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def yumi():
    return shipped_model("yumi_right")


def edge_task(n=9, wrench=WRENCH, **kw):
    """The path's own timing (no approach from the start: test/test_path_approach.py)."""
    wps = line_waypoints([0.40, -0.10, 0.20], [0.40, -0.14, 0.20], n, [1, 0, 0, 0])
    kw.setdefault("approach", False)
    return path_task(waypoints=wps, wrench=wrench, q_start=Q_START, collision=False, **kw)


@pytest.fixture(scope="module")
def solved(yumi):
    pt = edge_task()
    res = solve_path(yumi, pt)
    assert res.success and res.complete, res.message
    return pt, res


def check_executed(model, tp, wrench=WRENCH):
    util = executed_utilisation(model, tp.times, tp.positions, tp.velocities, wrench, tp.limits)
    for kind, u in util.items():
        finite = u[np.isfinite(u)]
        assert np.all(finite <= 1 + TOL), f"{kind}: utilisation {finite.max():.4f} > 1 + {TOL}"
    return util


@pytest.mark.parametrize("max_acc", [None, 150.0])
def test_the_timed_path_is_within_every_limit_by_an_independent_check(yumi, solved, max_acc):
    pt, res = solved
    assert yumi.plain_layout  # the independent RNEA takes q as pinocchio's q
    tp = time_path(yumi, pt, res, max_acceleration=None if max_acc is None else [max_acc])
    assert tp.status == TimingStatus.OK and tp.timed, tp.message
    assert np.all(np.diff(tp.times) > 0) and tp.times[0] == 0.0
    util = check_executed(yumi, tp)
    # time-optimal: the constraint it names as binding is at its limit (not a slow, loose timing)
    top = tp.bindings[0]
    assert util[top.kind][top.joint] > 0.98, (top, util)
    assert 0 < top.share <= 1 and sum(b.share for b in tp.bindings) == pytest.approx(1.0)
    # rest to rest
    assert np.all(tp.velocities[0] == 0) and np.allclose(tp.velocities[-1], 0, atol=1e-9)
    if max_acc is None:
        assert top.kind == "acceleration"  # 2 rad/s^2 default: the accelerations bind
    else:
        kinds = {b.kind for b in tp.bindings}
        assert "effort" in kinds, tp.summary()  # 150 rad/s^2: the loads bind somewhere
        assert tp.duration < time_path(yumi, pt, res).duration


def test_the_waypoints_are_the_solved_configurations_and_the_loads_are_right(yumi, solved):
    pt, res = solved
    tp = time_path(yumi, pt, res, max_acceleration=[150.0])
    assert len(tp.waypoint_points) == pt.n and tp.waypoint_points[0] == 0
    assert tp.waypoint_points[-1] == len(tp.times) - 1
    assert np.all(np.diff(tp.waypoint_points) > 0)
    for i, k in enumerate(tp.waypoint_points):
        assert np.array_equal(tp.positions[k], res.q[i])  # bit-exact
    tau = independent_torques(
        yumi, tp.positions, tp.velocities, tp.accelerations, [WRENCH] * len(tp.times)
    )
    assert np.allclose(tp.loads, tau, rtol=0, atol=1e-9)
    # without motion the same computation gives the solver's static loads G + J^T w
    zero = np.zeros((1, yumi.nq))
    static = independent_torques(yumi, res.q[:1], zero, zero, [WRENCH])
    assert np.allclose(static[0], res.tau[0], atol=1e-9)


def test_a_wrench_that_changes_along_the_path_is_each_waypoints_at_its_point(yumi):
    wrenches = [np.array([0.0, 0.0, -f, 0.0, 0.0, 0.0]) for f in np.linspace(5.0, 40.0, 7)]
    wps = [
        Waypoint(np.array([0.40, y, 0.20]), np.array([1.0, 0, 0, 0]), wrench=w)
        for y, w in zip(np.linspace(-0.10, -0.13, 7), wrenches)
    ]
    pt = path_task(waypoints=wps, q_start=Q_START, collision=False)
    res = solve_path(yumi, pt)
    assert res.success, res.message
    tp = time_path(yumi, pt, res, max_acceleration=[150.0])
    assert tp.timed and tp.status == TimingStatus.OK, tp.message
    k = tp.waypoint_points
    tau = independent_torques(
        yumi, tp.positions[k], tp.velocities[k], tp.accelerations[k], wrenches
    )
    assert np.allclose(tp.loads[k], tau, rtol=0, atol=1e-9)
    assert np.all(np.abs(tp.loads) <= tp.limits.effort * (1 + 1e-6))
    # the loads between waypoints lie between those with the two neighbours' wrenches
    for a, b in zip(k[:-1], k[1:]):
        mid = (a + b) // 2
        i = int(np.searchsorted(k, mid)) - 1
        q, qd, qdd = tp.positions[mid], tp.velocities[mid], tp.accelerations[mid]
        lo_hi = independent_torques(yumi, [q, q], [qd, qd], [qdd, qdd], wrenches[i : i + 2])
        assert np.all(tp.loads[mid] >= lo_hi.min(axis=0) - 1e-9)
        assert np.all(tp.loads[mid] <= lo_hi.max(axis=0) + 1e-9)


def test_static_loads_over_a_limit_are_said_and_the_rest_is_still_timed(yumi, solved):
    pt, res = solved
    low = copy.copy(yumi)
    j = int(np.argmax(np.abs(res.tau[0])))
    low.effort_limit = yumi.effort_limit.copy()
    low.effort_limit[j] = 0.5 * abs(res.tau[0][j])
    tp = time_path(low, pt, res)
    assert tp.status == TimingStatus.EFFORT_LIMIT_EXCEEDED and tp.timed
    assert tp.effort_exceeded == [j] and j not in tp.effort_joints
    assert yumi.joint_names[j] in tp.message and "no timing can fix that" in tp.message
    assert "exceed the effort limit" in tp.summary()


def test_a_joint_without_an_effort_limit_has_no_effort_constraint_and_it_is_said(yumi, solved):
    pt, res = solved
    free = copy.copy(yumi)
    free.effort_limit = yumi.effort_limit.copy()
    free.effort_limit[2] = np.inf
    tp = time_path(free, pt, res, max_acceleration=[150.0])
    assert tp.effort_unconstrained == [yumi.joint_names[2]] and 2 not in tp.effort_joints
    assert f"no effort limit (no effort constraint): {yumi.joint_names[2]}" in tp.summary()


def test_repeated_and_single_configurations(yumi, solved):
    pt, res = solved
    Q = np.vstack((res.q[:3], res.q[2:3], res.q[3:]))  # waypoint 3 twice
    tasks = pt.tasks[:3] + pt.tasks[2:3] + pt.tasks[3:]
    pt2 = copy.copy(pt)
    pt2.tasks = tasks
    twice = PathResult(PathStatus.SUCCESS, "", res.joint_names, len(Q), q=Q, tau=None)
    tp = time_path(yumi, pt2, twice)
    assert tp.timed and tp.waypoint_points[2] == tp.waypoint_points[3]
    assert np.all(np.diff(tp.times) > 0)
    one = PathResult(PathStatus.SUCCESS, "", res.joint_names, 1, q=res.q[:1], tau=None)
    tp1 = time_path(yumi, pt, one)
    assert tp1.timed and list(tp1.times) == [0.0] and "nothing to move" in tp1.message
    none = PathResult(PathStatus.UNREACHABLE, "", res.joint_names, 9)
    assert not time_path(yumi, pt, none).timed


def test_limits_and_their_errors(yumi):
    lim = timing_limits(yumi)
    assert np.all(lim.velocity > 0) and np.all(np.isfinite(lim.velocity))  # the URDF has them
    assert list(lim.acceleration) == [2.0] * 7
    assert list(acceleration_limits(yumi, [3.0])) == [3.0] * 7
    with pytest.raises(InvalidTask, match="max_acceleration has 2 values"):
        acceleration_limits(yumi, [1.0, 2.0])
    with pytest.raises(InvalidTask, match=r"max_acceleration\[0\] is -1.0"):
        acceleration_limits(yumi, [-1.0])
    with pytest.raises(InvalidTask, match="max_acceleration"):
        edge_task(max_acceleration=[0.0])
    with pytest.raises(InvalidTask, match="free_joints_only"):
        edge_task(free_joints_only="yes")


def test_rows_cover_every_joint_unless_free_only(solved):
    pt, res = solved
    yumi = shipped_model("yumi")  # both arms, the left one locked (config/yumi.yaml)
    assert yumi.joint_names == res.joint_names
    tp = time_path(yumi, pt, res)
    names, P, V, _ = tp.rows(yumi, free_only=False)
    assert names[: yumi.nq] == yumi.joint_names and names[yumi.nq :] == list(yumi.locked_joints)
    assert len(yumi.locked_joints) > 0 and P.shape == (len(tp.times), len(names))
    assert np.all(P[:, yumi.nq :] == np.array(list(yumi.locked_joints.values())))
    assert np.all(V[:, yumi.nq :] == 0)
    assert tp.rows(yumi, free_only=True)[0] == yumi.joint_names
    assert (
        validate(
            names,
            [
                {"positions": p, "velocities": v, "time_from_start": t}
                for p, v, t in zip(P, V, tp.times)
            ],
        )
        == []
    )


def test_the_validator_refuses_what_a_controller_refuses():
    ok = [{"positions": [0.0], "time_from_start": 0.0}, {"positions": [1.0], "time_from_start": 1}]
    assert validate(["a"], ok) == []
    assert validate([], ok) and validate(["a", "a"], ok) and validate(["a"], [])
    same = [dict(ok[0]), dict(ok[1], time_from_start=0.0)]
    assert "not strictly increasing" in validate(["a"], same)[0]
    assert validate(["a"], [dict(ok[0], effort=[1.0]), ok[1]])
    assert validate(["a"], [dict(ok[0], velocities=[1.0, 2.0]), ok[1]])
    assert validate(["a"], [dict(ok[0], positions=[float("nan")]), ok[1]])
    assert validate(["a"], ok, controller_joints=["a", "b"])


def test_loadopt_path_json_is_a_controller_trajectory(tmp_path, capsys, yumi):
    f = tmp_path / "edge.yaml"
    f.write_text(
        "robot: {model: yumi_right}\norientation: [1, 0, 0, 0]\n"
        "line: {from: [0.40, -0.10, 0.20], to: [0.40, -0.13, 0.20], count: 5}\n"
        "wrench: [0, 0, -10.0, 0, 0, 0]\ncollision: false\nmax_acceleration: 150\n"
        "q_start: [-0.5882, -1.199, -0.5882, -0.7348, -1.0123, 0.0419, -0.7994]\n"
    )
    assert cli.main(["path", str(f), "--json", "--quiet"]) == 0
    d = json.loads(capsys.readouterr().out)
    traj, timing = d["trajectory"], d["timing"]
    joints = list(yumi.joint_names) + list(yumi.locked_joints)
    assert validate(traj["joint_names"], traj["points"], controller_joints=joints) == []
    assert timing["status"] == "OK" and timing["acceleration_limits"] == [150.0] * 7
    pts = traj["points"]
    for i, k in enumerate(timing["waypoint_points"]):
        assert pts[k]["positions"][: yumi.nq] == d["joint_path"][i]
    P = np.array([p["positions"][: yumi.nq] for p in pts])
    V = np.array([p["velocities"][: yumi.nq] for p in pts])
    T = np.array([p["time_from_start"] for p in pts])
    # the approach from q_start (no wrench: the tool touches nothing yet), then the path; both
    # end at rest at waypoint 1, so each part is executed on its own
    k0 = timing["waypoint_points"][0]
    assert k0 > 0 and np.array_equal(P[0], Q_START) and timing["approach_duration_s"] > 0
    for part, w in ((slice(0, k0 + 1), np.zeros(6)), (slice(k0, None), WRENCH)):
        lim = timing_limits(yumi, [150.0])
        util = executed_utilisation(yumi, T[part] - T[part][0], P[part], V[part], w, lim)
        assert all(np.all(u[np.isfinite(u)] <= 1 + TOL) for u in util.values()), util
    assert cli.main(["path", str(f), "--quiet", "--timed"]) == 0
    out = capsys.readouterr().out
    assert "timing:   timed:" in out and "limited by" in out and "util tau" in out


def test_with_accelerations_a_quintic_controller_would_overshoot(yumi, solved):
    """Why the trajectory has no accelerations: the timing's accelerations jump at the points,
    and a controller given them interpolates quintic through the jump values."""
    pt, res = solved
    tp = time_path(yumi, pt, res)
    T, P, V, A = tp.times, tp.positions, tp.velocities, tp.accelerations
    ts, qs = [], []
    for k in range(len(T) - 1):
        h = T[k + 1] - T[k]
        for t in np.linspace(0, h, 16, endpoint=False):
            ts.append(T[k] + t)
            qs.append(quintic_hermite(P[k], V[k], A[k], P[k + 1], V[k + 1], A[k + 1], h, t))
    qd = np.gradient(np.array(qs), ts, axis=0, edge_order=2)
    qdd = np.gradient(qd, ts, axis=0, edge_order=2)
    quintic = np.max(np.abs(qdd) / tp.limits.acceleration)
    cubic = check_executed(yumi, tp)["acceleration"].max()
    print(f"acceleration / limit: quintic {quintic:.3f}, cubic {cubic:.4f}")
    assert quintic > 1.1 and cubic <= 1 + TOL


def test_an_unexpected_timing_error_keeps_the_path_and_says_why(yumi, solved, monkeypatch):
    from loadopt_ros.path import timing

    pt, res = solved

    def broken(*_a, **_k):
        raise RuntimeError("solver wrapper exploded")

    monkeypatch.setattr(timing, "_toppra", broken)
    tp = time_path(yumi, pt, res)
    assert not tp.timed and tp.status == TimingStatus.NOT_TIMED
    assert "timing failed: RuntimeError: solver wrapper exploded" in tp.summary()


def test_the_path_file_keys_of_the_timing_read_and_write_back():
    from loadopt_ros.path.pathfile import path_from_dict, path_to_dict

    d = {
        "robot": {"model": "yumi_right"},
        "orientation": [1, 0, 0, 0],
        "line": {"from": [0.40, -0.10, 0.20], "to": [0.40, -0.12, 0.20], "count": 3},
        "wrench": [0, 0, -10.0, 0, 0, 0],
        "max_acceleration": 3.0,
        "free_joints_only": True,
    }
    model, pt = path_from_dict(d)
    assert list(pt.max_acceleration) == [3.0] and pt.free_joints_only
    back = path_to_dict(model, pt)
    assert back["max_acceleration"] == [3.0] and back["free_joints_only"] is True
    _, pt2 = path_from_dict(back)
    assert list(pt2.max_acceleration) == [3.0] and pt2.free_joints_only
    with pytest.raises(InvalidTask, match="max_acceleration has 2 values"):
        path_from_dict(dict(d, max_acceleration=[1.0, 2.0]))
    with pytest.raises(InvalidTask, match="free_joints_only"):
        path_from_dict(dict(d, free_joints_only="yes"))
    _, plain = path_from_dict(
        {k: v for k, v in d.items() if k not in ("max_acceleration", "free_joints_only")}
    )
    assert plain.max_acceleration is None and "max_acceleration" not in path_to_dict(model, plain)


def test_a_spline_outside_the_position_limits_is_said(yumi, solved):
    pt, res = solved
    tight = copy.copy(yumi)
    tight.upper = yumi.upper.copy()
    tight.upper[3] = res.q[:, 3].max() - 1e-3  # the path now leaves joint 4's range
    tp = time_path(tight, pt, res)
    assert tp.timed and f"leaves the position limits of {yumi.joint_names[3]}" in tp.summary()
    assert "position limits" not in time_path(yumi, pt, res).summary()
