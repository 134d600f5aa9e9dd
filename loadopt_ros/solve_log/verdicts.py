"""The replay verdicts shared by logged solves (``replay.py``) and logged path goals
(``path_replay.py``), their default tolerances, and the file names both exports write.

The verdicts and tolerances are documented in ``replay.py``'s docstring.
"""

import dataclasses
import math
from pathlib import Path

from .reader import LoggedSolve

DEFAULT_TOL = 1e-9
DEFAULT_EQUIVALENT_TOL = 1e-7  # relative cost: the refinement's precision on flat optima
DEFAULT_BUDGET_FACTOR = 10.0

SAME, EQUIVALENT, MISMATCH = "same answer", "equivalent answer", "mismatch"
NOT_REPRODUCIBLE, SKIPPED = "not reproducible", "skipped"
VERDICTS = (SAME, EQUIVALENT, MISMATCH, NOT_REPRODUCIBLE, SKIPPED)


@dataclasses.dataclass
class ReplayOutcome:
    """One logged solve replayed. ``verdict``: one of ``VERDICTS`` (module docstring)."""

    solve: LoggedSolve
    verdict: str
    detail: str
    result: object = None  # the replay's SolveResult


def within_tol(a: float, b: float, tol: float) -> bool:
    """Whether ``a`` is within ``tol`` of ``b``, relative (``|a - b| <= tol * max(1, |b|)``); two
    NaNs are."""
    if math.isnan(a) and math.isnan(b):
        return True
    return abs(a - b) <= tol * max(1.0, abs(b))


def run_stem(path: Path) -> str:
    """The run's name of a log file: its stem without the ``_<n>`` of a split file."""
    stem = path.stem
    head, _, tail = stem.rpartition("_")
    return head if tail.isdigit() and head else stem


def with_urdf_file(d: dict, log_file, model_id: str, urdfs: dict, out_dir: Path) -> dict:
    """A task or path file mapping ``d`` whose inline ``robot.urdf_xml`` is written once per
    distinct URDF next to it (``<run>_<model>.urdf``, ``urdfs``: URDF text -> file name so far)
    and referred to as ``robot.urdf``; ``d`` unchanged without an inline URDF."""
    robot = d.get("robot", {})
    if "urdf_xml" not in robot:
        return d
    urdf_name = urdfs.get(robot["urdf_xml"])
    if urdf_name is None:  # one file per distinct URDF, named after its model
        base = f"{run_stem(log_file)}_{model_id or 'model'}"
        taken = set(urdfs.values())
        urdf_name = f"{base}.urdf"
        n = 1
        while urdf_name in taken:
            n += 1
            urdf_name = f"{base}-{n}.urdf"
        urdfs[robot["urdf_xml"]] = urdf_name
        (out_dir / urdf_name).write_text(robot["urdf_xml"], encoding="utf-8")
    robot = {"urdf": urdf_name, **{k: v for k, v in robot.items() if k != "urdf_xml"}}
    return {**d, "robot": robot}
