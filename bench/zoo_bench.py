"""The robot zoo benchmark: every arm of bench/zoo.py, loaded from its URDF alone, collision on.

    source env.sh && python -m bench.zoo_bench            # ~10 min on 2 cores
    source env.sh && python -m bench.zoo_bench --quick    # 2 tasks per robot, short reference

Per robot: joints (the URDF's movable joints / the free joints of the search), the product's
collision pairs (kept, and disabled by the reason its automatic rule gives), the test's own rule
(bench/zoo_check.py) for comparison, and over ``--tasks`` reachable poses (forward kinematics of
seeded random configurations that are collision-free by the test's check, the tool pressing
down with the robot's ``push``, objective rms, pose fully held):

- answered: the default solve (collision on, 1 s budget) returns a configuration that holds the
  pose and is collision-free by the test's check;
- the collision-off optimum: the best of the product's solve with collision off (default
  settings) and a multi-start reference (the product's ``REFERENCE`` settings, collision off,
  ``--reference-budget`` s); where that optimum is collision-free by the test's check and keeps
  the task's 0.01 m margin on every pair that can keep it (``zoo_check.keeps_margin``: the
  collision-on answer may not come closer), the collision-on answer should be within 0.5 % of
  it ("within 0.5 %" counts those; "optimum collision-free" counts the optima free of overlap);
- median solve time with and without collision (s, wall).

Writes ``bench/zoo_bench.json`` and the table between the zoo markers of ``docs/benchmarks.md``.
"""

import argparse
import json
import os
import statistics
import time
from dataclasses import replace

import numpy as np

from bench.solver_bench import machine
from bench.zoo import ROBOTS, load, urdf_path
from bench.zoo_check import checker, keeps_margin, reachable_configurations, separable
from loadopt_ros import LoadoptError, search
from loadopt_ros.task import LoadTask

HERE = os.path.dirname(os.path.abspath(__file__))
DOC = os.path.join(HERE, "..", "docs", "benchmarks.md")
START, END = "<!-- zoo-bench:start -->", "<!-- zoo-bench:end -->"
TASKS = {"panda": 24, "tiago": 8}  # the counts; others --tasks
ANSWERED = ("SUCCESS", "TIME_BUDGET_REACHED", "EFFORT_LIMIT_EXCEEDED")
WITHIN = 0.005
CHECK_TOL = 1e-4  # m


def product_pairs(model):
    """{"kept": link pairs checked, reason: count of disabled link pairs} of the product's
    collision model (its reasons where it reports them, else "disabled")."""
    cm = model.collision_model()
    if cm is None:
        return {"kept": 0}
    kept = {tuple(sorted((cm.links[i], cm.links[j]))) for i, j in cm.self_pairs}
    out = {"kept": len(kept)}
    reasons = getattr(cm, "reasons", None)
    if isinstance(reasons, dict) and reasons:
        for r in reasons.values():
            r = getattr(r, "reason", r)
            out[str(r)] = out.get(str(r), 0) + 1
    else:
        out["disabled"] = len(cm.disabled)
    return out


def _full_joints(model):
    import pinocchio as pin

    full = pin.buildModelFromXML(model.urdf_xml)
    return full.njoints - 1


def _one_task(robot, model, check, far, q, ref_settings, ref_budget, with_srdf=None):
    """Collision on / off / reference on the pose of q: one row of the table's counts
    (``with_srdf``: the same robot loaded with its package's SRDF, solved too)."""
    p, quat = model.tcp_pose(q)
    task = LoadTask(position=p, orientation=quat, wrench=[0, 0, -robot.push, 0, 0, 0])
    on = search.solve(model, task)
    srdf_cost = None
    if with_srdf is not None:
        srdf = search.solve(with_srdf, task)
        srdf_cost = float(srdf.cost) if srdf.q is not None else None
    off_task = replace(task, collision=False)
    off = search.solve(model, off_task)
    ref = search.solve(model, replace(off_task, time_budget=ref_budget), settings=ref_settings)
    row = {
        "status": on.status.name,
        "time_on": on.solve_time,
        "time_off": off.solve_time,
        "cost_on": float(on.cost),
        "cost_off": float(off.cost),
        "cost_ref": float(ref.cost),
        "cost_srdf": srdf_cost,
    }
    row["clearance_on"] = float(check.clearance(on.q)[0]) if on.q is not None else None
    row["answered"] = bool(
        on.status.name in ANSWERED
        and row["clearance_on"] is not None
        and row["clearance_on"] >= -CHECK_TOL
    )
    best = min((r for r in (off, ref) if r.q is not None), key=lambda r: r.cost, default=None)
    if best is not None:
        d, pair = check.clearance(best.q)
        row.update(optimum=float(best.cost), optimum_clearance=float(d), optimum_pair=pair)
        row["optimum_free"] = bool(d >= -CHECK_TOL)
        row["optimum_keeps_margin"] = keeps_margin(check, far, best.q, task.collision_margin)
        if row["answered"]:
            gap = (on.cost - best.cost) / max(abs(best.cost), 1e-12)
            row["gap"] = float(gap)
    if row["answered"] and srdf_cost is not None:
        row["gap_srdf"] = float((on.cost - srdf_cost) / max(abs(srdf_cost), 1e-12))
    return row


def bench_robot(robot, n_tasks, ref_settings, ref_budget):
    """The zoo table's row of one robot (a dict) and its tasks."""
    t0 = time.perf_counter()
    model = load(robot)
    product = product_pairs(model)
    build = time.perf_counter() - t0
    check = checker(robot, model)
    rng = np.random.default_rng(sum(map(ord, robot.name)) + 1000)
    qs = reachable_configurations(check, model, rng, n_tasks, margin=0.01)
    far = separable(check, model, np.random.default_rng(0))
    with_srdf = load(robot, srdf=urdf_path(robot, robot.srdf)) if robot.srdf else None
    rows = [
        _one_task(robot, model, check, far, q, ref_settings, ref_budget, with_srdf) for q in qs
    ]
    free_opt = [r for r in rows if r.get("optimum_keeps_margin")]
    comparable = [r for r in free_opt if "gap" in r]
    return {
        "robot": robot.name,
        "urdf": robot.urdf,
        "tcp_frame": robot.tcp_frame,
        "joints": _full_joints(model),
        "free": model.nq,
        "free_joints": list(model.joint_names),
        "pairs": product,
        "own_rule": check.summary(),
        "model_build_s": build,
        "tasks": len(rows),
        "answered": sum(r["answered"] for r in rows),
        "optimum_collision_free": sum(1 for r in rows if r.get("optimum_free")),
        "optimum_keeps_margin": len(free_opt),
        "within": sum(1 for r in comparable if r["gap"] <= WITHIN),
        "compared": len(free_opt),
        "median_on_s": statistics.median([r["time_on"] for r in rows]) if rows else None,
        "median_off_s": statistics.median([r["time_off"] for r in rows]) if rows else None,
        "statuses": sorted({r["status"] for r in rows}),
        "srdf_compared": sum(1 for r in rows if "gap_srdf" in r),
        "srdf_within": sum(1 for r in rows if r.get("gap_srdf", 1.0) <= WITHIN),
        "srdf_worst_gap": max((r["gap_srdf"] for r in rows if "gap_srdf" in r), default=None),
        "rows": rows,
    }


def table(results):
    """The markdown table of the zoo benchmark."""
    head = (
        "| robot | joints total / free | pairs kept | disabled by reason (product) | own rule "
        "kept / Adjacent / Default / Always | answered | optimum collision-free / keeps the "
        "margin | within 0.5 % of the collision-off optimum (where it keeps the margin) | "
        "median ms on / off | statuses |\n"
        "|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for r in results:
        p = dict(r["pairs"])
        kept = p.pop("kept")
        dis = ", ".join(f"{k} {v}" for k, v in sorted(p.items())) or "none"
        o = r["own_rule"]
        on = "-" if r["median_on_s"] is None else f"{1000 * r['median_on_s']:.0f}"
        off = "-" if r["median_off_s"] is None else f"{1000 * r['median_off_s']:.0f}"
        lines.append(
            f"| {r['robot']} | {r['joints']} / {r['free']} | {kept} | {dis} | "
            f"{o['kept']} / {o['Adjacent']} / {o['Default']} / {o['Always']} | "
            f"{r['answered']}/{r['tasks']} | {r['optimum_collision_free']} / "
            f"{r['optimum_keeps_margin']} | {r['within']}/{r['compared']} | {on} / {off} | "
            f"{', '.join(r['statuses'])} |"
        )
    return head + "\n".join(lines) + "\n"


def write_doc(text):
    with open(DOC, encoding="utf-8") as f:
        doc = f.read()
    if START in doc and END in doc:
        a, b = doc.index(START), doc.index(END) + len(END)
        doc = doc[:a] + START + "\n" + text + END + doc[b:]
    else:
        doc = doc.rstrip() + "\n\n" + START + "\n" + text + END + "\n"
    with open(DOC, "w", encoding="utf-8") as f:
        f.write(doc)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=6, help="poses per robot (panda 24, tiago 8)")
    ap.add_argument("--reference-budget", type=float, default=3.0, help="s per reference solve")
    ap.add_argument("--quick", action="store_true", help="2 tasks per robot, 1 s reference")
    ap.add_argument("--robots", default="", help="comma-separated names (default: all)")
    ap.add_argument("--out", default=os.path.join(HERE, "zoo_bench.json"))
    ap.add_argument("--no-doc", action="store_true", help="do not write docs/benchmarks.md")
    args = ap.parse_args(argv)
    names = [n for n in args.robots.split(",") if n]
    robots = [r for r in ROBOTS if not names or r.name in names]
    ref_settings = replace(search.REFERENCE, min_budget=0.0)
    budget = 1.0 if args.quick else args.reference_budget
    started, t0 = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), time.perf_counter()
    at_start = machine()
    results = []
    for robot in robots:
        n = 2 if args.quick else TASKS.get(robot.name, args.tasks)
        try:
            r = bench_robot(robot, n, ref_settings, budget)
        except LoadoptError as exc:  # the model cannot be built (the zoo's expected failures)
            print(f"{robot.name}: {exc}", flush=True)
            results.append({"robot": robot.name, "error": str(exc)})
            continue
        r["expected_failure"] = robot.expected_failure
        print(
            f"{r['robot']}: {r['answered']}/{r['tasks']} answered, {r['within']}/{r['compared']}"
            f" within 0.5 %, pairs {r['pairs']}, {time.perf_counter() - t0:.0f} s",
            flush=True,
        )
        results.append(r)
    wall = time.perf_counter() - t0
    meta = {
        "started": started,
        "wall_s": wall,
        "machine_start": at_start,
        "machine_end": machine(),
    }
    with open(args.out, "w", encoding="utf-8") as f:
        json.dump({"meta": meta, "robots": results}, f, indent=1, default=str)
    rows = [r for r in results if "error" not in r]
    text = (
        f"Run of {started}, wall {wall:.0f} s; machine at the start: {at_start}; at the end: "
        f"{meta['machine_end']}. Command: `python -m bench.zoo_bench"
        f"{' --quick' if args.quick else ''}` (JSON: `bench/zoo_bench.json`).\n\n" + table(rows)
    )
    for r in rows:
        if r["srdf_compared"]:
            text += (
                f"\n- {r['robot']} without its SRDF against the same robot with the package's "
                f"SRDF (both collision on, default settings): {r['srdf_within']}/"
                f"{r['srdf_compared']} within 0.5 %, the largest gap "
                f"{100 * r['srdf_worst_gap']:+.2f} %.\n"
            )
    for r in results:
        if "error" in r:
            text += f"\n- {r['robot']}: not run, the model cannot be built: {r['error']}\n"
        elif r.get("expected_failure"):
            why = r["expected_failure"]
            text += f"\n- {r['robot']}: an expected failure of the zoo tests: {why}\n"
    print(text)
    if not args.no_doc:
        write_doc(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
