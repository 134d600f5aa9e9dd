"""The path solver (loadopt_ros.path.solve_path) on the shipped robots and panda, checked against
independent computations: forward kinematics for the poses, statics.joint_loads and a plain rms
for the loads and costs, an own IK follower for the baseline, own differences for the steps."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from loadopt_ros import search, statics
from loadopt_ros.exceptions import InvalidTask
from loadopt_ros.manifold import TaskManifold
from loadopt_ros.path import PathStatus, path_task, Waypoint, line_waypoints, solve_path

from solver_common import panda, shipped


@pytest.fixture(scope="module")
def yumi():
    return shipped("yumi_right")


def line_path(model, seed, length=0.2, count=20, direction=(1.0, 0.5, 0.0), **kw):
    """A straight line of ``count`` waypoints from the TCP pose of a random configuration (the
    start), constant orientation, the tool pushing 5 N down."""
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(model.lower + 0.3, model.upper - 0.3)
    p, quat = model.tcp_pose(q0)
    d = np.asarray(direction) / np.linalg.norm(direction)
    fixed = kw.pop("fixed_axes", [1] * 6)
    wps = line_waypoints(p, p + length * d, count, quat, fixed_axes=fixed)
    kw.setdefault("wrench", [0, 0, -5.0, 0, 0, 0])
    pt = path_task(waypoints=wps, q_start=q0, **kw)
    pt.validate(model)  # fills the default max_joint_step
    return pt


def own_steps(model, Q):
    """|q_{i+1} - q_i| per joint, continuous joints wrapped by arctan2."""
    d = np.diff(np.asarray(Q), axis=0)
    c = model.continuous
    d[:, c] = np.arctan2(np.sin(d[:, c]), np.cos(d[:, c]))
    return np.abs(d)


def own_rms(model, q, w, weights=None):
    tau = statics.joint_loads(model, q, w)
    lam = np.ones(len(tau)) if weights is None else np.asarray(weights)
    return float(np.sqrt(np.sum(lam * tau * tau))), tau


def assert_holds_the_path(model, pt, res, tol=1e-6):
    """Every waypoint's held components, the joint limits minus zeta1, the steps, the loads."""
    assert res.q is not None and len(res.q) == pt.n and res.complete
    for i, (q, wp) in enumerate(zip(res.q, pt.waypoints)):
        p, R = model.fk(q)
        e = np.concatenate(
            (
                p - wp.position,
                Rotation.from_matrix(
                    R @ Rotation.from_quat(wp.orientation).as_matrix().T
                ).as_rotvec(),
            )
        )
        assert np.abs(e[np.asarray(wp.fixed_axes, bool)]).max() <= tol, i
        assert np.all(q >= model.lower + pt.template.zeta1 - 1e-9) and np.all(
            q <= model.upper - pt.template.zeta1 + 1e-9
        )
        c, tau = own_rms(model, q, pt.tasks[i].wrench, pt.template.joint_weights)
        assert np.allclose(res.tau[i], tau, atol=1e-9) and res.costs[i] == pytest.approx(c)
    assert np.all(own_steps(model, res.q) <= pt.max_joint_step * (1 + 1e-9))
    big = own_steps(model, res.q).max()
    assert res.step.size == pytest.approx(big)
    assert res.path_cost == pytest.approx(
        res.costs.sum() if pt.path_objective == "sum" else res.costs.max()
    )
    assert res.worst_cost == pytest.approx(res.costs.max())


def own_follower(model, pt):
    """The IK follower from q_start, jump threshold max_joint_step: (configurations, complete)."""
    q, out = np.asarray(pt.q_start, float), []
    for i, task in enumerate(pt.tasks):
        proj = TaskManifold(model, task).project(q)
        if not proj.ok or (i > 0 and np.any(own_steps(model, [q, proj.q]) > pt.max_joint_step)):
            return out, False
        q = proj.q
        out.append(q)
    return out, True


def test_per_pose_optima_jump_branches_but_the_path_never_exceeds_the_step(yumi):
    pt = line_path(yumi, 1)
    alone = [search.solve(yumi, t) for t in pt.tasks]
    # the scenario: solved one by one, the optima jump between self-motion branches
    assert own_steps(yumi, [r.q for r in alone]).max() > 5 * pt.max_joint_step.max()
    res = solve_path(yumi, pt)
    assert res.status == PathStatus.SUCCESS, res.message
    assert_holds_the_path(yumi, pt, res)
    # the path pays for its continuity, but not much: within 10 % of the jumping per-pose sum
    assert res.path_cost >= sum(r.cost for r in alone) * (1 - 1e-6)
    assert res.path_cost <= 1.10 * sum(r.cost for r in alone)
    again = solve_path(yumi, line_path(yumi, 1))
    assert np.array_equal(again.q, res.q)  # deterministic


@pytest.mark.parametrize(
    "robot, seed, length",
    [("yumi_right", 1, 0.2), ("yumi_right", 6, 0.15), ("panda", 2, 0.2), ("ur5e_track", 3, 0.6)],
)
def test_never_worse_than_following_the_start_branch(robot, seed, length):
    model = panda() if robot == "panda" else shipped(robot)
    # the baseline is a plain IK follower from a random start, which may be in self-collision:
    # the comparison is made without the collision constraints (the test below has them)
    pt = line_path(model, seed, length=length, count=25, collision=False)
    pt.validate(model)
    fol, complete = own_follower(model, pt)
    assert complete  # the comparison needs a feasible follower
    fol_cost = sum(
        own_rms(model, q, pt.tasks[i].wrench, pt.template.joint_weights)[0]
        for i, q in enumerate(fol)
    )
    res = solve_path(model, pt)
    assert res.success, res.message
    assert_holds_the_path(model, pt, res)
    assert res.follower_cost == pytest.approx(fol_cost, rel=1e-9)
    assert res.path_cost <= fol_cost * (1 + 1e-9)
    assert res.path_cost <= res.dp_cost + 1e-12  # the refinement never raises the cost


def test_max_objective_and_free_rotation(yumi):
    pt = line_path(
        yumi, 1, count=15, path_objective="max", fixed_axes=[1, 1, 1, 1, 1, 0], collision=False
    )
    pt.validate(yumi)
    res = solve_path(yumi, pt)
    assert res.success, res.message
    assert_holds_the_path(yumi, pt, res)
    fol, complete = own_follower(yumi, pt)
    assert complete
    worst = max(own_rms(yumi, q, pt.tasks[i].wrench)[0] for i, q in enumerate(fol))
    assert res.path_cost <= worst * (1 + 1e-9)


def test_unreachable_waypoint_is_named(yumi):
    pt = line_path(yumi, 1, count=6)
    far = [
        Waypoint(position=w.position + [3.0, 0, 0], orientation=w.orientation)
        for w in pt.waypoints
    ]
    pt = path_task(
        waypoints=pt.waypoints + far[:4], wrench=[0, 0, -5, 0, 0, 0], q_start=pt.q_start
    )
    res = solve_path(yumi, pt)
    assert res.status == PathStatus.UNREACHABLE and not res.success
    assert res.message.startswith("waypoint 7 of 10 is unreachable"), res.message
    assert res.q is None


def test_unbridgeable_gap_is_named_with_its_smallest_step(yumi):
    base = line_path(yumi, 1, count=2, length=0.3)
    pt = path_task(waypoints=base.waypoints, wrench=[0, 0, -5, 0, 0, 0], max_joint_step=0.05)
    res = solve_path(yumi, pt)
    assert res.status == PathStatus.NO_CONNECTION, res.message
    head = "no connection between waypoints 1 and 2 within max_joint_step: smallest step "
    assert res.message.startswith(head), res.message
    size = float(res.message[len(head) :].split()[0])
    joint = int(res.message.split(" on joint ")[1].split()[0])
    assert size > 0.05 and 1 <= joint <= 7 and yumi.joint_names[joint - 1] in res.message
    # the named step is the one that bridges: allowed (every joint), the gap is gone
    wider = path_task(
        waypoints=base.waypoints, wrench=[0, 0, -5, 0, 0, 0], max_joint_step=size * 1.01
    )
    res2 = solve_path(yumi, wider)
    assert res2.success, res2.message
    assert own_steps(yumi, res2.q).max() <= size * 1.01 * (1 + 1e-9)


def test_cancel_returns_the_best_connected_prefix_and_progress_reports(yumi):
    pt = line_path(yumi, 1, count=12)
    seen = []
    res = solve_path(yumi, pt, progress=seen.append, cancel=lambda: len(seen) >= 4)
    assert res.status == PathStatus.CANCELLED and not res.complete
    assert len(res.q) == 4 and res.message.startswith("cancelled after 4 of 12 waypoints")
    assert np.all(own_steps(yumi, res.q) <= pt.max_joint_step * (1 + 1e-9))
    assert [p.waypoints_done for p in seen if p.stage == "candidates"] == [1, 2, 3, 4]
    assert all(p.n_waypoints == 12 and np.isfinite(p.best_cost) for p in seen)
    assert all(a.elapsed_s <= b.elapsed_s for a, b in zip(seen, seen[1:]))
    # the prefix is the DP's best path over its waypoints (cost before refinement)
    assert res.path_cost == pytest.approx(res.dp_cost)


def test_connect_start_and_small_budget(yumi):
    pt = line_path(yumi, 8, count=10, connect_start=True)
    res = solve_path(yumi, pt)
    assert res.success, res.message
    assert np.all(own_steps(yumi, [pt.q_start, res.q[0]]) <= pt.max_joint_step * (1 + 1e-9))
    # a budget far below what 10 waypoints need: held, the best connected prefix (reliability N3;
    # before, the path was completed whatever that took)
    fast = solve_path(yumi, line_path(yumi, 8, count=10, time_budget=1e-3))
    assert fast.status == PathStatus.TIME_BUDGET_REACHED, fast.message
    assert 1 <= len(fast.q) <= 10 and fast.complete == (len(fast.q) == 10)
    assert fast.complete or "spent after" in fast.message
    assert np.all(own_steps(yumi, fast.q) <= fast.max_joint_step * (1 + 1e-9))


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"waypoints": []}, "waypoints must be a non-empty list"),
        ({"path_objective": "mean"}, "path_objective 'mean'"),
        ({"max_joint_step": [0.1, -0.2]}, "max_joint_step[1] is -0.2"),
        ({"connect_start": True}, "connect_start is true but q_start"),
        ({"wrench": None}, "waypoints[0] has no wrench"),
        ({"objective": "mean"}, "objective 'mean'"),
    ],
)
def test_bad_path_tasks_name_the_value(kw, needle):
    args = {"waypoints": [Waypoint([0.3, -0.2, 0.2], [1, 0, 0, 0])], "wrench": [0, 0, -5, 0, 0, 0]}
    args.update(kw)
    with pytest.raises(InvalidTask) as exc:
        path_task(**args)
    assert needle in str(exc.value)


def test_model_dependent_checks_name_the_value(yumi):
    wp = [Waypoint([0.3, -0.2, 0.2], [1, 0, 0, 0])]
    with pytest.raises(InvalidTask, match="max_joint_step has 3 values"):
        solve_path(yumi, path_task(waypoints=wp, wrench=[0] * 6, max_joint_step=[0.1] * 3))
    with pytest.raises(InvalidTask, match="q_init has 2 values"):
        solve_path(yumi, path_task(waypoints=wp, wrench=[0] * 6, q_start=[0.0, 0.0]))


def test_connect_start_gap_names_the_start(yumi):
    pt = line_path(yumi, 8, count=3)
    far = path_task(
        waypoints=pt.waypoints,
        wrench=[0, 0, -5, 0, 0, 0],
        q_start=yumi.neutral(),  # not on the first waypoint's manifold, and far from it
        connect_start=True,
        max_joint_step=0.02,
    )
    res = solve_path(yumi, far)
    assert res.status == PathStatus.NO_CONNECTION
    assert res.message.startswith(
        "no connection between the start and waypoint 1 within max_joint_step"
    ), res.message


# a YuMi right-arm start whose own self-motion branch is far from the best one (the input of
# test_search.py's branch test)
BRANCH_START = np.array([-0.995, 0.066, -1.043, -1.556, 1.97, 0.244, 2.33])


@pytest.mark.parametrize("robot, q", [("yumi_right", BRANCH_START), ("panda", None)])
def test_one_waypoint_reaches_the_reference_optimum_over_every_branch(robot, q):
    model = panda() if robot == "panda" else shipped(robot)
    if q is None:
        q = np.random.default_rng(4).uniform(model.lower + 0.3, model.upper - 0.3)
    p, quat = model.tcp_pose(q)
    pt = path_task(waypoints=[Waypoint(p, quat)], wrench=[0, 0, -5, 0, 0, 0], q_start=q)
    ref = search.solve(model, pt.tasks[0], reference=True)
    res = solve_path(model, pt)
    assert res.success and ref.success
    # the candidates cover the branch of the reference optimum: within 0.5 % of it
    assert res.path_cost <= ref.cost + 0.005 * abs(ref.cost), (res.path_cost, ref.cost)
    assert res.path_cost < own_rms(model, q, pt.tasks[0].wrench)[0]  # the start's is worse


def test_cancel_during_the_refinement_returns_the_whole_path(yumi):
    pt = line_path(yumi, 1, count=8)
    calls = []

    def cancel():  # checked before each of the 8 waypoints, then before each refined one
        calls.append(1)
        return len(calls) > 8 + 3

    res = solve_path(yumi, pt, cancel=cancel)
    assert res.status == PathStatus.CANCELLED and res.complete and len(res.q) == 8
    assert res.message.startswith("cancelled during the refinement")
    assert_holds_the_path(yumi, pt, res)
    assert res.path_cost <= res.dp_cost + 1e-12


def test_a_path_with_collision_on_keeps_the_margin_to_the_body_and_an_obstacle():
    """Collision constraints apply to every waypoint of a path (the same admissibility test):
    every configuration keeps the margin to the robot's own links and to an obstacle put where
    the elbow of the obstacle-free path was, checked by coal called directly on each pair."""
    from loadopt_ros.collision import Obstacle
    from test_collision_search import min_distance_direct

    model = shipped("yumi_right")
    q0 = np.array([-0.995, 0.066, -1.043, -1.556, 1.97, 0.244, 2.33])
    p, quat = model.tcp_pose(q0)
    wps = line_waypoints(p, p + np.array([-0.06, 0.0, -0.03]), 10, quat)
    free = solve_path(model, path_task(waypoints=wps, q_start=q0, wrench=[0, 0, -5.0, 0, 0, 0]))
    assert free.success, free.message
    for q in free.q:
        assert min_distance_direct(model, q) >= 0.01 - 1e-5
    elbow, _ = model.frame_pose(free.q[5], "yumi_link_4_r")
    ball = Obstacle(id="ball", shape="sphere", dimensions=(0.04,), position=tuple(elbow))
    pt = path_task(waypoints=wps, q_start=q0, wrench=[0, 0, -5.0, 0, 0, 0], obstacles=(ball,))
    pt.validate(model)
    res = solve_path(model, pt)
    assert res.success, res.message
    assert_holds_the_path(model, pt, res)
    for q in res.q:
        assert min_distance_direct(model, q, (ball,)) >= 0.01 - 1e-5
    assert min_distance_direct(model, free.q[5], (ball,)) < 0  # the obstacle-free path hits it


def _deadline_passes_at(monkeypatch, waypoint):
    """The budget's search deadline passes while ``waypoint`` (0-based) is searched."""
    from loadopt_ros.path import solver as ps

    searched = ps._PathSearch.candidates

    def late(self, prob, i):
        cand = searched(self, prob, i)
        if i == waypoint:
            self.deadline = 0.0
        return cand

    monkeypatch.setattr(ps._PathSearch, "candidates", late)


def test_a_gap_met_after_the_budget_is_spent_is_time_budget_reached(yumi, monkeypatch):
    # the task of the unbridgeable-gap test: with the search cut short by the budget, the gap is
    # not established, so the answer is the budget's with the connected prefix, not status 15
    base = line_path(yumi, 1, count=2, length=0.3)
    pt = path_task(waypoints=base.waypoints, wrench=[0, 0, -5, 0, 0, 0], max_joint_step=0.05)
    _deadline_passes_at(monkeypatch, 1)
    res = solve_path(yumi, pt)
    assert res.status == PathStatus.TIME_BUDGET_REACHED, res.message
    assert res.message.startswith(
        "time budget spent at waypoint 2 of 2 before its search finished (no connection between "
        "waypoints 1 and 2 within max_joint_step"
    ), res.message
    assert not res.complete and res.q.shape == (1, 7)


def test_an_unreachable_waypoint_met_after_the_budget_is_spent_is_time_budget_reached(
    yumi, monkeypatch
):
    pt = line_path(yumi, 1, count=6)
    far = [
        Waypoint(position=w.position + [3.0, 0, 0], orientation=w.orientation)
        for w in pt.waypoints
    ]
    pt = path_task(
        waypoints=pt.waypoints + far[:4], wrench=[0, 0, -5, 0, 0, 0], q_start=pt.q_start
    )
    _deadline_passes_at(monkeypatch, 6)
    res = solve_path(yumi, pt)
    assert res.status == PathStatus.TIME_BUDGET_REACHED, res.message
    assert res.message.startswith(
        "time budget spent at waypoint 7 of 10 before its search finished (no admissible "
        "configuration of it found in time)"
    ), res.message
    assert not res.complete and len(res.q) == 6


def test_refinement_passes_repeat_while_they_gain(yumi):
    """``refine_gain``: no pass after the first when the gain must exceed everything, every pass
    up to ``refine_max_sweeps`` when any gain counts; more passes never raise the path's cost."""
    from dataclasses import replace

    from loadopt_ros.path import DEFAULT_PATH

    pt = line_path(yumi, 1, count=8)
    out = {}
    for gain in (np.inf, -np.inf):
        cfg = replace(DEFAULT_PATH, refine_max_sweeps=3, refine_gain=gain)
        seen = []
        res = solve_path(yumi, pt, cfg, progress=lambda p: seen.append(p.stage))
        assert res.complete
        out[gain] = (seen.count("refine"), res.path_cost)
    assert out[np.inf][0] == pt.n and out[-np.inf][0] == 3 * pt.n
    assert out[-np.inf][1] <= out[np.inf][1] * (1 + 1e-12)
