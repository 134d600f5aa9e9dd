"""The follow mode the way a robot uses it, over DDS: a simulated position-controlled robot in its
own process (test/online_sim_robot.py, joint_states 0.1 s late and stamped when true), the node,
and this process streaming the pose and the wrench at 100 Hz through one scenario: a wrench ramp,
a sudden change of the wrench's direction, a Cartesian line, a circle, a pose jump, a wrench
stream that stops, a NaN pose, an unreachable target, and back. Checked with this test's own
pinocchio model (not the node's): the TCP of every command near the commanded path, every command
step within the URDF velocity x cycle and the acceleration limit x cycle^2, no
resynchronisation, the holds and their reasons, and the load at settled instants against the
offline local optimum from the same configuration (SLSQP on the manifold, test_online)."""

import time

import numpy as np
import pinocchio as pin
import pytest
from geometry_msgs.msg import PoseStamped, WrenchStamped

from loadopt_interfaces.action import Follow
from test_online import Q0, local_optimum, urdf_velocities
from test_online_node import DT, Rig

R = Follow.Result
RAMP = 0.1  # s: docs/online.md, the default acceleration limit is the URDF velocity / 0.1 s


@pytest.fixture(scope="module")
def yumi():
    import solver_common as sc

    return sc.shipped("yumi_right")


def own_tcp(model, q):
    """The TCP position (m, base frame) at q by pinocchio on this test's model."""
    m = model.pin_model
    d = m.createData()
    pin.framesForwardKinematics(m, d, model.to_pinocchio(q))
    oMf = d.oMf[m.getFrameId(model.tcp_frame)]
    return model.R_base.T @ (oMf.translation - model.oMb.translation)


def own_cost(model, q, w):
    """rms load sqrt(sum tau^2), tau = G + J^T w (w the solver's wrench, base axes, about the
    TCP), by pinocchio on this test's model."""
    m = model.pin_model
    d = m.createData()
    qp = model.to_pinocchio(q)
    G = pin.computeGeneralizedGravity(m, d, qp)
    J = pin.computeFrameJacobian(m, d, qp, m.getFrameId(model.tcp_frame), pin.LOCAL_WORLD_ALIGNED)
    Rb = model.R_base
    tau = G + np.vstack((Rb.T @ J[:3], Rb.T @ J[3:])).T @ w
    return float(np.sqrt(np.sum(tau**2)))


class Streams:
    """The pose and the wrench this process publishes (values changed by the scenario)."""

    def __init__(self, rig, p, quat):
        self.rig, self.p, self.quat = rig, np.array(p), np.array(quat)
        self.force = np.zeros(3)
        self.wrench_on = True

    def __call__(self, _t):
        ps = PoseStamped()
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = (float(v) for v in self.p)
        o = ps.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in self.quat)
        self.rig.pub_pose.publish(ps)
        if self.wrench_on:
            ws = WrenchStamped()
            f = ws.wrench.force
            f.x, f.y, f.z = (float(v) for v in self.force)
            self.rig.pub_wrench.publish(ws)

    def run(self, seconds, change=None):
        """Spin ``seconds`` publishing; ``change(t)`` updates the values first (t from now)."""
        t0 = time.monotonic()

        def stream(t):
            if change is not None:
                change(time.monotonic() - t0)
            self(t)

        self.rig.spin(seconds, stream)

    def settle(self, cycles, timeout=60.0):
        """Spin publishing until the node has run ``cycles`` more cycles (loop time, however
        long a loaded machine takes for it)."""
        k0, end = self.rig.status[-1][1].cycle, time.monotonic() + timeout
        while self.rig.status[-1][1].cycle < k0 + cycles and time.monotonic() < end:
            self.rig.spin(0.1, self)


@pytest.fixture(scope="module")
def scenario_rig(start_node, yumi):
    h = start_node("-p", "follow_joint_states_timeout:=0.6")
    r = Rig(h, yumi, Q0)
    yield r
    r.end_sessions()
    r.close()


def _settled_load(rig, model, streams, what):
    """The last command's own load against the offline local optimum from it (1 %)."""
    q = rig.commands[-1][1]
    w = -np.concatenate((streams.force, np.zeros(3)))  # a sensor reading: w = -reading
    best, _ = local_optimum(model, streams.p, streams.quat, w, q)
    got = own_cost(model, q, w)
    assert got <= 1.01 * best, (what, got, best)
    assert np.linalg.norm(own_tcp(model, q) - streams.p) < 1e-3, what


def _near_path(rig, model, t_a, t_b, path_distance, speed, what, tol=3e-3):
    """The TCP of every command between t_a and t_b near the path: within ``tol`` where the loop
    kept its rate over the previous 0.5 s (95 % of the cycles arrived and no gap between two
    commands above 2.5 cycles) and its status said nothing limited the pose correction over
    that time; elsewhere (a loop starved on a loaded machine falls behind a moving target and
    cuts its curve; a joint at its velocity limit, e.g. the YuMi's on the circle, cannot follow
    at once, and the status says so) within tol + speed x 0.5 s. Returns how many commands were
    held to ``tol``."""
    rows = [(t, q) for t, q in rig.commands if t_a <= t <= t_b]
    assert len(rows) > 20, (what, len(rows))
    times = np.array([t for t, _ in rows])
    gaps = np.diff(times, prepend=times[0])
    limited = np.array(
        [t for t, m in rig.status if "pose correction is limited" in m.reason] or [-np.inf]
    )
    kept = 0
    for t, q in rows:
        d = path_distance(own_tcp(model, q))
        window = (times > t - 0.5) & (times <= t)
        on_rate = (
            np.sum(window) >= 0.95 * 0.5 / DT
            and float(np.max(gaps[window])) <= 2.5 * DT
            and t - t_a >= 0.5
            and not np.any((limited > t - 0.5) & (limited <= t))
        )
        kept += on_rate
        assert d < (tol if on_rate else tol + speed * 0.5), (what, d, on_rate)
    return kept


def test_a_robot_session(scenario_rig, yumi):
    rig, model = scenario_rig, yumi
    rig.start_sim(Q0, delay=0.1)
    rig.status.clear()
    rig.commands.clear()
    rig.wait_for_sim()
    p0, quat = model.tcp_pose(Q0)
    st = Streams(rig, p0, quat)
    gh = rig.send(Follow.Goal())
    rig.spin_until_commands(st)
    # 1. a wrench ramp 0 -> 20 N (the tool pressed down: the sensor reads +z) over 1 s, settle
    st.run(1.0, lambda t: setattr(st, "force", np.array([0, 0, 20.0 * min(1.0, t)])))
    st.settle(200)
    _settled_load(rig, model, st, "after the ramp")
    # 2. the wrench turns at once to 20 N along y
    st.force = np.array([0.0, 20.0, 0.0])
    st.settle(250)
    _settled_load(rig, model, st, "after the direction change")
    # 3. a 4 cm line at 2 cm/s, then held
    a, b = p0.copy(), p0 + np.array([0.0, 0.04, 0.0])
    t_line = time.monotonic()
    st.run(2.0, lambda t: setattr(st, "p", a + min(1.0, t / 2.0) * (b - a)))
    st.settle(150)

    def to_line(x):
        s = np.clip(np.dot(x - a, b - a) / np.dot(b - a, b - a), 0, 1)
        return float(np.linalg.norm(x - (a + s * (b - a))))

    kept = _near_path(rig, model, t_line, time.monotonic(), to_line, 0.02, "line")
    _settled_load(rig, model, st, "after the line")
    # 4. a circle of 2 cm radius in the y-z plane through b, one turn in 4 s (3.1 cm/s)
    c = b - np.array([0.0, 0.02, 0.0])
    t_circle = time.monotonic()

    def on_circle(t):
        ang = 0.5 * np.pi * min(t, 4.0)
        st.p = c + 0.02 * np.array([0.0, np.cos(ang), np.sin(ang)])

    st.run(4.0, on_circle)
    st.run(1.0)

    def to_circle(x):
        r = x - c
        return float(np.hypot(r[0], np.hypot(r[1], r[2]) - 0.02))

    kept += _near_path(rig, model, t_circle, time.monotonic(), to_circle, 0.032, "circle")
    assert kept > 100, kept  # the tight tolerance did apply to a good part of both paths
    # 5. a 3 cm pose jump, settled
    st.p = st.p + np.array([-0.03, 0.0, -0.02])
    st.settle(250)
    _settled_load(rig, model, st, "after the jump")
    # 6. the wrench stream stops: held with the reason, then resumes
    st.wrench_on = False
    m = rig.spin_until_reason("wrench stale", st, timeout=5.0)
    assert m.held and m.mode == "hold"
    st.wrench_on = True
    st.run(1.0)
    # 7. a NaN pose: held with the field named
    p_ok = st.p.copy()
    st.p = np.array([p_ok[0], float("nan"), p_ok[2]])
    m = rig.spin_until_reason("pose.position[1] is nan", st, timeout=5.0)
    assert m.held
    st.p = p_ok
    st.run(1.0)
    # 8. a target 5 m away: unreachable, the arm stops; then back to a reachable one
    st.p = p_ok + np.array([5.0, 0, 0])
    m = rig.spin_until_reason("unreachable", st, timeout=5.0)
    assert m.mode == "unreachable" and m.held and not m.at_optimum
    st.run(0.5)
    q_stop = rig.commands[-1][1]
    st.run(0.5)
    assert np.max(np.abs(rig.commands[-1][1] - q_stop)) < 1e-9  # stood still
    st.p = p_ok
    st.settle(250)
    _settled_load(rig, model, st, "back from unreachable")
    fut = gh.cancel_goal_async()
    rig.h.spin_until(fut, 10.0)
    res = rig.result(gh)
    assert res.status == R.STATUS_CANCELLED, res.message
    # the whole stream: velocity and acceleration steps (a command lost in transport joins two
    # steps: at most 2 % of the pairs, within twice the room), no resynchronisation
    q = np.array([c for _, c in rig.commands])
    v, acc = urdf_velocities(model) * DT, urdf_velocities(model) / RAMP * DT * DT
    d = np.diff(q, axis=0)
    bad = np.any(np.abs(d[1:]) > v * (1 + 1e-9), axis=1) | np.any(
        np.abs(np.diff(d, axis=0)) > acc + 1e-12, axis=1
    )
    assert bad.sum() <= 0.02 * len(d), (bad.sum(), len(d))
    assert np.all(np.abs(d) <= 2 * v * (1 + 1e-9))
    assert not [m.reason for _, m in rig.status if "resynchronised" in m.reason]
