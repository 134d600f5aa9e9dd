"""Budget with many collision pairs (reliability N11): a 64-joint chain carrying N small collision
boxes, solves with budgets 0.2 s and 1.0 s, wall time per solve against its budget.

    python -m bench.pairs_budget                 # 300 boxes (42,891 pairs) and 200 (19,065)
    python -m bench.pairs_budget --boxes 300 --solves 6

The model is built as the node builds it with ``max_collision_pairs`` and the automatic rule's
``max_rule_pairs`` (5,000) raised to 50,000 (the
default 20,000 refuses 300 boxes), the self pairs' PairSet built with it (as the node does).
Starts: random configurations within +-0.3 rad (seed 1), their TCP pose held, 5 N along x.
Writes bench/pairs_budget.json.
"""

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "test"))


def run(boxes: int, solves: int) -> dict:
    from test_reliability_files import box_chain

    from loadopt_ros.collision.meshfiles import MeshLimits
    from loadopt_ros.model import RobotModel
    from loadopt_ros.search import solve
    from loadopt_ros.task import LoadTask

    model = RobotModel.from_urdf(box_chain(64, boxes), tcp_frame="l64")
    model.mesh_limits = MeshLimits(max_pairs=50_000, max_rule_pairs=50_000)
    t0 = time.perf_counter()
    cm = model.collision_model()
    cm.self_pair_set(0.01)  # as the node does when it builds the model
    build = time.perf_counter() - t0
    rng = np.random.default_rng(1)
    out = {"boxes": boxes, "pairs": len(cm.self_pairs), "build_s": round(build, 3)}
    for budget in (0.2, 1.0):
        walls = []
        for _ in range(solves):
            q0 = rng.uniform(-0.3, 0.3, model.nq)
            pos, quat = model.tcp_pose(q0)
            task = LoadTask(
                pos, quat, np.array([5.0, 0, 0, 0, 0, 0]), q_init=q0, time_budget=budget
            )
            t0 = time.perf_counter()
            solve(model, task)
            walls.append(time.perf_counter() - t0)
        out[f"budget_{budget}"] = {
            "max_s": round(max(walls), 3),
            "median_s": round(float(np.median(walls)), 3),
            "max_over_s": round(max(walls) - budget, 3),
        }
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--boxes", type=int, nargs="*", default=[300, 200])
    ap.add_argument("--solves", type=int, default=6, help="solves per budget")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = [run(b, args.solves) for b in args.boxes]
    report = {
        "machine": platform.processor() or platform.machine(),
        "nproc": os.cpu_count(),
        "load_1min": os.getloadavg()[0],
        "wall_s": round(time.perf_counter() - t0, 1),
        "rows": rows,
    }
    for r in rows:
        print(json.dumps(r))
    (HERE / "pairs_budget.json").write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
