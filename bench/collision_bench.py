"""Collision benchmark: collision-aware answers on yumi (both arms), ur5e_track with a
table and a workpiece, and the Franka Panda of example-robot-data (its meshes and SRDF).

    python -m bench.collision_bench            # 40 tasks, writes bench/collision_bench.json
    python -m bench.collision_bench --quick    # 12 tasks, a shorter reference budget

Per task: the default solve with collision (margin 0.01 m), the same task with ``collision:
false`` (time ratio), and a collision-aware reference (``search.REFERENCE`` settings with
collision on, ``--ref-budget`` s). Every answer is checked by a separate coal computation here
(each pair's geometry placed from pinocchio's joint placements, ``coal.distance`` called
directly), not by the solver's flag: distance >= margin - 1e-5 m. Quality: cost within 0.5 %
of the best of the reference and the default answer.

Tasks (fixed seed): a random configuration that is collision-free with the margin gives the pose
and is the start; masks fully fixed and free rotation about base z alternate; tool pushing
5 N (yumi), 40 N (ur5e_track), 20 N (panda) down. yumi: the right arm with the left locked as in
config/yumi.yaml, and the left arm with the right arm locked in the mirrored pose; ur5e_track:
a tool-down start, table plane z = 0 (touching: track links) and a box workpiece from the table
up to the start's TCP (touching: tool);
panda: floor plane z = 0 (touching: panda_link0).
"""

import argparse
import json
import os
import platform
import statistics
import time
from dataclasses import replace

import numpy as np
import pinocchio as pin

import coal
from bench.panda import panda_urdf
from loadopt_ros import robots, search
from loadopt_ros.collision import Obstacle
from loadopt_ros.model import RobotModel
from loadopt_ros.task import LoadTask

MARGIN = 0.01
CHECK_TOL = 1e-5
OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "collision_bench.json")
MASKS = {"fixed": [1, 1, 1, 1, 1, 1], "free_rz": [1, 1, 1, 1, 1, 0]}
YUMI_TUCK_DEG = [0, -130, 135, 30, 0, 40, 0]  # config/yumi.yaml, chain order


def models():
    """name -> (RobotModel, push N) of the benchmark's robots."""
    info = robots.model_info("yumi")
    srdf = str(info.urdf_path.with_suffix(".srdf"))
    right = RobotModel.from_urdf(
        str(info.urdf_path), "yumi_tcp_r", info.base_frame, info.locked_joints, srdf=srdf
    )
    chain = ["1", "2", "7", "3", "4", "5", "6"]
    lock_r = {f"yumi_joint_{c}_r": np.radians(v) for c, v in zip(chain, YUMI_TUCK_DEG)}
    left = RobotModel.from_urdf(
        str(info.urdf_path), "yumi_tcp_l", info.base_frame, lock_r, srdf=srdf
    )
    ur = robots.model_info("ur5e_track")
    ur5e = RobotModel.from_urdf(
        str(ur.urdf_path), ur.tcp_frame, ur.base_frame, srdf=str(ur.urdf_path.with_suffix(".srdf"))
    )
    p_urdf = panda_urdf()
    panda = RobotModel.from_urdf(
        p_urdf,
        "panda_hand_tcp",
        locked_joints={"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02},
        srdf=p_urdf.replace("urdf/panda.urdf", "srdf/panda.srdf"),
    )
    return {
        "yumi_r": (right, 5.0),
        "yumi_l": (left, 5.0),
        "ur5e_track": (ur5e, 40.0),
        "panda": (panda, 20.0),
    }


def _shape(ob):
    if ob.shape == "box":
        return coal.Box(*ob.dimensions)
    n = np.array(ob.dimensions[:3])
    return coal.Halfspace(n / np.linalg.norm(n), ob.dimensions[3] / np.linalg.norm(n))


def check_distance(model, q, obstacles=()):
    """(smallest signed distance (m), pair) at q by coal called directly on every self pair and
    every (link, obstacle) pair: independent of the solver's PairSet and flags."""
    cm = model.collision_model()
    m = model.pin_model
    d = m.createData()
    pin.forwardKinematics(m, d, model.to_pinocchio(q))
    objs = cm.geom.geometryObjects

    def tf(o):
        M = d.oMi[o.parentJoint] * o.placement
        return coal.Transform3s(M.rotation, M.translation)

    def dist(g1, t1, g2, t2):
        return coal.distance(g1, t1, g2, t2, coal.DistanceRequest(), coal.DistanceResult())

    best = (np.inf, None)
    for i, j in cm.self_pairs:
        v = dist(objs[i].geometry, tf(objs[i]), objs[j].geometry, tf(objs[j]))
        best = min(best, (v, (cm.links[i], cm.links[j])), key=lambda x: x[0])
    for ob in obstacles:
        M = model.oMb * pin.SE3(
            pin.Quaternion(*ob.orientation[3:], *ob.orientation[:3]).matrix(),
            np.array(ob.position),
        )
        t_ob = coal.Transform3s(M.rotation, M.translation)
        for g, o in enumerate(objs):
            if cm.links[g] in ob.touch_links or o.parentJoint == 0:
                continue
            v = dist(o.geometry, tf(o), _shape(ob), t_ob)
            best = min(best, (v, (cm.links[g], ob.id)), key=lambda x: x[0])
    return best


def dense_clearance(model, task, n_seeds=3000, seed=7):
    """An independent look at whether a pose has a configuration that keeps the margin: IK
    (collision off) from ``n_seeds`` random seeds (fixed RNG), every solution judged by
    ``check_distance`` (coal directly, the task's obstacles). Returns a dict: ``solutions``,
    ``best`` (the largest smallest-distance among them, m), ``pair`` (its closest pair),
    ``free`` (fraction with d >= 0), ``kept`` (fraction with d >= task.collision_margin - 1e-5).
    A sample, not a proof: its density is the number of solutions over the self-motion."""
    from loadopt_ros.manifold import TaskManifold

    man = TaskManifold(model, replace(task, collision=False))
    rng = np.random.default_rng(seed)
    seeds = rng.uniform(man.seed_lo, man.seed_hi, size=(n_seeds, model.nq))
    sols = [p.q for p in man.project_many(seeds) if p.ok]
    found = [check_distance(model, q, task.obstacles) for q in sols]
    if not found:
        return {"solutions": 0, "best": float("nan"), "pair": None, "free": 0.0, "kept": 0.0}
    best = max(found, key=lambda x: x[0])
    d = np.array([x[0] for x in found])
    return {
        "solutions": len(sols),
        "best": float(best[0]),
        "pair": list(best[1]),
        "free": float(np.mean(d >= 0)),
        "kept": float(np.mean(d >= task.collision_margin - CHECK_TOL)),
    }


def _cell(name, model, q):
    """The obstacles of a robot's cell for the start q (the workpiece under q's TCP)."""
    if name == "ur5e_track":
        p, _ = model.tcp_pose(q)
        h = float(p[2])
        table = Obstacle(
            "table", "plane", (0, 0, 1, 0.0), touch_links=("track_base", "track_carriage")
        )
        work = Obstacle(
            "workpiece", "box", (0.2, 0.2, h), position=(p[0], p[1], h / 2), touch_links=("tool",)
        )
        return (table, work)
    if name == "panda":
        return (Obstacle("floor", "plane", (0, 0, 1, 0.0), touch_links=("panda_link0",)),)
    return ()


def _tool_down(model, q, max_tilt=0.5):
    """ur5e_track: the tool's z axis within max_tilt rad of base -z and the TCP 0.05-0.4 m up."""
    p, quat = model.tcp_pose(q)
    x, y, z, w = quat
    z_axis_z = 1 - 2 * (x * x + y * y)
    return z_axis_z < -np.cos(max_tilt) and 0.05 <= p[2] <= 0.4


def make_task(name, model, push, mask, rng, tries=20000):
    """One task: a start configuration collision-free with the margin (with its cell) and its
    pose; ur5e_track: a tool-down start with the workpiece under its TCP."""
    for _ in range(tries):
        q = rng.uniform(model.lower, model.upper)
        if name == "ur5e_track" and not _tool_down(model, q):
            continue
        obstacles = _cell(name, model, q)
        if check_distance(model, q, obstacles)[0] < MARGIN + 0.005:
            continue
        p, quat = model.tcp_pose(q)
        return LoadTask(
            position=p,
            orientation=quat,
            wrench=[0, 0, -push, 0, 0, 0],
            fixed_axes=MASKS[mask],
            obstacles=obstacles,
            q_init=q,
        )
    raise RuntimeError(f"no collision-free start for {name}")


def suite(quick):
    rng = np.random.default_rng(1414)
    per = (
        {"yumi_r": 3, "yumi_l": 3, "ur5e_track": 3, "panda": 3}
        if quick
        else {"yumi_r": 10, "yumi_l": 10, "ur5e_track": 10, "panda": 10}
    )
    out = []
    for name, (model, push) in models().items():
        for k in range(per[name]):
            mask = "fixed" if k % 2 == 0 else "free_rz"
            out.append((name, model, mask, make_task(name, model, push, mask, rng)))
    return out


def run_task(name, model, mask, task, ref_budget):
    c0 = time.process_time()
    res = search.solve(model, task)
    c1 = time.process_time()
    off = search.solve(model, replace(task, collision=False))
    c2 = time.process_time()
    ref = search.solve(
        model,
        replace(task, time_budget=ref_budget),
        settings=replace(search.REFERENCE, min_budget=0.0),
    )
    row = {
        "robot": name,
        "mask": mask,
        "status": res.status.name,
        "time": res.solve_time_s,
        "time_off": off.solve_time_s,
        "cpu": c1 - c0,
        "cpu_off": c2 - c1,
        "cost": float(res.cost),
        "cost_off": float(off.cost),
        "ref_cost": float(ref.cost),
        "ref_status": ref.status.name,
    }
    if res.q is not None:
        d, pair = check_distance(model, res.q, task.obstacles)
        row.update(
            check_distance=float(d), check_pair=list(pair), solver_distance=float(res.min_distance)
        )
    if off.q is not None:
        row["off_distance"] = float(check_distance(model, off.q, task.obstacles)[0])
    best = (
        min(c for c in (row["cost"], row["ref_cost"]) if np.isfinite(c))
        if (np.isfinite(row["cost"]) or np.isfinite(row["ref_cost"]))
        else np.nan
    )
    row["gap_pct"] = 100 * (row["cost"] - best) / abs(best) if np.isfinite(best) else np.nan
    return row


def summary(rows):
    ok = [r for r in rows if "check_distance" in r]
    clean = [r for r in ok if r["check_distance"] >= MARGIN - CHECK_TOL]
    within = [r for r in ok if r["gap_pct"] <= 0.5]
    ratio = [r["time"] / r["time_off"] for r in rows if r["time_off"] > 0]
    cpu_ratio = [r["cpu"] / r["cpu_off"] for r in rows if r["cpu_off"] > 0]
    fixed = [r["time"] for r in rows if r["mask"] == "fixed"]
    off_coll = [r for r in rows if r.get("off_distance", 1) < 0]
    return {
        "tasks": len(rows),
        "answered": len(ok),
        "collision_free_with_margin": len(clean),
        "within_0.5pct_of_reference": len(within),
        "median_time_ratio_vs_no_collision": statistics.median(ratio),
        "median_cpu_ratio_vs_no_collision": statistics.median(cpu_ratio),
        "median_time_s": statistics.median(r["time"] for r in rows),
        "median_time_fixed_s": statistics.median(fixed),
        "median_cpu_fixed_s": statistics.median(r["cpu"] for r in rows if r["mask"] == "fixed"),
        "median_time_fixed_off_s": statistics.median(
            r["time_off"] for r in rows if r["mask"] == "fixed"
        ),
        "no_collision_answers_that_collide": len(off_coll),
        "worst_gap_pct": max(r["gap_pct"] for r in ok),
    }


ROBOT_LABELS = {"yumi_r": "yumi right", "yumi_l": "yumi left"}


def table(rows) -> str:
    """The per robot and mask table of docs/benchmarks.md (markdown), from the rows."""
    out = [
        "| robot | mask | tasks | collision-free (check) | within 0.5 % | smallest checked "
        "distance (m) | median wall ms (off) | median CPU ms (off) | CPU ratio | answers off "
        "that collide |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for robot in dict.fromkeys(r["robot"] for r in rows):
        for mask in MASKS:
            rs = [r for r in rows if r["robot"] == robot and r["mask"] == mask]
            if not rs:
                continue
            ok = [r for r in rs if "check_distance" in r]
            med = statistics.median
            out.append(
                f"| {ROBOT_LABELS.get(robot, robot)} | {mask} | {len(rs)} | "
                f"{sum(r['check_distance'] >= MARGIN - CHECK_TOL for r in ok)} | "
                f"{sum(r['gap_pct'] <= 0.5 for r in ok)} | "
                f"{min(r['check_distance'] for r in ok):.4f} | "
                f"{1000 * med(r['time'] for r in rs):.0f} "
                f"({1000 * med(r['time_off'] for r in rs):.0f}) | "
                f"{1000 * med(r['cpu'] for r in rs):.0f} "
                f"({1000 * med(r['cpu_off'] for r in rs):.0f}) | "
                f"{med(r['cpu'] / r['cpu_off'] for r in rs):.2f} | "
                f"{sum(r.get('off_distance', 1) < 0 for r in rs)} |"
            )
    return "\n".join(out)


def machine():
    model = ""
    try:
        with open("/proc/cpuinfo") as f:
            model = next(x.split(":", 1)[1].strip() for x in f if x.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {
        "cpu": model,
        "nproc": os.cpu_count(),
        "load": os.getloadavg(),
        "python": platform.python_version(),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--ref-budget", type=float, default=None, help="s per reference solve")
    args = ap.parse_args(argv)
    ref_budget = args.ref_budget or (2.0 if args.quick else 6.0)
    t0, load0 = time.time(), os.getloadavg()
    rows = []
    for name, model, mask, task in suite(args.quick):
        row = run_task(name, model, mask, task, ref_budget)
        rows.append(row)
        print(
            f"{name:10s} {mask:7s} {row['status']:28s} cost {row['cost']:.5g} ref "
            f"{row['ref_cost']:.5g} gap {row['gap_pct']:.2f} % "
            f"d {row.get('check_distance', 0):.4f}"
            f" t {1000 * row['time']:.0f} ms (off {1000 * row['time_off']:.0f} ms)"
            f" cpu {1000 * row['cpu']:.0f} ms (off {1000 * row['cpu_off']:.0f} ms)",
            flush=True,
        )
    out = {
        "machine": machine(),
        "load_at_start": load0,
        "ref_budget_s": ref_budget,
        "summary": summary(rows),
        "wall_s": time.time() - t0,
        "rows": rows,
    }
    print(json.dumps(out["summary"], indent=1))
    print(table(rows))
    print(json.dumps(out["machine"]), "load average at the start:", load0)
    if not args.quick:
        with open(OUT, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
