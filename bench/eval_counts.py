"""Where a solve's model evaluations go: calls per solve (and per path waypoint) and CPU cost per
call, the profile behind docs/benchmarks.md "Evaluation counts".

    python -m bench.eval_counts            # 8 tasks per mask of the solver bench, collision off
                                           # and on, and 2 path-bench lines
    python -m bench.eval_counts --quick    # 3 tasks per mask, 1 path

Counted by wrapping the package's evaluation entry points (counting only, the answers are the
same): ``TaskManifold.error_jacobian`` (one TCP frame Jacobian + placement, the cheap point
evaluation and the corrector), the rows of ``TaskManifold.error_jacobian_many`` (the batched IK),
``statics.load_terms`` as the refinement calls it (gravity, its derivative and the Jacobian: one
SLSQP iterate), ``Problem.point`` / ``cost_at`` (each one gravity pass) and the collision test
``PairDistances.admissible`` with the number of distinct q it was asked at. Every task gets a
30 s budget so that no count depends on the machine's load. The cost per call is the CPU time
(``time.process_time``) of the bare pinocchio calls on the Panda, best of 5 x 2000.
"""

import argparse
import collections
import sys
import time
from dataclasses import replace

import numpy as np
import pinocchio as pin

from bench.solver_bench import load_robot, suite

COUNTED = collections.Counter()
DISTINCT = collections.defaultdict(set)


def _wrap(owner, name, tag, rows=False, distinct=False):
    f = getattr(owner, name)

    def counted(self, q, *args, **kw):
        COUNTED[tag] += len(q) if rows else 1
        if distinct:
            DISTINCT[tag].add((id(self), np.asarray(q.q if hasattr(q, "q") else q).tobytes()))
        return f(self, q, *args, **kw)

    setattr(owner, name, counted)


def instrument():
    """Wraps the evaluation entry points (module docstring)."""
    from loadopt_ros.constraints.pair_distances import PairDistances
    from loadopt_ros.manifold import TaskManifold
    from loadopt_ros.search.problem import Problem

    _wrap(TaskManifold, "error_jacobian", "frame Jacobian (error_jacobian)")
    _wrap(TaskManifold, "error_jacobian_many", "frame Jacobian rows (batched IK)", rows=True)
    _wrap(Problem, "point", "gravity (point)")
    _wrap(Problem, "cost_at", "gravity (cost_at, traced points)")
    _wrap(PairDistances, "admissible", "collision tests", distinct=True)
    refine_mod = sys.modules["loadopt_ros.search.refine"]
    load_terms = refine_mod.load_terms

    def counted_terms(model, q, w):
        COUNTED["load_terms (SLSQP iterates)"] += 1
        return load_terms(model, q, w)

    refine_mod.load_terms = counted_terms


def report(title, per):
    print(f"\n{title}")
    for tag in sorted(COUNTED):
        extra = f" ({len(DISTINCT[tag]) / per:.0f} distinct q)" if tag in DISTINCT else ""
        print(f"  {tag:36s} {COUNTED[tag] / per:9.1f}{extra}")
    COUNTED.clear()
    DISTINCT.clear()


def solver_counts(n_per_mask, collision):
    from loadopt_ros import search

    tasks = [t for t in suite(False) if t[0] != "gantry"]
    for mask in ("fixed", "free_rz", "free_xy"):
        sel = [t for t in tasks if t[2] == mask][:n_per_mask]
        models = {}
        for name, gravity, _, task in sel:
            m = models.setdefault((name, gravity), load_robot(name, gravity))
            search.solve(m, replace(task, collision=collision, time_budget=30.0))
        report(
            f"{mask}, collision {'on' if collision else 'off'}: per solve ({len(sel)})", len(sel)
        )


def path_counts(n_paths):
    from bench.path_bench import make_paths
    from loadopt_ros.path import solve_path

    models, paths, _ = make_paths(6, True, np.random.default_rng(11))
    n = 0
    for name, pt, _ in paths[:n_paths]:
        solve_path(models[name], pt)
        n += pt.n
    report(f"paths ({n_paths} path-bench lines, collision on): per waypoint ({n})", n)


def cost_per_call():
    m = load_robot("panda")
    pm, d = m.pin_model, m.data
    qp = m.to_pinocchio(np.random.default_rng(0).uniform(m.lower, m.upper))
    calls = {
        "computeGeneralizedGravity": lambda: pin.computeGeneralizedGravity(pm, d, qp),
        "computeGeneralizedGravityDerivatives": lambda: pin.computeGeneralizedGravityDerivatives(
            pm, d, qp
        ),
        "computeFrameJacobian (LWA)": lambda: pin.computeFrameJacobian(
            pm, d, qp, m.tcp_id, pin.LOCAL_WORLD_ALIGNED
        ),
        "computeJointJacobians": lambda: pin.computeJointJacobians(pm, d, qp),
    }
    print("\nCPU cost per call, Panda (us, best of 5 x 2000)")
    for name, f in calls.items():
        best = np.inf
        for _ in range(5):
            c = time.process_time()
            for _ in range(2000):
                f()
            best = min(best, (time.process_time() - c) / 2000)
        print(f"  {name:36s} {1e6 * best:7.2f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 tasks per mask, 1 path")
    args = ap.parse_args(argv)
    instrument()
    for collision in (False, True):
        solver_counts(3 if args.quick else 8, collision)
    path_counts(1 if args.quick else 2)
    cost_per_call()


if __name__ == "__main__":
    main()
