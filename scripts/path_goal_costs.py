"""What one ComputeBestPath goal costs the node, stage by stage, without DDS (reliability N2, N3).

    source env.sh && python scripts/path_goal_costs.py 1000 5          # waypoints, budget (s)
    source env.sh && python scripts/path_goal_costs.py 300 5 --free-rz  # rz free on every waypoint

Runs the node's own functions in this process on yumi_right (collision on, its config's
defaults): ``check_goal_limits`` + ``goal_to_path_task`` (convert), ``path_to_dict``,
``solve_path`` (the whole budget given to it), ``path_clearance``, ``time_path`` (timing, the
trajectory), ``fill_result``,
``path_record`` and ``log_path`` (a SolveLog in a temporary folder, fsync off) and rclpy's
serialisation of the result (what sending it costs before DDS). Prints the seconds
of each stage and the growth of this process's RSS during the solve, per waypoint (MB -> kB), and
the machine (docs/path.md, docs/reliability.md quote it).
"""

import argparse
import os
import tempfile
import time

import numpy as np


def rss_mb() -> float:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) / 1024 for line in f if line.startswith("VmRSS"))


def _goal(a):
    """(model, node parameter values, the goal, the start) of the run's arguments ``a``."""
    from loadopt_ros.path import PathTask, line_waypoints
    from loadopt_ros.robots import load_parameters
    from loadopt_ros.ros import path_conversions as pc
    from loadopt_ros.model_parameters import model_from_parameters
    from loadopt_ros.node_parameters import PARAMETERS

    params = load_parameters("yumi_right")
    model = model_from_parameters(params)
    values = {k: s.default for k, s in PARAMETERS.items()}
    values.update(params)
    q0 = np.array([-0.5882, -1.199, -0.5882, -0.7348, -1.0123, 0.0419, -0.7994])
    wps = line_waypoints((0.40, -0.10, 0.20), (0.40, -0.30, 0.20), a.waypoints, [1, 0, 0, 0])
    pt = PathTask(waypoints=wps, wrench=np.array([0, 0, -10.0, 0, 0, 0]), q_start=q0)
    goal = pc.goal_from_path_task(pt, model.joint_names, a.budget)
    goal.collision, goal.collision_margin = 0, -1.0  # the node's defaults (collision on)
    goal.fixed_axes = [True] * 5 + [not a.free_rz]
    return model, values, goal, q0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("waypoints", type=int)
    ap.add_argument("budget", type=float, help="s")
    ap.add_argument("--free-rz", action="store_true", help="rotation about z free")
    a = ap.parse_args()
    from loadopt_interfaces.action import ComputeBestPath
    from loadopt_ros.path import solve_path
    from loadopt_ros.path.clearance import path_clearance
    from loadopt_ros.path.pathfile import path_to_dict
    from loadopt_ros.path.timing import time_path
    from loadopt_ros.ros import path_conversions as pc
    from loadopt_ros.solve_log import SolveLog
    from loadopt_ros.solve_log.path_log import log_path, path_record

    model, values, goal, q0 = _goal(a)
    T, t = {}, time.perf_counter()

    def lap(name):
        nonlocal t
        T[name], t = time.perf_counter() - t, time.perf_counter()

    pc.check_goal_limits(goal)
    pt, _ = pc.goal_to_path_task(
        goal, model, values=values, default_weights=None, cell_obstacles=[], q_start=q0
    )
    lap("convert")
    d = path_to_dict(model, pt)
    lap("path_dict")
    before = rss_mb()
    res = solve_path(model, pt)
    grown = rss_mb() - before
    lap("solve")
    cl = path_clearance(model, pt, res.q) if pt.template.collision else None
    lap("clearance")
    timed = time_path(model, pt, res)
    lap("timing")
    result = ComputeBestPath.Result()
    pc.fill_result(result, res, cl, "", timed, model, pt.free_joints_only)
    lap("result")
    log = SolveLog(tempfile.mkdtemp(prefix="loadopt-pathcost-"), fsync=False)
    rec = path_record(
        time.time_ns(), bytes(16), "m", None, "", d, result, {"n_waypoints": a.waypoints}
    )
    lap("record")
    ok = log_path(log, goal, result, rec)
    lap("log")
    from rclpy.serialization import serialize_message

    wire = serialize_message(result)  # what rclpy does to send the result (Python -> CDR)
    lap("serialize")
    log.close()
    covered = 0 if res.q is None else len(res.q)
    print(
        f"{a.waypoints} waypoints, budget {a.budget:g} s, rz free {a.free_rz}, collision "
        f"{pt.template.collision}: {res.status.name}, {covered} waypoints covered, logged {ok}"
    )
    print(
        "  s: "
        + ", ".join(f"{k} {v:.3f}" for k, v in T.items())
        + f"; total {sum(T.values()):.2f}"
    )
    print(f"  result: {len(result.trajectory.points)} trajectory points, {len(wire)} bytes")
    print(
        f"  RSS +{grown:.0f} MB during the solve ({grown * 1024 / a.waypoints:.0f} kB per "
        "waypoint)"
    )
    print(
        f"  machine: {os.cpu_count()} cores, load average "
        + " ".join(f"{x:.2f}" for x in os.getloadavg())
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
