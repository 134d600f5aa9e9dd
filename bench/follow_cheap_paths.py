"""What the follow cycle's cheap paths save on a cold cycle, paired in one process:

    source env.sh && python -m bench.follow_cheap_paths [--cycles 600] [--only-compiled]
        [--json PATH]

Two sessions of bench/follow_cycle_cost's set-up (yumi_right holding its start pose, a 20 N
sensor reading) run cycle by cycle in turn, each cycle after a 9 ms sleep (as at 100 Hz in the
node: the caches go cold): one as shipped, one with the cheap paths turned off (the null
direction by SVD instead of the LU solve, the full re-projection with two pinocchio passes
instead of the first-order one, and with it the second Cholesky factorisation, G by its own
pinocchio pass, the cycle's terms at q by the Python path instead of the one compiled call of
online/native_terms.py where the extension is built). Printed (and written with ``--json``):
the thread CPU time per cycle (ms, median and mean, the first 20 left out) of each, and their
ratio. Both sessions see the same machine at the same minutes, so the ratio holds on a shared
machine better than two runs of bench/follow_cycle_cost do; the absolute figures still depend on
the load (given beside them). ``--only-compiled``: only the compiled terms are off in the
other session (the Python path of native_terms.CycleTerms), what the compiled call alone saves.
"""

import argparse
import json
import os
import statistics
import time
from typing import Any, Dict, List, Optional

from bench.follow_cycle_cost import FORCE, GAP_S, Q0, _session
from bench.solver_bench import load_robot, machine


def _slow(session: Any, only_compiled: bool = False) -> None:
    """Turn the compiled terms (the Python path of native_terms.CycleTerms) and, unless
    ``only_compiled``, the null direction's LU solve and the first-order re-projection (and with
    it the factor's reuse) off for this session's follower (its instance attributes)."""
    from loadopt_ros.online import follower as fm

    f = session.follower
    f._terms.native = None
    if only_compiled:
        return
    f._linear_reprojection = lambda *a: None
    f._null_space = lambda Jf: fm.null_space(Jf, f.n, f._eye)


def run(cycles: int, only_compiled: bool = False) -> Dict[str, Any]:
    from loadopt_ros.online import CycleInputs, PoseInput, WrenchInput
    from loadopt_ros.online import native_terms as fm

    model = load_robot("yumi_right")
    sessions = {"shipped": _session(model), "without": _session(model)}
    _slow(sessions["without"], only_compiled)
    lean_terms = fm.load_terms

    def full_terms(m: Any, x: Any, w: Any, gravity_pass: bool = True) -> Any:
        return lean_terms(m, x, w)  # gravity_pass True: G by its own pass

    p, quat = (tuple(float(v) for v in a) for a in model.tcp_pose(Q0))
    names = tuple(model.joint_names)
    q = {k: tuple(float(v) for v in Q0) for k in sessions}
    times: Dict[str, List[float]] = {k: [] for k in sessions}
    for k in range(cycles):
        order = ("shipped", "without") if k % 2 else ("without", "shipped")
        for name in order:
            # the slow one's G by its own pass (load_terms' default)
            slow_g = name != "shipped" and not only_compiled
            fm.load_terms = full_terms if slow_g else lean_terms  # type: ignore
            t = 0.01 * k
            inp = CycleInputs(
                t,
                names,
                q[name],
                t - 0.002,
                PoseInput("", p, quat, t - 0.003),
                WrenchInput("", FORCE, (0.0, 0.0, 0.0), t - 0.003),
            )
            time.sleep(GAP_S)
            c0 = time.thread_time()
            c = sessions[name].cycle(inp)
            times[name].append(1000.0 * (time.thread_time() - c0))
            assert c.q is not None
            q[name] = tuple(float(v) for v in c.q)
    fm.load_terms = lean_terms  # type: ignore[assignment]
    out: Dict[str, Any] = {"machine": machine(), "cycles": cycles, "only_compiled": only_compiled}
    out["compiled_terms"] = sessions["shipped"].follower._terms.native is not None
    for name, x in times.items():
        x = x[20:]
        out[f"cycle_cpu_ms_{name}"] = {"median": statistics.median(x), "mean": statistics.mean(x)}
    out["ratio_median"] = (
        out["cycle_cpu_ms_shipped"]["median"] / out["cycle_cpu_ms_without"]["median"]
    )
    return out


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--cycles", type=int, default=600)
    ap.add_argument(
        "--only-compiled", action="store_true", help="only the compiled terms off in the other"
    )
    ap.add_argument("--json", default="", help="also write the figures to this file")
    a = ap.parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    out = run(a.cycles, a.only_compiled)
    text = json.dumps(out, indent=1)
    print(text)
    if a.json:
        with open(a.json, "w") as fh:
            fh.write(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
