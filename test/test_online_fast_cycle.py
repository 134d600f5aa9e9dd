"""The follow cycle's cheaper paths against what they replace, computed independently: the null
direction of full-rank held rows by one LU solve against numpy's SVD, the 1-D load step in
scalars against a dense solve, the first-order re-projection against the full re-projection
(pinocchio's kinematics at the moved configurations), and a session's commands the same with and
without them (1e-12) with the cheap paths taken in most cycles (yumi_right as shipped)."""

from typing import Tuple

import numpy as np
import pytest

from loadopt_ros.online import CycleInputs, PoseInput, WrenchInput
from loadopt_ros.online import follower as follower_module
from loadopt_ros.online.descent import COS_MIN, lm_step, null_direction
from loadopt_ros.model import RobotModel
from test_online_distance_bound import Q0, _session, yumi_with_srdf


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return yumi_with_srdf()


def test_null_direction_is_the_svd_null_vector() -> None:
    """The LU direction equals numpy's SVD null vector (up to sign, 1e-12) and its lower bound
    lies below numpy's sigma_min (and within a factor 20 of it on random rows)."""
    rng = np.random.default_rng(3)
    rhs = np.hstack((np.zeros((6, 1)), np.eye(6)))
    kept = rhs.copy()
    taken = 0
    for _ in range(300):
        Jf = rng.normal(size=(6, 7))
        _, s, Vt = np.linalg.svd(Jf)
        v = Vt[-1]
        out = null_direction(Jf, rhs)
        if abs(v[6]) < COS_MIN:
            assert out is None
            continue
        assert out is not None
        taken += 1
        t, lower = out
        assert abs(np.linalg.norm(t) - 1.0) <= 1e-14 and t[6] > 0.0
        assert float(np.abs(t - np.sign(v[6]) * v).max()) <= 1e-12
        assert lower <= s[-1] * (1.0 + 1e-12) and lower >= s[-1] / 20.0
    assert taken >= 100
    assert np.array_equal(rhs, kept)  # the right-hand sides are not changed
    Jf = rng.normal(size=(6, 7))
    Jf[:, 6] = Jf[:, :6] @ rng.normal(size=6)  # first six columns span: t[6] != 0 still
    Jf[:, 5] = Jf[:, 4]  # B singular
    assert null_direction(Jf, rhs) is None


def test_one_dimensional_lm_step_is_the_dense_solve() -> None:
    rng = np.random.default_rng(5)
    for _ in range(200):
        r, R = rng.normal(size=7), rng.normal(size=(7, 7))
        N = rng.normal(size=(7, 1))
        N /= np.linalg.norm(N)
        damping = float(rng.uniform(0.0, 1.0))
        B = R @ N
        H = B.T @ B
        mu = damping * float(H.trace()) + 1e-12
        want = -np.linalg.solve(H + mu * np.eye(1), B.T @ r)
        got = lm_step(r, R, N, damping)
        assert got.shape == (1,)
        assert abs(got[0] - want[0]) <= 1e-12 * max(1.0, abs(want[0]))


def _prepared(model: RobotModel, q: np.ndarray, rng: np.random.Generator) -> Tuple:
    """A follower that ran a step at q (its model at q is set) and a small pose correction."""
    s = _session(model, q)
    f = s.follower
    p, quat = model.tcp_pose(q + 1e-8 * rng.normal(size=7))  # the target slightly off
    f.set_target(p, quat)
    f.step(q, np.zeros(6))
    return f, q


def test_linear_reprojection_matches_the_full_one(model: RobotModel) -> None:
    """q2 and the error there from the kinematics at q to first order equal the full
    re-projection's (pinocchio at q + dq_t and at q2) within 1e-12, for moves up to
    LINEAR_STEP; larger moves are refused."""
    rng = np.random.default_rng(11)
    lo, hi = np.maximum(model.lower, -np.pi), np.minimum(model.upper, np.pi)
    taken = 0
    for _ in range(60):
        q = lo + 0.1 * (hi - lo) + 0.8 * rng.random(7) * (hi - lo)
        f, q = _prepared(model, q, rng)
        f_fixed = f.man.fixed
        dq_t = rng.normal(size=7)
        dq_t *= 10.0 ** rng.uniform(-12, -7.4) / np.abs(dq_t).max()
        lin = f._linear_reprojection(q, dq_t, f_fixed)
        if lin is None:
            continue
        taken += 1
        q_full, e_full = f._reprojected(q, q + dq_t, f_fixed, final_jacobian=False)
        assert float(np.abs(lin[0] - q_full).max()) <= 1e-12
        assert float(np.abs(lin[1] - e_full).max()) <= 1e-12
        assert float(np.abs(lin[0] - q).max()) > 0.0
    assert taken >= 50
    q = Q0.copy()
    f, q = _prepared(model, q, rng)
    assert f._linear_reprojection(q, np.full(7, 2e-7), f.man.fixed) is None


def _hold(model: RobotModel, fast: bool, cycles: int, monkeypatch: pytest.MonkeyPatch) -> tuple:
    """Commands of a session holding its start pose on an ideal robot with a force ramp, then
    a short line; ``fast`` False: the LU direction and the first-order re-projection off."""
    s = _session(model)
    f = s.follower
    f._terms.native = None  # the Python path (the compiled one: test_follow_native_terms.py)
    counts = {"lu": 0, "linear": 0}
    if fast:
        base_dir, base_lin = follower_module.null_direction, f._linear_reprojection

        def counted_dir(*a):  # type: ignore[no-untyped-def]
            t = base_dir(*a)
            counts["lu"] += t is not None
            return t

        def counted_lin(*a):  # type: ignore[no-untyped-def]
            out = base_lin(*a)
            counts["linear"] += out is not None
            return out

        monkeypatch.setattr(follower_module, "null_direction", counted_dir)
        monkeypatch.setattr(f, "_linear_reprojection", counted_lin)
    else:
        monkeypatch.setattr(follower_module, "null_direction", lambda *a: None)
        monkeypatch.setattr(f, "_linear_reprojection", lambda *a: None)
    p0, quat = (tuple(float(v) for v in a) for a in model.tcp_pose(Q0))
    names, q = tuple(model.joint_names), tuple(float(v) for v in Q0)
    out = []
    for k in range(cycles):
        t = 0.01 * k
        p = tuple(
            p0[i] + (0.03 * min(max(t - 2.0, 0.0), 0.5) if i == 2 else 0.0) for i in range(3)
        )
        force = (0.0, 0.0, 20.0 * min(t / 0.5, 1.0))
        inp = CycleInputs(
            t,
            names,
            q,
            t - 0.002,
            PoseInput("", p, quat, t - 0.003),
            WrenchInput("", force, (0.0, 0.0, 0.0), t - 0.003),
        )
        c = s.cycle(inp)
        assert c.q is not None
        out.append((c.q.copy(), c.position_error, c.rotation_error, c.at_optimum))
        q = tuple(float(v) for v in c.q)
    monkeypatch.undo()
    return out, counts


def test_commands_equal_with_and_without_the_cheap_paths(
    model: RobotModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    fast, counts = _hold(model, True, 400, monkeypatch)
    slow, _ = _hold(model, False, 400, monkeypatch)
    assert counts["lu"] >= 300  # the LU direction in most cycles
    assert counts["linear"] >= 50  # the first-order re-projection at rest
    Q_fast, Q_slow = np.array([a[0] for a in fast]), np.array([a[0] for a in slow])
    assert float(np.abs(Q_fast - Q_slow).max()) <= 1e-12
    for a, b in zip(fast, slow):
        assert abs(a[1] - b[1]) <= 1e-12 and abs(a[2] - b[2]) <= 1e-12
        assert a[3] == b[3]


def test_load_terms_without_the_gravity_pass(model: RobotModel) -> None:
    """G from the derivatives' pass equals pinocchio's computeGeneralizedGravity (1e-12 N m) and
    everything else is the same bit for bit, on random configurations and wrenches."""
    import pinocchio as pin

    from loadopt_ros.statics import load_terms

    rng = np.random.default_rng(21)
    lo, hi = np.maximum(model.lower, -np.pi), np.minimum(model.upper, np.pi)
    for _ in range(100):
        q = lo + rng.random(7) * (hi - lo)
        w = rng.normal(size=6) * 20.0
        full, one = load_terms(model, q, w), load_terms(model, q, w, gravity_pass=False)
        G = pin.computeGeneralizedGravity(
            model.pin_model, model.pin_model.createData(), model.to_pinocchio(q)
        )
        assert float(np.abs(one.G - G).max()) <= 1e-12
        assert float(np.abs(one.tau - full.tau).max()) <= 1e-12
        for name in ("dG", "a", "da", "dtau", "p", "R", "J"):
            assert np.array_equal(getattr(one, name), getattr(full, name)), name


def test_pose_correction_factor_reuse_gives_the_same_bits(model: RobotModel) -> None:
    """A second pose correction with the same held rows and damping takes the last Cholesky
    factor (dpotrs) and gives the same bits as a fresh solve (dposv) by another follower."""
    rng = np.random.default_rng(31)
    f, g = _session(model).follower, _session(model).follower
    for _ in range(50):
        Jf = rng.normal(size=(6, 7))
        e1, e2 = rng.normal(size=6) * 1e-3, rng.normal(size=6) * 1e-3
        f._pose_correction(Jf, e1, 1.0)
        reused = f._pose_correction(Jf, e2, 1.0)
        assert f._factor is not None and f._factor[0] is Jf
        g._factor = None
        fresh = g._pose_correction(Jf, e2, 1.0)
        assert np.array_equal(reused, fresh)
        A = Jf @ Jf.T + f.settings.damping * np.eye(6)
        want = -f.settings.pose_gain * Jf.T @ np.linalg.solve(A, e2)
        assert float(np.abs(reused - want).max()) <= 1e-12
