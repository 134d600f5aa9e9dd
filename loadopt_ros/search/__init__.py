"""The global search for the least-load configuration on the task manifold.

Problem (conventions in task.py, manifold.py and statics.py): minimise cost(tau(q)) (objectives.py)
over the admissible task manifold (manifold.TaskManifold).

Algorithm of ``solve`` (deterministic: fixed RNG seed, fixed order; bounded by
``task.time_budget``):

1. Project the start (``task.q_init``, else the mid-range of the limits) onto the manifold by
   damped-least-squares IK; if that fails, the admissible IK solution closest to the start among
   the seeds below becomes the projected start. None: ``UNREACHABLE``.
2. IK from ``n_seeds`` uniform random seeds (fixed seed), all seeds at once
   (``TaskManifold.project_many``) -> a set of manifold points.
3. d = dim of the null space of the held rows of the task Jacobian at the start.
   - d = 1 (e.g. a 7-joint arm, fully fixed pose): every point not on an already traced curve
     starts a new *branch*: its self-motion curve is traced in both directions by predictor
     (second order: null-space tangent and its change, step h) - corrector (min-norm Newton) until
     it closes or meets a joint limit. On robots with flip triples (``_flip_triples``: nearly
     spherical shoulder / wrist) only ``n_seeds_1d`` random seeds are used, then branch-neighbour
     seeds (``_flip_seeds``: the flips of points of every branch found) reach further branches,
     traced in turn. The best ``n_refine`` discrete local minima of the cost along
     all curves are refined by SLSQP.
   - d = 0 without bounded components: the isolated IK solutions are compared.
   - otherwise (d >= 2 or bounded components): ``n_seeds_multistart`` seeds in all; full SLSQP
     runs from the start, from up to ``held_pose_starts`` cost minima along the branches of the
     *fully held* target pose (a 1-D subset of the manifold, traced as for d = 1) and from the best
     ``n_multistart - 1`` distinct IK solutions (``multistart_iter`` iterations each, the best
     ``n_polish`` run on), then ``n_hops`` basin-hopping steps from the best point.
   Periodic joints (``TaskManifold.periodic``: continuous, or revolute with a range of a full turn
   or more) are compared modulo 2 pi and never stop a trace; the answer is moved by whole turns to
   the admissible copy nearest the start (same pose, same loads).
   SLSQP works on the smooth form of each objective (rms: tau^T Lambda tau; max/force: epigraph,
   objectives.epigraph_constraints) with analytic gradients (statics.load_terms; compiled in
   ``native_terms`` where the extension is built) and the held task rows as equality
   constraints, its iteration driven by ``slsqp_loop``; the result is polished by Newton and
   checked admissible.
4. The best admissible point (never worse than the projected start) is returned, with the worst
   point seen, and the load along the self-motion through the start (``self_motion``).

``reference=True`` is the brute-force mode for benchmarks (``REFERENCE``): many more seeds, a
finer trace, more refinements, full SLSQP runs from many more starts and a long budget.

``method_search`` (search/reference.py) is the method's original search (a discretised line search
along the self-motion from the start; hill climbing in higher dimensions), kept for comparison.

Modules: ``settings`` (SearchSettings, DEFAULT, REFERENCE), ``problem`` (the problem object and
vector helpers), ``seeding`` (IK seeds, branch-neighbour seeds), ``tracing`` (self-motion
continuation), ``refine`` (SLSQP), ``slsqp_loop`` (SLSQP's iteration), ``native_terms`` (the
compiled load terms), ``driver`` (``solve``), ``reference`` (``method_search``).
"""

from .driver import solve
from .reference import method_search
from .refine import refine
from .seeding import FLIP_OFFSET, flip, flip_triples
from .problem import Problem
from .settings import DEFAULT, REFERENCE, SearchSettings
from .tracing import trace_self_motion

__all__ = [
    "solve",
    "method_search",
    "refine",
    "trace_self_motion",
    "SearchSettings",
    "DEFAULT",
    "REFERENCE",
    "Problem",
    "FLIP_OFFSET",
    "flip",
    "flip_triples",
]
