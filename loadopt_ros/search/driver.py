"""The solve driver: the projected start, then one search per null-space case, then the report.

See ``loadopt_ros.search`` for the algorithm.
"""

import time
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .. import objectives
from ..arrays import ArrayLike, Floats, Rows, Vector
from ..exceptions import InvalidTask
from ..result import SolveResult, Status
from ..task import LoadTask
from . import collision_hooks
from .problem import BudgetExceeded, Problem, null_space, wrapped_diff
from .multistart import search_multistart
from .refine import refine
from .seeding import branch_points, flip_seeds, flip_triples, ik_solutions
from .settings import DEFAULT, REFERENCE, SearchSettings
from .tiebreak import Candidates, alternatives, choose
from .tracing import Trace, curve_minima, trace_branches, trace_self_motion
from .unreachable import blocking_note, unreachable_message

if TYPE_CHECKING:
    from ..manifold import Projection
    from ..model import RobotModel


def finish(
    prob: Optional[Problem],
    model: "RobotModel",
    task: LoadTask,
    status: Status,
    message: str,
    q: Optional[ArrayLike],
    q_init: Optional[Vector],
    c_init: float,
    t_start: float,
    self_motion: Optional[Dict[str, Any]] = None,
) -> SolveResult:
    """Returns the SolveResult of a search that ends at ``q`` (None: no configuration) from the
    projected start ``q_init`` of cost ``c_init``. The report's own evaluation is not the search's:
    it is neither capped nor counted in ``evaluations``."""
    n_search = prob.evaluations if prob else 0
    if prob:
        prob.cap_armed = False
    res = SolveResult(status=status, message=message, joint_names=list(model.joint_names))
    if q is not None:
        assert prob is not None, "a configuration comes from a problem"
        # periodic joints: the admissible copy nearest the start (equal cost; one answer)
        q = model.wrap(prob.man.to_box(q, ref=q_init))
        e, J, G, a = prob.point(q)
        tau = G + a
        res.q, res.tau = q, tau
        res.cost = prob.cost_of(G, a)
        res.initial_cost = c_init
        T = model.effort_limit
        with np.errstate(invalid="ignore", divide="ignore"):
            res.utilization = np.where(np.isfinite(T), np.abs(tau) / T, np.nan)
        res.exceeds_limits = bool(np.any(np.isfinite(T) & (np.abs(tau) > T)))
        if np.any(task.wrench != 0):
            res.force_scale = max(0.0, objectives.force_scale(G, a, prob.weights, T))
        res.pose_error = prob.man.residual(e)
        res.q_initial = None if q_init is None else model.wrap(q_init)
        if prob.worst[1] is not None:
            res.worst_cost, res.q_worst = (
                float(prob.worst[0]),
                model.wrap(prob.man.to_box(prob.worst[1], ref=q)),
            )
        else:
            res.worst_cost, res.q_worst = res.cost, q
        if np.isfinite(c_init) and abs(c_init) > 1e-12:
            res.reduction = float(100.0 * (c_init - res.cost) / abs(c_init))
        res.self_motion = self_motion
    res.solve_time = time.perf_counter() - t_start
    res.evaluations = n_search
    return res


def status_and_message(
    res_exceeds: bool, out_of_time: bool, objective: str, cost: float, init: float
) -> Tuple[Status, str]:
    """Returns (Status, message) of a finished search (costs in the objective's unit)."""
    parts = [objectives.get(objective).summary(cost, init)]
    if res_exceeds:
        st = Status.EFFORT_LIMIT_EXCEEDED
        parts.insert(0, "best configuration still exceeds an effort limit")
        if out_of_time:
            parts.append("the time budget also ran out")
    elif out_of_time:
        st = Status.TIME_BUDGET_REACHED
        parts.insert(0, "time budget reached; best so far")
    else:
        st = Status.SUCCESS
        parts.insert(0, "best configuration found")
    return st, ": ".join(parts[:1]) + ("; " + "; ".join(parts[1:]) if len(parts) > 1 else "")


def self_motion_dict(S: Floats, Q: Rows, C: Floats) -> Dict[str, Any]:
    """Returns the load along a traced self-motion as plain lists (``SolveResult.self_motion``)."""
    return {
        "s": [float(v) for v in S],
        "cost": [float(v) for v in C],
        "q": [[float(x) for x in q] for q in Q],
    }


class Incumbent:
    """The best admissible configuration so far; a candidate replaces it only when it is lower by
    more than 1e-12 (ties keep the earlier one). ``kept``: every admissible point considered, for
    the tie-break and the alternatives (search/tiebreak.py); ``optimum`` marks local optima."""

    def __init__(self, q: Vector, c: float) -> None:
        self.q, self.c = q.copy(), c
        self.kept = Candidates()

    def consider(self, q: ArrayLike, c: float, ok: bool, optimum: bool = False) -> None:
        """Returns None; keeps an admissible q (rad | m) and takes it when lower by > 1e-12."""
        if ok:
            self.kept.add(q, c, optimum)
        if ok and c < self.c - 1e-12:
            self.q, self.c = np.array(q), c

    def consider_optimum(self, q: ArrayLike, c: float, ok: bool) -> None:
        """Returns None; ``consider`` for a local optimum."""
        self.consider(q, c, ok, optimum=True)


class _Search:
    """What the stages of one solve share: the problem, settings, seeds and the incumbent."""

    def __init__(
        self, model: "RobotModel", task: LoadTask, cfg: SearchSettings, t_start: float
    ) -> None:
        self.model, self.task, self.cfg = model, task, cfg
        deadline = t_start + max(task.time_budget, cfg.min_budget)
        self.prob = Problem(model, task, deadline, cfg.max_evaluations)
        self.man = self.prob.man
        if collision_hooks.active(self.man):
            self.cfg = cfg = collision_hooks.search_settings(cfg)
        self.rng = np.random.default_rng(cfg.seed)
        n_all = max(cfg.n_seeds, cfg.n_seeds_multistart)
        seeds = self.rng.uniform(self.man.seed_lo, self.man.seed_hi, size=(n_all, self.prob.n))
        self.seeds, self.extra_seeds = seeds[: cfg.n_seeds], seeds[cfg.n_seeds :]
        self.best: Optional[Incumbent] = None  # once the start is projected

    @property
    def incumbent(self) -> Incumbent:
        """Returns ``best``, the incumbent (set once the start is projected)."""
        assert self.best is not None
        return self.best

    def distinct(self, q: Vector, others: Sequence[Vector], radius: float = 1e-2) -> bool:
        """q is farther than ``radius`` (rad | m, periodic joints wrapped) from every other:
        all distances at once; one within 1e-9 relative of ``radius`` (where the batch's
        rounding could decide) is taken again one by one, so the answer is that of the
        one-by-one norms."""
        if len(others) < 2:
            return all(np.linalg.norm(wrapped_diff(self.man, q, x)) > radius for x in others)
        D = wrapped_diff(self.man, q, np.asarray(others))
        dist = np.sqrt(np.einsum("ij,ij->i", D, D))
        if np.any(dist <= radius * (1.0 - 1e-9)):
            return False
        close = np.flatnonzero(~(dist > radius * (1.0 + 1e-9)))  # and NaN
        return all(
            np.linalg.norm(wrapped_diff(self.man, q, others[int(i)])) > radius for i in close
        )


def _project_start(
    sr: _Search, q_start: Vector
) -> Tuple[Vector, bool, List[Vector], "Projection"]:
    """(q0, ok, sols, first): the start projected by IK; if that fails, the admissible IK solution
    of the seeds closest to the start (``sols``: the seeds' solutions, reused by the search;
    ``first``: the start's own projection, for the collision report)."""
    prob, man = sr.prob, sr.man
    first = man.project(q_start)
    q0, _, _, ok = first
    sols = []
    try:
        if not ok:
            sols = ik_solutions(prob, sr.seeds)
            if not sols:
                sols = _random_seed_solution(sr)
            if not sols:
                sols = _off_collision(sr)
            if sols:
                q0 = min(sols, key=lambda x: np.linalg.norm(wrapped_diff(man, x, q_start)))
                ok = True
    except BudgetExceeded:
        pass
    return q0, ok, sols, first


def _random_seed_solution(sr: _Search) -> List[Vector]:
    """A last, wider try before declaring the pose unreachable: [the first admissible IK
    solution from 4 * n_seeds uniform random seeds], or [] when none projects. Raises
    BudgetExceeded when the budget runs out."""
    prob, man, cfg = sr.prob, sr.man, sr.cfg
    for s in sr.rng.uniform(man.seed_lo, man.seed_hi, size=(4 * cfg.n_seeds, prob.n)):
        prob.check_time()
        qs, _, _, oks = man.project(s)
        if oks:
            return [qs]
    return []


def _off_collision(sr: _Search, n_curves: int = 4) -> List[Vector]:
    """Admissible points on the self-motions of IK solutions that hold the pose but collide
    (a colliding start and colliding seeds: the branches' collision-free pieces); [] if none."""
    out = []
    for q in collision_hooks.pose_solutions(sr.man, sr.seeds)[:n_curves]:
        tr = trace_self_motion(
            sr.prob, q, sr.cfg.trace_step, sr.cfg.max_trace_steps, fine=sr.cfg.colliding_step
        )
        out += [tr.Q[i] for i in np.flatnonzero(tr.OK)]
        if out:
            break
    return out


def _configuration_independent(sr: _Search, q0: Vector, c0: float, t_start: float) -> SolveResult:
    """Purely prismatic robots: J and G are constant, every configuration loads the same."""
    res = finish(
        sr.prob,
        sr.model,
        sr.task,
        Status.CONFIGURATION_INDEPENDENT,
        "the loads do not depend on the configuration here",
        q0,
        q0,
        c0,
        t_start,
    )
    res.reduction = 0.0
    if res.exceeds_limits:
        res.message += " (and they exceed an effort limit)"
    res.self_motion = self_motion_dict([0.0], [q0], [c0])
    return res


def _search_one_dimensional(sr: _Search, curves: List[Trace], sols: List[Vector]) -> None:
    """d = 1: trace every branch found from random IK seeds and (on robots with flip triples)
    branch-neighbour seeds, then refine the best discrete minima along all curves."""
    prob, cfg, consider = sr.prob, sr.cfg, sr.incumbent.consider
    # robots with flip triples: fewer random seeds, then branch-neighbour seeds from the branches
    # found, for at most flip_rounds rounds while they find new branches
    subsets = flip_triples(sr.model) if cfg.flip_points else []
    n_random = cfg.n_seeds_1d if (subsets and cfg.n_seeds_1d) else cfg.n_seeds
    trace_branches(prob, curves, sols + branch_points(sr.prob, sr.seeds[:n_random]), cfg, consider)
    done = 0
    for _ in range(cfg.flip_rounds if subsets else 0):
        k = len(curves)
        flips = flip_seeds(prob, curves[done:], cfg.flip_points, subsets)
        trace_branches(prob, curves, branch_points(sr.prob, flips, cfg.flip_iter), cfg, consider)
        done = k
        if len(curves) == k:
            break
    cands = []
    for tr in curves:
        minima = curve_minima(tr.S, tr.C, tr.OK)
        for i in minima:  # discrete minima along the branches: local optima there
            sr.incumbent.kept.add(tr.Q[i], tr.C[i], optimum=True)
        cands += [(tr.C[i], tr.Q[i]) for i in minima[: cfg.n_refine]]
    cands.sort(key=lambda x: x[0])
    for _, qc in cands[: cfg.n_refine]:
        prob.check_time()
        sr.incumbent.consider_optimum(*refine(prob, qc, cfg.slsqp_iter))


def _search_isolated(sr: _Search, sols: List[Vector]) -> None:
    """d = 0 without bounded components: the isolated IK solutions are compared."""
    for qs in sols:
        c, _, _, oks = sr.prob.evaluate(qs)
        sr.incumbent.consider_optimum(qs, c, oks)


def _search(sr: _Search, q0: Vector, c0: float, sols: List[Vector]) -> Optional[Dict[str, Any]]:
    """The global search from the projected start q0: the start's self-motion, then the search
    for the null-space dimension d. Returns the start's self-motion (for plots) or None."""
    prob, man, cfg = sr.prob, sr.man, sr.cfg
    sr.best = Incumbent(q0, c0)
    _, Jf, _ = prob.held_jacobian(q0)
    d = null_space(Jf, prob.n).shape[0]
    self_motion = None
    prob.cap_armed = True  # SearchSettings.max_evaluations counts from here
    try:
        # the self-motion through the start (for plots; for d = 1 also the start's branch)
        tr = trace_self_motion(
            prob,
            q0,
            cfg.trace_step,
            cfg.max_trace_steps if d == 1 else 40,
            fine=cfg.colliding_step,
        )
        self_motion = self_motion_dict(tr.S, tr.Q, tr.C)
        for qq, cc, oo in zip(tr.Q, tr.C, tr.OK):
            sr.incumbent.consider(qq, cc, oo)
        if d == 1 and man.bounded.size == 0:
            _search_one_dimensional(sr, [tr], sols)
        else:
            sols = sols + ik_solutions(prob, sr.seeds)
            if d == 0 and man.bounded.size == 0:
                _search_isolated(sr, sols)
            else:
                search_multistart(sr, q0, sols)
    except BudgetExceeded:
        pass
    return self_motion


def solve(
    model: "RobotModel",
    task: LoadTask,
    reference: bool = False,
    settings: Optional[SearchSettings] = None,
) -> SolveResult:
    """Returns the ``SolveResult`` of the globally least-load configuration for ``task`` on
    ``model`` (see the package docstring). ``reference``: the brute-force settings ``REFERENCE``;
    ``settings`` overrides both. The answer names the joints the model holds
    (``RobotModel.held_joints``). The model's collision model is built (once per model) before the
    budget starts, as the node builds it with the model."""
    if getattr(task, "collision", False):
        model.collision_model()
    t_start = time.perf_counter()
    cfg = settings or (REFERENCE if reference else DEFAULT)
    if not isinstance(task, LoadTask):
        raise InvalidTask(f"task must be a LoadTask, got {type(task).__name__}")
    res = _solve(model, task, cfg, t_start)
    collision_hooks.mark_checked(model, task, res)
    held = getattr(model, "held_joints", None) or {}
    if held:
        res.held_joints = dict(held)
        res.message = held_note(res.message, model)
    return res


def held_note(message: str, model: "RobotModel") -> str:
    """Returns ``message`` with the held joints named (the joints off the chain / group, at which
    value, rad | m), shortened past 8 names."""
    held = model.held_joints
    names = [f"{n} {v:.4g}" for n, v in list(held.items())[:8]]
    more = f" and {len(held) - 8} more" if len(held) > 8 else ""
    what = f"group {model.group!r}" if model.group else "the chain base_frame -> tcp_frame"
    note = f"held (not in {what}): {', '.join(names)}{more}"
    return f"{message}; {note}" if message else note


def _solve(
    model: "RobotModel", task: LoadTask, cfg: SearchSettings, t_start: float
) -> SolveResult:
    sr = _Search(model, task, cfg, t_start)
    q_start = model.neutral() if task.q_init is None else model.check_q(task.q_init, "q_init")
    q0, ok, sols, first = _project_start(sr, q_start)
    if not ok:
        res = collision_hooks.no_admissible_result(sr.man, sr.seeds, t_start)
        if res is not None:
            return res
        msg = unreachable_message(task, sr.prob) + blocking_note(sr.man, sr.seeds)
        return finish(sr.prob, model, task, Status.UNREACHABLE, msg, None, None, np.nan, t_start)
    c0, _, _, _ = sr.prob.evaluate(q0)
    if all(t == "prismatic" for t in model.joint_types):
        res = _configuration_independent(sr, q0, c0, t_start)
        collision_hooks.report(sr.man, res, first)
        return res
    self_motion = _search(sr, q0, c0, sols)
    sr.prob.cap_armed = False
    best = sr.best
    assert best is not None  # set with the projected start
    answer = choose(sr.prob, best.kept, best.q, best.c, q0)  # equal-cost optima: tiebreak.py
    res = finish(sr.prob, model, task, Status.SUCCESS, "", answer, q0, c0, t_start, self_motion)
    res.status, res.message = status_and_message(
        res.exceeds_limits, sr.prob.out_of_time, task.objective, res.cost, c0
    )
    collision_hooks.report(sr.man, res, first)
    assert res.q is not None  # finish sets it for a configuration
    res.alternatives = alternatives(sr.prob, best.kept, res.q, task.max_alternatives)
    return res
