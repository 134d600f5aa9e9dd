"""Solve times of the bench suites in one checkout: the worker that ``--baseline`` runs.

    python bench/times_worker.py solver [--quick] [--collision]   # JSON on stdout
    python bench/times_worker.py paths [--quick]

Run as a script with a checkout first on ``PYTHONPATH``: the suite (``bench.solver_bench.suite``,
``bench.path_bench.make_paths``) and the solver (``loadopt_ros``) are then that checkout's, so an
older commit is timed with its own code on the same tasks. Both suites are deterministic (fixed
seeds) and unchanged since commit 15192bc; every record carries a task id and a fingerprint of the
task (the target pose) so that the caller compares the two checkouts task by task.

Times are CPU time of this process (``time.process_time``) per solve (solver) or per waypoint
(paths); every solve gets a ``BUDGET`` of 30 s (paths: their default 30 s) so that the work, not
the wall clock of a loaded machine, ends it. The solver suite solves every task twice and
records the second round (the first pays for imports and first-call caches); the paths are
solved once after one warm-up path.
"""

import argparse
import json
import sys
import time
from dataclasses import replace

import numpy as np

# s: the solver tasks' time budget here (the default 1 s is wall time: on a loaded machine a
# solve of 300 ms CPU reaches it, and its CPU time would measure the budget, not the search)
BUDGET = 30.0


def quick_solver_ids(tasks):
    """The quick subset: the first 6 tasks of each robot (every mask and objective, gravity off
    once) and no gantry."""
    seen, out = {}, []
    for k, (name, _, _, _) in enumerate(tasks):
        seen[name] = seen.get(name, 0) + 1
        if name != "gantry" and seen[name] <= 6:
            out.append(k)
    return out


def solver_records(quick, collision):
    """One record per task: id, robot, mask, nq, status, cost, cpu (s), fingerprint."""
    from bench.solver_bench import load_robot, suite
    from loadopt_ros import search

    tasks = suite(quick=False)
    ids = quick_solver_ids(tasks) if quick else range(len(tasks))
    models, out = {}, []
    for k in ids:
        name, gravity, mask, task = tasks[k]
        m = models.setdefault((name, gravity), load_robot(name, gravity))
        task = replace(task, collision=collision, time_budget=BUDGET)
        for _ in range(2):
            c = time.process_time()
            r = search.solve(m, task)
            cpu = time.process_time() - c
        out.append(
            {
                "id": k,
                "robot": name,
                "mask": mask,
                "nq": m.nq,
                "status": r.status.name,
                "cost": float(r.cost),
                "cpu": cpu,
                "fingerprint": [round(float(v), 9) for v in task.position],
            }
        )
    return out


def path_records(quick):
    """One record per path: id, robot, n, status, path cost (sum), cpu per waypoint (s)."""
    from bench.path_bench import make_paths
    from loadopt_ros.path import solve_path

    models, paths, _ = make_paths(6 if quick else 20, quick, np.random.default_rng(11))
    solve_path(models[paths[0][0]], paths[0][1])  # warm-up
    out = []
    for k, (name, pt, _) in enumerate(paths):
        c = time.process_time()
        res = solve_path(models[name], pt)
        cpu = time.process_time() - c
        ok = res.q is not None and res.complete
        out.append(
            {
                "id": k,
                "robot": name,
                "n": pt.n,
                "status": res.status.name,
                "cost": float(np.sum(res.costs)) if ok else None,
                "cpu": cpu / pt.n,
                "fingerprint": [round(float(v), 9) for v in pt.waypoints[0].position],
            }
        )
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("suite", choices=("solver", "paths"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--collision", action="store_true")
    args = ap.parse_args(argv)
    import loadopt_ros

    if args.suite == "solver":
        rows = solver_records(args.quick, args.collision)
    else:
        rows = path_records(args.quick)
    json.dump({"loadopt_ros": loadopt_ros.__file__, "rows": rows}, sys.stdout)


if __name__ == "__main__":
    main()
