"""Settings of the path search (``solve_path``). Units: rad | m (joint-space norm for the trace
step and the duplicate radius), s.

Candidates of a waypoint come from three sources, in this order (earlier ones are kept when two
are closer than the duplicate radius): the IK follower's point (the previous follower point
projected, see ``follower``), the previous waypoint's candidates projected onto this waypoint
(``propagate_iter`` IK iterations), and, at a *trace waypoint*, every self-motion branch traced
from those points, from ``n_seeds`` random IK seeds (``n_seeds_first`` at the first waypoint;
one fixed RNG stream) and from branch-neighbour seeds (``search.seeding.flip_seeds``). Trace
waypoints: the first, every ``retrace_every``-th, the
last, and any waypoint where the projection lost more than half of the previous candidates. A
waypoint with no candidate at all gets one more trace with ``unreachable_seeds`` random seeds
before it is reported unreachable. With ``basin_points`` > 0 (6 by default) a fourth source
follows: line searches along the self-motion from the candidates' local cost minima (basins.py).
"""

from dataclasses import dataclass


@dataclass
class PathSettings:
    seed: int = 20240607  # RNG seed of the IK seeds (one stream for the whole path)
    n_seeds: int = 16  # random IK seeds at a trace waypoint (per sampled pose)
    n_seeds_first: int = 64  # the same at the first waypoint (where every branch is new)
    trace_step: float = 0.3  # rad | m (joint-space norm) between traced candidates
    max_trace_steps: int = 300  # per direction and branch
    flip_points: int = 3  # branch-neighbour seeds from this many points per branch (0: off)
    retrace_every: int = 5  # a full branch trace every this many waypoints (1: every waypoint)
    unreachable_seeds: int = (
        128  # random IK seeds of the last try at a waypoint without candidates
    )
    propagate_iter: int = 10  # IK iterations projecting the previous candidates
    free_samples: int = 3  # sampled values per free rotation / bounded free component
    # basin points (basins.py, docs/path.md "Basin points"): a line search along the
    # self-motion from this many of the cheapest local cost minima among a waypoint's candidates
    # (0: off; 6 brings the bench's YuMi turning arc down 1.0 % to its reference, at a CPU cost
    # within the quick path bench's run-to-run spread, docs/path.md), only minima within
    # basin_within of the waypoint's least cost, its step basin_step x trace_step
    basin_points: int = 6
    basin_within: float = 0.05
    basin_step: float = 0.5
    max_candidates: int = 300  # per waypoint (the duplicate radius grows until it fits)
    dedupe: float = 0.25  # duplicate radius as a fraction of the trace step
    refine_sweeps: int = 1  # passes of the per-waypoint refinement over the path (0: none)
    # more passes, up to refine_max_sweeps in all, while the last one lowered the sum of the
    # waypoints' costs by more than refine_gain (a fraction): a pass moves each waypoint by at
    # most max_joint_step, so a DP path far from the continuous optimum (free rz: the sampled
    # rotations) needs several; a path the first pass barely changed gets no second one
    refine_max_sweeps: int = 3
    refine_gain: float = 0.01
    refine_iter: int = 30  # SLSQP iterations per waypoint and pass
    # the time budget (solver.py): the search (tracing, refinement) stops this long per waypoint
    # before the budget, which the completion from projected candidates then uses; past the
    # budget itself the path stops at the waypoint reached (a prefix, TIME_BUDGET_REACHED)
    complete_s_per_waypoint: float = 0.006  # s (measured: docs/path.md "Time budget")
    after_budget_candidates: int = 4  # previous candidates projected once the search stopped


DEFAULT_PATH = PathSettings()
