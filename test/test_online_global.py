"""The global view of a follow session: the background solver process proposes the better branch
(its cost checked against the library's own global solve), ``proposal`` applies the threshold
and the distance, and a switch moves along the self-motion (pose held, velocities kept) or is
given up with the reason."""

import numpy as np
import pytest

import solver_common as sc
from loadopt_ros import solve
from loadopt_ros.online import FollowSession, FollowSettings
from loadopt_ros.online import simulate as sim
from loadopt_ros.online.global_view import GlobalView, proposal
from loadopt_ros.task import LoadTask
from test_online import Q0, W2, local_optimum, urdf_velocities


@pytest.fixture(scope="module")
def yumi():
    return sc.shipped("yumi_right")


def test_proposal_threshold_and_distance():
    q_now = np.zeros(3)
    assert proposal(None, 1.0, q_now, 2.0, 0.05, 0.05) is None
    assert proposal(np.ones(3), 1.96, q_now, 2.0, 0.05, 0.05) is None  # 2 % < 5 %
    assert proposal(np.full(3, 0.01), 1.0, q_now, 2.0, 0.05, 0.05) is None  # too close
    p = proposal(np.ones(3), 1.0, q_now, 2.0, 0.05, 0.05)
    assert p.gain == pytest.approx(0.5) and p.distance == pytest.approx(1.0)
    # a negative cost (objective force): the gain is relative to |cost|
    assert proposal(np.ones(3), -3.0, q_now, -2.0, 0.05, 0.05).gain == pytest.approx(0.5)


def test_global_view_proposes_the_better_branch(yumi):
    p, quat = yumi.tcp_pose(Q0)
    task = LoadTask(position=p, orientation=quat, wrench=-W2, q_init=Q0)
    local, q_local = local_optimum(yumi, p, quat, -W2, Q0)
    view = GlobalView(yumi, threshold=0.05)
    try:
        assert view.submit(task) and not view.submit(task)  # one solve at a time
        import time

        end = time.monotonic() + 120
        prop = None
        while time.monotonic() < end and prop is None:
            prop = view.poll(q_local, local)
            if prop is None and not view.busy and view.solves:
                break
            time.sleep(0.1)
    finally:
        view.close()
    ref = solve(yumi, task)
    assert ref.cost < 0.95 * local  # the case is one where the global view matters
    assert prop is not None
    assert prop.cost == pytest.approx(ref.cost, rel=1e-6)
    assert prop.gain > 0.05 and prop.distance > 0.05


def _switch_run(yumi, q_target, seconds):
    p, quat = yumi.tcp_pose(Q0)
    opts = LoadTask(position=p, orientation=quat, wrench=np.zeros(6))
    session = FollowSession(yumi, opts, FollowSettings())
    robot = sim.PositionRobot(yumi.joint_names, Q0)
    session.switch_to(q_target, 0.0)
    tr = sim.run(
        session, robot, seconds, sim.constant_pose("", p, quat), sim.step_wrench("", W2, W2, 0.0)
    )
    dq = np.diff(np.vstack((Q0, tr.q)), axis=0) / session.settings.dt
    assert np.all(np.abs(dq) <= urdf_velocities(yumi) * (1 + 1e-9))
    assert np.max(tr.position_error) < 1e-3 and np.max(tr.rotation_error) < 0.01
    return tr, session


def test_switch_along_the_branch_reaches_the_target(yumi):
    p, quat = yumi.tcp_pose(Q0)
    # a configuration on the start's own self-motion branch: the local optimum of another wrench
    _, q_target = local_optimum(yumi, p, quat, np.array([0.0, 0.0, 0.0, 0, 0, 0]), Q0)
    tr, session = _switch_run(yumi, q_target, 3.0)
    assert not session.switching
    assert "switch done" in session.switch_note
    modes = [c.mode for c in tr.cycles]
    assert modes[0] == "switch" and modes[-1] == "follow"


def test_switch_to_another_branch_is_given_up(yumi):
    p, quat = yumi.tcp_pose(Q0)
    ref = solve(yumi, LoadTask(position=p, orientation=quat, wrench=-W2, q_init=Q0))
    tr, session = _switch_run(yumi, ref.q, 4.0)
    assert not session.switching
    # either reached along the self-motion or given up, never a jump (checked in _switch_run)
    assert "switch done" in session.switch_note or "given up" in session.switch_note


def _own_cost(model, q, w):
    """sqrt(sum tau_i^2) of tau = G(q) + J(q)^T w straight from pinocchio (the frame Jacobian
    in the base frame's axes at the TCP; the rms objective with the unit weights of a task
    without joint weights, objectives.py)."""
    import pinocchio as pin

    m, d = model.pin_model, model.pin_model.createData()
    qp = model.to_pinocchio(q)
    G = pin.computeGeneralizedGravity(m, d, qp)
    J = pin.computeFrameJacobian(m, d, qp, m.getFrameId(model.tcp_frame), pin.LOCAL_WORLD_ALIGNED)
    Rb = model.R_base
    Jb = np.vstack((Rb.T @ J[:3], Rb.T @ J[3:]))
    tau = G + Jb.T @ w
    return float(np.sqrt(np.sum(tau**2)))


def test_recheck_drops_a_proposal_for_an_earlier_target_or_wrench(yumi):
    """A proposal is judged at the task of its arrival: one solved for a pose 5 cm away is
    dropped; at the current wrench its costs are recomputed (checked against pinocchio directly)
    and it is dropped exactly when the gain there is not above the threshold."""
    from loadopt_ros.online.global_view import Proposal, recheck

    p, quat = yumi.tcp_pose(Q0)
    ref = solve(yumi, LoadTask(position=p, orientation=quat, wrench=-W2, q_init=Q0))
    session = FollowSession(yumi, LoadTask(position=p, orientation=quat, wrench=np.zeros(6)))
    f = session.follower
    f.set_target(p + np.array([0.05, 0, 0]), quat)
    prop = Proposal(np.asarray(ref.q), ref.cost, 2 * ref.cost, 0.5, 1.0, 0.1, "")
    got, why = recheck(prop, f, Q0, -W2, 0.05)
    assert got is None and "earlier target" in why
    f.set_target(p, quat)
    kept = dropped = 0
    for w in (-W2, W2, np.array([0, 30.0, 0, 0, 0, 0]), np.array([0, 0, -40.0, 0, 0, 0])):
        got, why = recheck(prop, f, Q0, w, 0.05)
        c_prop, c_now = _own_cost(yumi, ref.q, w), _own_cost(yumi, Q0, w)
        better = (c_now - c_prop) / c_now > 0.05
        assert (got is not None) == better, (w, c_prop, c_now, why)
        if got is None:
            dropped += 1
            assert "at the current wrench" in why
        else:
            kept += 1
            assert got.cost == pytest.approx(c_prop, rel=1e-9)
            assert got.current_cost == pytest.approx(c_now, rel=1e-9)
    assert kept and dropped  # both outcomes seen: the test can fail either way


def test_a_given_up_switch_is_not_retried_until_the_task_changes(yumi):
    p, quat = yumi.tcp_pose(Q0)
    # a configuration off the pose's self-motion (every joint 0.5 rad away, alternating)
    far = Q0 + 0.5 * np.array([1, -1, 1, -1, 1, -1, 1.0])
    tr, session = _switch_run(yumi, far, 4.0)
    assert "given up" in session.switch_note, session.switch_note
    assert "given up" in session.may_switch_to(far)
    assert session.may_switch_to(far + 0.2) == ""  # another configuration
    # the wrench changes by 5 N: the task is another one, a switch may be tried again
    robot = sim.PositionRobot(yumi.joint_names, tr.q[-1])
    sim.run(
        session,
        robot,
        0.05,
        sim.constant_pose("", p, quat),
        sim.step_wrench("", W2 + np.array([0, 0, 5.0, 0, 0, 0]), W2, 10.0),
    )
    assert session.may_switch_to(far) == ""
