"""The d >= 2 search (or bounded components): SLSQP from many starts, the best continued to
convergence (polish), basin hopping from the best point. Called by ``search.driver``.
"""

from typing import TYPE_CHECKING, Any, List, Optional, Tuple

import numpy as np

from .problem import null_space
from .refine import BasinStop, refine
from .seeding import held_pose_minima, ik_solutions

if TYPE_CHECKING:
    from ..arrays import Vector


def _multistart_starts(sr: Any, q0: "Vector", sols: List["Vector"]) -> List["Vector"]:
    """The SLSQP starts of the d >= 2 search: the start, the cost minima of the fully held pose's
    branches, then the best distinct IK solutions."""
    prob, cfg = sr.prob, sr.cfg
    starts = [q0]
    if cfg.held_pose_starts:
        for c, qs in held_pose_minima(prob, q0, sr.seeds, cfg, sr.incumbent.consider):
            if len(starts) > cfg.held_pose_starts:
                break
            if sr.distinct(qs, starts):
                starts.append(qs)
    n_starts = len(starts) + cfg.n_multistart - 1
    scored = sorted(((prob.evaluate(qs)[0], qs) for qs in sols), key=lambda x: x[0])
    for c, qs in scored:
        if len(starts) >= n_starts:
            break
        if sr.distinct(qs, starts):
            starts.append(qs)
    return starts


def _polish(
    sr: Any, results: List[Tuple[float, int, "Vector"]], stop: Optional[BasinStop] = None
) -> None:
    """The best ``n_polish`` distinct short runs continue to convergence (their answers known
    basins of ``stop`` from then on)."""
    results.sort(key=lambda x: (x[0], x[1]))
    polish: List["Vector"] = []
    for _, _, q_ in results:
        if len(polish) >= sr.cfg.n_polish:
            break
        if sr.distinct(q_, polish):
            polish.append(q_)
    for qs in polish:
        sr.prob.check_time()
        q_, c_, ok_ = refine(sr.prob, qs, sr.cfg.slsqp_iter)
        sr.incumbent.consider_optimum(q_, c_, ok_)
        if ok_ and stop is not None:
            stop.add(q_, c_)


def _basin_hops(sr: Any, stop: Optional[BasinStop] = None) -> None:
    """Basin hopping from the best point: a random step in the null space of the held rows, back
    onto the manifold, a short SLSQP; a better result becomes the centre. A hop whose SLSQP
    comes within ``stop``'s radius of a known basin ends there (``BasinStop``)."""
    prob, cfg, best = sr.prob, sr.cfg, sr.incumbent
    hop_rng = np.random.default_rng(cfg.seed + 1)
    for _ in range(cfg.n_hops):
        prob.check_time()
        _, Jf, _ = prob.held_jacobian(best.q)
        N = null_space(Jf, prob.n)
        step = N.T @ hop_rng.normal(
            scale=cfg.hop_size / np.sqrt(max(N.shape[0], 1)), size=N.shape[0]
        )
        qh, _, _, okh = sr.man.project(best.q + step)
        if not okh:
            continue
        c_before = best.c
        q_, c_, ok_ = refine(
            prob, qh, cfg.multistart_iter or cfg.slsqp_iter, stop=stop and stop.reset()
        )
        if stop is not None and stop.fired:
            best.consider(q_, c_, ok_)
            continue
        best.consider_optimum(q_, c_, ok_)
        if ok_ and stop is not None:
            stop.add(q_, c_)
        if best.c < c_before and cfg.multistart_iter:
            best.consider_optimum(*refine(prob, best.q, cfg.slsqp_iter))


def search_multistart(sr: Any, q0: "Vector", sols: List["Vector"]) -> None:
    """d >= 2 or bounded components: SLSQP from many starts, polish, basin hopping. A run whose
    iterate comes within ``basin_stop`` of an earlier run's answer ends there (``BasinStop``):
    that basin is kept, and polished if it is among the best."""
    prob, cfg = sr.prob, sr.cfg
    sols = sols + ik_solutions(prob, sr.extra_seeds)
    results: List[Tuple[float, int, "Vector"]] = []
    stop = BasinStop(prob, cfg.basin_stop) if cfg.basin_stop > 0 else None
    for qs in _multistart_starts(sr, q0, sols):
        prob.check_time()
        q_, c_, ok_ = refine(
            prob, qs, cfg.multistart_iter or cfg.slsqp_iter, stop=stop and stop.reset()
        )
        if stop is not None and stop.fired:
            sr.incumbent.consider(q_, c_, ok_)
            continue
        sr.incumbent.consider_optimum(q_, c_, ok_)
        if ok_:
            results.append((c_, len(results), q_))
            if stop is not None:
                stop.add(q_, c_)
    if cfg.multistart_iter:
        _polish(sr, results, stop)
    if cfg.n_hops:
        _basin_hops(sr, stop)
