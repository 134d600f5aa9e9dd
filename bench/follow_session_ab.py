"""The library follow cycle of this checkout against another checkout's session and command
limiter, in turn in one process (a comparison that holds on a shared machine):

    source env.sh && python -m bench.follow_session_ab --repo OTHER_CHECKOUT [--cycles 1500]

The other checkout's ``loadopt_ros/online/session.py`` and ``loadopt_ros/online/limiter.py`` are
loaded beside this checkout's (the rest of the package, the follower included, is this one's), and
two sessions (yumi_right from bench/follow_node_bench's start, its pose held, a 20 N sensor
reading, on an ideal position-controlled robot: joint_states = the last command) run one cycle
each in turn, which one first alternating, with a 9 ms sleep before each cycle (as at 100 Hz in
the node: cold caches). Printed: the thread CPU time per cycle (``time.thread_time``, ms, median
and mean, the first 10 cycles left out) of each and the largest difference between their commands
(rad; 0 when the two compute the same bits). No figure here is a target.
"""

import argparse
import importlib.util
import json
import sys
import time
from pathlib import Path
from types import ModuleType
from typing import Any, Dict, List, Optional

import numpy as np

from bench.follow_cycle_cost import FORCE, GAP_S, Q0, _session
from bench.solver_bench import load_robot, machine


def _load(repo: Path, name: str) -> ModuleType:
    """``loadopt_ros/online/<name>.py`` of checkout ``repo`` as a module beside this one's."""
    path = repo / "loadopt_ros" / "online" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"loadopt_ros.online._other_{name}", path)
    if spec is None or spec.loader is None:
        raise SystemExit(f"cannot load {path}")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _other_session(model: Any, repo: Path) -> Any:
    from loadopt_ros.online import FollowSettings
    from loadopt_ros.task import LoadTask

    limiter, session = _load(repo, "limiter"), _load(repo, "session")
    p, quat = model.tcp_pose(Q0)
    task = LoadTask(position=p, orientation=quat, wrench=np.zeros(6), q_init=Q0)
    s = session.FollowSession(model, task, FollowSettings(), measured_wrench=True)
    mine = _session(model).limiter
    s.limiter = limiter.CommandLimiter(mine.vdt, mine.adt2, mine.lo, mine.hi, 1.0)
    return s


def run(repo: Path, cycles: int) -> Dict[str, Any]:
    from loadopt_ros.online import CycleInputs, PoseInput, WrenchInput

    model = load_robot("yumi_right")
    sessions = {"this": _session(model), "other": _other_session(model, repo)}
    p, quat = (tuple(float(v) for v in a) for a in model.tcp_pose(Q0))
    names = tuple(model.joint_names)
    q = {k: tuple(Q0.tolist()) for k in sessions}
    costs: Dict[str, List[float]] = {k: [] for k in sessions}
    diff = 0.0
    for k in range(cycles):
        t, out = 0.01 * k, {}
        for key in ("this", "other") if k % 2 else ("other", "this"):
            pose = PoseInput("", p, quat, t - 0.003)
            inp = CycleInputs(
                t, names, q[key], t - 0.002, pose, WrenchInput("", FORCE, (0.0,) * 3, t)
            )
            time.sleep(GAP_S)
            c0 = time.thread_time()
            c = sessions[key].cycle(inp)
            costs[key].append(1000.0 * (time.thread_time() - c0))
            q[key] = tuple(c.q.tolist())
            out[key] = c.q
        diff = max(diff, float(np.abs(out["this"] - out["other"]).max()))
    figures: Dict[str, Any] = {"machine": machine(), "cycles": cycles, "other": str(repo)}
    for key, values in costs.items():
        a = np.array(values[10:])
        figures[f"{key}_cycle_cpu_ms"] = {"median": float(np.median(a)), "mean": float(a.mean())}
    figures["max_command_difference_rad"] = diff
    return figures


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--repo", type=Path, required=True, help="the other checkout")
    ap.add_argument("--cycles", type=int, default=1500)
    args = ap.parse_args(argv)
    print(json.dumps(run(args.repo.resolve(), args.cycles), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
