"""Bit-for-bit snapshot of solver answers, for refactors that must not change behaviour.

    python scripts/solver_snapshot.py OUT.json          # record
    python scripts/solver_snapshot.py OUT.json --check  # compare against a recorded snapshot
    python scripts/solver_snapshot.py OUT.json --check --no-collision   # collision: false in
                                                        # every task (the pre-issue-14 solver)

Runs the benchmark's full suite (bench/solver_bench.py) with the default settings and a
generous time budget (so that no answer depends on timing), and records status, cost, q and the
evaluation count of every task as hex floats. ``--check`` prints each task whose answer differs
and exits 1 if any does. The snapshot is machine-specific (OpenBLAS kernels differ by CPU):
record and check on the same machine.
"""

import argparse
import json
import sys
from dataclasses import replace

from bench.solver_bench import suite
from loadopt_ros import search


def snapshot(collision=True):
    out = []
    for k, (name, gravity, mask, task) in enumerate(suite(quick=False)):
        from bench.solver_bench import load_robot

        model = load_robot(name, gravity)
        res = search.solve(model, replace(task, time_budget=30.0, collision=collision))
        out.append(
            {
                "task": k,
                "robot": name,
                "mask": mask,
                "objective": task.objective,
                "status": res.status.name,
                "cost": float(res.cost).hex(),
                "evaluations": res.evaluations,
                "q": None if res.q is None else [float(v).hex() for v in res.q],
            }
        )
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("path")
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--no-collision", action="store_true", help="collision: false in every task")
    args = ap.parse_args(argv)
    snap = snapshot(not args.no_collision)
    if not args.check:
        with open(args.path, "w") as f:
            json.dump(snap, f, indent=1)
        print(f"recorded {len(snap)} answers to {args.path}")
        return 0
    with open(args.path) as f:
        ref = json.load(f)
    bad = [(a, b) for a, b in zip(ref, snap) if a != b]
    for a, b in bad:
        print(f"task {a['task']} ({a['robot']} {a['mask']} {a['objective']}): {a} -> {b}")
    print(f"{len(snap) - len(bad)} of {len(snap)} answers identical")
    return 1 if bad or len(ref) != len(snap) else 0


if __name__ == "__main__":
    sys.exit(main())
