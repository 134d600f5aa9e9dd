"""Solver benchmark: default solve vs the brute-force reference, the method's original search and a
naive scipy SLSQP, on a deterministic suite of tasks.

    python -m bench.solver_bench                 # full suite (50 tasks), collision on (the
                                                 # default): bench/solver_bench_collision.json
    python -m bench.solver_bench --no-collision  # the same tasks with ``collision: false`` (the
                                                 # older suite): bench/solver_bench.json
    python -m bench.solver_bench --quick         # 12 tasks, a shorter reference budget
    python -m bench.solver_bench --baseline 15192bc [--quick]  # CPU time only, beside an older
                                                 # commit in the same run (bench/baseline.py)

The reference value of each task is the best of ``search.solve(reference=True)`` and a longer
run (``LONG_REFERENCE``: twice the seeds and starts, another RNG seed).

Tasks: random (fixed seed) reachable poses (FK of a random configuration; the configuration is
q_init, then perturbed so the start is not the answer) on the shipped 7-joint robots yumi_right,
yumi (left arm locked), ur5e_track and on panda from the PyPI package example-robot-data, plus the
prismatic gantry; masks fully fixed / free rotation about the pushing axis (base z, the tool pushes
down) / free x-y translation; objectives rms, max, force in turn; gravity on, every fourth
task off.

With the collision constraints on, some of these poses (FK of random configurations, drawn
without regard to collision) have no configuration that keeps the margin: the default solve
answers NO_ADMISSIBLE_CONFIGURATION there. Such a task is scored separately, not as a miss: it is
*confirmed* when the collision-aware reference finds no admissible configuration either and a
dense independent sample (``bench.collision_bench.dense_clearance``: IK from ``DENSE_SEEDS``
random seeds without collision, every solution judged by coal directly) has no configuration
that keeps the margin; the quality figure is over the tasks that have an admissible answer.
"""

import argparse
import json
import os
import platform
import subprocess
import time
from dataclasses import replace

import numpy as np
from scipy.optimize import minimize

from bench.panda import panda_urdf
from loadopt_ros import search
from loadopt_ros.model import RobotModel
from loadopt_ros.manifold import TaskManifold
from loadopt_ros.task import LoadTask

# the reference value of a task is the best of the reference search and this longer run with
# another RNG seed (so that it is the best known value, not one more method)
LONG_REFERENCE = replace(
    search.REFERENCE, seed=7, n_seeds=300, n_seeds_multistart=800, n_multistart=300
)
MASKS = {"fixed": [1, 1, 1, 1, 1, 1], "free_rz": [1, 1, 1, 1, 1, 0], "free_xy": [0, 0, 1, 1, 1, 1]}
OBJECTIVES = ("rms", "max", "force")
DENSE_SEEDS = 4000  # IK seeds of the dense check of a NO_ADMISSIBLE_CONFIGURATION task
PUSH = {"yumi_right": 5.0, "yumi": 5.0, "ur5e_track": 40.0, "panda": 20.0, "gantry": 100.0}


def load_robot(name, gravity=True):
    if name == "panda":
        return RobotModel.from_urdf(
            panda_urdf(),
            "panda_hand_tcp",
            gravity=gravity,
            locked_joints={"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02},
        )
    from loadopt_ros import robots

    info = robots.model_info(name)
    return RobotModel.from_urdf(
        str(info.urdf_path), info.tcp_frame, info.base_frame, info.locked_joints, gravity=gravity
    )


def suite(quick=False):
    """[(robot name, gravity, mask name, LoadTask)], deterministic."""
    rng = np.random.default_rng(2024)
    out = []
    per_robot = 3 if quick else 12
    for name in ("yumi_right", "yumi", "ur5e_track", "panda"):
        models = {True: load_robot(name, True), False: load_robot(name, False)}
        for k in range(per_robot):
            mask = "fixed" if k % 2 == 0 else ("free_rz" if k % 4 == 1 else "free_xy")
            gravity = k % 4 != 3
            m = models[gravity]
            lo, hi = m.lower + 0.15, m.upper - 0.15
            q = rng.uniform(lo, hi)
            p, quat = m.tcp_pose(q)
            q_init = np.clip(q + rng.normal(scale=0.05, size=m.nq), lo, hi)
            task = LoadTask(
                position=p,
                orientation=quat,
                wrench=[0, 0, -PUSH[name], 0, 0, 0],
                fixed_axes=MASKS[mask],
                objective=OBJECTIVES[k % 3],
                q_init=q_init,
            )
            out.append((name, gravity, mask, task))
    m = load_robot("gantry")
    for k in range(0 if quick else 2):
        q = rng.uniform(m.lower, m.upper)
        p, quat = m.tcp_pose(q)
        out.append(
            (
                "gantry",
                True,
                "fixed",
                LoadTask(
                    position=p, orientation=quat, wrench=[0, 0, -PUSH["gantry"], 0, 0, 0], q_init=q
                ),
            )
        )
    return out


def naive_slsqp(model, task, q0):
    """What a user would write: one SLSQP from the projected start, numeric gradients."""
    man = TaskManifold(model, task)
    prob = search.Problem(model, task, deadline=time.perf_counter() + 60)

    def cost(q):
        e, J, G, a = prob.point(q)
        return prob.cost_of(G, a)

    def held(q):
        p, R, _ = model.kinematics(q)
        return man.error(p, R)[man.fixed]

    t = time.perf_counter()
    bounds = [
        (lo if np.isfinite(lo) else None, hi if np.isfinite(hi) else None)
        for lo, hi in zip(man.lo, man.hi)
    ]
    res = minimize(
        cost,
        q0,
        method="SLSQP",
        bounds=bounds,
        constraints=[{"type": "eq", "fun": held}],
        options={"maxiter": 200},
    )
    dt = time.perf_counter() - t
    q = res.x
    c, e, J, ok = prob.evaluate(q)
    return {"cost": float(c), "time": dt, "admissible": bool(ok)}


def within(cost, ref, init):
    """Within 0.5 % of the reference (or 1e-6 of the initial cost); an admissible answer where
    the reference found none is within (nothing better is known; ``summary`` lists it)."""
    if not np.isfinite(ref):
        return bool(np.isfinite(cost))
    return cost <= ref + 0.005 * abs(ref) or abs(cost - ref) <= 1e-6 * abs(init)


def gap(cost, ref):
    return 100.0 * (cost - ref) / max(abs(ref), 1e-12)


def run(quick=False, collision=True):
    rows = []
    for name, gravity, mask, task in suite(quick):
        model = load_robot(name, gravity)
        task = replace(task, collision=collision)
        ref_task = task
        ref = search.solve(model, ref_task, reference=True)
        ref_long = search.solve(model, ref_task, settings=LONG_REFERENCE)
        costs = [c for c in (ref.cost, ref_long.cost) if np.isfinite(c)]
        ref_cost = float(min(costs)) if costs else float("nan")
        t, c = time.perf_counter(), time.process_time()
        res = search.solve(model, task)
        t_default, cpu_default = time.perf_counter() - t, time.process_time() - c
        meth = search.method_search(model, task)
        row = {
            "robot": name,
            "nq": model.nq,
            "gravity": gravity,
            "mask": mask,
            "objective": task.objective,
            "status": res.status.name,
            "ref_status": ref.status.name,
            "initial": res.initial_cost,
            "ref": ref_cost,
            "ref_search": ref.cost,
            "ref_long": ref_long.cost,
            "ref_long_time": ref_long.solve_time_s,
            "default": res.cost,
            "time": t_default,
            "cpu": cpu_default,
            "ref_time": ref.solve_time_s,
            "method": meth.cost,
            "method_time": meth.solve_time_s,
        }
        if res.status.name == "NO_ADMISSIBLE_CONFIGURATION":
            from bench.collision_bench import dense_clearance

            row["dense"] = dense_clearance(model, task, DENSE_SEEDS)
        if res.q_initial is not None:
            nv = naive_slsqp(model, task, res.q_initial)
            row.update(
                naive=nv["cost"] if nv["admissible"] else float("nan"),
                naive_time=nv["time"],
                naive_admissible=nv["admissible"],
            )
        rows.append(row)
        print(
            f"{name:11s} {mask:8s} {task.objective:5s} g={int(gravity)} {res.status.name:22s} "
            f"default {row['default']:10.5g} ({1e3 * t_default:6.1f} ms)  ref {row['ref']:10.5g} "
            f"({row['ref_time']:5.2f} s)  method {row['method']:10.5g}  naive "
            f"{row.get('naive', float('nan')):10.5g}",
            flush=True,
        )
    return rows


def no_admissible(r):
    """The default answered NO_ADMISSIBLE_CONFIGURATION and the reference found nothing either."""
    return r["status"] == "NO_ADMISSIBLE_CONFIGURATION" and not np.isfinite(r["ref"])


def confirmed(r):
    """``no_admissible`` and the dense sample has no configuration that keeps the margin."""
    return no_admissible(r) and "dense" in r and r["dense"]["kept"] == 0.0


def summary(rows):
    lines = []
    dep = [r for r in rows if r["status"] != "CONFIGURATION_INDEPENDENT"]
    none = [r for r in dep if no_admissible(r)]
    scored = [r for r in dep if not no_admissible(r)]
    ok = [within(r["default"], r["ref"], r["initial"]) for r in scored]
    lines.append(
        f"- tasks: {len(rows)} ({len(dep)} configuration-dependent"
        + (f", of which {len(none)} without an admissible configuration" if none else "")
        + "); default within 0.5 % of the reference (or 1e-6 of the initial cost)"
        + (" on the tasks with an admissible answer" if none else "")
        + f": **{sum(ok)}/{len(ok)} = {100 * np.mean(ok):.1f} %**"
    )
    if none:
        c = [r for r in none if confirmed(r)]
        lines.append(
            f"- NO_ADMISSIBLE_CONFIGURATION with the reference finding none either: {len(none)} "
            f"tasks, {len(c)} of them confirmed by the dense check ({DENSE_SEEDS} IK seeds "
            "without collision, coal on every solution: none keeps the margin): "
            + "; ".join(
                f"{r['robot']} {r['mask']} {r['objective']} (best of "
                f"{r['dense']['solutions']} IK solutions {1000 * r['dense']['best']:.1f} mm, "
                f"{' / '.join(r['dense']['pair'] or [])}; {100 * r['dense']['free']:.0f} % "
                "free of overlap)"
                for r in none
                if "dense" in r
            )
        )
    lines.append("")
    lines.append(
        "| robots | mask | tasks | default median ms | default p95 ms | default CPU median / p95 "
        "ms | "
        "within 0.5 % | method within 0.5 % | method median ms | naive SLSQP within 0.5 % | naive "
        "infeasible | "
        "naive median ms |"
    )
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for mask in MASKS:
        for group, sel in (
            ("7-joint", lambda r: r["nq"] == 7),
            ("gantry", lambda r: r["robot"] == "gantry"),
        ):
            rs_all = [r for r in rows if r["mask"] == mask and sel(r)]
            if not rs_all:
                continue
            t = np.array([r["time"] for r in rs_all]) * 1e3  # every solve, also NO_ADMISSIBLE
            tc = np.array([r.get("cpu", np.nan) for r in rs_all]) * 1e3
            rs = [r for r in rs_all if not no_admissible(r)]  # quality: admissible tasks only
            w = [within(r["default"], r["ref"], r["initial"]) for r in rs]
            wm = [within(r["method"], r["ref"], r["initial"]) for r in rs]
            wn = [
                np.isfinite(r.get("naive", np.nan)) and within(r["naive"], r["ref"], r["initial"])
                for r in rs
            ]
            ninf = sum(not r.get("naive_admissible", False) for r in rs)
            tm = np.median([r["method_time"] for r in rs]) * 1e3
            tn = np.median([r.get("naive_time", np.nan) for r in rs]) * 1e3
            lines.append(
                f"| {group} | {mask} | {len(rs_all)} | {np.median(t):.1f} | "
                f"{np.percentile(t, 95):.1f} | "
                f"{np.median(tc):.1f} / {np.percentile(tc, 95):.1f} | {sum(w)}/{len(w)} | "
                f"{sum(wm)}/{len(wm)} | {tm:.1f} | {sum(wn)}/{len(wn)} | {ninf} | {tn:.1f} |"
            )
    gaps_m = [gap(r["method"], r["ref"]) for r in scored]
    gaps_m = [g for g in gaps_m if np.isfinite(g)]
    gaps_n = [gap(r["naive"], r["ref"]) for r in scored if np.isfinite(r.get("naive", np.nan))]
    gaps_d = [g for g in (gap(r["default"], r["ref"]) for r in scored) if np.isfinite(g)]
    lines.append("")
    lines.append(
        f"- cost gap to the reference, 100 (cost - ref) / |ref|, median / max: default "
        f"{np.median(gaps_d):.3f} / {np.max(gaps_d):.2f} %; method's search "
        f"{np.median(gaps_m):.2f} / "
        f"{np.max(gaps_m):.1f} %; naive SLSQP (admissible results only) "
        f"{np.median(gaps_n) if gaps_n else float('nan'):.2f} / "
        f"{np.max(gaps_n) if gaps_n else float('nan'):.1f} %"
    )
    lines.append(
        f"- reference solve time median {np.median([r['ref_time'] for r in rows]):.2f} s "
        f"(the longer check run: {np.median([r['ref_long_time'] for r in rows]):.2f} s)"
    )
    improved = [
        gap(r["ref_search"], r["ref_long"])
        for r in scored
        if r["ref_long"] < r["ref_search"] - 1e-6 * max(abs(r["ref_search"]), 1e-12)
    ]
    lines.append(
        "- reference value = best of the reference search and the longer check run with another "
        "seed; "
        f"the check run improved on the reference search on {len(improved)} tasks"
        + (f" (by up to {max(improved):.2f} %)" if improved else "")
    )
    # the reference must be the best known value: count where anything beat it
    beaten = []
    for r in scored:
        for key in ("default", "method", "naive"):
            v = r.get(key, np.nan)
            if np.isfinite(v) and not np.isfinite(r["ref"]):
                beaten.append(
                    f"{r['robot']} {r['mask']} {r['objective']} ({key} {v:.6g}: admissible, the "
                    "reference found no admissible configuration)"
                )
            elif np.isfinite(v) and v < r["ref"] - 1e-6 * max(abs(r["ref"]), 1e-12):
                beaten.append(
                    f"{r['robot']} {r['mask']} {r['objective']} ({key} {v:.6g} < ref "
                    f"{r['ref']:.6g})"
                )
    lines.append(
        f"- tasks where a method beat the reference by more than 1e-6 relative: {len(beaten)}"
        + (": " + "; ".join(beaten) if beaten else "")
    )
    return "\n".join(lines)


def machine():
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    nproc = subprocess.run(["nproc"], capture_output=True, text=True).stdout.strip()
    load = " ".join(f"{v:.2f}" for v in os.getloadavg())
    return f"{cpu}, nproc {nproc}, Python {platform.python_version()}, load average {load}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="12 tasks only")
    ap.add_argument(
        "--no-collision",
        action="store_true",
        help="collision: false in every task (the suite's figures before collision checking)",
    )
    ap.add_argument("--out", default=None, help="JSON output (default: see the docstring)")
    ap.add_argument(
        "--summary-of",
        metavar="JSON",
        help="print the summary of the rows of an earlier run's JSON (no solving)",
    )
    ap.add_argument(
        "--baseline",
        metavar="REV",
        help="time the suite's default solves (no reference) beside commit REV in the same run "
        "and print the ratios new/old per group (bench/baseline.py); --quick: 24 of the tasks",
    )
    args = ap.parse_args(argv)
    if args.baseline:
        return baseline_main(args.baseline, args.quick, not args.no_collision)
    if args.summary_of:
        with open(args.summary_of) as f:
            print(summary(json.load(f)["rows"]))
        return
    here = os.path.dirname(__file__)
    out = args.out or os.path.join(
        here, "solver_bench.json" if args.no_collision else "solver_bench_collision.json"
    )
    t = time.time()
    before = machine()
    rows = run(args.quick, collision=not args.no_collision)
    text = summary(rows)
    print()
    print(f"machine at the start: {before}")
    print(f"machine at the end: {machine()}; wall time {time.time() - t:.0f} s")
    print(text)
    with open(out, "w") as f:
        json.dump(
            {"machine": before, "machine_end": machine(), "rows": rows, "summary": text},
            f,
            indent=1,
        )


def baseline_main(rev, quick, collision):
    """``--baseline REV``: CPU time per solve of this checkout and REV, ratios per group; with
    collision on, also collision on / off of this checkout on the same tasks."""
    from bench import baseline

    args = ["solver"] + (["--quick"] if quick else []) + (["--collision"] if collision else [])
    print(f"machine at the start: {machine()}", flush=True)
    old, new, commit = baseline.timed_pair(rev, args)
    groups = [
        (f"7-joint {mask}", lambda r, mask=mask: r["nq"] == 7 and r["mask"] == mask)
        for mask in MASKS
    ]
    groups += [
        ("gantry", lambda r: r["robot"] == "gantry"),
        ("all 7-joint", lambda r: r["nq"] == 7),
    ]
    print(f"machine at the end: {machine()}")
    print(f"collision {'on' if collision else 'off'}; old = {commit[:10]}, new = this checkout")
    print("\n".join(baseline.ratio_table(old, new, groups)))
    by_id = {r["id"]: r for r in old}
    print("the 5 tasks of the largest new/old CPU ratio: id robot mask status, ms old -> new")
    for r in sorted(new, key=lambda r: -r["cpu"] / by_id[r["id"]]["cpu"])[:5]:
        o = by_id[r["id"]]
        print(f"  {r['id']:3d} {r['robot']:<11} {r['mask']:8s} {r['status']}: "
              f"{1e3 * o['cpu']:.1f} -> {1e3 * r['cpu']:.1f}")  # fmt: skip
    if collision:
        off = baseline.best_of([baseline.run_worker(baseline.REPO, args[:-1]) for _ in range(2)])
        print(
            "\ncollision on / off, this checkout (old = collision off, new = collision on; the "
            "last column compares the answers of two different problems)"
        )
        print("\n".join(baseline.ratio_table(off, new, groups)))


if __name__ == "__main__":
    main()
