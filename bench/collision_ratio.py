"""Collision on / off of the solver bench's tasks, both in one process, alternating per task.

    python -m bench.collision_ratio [--quick] [--rounds 3]

``bench.solver_bench --baseline`` times collision off in a separate run after the old/new
pair, so a change of the machine's load between the two runs falls on the ratio (on the shared
2-core machine the same code gave 1.86 and 2.90 for free_xy in two runs). Here every task is
solved with collision on and off in turn (after one untimed solve of each: imports, the
collision model and its pair rule are built once per model), ``--rounds`` times, and per task
the lower CPU time (``time.process_time``) of each is kept; each solve gets a 30 s budget
(``bench.times_worker.BUDGET``) so that the work, not the wall clock, ends it. Printed per group
(the 7-joint masks): CPU median / p95 of off and on and the ratios on / off of the medians and
the p95s. ``--quick``: the 24 tasks of ``--baseline --quick``. To time another checkout's solver
on the same tasks, run it by path from outside every checkout (``python -m`` would put the
current folder first on ``sys.path``): ``cd /tmp && PYTHONPATH=CHECKOUT python
CHECKOUT/bench/collision_ratio.py --quick``.
"""

import argparse
import time
from dataclasses import replace

import numpy as np

from bench.solver_bench import MASKS, load_robot, machine, suite
from bench.times_worker import BUDGET, quick_solver_ids
from loadopt_ros import search


def timed(model, task):
    """CPU time (s) of one solve."""
    c = time.process_time()
    search.solve(model, task)
    return time.process_time() - c


def run(quick, rounds):
    """{task id: (mask, nq, cpu off, cpu on)} (s, lowest of the rounds)."""
    tasks = suite(quick=False)
    ids = quick_solver_ids(tasks) if quick else range(len(tasks))
    models, out = {}, {}
    for k in ids:
        name, gravity, mask, task = tasks[k]
        m = models.setdefault((name, gravity), load_robot(name, gravity))
        on, off = (
            replace(task, time_budget=BUDGET),
            replace(task, collision=False, time_budget=BUDGET),
        )
        search.solve(m, on), search.solve(m, off)
        t_on, t_off = [], []
        for _ in range(rounds):
            t_off.append(timed(m, off))
            t_on.append(timed(m, on))
        out[k] = (mask, m.nq, min(t_off), min(t_on))
    return out


def table(rows):
    """The markdown table of ``run``'s rows per 7-joint mask."""
    lines = [
        "| group | tasks | off CPU median / p95 ms | on | ratio median | ratio p95 |",
        "|---|---|---|---|---|---|",
    ]
    for mask in list(MASKS) + ["all"]:
        sel = [r for r in rows.values() if r[1] == 7 and (mask == "all" or r[0] == mask)]
        if not sel:
            continue
        off, on = 1e3 * np.array([r[2] for r in sel]), 1e3 * np.array([r[3] for r in sel])
        mo, po, mn, pn = (
            np.median(off),
            np.percentile(off, 95),
            np.median(on),
            np.percentile(on, 95),
        )
        lines.append(
            f"| 7-joint {mask} | {len(sel)} | {mo:.1f} / {po:.1f} | {mn:.1f} / {pn:.1f} | "
            f"{mn / mo:.2f} | {pn / po:.2f} |"
        )
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the 24 tasks of --baseline --quick")
    ap.add_argument("--rounds", type=int, default=3, help="timed solves per task and setting")
    ap.add_argument("--tasks", action="store_true", help="print every task's times too")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        raise SystemExit(f"--rounds {args.rounds}: at least 1")
    print(f"machine at the start: {machine()}", flush=True)
    rows = run(args.quick, args.rounds)
    print(f"machine at the end: {machine()}")
    print(table(rows))
    if args.tasks:
        print("per task: id mask, CPU ms off -> on")
        for k, (mask, _, off, on) in rows.items():
            print(f"  {k:3d} {mask:8s} {1e3 * off:7.1f} -> {1e3 * on:7.1f}")


if __name__ == "__main__":
    main()
