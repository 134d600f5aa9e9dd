"""Follow-mode benchmark: cycle compute time and the load reached, ROS-free.

    python -m bench.online_bench              # 3 starts per robot; bench/online_bench.json
    python -m bench.online_bench --quick      # 1 start per robot
    python -m bench.online_bench --plot docs/img/online_run.png   # + the run of largest reduction

Robots: the 7-joint arms yumi_right (shipped; SRDF) and the Franka Panda of example-robot-data
(its SRDF; a floor plane z = 0 touching panda_link0), collision on (margin 0.01 m), objective
rms, the pose fully held, zeta1 0.05, the default FollowSettings (100 Hz, URDF velocities).
Per start (fixed seed: a collision-free configuration with sigma_min(J) >= 0.03 gives the pose
and is the start): the tool exerts w (20 N down, base -z) from t = 0 and the session runs 5 s on
an ideal position-controlled robot (online.simulate). Reported per start: every cycle's compute
time (wall clock, ``time.perf_counter`` around ``FollowSession.cycle``, and the CPU time of
its thread, ``time.thread_time``: on a shared machine the wall clock includes the time the
process waited for a core), the cost at the start (holding the
posture still), after 1 s and after 5 s, the optimum on the start's branch (the offline SLSQP
refinement, search.refine, from the start), the time until the cost stays within 1 % of that
optimum (``settle_1pct_s``) and the offline global optimum (search.solve from the same start,
default settings, 10 s budget).
"""

import argparse
import json
import os
import platform
import time

import numpy as np

from bench.panda import panda_urdf
from loadopt_ros import robots, solve
from loadopt_ros.collision import Obstacle
from loadopt_ros.constraints import sigma_min
from loadopt_ros.model import RobotModel
from loadopt_ros.online import FollowSession, FollowSettings
from loadopt_ros.online import simulate as sim
from loadopt_ros.search.problem import Problem
from loadopt_ros.search.refine import refine
from loadopt_ros.task import LoadTask

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "online_bench.json")
W1 = np.array([0.0, 0, -20.0, 0, 0, 0])  # the wrench the tool exerts (N, N m), base axes
DURATION = 5.01  # s (the last cycle starts at 5.00 s)


def models():
    info = robots.model_info("yumi_right")
    yumi = RobotModel.from_urdf(
        str(info.urdf_path),
        info.tcp_frame,
        info.base_frame,
        info.locked_joints,
        srdf=str(info.urdf_path.with_suffix(".srdf")),
    )
    p_urdf = panda_urdf()
    panda = RobotModel.from_urdf(
        p_urdf,
        "panda_hand_tcp",
        locked_joints={"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02},
        srdf=p_urdf.replace("urdf/panda.urdf", "srdf/panda.srdf"),
    )
    floor = (Obstacle("floor", "plane", (0, 0, 1, 0.0), touch_links=("panda_link0",)),)
    return {"yumi_right": (yumi, ()), "panda": (panda, floor)}


def starts(model, obstacles, n, seed=21):
    """n collision-free starts with sigma_min(J) >= 0.03 (rad | m)."""
    rng = np.random.default_rng(seed)
    lo, hi = model.lower + 0.2, model.upper - 0.2
    out = []
    while len(out) < n:
        q = rng.uniform(lo, hi)
        p, quat = model.tcp_pose(q)
        task = LoadTask(position=p, orientation=quat, wrench=np.zeros(6), obstacles=obstacles)
        prob = Problem(model, task, time.perf_counter() + 10)
        _, e, J, ok = prob.evaluate(q)
        if ok and sigma_min(J) >= 0.03 and p[2] > 0.1:
            out.append(q)
    return out


def run_case(model, obstacles, q0):
    p, quat = model.tcp_pose(q0)
    opts = LoadTask(position=p, orientation=quat, wrench=np.zeros(6), obstacles=obstacles)
    session = FollowSession(model, opts, FollowSettings())
    robot = sim.PositionRobot(model.joint_names, q0)
    # the session's streams are sensor readings: the environment's wrench on the tool = -w
    tr = sim.run(
        session,
        robot,
        DURATION,
        sim.constant_pose("", p, quat),
        sim.step_wrench("", -W1, -W1, 0.0),
    )
    task = LoadTask(position=p, orientation=quat, wrench=W1, q_init=q0, obstacles=obstacles)
    branch = refine(Problem(model, task, time.perf_counter() + 60), q0, maxiter=300)
    task.time_budget = 10.0
    glob = solve(model, task)
    times = np.array([c.compute_time for c in tr.cycles[1:]])  # the first builds caches
    cpu = np.array([c.cpu_time for c in tr.cycles[1:]])
    return {
        "start": [float(v) for v in q0],
        "compute_ms_median": 1e3 * float(np.median(times)),
        "compute_ms_p99": 1e3 * float(np.percentile(times, 99)),
        "compute_ms_max": 1e3 * float(times.max()),
        "cpu_ms_median": 1e3 * float(np.median(cpu)),
        "cpu_ms_p99": 1e3 * float(np.percentile(cpu, 99)),
        "cycles": int(times.size),
        "cost_hold_still": float(tr.cost[0]),
        "cost_1s": float(tr.cost[100]),
        "cost_5s": float(tr.cost[500]),
        "cost_branch_optimum": float(branch.cost),
        "settle_1pct_s": settle_time(tr.t, tr.cost, branch.cost),
        "cost_global_optimum": float(glob.cost),
        "max_position_error_m": float(np.nanmax(tr.position_error)),
        "max_rotation_error_rad": float(np.nanmax(tr.rotation_error)),
        "held_cycles": int(tr.held.sum()),
        "trace": tr,
    }


def settle_time(t, cost, optimum, within=0.01) -> float:
    """s from t = 0 until the cost stays within ``within`` (relative) of ``optimum`` to the end
    (nan if it never does)."""
    ok = np.asarray(cost) <= (1.0 + within) * optimum
    if not ok[-1]:
        return float("nan")
    bad = np.flatnonzero(~ok)
    return float(t[bad[-1] + 1]) if bad.size else float(t[0])


def machine():
    cpu = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    load = " ".join(f"{v:.1f}" for v in os.getloadavg())
    return f"{cpu}, nproc {os.cpu_count()}, Python {platform.python_version()}, load {load}"


def plot(case, model, path):
    """Load over time against holding still, and the joint trajectories, of one case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tr = case["trace"]
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    a.plot(tr.t, tr.cost, label="follow mode")
    a.axhline(case["cost_hold_still"], color="gray", ls="--", label="holding the posture still")
    a.axhline(case["cost_branch_optimum"], color="green", ls=":", label="optimum on the branch")
    a.axhline(case["cost_global_optimum"], color="red", ls=":", label="global optimum (offline)")
    a.set_ylabel("rms joint load (N m)")
    a.set_title(f"{model}: the tool pushes 20 N down from t = 0, pose held (100 Hz)")
    a.legend(fontsize=8)
    for j in range(tr.q.shape[1]):
        b.plot(tr.t, tr.q[:, j], label=f"joint {j + 1}")
    b.set_xlabel("time (s)")
    b.set_ylabel("joint position (rad)")
    b.legend(fontsize=7, ncol=4)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--plot", default="")
    ap.add_argument("--out", default=OUT)
    args = ap.parse_args(argv)
    t0 = time.monotonic()
    result = {"machine": machine(), "command": "python -m bench.online_bench", "robots": {}}
    first = None
    for name, (model, obstacles) in models().items():
        cases = []
        for q0 in starts(model, obstacles, 1 if args.quick else 3):
            case = run_case(model, obstacles, q0)
            gain = 1.0 - case["cost_5s"] / case["cost_hold_still"]
            if first is None or gain > first[2]:  # the picture: the largest reduction
                first = (case, name, gain)
            cases.append(case)
        times = np.concatenate([[c["compute_ms_median"]] for c in cases])
        result["robots"][name] = {
            "cases": [{k: v for k, v in c.items() if k != "trace"} for c in cases],
            "compute_ms_median_of_medians": float(np.median(times)),
            "compute_ms_p99_worst": float(max(c["compute_ms_p99"] for c in cases)),
        }
        print(name, json.dumps(result["robots"][name]["cases"], indent=None)[:2000])
    result["wall_s"] = time.monotonic() - t0
    with open(args.out, "w") as f:
        json.dump(result, f, indent=1)
    if args.plot:
        plot(first[0], first[1], args.plot)
    print(f"written {args.out} ({result['wall_s']:.0f} s); {result['machine']}")


if __name__ == "__main__":
    main()
