"""One process, two path settings: the solve CPU per waypoint of the path bench's paths with the
default ``PathSettings`` and with some fields changed, alternating, best of ``--rounds``.

    python -m bench.path_settings_ab --quick --set basin_points=0 [--rounds 3]

Both settings run on the same paths (``bench.path_bench.bench_paths``: the 6 lines and the 7
paths of the other kinds with ``--quick``) in the same process, one after the other for each path
and round, so the machine's drift between runs minutes apart (docs/benchmarks.md, fifth round)
falls on both alike; the order alternates by round (a path's first solve in the process also
builds its kernels and caches). Per path: CPU ms per waypoint of each (the lowest of the
rounds), the path costs; then the median over the paths of the per-path ratio (changed /
default) and the ratio of the sums. CPU is ``time.process_time`` of ``solve_path`` alone.
"""

import argparse
import time

import numpy as np

from bench.path_bench import bench_paths
from bench.path_reference import _settings
from bench.solver_bench import machine
from loadopt_ros.path import solve_path
from loadopt_ros.path.settings import DEFAULT_PATH


def _cpu(model, pt, cfg):
    """(CPU s, path cost or None) of one ``solve_path``."""
    c = time.process_time()
    res = solve_path(model, pt, cfg)
    dc = time.process_time() - c
    return dc, (float(res.path_cost) if res.complete else None)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the quick bench's 13 paths")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", required=True)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    if args.rounds < 1:
        raise SystemExit(f"--rounds must be >= 1, got {args.rounds}")
    changed = _settings(args.set)
    print(f"machine at the start: {machine()}", flush=True)
    print(f"default against {', '.join(args.set)}; best of {args.rounds} rounds, order alternates")
    ratios, sums = [], np.zeros(2)
    for kind, name, model, pt in bench_paths(args.quick):
        best = [np.inf, np.inf]
        costs = [None, None]
        for r in range(args.rounds):
            for k in (0, 1) if r % 2 == 0 else (1, 0):  # ABBA: neither always goes first
                dc, costs[k] = _cpu(model, pt, (DEFAULT_PATH, changed)[k])
                best[k] = min(best[k], dc)
        ms = [1e3 * b / pt.n for b in best]
        ratios.append(ms[1] / ms[0])
        sums += ms
        fmt = lambda c: "none" if c is None else f"{c:.3f}"  # noqa: E731
        print(
            f"  {kind:11s} {name:11s} {pt.n:4d}  {ms[0]:6.1f} -> {ms[1]:6.1f} ms/wp CPU  "
            f"cost {fmt(costs[0])} -> {fmt(costs[1])}",
            flush=True,
        )
    print(
        f"ratio (changed / default): median over {len(ratios)} paths {np.median(ratios):.3f}, "
        f"of the sums {sums[1] / sums[0]:.3f}; machine at the end: {machine()}"
    )


if __name__ == "__main__":
    main()
