"""The three joint classes (loadopt_ros.joints) and the helpers that compare joint values by them:
classification on the shipped robots and on synthetic limits, real steps, copies within the
limits, and each place that uses them (the tie-break's distance, the alternatives' distinctness,
the IK follower, the path refinement's box, the path replay's checks)."""

import math

import numpy as np
import pytest

from loadopt_ros import joints, robots
from loadopt_ros.joints import JointClass
from loadopt_ros.manifold import TaskManifold
from loadopt_ros.model import RobotModel
from loadopt_ros.path.follower import follow_step
from loadopt_ros.path.refine import neighbour_box, within
from loadopt_ros.search.problem import Problem, real_diff, wrapped_diff
from loadopt_ros.task import LoadTask

B, M, C = JointClass.BOUNDED, JointClass.MULTI_TURN, JointClass.CONTINUOUS
TURN = 2 * np.pi


def _yumi_right():
    info = robots.model_info("yumi_right")
    return RobotModel.from_urdf(str(info.urdf_path), info.tcp_frame, info.base_frame)


def test_classify_by_type_and_range():
    types = ["revolute", "revolute", "revolute", "continuous", "prismatic", "revolute"]
    lo = [-1.0, -np.pi, -4.0, -np.inf, -10.0, -np.inf]
    hi = [1.0, np.pi, 4.0, np.inf, 10.0, np.inf]
    # exactly one turn counts as multi-turn (every angle has a representative), a prismatic joint
    # of any length is bounded, a revolute joint with an infinite limit is continuous
    assert joints.classify(types, lo, hi) == [B, M, M, C, B, C]
    assert joints.classify(["revolute"], [-np.pi + 1e-6], [np.pi]) == [B]


def test_shipped_yumi_joints_4_and_6_are_multi_turn():
    model = _yumi_right()
    classes = dict(zip(model.joint_names, model.joint_classes))
    assert classes["yumi_joint_4_r"] == M and classes["yumi_joint_6_r"] == M
    assert [n for n, c in classes.items() if c == M] == ["yumi_joint_4_r", "yumi_joint_6_r"]
    assert not np.any(model.continuous)
    # the manifold keeps them periodic for the single-pose search, and says which is which
    man = TaskManifold(
        model, LoadTask(position=[0.35, -0.2, 0.2], orientation=[1, 0, 0, 0], wrench=np.zeros(6))
    )
    assert np.array_equal(man.multi_turn, model.multi_turn)
    assert np.array_equal(man.periodic, man.multi_turn) and not man.continuous.any()


def test_steps_wrap_only_continuous_joints():
    a, b = np.array([3.9, 3.9, 0.5]), np.array([-2.3, -2.3, 0.2])
    d = joints.steps(a, b, [False, True, False])
    assert d[0] == pytest.approx(6.2)  # multi-turn / bounded: the real step
    assert d[1] == pytest.approx(6.2 - TURN)  # continuous: wrapped
    assert d[2] == pytest.approx(0.3)
    # any leading shape
    D = joints.steps(np.tile(a, (4, 3, 1)), b, [False, True, False])
    assert D.shape == (4, 3, 3) and np.allclose(D[2, 1], d)


def test_copies_and_nearest_copy_of_a_multi_turn_joint():
    lo, hi, mt = np.array([-4.0, -1.0]), np.array([4.0, 1.0]), np.array([True, False])
    # 1.0: one copy within +-4 (1.0 - 2 pi < -4); 3.5: two (3.5 - 2 pi = -2.78), itself first
    K = joints.copies(np.array([[1.0, 0.2], [3.5, 0.3]]), lo, hi, mt)
    assert np.allclose(K, [[1.0, 0.2], [3.5, 0.3], [3.5 - TURN, 0.3]])
    # a value outside the range is moved in; the bounded joint never moves
    K = joints.copies(np.array([[1.0 + TURN, 0.9]]), lo, hi, mt)
    assert np.allclose(K, [[1.0, 0.9]])
    q = joints.nearest_copy([1.0 - TURN, 0.5], [3.0, 0.0], lo, hi, mt)
    assert np.allclose(q, [1.0, 0.5])
    q = joints.nearest_copy([3.9, 0.5], [-3.0, 0.0], lo, hi, mt)
    assert np.allclose(q, [3.9 - TURN, 0.5])  # -2.38 is 0.62 from -3, 3.9 is 6.9 away
    q = joints.nearest_copy([3.95, 0.5], [-2.2, 0.0], lo, hi, mt)
    assert np.allclose(q, [3.95 - TURN, 0.5])
    assert joints.within_limits([3.9, 5.0], lo, hi, mt)  # only multi-turn joints are checked
    assert not joints.within_limits([4.1, 0.0], lo, hi, mt)


def test_real_diff_never_crosses_a_limit():
    """The tie-break's distance (search.problem.real_diff) against a brute-force minimum over the
    admissible copies; wrapped_diff takes the out-of-range copy."""
    model = _yumi_right()
    man = TaskManifold(
        model, LoadTask(position=[0.35, -0.2, 0.2], orientation=[1, 0, 0, 0], wrench=np.zeros(6))
    )
    j = model.joint_names.index("yumi_joint_6_r")
    rng = np.random.default_rng(3)
    for _ in range(200):
        a = rng.uniform(man.lo, man.hi)
        b = rng.uniform(man.lo, man.hi)
        d = real_diff(man, a, b)
        best = min(
            abs(a[j] + k * TURN - b[j])
            for k in range(-2, 3)
            if man.lo[j] - 1e-9 <= a[j] + k * TURN <= man.hi[j] + 1e-9
        )
        assert abs(d[j]) == pytest.approx(best)
    a, b = np.zeros(model.nq), np.zeros(model.nq)
    # b is 0.1 past a modulo a turn, but b + 2 pi = a + 0.1 lies above the limit
    a[j], b[j] = man.hi[j] - 0.02, man.hi[j] - 0.02 - TURN + 0.1
    assert abs(wrapped_diff(man, b, a)[j]) == pytest.approx(0.1)
    assert abs(real_diff(man, b, a)[j]) == pytest.approx(TURN - 0.1)


def test_follower_takes_the_copy_next_to_the_previous_point_and_sees_the_real_jump():
    model = _yumi_right()
    j = model.joint_names.index("yumi_joint_6_r")
    q_prev = np.array([0.3, -0.9, -1.2, 0.4, 0.2, 0.6, 3.5])
    p, quat = model.tcp_pose(q_prev)
    man = TaskManifold(model, LoadTask(position=p, orientation=quat, wrench=np.zeros(6)))
    st = follow_step(man, q_prev + 0.01, np.full(7, 0.3))
    assert st.reason == "" and abs(st.q[j] - 3.5) < 0.05
    # 3.5 - 2 pi = -2.78 is in range too: from next to it, the follower stays on that copy
    q_far = q_prev.copy()
    q_far[j] = 3.5 - TURN + 0.01
    st = follow_step(man, q_far, np.full(7, 0.3))
    assert st.reason == "" and abs(st.q[j] - (3.5 - TURN)) < 0.05
    # from just below the upper limit towards poses whose joint 6 lies above it (modulo a turn
    # the next point is near): the answer is a real position within the limits and either a
    # real step within max_step or a "jump", never a copy outside the range
    q_top = q_prev.copy()
    q_top[j] = man.hi[j] - 0.01
    seen = set()
    for over in (0.05, 0.2, 0.4, 0.8):
        q_over = q_prev.copy()
        q_over[j] = man.hi[j] + over
        p2, quat2 = model.tcp_pose(q_over)
        man2 = TaskManifold(model, LoadTask(position=p2, orientation=quat2, wrench=np.zeros(6)))
        st = follow_step(man2, q_top, np.full(7, 0.3))
        seen.add(st.reason)
        if st.reason == "":
            assert joints.within_limits(st.q, man2.lo, man2.hi, man2.multi_turn)
            assert np.all(np.abs(st.q - q_top) <= 0.3)
        free = follow_step(man2, q_top, np.full(7, 0.3), check_jump=False)
        assert free.q is None or joints.within_limits(free.q, man2.lo, man2.hi, man2.multi_turn)
    assert "jump" in seen


def test_refinement_box_and_check_use_real_steps():
    cont = np.array([False, True])
    q = np.array([3.9, 3.0])
    nb = [np.array([3.8, -3.0])]
    lo, hi = neighbour_box(q, nb, np.array([0.3, 0.3]), cont)
    assert lo[0] == pytest.approx(3.5) and hi[0] == pytest.approx(4.1)  # around the real 3.8
    assert lo[1] == pytest.approx(-3.0 + TURN - 0.3)  # continuous: in q's representation
    assert within(q, nb, np.array([0.3, 0.5]), cont)
    assert not within(np.array([3.9 - TURN, 3.0]), nb, np.array([0.3, 0.5]), cont)


def test_alternatives_and_tiebreak_use_real_values():
    """tiebreak.choose: two equal candidates a turn apart on joint 6, the start near the upper
    limit: the nearer *real* one wins (wrapped, both are at the same distance)."""
    from loadopt_ros.search.tiebreak import Candidates, alternatives, choose

    model = _yumi_right()
    j = model.joint_names.index("yumi_joint_6_r")
    q = np.array([0.3, -0.9, -1.2, 0.4, 0.2, 0.6, 1.0])
    p, quat = model.tcp_pose(q)
    task = LoadTask(position=p, orientation=quat, wrench=[0, 0, -5, 0, 0, 0], collision=False)
    prob = Problem(model, task, math.inf)
    a, b = q.copy(), q.copy()
    b[j] = 1.0 - TURN
    start = q.copy()
    start[j] = -3.9
    cands = Candidates()
    c = prob.evaluate(a)[0]
    cands.add(a, c, True)
    cands.add(b, c, True)
    assert choose(prob, cands, a, c, start)[j] == pytest.approx(1.0 - TURN)
    # the alternatives: b is a turn away from the answer a, a distinct position (output form:
    # the copy nearest the answer, which is a itself, so it is the same: no alternative)
    alts = alternatives(prob, cands, a, 3)
    assert all(np.linalg.norm(alt.q - a) > 0.1 for alt in alts)
