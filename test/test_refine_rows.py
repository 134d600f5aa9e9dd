"""The refinement's SLSQP rows of the distance constraints (search/slsqp_rows.py): only the pairs
within margin + CUTOFF + BAND at the start, a re-solve when a pair left out ends below its
margin. Checked against the same refinement with every pair as a row (BAND = inf), and at a
colliding configuration against coal's own collision test."""

import importlib
import time
from dataclasses import replace

import numpy as np
import pytest

from bench.solver_bench import load_robot, suite
from loadopt_ros import search
from loadopt_ros.constraints.pair_distances import PairDistances
from loadopt_ros.search import slsqp_rows

# the module (``loadopt_ros.search.refine`` the attribute is the function of that name)
refine_module = importlib.import_module("loadopt_ros.search.refine")

# the solver bench's free-axis tasks on YuMi with both arms' geometry, ur5e_track and the Panda
TASKS = (13, 15, 27, 39)


@pytest.fixture(scope="module")
def tasks():
    return suite(quick=False)


def _rows_seen(monkeypatch):
    """Counts the inequality rows SLSQP gets per run (a list, one entry per run), through
    ``scipy.optimize.minimize`` (the refinement's own SLSQP loop gives the same x bit for bit:
    test/test_slsqp_loop.py)."""
    monkeypatch.setenv("LOADOPT_SLSQP_LOOP", "0")
    seen = []
    minimize = refine_module.minimize

    def counting(fun, x0, **kw):
        seen.append(sum(len(c["fun"](x0)) for c in kw["constraints"] if c["type"] == "ineq"))
        return minimize(fun, x0, **kw)

    monkeypatch.setattr(refine_module, "minimize", counting)
    return seen


@pytest.mark.parametrize("k", TASKS)
def test_pairs_left_out_leave_the_refined_answer(tasks, monkeypatch, k):
    name, gravity, _, task = tasks[k]
    model = load_robot(name, gravity)
    task = replace(task, time_budget=60.0)
    seen = _rows_seen(monkeypatch)
    out = {}
    for band in (slsqp_rows.BAND, np.inf):
        monkeypatch.setattr(slsqp_rows, "BAND", band)
        prob = search.Problem(model, task, deadline=time.perf_counter() + 60)
        out[band] = refine_module.refine(prob, task.q_init)
    few, every = out[slsqp_rows.BAND], out[np.inf]
    assert few.ok == every.ok
    assert few.cost == pytest.approx(every.cost, rel=1e-7, abs=1e-9)
    assert np.allclose(few.q, every.q, atol=1e-4)
    assert seen[0] < seen[-1]  # fewer rows (a re-solve, if any, still fewer than every pair)


def test_a_pair_left_out_below_its_margin_asks_for_a_resolve(tasks):
    name, gravity, _, task = tasks[TASKS[0]]
    model = load_robot(name, gravity)
    prob = search.Problem(model, task, deadline=time.perf_counter() + 60)
    cons = slsqp_rows.row_constraints(prob.man)
    k = next(i for i, c in enumerate(cons) if isinstance(c, PairDistances))
    pairs = cons[k].pairs
    rng = np.random.default_rng(5)
    Q = rng.uniform(model.lower, model.upper, (500, model.nq))
    q = next(q for q in Q if pairs.collides(q))
    ev = refine_module._Evaluations(prob)
    value = pairs.value(q)
    bad = np.flatnonzero(value < 0)
    assert bad.size  # coal's collision test and the distances agree on a violated pair
    rows = [None] * len(cons)
    rows[k] = np.setdiff1d(np.arange(len(pairs)), bad)  # every pair but the violated ones
    grown = slsqp_rows.grown_rows(prob, ev, q, rows)
    assert grown is not None and set(bad) <= set(grown[k].tolist())
    # the later refinements of the solve start with them, wherever they start
    far = np.zeros(model.nq) + 0.5 * (model.lower + model.upper)
    assert set(bad) <= set(cons[k].rows_near(refine_module._Evaluations(prob).at(far), 0.0))
    rows[k] = np.arange(len(pairs))
    assert slsqp_rows.grown_rows(prob, ev, q, rows) is None
    rows[k] = np.flatnonzero(value < slsqp_rows.BAND)  # far pairs left out, none violated
    assert slsqp_rows.grown_rows(prob, ev, q, rows) is None
