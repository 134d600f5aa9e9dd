"""The IK alone: ``TaskManifold.project_many`` compiled (loadopt_ros._native) against the Python
iteration (LOADOPT_NATIVE=0), in one process, on the same seeds.

    python -m bench.ik_bench [--rounds 7] [--calls 40]

Per robot and mask: a target from a random configuration; a single seed near the solution (the
refinement's re-projection, ``project``) and a batch of 16 random seeds (the seeding's
``project_many``). The two IKs alternate in blocks of ``--calls`` calls, ``--rounds`` times; per
case the lowest CPU time per call over the rounds is kept (a loaded machine slows some blocks,
never speeds one up). Printed: microseconds per call of each and the ratio compiled / Python, and
whether both gave the same ok flags. No figure of it is asserted anywhere.
"""

import argparse
import os
import sys
import time

import numpy as np

from loadopt_ros import _native_ik
from loadopt_ros.manifold import TaskManifold
from loadopt_ros.task import LoadTask

sys.path.insert(
    0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "test")
)
from solver_common import panda, random_q, shipped  # noqa: E402

MASKS = {"fixed": [1, 1, 1, 1, 1, 1], "free_rz": [1, 1, 1, 1, 1, 0]}


def _manifold(model, task, native):
    os.environ[_native_ik.ENV_SWITCH] = "1" if native else "0"
    man = TaskManifold(model, task)
    assert (man._native is not None) == native
    return man


def _per_call(man, seeds, calls):
    """CPU seconds per call of ``project_many`` over ``calls`` calls."""
    t0 = time.process_time()
    for _ in range(calls):
        man.project_many(seeds)
    return (time.process_time() - t0) / calls


def _case(model, task, seeds, rounds, calls):
    mans = {n: _manifold(model, task, n) for n in (False, True)}
    best = {False: np.inf, True: np.inf}
    for _ in range(rounds):
        for n in (False, True):
            best[n] = min(best[n], _per_call(mans[n], seeds, calls))
    same = [p.ok for p in mans[False].project_many(seeds)] == [
        p.ok for p in mans[True].project_many(seeds)
    ]
    return best[False], best[True], same


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--calls", type=int, default=40)
    args = ap.parse_args()
    if not _native_ik.available():
        raise SystemExit(f"loadopt_ros._native is not built: {_native_ik.native_error()}")
    rng = np.random.default_rng(2026)
    robots = {"yumi_right": shipped("yumi_right"), "ur5e_track": shipped("ur5e_track")}
    robots["panda"] = panda()
    print(
        "| robot | mask | seeds | Python (us/call) | compiled (us/call) | ratio | same ok flags |"
    )
    print("|---|---|---|---|---|---|---|")
    ratios = []
    for name, model in robots.items():
        for mask, fixed in MASKS.items():
            q = random_q(model, rng, 0.2)
            p, quat = model.tcp_pose(q)
            task = LoadTask(position=p, orientation=quat, wrench=[0] * 6, fixed_axes=fixed)
            near = np.clip(q + rng.normal(scale=0.05, size=model.nq), model.lower, model.upper)
            batch = rng.uniform(model.lower, model.upper, size=(16, model.nq))
            for label, seeds in (("1 near", near[None]), ("16 random", batch)):
                py, na, same = _case(model, task, seeds, args.rounds, args.calls)
                ratios.append(na / py)
                print(
                    f"| {name} | {mask} | {label} | {py * 1e6:.0f} | {na * 1e6:.0f} | "
                    f"{na / py:.2f} | {'yes' if same else 'NO'} |"
                )
    print(f"median ratio compiled / Python: {np.median(ratios):.2f}")


if __name__ == "__main__":
    main()
