"""Solve times of the bench suites in one checkout: the worker that ``--baseline`` runs.

    python bench/times_worker.py solver [--quick] [--collision]   # JSON on stdout
    python bench/times_worker.py paths --ids 0,2,3 [--quick]
    python bench/times_worker.py kept --count 20 [--quick]        # the path ids to time
                                        # (lines < 1000, then bench/path_kinds.py's >= 1000)

Run as a script with a checkout first on ``PYTHONPATH``: the suite (``bench.solver_bench.suite``,
``bench.path_bench.random_line``) and the solver (``loadopt_ros``) are then that checkout's, so an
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


def candidate_lines(quick):
    """Yields (k, robot name, PathTask) for k = 0, 1, ...: the candidate lines of
    ``bench.path_bench.make_paths`` in its order, before its follower filter (the filter draws
    no random numbers, so every checkout draws the same lines; which lines the follower completes
    depends on the checkout's follower, so the caller chooses them once: ``kept_line_ids``)."""
    from bench.path_bench import ROBOTS, random_line
    from bench.solver_bench import load_robot

    models = {name: load_robot(name) for name in ROBOTS}
    rng = np.random.default_rng(11)
    k = 0
    while True:
        name = ROBOTS[k % len(ROBOTS)]
        count = 50 if quick else int(rng.integers(50, 101))
        pt, _ = random_line(models[name], name, rng, count)
        yield k, name, models[name], pt
        k += 1


def _path_kinds():
    """``bench/path_kinds.py`` of this file's checkout, loaded by its file name: the same other
    kinds of paths whatever checkout is first on PYTHONPATH (it uses only the path API 15192bc
    already had)."""
    import importlib.util
    import os

    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "path_kinds.py")
    spec = importlib.util.spec_from_file_location("bench_path_kinds", here)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def kind_ids(quick):
    """The ids (``path_kinds.path_id``, >= 1000) of the other kinds' paths the bench runs (this
    checkout's follower: ``bench.path_bench.kind_paths``'s rule)."""
    from bench.path_bench import ROBOTS
    from bench.solver_bench import load_robot
    from loadopt_ros.path.follower import follow

    kinds = _path_kinds()
    models = {name: load_robot(name) for name in ROBOTS}
    rows = kinds.kept(
        models, 50 if quick else 80, 1 if quick else 2, lambda m, pt: follow(m, pt).complete
    )
    return [pid for pid, _, _ in rows]


def kind_lines(quick, ids):
    """[(id, robot name, model, PathTask)] of the other kinds' paths ``ids``."""
    from bench.solver_bench import load_robot

    kinds, models, out = _path_kinds(), {}, []
    for pid in ids:
        kind, name, k = kinds.from_id(pid)
        m = models.setdefault(name, load_robot(name))
        out.append((pid, name, m, kinds.candidate(kind, name, m, k, 50 if quick else 80)))
    return out


def kept_line_ids(n_paths, quick):
    """The first ``n_paths`` candidate lines whose IK follower completes (this checkout's
    follower: ``make_paths``'s rule), as a list of indices."""
    from loadopt_ros.path.follower import follow

    ids = []
    for k, _, model, pt in candidate_lines(quick):
        if follow(model, pt).complete:
            ids.append(k)
            if len(ids) == n_paths:
                return ids
    return ids


def path_records(quick, ids):
    """One record per path of ``ids`` (``candidate_lines``): id, robot, n, status, path cost (sum),
    cpu per waypoint (s)."""
    from loadopt_ros.path import solve_path

    line_ids = [k for k in ids if k < 1000]
    wanted, lines = set(line_ids), []
    for k, name, model, pt in candidate_lines(quick) if line_ids else ():
        if k in wanted:
            lines.append((k, name, model, pt))
        if k >= max(line_ids):
            break
    lines += kind_lines(quick, [k for k in ids if k >= 1000])
    solve_path(lines[0][2], lines[0][3])  # warm-up
    out = []
    for k, name, model, pt in lines:
        c = time.process_time()
        res = solve_path(model, pt)
        cpu = time.process_time() - c
        ok = res.q is not None and res.complete
        out.append(
            {
                "id": k,
                "robot": name,
                "kind": "line" if k < 1000 else _path_kinds().from_id(k)[0],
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
    ap.add_argument("suite", choices=("solver", "paths", "kept"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--collision", action="store_true")
    ap.add_argument("--ids", default="", help="paths: comma-separated line ids (kept_line_ids)")
    ap.add_argument("--count", type=int, default=20, help="kept: how many line ids")
    args = ap.parse_args(argv)
    import loadopt_ros

    if args.suite == "solver":
        rows = solver_records(args.quick, args.collision)
    elif args.suite == "kept":
        rows = kept_line_ids(args.count, args.quick) + kind_ids(args.quick)
    else:
        rows = path_records(args.quick, [int(v) for v in args.ids.split(",")])
    json.dump({"loadopt_ros": loadopt_ros.__file__, "rows": rows}, sys.stdout)


if __name__ == "__main__":
    main()
