"""``--baseline REV`` of the solver and path benches: this checkout beside an older commit.

The older commit is exported with ``git archive REV | tar -x`` into a temporary folder; both
checkouts are timed by ``bench/times_worker.py`` in subprocesses of the same interpreter (the same
venv), each with its own tree first on ``PYTHONPATH``, so each runs its own suite generator and
its own solver. The runs alternate (old, new, old, new, ...: ``rounds`` each) so that a change of
the machine's load falls on both; per task the lowest CPU time over the rounds is kept. The two
are matched by task id and checked to be the same tasks (the fingerprint: the target position).

Printed per group: tasks, CPU median and p95 (ms) of the old and the new code and the ratios
new/old of the medians and of the p95s; and the answers' agreement (cost of the new answer within
0.5 % of the old one, or better).
"""

import json
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
WORKER = os.path.join(HERE, "times_worker.py")


def export(rev):
    """Returns (folder, commit): REV's tree exported into a new temporary folder."""
    commit = subprocess.run(
        ["git", "-C", REPO, "rev-parse", "--verify", f"{rev}^{{commit}}"],
        capture_output=True,
        text=True,
    )
    if commit.returncode != 0:
        raise SystemExit(f"--baseline {rev!r}: not a commit of {REPO} ({commit.stderr.strip()})")
    tmp = tempfile.mkdtemp(prefix="loadopt-baseline-")
    archive = subprocess.Popen(
        ["git", "-C", REPO, "archive", commit.stdout.strip()], stdout=subprocess.PIPE
    )
    subprocess.run(["tar", "-x", "-C", tmp], stdin=archive.stdout, check=True)
    if archive.wait() != 0:
        raise SystemExit(f"git archive {rev} failed")
    return tmp, commit.stdout.strip()


def run_worker(tree, args):
    """Returns the worker's JSON rows, run with ``tree`` first on PYTHONPATH."""
    env = dict(os.environ)
    rest = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    env["PYTHONPATH"] = os.pathsep.join([tree] + rest)
    out = subprocess.run(
        [sys.executable, WORKER] + list(args), env=env, capture_output=True, text=True, cwd=tree
    )
    if out.returncode != 0:
        raise SystemExit(f"the worker failed in {tree}:\n{out.stderr[-3000:]}")
    data = json.loads(out.stdout)
    if not data["loadopt_ros"].startswith(os.path.realpath(tree)) and not data[
        "loadopt_ros"
    ].startswith(tree):
        raise SystemExit(f"the worker in {tree} imported {data['loadopt_ros']}")
    return data["rows"]


def best_of(runs):
    """Rows of the first run with each task's CPU time the lowest over the runs."""
    rows = [dict(r) for r in runs[0]]
    for run in runs[1:]:
        for r, s in zip(rows, run):
            r["cpu"] = min(r["cpu"], s["cpu"])
    return rows


def timed_pair(rev, args, rounds=2):
    """Returns (old rows, new rows, commit) of ``rounds`` alternating runs of each checkout."""
    tree, commit = export(rev)
    try:
        old, new = [], []
        for _ in range(rounds):
            old.append(run_worker(tree, args))
            new.append(run_worker(REPO, args))
    finally:
        shutil.rmtree(tree, ignore_errors=True)
    old, new = best_of(old), best_of(new)
    by_id = {r["id"]: r for r in old}
    for r in new:
        o = by_id.get(r["id"])
        if o is None or o["fingerprint"] != r["fingerprint"]:
            raise SystemExit(f"task {r['id']} differs between the checkouts: not comparable")
    return old, new, commit


def same_or_better(new, old):
    """The new answer's cost is within 0.5 % of the old one or lower (both finite), or both have
    no answer."""
    a, b = new.get("cost"), old.get("cost")
    fa = a is not None and np.isfinite(a)
    fb = b is not None and np.isfinite(b)
    if not fb:
        return True
    return fa and a <= b + 0.005 * abs(b)


def ratio_table(old, new, groups, unit="ms per solve"):
    """Returns the printed lines: one per group (name, predicate on a row)."""
    by_id = {r["id"]: r for r in old}
    lines = [
        f"| group | tasks | old CPU median / p95 ({unit}) | new CPU median / p95 | ratio median | "
        "ratio p95 | new answer within 0.5 % of old or better |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, sel in groups:
        rs = [r for r in new if sel(r)]
        if not rs:
            continue
        tn = np.array([r["cpu"] for r in rs]) * 1e3
        to = np.array([by_id[r["id"]]["cpu"] for r in rs]) * 1e3
        ok = sum(same_or_better(r, by_id[r["id"]]) for r in rs)
        mo, po = np.median(to), np.percentile(to, 95)
        mn, pn = np.median(tn), np.percentile(tn, 95)
        lines.append(
            f"| {name} | {len(rs)} | {mo:.1f} / {po:.1f} | {mn:.1f} / {pn:.1f} | "
            f"{mn / mo:.2f} | {pn / po:.2f} | {ok}/{len(rs)} |"
        )
    return lines
