"""The solve driver: the projected start, then one search per null-space case, then the report.

See ``loadopt_ros.search`` for the algorithm.
"""

import time

import numpy as np

from .. import objectives
from ..exceptions import InvalidTask
from ..result import SolveResult, Status
from ..task import LoadTask
from .problem import BudgetExceeded, Problem, null_space, wrapped_diff
from .refine import refine
from .seeding import flip_seeds, flip_triples, held_pose_minima, ik_solutions
from .settings import DEFAULT, REFERENCE, SearchSettings
from .tracing import curve_minima, trace_branches, trace_self_motion


def finish(prob, model, task, status, message, q, q_init, c_init, t_start, self_motion=None):
    res = SolveResult(status=status, message=message, joint_names=list(model.joint_names))
    res.evaluations = prob.evaluations if prob else 0
    if q is not None:
        # periodic joints: the admissible copy nearest the start (equal cost; replay needs one
        # answer)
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
    res.solve_time_s = time.perf_counter() - t_start
    res.evaluations = prob.evaluations if prob else 0
    return res


def status_and_message(res_exceeds, out_of_time, objective, cost, init):
    parts = []
    if objective == "force":
        parts.append(f"force scale {-cost:.6g} (start {-init:.6g})")
    else:
        parts.append(f"{objective} cost {cost:.6g} (start {init:.6g})")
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


def self_motion_dict(S, Q, C):
    return {
        "s": [float(v) for v in S],
        "cost": [float(v) for v in C],
        "q": [[float(x) for x in q] for q in Q],
    }


def solve(
    model, task: LoadTask, reference: bool = False, settings: SearchSettings = None
) -> SolveResult:
    """Globally least-load configuration for ``task`` on ``model`` (see the module docstring)."""
    t_start = time.perf_counter()
    cfg = settings or (REFERENCE if reference else DEFAULT)
    if not isinstance(task, LoadTask):
        raise InvalidTask(f"task must be a LoadTask, got {type(task).__name__}")
    budget = max(task.time_budget, cfg.min_budget)
    prob = Problem(model, task, t_start + budget)
    man = prob.man
    q_start = model.neutral() if task.q_init is None else model.check_q(task.q_init, "q_init")
    rng = np.random.default_rng(cfg.seed)
    seeds = rng.uniform(
        man.seed_lo, man.seed_hi, size=(max(cfg.n_seeds, cfg.n_seeds_multistart), prob.n)
    )
    seeds, extra_seeds = seeds[: cfg.n_seeds], seeds[cfg.n_seeds :]

    # 1. projected start
    q0, _, _, ok = man.project(q_start)
    sols = []
    try:
        if not ok:
            sols = ik_solutions(prob, seeds)
            if not sols:
                # a last, wider try before declaring the pose unreachable
                for s in rng.uniform(man.seed_lo, man.seed_hi, size=(4 * cfg.n_seeds, prob.n)):
                    prob.check_time()
                    qs, _, _, oks = man.project(s)
                    if oks:
                        sols.append(qs)
                        break
            if sols:
                q0 = min(sols, key=lambda x: np.linalg.norm(wrapped_diff(man, x, q_start)))
                ok = True
    except BudgetExceeded:
        pass
    if not ok:
        fl = lambda a: [round(float(x), 6) for x in a]  # noqa: E731
        msg = (
            f"no admissible configuration holds the pose (position {fl(task.position)}, "
            f"orientation {fl(task.orientation)}, fixed_axes {[int(x) for x in task.fixed_axes]}) "
            f"within the joint limits minus zeta1 = {task.zeta1}"
            + (f" and sigma_min >= zeta2 = {task.zeta2}" if task.zeta2 > 0 else "")
            + (": the time budget ran out" if prob.out_of_time else "")
        )
        return finish(prob, model, task, Status.UNREACHABLE, msg, None, None, np.nan, t_start)
    c0, _, _, _ = prob.evaluate(q0)

    # configuration independence: purely prismatic robots (J and G constant)
    if all(t == "prismatic" for t in model.joint_types):
        res = finish(
            prob,
            model,
            task,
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

    best_q, best_c = q0.copy(), c0
    _, Jf, _ = prob.held_jacobian(q0)
    d = null_space(Jf, prob.n).shape[0]
    self_motion = None

    def consider(q, c, ok_):
        nonlocal best_q, best_c
        if ok_ and c < best_c - 1e-12:
            best_q, best_c = np.array(q), c

    try:
        # the self-motion through the start (for plots; for d = 1 also the start's branch)
        S, Q, C, OK = trace_self_motion(
            prob, q0, cfg.trace_step, cfg.max_trace_steps if d == 1 else 40
        )
        self_motion = self_motion_dict(S, Q, C)
        curves = [(S, Q, C, OK)]
        for qq, cc, oo in zip(Q, C, OK):
            consider(qq, cc, oo)
        # 2. IK seeds, 3. per null-space dimension
        if d == 1 and man.bounded.size == 0:
            # robots with flip triples: fewer random seeds, then branch-neighbour seeds from the
            # branches found, for at most flip_rounds rounds while they find new branches
            subsets = flip_triples(model) if cfg.flip_points else []
            n_random = cfg.n_seeds_1d if (subsets and cfg.n_seeds_1d) else cfg.n_seeds
            trace_branches(
                prob, curves, sols + ik_solutions(prob, seeds[:n_random]), cfg, consider
            )
            done = 0
            for _ in range(cfg.flip_rounds if subsets else 0):
                k = len(curves)
                flips = flip_seeds(prob, curves[done:], cfg.flip_points, subsets)
                trace_branches(
                    prob, curves, ik_solutions(prob, flips, max_iter=cfg.flip_iter), cfg, consider
                )
                done = k
                if len(curves) == k:
                    break
            cands = []
            for S_, Q_, C_, OK_ in curves:
                cands += [(C_[i], Q_[i]) for i in curve_minima(S_, C_, OK_)[: cfg.n_refine]]
            cands.sort(key=lambda x: x[0])
            for _, qc in cands[: cfg.n_refine]:
                prob.check_time()
                consider(*refine(prob, qc, cfg.slsqp_iter))
        else:
            sols += ik_solutions(prob, seeds)
            if d == 0 and man.bounded.size == 0:
                for qs in sols:
                    c, _, _, oks = prob.evaluate(qs)
                    consider(qs, c, oks)
            else:
                sols += ik_solutions(prob, extra_seeds)
                starts = [q0]
                if cfg.held_pose_starts:
                    for c, qs in held_pose_minima(prob, q0, seeds, cfg, consider):
                        if len(starts) > cfg.held_pose_starts:
                            break
                        if all(np.linalg.norm(wrapped_diff(man, qs, x)) > 1e-2 for x in starts):
                            starts.append(qs)
                n_starts = len(starts) + cfg.n_multistart - 1
                scored = sorted(((prob.evaluate(qs)[0], qs) for qs in sols), key=lambda x: x[0])
                for c, qs in scored:
                    if len(starts) >= n_starts:
                        break
                    if all(np.linalg.norm(wrapped_diff(man, qs, x)) > 1e-2 for x in starts):
                        starts.append(qs)
                results = []
                for qs in starts:
                    prob.check_time()
                    q_, c_, ok_ = refine(prob, qs, cfg.multistart_iter or cfg.slsqp_iter)
                    consider(q_, c_, ok_)
                    if ok_:
                        results.append((c_, len(results), q_))
                if cfg.multistart_iter:
                    # the best few runs continue to convergence
                    results.sort(key=lambda x: (x[0], x[1]))
                    polish = []
                    for _, _, q_ in results:
                        if len(polish) >= cfg.n_polish:
                            break
                        if all(np.linalg.norm(wrapped_diff(man, q_, x)) > 1e-2 for x in polish):
                            polish.append(q_)
                    for qs in polish:
                        prob.check_time()
                        consider(*refine(prob, qs, cfg.slsqp_iter))
                if cfg.n_hops:
                    # basin hopping from the best point: a random step in the null space of the
                    # held
                    # rows, back onto the manifold, a short SLSQP; a better result becomes the
                    # centre
                    hop_rng = np.random.default_rng(cfg.seed + 1)
                    for _ in range(cfg.n_hops):
                        prob.check_time()
                        _, Jf, _ = prob.held_jacobian(best_q)
                        N = null_space(Jf, prob.n)
                        step = N.T @ hop_rng.normal(
                            scale=cfg.hop_size / np.sqrt(max(N.shape[0], 1)), size=N.shape[0]
                        )
                        qh, _, _, okh = man.project(best_q + step)
                        if not okh:
                            continue
                        c_before = best_c
                        q_, c_, ok_ = refine(prob, qh, cfg.multistart_iter or cfg.slsqp_iter)
                        consider(q_, c_, ok_)
                        if best_c < c_before and cfg.multistart_iter:
                            consider(*refine(prob, best_q, cfg.slsqp_iter))
    except BudgetExceeded:
        pass

    res = finish(prob, model, task, Status.SUCCESS, "", best_q, q0, c0, t_start, self_motion)
    res.status, res.message = status_and_message(
        res.exceeds_limits, prob.out_of_time, task.objective, res.cost, c0
    )
    return res
