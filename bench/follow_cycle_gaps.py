"""Why the library follow cycle costs more CPU in the node than back to back, ROS-free:

    source env.sh && python -m bench.follow_cycle_gaps [--cycles 300] [--json PATH]

The library cycle of bench/follow_cycle_cost (``FollowSession.cycle``, yumi_right, the pose
held, a 20 N sensor reading, an ideal position-controlled robot) is run with each of these
between two cycles, and the CPU time of its thread (``time.thread_time``) per cycle is given
(median and mean, ms, the first 5 cycles left out):

- ``back_to_back``: nothing;
- ``sleep_{1,3,8}ms``: ``time.sleep`` of that long (CPython's sleep is a ``clock_nanosleep``);
- ``busy_8ms``: a busy wait of 8 ms (the thread keeps its core);
- ``sleep_8ms_pinned``: the sleep with the thread pinned to one core (``os.sched_setaffinity``);
- ``sleep_8ms_gc_frozen``: the sleep after ``gc.freeze()`` (the collector leaves what exists);
- ``sleep_8ms_gc_off``: the sleep with the collector disabled.

Beside them two synthetic pieces of fixed work, timed the same way after each kind of gap:
``kernel_arith`` (pure Python arithmetic on a few locals: no memory beyond the first-level
caches) and ``kernel_touch`` (reads one byte per 64-byte line of a 4 MiB buffer: a cache
refill). If the arithmetic is as fast after a sleep as back to back while the cycle is not, the
core runs at its speed after a sleep and what the cycle loses is its caches (its code and data
evicted while the core ran something else, inside or outside this machine).

What it showed on this project's 2-core KVM machine (AMD EPYC, its guest halts a vCPU at once
when idle: cpuidle haltpoll with guest_halt_poll_ns 0) under the other developers' load: the
arithmetic kernel costs the same after every kind of gap (the core's speed does not change),
while the cycle costs 2-4x its back-to-back CPU after a sleep of 3 ms or more (less after 1
ms), the same pinned to one core and with the collector frozen or off (the collector runs
about once in 200 cycles): the cycle's code and data are evicted from the core's caches
between two cycles, and every part of the cycle pays, the first ones most (the stream checks
about 6x, the pinocchio and LAPACK calls 3-4x). A busy wait in place of the sleep kept the
cost high too on that loaded machine (other processes ran on the core meanwhile); on an idle
machine the busy wait against the sleep says whether the host evicts them while the vCPU is
halted. What lowers the cold cycle is less distinct code and data per cycle (whole calls left
out, e.g. the collision distances while they cannot bind), not a faster hot path.

``parts``: the thread CPU per cycle (ms) of the cycle's main parts (each wrapped in a
``time.thread_time`` pair, nested parts included in their callers), back to back and with the
8 ms sleep, and the garbage collector's collections per cycle (``gc.callbacks``): where the cold
cycle's extra time goes.
"""

import argparse
import gc
import json
import os
import sys
import time
from typing import Any, Callable, Dict, List, Optional

import numpy as np

from bench.follow_cycle_cost import _busy, cycle_costs
from bench.solver_bench import load_robot, machine

BUF = bytearray(4 << 20)


def kernel_arith() -> None:
    a, b = 1, 3
    for i in range(3000):
        a = (a * b + i) & 0xFFFF


def kernel_touch() -> None:
    sum(memoryview(BUF)[::64])


def kernel_costs(
    kernel: Callable[[], None], n: int, gap: Optional[Callable[[], None]]
) -> List[float]:
    out = []
    for _ in range(n):
        c0 = time.thread_time()
        kernel()
        out.append(1000.0 * (time.thread_time() - c0))
        if gap is not None:
            gap()
    return out[5:]


def _stats(ms: List[float]) -> Dict[str, float]:
    return {"median": round(float(np.median(ms)), 4), "mean": round(float(np.mean(ms)), 4)}


def _sleeper(s: float) -> Callable[[], None]:
    return lambda: time.sleep(s)


GAPS: Dict[str, Optional[Callable[[], None]]] = {
    "back_to_back": None,
    "sleep_1ms": _sleeper(0.001),
    "sleep_3ms": _sleeper(0.003),
    "sleep_8ms": _sleeper(0.008),
    "busy_8ms": lambda: _busy(0.008),
}


def run(model: Any, cycles: int) -> Dict[str, Any]:
    f: Dict[str, Any] = {}
    for name, gap in GAPS.items():
        f[f"cycle_{name}"] = _stats(cycle_costs(model, cycles + 5, gap))
        for kname, kernel in (("arith", kernel_arith), ("touch", kernel_touch)):
            f[f"kernel_{kname}_{name}"] = _stats(kernel_costs(kernel, cycles + 5, gap))
    sleep8 = _sleeper(0.008)
    cpus = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(cpus)})
    try:
        f["cycle_sleep_8ms_pinned"] = _stats(cycle_costs(model, cycles + 5, sleep8))
    finally:
        os.sched_setaffinity(0, cpus)
    gc.collect()
    gc.freeze()
    f["cycle_sleep_8ms_gc_frozen"] = _stats(cycle_costs(model, cycles + 5, sleep8))
    gc.unfreeze()
    gc.disable()
    try:
        f["cycle_sleep_8ms_gc_off"] = _stats(cycle_costs(model, cycles + 5, sleep8))
    finally:
        gc.enable()
    return f


# (module, attribute) of the parts timed by ``parts``; the class attributes as "Class.method"
PARTS = [
    ("loadopt_ros.online.session", "FollowSession._checked"),
    ("loadopt_ros.online.session", "tool_wrench"),
    ("loadopt_ros.online.follower", "Follower.step"),
    ("loadopt_ros.online.native_terms", "CycleTerms.at"),
    ("loadopt_ros.online.follower", "null_space"),
    ("loadopt_ros.online.correction", "Corrections._limit_rows"),
    ("loadopt_ros.constraints.pair_distances", "PairDistances.value"),
    ("loadopt_ros.constraints.pair_distances", "PairDistances.jacobian"),
    ("loadopt_ros.online.follower", "Follower._branch_checked"),
    ("loadopt_ros.online.session", "FollowSession._command"),
]


def parts(model: Any, cycles: int) -> Dict[str, Any]:
    """{gap: {part: ms per cycle, "gc_collections": per cycle}} (``parts`` in the docstring)."""
    import importlib

    acc: Dict[str, float] = {}
    saved = []
    for mod_name, attr in PARTS:
        owner: Any = importlib.import_module(mod_name)
        *path, name = attr.split(".")
        for p in path:
            owner = getattr(owner, p)
        fn = getattr(owner, name)
        saved.append((owner, name, fn))

        def timed(*a: Any, _fn: Any = fn, _key: str = attr, **k: Any) -> Any:
            t0 = time.thread_time()
            try:
                return _fn(*a, **k)
            finally:
                acc[_key] = acc.get(_key, 0.0) + time.thread_time() - t0

        setattr(owner, name, timed)
    collections = [0]

    def count(phase: str, _info: Dict[str, Any]) -> None:
        collections[0] += phase == "start"

    gc.callbacks.append(count)
    out: Dict[str, Any] = {}
    try:
        for gap_name in ("back_to_back", "sleep_8ms"):
            acc.clear()
            collections[0] = 0
            ms = cycle_costs(model, cycles + 5, GAPS[gap_name])
            n = cycles + 5  # the parts are summed over every cycle
            row = {k: round(1000.0 * v / n, 4) for k, v in acc.items()}
            row["cycle_median"] = round(float(np.median(ms)), 4)
            row["gc_collections"] = collections[0] / n
            out[gap_name] = row
    finally:
        gc.callbacks.remove(count)
        for owner, name, fn in saved:
            setattr(owner, name, fn)
    return out


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--cycles", type=int, default=300)
    ap.add_argument("--json", default="", help="also write the figures to this file")
    args = ap.parse_args(argv)
    model = load_robot("yumi_right")
    f: Dict[str, Any] = {"machine": machine(), "cycles": args.cycles}
    f["load_average_start"] = os.getloadavg()[0]
    f.update(run(model, args.cycles))
    f["parts"] = parts(model, args.cycles)
    f["load_average_end"] = os.getloadavg()[0]
    text = json.dumps(f, indent=1)
    print(text)
    if args.json:
        with open(args.json, "w") as fh:
            fh.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
