"""The self-motion trace alone: ``search.tracing.trace_self_motion`` with its steps compiled
(loadopt_ros._native.TraceKernel) against the Python loop, in one process, on the same starts.

    python -m bench.trace_bench [--rounds 5] [--calls 4] [--no-collision]

Per robot (YuMi right arm, UR5e on its track, Panda) and objective: a fully held target from a
random configuration, traced from that configuration with the default step and, collision on,
the colliding step (``collision_hooks.search_settings``), as the solver traces a start. The two
loops alternate in blocks of ``--calls`` traces, ``--rounds`` times (the problem, its manifold
and collision model made before); per case the lowest CPU time per trace over the rounds is kept
(a loaded machine slows some blocks, never speeds one up); the collision answers the distance
constraints keep are forgotten before each trace.
Printed: points per trace, milliseconds per trace of each and the ratio compiled / Python, and
whether both gave the same points (within 1e-9 rad) and admissibility. No figure of it is
asserted anywhere.
"""

import argparse
import os
import sys
import time
from dataclasses import replace

import numpy as np

from loadopt_ros.constraints.pair_distances import PairDistances
from loadopt_ros.search import collision_hooks
from loadopt_ros.search.problem import Problem
from loadopt_ros.search.settings import DEFAULT
from loadopt_ros.search.tracing import trace_self_motion
from loadopt_ros.task import LoadTask

sys.path.insert(
    0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "test")
)
from solver_common import panda, random_q, shipped  # noqa: E402


def _problem(model, task, native):
    prob = Problem(model, task, deadline=np.inf)
    if not native:
        prob.trace_kernel = lambda: None  # the Python loop
    elif prob.trace_kernel() is None:
        raise SystemExit("the compiled trace is not available (loadopt_ros._native not built?)")
    return prob


def _forget_collisions(prob):
    """Empties the distance constraints' memo of collision answers (setting ``pairs`` resets
    it), so that a repeated trace checks its points again as the first one did."""
    for c in prob.man.constraints:
        if isinstance(c, PairDistances):
            c.pairs = c.pairs


def _per_trace(prob, q, cfg, calls):
    """CPU s per trace (the problem, its manifold and collision model made before)."""
    total = 0.0
    for _ in range(calls):
        _forget_collisions(prob)
        t0 = time.process_time()
        tr = trace_self_motion(
            prob, q, cfg.trace_step, cfg.max_trace_steps, fine=cfg.colliding_step
        )
        total += time.process_time() - t0
    return total / calls, tr


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--calls", type=int, default=4)
    ap.add_argument("--no-collision", action="store_true")
    args = ap.parse_args(argv)
    collision = not args.no_collision
    cfg = collision_hooks.search_settings(DEFAULT) if collision else DEFAULT
    robots = {"yumi_right": shipped("yumi_right"), "ur5e_track": shipped("ur5e_track")}
    robots["panda"] = panda()
    rng = np.random.default_rng(17)
    print(f"collision {'on' if collision else 'off'}; ms CPU per trace, best of {args.rounds}")
    print("robot       objective  points  compiled  Python  ratio  same")
    ratios = []
    for name, model in robots.items():
        for objective in ("rms", "max", "force"):
            q = random_q(model, rng, 0.15)
            p, quat = model.tcp_pose(q)
            task = LoadTask(position=p, orientation=quat, wrench=[0, 0, -20, 0, 0, 0])
            task = replace(task, objective=objective, collision=collision)
            best = {True: np.inf, False: np.inf}
            probs = {native: _problem(model, task, native) for native in (True, False)}
            out = {}
            for _ in range(args.rounds):
                for native in (True, False):
                    t, out[native] = _per_trace(probs[native], q, cfg, args.calls)
                    best[native] = min(best[native], t)
            a, b = out[True], out[False]
            same = len(a.S) == len(b.S) and bool(
                np.abs(a.Q - b.Q).max() <= 1e-9 and np.array_equal(a.OK, b.OK)
            )
            ratio = best[True] / best[False]
            ratios.append(ratio)
            print(
                f"{name:<11} {objective:<9} {len(a.S):6d} {1e3 * best[True]:9.2f} "
                f"{1e3 * best[False]:7.2f} {ratio:6.2f}  {'yes' if same else 'NO'}"
            )
    print(f"median ratio compiled / Python: {float(np.median(ratios)):.2f}")


if __name__ == "__main__":
    main()
