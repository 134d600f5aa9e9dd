"""search/slsqp_loop.py: SLSQP driven directly gives scipy.optimize.minimize's x bit for bit, on a
textbook problem and on the refinement of the solver bench's tasks (every objective, free axes,
collision rows and the fully held pose); and a refinement ended by a ``BasinStop`` ends within
its radius of the known basin."""

import importlib
import time
from dataclasses import replace

import numpy as np
import pytest

from bench.solver_bench import load_robot, suite
from loadopt_ros import search
from loadopt_ros.search import slsqp_loop

refine_module = importlib.import_module("loadopt_ros.search.refine")

pytestmark = pytest.mark.skipif(
    not slsqp_loop.available(), reason="scipy's compiled SLSQP step does not import"
)


class _Rosen(slsqp_loop.Iterate):
    """Rosenbrock's function under scipy's tutorial constraints (two inequalities, one equality
    here), values and Jacobians written by hand."""

    m_eq, m = 1, 3

    def value(self, x):
        return float(np.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1 - x[:-1]) ** 2))

    def gradient(self, x):
        g = np.zeros_like(x)
        g[:-1] = -400.0 * x[:-1] * (x[1:] - x[:-1] ** 2) - 2.0 * (1 - x[:-1])
        g[1:] += 200.0 * (x[1:] - x[:-1] ** 2)
        return g

    def fill_values(self, x, d):
        d[:] = [x[0] + 2 * x[1] - 1, 1 - x[0] ** 2 - x[1], 1 - x[0] ** 2 + x[1]]

    def fill_jacobian(self, x, C):
        C[:] = [[1.0, 2.0], [-2 * x[0], -1.0], [-2 * x[0], 1.0]]


def test_the_loop_is_minimize_bit_for_bit_on_rosenbrock():
    it = _Rosen()
    d, C = np.zeros(3), np.zeros((3, 2))

    def cons(k, kind):
        def f(x):
            it.fill_values(x, d)
            return d[k]

        def j(x):
            it.fill_jacobian(x, C)
            return C[k].copy()

        return {"type": kind, "fun": f, "jac": j}

    for x0, maxiter in (([0.5, 0.0], 100), ([-1.2, 1.0], 100), ([0.9, 0.9], 3)):
        ref = slsqp_loop.minimize_reference(
            lambda x: (it.value(x), it.gradient(x)),
            np.array(x0),
            [cons(0, "eq"), cons(1, "ineq"), cons(2, "ineq")],
            [(0.0, 1.0), (-0.5, 2.0)],
            maxiter,
            1e-12,
        )
        x, mode = slsqp_loop.run(it, np.array(x0), [(0.0, 1.0), (-0.5, 2.0)], maxiter, 1e-12)
        assert x.tobytes() == ref.x.tobytes()
        assert mode == ref.status
    # the constrained optimum of the tutorial's problem (x0 + 2 x1 = 1 active): a check of the
    # problem itself, against the equality solved by hand on a fine grid
    x, _ = slsqp_loop.run(it, np.array([0.5, 0.0]), [(0.0, 1.0), (-0.5, 2.0)], 100, 1e-12)
    t = np.linspace(0.0, 1.0, 200001)
    grid = np.stack((t, (1 - t) / 2), axis=1)
    ok = (1 - t**2 - grid[:, 1] >= 0) & (1 - t**2 + grid[:, 1] >= 0)
    f = [it.value(g) for g in grid[ok][::50]]
    assert it.value(x) <= min(f) + 1e-9


# the solver bench's tasks: fixed, free_rz, free_xy on YuMi (both arms), ur5e_track, the Panda;
# the objectives rms, max and force among them
TASKS = (0, 1, 2, 3, 13, 15, 26, 27, 37, 39)


@pytest.fixture(scope="module")
def tasks():
    return suite(quick=False)


def _refined(task, model, monkeypatch, switch, stop_radius=0.0):
    monkeypatch.setenv("LOADOPT_SLSQP_LOOP", switch)
    prob = search.Problem(model, task, deadline=time.perf_counter() + 60)
    stop = None
    if stop_radius:
        stop = refine_module.BasinStop(prob, stop_radius)
    return prob, stop


@pytest.mark.parametrize("k", TASKS)
def test_refine_through_the_loop_is_minimize_bit_for_bit(tasks, monkeypatch, k):
    name, gravity, _, task = tasks[k]
    model = load_robot(name, gravity)
    task = replace(task, time_budget=60.0, collision=k % 2 == 1)
    out = {}
    for switch in ("0", "1"):
        prob, _ = _refined(task, model, monkeypatch, switch)
        r = refine_module.refine(prob, task.q_init, 20)
        out[switch] = (r.q.tobytes(), r.cost, r.ok, prob.evaluations)
    assert out["0"] == out["1"]


@pytest.mark.parametrize("switch", ("0", "1"))
def test_a_basin_stop_ends_the_refinement_near_the_known_basin(tasks, monkeypatch, switch):
    name, gravity, _, task = tasks[13]
    model = load_robot(name, gravity)
    task = replace(task, time_budget=60.0)
    prob, stop = _refined(task, model, monkeypatch, switch, stop_radius=0.05)
    full = refine_module.refine(prob, task.q_init, 60)
    n_full = prob.evaluations
    stop.add(full.q, full.cost)
    prob.evaluations = 0
    early = refine_module.refine(prob, task.q_init, 60, stop=stop.reset())
    assert stop.fired
    assert prob.evaluations < n_full
    # SLSQP's last iterate was within the radius; the IK polish moves it onto the manifold
    assert np.linalg.norm(early.q - full.q) < 0.05 + 1e-3
    # a stop with no known basin never fires: the same run as without one
    prob, stop = _refined(task, model, monkeypatch, switch, stop_radius=0.05)
    again = refine_module.refine(prob, task.q_init, 60, stop=stop)
    assert not stop.fired and again.q.tobytes() == full.q.tobytes()


def test_another_scipy_release_falls_back_to_minimize(monkeypatch):
    """The loop repeats one scipy release's SLSQP loop: under another minor release (or the
    switch at 0) ``available()`` is False, so the refinement calls ``minimize``."""
    assert slsqp_loop.available()  # the pinned scipy (requirements.lock)
    assert slsqp_loop._scipy_minor("1.17.1") == (1, 17)
    assert slsqp_loop._scipy_minor("1.18.0rc1") == (1, 18)
    monkeypatch.setattr(slsqp_loop.scipy, "__version__", "1.18.0")
    assert not slsqp_loop.available()
    monkeypatch.setattr(slsqp_loop.scipy, "__version__", "1.17.3")
    assert slsqp_loop.available()
    monkeypatch.setenv(slsqp_loop.ENV_SWITCH, "0")
    assert not slsqp_loop.available()
