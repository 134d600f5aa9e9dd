"""The compiled SLSQP iterate of the refinement (native_terms.refine_iterate, RefineIterate in
native/src/refine_terms.cpp): its objective, held task rows and epigraph rows against the Python
functions they replace (objectives.py's smooth forms and EpigraphRows, manifold.pose_error on the
held components; max / force bit for bit, rms within rounding: index-order sums), against
central finite differences of the Python values (an independent check of the derivative rows),
and the refinement with and without it."""

import importlib
import time
from dataclasses import replace

import numpy as np
import pytest

from bench.solver_bench import load_robot, suite
from loadopt_ros import objectives
from loadopt_ros.search import native_terms
from loadopt_ros.search.problem import Problem

refine_module = importlib.import_module("loadopt_ros.search.refine")

pytestmark = pytest.mark.skipif(
    not native_terms._native_ik.available(), reason="the compiled extension is not built"
)

# free_rz and free_xy tasks of the solver bench with each objective (rms, max, force), three
# robots (yumi_right, ur5e_track, panda)
TASKS = (1, 3, 5, 25, 27, 29, 39, 41)


@pytest.fixture(autouse=True)
def compiled(monkeypatch):
    """The compiled terms on (also in a run under LOADOPT_NATIVE=0)."""
    monkeypatch.delenv("LOADOPT_NATIVE", raising=False)


@pytest.fixture(scope="module")
def tasks():
    return suite(quick=False)


def _setup(tasks, k, weights=None):
    name, gravity, _, task = tasks[k]
    if weights is not None:
        task = replace(task, joint_weights=weights)
    model = load_robot(name, gravity)
    prob = Problem(model, replace(task, collision=False), time.perf_counter() + 60)
    q0 = prob.man.project(task.q_init).q
    c0 = prob.evaluate(q0)[0]
    form = objectives.get(prob.objective).smooth_form(q0, c0, prob.weights, prob.tau_max)
    ev = refine_module._Evaluations(prob, form)
    assert ev.kernel is not None
    return prob, form, ev


def _python_rows(prob, form, x):
    """(f, g, d, C) of the Python functions at x: the smooth form, e[held] and its Jacobian, the
    epigraph rows (their order in SLSQP's arrays: held rows first)."""
    terms, e, Je = native_terms.iterate_function(
        prob.model, prob.w, prob.man.p_target, prob.man.R_target
    )(x[: prob.n])
    f, g = form.fun(x, terms)
    held = prob.man.fixed
    d, C = [e[held]], [np.hstack((Je[held], np.zeros((held.size, x.size - prob.n))))]
    if form.epigraph is not None:
        c, dq, dt = form.epigraph(x, terms)
        d.append(c)
        C.append(np.hstack((dq, dt[:, None])))
    return f, np.asarray(g), np.concatenate(d), np.vstack(C)


def _compiled_rows(ev, x, m):
    d = np.full(m, np.nan)
    C = np.full((m, x.size), np.nan, order="F")
    assert ev.fresh(x)
    f = ev.kernel.values(d)
    g = ev.kernel.derivatives(C)
    return f, g, d, C


def _points(prob, form, k=4):
    rng = np.random.default_rng(3)
    out = []
    for _ in range(k):
        x = form.x0.copy()
        x[: prob.n] += rng.normal(scale=0.2, size=prob.n)
        if x.size > prob.n:
            x[prob.n] += 0.05
        out.append(x)
    return out


@pytest.mark.parametrize("k", TASKS)
def test_compiled_rows_are_the_python_rows(tasks, k):
    prob, form, ev = _setup(tasks, k)
    for x in _points(prob, form):
        f, g, d, C = _python_rows(prob, form, x)
        fc, gc, dc, Cc = _compiled_rows(ev, x, d.size)
        assert np.array_equal(dc, d) and np.array_equal(Cc, C)  # no NaN left: every entry
        if prob.objective == "rms":  # the same sums in another order
            assert abs(fc - f) <= 1e-13 * max(1.0, abs(f))
            assert np.allclose(gc, g, rtol=1e-12, atol=1e-14)
        else:
            assert fc == f and np.array_equal(gc, g)
        assert ev.kernel.objective()[0] == fc and np.array_equal(ev.kernel.objective()[1], gc)


@pytest.mark.parametrize("k", (1, 5, 27))
def test_compiled_derivatives_against_finite_differences(tasks, k):
    """df/dx and the rows' Jacobian against central differences of the Python values."""
    prob, form, ev = _setup(tasks, k)
    h = 1e-6
    for x in _points(prob, form, 2):
        _, g, _, C = _compiled_rows(ev, x, _python_rows(prob, form, x)[2].size)
        for j in range(x.size):
            dx = np.zeros(x.size)
            dx[j] = h
            fp, _, dp, _ = _python_rows(prob, form, x + dx)
            fm, _, dm, _ = _python_rows(prob, form, x - dx)
            assert abs(g[j] - (fp - fm) / (2 * h)) < 1e-6 * max(1.0, abs(g[j]))
            assert np.allclose(C[:, j], (dp - dm) / (2 * h), rtol=1e-5, atol=1e-6)


def test_selected_joints_and_a_moved_epigraph_block(tasks):
    """A zero weight leaves its joint out of the epigraph rows; set_epigraph_row moves the block
    behind rows the Python blocks fill (the collision rows), and leaves the rows before it."""
    name = tasks[1][0]
    n = load_robot(name, True).nq
    prob, form, ev = _setup(tasks, 1, weights=[1.0] * (n - 2) + [0.0, 1.0])
    assert form.rows is not None and form.rows.sel is not None and form.rows.sel.size == n - 1
    x = _points(prob, form, 1)[0]
    f, g, d, C = _python_rows(prob, form, x)
    held = prob.man.fixed.size
    ev.kernel.set_epigraph_row(held + 3)
    fc, gc, dc, Cc = _compiled_rows(ev, x, d.size + 3)
    assert np.all(np.isnan(dc[held : held + 3])) and np.all(np.isnan(Cc[held : held + 3]))
    assert np.array_equal(np.delete(dc, range(held, held + 3)), d)
    assert np.array_equal(np.delete(Cc, range(held, held + 3), axis=0), C)
    with pytest.raises(ValueError, match="follow the"):
        ev.kernel.set_epigraph_row(held - 1)
    with pytest.raises(ValueError, match="at least"):
        ev.kernel.values(np.zeros(2))


def test_a_non_finite_iterate_takes_the_python_terms(tasks):
    prob, form, ev = _setup(tasks, 3)
    x = form.x0.copy()
    x[1] = np.nan
    before = prob.evaluations
    assert not ev.fresh(x) and not ev.native
    assert prob.evaluations == before + 1  # counted as every iterate
    assert np.isnan(ev.at(x).terms.tau).all()


@pytest.mark.parametrize("k", TASKS)
def test_refinement_with_and_without_the_compiled_iterate(tasks, k, monkeypatch):
    """The same refinement (evaluations, admissibility) and the same answer: bit for bit for
    max / force, within rounding for rms."""
    name, gravity, _, task = tasks[k]
    model = load_robot(name, gravity)
    task = replace(task, collision=False)
    out = {}
    for on in (True, False):
        if not on:
            monkeypatch.setattr(native_terms, "refine_iterate", lambda *a, **kw: None)
        prob = Problem(model, task, time.perf_counter() + 60)
        r = refine_module.refine(prob, task.q_init, 20)
        out[on] = (r, prob.evaluations)
    (a, na), (b, nb) = out[True], out[False]
    assert a.ok == b.ok
    if task.objective == "rms":
        assert abs(a.cost - b.cost) <= 1e-9 * abs(b.cost) and np.allclose(a.q, b.q, atol=1e-6)
    else:
        assert na == nb and a.cost == b.cost and a.q.tobytes() == b.q.tobytes()


def test_problems_sharing_a_model_reconfigure_its_iterate(tasks):
    """One compiled iterate per model, configured per refinement (the settings of the last one
    kept): refinements of three problems on one model, interleaved, give each problem's own
    answers (those on a model of its own)."""
    shared = load_robot(tasks[0][0], tasks[0][1])

    def refined(model, k):
        task = replace(tasks[k][3], collision=False)
        prob = Problem(model, task, time.perf_counter() + 60)
        r = refine_module.refine(prob, task.q_init, 20)
        return r.q.tobytes(), r.cost, prob.evaluations

    alone = {k: refined(load_robot(tasks[k][0], tasks[k][1]), k) for k in (0, 1, 2)}
    for k in (0, 1, 2, 1, 0, 2, 2):
        assert refined(shared, k) == alone[k]
