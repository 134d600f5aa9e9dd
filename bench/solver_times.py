"""Solve times only of the solver bench's suite (no reference solves), per mask: a quick speed
comparison between two checkouts on the same machine.

    python -m bench.solver_times                  # collision: false in every task
    python -m bench.solver_times --collision      # the solver's default (collision on)
    PYTHONPATH=/path/to/other/checkout python -m bench.solver_times   # another commit's code

Every task is solved twice; the second round is reported (wall and CPU time of the solve,
median and p95, ms). The first line printed is the loadopt_ros that was imported.
"""

import argparse
import time
from dataclasses import replace

import numpy as np

import loadopt_ros
from bench.solver_bench import load_robot, suite
from loadopt_ros import search


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--collision", action="store_true", help="collision constraints on")
    args = ap.parse_args(argv)
    print(loadopt_ros.__file__)
    models, out = {}, {}
    for rep in range(2):
        for name, gravity, mask, task in suite(quick=False):
            m = models.setdefault((name, gravity), load_robot(name, gravity))
            c = time.process_time()
            r = search.solve(m, replace(task, collision=args.collision))
            c = time.process_time() - c
            if rep == 1:
                out.setdefault(mask if m.nq == 7 else "gantry", []).append((r.solve_time_s, c))
    for k, v in out.items():
        w = np.array(v) * 1e3
        print(
            f"{k} {len(v)} tasks: wall median {np.median(w[:, 0]):.1f} p95 "
            f"{np.percentile(w[:, 0], 95):.1f} ms, CPU median {np.median(w[:, 1]):.1f} p95 "
            f"{np.percentile(w[:, 1], 95):.1f} ms"
        )


if __name__ == "__main__":
    main()
