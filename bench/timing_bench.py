"""Timing benchmark: how long ``path.timing.time_path`` takes for paths of 41 to 5000 waypoints.

    python -m bench.timing_bench            # -> bench/timing_bench.json, a table on stdout

The path: examples/yumi_path_press_edge.yaml solved once (41 waypoints), then resampled to N
waypoints by linear interpolation of its joint path (N = 41 is the solved path itself), timed
with the file's limits (2 rad/s^2, the URDF's velocity and effort limits, 10 N pressing). Per N:
the trajectory's points, the wall time of ``time_path`` (the first toppra import, ~1 s, is done
before the clock starts), the timed duration and what limited it.
"""

import json
import os
import time

import numpy as np

from bench.solver_bench import machine

SIZES = (41, 1001, 5000)


def main() -> int:
    import toppra  # noqa: F401 - imported before any clock

    from loadopt_ros.path import solve_path
    from loadopt_ros.path.pathfile import load_path_file
    from loadopt_ros.path.report import PathResult, PathStatus
    from loadopt_ros.path.timing import time_path

    model, pt = load_path_file("examples/yumi_path_press_edge.yaml")
    solved = solve_path(model, pt)
    Q = solved.q
    rows = []
    for n in SIZES:
        s = np.linspace(0, len(Q) - 1, n)
        Qn = Q if n == len(Q) else np.array([np.interp(s, np.arange(len(Q)), c) for c in Q.T]).T
        pt.tasks = [pt.tasks[0]] * n
        res = PathResult(PathStatus.SUCCESS, "", list(model.joint_names), n, q=Qn)
        t0 = time.perf_counter()
        tp = time_path(model, pt, res)
        wall = time.perf_counter() - t0
        rows.append(
            {
                "waypoints": n,
                "points": len(tp.times),
                "wall_s": wall,
                "duration_s": tp.duration,
                "status": tp.status.name,
                "summary": tp.summary(),
            }
        )
        print(f"{n:5d} waypoints {len(tp.times):6d} points {wall:7.3f} s  {tp.summary()[:90]}")
    out = {"machine": machine(), "load_avg": os.getloadavg(), "rows": rows}
    with open("bench/timing_bench.json", "w") as f:
        json.dump(out, f, indent=1)
    print("wrote bench/timing_bench.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
