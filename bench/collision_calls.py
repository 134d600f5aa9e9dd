"""CPU time of the collision calls alone (``PairSet.distances``, ``jacobian``, ``collides``) of the
quick solver bench's collision-on solves, replayed on the same configurations: a comparison of
two checkouts' collision code that a shared machine's load disturbs less than whole solves.

    python -m bench.collision_calls --record /tmp/calls.pkl   # the calls of these solves
    cd /tmp && PYTHONPATH=CHECKOUT python THIS/bench/collision_calls.py --replay /tmp/calls.pkl

(by path, from outside the checkouts: ``python -m`` puts the current folder first on sys.path,
so that ``PYTHONPATH`` would not choose the checkout; CHECKOUT needs bench/solver_bench.py.)

``--record`` solves the 24 tasks of ``bench.solver_bench --baseline --quick`` with collision on
(30 s budget each) and writes every call of each solve's self-pair set in order, with its q.
``--replay`` builds each task's self-pair set as a solve does (``self_pair_set``: the cached
sibling, fresh warm starts), makes the same calls in the same order and prints, per 7-joint mask
and in all, the lowest CPU time (``time.process_time``) over ``--rounds`` rounds (ms). Record once
and replay with each checkout in turn, alternating, several times: the calls are the same
whichever checkout replays them (a recording is a list of configurations, not answers), so the
difference is the collision code's own cost. Pickle files are trusted input: replay only your
own recordings.
"""

import argparse
import pickle
import time
from dataclasses import replace

import numpy as np

from bench.solver_bench import load_robot, suite
from bench.times_worker import BUDGET, quick_solver_ids

CALLS = ("distances", "jacobian", "collides")


def record(path):
    """Writes [(task id, robot, gravity, mask, margin, [(call, q), ...])] to ``path``."""
    from loadopt_ros import search
    from loadopt_ros.collision import distances as D

    calls = []
    originals = {name: getattr(D.PairSet, name) for name in CALLS}

    def spy(name):
        def call(self, q):
            calls.append((name, id(self), np.array(q, dtype=float)))
            return originals[name](self, q)

        return call

    for name in CALLS:
        setattr(D.PairSet, name, spy(name))
    tasks, out = suite(quick=False), []
    try:
        for k in quick_solver_ids(tasks):
            name, gravity, mask, task = tasks[k]
            calls.clear()
            search.solve(load_robot(name, gravity), replace(task, time_budget=BUDGET))
            ids = [c[1] for c in calls]
            own = max(set(ids), key=ids.count) if ids else None  # the self-pair set
            seq = [(c[0], c[2]) for c in calls if c[1] == own]
            out.append((k, name, gravity, mask, task.collision_margin, seq))
    finally:
        for name, f in originals.items():
            setattr(D.PairSet, name, f)
    with open(path, "wb") as f:
        pickle.dump(out, f)
    counts = {n: sum(1 for t in out for c in t[-1] if c[0] == n) for n in CALLS}
    print(f"recorded {sum(counts.values())} calls of {len(out)} solves to {path}: {counts}")


def replay(path, rounds):
    """{mask or 'all': lowest CPU s over the rounds} of the recorded calls."""
    with open(path, "rb") as f:
        recorded = pickle.load(f)
    models, sets = {}, []
    for _, name, gravity, mask, margin, seq in recorded:
        model = models.setdefault((name, gravity), load_robot(name, gravity))
        sets.append((mask, model.collision_model(), margin, seq))
    best = {}
    for _ in range(rounds):
        total = {}
        for mask, cm, margin, seq in sets:
            ps = cm.self_pair_set(margin)
            t = time.process_time()
            for name, q in seq:
                getattr(ps, name)(q)
            dt = time.process_time() - t
            for key in (mask, "all"):
                total[key] = total.get(key, 0.0) + dt
        for key, t in total.items():
            best[key] = min(best.get(key, np.inf), t)
    return best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--record", metavar="FILE", help="solve and write the calls to FILE")
    ap.add_argument("--replay", metavar="FILE", help="replay the calls of FILE")
    ap.add_argument("--rounds", type=int, default=4, help="replays (the lowest time is kept)")
    args = ap.parse_args(argv)
    if bool(args.record) == bool(args.replay):
        raise SystemExit("give one of --record FILE or --replay FILE")
    if args.rounds < 1:
        raise SystemExit(f"--rounds {args.rounds}: at least 1")
    if args.record:
        record(args.record)
        return
    best = replay(args.replay, args.rounds)
    print(" ".join(f"{k} {1e3 * v:.1f}" for k, v in best.items()), f"ms (lowest of {args.rounds})")


if __name__ == "__main__":
    main()
