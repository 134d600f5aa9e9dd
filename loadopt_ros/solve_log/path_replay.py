"""Logged ComputeBestPath goals solved again offline (``loadopt replay``) and written as path files
(``loadopt export``). ROS-free: the path task is rebuilt from the goal's PathRecord, which holds
the goal as the node resolved it (a path file: poses in the base frame, the start, the weights,
the node's zeta1/zeta2 and geometry defaults, max_joint_step, the budget), and the URDF of the
goal's ModelRecord.

replay
    ``path.solve_path`` on the rebuilt task, the time budget multiplied by ``budget_factor``
    (the path solve is deterministic except where its budget stops it), compared with the logged
    result's trajectory. Verdicts (those of the solves, ``replay.py``):

    - ``same answer``: the same status, as many waypoints, every joint of every waypoint within
      ``tol`` (rad | m) and the path cost within ``tol`` relative;
    - ``equivalent answer``: the same status and waypoints, another joint path whose path cost,
      and the logged one's, both evaluated afresh under the logged task (every waypoint
      admissible, every step within max_joint_step), agree with each other and with the logged
      cost within ``equivalent_tol`` relative;
    - ``mismatch``: anything else;
    - ``not reproducible``: the logged goal was cancelled or hit its time budget (where it stopped
      depends on the clock);
    - ``skipped``: the goal was answered before a path task existed (BUSY, INVALID_INPUT, ...), or
      its path task was left out of a summarised record.

export
    Each logged path task as a path file ``<run>_path<seq>.yaml`` (URDF inline, or with
    ``--urdf-files`` one file per model next to them), which ``loadopt path`` runs; comment lines
    first say what the node answered.
"""

import math
from pathlib import Path
from typing import TYPE_CHECKING, Dict, Optional, Sequence, TextIO, Tuple

import numpy as np

from ..arrays import Matrix
from ..joints import steps, within_limits
from .encoding import dump_yaml
from .reader import LoggedPath
from .verdicts import (
    DEFAULT_BUDGET_FACTOR,
    DEFAULT_EQUIVALENT_TOL,
    DEFAULT_TOL,
    EQUIVALENT,
    MISMATCH,
    NOT_REPRODUCIBLE,
    SAME,
    SKIPPED,
    VERDICTS,
    ReplayOutcome,
    run_stem,
    with_urdf_file,
    within_tol,
)

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..path import PathResult, PathTask

CANCELLED, TIME_BUDGET_REACHED = 4, 2  # ComputeBestPath result statuses


def _status_name(code: int) -> str:
    from ..path import PathStatus

    try:
        return PathStatus(int(code)).name
    except ValueError:
        return "BUSY" if int(code) == 13 else f"status {code}"


def logged_joint_path(lp: LoggedPath) -> np.ndarray:
    """The logged result's joint path (k x n, one row per waypoint covered), rad | m: its
    ``waypoint_positions`` (the result schema with a timed trajectory), or, in logs of the older
    schema (no ``load_joint_names``), its trajectory's points (one per waypoint there)."""
    if lp.result is None:
        return np.array([], dtype=float)
    names = list(getattr(lp.result, "load_joint_names", None) or [])
    if names:
        flat = [float(v) for v in lp.result.waypoint_positions]
        return np.array(flat, dtype=float).reshape(-1, len(names))
    points = list(lp.result.trajectory.points)
    return np.array([[float(v) for v in p.positions] for p in points], dtype=float)


def _fresh_cost(model: "RobotModel", pt: "PathTask", Q: Matrix) -> Tuple[float, bool]:
    """(path objective of Q under ``pt`` evaluated afresh, every waypoint admissible and every
    step within max_joint_step)."""
    from ..path.report import path_objective
    from ..search import Problem

    costs, ok = [], True
    for task, q in zip(pt.tasks, Q):
        prob = Problem(model, task, math.inf)
        c, _, _, adm = prob.evaluate(np.asarray(q, dtype=float))
        costs.append(float(c))
        # the manifold takes multi-turn joints modulo a turn; the path's values are real
        man = prob.man
        ok = ok and bool(adm) and within_limits(q, man.lo, man.hi, man.multi_turn)
    if len(Q) > 1:
        max_step = pt.max_joint_step
        assert max_step is not None  # PathTask.validate filled it (solve_path ran)
        dq = np.abs(steps(Q[1:], Q[:-1], model.continuous))
        ok = ok and bool(np.all(dq <= max_step * (1 + 1e-9) + 1e-12))

    return path_objective(np.array(costs), pt.path_objective), ok


def replay_path(
    lp: LoggedPath,
    tol: float = DEFAULT_TOL,
    budget_factor: float = DEFAULT_BUDGET_FACTOR,
    equivalent_tol: float = DEFAULT_EQUIVALENT_TOL,
) -> ReplayOutcome:
    """Solve the logged path ``lp`` (reader.LoggedPath) again and compare (module docstring)."""
    from ..path import solve_path
    from ..path.pathfile import path_from_dict

    d = lp.path
    if d is None:
        return _no_path_task(lp)
    model, pt = path_from_dict(d)
    if lp.status in (CANCELLED, TIME_BUDGET_REACHED):
        return ReplayOutcome(
            lp,
            NOT_REPRODUCIBLE,
            f"the logged goal ended {_status_name(lp.status)}: where it stopped depends on the "
            "clock",
        )
    pt.template.time_budget = pt.template.time_budget * budget_factor
    res = solve_path(model, pt)
    logged_Q = logged_joint_path(lp)
    logged_cost = float(lp.result.path_cost) if lp.result is not None else float("nan")
    summary = (
        f"logged {_status_name(lp.status)} path cost {logged_cost:.12g}, replay "
        f"{res.status.name} path cost {float(res.path_cost):.12g}"
    )
    problems = []
    if int(res.status) != lp.status:
        problems.append(f"status {_status_name(lp.status)} -> {res.status.name}")
    new_Q = np.zeros((0, model.nq)) if res.q is None else np.asarray(res.q, dtype=float)
    if new_Q.shape != logged_Q.reshape(-1, model.nq).shape:
        problems.append(f"{len(new_Q)} waypoints covered, logged {len(logged_Q)}")
    if problems:
        return ReplayOutcome(lp, MISMATCH, "; ".join(problems) + f": {summary}", res)
    if len(new_Q) == 0:
        return ReplayOutcome(lp, SAME, summary, res)
    return _compare_paths(
        lp, (model, pt, res), new_Q, logged_Q, logged_cost, summary, (tol, equivalent_tol)
    )


def _no_path_task(lp: LoggedPath) -> ReplayOutcome:
    """The SKIPPED outcome of a logged goal without a path task (answered before one existed,
    or left out of a summarised record)."""
    why = "left out of a summarised record" if lp.stats.get("log_truncated") else "none"
    return ReplayOutcome(
        lp, SKIPPED, f"no path task logged ({why}; answered {_status_name(lp.status)})"
    )


def _compare_paths(
    lp: LoggedPath,
    replayed: Tuple["RobotModel", "PathTask", "PathResult"],
    new_Q: Matrix,
    logged_Q: Matrix,
    logged_cost: float,
    summary: str,
    tols: Tuple[float, float],
) -> ReplayOutcome:
    """The verdict on a replayed path of the logged shape: SAME within ``tol`` (rad or m on the
    joints, relative above 1 on the path cost), EQUIVALENT when both paths are admissible and
    their fresh path costs agree within ``equivalent_tol``, else MISMATCH naming the largest
    joint difference and why. ``replayed`` is (model, path task, PathResult), ``tols`` (tol,
    equivalent_tol)."""
    model, pt, res = replayed
    tol, equivalent_tol = tols
    diff = np.abs(steps(new_Q, logged_Q.reshape(new_Q.shape), model.continuous))
    i, j = np.unravel_index(int(np.argmax(diff)), diff.shape)
    if diff[i, j] <= tol and within_tol(float(res.path_cost), logged_cost, tol):
        return ReplayOutcome(lp, SAME, summary, res)
    q_diff = (
        f"waypoint {i + 1} q[{model.joint_names[j]}] {logged_Q[i, j]:.12g} -> "
        f"{new_Q[i, j]:.12g} (|dq| {diff[i, j]:.3g})"
    )
    equiv = max(tol, equivalent_tol)
    at_logged, logged_ok = _fresh_cost(model, pt, logged_Q)
    at_new, new_ok = _fresh_cost(model, pt, new_Q)
    if (
        logged_ok
        and new_ok
        and within_tol(at_logged, at_new, equiv)
        and within_tol(at_new, logged_cost, equiv)
    ):
        return ReplayOutcome(
            lp,
            EQUIVALENT,
            f"{q_diff}; same path cost within {equiv:g} (both paths admissible and within "
            f"max_joint_step, cost {at_logged:.12g} at the logged one): {summary}",
            res,
        )
    why = (
        "logged path not admissible or over max_joint_step"
        if not logged_ok
        else "replayed path not admissible or over max_joint_step"
        if not new_ok
        else f"path costs {at_logged:.12g} (logged) and {at_new:.12g} (replay)"
    )
    return ReplayOutcome(lp, MISMATCH, f"{q_diff} ({why}): {summary}", res)


def replay_paths(
    paths: Sequence[LoggedPath],
    tol: float,
    budget_factor: float,
    equivalent_tol: float,
    out: Optional[TextIO],
) -> Dict[str, int]:
    """Replay every logged path, one line each, then the summary line; returns the verdict
    counts."""
    counts: Dict[str, int] = {}
    for lp in paths:
        try:
            outcome = replay_path(lp, tol, budget_factor, equivalent_tol)
        except Exception as exc:  # noqa: BLE001 - a path that no longer loads is a mismatch
            outcome = ReplayOutcome(lp, MISMATCH, f"replay failed: {type(exc).__name__}: {exc}")
        counts[outcome.verdict] = counts.get(outcome.verdict, 0) + 1
        print(
            f"path {lp.sequence_number} ({lp.file.name if lp.file else ''}, start "
            f"{lp.record.start_source or '-'}): {outcome.verdict.upper()}: {outcome.detail}",
            file=out,
        )
    print(
        f"{len(paths)} paths: " + ", ".join(f"{counts.get(k, 0)} {k}" for k in VERDICTS),
        file=out,
    )
    return counts


def export_paths(
    paths: Sequence[LoggedPath],
    out_dir: Path,
    out: Optional[TextIO],
    urdfs: Optional[Dict[str, str]] = None,
) -> int:
    """Write each logged path task as a path file in ``out_dir``; returns how many. ``urdfs``
    (``--urdf-files``; URDF text -> file name, shared with the solves): each URDF once next to
    them, referred to as ``robot.urdf``; None: inline."""
    written = 0
    for lp in paths:
        stem = run_stem(lp.file) + "_" if lp.file else ""
        name = f"{stem}path{lp.sequence_number:04d}"
        d = lp.path
        if d is None:
            print(f"{name}: skipped: no path task (answered {_status_name(lp.status)})", file=out)
            continue
        if urdfs is not None:
            d = with_urdf_file(d, lp.file, lp.model_id, urdfs, out_dir)
        res = lp.result
        lines = [
            f"# Exported from {lp.file} (loadopt export): path goal {lp.sequence_number}, model "
            f"{lp.model_id or '-'}, goal id {bytes(lp.record.goal_id).hex()}",
            f"# start: {lp.record.start_source or '-'}",
            f"# node answered: {_status_name(lp.status)}, path cost {lp.record.path_cost!r}, "
            f"{lp.record.waypoints_covered} of {lp.record.n_waypoints} waypoints, "
            f"{lp.record.solve_time:.4g} s",
        ]
        if res is not None and res.message:
            lines.append("# message: " + res.message.splitlines()[0][:300])
        path = out_dir / f"{name}.yaml"
        path.write_text("\n".join(lines) + "\n" + dump_yaml(d), encoding="utf-8")
        written += 1
        print(f"{path}", file=out)
    return written
