"""``loadopt replay`` and ``loadopt export``: logged solves (MCAP solve log) solved again offline.
Logged ComputeBestPath goals likewise, with the same verdicts (``path_replay.py``): their lines
and their summary ("N paths: ...") come before the solves' summary line.

replay
    Every logged solve that has a task is solved again with ``search.solve`` from its logged task
    (the task file of the request as the node resolved it: start ``q_init``, weights, objective,
    zeta1/2, budget, and the robot inline), with the search settings of the node's
    ``search_mode`` (from the solve's ModelRecord). Verdicts, one line per solve:

    - ``same answer``: the same status, every joint of the configuration within ``--tol``
      (default 1e-9, rad | m) of the logged one, the cost within ``--tol`` relative
      (``|c - c0| <= tol * max(1, |c0|)``);
    - ``equivalent answer``: the same status, another configuration (or the cost off by more than
      ``--tol``), and both configurations, evaluated afresh under the logged task, are admissible
      with costs within ``--equivalent-tol`` (default 1e-7 relative) of each other and of the
      logged cost: an equal-cost optimum (search/tiebreak.py says how the solver picks one), or
      a flat one that the refinement resolves only to its precision. Measured: the ``max``
      objective with a free rotation and an active collision constraint (ur5e_track fixture,
      solve 3) ends 2.1e-8 relative apart under OpenBLAS's Haswell and SkylakeX kernels, its
      configurations 1e-4 rad apart; both admissible;
    - ``mismatch``: anything else (exit code 1);
    - ``not reproducible``: the solve hit its time budget and its log has no evaluation count;
    - ``skipped``: the request was rejected before a task existed.

    Time budgets: the search is deterministic (fixed seeds, fixed order) except for where its time
    budget stops it. A logged solve that finished before its budget is replayed with
    ``budget_factor`` (default 10) times the budget, so that a slower machine does not cut it
    short. A logged solve that *hit* its budget (status TIME_BUDGET_REACHED) stopped after the
    number of evaluations the log records (``SolveRecord.evaluations``); it is replayed with the
    evaluation cap ``SearchSettings.max_evaluations`` at that number (and a budget of at least
    60 s, so that the cap, not the clock, stops it), which stops the search at the same point.

export
    Writes each logged solve as a task file (``taskfile`` format, URDF inline, or with
    ``--urdf-files`` one ``<model>.urdf`` per model next to them) in a folder; the file starts with
    comment lines giving what the node answered.

Exit codes (as ``loadopt solve``): 0 everything matched / was written, 1 a mismatch, 2 bad input
(no such file, no solves in it).
"""

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

from .. import joints
from ..result import Status
from .encoding import dump_yaml
from .path_replay import export_paths, replay_paths
from .reader import LoggedSolve, log_files, read_solve_log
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
    within_tol,
    with_urdf_file,
)

EXIT_OK, EXIT_MISMATCH, EXIT_INPUT = 0, 1, 2


def _status_name(code: int) -> str:
    try:
        return Status(int(code)).name
    except ValueError:
        return f"status {code}"


def _settings(solve: LoggedSolve, model_params: dict, hit_budget: bool):
    """The search settings of the logged solve: the node's search mode, and for a solve that hit
    its budget the evaluation cap at its logged count (None when nothing was logged)."""
    from .. import search

    cfg = search.DEFAULT
    if (model_params or {}).get("search_mode") == "reference":
        cfg = dataclasses.replace(search.REFERENCE, min_budget=0.0)  # as the node runs it
    if hit_budget:
        if solve.evaluations <= 0:
            return None
        cfg = dataclasses.replace(cfg, max_evaluations=int(solve.evaluations))
    return cfg


def _point_cost(model, task, q):
    """(cost, admissible) of configuration q under the logged task, evaluated afresh."""
    from ..search import Problem

    prob = Problem(model, task, math.inf)
    q = np.asarray(q, dtype=float)
    c, _, _, ok = prob.evaluate(q)
    # the manifold takes multi-turn joints modulo a turn; a logged position is real
    man = prob.man
    return float(c), bool(ok) and joints.within_limits(q, man.lo, man.hi, man.multi_turn)


def _differences(model, solve, result, logged_q, logged_cost, tol):
    """(status / length problems, configuration difference text or "", cost differs)."""
    problems = []
    if int(result.status) != int(solve.status):
        problems.append(f"status {_status_name(solve.status)} -> {result.status.name}")
    new_q = [] if result.q is None else [float(v) for v in result.q]
    q_diff = ""
    if len(new_q) != len(logged_q):
        problems.append(f"configuration has {len(new_q)} joints, logged {len(logged_q)}")
    elif new_q:
        # real differences (multi-turn joints are positions), continuous joints wrapped
        diff = np.abs(joints.steps(new_q, logged_q, model.continuous))
        k = int(np.argmax(diff))
        if diff[k] > tol:
            name = result.joint_names[k] if k < len(result.joint_names) else str(k)
            q_diff = f"q[{name}] {logged_q[k]:.12g} -> {new_q[k]:.12g} (|dq| {diff[k]:.3g})"
    cost_differs = not within_tol(float(result.cost), logged_cost, tol)
    return problems, q_diff, cost_differs


def as_solved(task: dict) -> dict:
    """A logged task as it was solved: one logged before collision checking (no ``collision``
    key) was solved without it, so it replays and exports with ``collision: false``."""
    return task if "collision" in task else {**task, "collision": False}


def replay_solve(
    solve: LoggedSolve,
    tol: float = DEFAULT_TOL,
    budget_factor: float = DEFAULT_BUDGET_FACTOR,
    base_dir: str = ".",
    model_params: dict = None,
    equivalent_tol: float = DEFAULT_EQUIVALENT_TOL,
) -> ReplayOutcome:
    """Solve ``solve``'s task again and compare with what the node answered (module docstring).
    ``model_params``: the node parameters of the solve's ModelRecord (its ``search_mode``)."""
    from .. import search
    from ..taskfile import task_from_dict

    task_dict = solve.task
    if task_dict is None:
        return ReplayOutcome(
            solve,
            SKIPPED,
            f"no task logged (the request was answered {_status_name(solve.status)} "
            f"before a task existed)",
        )
    model, task = task_from_dict(as_solved(task_dict), base_dir)
    hit_budget = int(solve.status) == int(Status.TIME_BUDGET_REACHED)
    settings = _settings(solve, model_params, hit_budget)
    if settings is not None and hit_budget:  # the cap stops it, not the clock
        task.time_budget = max(task.time_budget * budget_factor, 60.0)
    elif settings is not None:
        task.time_budget = task.time_budget * budget_factor
    result = search.solve(model, task, settings=settings or search.DEFAULT)

    logged = solve.response
    logged_q = [] if logged is None else [float(v) for v in logged.configuration.position]
    logged_cost = solve.cost if logged is None else float(logged.cost)
    summary = (
        f"logged {_status_name(solve.status)} cost {logged_cost:.12g}, "
        f"replay {result.status.name} cost {float(result.cost):.12g}"
    )
    if settings is None:
        return ReplayOutcome(
            solve,
            NOT_REPRODUCIBLE,
            f"the logged solve hit its time budget ({solve.time_budget:g} s) and logged no "
            f"evaluation count: {summary}",
            result,
        )
    problems, q_diff, cost_differs = _differences(model, solve, result, logged_q, logged_cost, tol)
    equiv = max(tol, equivalent_tol)
    if not within_tol(float(result.cost), logged_cost, equiv):
        problems.append(f"cost {logged_cost:.12g} -> {float(result.cost):.12g}")
    elif cost_differs and not q_diff:
        q_diff = f"cost {logged_cost:.12g} -> {float(result.cost):.12g}"
    if problems or not q_diff:
        verdict = MISMATCH if problems else SAME
        return ReplayOutcome(
            solve, verdict, "; ".join(problems + [q_diff]).strip("; ") or summary, result
        )
    logged = (logged_q, logged_cost)
    return _fresh_verdict(solve, (model, task, result), logged, q_diff, summary, equiv)


def _fresh_verdict(solve, replayed, logged, q_diff, summary, equiv) -> ReplayOutcome:
    """The verdict on a replayed configuration that differs from the logged one by ``q_diff``:
    EQUIVALENT when both are admissible and their costs, evaluated afresh, agree with each other
    and with the logged cost within the relative tolerance ``equiv``, else MISMATCH saying why.
    ``replayed`` is (model, task, SolveResult), ``logged`` (configuration, cost)."""
    model, task, result = replayed
    logged_q, logged_cost = logged
    # both configurations re-evaluated here, neither cost taken from the solver's report
    cost_at_logged, admissible = _point_cost(model, task, logged_q)
    cost_at_new, new_admissible = _point_cost(model, task, result.q)
    if (
        admissible
        and new_admissible
        and within_tol(cost_at_logged, cost_at_new, equiv)
        and within_tol(cost_at_new, logged_cost, equiv)
    ):
        return ReplayOutcome(
            solve,
            EQUIVALENT,
            f"{q_diff}; same cost within {equiv:g} (both configurations admissible, cost "
            f"{cost_at_logged:.12g} at the logged one): {summary}",
            result,
        )
    if not admissible:
        why = "logged configuration not admissible"
    elif not new_admissible:
        why = "replayed configuration not admissible"
    else:
        why = f"costs {cost_at_logged:.12g} (logged) and {cost_at_new:.12g} (replay) there"
    return ReplayOutcome(solve, MISMATCH, f"{q_diff} ({why})", result)


def _read_logs(verb: str, paths, notes_to):
    """The solves of the logs ``paths`` (files or folders), or None after saying why there are
    none.
    Reader notes (unfinished files) go to ``notes_to`` when given."""
    files = log_files(paths)
    missing = [str(f) for f in files if not f.is_file()]
    if missing or not files:
        print(f"loadopt {verb}: no such solve log: {', '.join(missing) or paths}", file=sys.stderr)
        return None
    contents = read_solve_log(*files)
    if notes_to is not None:
        for problem in contents.problems:
            print(f"note: {problem}", file=notes_to)
    if not contents.solves and not contents.paths:
        print(
            f"loadopt {verb}: no logged solves or paths in {', '.join(map(str, files))}",
            file=sys.stderr,
        )
        return None
    return contents


def replay(
    paths,
    tol: float = DEFAULT_TOL,
    budget_factor: float = DEFAULT_BUDGET_FACTOR,
    out=None,
    equivalent_tol: float = DEFAULT_EQUIVALENT_TOL,
) -> int:
    """Replay every solve in the files / folders ``paths``; print one line per solve and a
    summary; return the exit code."""
    out = out or sys.stdout
    contents = _read_logs("replay", paths, out)
    if contents is None:
        return EXIT_INPUT
    counts = {}
    for solve in contents.solves:
        model = contents.models.get(solve.model_id)
        try:
            outcome = replay_solve(
                solve,
                tol,
                budget_factor,
                model_params=model.parameters if model else None,
                equivalent_tol=equivalent_tol,
            )
        except Exception as exc:  # noqa: BLE001 - a task that no longer loads is a mismatch
            outcome = ReplayOutcome(solve, MISMATCH, f"replay failed: {type(exc).__name__}: {exc}")
        counts[outcome.verdict] = counts.get(outcome.verdict, 0) + 1
        print(
            f"solve {solve.sequence_number} ({solve.file.name if solve.file else ''}, "
            f"start {solve.start_source or '-'}): {outcome.verdict.upper()}: {outcome.detail}",
            file=out,
        )
    path_counts = {}
    if contents.paths:  # ComputeBestPath goals (path_replay.py)
        path_counts = replay_paths(contents.paths, tol, budget_factor, equivalent_tol, out)
    print(
        f"{len(contents.solves)} solves: "
        + ", ".join(f"{counts.get(k, 0)} {k}" for k in VERDICTS),
        file=out,
    )
    return EXIT_MISMATCH if counts.get(MISMATCH) or path_counts.get(MISMATCH) else EXIT_OK


def export(paths, out_dir, urdf_files: bool = False, out=None) -> int:
    """Write each logged solve as a task file in ``out_dir``; return the exit code."""
    out = out or sys.stdout
    contents = _read_logs("export", paths, None)
    if contents is None:
        return EXIT_INPUT
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"loadopt export: cannot create {out_dir}: {exc.strerror}", file=sys.stderr)
        return EXIT_INPUT
    written = 0
    urdfs = {}
    for solve in contents.solves:
        task = None if solve.task is None else as_solved(solve.task)
        name = (
            f"{run_stem(solve.file)}_solve{solve.sequence_number:04d}"
            if solve.file
            else f"solve{solve.sequence_number:04d}"
        )
        if task is None:
            print(f"{name}: skipped: no task (answered {_status_name(solve.status)})", file=out)
            continue
        if urdf_files:
            task = with_urdf_file(task, solve.file, solve.model_id, urdfs, out_dir)
        response = solve.response
        lines = [
            f"# Exported from {solve.file} (loadopt export): solve {solve.sequence_number}, "
            f"model {solve.model_id or '-'}",
            f"# start: {solve.start_source or '-'}",
            f"# node answered: {_status_name(solve.status)}, cost {solve.cost!r}, "
            f"{solve.evaluations} evaluations, {solve.solve_time:.4g} s",
        ]
        if response is not None and len(response.configuration.name):
            lines.append(
                "# configuration: "
                + ", ".join(
                    f"{n}={p!r}"
                    for n, p in zip(response.configuration.name, response.configuration.position)
                )
            )
        text = "\n".join(lines) + "\n" + dump_yaml(task)
        path = out_dir / f"{name}.yaml"
        path.write_text(text, encoding="utf-8")
        written += 1
        print(f"{path}", file=out)
    if contents.paths:  # ComputeBestPath goals as path files (path_replay.py)
        n = export_paths(contents.paths, out_dir, out, urdfs if urdf_files else None)
        print(f"{n} path files written to {out_dir}", file=out)
    print(f"{written} task files written to {out_dir}", file=out)
    return EXIT_OK
