"""The follow cycle's compiled terms (``_native.FollowTerms`` through online/native_terms.py)
against an independent computation on many configurations of four robots (yumi_right, the
Panda, the Panda from its link 1 on: a base frame that is not the root, ur5e_track: a prismatic
track): G against pinocchio-Python's computeGeneralizedGravity, J^T w against pinocchio's frame
Jacobian, the TCP pose against pinocchio's forward kinematics, the task error against scipy's
rotation vector, and dG, d(J^T w) and de/dq against central finite differences of those; the
held-row outputs (null direction, pose correction, Cholesky factor) against numpy; the
compiled terms against the Python path (1e-9); a session's commands the same with and without
them (1e-9); the fallbacks (LOADOPT_NATIVE=0, arguments of the wrong size, a failed check)."""

import logging
import zlib

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from loadopt_ros.exceptions import InvalidTask
from loadopt_ros.manifold import TaskManifold, quat_to_matrix
from loadopt_ros.model import RobotModel
from loadopt_ros.online import native_terms
from loadopt_ros.online.descent import null_direction
from loadopt_ros.online.native_terms import CycleTerms
from loadopt_ros.task import LoadTask
from solver_common import random_q
from test_native_ik import ROBOTS, _need_native

SAME = 1e-9  # compiled vs Python terms (relative to max(1, their size))
FD_H = 1e-6  # rad | m, central differences
_models: dict = {}


def _model(name: str) -> RobotModel:
    if name not in _models:
        _models[name] = ROBOTS[name]()
    return _models[name]


def _terms(model: RobotModel, q: np.ndarray, rng: np.random.Generator) -> CycleTerms:
    """CycleTerms of a fully held task whose target is q's TCP pose turned and moved a little
    (so that e and its rotation part are not zero)."""
    p, quat = model.tcp_pose(q)
    turn = Rotation.from_rotvec(rng.uniform(-0.4, 0.4, 3))
    quat_t = (turn * Rotation.from_quat(quat)).as_quat()
    p_t = p + rng.uniform(-0.05, 0.05, 3)
    task = LoadTask(position=p_t, orientation=quat_t, wrench=np.zeros(6))
    man = TaskManifold(model, task)
    return CycleTerms(model, man)


def _independent(model: RobotModel, q: np.ndarray, w: np.ndarray, man: TaskManifold) -> tuple:
    """(G, a = J^T w, p, R, J, e) at q from pinocchio-Python and scipy, computed here."""
    m = model.pin_model
    d = m.createData()
    qp = model.to_pinocchio(q)
    G = pin.computeGeneralizedGravity(m, d, qp).copy()
    Jw = pin.computeFrameJacobian(m, d, qp, model.tcp_id, pin.LOCAL_WORLD_ALIGNED)
    Rb = np.asarray(model.R_base)
    a = Jw[:3].T @ (Rb @ w[:3]) + Jw[3:].T @ (Rb @ w[3:])
    pin.framesForwardKinematics(m, d, qp)
    bMf = d.oMf[model.base_id].actInv(d.oMf[model.tcp_id])
    J = np.vstack((Rb.T @ Jw[:3], Rb.T @ Jw[3:]))
    R_target = quat_to_matrix(man.task.orientation)
    rotvec = Rotation.from_matrix(bMf.rotation @ R_target.T).as_rotvec()
    e = np.concatenate((bMf.translation - man.p_target, rotvec))
    return G, a, bMf.translation.copy(), bMf.rotation.copy(), J, e


def _fd(f, q: np.ndarray) -> np.ndarray:
    """Central differences of f (a vector function of q): [i, k] = d f_i / d q_k."""
    cols = []
    for k in range(q.size):
        dq = np.zeros(q.size)
        dq[k] = FD_H
        cols.append((f(q + dq) - f(q - dq)) / (2 * FD_H))
    return np.array(cols).T


def _close(a: np.ndarray, b: np.ndarray, tol: float) -> float:
    """max |a - b| relative to max(1, |b|); asserted <= tol."""
    err = float(np.abs(np.asarray(a) - b).max()) / max(1.0, float(np.abs(b).max()))
    assert err <= tol, err
    return err


@pytest.mark.parametrize("name", list(ROBOTS))
def test_compiled_terms_against_pinocchio_and_finite_differences(name: str) -> None:
    _need_native()
    model = _model(name)
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    for _ in range(25):
        q = random_q(model, rng, 0.1)
        ct = _terms(model, q, rng)
        assert ct.native is not None, "the compiled terms should run on this model"
        w = rng.uniform(-30.0, 30.0, 6)
        t, e, Je = ct.at(q, w)
        G, a, p, R, J, e_ref = _independent(model, q, w, ct.man)
        _close(t.G, G, 1e-12)
        _close(t.a, a, 1e-12)
        _close(t.tau, G + a, 1e-12)
        _close(t.p, p, 1e-12)
        _close(t.R, R, 1e-12)
        _close(t.J, J, 1e-12)
        _close(e, e_ref, 1e-12)

        def gravity(x: np.ndarray) -> np.ndarray:
            return _independent(model, x, w, ct.man)[0]

        def load(x: np.ndarray) -> np.ndarray:
            return _independent(model, x, w, ct.man)[1]

        def error(x: np.ndarray) -> np.ndarray:
            return _independent(model, x, w, ct.man)[5]

        _close(t.dG, _fd(gravity, q), 1e-6)
        _close(t.da, _fd(load, q), 1e-6)
        _close(t.dtau, _fd(gravity, q) + _fd(load, q), 1e-6)
        _close(Je, _fd(error, q), 1e-6)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_compiled_held_steps_against_numpy(name: str) -> None:
    """The held outputs (6 held rows of 7 joints): t the unit null vector of numpy's SVD (up to
    sign, t[6] > 0), lower <= numpy's sigma_min(Jf), top = ||Jf||_F, dq_t = -gain Jf^T x with x
    from numpy's dense solve, U^T U = Jf Jf^T + damping I with U upper triangular; None where
    fewer or more rows are held."""
    _need_native()
    model = _model(name)
    rng = np.random.default_rng(zlib.crc32(f"held/{name}".encode()))
    fixed = np.array([0, 1, 2, 3, 4, 5]) if model.nq == 7 else np.arange(model.nq - 1)
    damping, gain = 1e-6, 0.8
    taken = 0
    for _ in range(40):
        q = random_q(model, rng)
        ct = _terms(model, q, rng)
        ct.set_held(fixed, damping, gain)
        _, e, Je = ct.at(q, rng.uniform(-20.0, 20.0, 6))
        assert ct.held is not None
        t, lower, top, dq, U = ct.held
        Jf, ef = Je[fixed], e[fixed]
        _, sv, Vt = np.linalg.svd(Jf)
        v = Vt[-1] * np.sign(Vt[-1][-1])
        if t is not None:
            taken += 1
            assert float(np.abs(t - v).max()) <= 1e-9 and t[-1] > 0.0
            assert lower <= sv[-1] * (1.0 + 1e-12)
        else:  # the LU direction refused: so does the Python one
            m = fixed.size
            assert null_direction(Jf, np.hstack((np.zeros((m, 1)), np.eye(m)))) is None
        assert abs(top - np.linalg.norm(Jf)) <= 1e-12 * top
        A = Jf @ Jf.T + damping * np.eye(fixed.size)
        assert dq is not None and U is not None
        _close(dq, -gain * Jf.T @ np.linalg.solve(A, ef), 1e-9)
        assert np.array_equal(U, np.triu(U))
        _close(U.T @ U, A, 1e-12)
    assert taken >= 10
    ct2 = _terms(model, q, rng)
    ct2.set_held(fixed[:-1], damping, gain)
    ct2.at(q, np.zeros(6))
    assert ct2.held is None


@pytest.mark.parametrize("name", list(ROBOTS))
def test_compiled_linear_reprojection_equals_the_python_one(name: str) -> None:
    """The compiled first-order re-projection (from the cycle's compiled e, Je and factor)
    against the follower's Python one on the same cycle: q2 and e2 within 1e-12, the same
    clipping, None for the same moves (beyond LINEAR_STEP), and None from the compiled call
    where the correction pushes a joint past its limit (the Python active set takes it)."""
    _need_native()
    from loadopt_ros.online import FollowSession, FollowSettings
    from loadopt_ros.online.correction import LINEAR_STEP

    model = _model(name)
    rng = np.random.default_rng(zlib.crc32(f"linear/{name}".encode()))
    compared = 0
    for _ in range(30):
        q = random_q(model, rng, 0.2)
        p, quat = model.tcp_pose(q)
        task = LoadTask(position=p, orientation=quat, wrench=np.zeros(6), q_init=q)
        f = FollowSession(model, task, FollowSettings()).follower
        p_off, quat_off = model.tcp_pose(q + 1e-8 * rng.normal(size=q.size))
        f.set_target(p_off, quat_off)
        f.step(q, np.zeros(6))  # the cycle's compiled outputs at q
        if f.man.fixed.size != model.nq - 1:  # 6 held rows of 6 joints: no held outputs
            assert not f._compiled_cycle
            return
        if not f._compiled_cycle:
            continue
        for scale in (1e-9, 5e-8, 3e-7):
            dq_t = scale * rng.uniform(-1.0, 1.0, q.size)
            got = f._linear_reprojection(q, dq_t, f.man.fixed)
            clipped = f._clipped
            f._compiled_cycle = False
            want = f._linear_reprojection(q, dq_t, f.man.fixed)
            f._compiled_cycle = True
            assert (got is None) == (want is None)
            if want is None:
                assert scale > LINEAR_STEP / 2  # only a move beyond the linear range
                continue
            assert got is not None
            compared += 1
            assert float(np.abs(got[0] - want[0]).max()) <= 1e-12
            assert float(np.abs(got[1] - want[1]).max()) <= 1e-12
            assert clipped == f._clipped
    assert compared >= 20
    # every joint at both its limits (lo = hi = q): the correction (the target is 1e-8 off)
    # pushes a joint past one, and the compiled call declines
    native = f._terms.native
    assert native.linear_reprojection(q, np.zeros(q.size), q, q, f._vdt, LINEAR_STEP) is None


@pytest.mark.parametrize("name", list(ROBOTS))
def test_compiled_terms_equal_the_python_path(name: str) -> None:
    _need_native()
    model = _model(name)
    rng = np.random.default_rng(zlib.crc32(f"python/{name}".encode()))
    fields = ("G", "dG", "a", "da", "tau", "dtau", "p", "R", "J")
    for _ in range(60):
        # configurations over a box 20 % wider than the limits too (the terms do not clamp)
        q = random_q(model, rng, -0.2 * np.pi) if rng.uniform() < 0.2 else random_q(model, rng)
        ct = _terms(model, q, rng)
        w = rng.uniform(-100.0, 100.0, 6)
        t, e, Je = ct.at(q, w)
        ref, e_ref, Je_ref = ct.python(q, w)
        for k in fields:
            _close(getattr(t, k), getattr(ref, k), SAME)
            assert np.asarray(getattr(t, k)).shape == np.asarray(getattr(ref, k)).shape
        _close(e, e_ref, SAME)
        _close(Je, Je_ref, SAME)
        # the target is read at each call: a new one moves e
        ct.man.p_target = ct.man.p_target + 0.01
        _close(ct.at(q, w)[1], ct.python(q, w)[1], SAME)


def test_native_switch_and_fallbacks(monkeypatch: pytest.MonkeyPatch, caplog) -> None:
    """LOADOPT_NATIVE=0 gives the Python path; arguments of the wrong size go to the Python
    path and its error; a model whose compiled terms fail the check runs in Python (a warning)."""
    model = _model("yumi_right")
    rng = np.random.default_rng(11)
    q = random_q(model, rng)
    monkeypatch.setenv("LOADOPT_NATIVE", "0")
    assert _terms(model, q, rng).native is None
    monkeypatch.setenv("LOADOPT_NATIVE", "1")
    _need_native()
    ct = _terms(model, q, rng)
    assert ct.native is not None
    with pytest.raises(InvalidTask, match="wrench must have 6 values"):
        ct.at(q, np.zeros(5))
    with pytest.raises(InvalidTask, match="q has 6 values"):
        ct.at(q[:6], np.zeros(6))
    monkeypatch.setattr(native_terms, "CHECK_TOL", -1.0)
    with caplog.at_level(logging.WARNING, logger=native_terms.__name__):
        assert _terms(model, q, rng).native is None
    assert "compiled follow terms disabled" in caplog.text


def _hold(model: RobotModel, q0: np.ndarray, compiled: bool, cycles: int) -> tuple:
    """A session on an ideal robot (it takes each command): its start pose held under a force
    ramp, then moved 3 cm along z; ``compiled`` False: the follower's terms by the Python path.
    Returns (per cycle (command, position error, rotation error, at_optimum), per follower step
    (its arguments, the target (p*, R*) it saw, its q_next))."""
    from loadopt_ros.online import CycleInputs, FollowSession, FollowSettings
    from loadopt_ros.online import PoseInput, WrenchInput

    p0, quat = (tuple(float(v) for v in a) for a in model.tcp_pose(q0))
    task = LoadTask(position=p0, orientation=quat, wrench=np.zeros(6), q_init=q0)
    s = FollowSession(model, task, FollowSettings(), measured_wrench=True)
    f = s.follower
    assert (f._terms.native is not None) == native_terms._native_ik.available()
    if not compiled:
        f._terms.native = None
    steps = []
    step = f.step

    def recorded(*args):  # type: ignore[no-untyped-def]
        target = (f.man.p_target.copy(), f.man.R_target.copy())
        out = step(*args)
        steps.append((tuple(np.copy(a) if a is not None else None for a in args), target, out))
        return out

    f.step = recorded
    names, q = tuple(model.joint_names), tuple(float(v) for v in q0)
    out = []
    for k in range(cycles):
        t = 0.01 * k
        dz = 0.03 * min(max(t - 1.5, 0.0), 0.5)
        p = (p0[0], p0[1], p0[2] + dz)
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
    return out, steps


def _q0(name: str, model: RobotModel) -> np.ndarray:
    return random_q(model, np.random.default_rng(zlib.crc32(f"session/{name}".encode())), 0.3)


def test_session_commands_equal_with_and_without_the_compiled_terms() -> None:
    """yumi_right: the session's commands through the compiled terms and through the Python
    path within 1e-9 (the same decisions), the session moving the arm."""
    _need_native()
    model = _model("yumi_right")
    native, _ = _hold(model, _q0("yumi_right", model), True, 300)
    python, _ = _hold(model, _q0("yumi_right", model), False, 300)
    Q_n, Q_p = np.array([a[0] for a in native]), np.array([a[0] for a in python])
    assert float(np.abs(Q_n - Q_p).max()) <= 1e-9
    assert float(np.abs(Q_n[-1] - Q_n[0]).max()) > 1e-3  # the session moved
    for a, b in zip(native, python):
        assert abs(a[1] - b[1]) <= 1e-9 and abs(a[2] - b[2]) <= 1e-9
        assert a[3] == b[3]


@pytest.mark.parametrize("name", list(ROBOTS))
def test_follower_steps_equal_with_and_without_the_compiled_terms(name: str) -> None:
    """Every step of a Python-path session replayed (the same q, wrench and target) through a
    follower with the compiled terms and one without: q_next within 1e-9 of the session's, and
    the Python replay the same bits (a step keeps no state that changes it). Step by step
    because a closed loop need not stay within 1e-9: on ur5e_track this session's commands move
    1e-4 apart when its start is moved by 1e-15 rad, on the Python path alone."""
    _need_native()
    from loadopt_ros.online import FollowSession, FollowSettings

    model = _model(name)
    q0 = _q0(name, model)
    _, steps = _hold(model, q0, False, 300)
    p0, quat = model.tcp_pose(q0)
    task = LoadTask(position=p0, orientation=quat, wrench=np.zeros(6), q_init=q0)
    followers = [FollowSession(model, task, FollowSettings()).follower for _ in range(2)]
    followers[1]._terms.native = None
    assert followers[0]._terms.native is not None
    moved, renamed = 0.0, 0
    for args, (p_t, R_t), ref in steps:
        for f in followers:
            f.man.p_target, f.man.R_target = p_t, R_t
            f.man._RtT = np.ascontiguousarray(R_t.T)
        got, again = (f.step(*args) for f in followers)
        assert np.array_equal(again.q_next, ref.q_next)
        assert float(np.abs(got.q_next - ref.q_next).max()) <= 1e-9
        assert abs(got.cost - ref.cost) <= 1e-9 * max(1.0, abs(ref.cost))
        assert got.at_optimum == ref.at_optimum
        # the row named as blocking: two rows that block the same step within rounding may
        # be named either way (the step the same, above)
        renamed += got.active != ref.active
        moved = max(moved, float(np.abs(ref.dq).max()))
    assert moved > 1e-4  # the steps moved the arm
    assert renamed <= 0.05 * len(steps), renamed
