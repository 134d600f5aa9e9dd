"""The ComputeBestPath action over real DDS on loopback (the node in its own process, a client
here; the private domain id of this test run, test/conftest.py): feedback, the result against an
independent load computation, cancel, BUSY, the configuration service while a path runs, bad
goals, and the goals in the MCAP log."""

import time

import numpy as np
import pinocchio as pin
import pytest
from rclpy.action import ActionClient

from action_msgs.msg import GoalStatus
from loadopt_interfaces.action import ComputeBestPath
from loadopt_ros.path import PathTask, line_waypoints
from loadopt_ros.ros.path_conversions import goal_from_path_task
from loadopt_ros.solve_log import read_solve_log

from loadopt_ros.path.timing import timing_limits
from test_node import REPO, generic_q, make_request, shipped_model
from trajectory_checks import executed_utilisation, validate

R = ComputeBestPath.Result
Q_START = np.array([-0.5882, -1.199, -0.5882, -0.7348, -1.0123, 0.0419, -0.7994])
WRENCH = np.array([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def node(start_node):
    return start_node("--params-file", str(REPO / "config" / "yumi_right.yaml"))


@pytest.fixture(scope="module")
def model():
    return shipped_model("yumi_right")


class Client:
    """An ActionClient on the node handle's client node (its own executor)."""

    def __init__(self, handle):
        self.h = handle
        self.ac = ActionClient(
            handle.client_node, ComputeBestPath, f"{handle.fqn}/compute_best_path"
        )
        assert self.ac.wait_for_server(timeout_sec=20)
        time.sleep(0.5)  # the node discovers our readers (Fast DDS drops early responses)
        # the status of every result this client received, in order (its own list: other test
        # modules make Clients of their own nodes)
        self.seen = []

    def send(self, goal, feedback=None, timeout=30.0):
        fut = self.ac.send_goal_async(goal, feedback_callback=feedback)
        self.h.spin_until(fut, timeout)
        assert fut.done(), "the goal was not answered"
        gh = fut.result()
        assert gh.accepted
        return gh

    def result(self, gh, timeout=120.0):
        fut = gh.get_result_async()
        self.h.spin_until(fut, timeout)
        assert fut.done(), f"no result within {timeout} s; node output:\n{self.h.proc.output()}"
        self.seen.append(fut.result().result.status)
        return fut.result()

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.h.executor.spin_once(timeout_sec=0.02)


@pytest.fixture(scope="module")
def client(node):
    return Client(node)


def line_goal(model, n, start=(0.40, -0.10, 0.20), end=(0.40, -0.30, 0.20), budget=60.0):
    wps = line_waypoints(start, end, n, [1, 0, 0, 0])
    pt = PathTask(waypoints=wps, wrench=WRENCH, q_start=Q_START)
    goal = goal_from_path_task(pt, model.joint_names, budget)
    goal.collision, goal.collision_margin = 0, -1.0  # the node's defaults
    return goal, wps


def own_loads(model, q, w):
    """tau = G(q) + J(q)^T w from pinocchio directly (own data, own Jacobian call): the wrench in
    base axes turned into world axes, J the TCP's LOCAL_WORLD_ALIGNED Jacobian."""
    m = model.pin_model
    d = m.createData()
    qp = model.to_pinocchio(np.asarray(q, dtype=float))
    g = pin.computeGeneralizedGravity(m, d, qp)
    J = pin.computeFrameJacobian(m, d, qp, model.tcp_id, pin.LOCAL_WORLD_ALIGNED)
    Rb = model.R_base
    return g + J[:3].T @ (Rb @ w[:3]) + J[3:].T @ (Rb @ w[3:])


def test_a_goal_gets_feedback_and_a_result_with_the_loads(node, client, model):
    goal, wps = line_goal(model, 10)
    feedback = []
    gh = client.send(goal, lambda m: feedback.append(m.feedback))
    res = client.result(gh)
    r = res.result
    assert res.status == GoalStatus.STATUS_SUCCEEDED and r.status == R.STATUS_SUCCESS, r.message
    assert r.success and r.complete and "start: goal.initial" in r.message
    assert feedback, "no feedback message arrived"
    assert all(f.n_waypoints == 10 for f in feedback)
    cand = [f.waypoints_done for f in feedback if f.stage == "candidates"]
    assert cand == sorted(cand) and all(1 <= k <= 10 for k in cand)
    assert [f.elapsed for f in feedback] == sorted(f.elapsed for f in feedback)
    traj = r.trajectory
    # a JointTrajectoryController over the model's joints takes it as it is
    assert validate(traj.joint_names, traj.points, controller_joints=model.joint_names) == []
    assert len(r.waypoint_points) == 10 and r.timing_status == R.TIMING_OK, r.timing_message
    assert list(r.load_joint_names) == list(model.joint_names)
    Q = np.array(r.waypoint_positions).reshape(10, model.nq)
    loads = np.array(r.waypoint_loads).reshape(10, model.nq)
    for k, q, tau, wp in zip(r.waypoint_points, Q, loads, wps):
        assert list(traj.points[k].positions) == list(q)  # the solved configuration
        assert np.allclose(tau, own_loads(model, q, WRENCH), rtol=0, atol=1e-9)
        pos, _ = model.tcp_pose(q)
        assert np.linalg.norm(pos - wp.position) < 1e-5
    # the timing, re-checked independently against every limit along what a controller executes
    T = [p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in traj.points]
    P = np.array([p.positions for p in traj.points])
    V = np.array([p.velocities for p in traj.points])
    limits = timing_limits(model)
    util = executed_utilisation(model, T, P, V, WRENCH, limits)
    assert all(np.all(u[np.isfinite(u)] <= 1.01) for u in util.values()), util
    assert r.limited_by in ("velocity", "acceleration", "effort") and r.limited_by_joint
    assert util[r.limited_by][model.joint_names.index(r.limited_by_joint)] > 0.98
    assert r.duration == pytest.approx(T[-1], abs=1e-9) and "limited by" in r.timing_message
    assert list(r.effort_limits) == list(limits.effort)
    assert list(r.acceleration_limits) == [2.0] * model.nq and not r.effort_unconstrained_joints
    steps = np.abs(np.diff(Q, axis=0))
    assert np.all(steps <= np.array(r.max_joint_step) + 1e-12)
    assert r.largest_step == pytest.approx(steps.max(), abs=1e-12)
    assert r.largest_step_joint == model.joint_names[int(np.argmax(steps.max(axis=0)))]
    assert len(r.waypoint_costs) == 10 and r.path_cost == pytest.approx(sum(r.waypoint_costs))
    assert len(r.utilization) == 10 * model.nq
    assert r.collision_checked and np.isfinite(r.min_distance) and len(r.closest_pair) == 2
    assert 0 <= r.min_distance_waypoint < 10
    assert r.logged, r.log_message


def test_busy_service_and_cancel_while_a_long_path_runs(node, client, model):
    goal, _ = line_goal(model, 400)  # 0.5 mm apart: seconds of work
    feedback = []
    t_sent = time.monotonic()
    gh = client.send(goal, lambda m: feedback.append(m.feedback))
    while not feedback and time.monotonic() - t_sent < 60:
        client.spin_for(0.05)
    assert feedback, "no feedback from the long path"
    # the configuration service answers while the path runs
    q0 = generic_q(model)
    t0 = time.monotonic()
    resp = node.call(make_request(model, q0, initial=q0), timeout=30.0)
    service_s = time.monotonic() - t0
    assert resp.success, resp.message
    # a second goal while the first runs: accepted and answered BUSY at once
    gh2 = client.send(line_goal(model, 5)[0])
    busy = client.result(gh2, timeout=30.0)
    assert busy.result.status == R.STATUS_BUSY and "busy" in busy.result.message
    assert busy.status == GoalStatus.STATUS_ABORTED and busy.result.logged
    # cancel the long one: CANCELLED promptly with a connected prefix (or the whole path)
    n_fb = len(feedback)
    assert feedback[-1].stage != "done", "the long path ended before the checks; make it longer"
    t_cancel = time.monotonic()
    fut = gh.cancel_goal_async()
    node.spin_until(fut, 10.0)
    res = client.result(gh, timeout=30.0)
    cancel_s = time.monotonic() - t_cancel
    r = res.result
    assert res.status == GoalStatus.STATUS_CANCELED and r.status == R.STATUS_CANCELLED, r.message
    assert cancel_s < 5.0, f"cancel took {cancel_s:.2f} s"
    assert service_s < 20.0 and n_fb >= 1
    # feedback at most 10 per second (elapsed is the node's clock), plus the last one
    gaps = np.diff([f.elapsed for f in feedback[:-1]])
    assert np.all(gaps >= 0.1 - 1e-3), gaps
    Q = np.array(r.waypoint_positions).reshape(-1, model.nq)
    assert 1 <= len(Q) <= 400 and r.complete == (len(Q) == 400)
    assert len(r.waypoint_points) == len(Q) and r.trajectory.points  # the prefix is timed
    assert np.all(np.abs(np.diff(Q, axis=0)) <= np.array(r.max_joint_step) + 1e-12)
    assert r.logged, r.log_message


@pytest.mark.parametrize(
    "change, named",
    [
        (lambda g: setattr(g, "fixed_axes", [True] * 7), "fixed_axes has 7 values"),
        (lambda g: setattr(g.waypoints[2].header, "frame_id", "world"), "waypoints[2].header"),
        (lambda g: setattr(g, "max_joint_step", [0.1, 0.2]), "max_joint_step has 2 values"),
        (lambda g: setattr(g, "path_objective", "mean"), "path_objective 'mean'"),
        (lambda g: setattr(g, "time_budget", -1.0), "time_budget is -1.0"),
    ],
)
def test_a_bad_goal_is_invalid_input_naming_the_value_and_the_next_works(
    node, client, model, change, named
):
    goal, _ = line_goal(model, 4)
    change(goal)
    res = client.result(client.send(goal), timeout=30.0)
    r = res.result
    assert r.status == R.STATUS_INVALID_INPUT and named in r.message, r.message
    assert res.status == GoalStatus.STATUS_ABORTED and r.logged
    if "world" in named:
        assert "'world'" in r.message and "TF is not consulted" in r.message
    ok = client.result(client.send(line_goal(model, 3)[0]), timeout=60.0).result
    assert ok.status == R.STATUS_SUCCESS, ok.message


def test_a_small_time_budget_gives_a_complete_path_time_budget_reached(node, client, model):
    # 0.6 s for 60 waypoints (>= 2 ms per waypoint, not refused): the search stops early enough
    # for the completion (6 ms per waypoint, docs/path.md "Time budget"); on a machine too slow
    # for that, the result is the connected prefix reached at the budget
    goal, _ = line_goal(model, 60, budget=0.6)
    t0 = time.monotonic()
    res = client.result(client.send(goal), timeout=60.0)
    seconds = time.monotonic() - t0
    r = res.result
    assert r.status == R.STATUS_TIME_BUDGET_REACHED and r.success, r.message
    assert res.status == GoalStatus.STATUS_SUCCEEDED
    if r.complete:
        assert len(r.waypoint_points) == 60 and "time budget reached" in r.message
    else:
        assert "spent after" in r.message and len(r.waypoint_points) < 60
    assert seconds < 0.6 + 1.5, seconds
    Q = np.array(r.waypoint_positions).reshape(len(r.waypoint_points), -1)
    assert np.all(np.abs(np.diff(Q, axis=0)) <= np.array(r.max_joint_step) + 1e-12)


def test_the_goals_and_results_are_in_the_mcap_log(node, client, model):
    goal, _ = line_goal(model, 3)
    r = client.result(client.send(goal)).result
    assert r.logged
    (file,) = sorted((node.tmp / "log").glob("*.mcap"))
    paths = read_solve_log(file).paths  # the node still runs: the provisional end is valid
    last = paths[-1]
    assert last.result.path_cost == r.path_cost and len(last.goal.waypoints) == 3
    assert last.record.start_source == "goal.initial" and last.path["waypoints"]
    assert [p.status for p in paths] == client.seen  # every goal of this module, in order
    assert len({p.sequence_number for p in paths}) == len(paths)


def test_the_node_survives_a_goal_at_the_bounds(node, client, model):
    """An oversized goal (more waypoints than MAX_WAYPOINTS) is refused by length, at once."""
    from loadopt_ros.path.spec import MAX_WAYPOINTS

    goal, _ = line_goal(model, 2)
    goal.waypoints = [goal.waypoints[0]] * (MAX_WAYPOINTS + 1)
    r = client.result(client.send(goal), timeout=60.0).result
    assert r.status == R.STATUS_INVALID_INPUT and f"at most {MAX_WAYPOINTS}" in r.message
    goal, _ = line_goal(model, 2)
    goal.joint_weights = [1.0] * 1_000_000  # 8 MB: refused by length, logged summarised
    r = client.result(client.send(goal), timeout=60.0).result
    assert r.status == R.STATUS_INVALID_INPUT and "joint_weights has 1000000 entries" in r.message
    assert r.logged, r.log_message
    (file,) = sorted((node.tmp / "log").glob("*.mcap"))
    last = read_solve_log(file).paths[-1]
    assert last.stats["log_truncated"]["goal.joint_weights"] == 1_000_000
    assert node.proc.alive()


def test_shutdown_stops_a_running_path_and_logs_it(start_node, model):
    """SIGINT while a path runs: the node stops within its bounded shutdown, and the path's
    record (CANCELLED, the message says why) is in the closed log."""
    handle = start_node("--params-file", str(REPO / "config" / "yumi_right.yaml"))
    cl = Client(handle)
    feedback = []
    cl.send(line_goal(model, 400)[0], lambda m: feedback.append(m.feedback))
    t0 = time.monotonic()
    while not feedback and time.monotonic() - t0 < 60:
        cl.spin_for(0.05)
    assert feedback
    t_stop = time.monotonic()
    code = handle.proc.stop(timeout=15.0)
    assert code == 0 and time.monotonic() - t_stop < 10.0
    (file,) = sorted((handle.tmp / "log").glob("*.mcap"))
    contents = read_solve_log(file)
    assert contents.complete  # closed with its summary
    (lp,) = contents.paths
    assert lp.status == R.STATUS_CANCELLED and "shutting down" in lp.result.message
    assert 1 <= lp.record.waypoints_covered < 400


def test_a_parameter_change_does_not_touch_a_running_path(node, client, model):
    """The goal takes the serving state at acceptance: objective and path_time_budget changed while
    it runs apply to the next goal only."""
    from rclpy.parameter import Parameter

    goal, _ = line_goal(model, 400, budget=0.0)  # time_budget 0: the node's path_time_budget
    goal.objective = ""  # the node's objective (rms)
    feedback = []
    gh = client.send(goal, lambda m: feedback.append(m.feedback))
    t0 = time.monotonic()
    while not feedback and time.monotonic() - t0 < 60:
        client.spin_for(0.05)
    changed = node.set_parameters(
        [
            Parameter("objective", Parameter.Type.STRING, "max"),
            Parameter("path_time_budget", Parameter.Type.DOUBLE, 7.5),
        ]
    )
    try:
        assert all(r.successful for r in changed), [r.reason for r in changed]
        node.spin_until(gh.cancel_goal_async(), 10.0)
        first = client.result(gh, timeout=30.0).result
        nxt, _ = line_goal(model, 3, budget=0.0)
        nxt.objective = ""
        second = client.result(client.send(nxt), timeout=60.0).result
    finally:
        node.set_parameters(
            [
                Parameter("objective", Parameter.Type.STRING, "rms"),
                Parameter("path_time_budget", Parameter.Type.DOUBLE, 30.0),
            ]
        )
    assert first.status == R.STATUS_CANCELLED and second.status == R.STATUS_SUCCESS
    (file,) = sorted((node.tmp / "log").glob("*.mcap"))
    a, b = read_solve_log(file).paths[-2:]
    assert a.path["objective"] == "rms" and a.path["time_budget"] == 30.0
    assert b.path["objective"] == "max" and b.path["time_budget"] == 7.5
