"""A ladder-graph reference of a path, the path bench's own: dense samples, exact DP.

    python -m bench.path_reference --quick             # the quick bench's paths: solver, reference
    python -m bench.path_reference --quick --converge  # + the reference at twice the density
    python -m bench.path_reference --quick --reuse bench/path_reference.json --set basin_points=6
                                                       # the solver with other PathSettings

Per waypoint a dense sample of its admissible self-motion, built here and not by the solver's
candidate code (``loadopt_ros.path.candidates``, ``search.tracing``):

1. *Held poses.* A fully held waypoint is its own held pose; a waypoint with the rotation about
   the base z axis free (free rz) is sampled on ``rz_samples`` fully held poses, its orientation
   turned about base z by 2 pi k / rz_samples (k = 0 .. rz_samples - 1).
2. *Seeds.* ``seeds`` uniform random configurations per held pose (own RNG stream, seed 7) are
   projected onto it (``TaskManifold.project_many``, 60 iterations): every IK branch a random seed
   reaches.
3. *Propagation.* The previous waypoint's samples (those a path reaches, 7) are projected onto
   this waypoint's own manifold (free rz: the rotation moves freely), so a branch followed so far
   stays sampled.
4. *The walk along the self-motion*, until it adds nothing: around every sample added last,
   ``walk`` steps of +-``step`` (joint-space norm, rad | m) along each vector of an orthonormal
   basis of the null space of the six rows of the task Jacobian at the sample (own SVD: the
   self-motion of the pose the sample holds; free rz: at its own rotation, so the walk follows
   the held-pose curves of 1), each projected; a step that lands within the de-duplication radius
   of a sample already kept is not projected (it would duplicate it). Repeated from the samples
   each round adds, at most ``fill`` rounds: every branch a seed or the propagation touched is
   sampled end to end (a UR arm on its track: the track position and the arm's self-motion over
   the whole branch, not only +-2 steps around the seeds).
5. *Admissibility and cost* on the waypoint's own ``Problem`` (``Problem.evaluate``: the limits
   minus zeta1, the sigma floor, collision with its margin, the pose held; the rms cost of the
   joint loads): the same rules and the same cost as the solver's.
6. *De-duplication*: greedy, a sample is kept when farther than ``radius`` (joint-space norm;
   continuous and multi-turn joints (``loadopt_ros.joints``) modulo a turn: a joint's copies a
   turn apart are one sample) from every kept one (cost order: the cheapest first). Should more
   than ``cap`` remain, the radius grows by 1.25x until they fit (coverage kept, density lowered
   evenly; the radius used per waypoint is in ``Reference.radius``). Before, the cap kept the
   1200 cheapest: on the UR5e track the kept set shrank to the cheap part of the branches and the
   turning arc lost every path at waypoint 27.
7. *Reachability.* A sample that no sample of the previous waypoint reaches within the steps is
   dropped (no path passes it: exact).

The path: an exact dynamic programme (Viterbi) over the layers, edges where every joint moves by
at most ``max_joint_step`` (continuous and multi-turn joints modulo a turn), the path objective the
sum of the waypoints' costs (the solver's: ``loadopt_ros.path.graph``), no start layer (the
bench's paths do not connect the start). The path found is then unwrapped and each multi-turn
joint moved by whole turns into its limits minus zeta1 (``_real_path``: its real steps are the
DP's; ``Reference.fits`` False when a joint's span along the path exceeds its range, none on the
bench); copies have the same cost.

Density: ``DENSITY`` (level 1: 150 seeds per held pose, 24 rz samples, walk 2 x 0.08, radius
0.04, cap 4000, fill 60 rounds); ``--converge`` repeats with ``DENSER`` (twice the seeds and rz
samples, half the step and radius, twice the cap and rounds) and prints by how much the denser
reference changes the cost. Rows go to ``--out`` (bench/path_reference.json); ``--reuse`` an
earlier JSON takes its reference costs (matched by the path's fingerprint) and re-solves only.
"""

import argparse
import json
import os
import time
from dataclasses import dataclass, replace
from typing import List, NamedTuple, Tuple

import numpy as np
from scipy.spatial import cKDTree
import pinocchio as pin

from loadopt_ros.constraints.pair_distances import PairDistances
from loadopt_ros.search.problem import Problem


@dataclass(frozen=True)
class Density:
    seeds: int = 150  # random seeds per held pose and waypoint
    rz_samples: int = 24  # held poses of a free-rz waypoint (15 deg apart)
    step: float = 0.08  # rad | m, densification step along the self-motion
    walk: int = 2  # densification steps each way
    radius: float = 0.04  # rad | m, de-duplication radius
    cap: int = 4000  # samples kept per waypoint at most (else the radius grows)
    fill: int = 60  # densification rounds at most (each from the samples the last one added)


DENSITY = Density()
DENSER = Density(seeds=300, rz_samples=48, step=0.04, walk=4, radius=0.02, cap=8000, fill=120)


class Reference(NamedTuple):
    cost: float  # the path objective (sum of the waypoints' rms costs); inf: no path
    Q: np.ndarray  # the path (n_waypoints x n), rad | m
    samples: List[int]  # admissible samples per waypoint
    cpu: float  # s of this process
    radius: List[float]  # de-duplication radius used per waypoint (rad | m; > Density.radius: cap)
    fits: bool  # the path fits every multi-turn joint's limits (_real_path)


def _held_poses(task, n_rz):
    """The fully held tasks a waypoint is sampled on (module docstring, 1)."""
    if task.fixed_axes.all():
        return [task]
    if not (task.fixed_axes[:5].all() and not task.fixed_axes[5]):
        raise ValueError(f"fixed_axes {task.fixed_axes.astype(int)}: only full or free rz")
    R = pin.Quaternion(np.asarray(task.orientation, float)).normalized().toRotationMatrix()
    out = []
    for k in range(n_rz):
        Rk = pin.exp3(np.array([0.0, 0.0, 2 * np.pi * k / n_rz])) @ R
        quat = np.asarray(pin.Quaternion(Rk).coeffs())
        out.append(replace(task, orientation=quat, fixed_axes=np.ones(6, bool)))
    return out


def _projected(man, Q):
    """The rows of Q projected onto ``man`` that hold its pose (k x n)."""
    if len(Q) == 0:
        return Q
    rows = [p.q for p in man.project_many(Q, 60) if man.residual(p.e) <= 1e-9]
    return np.array(rows).reshape(-1, Q.shape[1])


def _null_basis(prob, q):
    """Orthonormal basis (d x n) of the null space of all six rows of de/dq at q: the
    self-motion of the pose the sample holds (with free rz: at its own rotation, so the walk
    follows the held-pose curves of module docstring, 1, and the rz samples and the propagation
    span the rest)."""
    _, Je, _ = prob.man.error_jacobian(q)
    _, s, Vt = np.linalg.svd(Je)
    rank = int(np.sum(s > 1e-9 * max(1.0, s[0])))
    return Vt[rank:]


def _densified(prob, Q, d: Density, radius, known):
    """Seeds along the self-motion around every row of Q (module docstring, 4), less those within
    ``radius`` of a row of ``known`` (their projection would duplicate it)."""
    out = []
    for q in Q:
        for v in _null_basis(prob, q):
            for s in range(1, d.walk + 1):
                out += [q + s * d.step * v, q - s * d.step * v]
    S = np.array(out).reshape(-1, Q.shape[1])
    if len(S) == 0 or len(known) == 0:
        return S
    tree, _ = _tree(known, prob.man.periodic)
    X, _ = _points(np.vstack([known, S]), prob.man.periodic)
    dist, _ = tree.query(X[len(known) :], k=1)
    return S[dist > radius]


def _points(Q, continuous):
    """Q as points of a KD-tree whose distances are the joint-space norm with the continuous
    joints wrapped (toroidal box of 2 pi on those, a box far larger than any range on the rest),
    and that box (None without continuous joints)."""
    if not np.any(continuous):
        return Q, None
    X = Q + 1e5  # joint values are far below 1e5 rad | m: in [0, 1e6), the same shift always
    X[:, continuous] = np.mod(Q[:, continuous], 2 * np.pi)
    box = np.where(continuous, 2 * np.pi, 1e6)
    return X, box


def _tree(Q, continuous):
    """A KD-tree of the rows of Q (``_points``)."""
    X, box = _points(Q, continuous)
    return cKDTree(X, boxsize=box), X


def _greedy(tree, n, radius):
    """Indices 0 .. n - 1 kept greedily in order: one is kept unless a kept one is within
    ``radius`` (inclusive)."""
    pairs = tree.query_pairs(radius, output_type="ndarray")
    blocked = np.zeros(n, bool)
    keep: List[int] = []
    if len(pairs) == 0:
        return list(range(n))
    lo, hi = np.minimum(pairs[:, 0], pairs[:, 1]), np.maximum(pairs[:, 0], pairs[:, 1])
    order = np.argsort(lo, kind="stable")
    lo, hi = lo[order], hi[order]
    starts = np.searchsorted(lo, np.arange(n + 1))
    for i in range(n):
        if blocked[i]:
            continue
        keep.append(i)
        blocked[hi[starts[i] : starts[i + 1]]] = True
    return keep


def _dedupe(Q, C, radius, cap, continuous):
    """(Q, C, radius, kept) greedily de-duplicated in cost order (module docstring, 6): the radius
    grows by 1.25x until at most ``cap`` rows are kept (the radius used is returned; ``kept``:
    the indices of the kept rows in the input)."""
    order = np.argsort(C, kind="stable")
    if len(Q) == 0:
        return Q, C, radius, order
    tree, _ = _tree(Q[order], continuous)
    while True:
        keep = order[_greedy(tree, len(Q), radius)]
        if len(keep) <= cap:
            return Q[keep], C[keep], radius, keep
        radius *= 1.25


def layer(prob, held, prev, rng, d: Density):
    """(Q, C, radius) of one waypoint's admissible samples (module docstring, 1-6) and the
    de-duplication radius used (``d.radius`` unless the cap made it grow)."""
    n = prob.n
    man = prob.man
    pts = [_projected(man, prev)] if prev is not None and len(prev) else []
    for sub in held:
        hm = Problem(prob.model, sub, np.inf).man
        pts.append(_projected(hm, rng.uniform(hm.seed_lo, hm.seed_hi, size=(d.seeds, n))))
    Q, C = _admissible(prob, np.vstack(pts) if pts else np.zeros((0, n)))
    Q, C, r, _ = _dedupe(Q, C, d.radius, d.cap, man.periodic)
    new = Q
    for _ in range(d.fill):  # module docstring, 4: until the walk adds no sample
        Qn, Cn = _admissible(prob, _projected(man, _densified(prob, new, d, r, Q)))
        if len(Qn) == 0:
            break
        m = len(Q)
        Q, C, r, kept = _dedupe(
            np.vstack([Q, Qn]), np.concatenate([C, Cn]), r, d.cap, man.periodic
        )
        new = Q[kept >= m]
        if len(new) == 0:
            break
    return Q, C, r


def _admissible(prob, Q):
    """(Q, C): the admissible rows of Q (module docstring, 5) and their costs."""
    C = np.empty(len(Q))
    ok = np.zeros(len(Q), bool)
    for i, q in enumerate(Q):
        C[i], _, _, ok[i] = prob.evaluate(q)
    return Q[ok], C[ok]


def _edges(Q, Qp, lim, continuous):
    """(k x kp) whether every joint moves from a row of Qp to a row of Q by at most ``lim``."""
    ok = np.ones((len(Q), len(Qp)), bool)
    for j in range(Q.shape[1]):
        dj = Q[:, j][:, None] - Qp[:, j][None, :]
        if continuous[j]:
            dj = np.arctan2(np.sin(dj), np.cos(dj))
        ok &= np.abs(dj) <= lim[j]
    return ok


def _forward(V, Qp, Q, C, lim, continuous, rows=1024):
    """(V, pred) of layer (Q, C) from the previous layer's values V at Qp (inf: unreachable),
    ``rows`` rows of the k x kp edge matrix at a time (memory)."""
    Vn, pred = np.full(len(Q), np.inf), np.zeros(len(Q), np.intp)
    for a in range(0, len(Q), rows):
        M = np.where(_edges(Q[a : a + rows], Qp, lim, continuous), V[None, :], np.inf)
        p = np.argmin(M, axis=1)
        pred[a : a + rows], Vn[a : a + rows] = p, C[a : a + rows] + M[np.arange(len(p)), p]
    return Vn, pred


def viterbi(layers, max_step, continuous):
    """(cost, path indices) of the least-sum path over ``layers`` [(Q, C)] whose every joint
    moves by at most ``max_step`` (rad | m; continuous joints wrapped); (inf, []) if none."""
    lim = np.asarray(max_step) * (1 + 1e-9)
    V = layers[0][1].copy()
    preds = []
    for (Qp, _), (Q, C) in zip(layers[:-1], layers[1:]):
        V, pred = _forward(V, Qp, Q, C, lim, continuous)
        preds.append(pred)
    return _backtrack(V, preds)


def _backtrack(V, preds):
    """(least value, indices per layer) from the last layer's values V and the predecessors of
    every later layer; (inf, []) when V has no finite value."""
    if not np.isfinite(V).any():
        return np.inf, []
    idx = [int(np.argmin(V))]
    for pred in preds[::-1]:
        idx.append(int(pred[idx[-1]]))
    return float(np.min(V)), idx[::-1]


def reference(model, pt, d: Density = DENSITY, seed: int = 7) -> Reference:
    """The ladder-graph reference of PathTask ``pt`` (validated) at density ``d``: the layers
    built in order, each one's samples that no sample of the previous layer reaches within the
    steps dropped (no path passes them; module docstring, 7), the exact DP over the rest."""
    c0 = time.process_time()
    rng = np.random.default_rng(seed)
    man0 = Problem(model, pt.tasks[0], np.inf).man
    cont = man0.periodic  # multi-turn joints modulo a turn too: _real_path
    lim = np.asarray(pt.max_joint_step) * (1 + 1e-9)
    layers: List[Tuple[np.ndarray, np.ndarray]] = []
    pairs: dict = {}
    V, preds, radii = np.zeros(0), [], []
    for task in pt.tasks:
        prob = Problem(model, task, np.inf)
        for c in prob.man.constraints:  # one collision PairSet for the path (memory)
            if isinstance(c, PairDistances):
                c.pairs = pairs.setdefault((c.margin, len(task.obstacles)), c.pairs)
        Q, C, r = layer(
            prob, _held_poses(task, d.rz_samples), layers[-1][0] if layers else None, rng, d
        )
        radii.append(r)
        if layers:
            V, pred = _forward(V, layers[-1][0], Q, C, lim, cont)
            reach = np.isfinite(V)
            Q, C, V = Q[reach], C[reach], V[reach]
            preds.append(pred[reach])
        else:
            V = C.copy()
        layers.append((Q, C))
        if len(Q) == 0:
            break
    cost, idx = _backtrack(V, preds) if len(layers) == pt.n else (np.inf, [])
    Q = np.array([layers[i][0][j] for i, j in enumerate(idx)]) if idx else np.zeros((0, model.nq))
    Q, fits = _real_path(Q, man0)
    n_s = [len(c) for _, c in layers]
    return Reference(cost, Q, n_s, time.process_time() - c0, radii, fits)


def _real_path(Q, man):
    """(Q, fits): the path Q (k x n) with its periodic joints unwrapped along it (each step the
    wrapped one) and each multi-turn joint moved by whole turns into its limits minus zeta1 (the
    turn nearest the DP's values); ``fits`` False when a multi-turn joint's span along the path
    exceeds its range (then the DP's cost is a bound, not a path)."""
    Q = np.array(Q, dtype=float)
    p = man.periodic
    for i in range(1, len(Q)):
        d = Q[i, p] - Q[i - 1, p]
        Q[i, p] = Q[i - 1, p] + d - 2 * np.pi * np.round(d / (2 * np.pi))
    fits = True
    for j in np.flatnonzero(man.multi_turn):
        if len(Q) == 0:
            break
        k_lo = np.ceil((man.lo[j] - Q[:, j].min()) / (2 * np.pi) - 1e-12)
        k_hi = np.floor((man.hi[j] - Q[:, j].max()) / (2 * np.pi) + 1e-12)
        if k_lo > k_hi:
            fits = False
            continue
        Q[:, j] += 2 * np.pi * float(np.clip(0.0, k_lo, k_hi))
    return Q, fits


def gap_percent(cost, ref):
    """100 (cost - ref) / ref (nan when either is missing)."""
    if cost is None or not np.isfinite(ref):
        return float("nan")
    return 100.0 * (cost - ref) / ref


def _fingerprint(kind, name, pt):
    """A path's identity across runs: kind, robot, waypoints, first position (m, 9 digits)."""
    return [kind, name, pt.n] + [round(float(v), 9) for v in pt.waypoints[0].position]


def _reference_row(kind, name, model, pt, converge, reuse):
    """The reference figures of one path: computed, or taken from ``reuse`` (fingerprint ->
    row of an earlier run's JSON)."""
    fp = _fingerprint(kind, name, pt)
    row = reuse.get(json.dumps(fp))
    if row is None:
        ref = reference(model, pt)
        row = {"fingerprint": fp, "reference": ref.cost, "reference_cpu": ref.cpu}
        row.update(samples_median=float(np.median(ref.samples)), denser=None)
    else:
        row = dict(row, reused=True)
    if converge and row.get("denser") is None:
        dense = reference(model, pt, DENSER)
        row.update(denser=dense.cost, denser_samples_median=float(np.median(dense.samples)))
        row.update(denser_cpu=dense.cpu)
    return row


def _line(kind, name, pt, r, row):
    """The printed line of one path."""
    g = gap_percent(r.get("cost"), row["reference"])
    line = (
        f"{kind:<12} {name:<11} {pt.n:4d} | solver {r.get('cost', float('nan')):9.3f} "
        f"{1e3 * r['cpu'] / pt.n:6.1f} ms/wp CPU | reference {row['reference']:9.3f} (samples "
        f"median {int(row['samples_median'])}, {row['reference_cpu']:4.0f} s) | gap {g:+6.2f} %"
    )
    if row.get("denser") is not None:
        ch = 100 * (row["denser"] - row["reference"]) / row["reference"]
        line += f" | denser {row['denser']:9.3f} ({ch:+.3f} %)"
    return line, g


def _settings(pairs):
    """The default PathSettings with the ``KEY=VALUE`` fields of ``pairs`` (the field's type)."""
    from loadopt_ros.path.settings import DEFAULT_PATH

    kw = {}
    for kv in pairs:
        key, _, val = kv.partition("=")
        if not hasattr(DEFAULT_PATH, key):
            raise SystemExit(f"--set {kv!r}: PathSettings has no field {key!r}")
        kw[key] = type(getattr(DEFAULT_PATH, key))(val)
    return replace(DEFAULT_PATH, **kw)


def _run_with(model, pt, cfg):
    """``bench.path_bench.run_path``'s cost and CPU of ``solve_path`` with settings ``cfg``."""
    from loadopt_ros.path import solve_path

    c = time.process_time()
    res = solve_path(model, pt, cfg)
    cpu = time.process_time() - c
    return {"cost": res.path_cost if res.complete else None, "cpu": cpu}


def main(argv=None):
    """Solve the bench's paths, print solver cost, reference cost, gap and CPU per waypoint."""
    from bench.path_bench import bench_paths, run_path

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the quick bench's paths")
    ap.add_argument("--converge", action="store_true", help="also at DENSER: the change")
    ap.add_argument("--only", default="", help="comma-separated kinds (line, hole_grid, ...)")
    ap.add_argument("--robots", default="", help="comma-separated robots (default: all)")
    ap.add_argument(
        "--out", default=os.path.join(os.path.dirname(__file__), "path_reference.json")
    )
    ap.add_argument("--reuse", help="a JSON of an earlier run: its reference costs, re-solve only")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a PathSettings field of the solver runs (e.g. basin_points=6; repeatable)",
    )
    args = ap.parse_args(argv)
    only = [k for k in args.only.split(",") if k]
    robots = [k for k in args.robots.split(",") if k]
    reuse = {}
    if args.reuse:
        with open(args.reuse) as f:
            reuse = {json.dumps(r["fingerprint"]): r for r in json.load(f)["rows"]}
    print(f"density {DENSITY}" + (f"; denser {DENSER}" if args.converge else ""), flush=True)
    gaps, rows = [], []
    for kind, name, model, pt in bench_paths(args.quick):
        if (only and kind not in only) or (robots and name not in robots):
            continue
        r = run_path(model, pt) if not args.set else _run_with(model, pt, _settings(args.set))
        row = _reference_row(kind, name, model, pt, args.converge, reuse)
        line, g = _line(kind, name, pt, r, row)
        rows.append(dict(row, solver=r.get("cost"), solver_cpu_per_wp=r["cpu"] / pt.n, gap=g))
        gaps.append(g)
        print(line, flush=True)
    ok = [g for g in gaps if np.isfinite(g)]
    print(
        f"paths {len(gaps)}; within 0.5 % of the reference (or below): "
        f"{sum(g <= 0.5 for g in ok)}/{len(gaps)}; gap max {max(ok, default=float('nan')):+.2f} %"
    )
    with open(args.out, "w") as f:
        json.dump({"density": str(DENSITY), "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
