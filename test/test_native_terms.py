"""The compiled load terms of the refinement (search/native_terms.py, native/src/refine_terms.cpp)
against an independent computation: central finite differences of tau(q) = G + J^T w (pinocchio's
Python gravity and frame Jacobian, statics.joint_loads) for dtau, dG and da, of the TCP pose
(RobotModel.tcp_pose) for J; and against statics.load_terms itself; and the Python fallback."""

import numpy as np
import pinocchio as pin
import pytest

from bench.solver_bench import load_robot
from loadopt_ros import statics
from loadopt_ros.manifold import pose_error, pose_error_jacobian
from loadopt_ros.search import native_terms

ROBOTS = ("yumi_right", "ur5e_track", "panda")
W = np.array([14.0, -9.0, -31.0, 1.1, 2.3, -0.8])

pytestmark = pytest.mark.skipif(
    not native_terms._native_ik.available(), reason="the compiled extension is not built"
)


def _configs(model, k=3):
    rng = np.random.default_rng(7)
    lo = np.where(np.isfinite(model.lower), model.lower, -2.0) + 0.1
    hi = np.where(np.isfinite(model.upper), model.upper, 2.0) - 0.1
    return [rng.uniform(lo, hi) for _ in range(k)]


@pytest.mark.parametrize("name", ROBOTS)
def test_compiled_terms_against_finite_differences(name, monkeypatch):
    monkeypatch.delenv("LOADOPT_NATIVE", raising=False)
    model = load_robot(name, True)
    assert native_terms.native_in_use(model)
    f = native_terms.terms_function(model, W)
    h = 1e-6
    for q in _configs(model):
        t = f(q)
        assert np.allclose(t.tau, statics.joint_loads(model, q, W), rtol=0, atol=1e-10)
        assert np.allclose(t.G, statics.gravity_loads(model, q), rtol=0, atol=1e-10)
        dtau = np.empty((model.nq, model.nq))
        dG = np.empty_like(dtau)
        for k in range(model.nq):
            e = np.zeros(model.nq)
            e[k] = h
            tp, tm = statics.joint_loads(model, q + e, W), statics.joint_loads(model, q - e, W)
            gp, gm = statics.gravity_loads(model, q + e), statics.gravity_loads(model, q - e)
            dtau[:, k], dG[:, k] = (tp - tm) / (2 * h), (gp - gm) / (2 * h)
        scale = max(1.0, float(np.abs(dtau).max()))
        assert np.abs(t.dtau - dtau).max() < 1e-6 * scale
        assert np.abs(t.dG - dG).max() < 1e-6 * scale
        assert np.abs(t.da - (dtau - dG)).max() < 1e-6 * scale
        # the TCP pose and its Jacobian (position rows, then the rotation's world angular rate)
        p, quat = model.tcp_pose(q)
        assert np.allclose(t.p, p, atol=1e-12)
        for k in range(model.nq):
            e = np.zeros(model.nq)
            e[k] = h
            pp, _ = model.tcp_pose(q + e)
            pm, _ = model.tcp_pose(q - e)
            assert np.allclose(t.J[:3, k], (pp - pm) / (2 * h), atol=1e-7)
            Rp = native_terms.terms_function(model, W)(q + e).R
            Rm = native_terms.terms_function(model, W)(q - e).R
            assert np.allclose(t.J[3:, k], pin.log3(Rp @ Rm.T) / (2 * h), atol=1e-7)


@pytest.mark.parametrize("name", ROBOTS)
def test_compiled_terms_are_the_python_terms_to_rounding(name):
    model = load_robot(name, name != "panda")
    f = native_terms.terms_function(model, W)
    for q in _configs(model):
        a, b = f(q), statics.load_terms(model, q, W)
        for field in statics.LoadTerms._fields:
            x, y = np.asarray(getattr(a, field)), np.asarray(getattr(b, field))
            assert x.shape == y.shape, field
            assert np.abs(x - y).max() <= 1e-12 * max(1.0, float(np.abs(y).max())), field


@pytest.mark.parametrize("name", ROBOTS)
def test_compiled_task_error_against_finite_differences(name):
    """e = [p - p*, log3(R R*^T)] and de/dq of the compiled iterate against the manifold's
    functions and central differences of e (the TCP pose from RobotModel.tcp_pose)."""
    model = load_robot(name, True)
    rng = np.random.default_rng(3)
    R_t = pin.exp3(rng.normal(size=3))
    p_t = rng.normal(size=3)
    f = native_terms.iterate_function(model, W, p_t, R_t)

    def e_of(q):
        p, quat = model.tcp_pose(q)
        R = pin.Quaternion(quat[3], *quat[:3]).toRotationMatrix()
        return pose_error(p, R, p_t, R_t)

    h = 1e-6
    for q in _configs(model):
        t, e, Je = f(q)
        assert np.allclose(e, e_of(q), atol=1e-10)
        assert np.allclose(Je, pose_error_jacobian(t.R, t.J, R_t), atol=1e-12)
        for k in range(model.nq):
            d = np.zeros(model.nq)
            d[k] = h
            assert np.allclose(Je[:, k], (e_of(q + d) - e_of(q - d)) / (2 * h), atol=1e-6)


def test_python_terms_when_the_native_switch_is_off(monkeypatch):
    model = load_robot("panda", True)
    monkeypatch.setenv("LOADOPT_NATIVE", "0")
    assert not native_terms.native_in_use(model)
    q = _configs(model, 1)[0]
    t = native_terms.terms_function(model, W)(q)
    ref = statics.load_terms(model, q, W)
    assert all(np.array_equal(getattr(t, k), getattr(ref, k)) for k in statics.LoadTerms._fields)


def test_a_non_finite_iterate_gets_the_python_terms():
    """A NaN iterate (SLSQP's, after a failed line search) is given to statics.load_terms, so
    that both paths give the same NaN terms (SLSQP then ends; refine keeps its start)."""
    model = load_robot("panda", True)
    f = native_terms.terms_function(model, W)
    q = _configs(model, 1)[0]
    q[2] = np.nan
    t, ref = f(q), statics.load_terms(model, q, W)
    for k in statics.LoadTerms._fields:
        assert np.array_equal(getattr(t, k), getattr(ref, k), equal_nan=True), k
