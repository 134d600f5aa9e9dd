"""Determinism of the answers: the evaluation cap, the tie-break among equal-cost optima
(search/tiebreak.py) and the distinct alternatives a task can ask for.

The checks are independent of the solver's own bookkeeping: the pose by forward kinematics, loads
and costs recomputed from statics / objectives at the returned configuration, the tie-break
against a shuffled and jittered candidate list (what another CPU's rounding does to it)."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from loadopt_ros import cli, objectives, search
from loadopt_ros.exceptions import InvalidTask
from loadopt_ros.result import Status
from loadopt_ros.search import tiebreak
from loadopt_ros.search.problem import wrapped_diff
from loadopt_ros.solve_log import read_solve_log
from loadopt_ros.solve_log.replay import as_solved
from loadopt_ros.statics import joint_loads
from loadopt_ros.taskfile import task_from_dict, task_to_dict

DATA = Path(__file__).resolve().parent / "data"


def fixture_task(robot, index):
    """(model, task) of solve ``index`` (0-based) of the fixture log of ``robot``."""
    solve = read_solve_log(DATA / f"{robot}.mcap").solves[index]
    return task_from_dict(as_solved(solve.task))  # logged before collision checking: off


def test_evaluation_cap_stops_after_exactly_that_many():
    model, task = fixture_task("yumi_right", 1)
    free = search.solve(model, task)
    assert free.status == Status.SUCCESS and free.evaluations > 50
    for cap in (1, 37, free.evaluations // 2):
        res = search.solve(
            model, task, settings=dataclasses.replace(search.DEFAULT, max_evaluations=cap)
        )
        assert res.evaluations == cap
        assert res.status == Status.TIME_BUDGET_REACHED and res.q is not None
        assert res.cost <= res.initial_cost + 1e-12  # never worse than the start
    roomy = dataclasses.replace(search.DEFAULT, max_evaluations=free.evaluations)
    same = search.solve(model, task, settings=roomy)  # a cap the search never reaches
    assert same.status == Status.SUCCESS and np.array_equal(same.q, free.q)
    assert same.evaluations == free.evaluations


@pytest.mark.parametrize("robot, index", [("yumi_right", 2), ("ur5e_track", 3)])
def test_a_capped_search_repeats_a_time_limited_one(robot, index):
    """A solve stopped by its clock stops after some number of evaluations; the capped search
    with that number answers the same (what replay relies on)."""
    model, task = fixture_task(robot, index)
    compared = 0
    for budget in (0.002, 0.01, 0.03):
        task.time_budget = budget
        timed = search.solve(model, task)
        if timed.status != Status.TIME_BUDGET_REACHED:
            continue
        compared += 1
        cfg = dataclasses.replace(search.DEFAULT, max_evaluations=timed.evaluations)
        task.time_budget = 60.0
        capped = search.solve(model, task, settings=cfg)
        assert capped.status == Status.TIME_BUDGET_REACHED
        assert capped.evaluations == timed.evaluations
        assert np.array_equal(capped.q, timed.q) and capped.cost == timed.cost
    assert compared, "no budget was short enough to stop the search"


class _ClockAfter:
    """A stand-in for the ``time`` module of search/problem.py whose clock passes every deadline
    from its k-th reading on: the time budget runs out at a chosen clock check."""

    def __init__(self, k):
        self.k, self.readings = k, 0

    def perf_counter(self):
        self.readings += 1
        return 1e18 if self.readings >= self.k else 0.0


@pytest.mark.parametrize("robot, index", [("yumi_right", 2), ("ur5e_track", 3)])
def test_a_clock_stop_at_any_check_is_the_capped_stop(robot, index, monkeypatch):
    """Wherever the clock runs out (every clock reading of the first 80), the search capped at
    the evaluations the timed one made answers the same q, cost and status: the clock stop does
    not depend on when a check that follows no new evaluation happens to run."""
    from loadopt_ros.search import problem

    model, task = fixture_task(robot, index)
    compared = 0
    for k in range(1, 81):
        with monkeypatch.context() as m:
            m.setattr(problem, "time", _ClockAfter(k))
            timed = search.solve(model, task)
        if timed.status != Status.TIME_BUDGET_REACHED:
            assert timed.evaluations == 0, k  # stopped before the search proper: no replay
            continue
        compared += 1
        cfg = dataclasses.replace(search.DEFAULT, max_evaluations=timed.evaluations)
        capped = search.solve(model, task, settings=cfg)
        assert capped.status == timed.status and capped.evaluations == timed.evaluations, k
        assert np.array_equal(capped.q, timed.q) and capped.cost == timed.cost, k
    assert compared >= 75


def _rms_at(model, q, w, weights):
    tau = joint_loads(model, q, w)
    return float(np.sqrt(np.sum(weights * tau * tau)))


def test_tie_break_is_the_documented_rule_whatever_the_order_and_rounding(monkeypatch):
    """The degenerate ``force`` task of the UR5e fixture (solve 4: the track binds, so the force
    scale is the same on several branches). Among the equal-cost candidates the search kept, the
    answer is the one of least weighted RMS load; shuffling the candidates and jittering their
    costs by 1e-13 relative (another CPU's rounding) does not change it."""
    from loadopt_ros.search import driver

    model, task = fixture_task("ur5e_track", 3)
    # without the collision constraints (on by default since the fixtures were re-recorded) the
    # binding track makes this task degenerate
    task = dataclasses.replace(task, collision=False)
    seen = {}
    real_choose = driver.choose

    def spy(prob, kept, best_q, best_c, q_start):
        seen.update(prob=prob, kept=kept, q_start=q_start)
        return real_choose(prob, kept, best_q, best_c, q_start)

    monkeypatch.setattr(driver, "choose", spy)
    res = search.solve(model, task)
    prob, items = seen["prob"], seen["kept"].items
    best = min(c.cost for c in items)
    tied = [c.q for c in items if c.cost <= best + 1e-9 * abs(best)]
    rms = [_rms_at(model, q, task.wrench, task.weights(model.nq)) for q in tied]
    assert max(rms) - min(rms) > 1e-3, "the task is no longer degenerate"
    expected = tied[int(np.argmin(rms))]
    # the answer is that candidate (moved by whole turns on periodic joints)
    assert np.max(np.abs(wrapped_diff(prob.man, res.q, expected))) < 1e-12
    rng = np.random.default_rng(5)
    for trial in range(6):
        kept = tiebreak.Candidates()
        for k in rng.permutation(len(items)):
            jitter = 1.0 + 1e-13 * rng.standard_normal() if trial else 1.0
            kept.add(items[k].q, items[k].cost * jitter, items[k].optimum)
        got = tiebreak.choose(prob, kept, items[0].q, items[0].cost, seen["q_start"])
        assert np.allclose(got, expected, rtol=0, atol=1e-6)


def test_degenerate_fixture_answer_has_least_rms_among_its_equal_cost_alternatives():
    model, task = fixture_task("ur5e_track", 3)
    task.max_alternatives = 16
    res = search.solve(model, task)
    w, lam = task.wrench, task.weights(model.nq)
    mine = _rms_at(model, res.q, w, lam)
    for alt in res.alternatives:
        if abs(alt.cost - res.cost) <= 1e-9 * abs(res.cost):
            assert mine <= _rms_at(model, alt.q, w, lam) * (1 + 1e-9)


def _admissible_pose(model, task, q, tol=1e-6):
    p, o = model.tcp_pose(q)
    dq = abs(float(np.dot(o, task.orientation)))
    return (
        np.all(np.abs(p - task.position) <= tol)
        and dq >= 1 - 1e-9
        and np.all(q >= model.lower + task.zeta1 - 1e-9)
        and np.all(q <= model.upper - task.zeta1 + 1e-9)
    )


@pytest.mark.parametrize("robot, index", [("yumi_right", 1), ("ur5e_track", 1), ("yumi", 2)])
def test_alternatives_are_distinct_admissible_optima_best_first(robot, index):
    model, task = fixture_task(robot, index)
    plain = search.solve(model, task)
    assert plain.alternatives == []  # default: none
    task.max_alternatives = 4
    res = search.solve(model, task)
    assert np.array_equal(res.q, plain.q)  # asking for alternatives never changes the answer
    alts = res.alternatives
    assert 1 <= len(alts) <= 4, f"{robot}: no alternative found"
    costs = [a.cost for a in alts]
    assert costs == sorted(costs) and costs[0] >= res.cost - 1e-9 * max(1, abs(res.cost))
    lam, T = task.weights(model.nq), model.effort_limit
    points = [res.q] + [a.q for a in alts]
    for a in alts:
        if task.fixed_axes.all():
            assert _admissible_pose(model, task, a.q)
        tau = joint_loads(model, a.q, task.wrench)
        assert np.allclose(a.tau, tau, rtol=0, atol=1e-9)
        G = joint_loads(model, a.q, np.zeros(6))
        c = objectives.cost(task.objective, G, tau - G, lam, T)
        assert c == pytest.approx(a.cost, rel=1e-9, abs=1e-12)
    for i in range(len(points)):
        for j in range(i):
            d = np.array(points[i]) - np.array(points[j])
            d[model.continuous] = np.arctan2(
                np.sin(d[model.continuous]), np.cos(d[model.continuous])
            )
            assert np.linalg.norm(d) > tiebreak.ALT_MIN_DISTANCE


def test_max_alternatives_is_validated_and_in_task_files_and_json(tmp_path, capsys):
    model, task = fixture_task("yumi_right", 1)
    for bad in (-1, 17, 2.5, "3", True):
        with pytest.raises(InvalidTask, match="max_alternatives"):
            dataclasses.replace(task, max_alternatives=bad)
    d = task_to_dict(model, dataclasses.replace(task, max_alternatives=3))
    assert d["max_alternatives"] == 3
    assert task_from_dict(d)[1].max_alternatives == 3
    path = tmp_path / "task.json"
    path.write_text(json.dumps(d))
    assert cli.main(["solve", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert 1 <= len(out["alternatives"]) <= 3
    for alt in out["alternatives"]:
        assert set(alt) == {"q", "tau", "cost"} and len(alt["q"]) == model.nq
    assert cli.main(["solve", str(path)]) == 0
    assert "alternative 1: cost " in capsys.readouterr().out
