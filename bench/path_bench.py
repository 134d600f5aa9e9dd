"""Path benchmark: ``solve_path`` against two baselines on the same paths, in the same run.

    python -m bench.path_bench          # 20 paths of 50-100 waypoints -> bench/path_bench.json
    python -m bench.path_bench --quick  # 6 lines + 7 paths of the other kinds, 50 waypoints
    python -m bench.path_bench --baseline 15192bc [--quick]  # CPU time per waypoint of
                                        # solve_path beside an older commit (bench/baseline.py)

Paths (deterministic, fixed seed): straight lines with constant orientation from the TCP pose of a
random configuration (the start), in a random direction (elevation within +-30 deg), the tool
pushing down (5 N YuMi, 40 N UR5e, 20 N panda), every pose fully held, the default
``max_joint_step`` (5 % of each joint's range), objective rms, on yumi_right, ur5e_track and panda
(example-robot-data) in turn. A generated line is kept only when baseline (a) reaches every
waypoint (so that both baselines are defined); the bench counts the lines it dropped and whether
``solve_path`` found a path on them.

Beside the lines, the other kinds of ``bench/path_kinds.py`` (hole grids on yumi_right and
panda, free-rz rows on ur5e_track and yumi_right, turning arcs on all three; 50 waypoints with
``--quick``, 80 without; per kind and robot the first 1 (``--quick``) or 2 candidates the
follower completes). ``python -m bench.path_reference`` compares every path with a ladder-graph
reference of the bench's own (dense sampling, exact DP).

Baselines: (a) the IK follower (``loadopt_ros.path.follower``: each waypoint's IK from the previous
configuration, jump threshold = max_joint_step; like MoveIt's Cartesian path), (b) every waypoint
solved alone by ``search.solve`` (default settings). Per path: path cost (sum of the waypoints'
rms costs), worst waypoint cost, largest joint step (and whether it exceeds the maximum), time
(wall and CPU of this process).
"""

import argparse
import json
import os
import time

import numpy as np

from bench import path_kinds
from bench.solver_bench import load_robot, machine
from loadopt_ros import search
from loadopt_ros.path import PathTask, line_waypoints, solve_path
from loadopt_ros.path.follower import follow
from loadopt_ros.path.report import largest_step, step_matrix

ROBOTS = ("yumi_right", "panda", "ur5e_track")
PUSH = {"yumi_right": 5.0, "ur5e_track": 40.0, "panda": 20.0}
LENGTH = {"yumi_right": (0.15, 0.25), "panda": (0.2, 0.3), "ur5e_track": (0.5, 1.0)}  # m


def random_line(model, name, rng, count):
    """One PathTask: a line from the TCP pose of a random configuration (the start)."""
    q0 = rng.uniform(model.lower + 0.2, model.upper - 0.2)
    p, quat = model.tcp_pose(q0)
    az, el = rng.uniform(-np.pi, np.pi), rng.uniform(-np.pi / 6, np.pi / 6)
    d = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    length = rng.uniform(*LENGTH[name])
    wps = line_waypoints(p, p + length * d, count, quat)
    pt = PathTask(waypoints=wps, wrench=[0, 0, -PUSH[name], 0, 0, 0], q_start=q0)
    pt.validate(model)
    return pt, length


def path_figures(Q, costs, periodic, max_step):
    """Path cost (sum), worst waypoint, largest joint step (periodic joints wrapped) and whether
    any step exceeds max_step."""
    Q = np.asarray(Q)
    st = largest_step(Q, periodic)
    big = 0.0 if st is None else st.size
    steps = np.abs(step_matrix(Q[1:], Q[:-1], periodic))
    over = bool(np.any(steps > max_step * (1 + 1e-9)))
    return {
        "cost": float(np.sum(costs)),
        "worst": float(np.max(costs)),
        "largest_step": big,
        "step_over_max": over,
    }


def run_baseline_a(model, pt):
    """Baseline (a), the IK follower: figures and times, or None if it stops."""
    t, c = time.perf_counter(), time.process_time()
    f = follow(model, pt)
    dt, dc = time.perf_counter() - t, time.process_time() - c
    if not f.complete:
        return None
    costs = [search.Problem(model, tk, np.inf).evaluate(q)[0] for tk, q in zip(pt.tasks, f.Q)]
    per = model.continuous  # real steps: multi-turn joints are not wrapped (joints.py)
    out = path_figures(f.Q, costs, per, pt.max_joint_step)
    out.update(time=dt, cpu=dc)
    return out


def run_baseline_b(model, pt):
    """Baseline (b), every waypoint alone by search.solve: figures and times."""
    t, c = time.perf_counter(), time.process_time()
    res = [search.solve(model, tk) for tk in pt.tasks]
    dt, dc = time.perf_counter() - t, time.process_time() - c
    if any(r.q is None for r in res):
        return {"cost": None, "time": dt, "cpu": dc}
    per = model.continuous  # real steps: multi-turn joints are not wrapped (joints.py)
    out = path_figures(np.array([r.q for r in res]), [r.cost for r in res], per, pt.max_joint_step)
    out.update(time=dt, cpu=dc)
    return out


def run_path(model, pt):
    """solve_path: status, figures (complete paths) and times."""
    t, c = time.perf_counter(), time.process_time()
    res = solve_path(model, pt)
    dt, dc = time.perf_counter() - t, time.process_time() - c
    out = {"status": res.status.name, "time": dt, "cpu": dc, "dp_cost": res.dp_cost}
    if res.q is not None and res.complete:
        per = model.continuous  # real steps: multi-turn joints are not wrapped (joints.py)
        out.update(path_figures(res.q, res.costs, per, pt.max_joint_step))
        out["candidates_median"] = float(np.median(res.candidates))
    return out


def make_paths(n_paths, quick, rng):
    """(robot name, PathTask, length) x n_paths whose follower completes, and the dropped lines."""
    models = {name: load_robot(name) for name in ROBOTS}
    paths, dropped = [], []
    k = 0
    while len(paths) < n_paths:
        name = ROBOTS[k % len(ROBOTS)]
        k += 1
        count = 50 if quick else int(rng.integers(50, 101))
        pt, length = random_line(models[name], name, rng, count)
        if follow(models[name], pt).complete:
            paths.append((name, pt, length))
        else:
            dropped.append((name, pt, length))
    return models, paths, dropped


def kind_paths(models, quick):
    """(kind, robot name, PathTask) of the other kinds (bench/path_kinds.py) the follower
    completes: 1 per kind and robot of 50 waypoints (quick), else 2 of 80."""
    rows = path_kinds.kept(
        models, 50 if quick else 80, 1 if quick else 2, lambda m, pt: follow(m, pt).complete
    )
    return [(path_kinds.from_id(pid)[0], name, pt) for pid, name, pt in rows]


def bench_paths(quick):
    """Every path of the bench as (kind, robot name, model, PathTask): the lines, then the
    other kinds."""
    models, paths, _ = make_paths(6 if quick else 20, quick, np.random.default_rng(11))
    out = [("line", name, models[name], pt) for name, pt, _ in paths]
    return out + [(kd, name, models[name], pt) for kd, name, pt in kind_paths(models, quick)]


def median(xs):
    """Median of the non-None values (nan for none)."""
    xs = [x for x in xs if x is not None]
    return float(np.median(xs)) if xs else float("nan")


def row_text(r):
    """One printed row per path."""
    a, b, p = r["a"], r["b"], r["path"]
    bc = f"{b['cost']:9.2f} {b['largest_step']:5.2f}" if b.get("cost") is not None else " " * 15
    nan = float("nan")
    return (
        f"{r.get('kind', 'line'):<11} {r['robot']:<11} {r['n']:4d} {r['length']:5.2f} | "
        f"path {p.get('cost', nan):9.2f} "
        f"w {p.get('worst', nan):7.3f} s {p.get('largest_step', nan):5.3f} "
        f"{1e3 * p['time'] / r['n']:6.1f} ms/wp | (a) {a['cost']:9.2f} w {a['worst']:7.3f} "
        f"s {a['largest_step']:5.3f} | (b) {bc} {1e3 * b['time'] / r['n']:6.1f} ms/wp"
    )


def summary(rows, dropped_found, n_dropped):
    """The summary lines (the figures docs/benchmarks.md quotes)."""
    n = len(rows)
    ok = [r for r in rows if r["path"].get("cost") is not None]
    le_a = sum(r["path"]["cost"] <= r["a"]["cost"] * (1 + 1e-9) for r in ok)
    red = {id(r): 100 * (r["a"]["cost"] - r["path"]["cost"]) / r["a"]["cost"] for r in ok}
    not_opt = [r for r in ok if r["b"].get("cost") and r["a"]["cost"] > 1.01 * r["b"]["cost"]]
    ms = [1e3 * r["path"]["time"] / r["n"] for r in rows]
    cpu = [1e3 * r["path"]["cpu"] / r["n"] for r in rows]
    over = {k: sum(bool(r[k].get("step_over_max")) for r in rows) for k in ("path", "a", "b")}
    gap_b = [
        100 * (r["path"]["cost"] - r["b"]["cost"]) / r["b"]["cost"]
        for r in ok
        if r["b"].get("cost")
    ]
    return [
        f"- paths: {n} ({sum(r['n'] for r in rows)} waypoints); complete and SUCCESS: "
        f"{sum(r['path']['status'] == 'SUCCESS' for r in rows)}/{n}",
        f"- path cost <= baseline (a) (IK follower): {le_a}/{n}",
        f"- reduction vs (a), median over all paths: {median(list(red.values())):.1f} %; over the "
        f"{len(not_opt)} paths where the start's branch is not already optimal "
        f"((a) > 1.01 x (b)): "
        f"median {median([red[id(r)] for r in not_opt]):.1f} %, min "
        f"{min([red[id(r)] for r in not_opt], default=float('nan')):.1f} %",
        f"- path cost vs (b) (per-pose optima, which jump): median {median(gap_b):+.2f} %, max "
        f"{max(gap_b, default=float('nan')):+.2f} %",
        f"- steps above max_joint_step: path {over['path']}/{n}, (a) {over['a']}/{n}, "
        f"(b) {over['b']}/{n} "
        f"(largest step of (b): median {median([r['b'].get('largest_step') for r in rows]):.2f})",
        f"- time per waypoint (fully held 7-joint paths): median {median(ms):.1f} ms, p95 "
        f"{float(np.percentile(ms, 95)):.1f} ms (CPU median {median(cpu):.1f} ms); (a) median "
        f"{median([1e3 * r['a']['time'] / r['n'] for r in rows]):.2f} ms, (b) median "
        f"{median([1e3 * r['b']['time'] / r['n'] for r in rows]):.1f} ms",
        f"- lines dropped because (a) stopped (IK failure or a jump): {n_dropped}; solve_path "
        f"found a complete path on {dropped_found[0]} of the {dropped_found[1]} it was run on",
    ]


def main(argv=None):
    """Run the suite, print rows and the summary, write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="6 paths of 50 waypoints")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "path_bench.json"))
    ap.add_argument(
        "--baseline",
        metavar="REV",
        help="time solve_path on the paths beside commit REV in the same run, print the ratios",
    )
    args = ap.parse_args(argv)
    if args.baseline:
        return baseline_main(args.baseline, args.quick)
    t0 = time.perf_counter()
    start_machine = machine()
    print(f"machine at the start: {start_machine}", flush=True)
    models, paths, dropped = make_paths(
        6 if args.quick else 20, args.quick, np.random.default_rng(11)
    )
    rows = []
    for name, pt, length in paths:
        m = models[name]
        r = {"kind": "line", "robot": name, "n": pt.n, "length": length}
        r["path"], r["a"], r["b"] = run_path(m, pt), run_baseline_a(m, pt), run_baseline_b(m, pt)
        rows.append(r)
        print(row_text(r), flush=True)
    for kind, name, pt in kind_paths(models, args.quick):
        m = models[name]
        r = {"kind": kind, "robot": name, "n": pt.n, "length": float("nan")}
        r["path"], r["a"], r["b"] = run_path(m, pt), run_baseline_a(m, pt), run_baseline_b(m, pt)
        rows.append(r)
        print(row_text(r), flush=True)
    found = 0
    tried = dropped[: (3 if args.quick else 10)]
    for name, pt, _ in tried:
        found += run_path(models[name], pt).get("cost") is not None
    lines = summary(rows, (found, len(tried)), len(dropped))
    end_machine = machine()
    print(f"machine at the end: {end_machine}; wall time {time.perf_counter() - t0:.0f} s")
    print("\n".join(lines))
    with open(args.out, "w") as f:
        json.dump(
            {
                "machine_start": start_machine,
                "machine_end": end_machine,
                "rows": rows,
                "summary": lines,
            },
            f,
            indent=1,
        )


def baseline_main(rev, quick):
    """``--baseline REV``: CPU time per waypoint of solve_path here and at REV, per robot."""
    from bench import baseline

    print(f"machine at the start: {machine()}", flush=True)
    # the lines this checkout's follower completes (make_paths' rule), the same for both: asked
    # of the worker (bench/times_worker.py kept) run on this checkout
    count = ["kept", "--count", str(6 if quick else 20)] + (["--quick"] if quick else [])
    ids = baseline.run_worker(baseline.REPO, count)
    args = ["paths", "--ids", ",".join(map(str, ids))] + (["--quick"] if quick else [])
    old, new, commit = baseline.timed_pair(rev, args)
    groups = [(name, lambda r, name=name: r["robot"] == name) for name in ROBOTS]
    kinds = ["line"] + list(path_kinds.KIND_IDS)
    groups += [(kd, lambda r, kd=kd: r.get("kind", "line") == kd) for kd in kinds]
    groups.append(("all", lambda r: True))
    print(f"machine at the end: {machine()}")
    print(f"old = {commit[:10]}, new = this checkout; per path: robot, waypoints, ms/wp")
    by_id = {r["id"]: r for r in old}
    for r in new:
        o = by_id[r["id"]]
        print(f"  {r.get('kind', 'line'):<11} {r['robot']:<11} {r['n']:4d} "
              f"{1e3 * o['cpu']:6.1f} -> {1e3 * r['cpu']:6.1f}  "
              f"{o['status']} -> {r['status']}, cost {o['cost']} -> {r['cost']}")  # fmt: skip
    print("\n".join(baseline.ratio_table(old, new, groups, unit="ms per waypoint")))


if __name__ == "__main__":
    main()
