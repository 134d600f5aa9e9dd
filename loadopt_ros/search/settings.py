"""Search settings: seeds, trace resolution, refinements (see ``loadopt_ros.search``).

``DEFAULT`` is what the node and the CLI use; ``REFERENCE`` is the brute-force mode of the
benchmarks. Units: ``trace_step`` and ``hop_size`` in rad (joint-space norm), ``min_budget`` in s.

``max_evaluations`` (None = no cap) stops the search deterministically once it has made that many
objective evaluations (``Problem.evaluations``): the next one ends the search as the time budget
does (status TIME_BUDGET_REACHED, best so far). ``loadopt replay`` replays a solve that hit its
time budget with the cap at its logged count, which reproduces it exactly.
"""

from dataclasses import dataclass
from typing import Optional


@dataclass
class SearchSettings:
    n_seeds: int = 32  # IK seeds (all cases)
    n_seeds_multistart: int = 48  # d >= 2 or bounded components: total IK seeds (the first n_seeds
    # and more from the same stream)
    trace_step: float = 0.5  # rad (joint-space norm) between traced points
    max_trace_steps: int = 300  # per direction
    n_refine: int = 3  # SLSQP refinements of curve minima (d = 1)
    n_multistart: int = 20  # SLSQP starts (d >= 2): the start and the best distinct IK solutions
    slsqp_iter: int = 60
    seed: int = 20240607
    min_budget: float = 0.0  # reference mode raises the budget to this (s)
    multistart_iter: int = 20  # d >= 2: SLSQP iterations per start; then the best n_polish
    n_polish: int = 3  # distinct results run on with slsqp_iter (0 iterations: one phase)
    n_hops: int = 10  # d >= 2: basin-hopping steps from the best point (0: none)
    hop_size: float = 1.0  # rad, rms size of a hop in the null space
    held_pose_starts: int = 3  # d >= 2: SLSQP starts from the cost minima along the branches of
    # the fully held target pose (traced like d = 1)
    n_seeds_1d: int = 16  # d = 1 on a robot with flip triples (flip_triples): random IK seeds
    # (the first n_seeds_1d of the n_seeds; 0: n_seeds)
    flip_points: int = 3  # d = 1: branch-neighbour seeds (flip_seeds) from this many evenly
    # spaced points of every traced branch (0: off)
    flip_iter: int = 6  # IK iterations per branch-neighbour seed (they start near the manifold)
    flip_rounds: int = 1  # rounds of branch-neighbour seeds (the next from the new branches only,
    # while a round finds new ones)
    basin_stop: float = 0.0  # rad | m (joint-space norm): d >= 2, a multistart or hop SLSQP run
    # ends once its iterate is this close to an earlier run's answer (0: off; refine.BasinStop)
    max_evaluations: Optional[int] = None  # evaluation cap (None: none), see the docstring
    colliding_step: Optional[float] = None  # rad: the trace step after an inadmissible point
    # (None: trace_step); with collision on ``collision_hooks.search_settings`` sets it, so that
    # short admissible pieces between colliding stretches are not stepped over


DEFAULT = SearchSettings()
# brute force: many more seeds, a fine trace, full SLSQP runs from every one of many starts
REFERENCE = SearchSettings(
    n_seeds=150,
    n_seeds_multistart=400,
    trace_step=0.04,
    max_trace_steps=2000,
    n_refine=25,
    n_multistart=150,
    multistart_iter=0,
    n_hops=30,
    slsqp_iter=200,
    min_budget=120.0,
    n_seeds_1d=0,
    flip_points=0,
)
