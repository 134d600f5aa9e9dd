"""Batched IK (TaskManifold.project_many / error_jacobian_many), its vectorised log3 / Jlog3, and
the
periodic handling of full-turn revolute joints in search.solve.

Every expected value is computed here independently of the code under test: TCP pose and Jacobian
by pinocchio (a fresh pinocchio Data), rotation errors by ``pinocchio.log3`` / ``pinocchio.Jlog3``,
derivatives by central finite differences, joint limits from the pinocchio model, loads from
``pinocchio.computeGeneralizedGravity`` + J^T w.

What project_many is held to (read from task.py): it runs the same damped least-squares iteration
as ``project`` but batched, so where no joint limit becomes active the two are the same arithmetic
up to LAPACK rounding (Cholesky vs LU) and must agree to 1e-9. From arbitrary seeds they may
legitimately end at different points of a redundant arm's manifold (their joint-limit active-set
handling is not step-for-step identical), so there the claim tested is: every result is inside the
joint box, its reported error and Jacobian are pinocchio's at the returned q, and its success flag
is exactly "held rows within 1e-6 and inside the box".
"""

import numpy as np
import pinocchio as pin
import pytest

from loadopt_ros import search
from loadopt_ros.result import Status
from loadopt_ros.manifold import POSE_TOL, TaskManifold
from loadopt_ros.task import LoadTask

from solver_common import rrc, shipped

TWO_PI = 2.0 * np.pi
MASKS = {"fixed": [1, 1, 1, 1, 1, 1], "free_rz": [1, 1, 1, 1, 1, 0]}
_MODELS = {}


def model_of(name):
    if name not in _MODELS:
        _MODELS[name] = rrc() if name == "rrc" else shipped(name)
    return _MODELS[name]


# ---------------------------------------------------------------------------------------------
# independent references (pinocchio only)


def pin_kinematics(model, q):
    """(p, R, J) of the TCP in base axes from pinocchio directly (own Data; J LOCAL_WORLD_ALIGNED
    rotated into base axes)."""
    pm = model.pin_model
    pd = pm.createData()
    qp = model.to_pinocchio(q)
    pin.framesForwardKinematics(pm, pd, qp)
    J = pin.computeFrameJacobian(pm, pd, qp, model.tcp_id, pin.LOCAL_WORLD_ALIGNED)
    oMb = pd.oMf[pm.getFrameId(model.base_frame)] if model.base_frame else pin.SE3.Identity()
    bMf = oMb.actInv(pd.oMf[model.tcp_id])
    Rb = oMb.rotation
    return bMf.translation.copy(), bMf.rotation.copy(), np.vstack((Rb.T @ J[:3], Rb.T @ J[3:]))


def pin_error(model, q, p_t, R_t):
    p, R, _ = pin_kinematics(model, q)
    return np.concatenate((p - p_t, pin.log3(R @ R_t.T)))


def pin_limits(model):
    pm = model.pin_model
    idx = [pm.joints[j].idx_q for j in range(1, pm.njoints)]
    return pm.lowerPositionLimit[idx].copy(), pm.upperPositionLimit[idx].copy()


def pin_rms_cost(model, q, wrench):
    pm = model.pin_model
    G = pin.computeGeneralizedGravity(pm, pm.createData(), model.to_pinocchio(q))
    tau = G + pin_kinematics(model, q)[2].T @ np.asarray(wrench, dtype=float)
    return float(np.sqrt(tau @ tau))


def pose_task(model, q, **kw):
    """A task holding the TCP pose of q (pose from pinocchio), and that pose (p, R). Its time
    budget is 60 s unless given: the searches here end on their own well within 1 s, and the
    default 1 s was reached on a machine running three test suites, so that an answer depended
    on the machine's load."""
    p, R, _ = pin_kinematics(model, q)
    quat = pin.Quaternion(R).coeffs()  # x y z w
    kw.setdefault("wrench", np.zeros(6))
    kw.setdefault("time_budget", 60.0)
    return LoadTask(position=p, orientation=np.array(quat), **kw), p, R


def rotated_task(model, q, angle, axis, **kw):
    """A task whose rotation error at q is exp3(angle * axis): R* = exp3(angle axis)^T R(q)."""
    p, R, _ = pin_kinematics(model, q)
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    R_t = pin.exp3(angle * axis).T @ R
    quat = pin.Quaternion(R_t).coeffs()
    kw.setdefault("wrench", np.zeros(6))
    return LoadTask(position=p + 0.01, orientation=np.array(quat), **kw), p + 0.01, R_t


def inner_q(model, rng, margin):
    lo, hi = pin_limits(model)
    margin = np.minimum(margin, 0.25 * (hi - lo))  # short prismatic ranges
    lo, hi = (
        np.where(np.isfinite(lo), lo + margin, -np.pi),
        np.where(np.isfinite(hi), hi - margin, np.pi),
    )
    return rng.uniform(lo, hi)


# ---------------------------------------------------------------------------------------------
# 1. batched vs single-seed IK

# starts well inside the limits (the UR5e one has joints beyond +-pi: nothing may wrap them)
TARGETS = {
    "yumi_right": np.array([0.4, -0.9, 0.6, -0.5, 1.2, 0.5, -0.7]),
    "ur5e_track": np.array([0.9, 4.0, -1.3, 1.6, -4.4, 1.1, -2.6]),
}


@pytest.mark.parametrize("mask", sorted(MASKS))
@pytest.mark.parametrize("name", sorted(TARGETS))
def test_project_many_equals_project_when_no_limit_is_reached(name, mask):
    """Seeds near the manifold, far from every limit: the batched iteration is the single-seed
    one."""
    model = model_of(name)
    q_t = TARGETS[name]
    task, p_t, R_t = pose_task(model, q_t, fixed_axes=MASKS[mask])
    man = TaskManifold(model, task)
    lo, hi = pin_limits(model)
    assert np.all(q_t - lo > 0.5) and np.all(hi - q_t > 0.5)
    rng = np.random.default_rng(11)
    seeds = q_t + rng.normal(scale=0.08, size=(12, model.nq))
    batch = man.project_many(seeds)
    single = [man.project(s) for s in seeds]
    assert len(batch) == len(seeds)
    fixed = np.asarray(MASKS[mask], dtype=bool)
    for s, (qb, eb, Jb, okb), (qs, _, _, oks) in zip(seeds, batch, single):
        assert okb and oks
        assert np.abs(qb - qs).max() <= 1e-9, (s, qb, qs)
        # premise of the claim: the iterates stayed well away from the box
        assert np.all(qb - lo > 0.3) and np.all(hi - qb > 0.3)
        e = pin_error(model, qb, p_t, R_t)
        assert np.abs(e[fixed]).max() <= POSE_TOL
        assert np.allclose(eb, e, rtol=0, atol=1e-9)
        assert np.allclose(Jb, pin_kinematics(model, qb)[2], rtol=0, atol=1e-12)


@pytest.mark.parametrize("mask", sorted(MASKS))
@pytest.mark.parametrize("name", sorted(TARGETS))
def test_project_many_random_seeds_are_in_the_box_and_flagged_honestly(name, mask):
    """Uniform seeds over the whole box (joint limits are reached): every batched result, and every
    single-seed one, is inside the box, reports pinocchio's error and Jacobian at its q, and is
    flagged ok exactly when its held rows are within POSE_TOL. Results stay in seed order (a seed
    already on the manifold comes back unchanged at its index)."""
    model = model_of(name)
    task, p_t, R_t = pose_task(model, TARGETS[name], fixed_axes=MASKS[mask])
    task.collision = False  # the pose flag alone here (collision: test/test_collision*.py)
    man = TaskManifold(model, task)
    lo, hi = pin_limits(model)
    lo, hi = lo + task.zeta1, hi - task.zeta1
    rng = np.random.default_rng(5)
    seeds = rng.uniform(lo, hi, size=(32, model.nq))
    seeds[7] = TARGETS[name]
    fixed = np.asarray(MASKS[mask], dtype=bool)
    batch = man.project_many(seeds)
    assert len(batch) == len(seeds)
    assert np.array_equal(batch[7][0], seeds[7]) and batch[7][3]
    counts = []
    for results in (batch, [man.project(s) for s in seeds]):
        for q, e, J, ok in results:
            assert np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12), q
            e_ref = pin_error(model, q, p_t, R_t)
            assert np.allclose(e, e_ref, rtol=0, atol=1e-9)
            assert np.allclose(J, pin_kinematics(model, q)[2], rtol=0, atol=1e-12)
            assert ok == bool(np.abs(e_ref[fixed]).max() <= POSE_TOL), (q, e_ref)
        counts.append(sum(r[3] for r in results))
    assert min(counts) >= 8, counts  # both find plenty of solutions


@pytest.mark.parametrize("mask", sorted(MASKS))
@pytest.mark.parametrize("name", sorted(TARGETS))
def test_project_many_equals_project_from_arbitrary_seeds(name, mask):
    """Uniform seeds over the whole box, where the joint-limit active set matters: the batched
    iteration is the single-seed one (same flags, same q), so the search's start projection and its
    batched seeding agree. (They differed before project re-solved as often as project_many.)"""
    model = model_of(name)
    task, _, _ = pose_task(model, TARGETS[name], fixed_axes=MASKS[mask])
    man = TaskManifold(model, task)
    lo, hi = pin_limits(model)
    rng = np.random.default_rng(17)
    seeds = rng.uniform(lo, hi, size=(48, model.nq))
    for s, (qb, _, _, okb) in zip(seeds, man.project_many(seeds)):
        qs, _, _, oks = man.project(s)
        assert okb == oks, s
        assert np.abs(qb - qs).max() <= 1e-9, (s, qb, qs)


# ---------------------------------------------------------------------------------------------
# 2. the vectorised log3 / Jlog3 and the batched Jacobian

# rotation-error angles, including both sides of the implementation's branch switches (small
# angle below 1e-4, pinocchio's own log3 / Jlog3 above pi - 1e-3) and rotations very close to pi
ANGLES = [
    0.0,
    1e-9,
    1e-6,
    1e-4 * (1 - 1e-6),
    1e-4 * (1 + 1e-6),
    1e-2,
    0.7,
    2.0,
    3.0,
    np.pi - 1e-3 * (1 + 1e-6),
    np.pi - 1e-3 * (1 - 1e-6),
    np.pi - 1e-5,
    np.pi - 1e-8,
]
ROBOTS = ["yumi_right", "ur5e_track", "rrc"]  # rrc: continuous joint and a rotated, offset base


@pytest.mark.parametrize("name", ROBOTS)
def test_batched_log3_and_jlog3_match_pinocchio_per_sample(name):
    model = model_of(name)
    rng = np.random.default_rng(2)
    for angle in ANGLES:
        axis = rng.normal(size=3)
        q0 = inner_q(model, rng, 0.2)
        task, p_t, R_t = rotated_task(model, q0, angle, axis, fixed_axes=[1, 1, 1, 1, 1, 1])
        man = TaskManifold(model, task)
        # the controlled row first, then generic rows: every branch in the same batch
        Q = np.vstack([q0] + [inner_q(model, rng, 0.2) for _ in range(7)])
        E, JE, J = man.error_jacobian_many(Q)
        assert E.shape == (8, 6) and JE.shape == J.shape == (8, 6, model.nq)
        for i, q in enumerate(Q):
            p, R, J_ref = pin_kinematics(model, q)
            Re = R @ R_t.T
            r = pin.log3(Re)
            if i == 0:
                assert abs(np.linalg.norm(r) - angle) <= 1e-9  # the construction gave that angle
            assert np.allclose(E[i, :3], p - p_t, rtol=0, atol=1e-12)
            assert np.allclose(E[i, 3:], r, rtol=0, atol=1e-9), (angle, i, E[i, 3:], r)
            assert np.allclose(J[i], J_ref, rtol=0, atol=1e-12)
            assert np.allclose(JE[i, :3], J_ref[:3], rtol=0, atol=1e-12)
            JE_rot = pin.Jlog3(Re) @ Re.T @ J_ref[3:]
            assert np.allclose(JE[i, 3:], JE_rot, rtol=0, atol=1e-9), (angle, i)


@pytest.mark.parametrize("name", ROBOTS)
def test_batched_jacobian_matches_finite_differences(name):
    model = model_of(name)
    rng = np.random.default_rng(3)
    # h = 1e-4: pinocchio.log3 itself is noisy at ~1e-11 a few mrad below pi, which a smaller step
    # amplifies (measured); every row is checked to be far enough below pi that no step crosses it
    h = 1e-4
    for angle in (0.0, 0.3, 2.5, np.pi - 2e-3, np.pi - 5e-4):
        axis = rng.normal(size=3)
        q0 = inner_q(model, rng, 0.2)
        task, p_t, R_t = rotated_task(model, q0, angle, axis)
        man = TaskManifold(model, task)
        Q = np.vstack([q0] + [inner_q(model, rng, 0.2) for _ in range(3)])
        _, JE, _ = man.error_jacobian_many(Q)
        for i, q in enumerate(Q):
            assert (
                np.pi - np.linalg.norm(pin_error(model, q, p_t, R_t)[3:]) > 4 * h
            )  # no step crosses pi
            fd = np.empty((6, model.nq))
            for k in range(model.nq):
                dq = np.zeros(model.nq)
                dq[k] = h
                fd[:, k] = (
                    pin_error(model, q + dq, p_t, R_t) - pin_error(model, q - dq, p_t, R_t)
                ) / (2 * h)
            assert np.allclose(JE[i], fd, rtol=0, atol=1e-6), (angle, i, np.abs(JE[i] - fd).max())


# ---------------------------------------------------------------------------------------------
# 3. periodic joints (full-turn revolute ranges)


@pytest.mark.parametrize("name", ["ur5e_track", "yumi_right"])
def test_periodic_joints_are_the_full_turn_revolute_ones(name):
    model = model_of(name)
    task, _, _ = pose_task(model, TARGETS[name])
    lo, hi = pin_limits(model)
    revolute = np.array(
        [
            model.pin_model.joints[j].shortname()
            in ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
            for j in range(1, model.pin_model.njoints)
        ]
    )
    expected = revolute & ((hi - task.zeta1) - (lo + task.zeta1) >= TWO_PI)
    assert np.array_equal(TaskManifold(model, task).periodic, expected)
    if name == "ur5e_track":
        assert list(expected) == [False] + [True] * 6


UR5E_START = np.array([0.8, -1.0, -1.6, 1.4, -1.2, -1.5, 0.7])
UR5E_WRENCH = [0, 0, -20, 0, 0, 0]


def check_result(model, task, p_t, R_t, res):
    """Admissible (limits with zeta1 margin, pose by pinocchio FK) and the cost pinocchio gives."""
    assert res.status == Status.SUCCESS, res.message
    lo, hi = pin_limits(model)
    lo, hi = lo + task.zeta1, hi - task.zeta1
    fixed = np.asarray(task.fixed_axes, dtype=bool)
    for q in (res.q, res.q_worst):
        assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9), q
        assert np.abs(pin_error(model, q, p_t, R_t)[fixed]).max() <= 1e-6
    assert res.cost == pytest.approx(pin_rms_cost(model, res.q, task.wrench), rel=1e-9, abs=1e-12)
    return lo, hi


def assert_nearest_copy(q, start, periodic, lo, hi):
    """On every periodic joint, q[i] is the copy q[i] + 2 pi m inside [lo, hi] nearest start[i]."""
    for i in np.flatnonzero(periodic):
        copies = q[i] + TWO_PI * np.arange(-3, 4)
        copies = copies[(copies >= lo[i] - 1e-9) & (copies <= hi[i] + 1e-9)]
        assert abs(q[i] - start[i]) <= np.min(np.abs(copies - start[i])) + 1e-9, (
            i,
            q[i],
            start[i],
            copies,
        )


@pytest.mark.parametrize(
    "mask,joint", [("fixed", 1), ("fixed", 2), ("fixed", 4), ("fixed", 5), ("free_rz", 3)]
)
def test_shifted_start_gives_the_same_answer_moved_to_the_copy_nearest_the_start(mask, joint):
    model = model_of("ur5e_track")
    q0 = UR5E_START.copy()
    task, p_t, R_t = pose_task(model, q0, fixed_axes=MASKS[mask], wrench=UR5E_WRENCH, q_init=q0)
    q1 = q0.copy()
    q1[joint] += TWO_PI if q0[joint] < 0 else -TWO_PI
    lo, hi = pin_limits(model)
    assert lo[joint] + task.zeta1 < q1[joint] < hi[joint] - task.zeta1
    # both starts hold the pose exactly, so the projected start is the start itself
    assert np.abs(pin_error(model, q1, p_t, R_t)).max() <= 1e-12
    task1, _, _ = pose_task(model, q0, fixed_axes=MASKS[mask], wrench=UR5E_WRENCH, q_init=q1)
    a = search.solve(model, task)
    b = search.solve(model, task1)
    lo, hi = check_result(model, task, p_t, R_t, a)
    check_result(model, task1, p_t, R_t, b)
    assert b.cost == pytest.approx(a.cost, rel=1e-9, abs=1e-12)
    periodic = TaskManifold(model, task).periodic
    tol = (
        1e-6 if mask == "fixed" else 1e-5
    )  # free rz: an equal-cost optimum is only reached to ~1e-7
    d = b.q - a.q
    assert np.all(np.abs(d[~periodic]) <= tol), d
    turns = np.round(d / TWO_PI)
    assert np.all(np.abs(d - TWO_PI * turns)[periodic] <= tol), d
    assert_nearest_copy(a.q, q0, periodic, lo, hi)
    assert_nearest_copy(b.q, q1, periodic, lo, hi)
    if mask == "fixed":
        assert (
            turns[joint] != 0
        )  # the inputs were chosen so that the shift changes the answer's copy


def test_periodic_solve_is_deterministic():
    model = model_of("ur5e_track")
    q1 = UR5E_START.copy()
    q1[1] += TWO_PI
    task, p_t, R_t = pose_task(model, UR5E_START, wrench=UR5E_WRENCH, q_init=q1)
    a = search.solve(model, task)
    b = search.solve(model, task)
    check_result(model, task, p_t, R_t, a)
    assert np.array_equal(a.q, b.q) and a.cost == b.cost
    assert np.array_equal(a.q_worst, b.q_worst) and a.worst_cost == b.worst_cost
