"""The compiled self-motion steps (loadopt_ros._native.TraceKernel, search/tracing.py's
``_direction_native``) against the Python loop (``_direction``) on many fully held poses of four
robots, three objectives, collision on and off: the same points, costs and admissibility; the
compiled cost against Problem.cost_at's; the evaluation cap stopping both after the same count;
LOADOPT_NATIVE=0 running the Python loop. In CI (CI=true) the extension must have been built."""

import os
import zlib
from dataclasses import replace

import numpy as np
import pytest

from loadopt_ros import _native_ik, search
from loadopt_ros.search.problem import BudgetExceeded, Problem
from loadopt_ros.search.settings import DEFAULT
from loadopt_ros.search import collision_hooks
from loadopt_ros.search.tracing import trace_self_motion
from loadopt_ros.task import LoadTask
from loadopt_ros.model import RobotModel

from solver_common import PANDA_LOCKED, panda, panda_urdf, random_q, shipped

SAME = 1e-9  # rad | m: native and Python points agree within this


def _panda_on_link1():
    """A base frame that is not the root (the kernel's base transform)."""
    locked = dict(PANDA_LOCKED, panda_joint1=0.4)
    return RobotModel.from_urdf(panda_urdf(), "panda_hand_tcp", "panda_link1", locked)


ROBOTS = {
    "yumi_right": lambda: shipped("yumi_right"),
    "ur5e_track": lambda: shipped("ur5e_track"),
    "panda": panda,
    "panda_link1_base": _panda_on_link1,
}
_models: dict = {}


def _model(name):
    if name not in _models:
        _models[name] = ROBOTS[name]()
    return _models[name]


@pytest.fixture
def native(monkeypatch):
    """The compiled trace switched on (whatever LOADOPT_NATIVE the run has); skips where the
    extension is not built (outside CI)."""
    if not _native_ik.available():
        assert os.environ.get("CI") != "true", _native_ik.native_error()
        pytest.skip(f"loadopt_ros._native not built: {_native_ik.native_error()}")
    monkeypatch.setenv(_native_ik.ENV_SWITCH, "1")


def _task(model, rng, objective, collision):
    """A held pose at a random configuration: all six components held, on the 6-joint model
    (the non-root base) five (rz free: a 1-D self-motion too)."""
    q = random_q(model, rng, 0.15)
    p, quat = model.tcp_pose(q)
    return LoadTask(
        position=p,
        orientation=quat,
        fixed_axes=[1, 1, 1, 1, 1, int(model.nq > 6)],
        wrench=[0, 0, -20, 0, 1, 0],
        objective=objective,
        collision=collision,
        joint_weights=rng.uniform(0.5, 2.0, size=model.nq),
    ), q


def _problem(model, task, native, cap=None):
    prob = Problem(model, task, deadline=np.inf, max_evaluations=cap)
    if not native:
        prob.trace_kernel = lambda: None  # the Python loop
    else:
        assert prob.trace_kernel() is not None
    return prob


def _trace(model, task, q, native, fine, cap=None):
    prob = _problem(model, task, native, cap)
    prob.cap_armed = cap is not None
    try:
        tr = trace_self_motion(prob, q, DEFAULT.trace_step, DEFAULT.max_trace_steps, fine=fine)
    except BudgetExceeded:
        tr = None
    return tr, prob


def _same_trace(a, b):
    assert len(a.S) == len(b.S)
    np.testing.assert_allclose(a.S, b.S, rtol=0, atol=SAME)
    np.testing.assert_allclose(a.Q, b.Q, rtol=0, atol=SAME)
    np.testing.assert_allclose(a.C, b.C, rtol=1e-9, atol=1e-12)
    assert list(a.OK) == list(b.OK)


@pytest.mark.parametrize("collision", [False, True])
@pytest.mark.parametrize("name", list(ROBOTS))
def test_native_trace_matches_python(native, name, collision):
    model = _model(name)
    rng = np.random.default_rng(zlib.crc32(f"{name}/{collision}".encode()))
    fine = collision_hooks.search_settings(DEFAULT).colliding_step if collision else None
    n_points = n_bad = 0
    for k in range(9):
        task, q = _task(model, rng, ("rms", "max", "force")[k % 3], collision)
        a, pa = _trace(model, task, q, True, fine)
        b, pb = _trace(model, task, q, False, fine)
        _same_trace(a, b)
        assert pa.evaluations == pb.evaluations
        assert pa.worst[0] == pytest.approx(pb.worst[0], rel=1e-9, abs=1e-12)
        n_points += len(a.S)
        n_bad += int((~a.OK).sum())
    assert n_points >= 50  # the comparison ran on many points
    if collision:
        assert n_bad > 0  # and on inadmissible (colliding) stretches


@pytest.mark.parametrize("name", ["yumi_right", "panda"])
def test_native_trace_stops_at_the_same_evaluation_cap(native, name):
    model = _model(name)
    rng = np.random.default_rng(3)
    fine = collision_hooks.search_settings(DEFAULT).colliding_step
    for cap in (1, 2, 7, 25, 60):
        task, q = _task(model, rng, "rms", True)
        a, pa = _trace(model, task, q, True, fine, cap)
        b, pb = _trace(model, task, q, False, fine, cap)
        assert (a is None) == (b is None)
        assert pa.evaluations == pb.evaluations <= cap
        if a is not None:
            _same_trace(a, b)


def test_native_cost_matches_cost_at(native):
    rng = np.random.default_rng(8)
    for name in ROBOTS:
        model = _model(name)
        for objective in ("rms", "max", "force"):
            task, _ = _task(model, rng, objective, False)
            prob = _problem(model, task, True)
            kern = prob.trace_kernel()
            for _ in range(10):
                q = random_q(model, rng, 0.0)
                e, _, J = prob.held_jacobian(q)
                c = prob.cost_at(q, e, J).cost
                assert kern.cost(q, J) == pytest.approx(c, rel=1e-12, abs=1e-12)


def test_no_native_trace_where_it_does_not_apply(native, monkeypatch):
    model = _model("yumi_right")
    task, _ = _task(model, np.random.default_rng(2), "rms", False)
    free = Problem(model, replace(task, fixed_axes=[1, 1, 1, 1, 0, 0]), np.inf)
    assert free.trace_kernel() is None  # d = 2: the Python loop
    six = _model("panda_link1_base")
    held, _ = _task(six, np.random.default_rng(2), "rms", False)
    assert Problem(six, replace(held, fixed_axes=[1] * 6), np.inf).trace_kernel() is None
    monkeypatch.setenv("LOADOPT_NATIVE", "0")
    assert Problem(model, task, np.inf).trace_kernel() is None


@pytest.mark.parametrize("name", ["yumi_right", "ur5e_track", "panda"])
def test_solve_answers_the_same_with_either_trace(native, monkeypatch, name):
    """Whole solves of fully held poses, collision on: the compiled steps and the Python loop
    give the same status and cost (within 1e-9 relative: SLSQP from starts equal within
    rounding; the tie-break may pick an equal-cost copy, so q is not compared)."""
    model = _model(name)
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    for k in range(3):
        task, q = _task(model, rng, ("rms", "max", "force")[k], True)
        task = replace(task, q_init=q, time_budget=30.0)
        a = search.solve(model, task)
        monkeypatch.setattr(Problem, "trace_kernel", lambda self: None)
        b = search.solve(model, task)
        monkeypatch.undo()
        monkeypatch.setenv(_native_ik.ENV_SWITCH, "1")
        assert a.status == b.status
        assert a.cost == pytest.approx(b.cost, rel=1e-9, abs=1e-12)
