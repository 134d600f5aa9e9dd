"""``solve_path(model, path_task) -> PathResult``: one consistent least-load joint path.

Method (deterministic: one fixed RNG stream, fixed order):

1. Per waypoint, candidates (``candidates.py``, sources and order in ``settings.py``): the IK
   follower's point, the previous waypoint's candidates projected, and at trace waypoints every
   self-motion branch (sampled held poses for free mask components), admissible ones only,
   duplicates removed.
2. The layered graph (``graph.py``): edges within ``max_joint_step`` per joint, the least path
   objective (``sum`` or ``max``) by forward dynamic programming, layer by layer.
3. The continuous refinement of the chosen path (``refine.py``): each waypoint re-optimised
   inside its neighbours' step box.

The follower's points are candidates and the follower's steps are edges, so when the follower
reaches every waypoint the DP path costs at most the follower's, and the refinement never raises
a waypoint's cost.

Hooks for a front end (the CLI bar, a ROS action): ``progress(Progress)`` after every waypoint,
every refined waypoint and at the end; ``cancel() -> bool`` checked before every waypoint and
every refined waypoint (True: stop and return the best connected path so far, status CANCELLED,
possibly a prefix). The time budget ``path_task.template.time_budget`` (s): past it no more
branches are traced and the refinement stops; the path is completed from the projected
candidates (status TIME_BUDGET_REACHED). The search stops ``complete_s_per_waypoint``
(settings.py) per waypoint before the budget, so that the completion, which then projects only
the ``after_budget_candidates`` best ends, fits in it; should the budget itself pass, the path
stops at the waypoint reached and the best connected prefix is returned (TIME_BUDGET_REACHED,
``complete`` false): the budget holds whatever the number of waypoints (docs/path.md "Time
budget").
"""

import time
from dataclasses import replace
from typing import TYPE_CHECKING, Callable, Dict, List, Optional, Tuple

import numpy as np
import pinocchio as pin

from .. import joints
from ..arrays import Mask, Matrix, Vector

from ..exceptions import InvalidTask
from ..constraints.pair_distances import PairDistances
from ..search.driver import held_note
from ..search.problem import Problem
from .basins import basin_points
from .candidates import Candidates, dedupe, trace_points
from .follower import follow_step
from .graph import LayeredGraph, gap_message
from .refine import refine_path
from .report import (
    PathResult,
    PathStatus,
    Progress,
    cut_short,
    largest_step,
    path_objective,
    step_matrix,
    unreachable_message,
)
from .second_opinion import second_opinion
from .settings import DEFAULT_PATH, PathSettings
from .spec import PathTask
from .turns import modular_unique, real_candidates

if TYPE_CHECKING:
    from ..collision import PairSet
    from ..manifold import TaskManifold
    from ..model import RobotModel
    from ..task import LoadTask

Cancel = Callable[[], bool]
ProgressCallback = Callable[[Progress], None]
Stop = Tuple[PathStatus, str]  # a stop's status and message


class _PathSearch:
    """What the stages of one path solve share."""

    def __init__(
        self,
        model: "RobotModel",
        pt: PathTask,
        cfg: PathSettings,
        cancel: Optional[Cancel],
        progress: Optional[ProgressCallback],
    ) -> None:
        self.t0 = time.perf_counter()
        self.model, self.pt, self.cfg = model, pt, cfg
        reserve = pt.n * cfg.complete_s_per_waypoint  # the completion's share of the budget
        self.deadline = self.t0 + max(
            0.0, pt.template.time_budget - reserve
        )  # tracing, refinement
        self.hard_deadline = (
            self.t0 + pt.template.time_budget
        )  # past it: the prefix reached so far
        self.cancel: Cancel = cancel or (lambda: False)
        self.progress: ProgressCallback = progress or (lambda p: None)
        self.rng = np.random.default_rng(cfg.seed)
        step = pt.max_joint_step
        assert step is not None  # PathTask.validate sets it
        self.step: Vector = step
        self.h = cfg.trace_step
        self.probs: List[Problem] = []
        self.costs: List[Vector] = []
        # per waypoint: which candidates are basin points or their projections (basins.py)
        self.basin: List[Mask] = []
        self.from_basins: Matrix = np.zeros((0, model.nq))  # this waypoint's projections of them
        q0 = model.neutral() if pt.q_start is None else model.check_q(pt.q_start, "q_start")
        self.follower = [q0]  # the follower's configurations (the start first)
        self.follower_costs: List[float] = []
        self.out_of_time = False
        self.graph: Optional[LayeredGraph] = None
        self.pair_sets: Dict[
            tuple, "PairSet"
        ] = {}  # (constraint class, margin, obstacle ids) -> the shared PairSet

    @property
    def layers(self) -> LayeredGraph:
        """Returns ``graph``, the layered graph (made with the first waypoint's problem)."""
        assert self.graph is not None
        return self.graph

    def problem(self, task: "LoadTask") -> Problem:
        """Returns waypoint ``task``'s Problem, its distance constraints sharing the first
        waypoint's ``collision.PairSet`` (same pairs, margin and obstacles on every waypoint of a
        path; one thread uses them). A PairSet owns a pinocchio Data and a GeometryData with a
        result per pair (~0.8 MB for yumi_right); one per waypoint kept 0.85 MB per waypoint for
        the whole goal (5000 waypoints: 4.3 GB)."""
        prob = Problem(self.model, task, self.deadline)
        for c in prob.man.constraints:
            if isinstance(c, PairDistances):
                key = (type(c), c.margin, tuple(ob.id for ob in task.obstacles))
                c.pairs = self.pair_sets.setdefault(key, c.pairs)
        return prob

    def elapsed(self) -> float:
        """Returns the time since the solve began (s)."""
        return time.perf_counter() - self.t0

    def time_left(self) -> bool:
        """Returns whether the budget is not spent (once spent, it stays spent:
        ``out_of_time``)."""
        self.out_of_time = self.out_of_time or time.perf_counter() > self.deadline
        return not self.out_of_time

    def _follower_point(self, prob: Problem, i: int) -> Tuple[Matrix, Vector]:
        """The follower's next point as (Q, C) of 0 or 1 rows; the follower stops for good at its
        first failure."""
        if len(self.follower) != i + 1:
            return np.zeros((0, prob.n)), np.zeros(0)
        check = i > 0 or self.pt.connect_start
        st = follow_step(prob.man, self.follower[-1], self.step, check)
        if st.q is None:
            return np.zeros((0, prob.n)), np.zeros(0)
        c = prob.evaluate(st.q)[0]
        self.follower.append(st.q)
        self.follower_costs.append(c)
        return st.q[None], np.array([c])

    def _projected(self, prob: Problem, i: int) -> Tuple[Matrix, Vector]:
        """(Q, C) of the previous waypoint's candidates projected onto this one (admissible)."""
        if i == 0:
            return np.zeros((0, prob.n)), np.zeros(0)
        prev = self.layers.candidates(i - 1)
        if not self.time_left() and len(prev) > self.cfg.after_budget_candidates:
            # the search has stopped: only the ends of the best paths so far go on (bounded time
            # per waypoint whatever the number of candidates traced before)
            V = self.layers.labels[-1].V
            prev = prev[np.argsort(V, kind="stable")[: self.cfg.after_budget_candidates]]
        prev = modular_unique(prob.man, prev)  # copies project alike
        proj = prob.man.project_many(prev, self.cfg.propagate_iter)
        rows = [p for p in proj if p.ok]
        Q = np.array([p.q for p in rows]).reshape(-1, prob.n)
        if self.basin and self.basin[-1].any():  # the basin points' line (second_opinion.py)
            old = self.layers.candidates(i - 1)[self.basin[-1]]
            mine = _rows_of(prob.man, prev, old)[[p.ok for p in proj]]
            self.from_basins = Q[mine]
        return Q, np.array([_admissible_cost(prob, p.q, p.J) for p in rows])

    def candidates(self, prob: Problem, i: int) -> Candidates:
        """Returns waypoint i's admissible, distinct candidates in source order."""
        cfg = self.cfg
        self.from_basins = np.zeros((0, prob.n))
        parts = [self._follower_point(prob, i), self._projected(prob, i)]
        # the previous candidates as projected: one per class modulo a turn (copies alike)
        n_prev = len(modular_unique(prob.man, self.layers.candidates(i - 1))) if i > 0 else 0
        lost = len(parts[1][1]) < 0.5 * n_prev
        traced = i == 0 or i % cfg.retrace_every == 0 or i == self.pt.n - 1 or lost
        if traced and self.time_left():
            known = np.vstack([p[0] for p in parts])
            tcfg = replace(cfg, n_seeds=cfg.n_seeds_first) if i == 0 else cfg
            parts.append(trace_points(prob, known, tcfg, self.h, self.rng, self.deadline))
        Q, C = np.vstack([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
        if len(C) == 0:  # a last, wider try before calling the waypoint unreachable
            wide = replace(cfg, n_seeds=cfg.unreachable_seeds)
            Q, C = trace_points(prob, Q, wide, self.h, self.rng, self.hard_deadline)
            traced = True
        B = np.zeros((0, prob.n)), np.zeros(0)
        if cfg.basin_points > 0 and len(C):
            B = basin_points(
                prob,
                Q,
                C,
                self.h,
                cfg.basin_points,
                cfg.basin_within,
                cfg.basin_step,
                cfg.propagate_iter,
                _admissible_cost,
            )
            Q, C = np.vstack([Q, B[0]]), np.concatenate([C, B[1]])
        # duplicates modulo a turn first (bounded memory), then the real copies (turns.py)
        keep = dedupe(Q, cfg.dedupe * self.h, prob.man.periodic, cfg.max_candidates)
        prev = self.layers.Q[-1] if self.layers.Q else None
        Q, C = real_candidates(prob.man, Q[keep], C[keep], prev, self.pt.q_start, self.step)
        keep = dedupe(Q, cfg.dedupe * self.h, prob.man.continuous, cfg.max_candidates)
        line = _rows_of(prob.man, Q[keep], np.vstack([self.from_basins, B[0]]))
        return Candidates(Q[keep], C[keep], traced, line)


def _rows_of(man: "TaskManifold", Q: Matrix, B: Matrix) -> Mask:
    """Returns which rows of Q are rows of B (modulo whole turns on the periodic joints: the
    copies ``real_candidates`` made of them)."""
    if len(B) == 0 or len(Q) == 0:
        return np.zeros(len(Q), dtype=bool)
    d = joints.steps(Q[:, None, :], B[None, :, :], man.periodic)  # whole turns off, periodic
    return np.any(np.max(np.abs(d), axis=2) <= 1e-9, axis=1)


def _admissible_cost(prob: Problem, q: Vector, J: Matrix) -> float:
    """Returns ``Problem.cost_at``'s cost at q (rad | m) whose TCP Jacobian J is known and which
    ``project_many`` already found admissible: the same cost, counted and recorded alike, without
    checking the constraints (collision) a second time."""
    qp = q if prob.model.plain_layout else prob.model.to_pinocchio(q)
    G = pin.computeGeneralizedGravity(prob.pm, prob.pd, qp)
    c = prob.cost_of(G, prob.w.dot(J))
    prob.evaluations += 1
    prob.record(q, c)
    return c


def _continuous(sr: _PathSearch, Q: Matrix) -> Matrix:
    """The joint path with each continuous joint unwrapped next to its predecessor (so the
    trajectory has no 2 pi jumps). Multi-turn joints keep the real values the graph chose (within
    their limits); moving them by a turn would change the path's steps."""
    Q = np.array(Q, dtype=float)
    c = sr.probs[0].man.continuous if sr.probs else sr.model.continuous
    if not c.any():
        return Q
    ref = sr.pt.q_start
    for i in range(len(Q)):
        if ref is not None:
            Q[i, c] = ref[c] + step_matrix(Q[i], ref, c)[c]
        ref = Q[i]
    return Q


def _report(
    sr: _PathSearch, Q: Optional[Matrix], status: PathStatus, message: str, complete: bool
) -> PathResult:
    """The PathResult of the joint path Q (k x n) over the first k waypoints."""
    model, pt = sr.model, sr.pt
    if model.held_joints:
        message = held_note(message, model)
    res = PathResult(status, message, list(model.joint_names), pt.n)
    res.held_joints = dict(model.held_joints)
    res.path_objective, res.max_joint_step = pt.path_objective, sr.step.copy()
    res.candidates = [len(c) for c in sr.costs]
    fc = sr.follower_costs
    res.follower_cost = path_objective(fc, pt.path_objective) if len(fc) == pt.n else np.nan
    res.solve_time_s = sr.elapsed()
    if Q is None or len(Q) == 0:
        return res
    Q = _continuous(sr, Q)
    T = model.effort_limit
    tau, costs = np.empty_like(Q), np.empty(len(Q))
    for i, q in enumerate(Q):
        _, _, G, a = sr.probs[i].point(q)
        tau[i], costs[i] = G + a, sr.probs[i].cost_of(G, a)
    res.q, res.tau, res.costs, res.complete = Q, tau, costs, complete
    with np.errstate(invalid="ignore", divide="ignore"):
        res.utilization = np.where(np.isfinite(T), np.abs(tau) / T, np.nan)
    res.exceeds_limits = bool(np.any(np.isfinite(T) & (np.abs(tau) > T)))
    res.path_cost = path_objective(costs, pt.path_objective)
    res.worst_waypoint = int(np.argmax(costs))
    res.worst_cost = float(costs[res.worst_waypoint])
    res.step = largest_step(Q, sr.model.continuous)  # the executed motion: real steps
    res.solve_time_s = sr.elapsed()
    return res


def _dp_path(sr: _PathSearch) -> Tuple[Matrix, Vector]:
    """The best connected path over the layers so far (k x n) and its DP path objective."""
    idx = sr.layers.path()
    Q = np.array([sr.layers.candidates(i)[j] for i, j in enumerate(idx)])
    C = np.array([sr.costs[i][j] for i, j in enumerate(idx)])
    return Q, C


def _build_layers(sr: _PathSearch) -> Optional[Stop]:
    """Steps 1-2 over every waypoint. Returns None when done, else (status, message) of a stop."""
    pt = sr.pt
    for i, task in enumerate(pt.tasks):
        if sr.cancel():
            return PathStatus.CANCELLED, f"cancelled after {i} of {pt.n} waypoints"
        if i > 0 and time.perf_counter() > sr.hard_deadline:
            sr.out_of_time = True
            return PathStatus.TIME_BUDGET_REACHED, (
                f"time budget spent after {i} of {pt.n} waypoints: the path is the best "
                "connected prefix (a complete path needs a larger time_budget)"
            )
        prob = sr.problem(task)
        if sr.graph is None:
            start = pt.q_start if pt.connect_start else None
            man = prob.man
            sr.graph = LayeredGraph(
                sr.step, man.continuous, pt.path_objective, start, man.multi_turn
            )
        cand = sr.candidates(prob, i)
        if len(cand.C) == 0:
            if _search_cut(sr):
                return cut_short(i, pt.n, "no admissible configuration of it found in time")
            return PathStatus.UNREACHABLE, unreachable_message(i, pt.n, task)
        gap = sr.layers.add(cand.Q, cand.C)
        if gap is not None:
            if _search_cut(sr):
                return cut_short(i, pt.n, gap_message(i - 1, sr.model, gap, sr.step))
            return PathStatus.NO_CONNECTION, gap_message(i - 1, sr.model, gap, sr.step)
        sr.probs.append(prob)
        sr.costs.append(cand.C)
        sr.basin.append(np.zeros(len(cand.C), bool) if cand.basin is None else cand.basin)
        best = sr.layers.best()[1]
        sr.progress(Progress(i + 1, pt.n, best, sr.elapsed(), "candidates"))
    return None


def _search_cut(sr: _PathSearch) -> bool:
    """Returns whether the budget's search deadline has passed: a waypoint's candidates were then
    searched in part only, so neither "unreachable" nor "no connection" is established."""
    sr.out_of_time = sr.out_of_time or time.perf_counter() > sr.deadline
    return sr.out_of_time


def _summary(res: PathResult, model: "RobotModel") -> str:
    """The message of a finished path."""
    parts = [f"{res.path_objective} of the waypoint costs {res.path_cost:.6g}"]
    if np.isfinite(res.follower_cost):
        parts.append(f"IK follower from the start {res.follower_cost:.6g}")
    parts.append(f"worst waypoint {res.worst_waypoint + 1} ({res.worst_cost:.6g})")
    if res.step is not None:
        unit = "m" if model.joint_types[res.step.joint] == "prismatic" else "rad"
        parts.append(
            f"largest step {res.step.size:.3g} {unit} on joint {res.step.joint + 1} "
            f"({model.joint_names[res.step.joint]}) between waypoints {res.step.at + 1} and "
            f"{res.step.at + 2}"
        )
    return "; ".join(parts)


def _over_step(res: PathResult, model: "RobotModel") -> Optional[Stop]:
    """(NO_CONNECTION, head) when a real step of the path exceeds max_joint_step, else None: a
    guard, since every edge and refined waypoint is within it."""
    assert res.max_joint_step is not None  # _report sets it
    if res.step is None or res.step.size <= res.max_joint_step[res.step.joint] * (1 + 1e-9):
        return None
    j, at = res.step.joint, res.step.at
    return PathStatus.NO_CONNECTION, (
        f"the path steps {res.step.size:.3g} on joint {j + 1} ({model.joint_names[j]}) between "
        f"waypoints {at + 1} and {at + 2}, more than max_joint_step "
        f"{res.max_joint_step[j]:.3g}: "
    )


def _final_status(sr: _PathSearch, res: PathResult) -> Stop:
    over = _over_step(res, sr.model)
    if over is not None:
        return over
    if res.exceeds_limits:
        return PathStatus.EFFORT_LIMIT_EXCEEDED, "a waypoint still exceeds an effort limit: "
    if sr.out_of_time:
        return PathStatus.TIME_BUDGET_REACHED, "time budget reached (no refinement/tracing): "
    return PathStatus.SUCCESS, "least-load path found: "


def solve_path(
    model: "RobotModel",
    path_task: PathTask,
    settings: Optional[PathSettings] = None,
    progress: Optional[ProgressCallback] = None,
    cancel: Optional[Cancel] = None,
) -> PathResult:
    """Returns the ``PathResult`` of the least-load joint path for ``path_task`` on ``model``
    (module docstring). Raises InvalidTask for a bad task; every other outcome is a PathResult with
    its status."""
    if not isinstance(path_task, PathTask):
        raise InvalidTask(f"path_task must be a PathTask, got {type(path_task).__name__}")
    path_task.validate(model)
    sr = _PathSearch(model, path_task, settings or DEFAULT_PATH, cancel, progress)
    stop = _build_layers(sr)
    if stop is not None and stop[0] not in (PathStatus.CANCELLED, PathStatus.TIME_BUDGET_REACHED):
        return _report(sr, None, stop[0], stop[1], False)
    if sr.graph is None or sr.graph.n_waypoints == 0:
        assert stop is not None  # every waypoint added: a graph with layers
        return _report(sr, None, stop[0], stop[1] + "; no path yet", False)
    Q, C = _dp_path(sr)
    dp_cost = path_objective(C, path_task.path_objective)
    if stop is None and sr.time_left():
        start = path_task.q_start if path_task.connect_start else None

        def halt() -> bool:
            return sr.cancel() or not sr.time_left()

        def done(i: int) -> None:
            cost = path_objective(C, path_task.path_objective)
            sr.progress(Progress(i + 1, path_task.n, cost, sr.elapsed(), "refine"))

        refine_path(sr.probs, Q, C, sr.step, sr.cfg, halt, start, done)
        Q, C = second_opinion(sr, Q, C, start, halt)
        if sr.cancel():
            stop = (PathStatus.CANCELLED, "cancelled during the refinement")
    res = _report(sr, Q, PathStatus.SUCCESS, "", len(Q) == path_task.n)
    res.dp_cost = dp_cost
    status, head = stop if stop is not None else _final_status(sr, res)
    res.status, res.message = status, (head + ": " if stop else head) + _summary(res, model)
    res.message = held_note(res.message, model) if model.held_joints else res.message
    sr.progress(Progress(len(Q), path_task.n, res.path_cost, sr.elapsed(), "done"))
    return res
