"""Paths with joints of more than one turn (YuMi joints 4 and 6, +-290 deg and +-229 deg): the
graph, the refinement and the report use the real joint values within the limits (docs/path.md,
"Joints of more than one turn"). Checked independently: the steps are recomputed here from the
returned joint path by a plain difference (yumi_right has no continuous joint) and the limits are
the URDF's."""

import numpy as np
import pinocchio as pin
import pytest

from loadopt_ros import robots
from loadopt_ros.model import RobotModel
from loadopt_ros.path import PathStatus, path_task, Waypoint, solve_path
from loadopt_ros.path.graph import LayeredGraph
from loadopt_ros.path.turns import MAX_COMBINATIONS, real_candidates
from loadopt_ros.search.problem import Problem

TURN = 2 * np.pi


@pytest.fixture(scope="module")
def yumi():
    info = robots.model_info("yumi_right")
    return RobotModel.from_urdf(str(info.urdf_path), info.tcp_frame, info.base_frame)


def _turned(R, angle):
    """Quaternion (x y z w) of R followed by a rotation of ``angle`` rad about base z."""
    return np.array(pin.Quaternion(pin.exp3(np.array([0, 0, angle])) @ R).coeffs())


def _grid_with_turning_tool():
    """30 holes on a 5 x 6 grid (2 cm pitch, serpentine), the tool pointing down and turned
    0.2 rad further about the vertical at each hole (full pose held): a screw pattern whose
    tool angle sweeps 5.8 rad, so joint 6 has to run along its +-229 deg range."""
    down = np.diag([1.0, -1.0, -1.0])
    wps = []
    for i in range(5):
        for j in range(6) if i % 2 == 0 else range(5, -1, -1):
            pos = np.array([0.33 + 0.02 * i, -0.17 - 0.02 * j, 0.2])
            wps.append(Waypoint(position=pos, orientation=_turned(down, 0.2 * len(wps))))
    return path_task(wps, wrench=[0, 0, -10.0, 0, 0, 0], max_joint_step=[0.3], collision=False)


def _real_steps(Q):
    return np.abs(np.diff(np.asarray(Q), axis=0))


def test_a_grid_whose_tool_turns_needs_no_unwind_and_no_step_is_over_the_limit(yumi):
    """On main this came back SUCCESS with a 6.06 rad step of yumi_joint_6_r between holes 29
    and 30 (the graph took the joint modulo a turn); now every real step is within 0.3 rad."""
    pt = _grid_with_turning_tool()
    res = solve_path(yumi, pt)
    assert res.status == PathStatus.SUCCESS, res.message
    assert res.complete and res.q.shape == (30, 7)
    steps = _real_steps(res.q)
    assert steps.max() <= 0.3 * (1 + 1e-9), steps.max(axis=0)
    assert res.step.size == pytest.approx(steps.max())
    assert np.all(res.q >= yumi.lower + pt.template.zeta1 - 1e-9)
    assert np.all(res.q <= yumi.upper - pt.template.zeta1 + 1e-9)
    j6 = yumi.joint_names.index("yumi_joint_6_r")
    assert np.ptp(res.q[:, j6]) > 4.0  # joint 6 really runs along its range
    # each waypoint holds its pose (independent FK) at the reported configuration
    for wp, q in zip(pt.waypoints, res.q):
        p, _ = yumi.tcp_pose(q)
        assert np.allclose(p, wp.position, atol=1e-6)


def _turning_in_place(yumi, j6_start, dth, n):
    """n waypoints at the TCP pose of a start whose joint 6 is ``j6_start``, the tool turned by
    ``dth`` rad per waypoint about its own z axis; the path must start at that configuration."""
    q0 = np.array([0.3, -0.9, -1.2, 0.4, 0.2, 0.6, j6_start])
    p, quat = yumi.tcp_pose(q0)
    R0 = pin.Quaternion(quat[3], *quat[:3]).toRotationMatrix()
    wps = [
        Waypoint(
            position=p,
            orientation=np.array(
                pin.Quaternion(R0 @ pin.exp3(np.array([0, 0, dth * k]))).coeffs()
            ),
        )
        for k in range(n)
    ]
    return path_task(
        wps,
        wrench=[0, 0, -5.0, 0, 0, 0],
        max_joint_step=[0.6],
        collision=False,
        q_start=q0,
        connect_start=True,
    )


def test_a_path_that_must_unwind_is_no_connection_naming_the_joint_and_waypoints(yumi):
    """From joint 6 at -3.6 rad the tool turns 0.3 rad per waypoint the way that drives joint 6
    below its -3.997 rad limit: the path cannot continue without unwinding the joint (before,
    the message named a 1.51 rad "smallest step" of joint 6, not the unwind)."""
    res = solve_path(yumi, _turning_in_place(yumi, -3.6, -0.3, 8))
    assert res.status == PathStatus.NO_CONNECTION
    assert "unwind joint 7 (yumi_joint_6_r) by a turn" in res.message
    assert "between waypoints 6 and 7" in res.message
    assert res.q is None and not res.success


def test_the_same_turn_the_other_way_is_a_success(yumi):
    """Turning the other way joint 6 runs away from its limit: SUCCESS, real steps <= 0.6."""
    pt = _turning_in_place(yumi, -3.6, 0.3, 8)
    res = solve_path(yumi, pt)
    assert res.status == PathStatus.SUCCESS, res.message
    steps = _real_steps(np.vstack([pt.q_start, res.q]))
    assert steps.max() <= 0.6 * (1 + 1e-9)


def test_graph_compares_multi_turn_joints_by_their_real_values():
    # one multi-turn joint, limits +-4: 3.9 and -2.3 (= 3.98 modulo a turn) are 6.2 rad apart
    g = LayeredGraph([0.3], [False], "sum", multi_turn=[True])
    assert g.add(np.array([[3.9]]), np.array([1.0])) is None
    gap = g.add(np.array([[-2.3]]), np.array([1.0]))
    assert gap is not None and gap.unwind and gap.joint == 0
    assert gap.size == pytest.approx(6.2) and gap.modular == pytest.approx(TURN - 6.2)
    # with both copies of the second candidate, the graph takes the near one
    g = LayeredGraph([0.3], [False], "sum", multi_turn=[True])
    g.add(np.array([[3.7]]), np.array([1.0]))
    assert g.add(np.array([[-2.5], [-2.5 + TURN]]), np.array([1.0, 1.0])) is None
    assert g.path() == [0, 1]
    # a plain gap (not a turn away) is not an unwind
    g = LayeredGraph([0.3], [False], "sum", multi_turn=[True])
    g.add(np.array([[0.0]]), np.array([1.0]))
    assert not g.add(np.array([[1.0]]), np.array([1.0])).unwind


def test_candidates_get_the_copies_an_edge_can_reach(yumi):
    j = yumi.joint_names.index("yumi_joint_6_r")
    q = np.array([0.3, -0.9, -1.2, 0.4, 0.2, 0.6, 1.0])
    p, quat = yumi.tcp_pose(q)
    pt = path_task([Waypoint(position=p, orientation=quat)], wrench=np.zeros(6), collision=False)
    man = Problem(yumi, pt.tasks[0], np.inf).man
    qa = q.copy()
    qa[j] = 1.0 + TURN  # as the search may hold it: modulo a turn, outside the range
    # first layer: joint 4 at 0.2 and joint 6 at 1.0 have one copy each within the limits
    Q, C = real_candidates(man, qa[None], np.array([2.0]))
    assert np.allclose(Q, [q]) and np.allclose(C, [2.0])
    qb = q.copy()
    qb[j] = 3.5  # joint 6 at 3.5 has two: 3.5 and 3.5 - 2 pi
    Q, C = real_candidates(man, qb[None], np.array([2.0]))
    assert sorted(np.round(Q[:, j], 6)) == sorted(np.round([3.5, 3.5 - TURN], 6))
    assert np.allclose(np.delete(Q, j, axis=1), np.delete(qb, j)) and np.allclose(C, 2.0)
    # later layers: the copy nearest each predecessor joined to it modulo a turn, once; a far
    # predecessor (joint 1 moved by 1 rad) adds nothing
    step = np.full(7, 0.3)
    other = np.where(np.arange(7) == j, 3.5 - TURN + 0.1, qb)
    far = np.where(np.arange(7) == 0, qb[0] + 1.0, other)
    prev = np.array([qb, qb, other, far])
    Q, _ = real_candidates(man, (qb + 0.01)[None], np.array([1.0]), prev, None, step)
    assert sorted(np.round(Q[:, j], 6)) == sorted(np.round([3.51, 3.51 - TURN], 6))
    Q, _ = real_candidates(man, (qb + 0.01)[None], np.array([1.0]), prev[[0, 1, 3]], None, step)
    assert np.allclose(Q, [qb + 0.01])


def test_many_multi_turn_joints_keep_the_first_layer_bounded():
    """A UR arm's six +-360 deg joints at 1 rad (each has 2 copies, 2^6 combinations): only the
    copy nearest the reference; two joints (4 combinations): all of them."""
    from types import SimpleNamespace

    lo, hi = np.full(6, -TURN + 0.05), np.full(6, TURN - 0.05)

    def man(mt):
        return SimpleNamespace(lo=lo, hi=hi, multi_turn=mt, continuous=np.zeros(6, bool))

    Q, _ = real_candidates(man(np.ones(6, bool)), np.ones((1, 6)), np.ones(1), ref=np.zeros(6))
    assert len(Q) == 1 and np.allclose(Q, 1.0) and 2**6 > MAX_COMBINATIONS
    two = np.array([True, True, False, False, False, False])
    Q, _ = real_candidates(man(two), np.ones((1, 6)), np.ones(1), ref=np.zeros(6))
    assert len(Q) == 4 and len({tuple(r) for r in np.round(Q, 9)}) == 4
    assert np.all(Q >= lo) and np.all(Q <= hi) and np.allclose(Q[:, 2:], 1.0)


def test_later_layer_is_the_per_row_rule():
    """turns._later_layer (all rows at once) against the rule written out per row: for each row
    of Q, among the predecessors it joins (every joint within max_step by the periodic step; none:
    its nearest one by the largest step), the first predecessor of each distinct vector of nearest
    turns, in the predecessors' order; the row's multi-turn joints moved by those turns."""
    import types

    from loadopt_ros import joints
    from loadopt_ros.path import turns

    rng = np.random.default_rng(1)
    for _ in range(100):
        n = 7
        mt = rng.random(n) < 0.4
        cont = ~mt & (rng.random(n) < 0.2)
        lo = np.where(mt, -2 * np.pi - rng.random(n), -2.5)
        hi = np.where(mt, 2 * np.pi + rng.random(n), 2.5)
        man = types.SimpleNamespace(
            multi_turn=mt, continuous=cont, periodic=mt | cont, lo=lo, hi=hi
        )
        k, kp = int(rng.integers(1, 25)), int(rng.integers(1, 25))
        Q, P = rng.uniform(lo, hi, (k, n)), rng.uniform(lo, hi, (kp, n))
        near = Q[rng.integers(0, k, kp // 2)] + rng.normal(scale=0.05, size=(kp // 2, n))
        P[: kp // 2] = near + 2 * np.pi * rng.integers(-1, 2, (kp // 2, n)) * mt
        max_step = np.full(n, rng.uniform(0.05, 3.0))
        got = turns._later_layer(man, Q.copy(), P, max_step)
        assert len(got) == k
        for q, rows in zip(Q, got):
            D = np.abs(joints.steps(q[None], P, mt | cont))
            ok = np.flatnonzero(np.all(D <= max_step * (1 + 1e-9), axis=1))
            if not ok.size:
                ok = [int(np.argmin(D.max(axis=1)))]
            want, seen = [], set()
            for j in ok:
                t = np.zeros(n)
                for i in np.flatnonzero(mt):
                    k_lo = np.ceil((lo[i] - q[i]) / (2 * np.pi) - 1e-12)
                    k_hi = np.floor((hi[i] - q[i]) / (2 * np.pi) + 1e-12)
                    t[i] = np.clip(np.round((P[j, i] - q[i]) / (2 * np.pi)), k_lo, k_hi)
                if tuple(t) not in seen:
                    seen.add(tuple(t))
                    want.append(q + 2 * np.pi * t * mt)
            np.testing.assert_allclose(rows, np.array(want), rtol=0, atol=1e-12)
