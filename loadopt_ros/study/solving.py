"""Solving one study task: the same code in a Ray actor and in the in-process loop.

A ``ModelCache`` builds each tool's ``RobotModel`` and base ``LoadTask`` once (from the tool's
self-contained task-file mapping) and keeps them; ``solve_spec`` replaces the pose, wrench, mask
and objective of the base task by those of the ``TaskSpec`` and runs the deterministic solver.
Any error becomes a ``TaskRow`` with its status and message, never an exception.

Determinism: OpenBLAS gives last-bit different results with 1 and with 2 threads, so every study
solve runs with single-threaded BLAS (``single_threaded``; a Ray actor sets it once, the in-process
loop around itself). The numbers therefore equal ``search.solve`` under
``threadpoolctl.threadpool_limits(1)`` (or with OMP_NUM_THREADS=1), whatever the worker count.
"""

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, ContextManager, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..exceptions import InvalidTask, LoadoptError, ModelError
from ..result import SolveResult, Status
from ..search import solve
from ..taskfile import task_from_dict
from .spec import TaskSpec

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..task import LoadTask
    from .spec import Study


@dataclass(frozen=True)
class TaskRow:
    """The result columns of one task. Costs in the objective's unit (result.py), reduction in %,
    force scale s (the push along w is s w), utilisation |tau_i| / tau_max_i, q in rad | m."""

    index: int
    status: str
    status_code: int
    success: bool
    message: str
    cost: float = math.nan
    initial_cost: float = math.nan
    reduction: float = math.nan
    force_scale: float = math.nan
    max_utilization: float = math.nan
    max_util_joint: str = ""
    q: tuple = ()
    evaluations: int = 0


def error_row(index: int, status: Status, message: str) -> TaskRow:
    return TaskRow(index, status.name, int(status), False, message)


def row_from_result(index: int, res: SolveResult, joint_names: Sequence[str]) -> TaskRow:
    """The row of a solver result (NaN where the solver had no configuration)."""
    util, joint, umax = res.utilization, "", math.nan
    if util is not None and np.any(np.isfinite(util)):
        k = int(np.nanargmax(util))
        umax, joint = float(util[k]), str(joint_names[k])
    q = () if res.q is None else tuple(float(x) for x in res.q)
    return TaskRow(
        index,
        res.status.name,
        int(res.status),
        bool(res.success),
        res.message,
        float(res.cost),
        float(res.initial_cost),
        float(res.reduction),
        float(res.force_scale),
        umax,
        joint,
        q,
        int(res.evaluations),
    )


class ModelCache:
    """Tool index -> (RobotModel, base LoadTask), each built once from its task-file mapping."""

    def __init__(self, tool_dicts: Sequence[Dict[str, Any]], base_dir: str = ".") -> None:
        self.tool_dicts = list(tool_dicts)
        self.base_dir = base_dir
        self._built: Dict[int, Tuple["RobotModel", "LoadTask"]] = {}

    def get(self, tool: int) -> Tuple["RobotModel", "LoadTask"]:
        if tool not in self._built:
            self._built[tool] = task_from_dict(self.tool_dicts[tool], self.base_dir)
        return self._built[tool]


def build_task(cache: ModelCache, spec: TaskSpec) -> Tuple["RobotModel", "LoadTask"]:
    """(model, LoadTask) of one spec: the tool's base task with the spec's pose, wrench, mask and
    objective."""
    model, base = cache.get(spec.tool)
    task = replace(
        base,
        position=np.array(spec.position),
        orientation=np.array(spec.orientation),
        wrench=np.array(spec.wrench),
        fixed_axes=np.array(spec.fixed_axes),
        objective=spec.objective,
    )
    return model, task


def invalid_tasks(study: "Study", base_dir: str = ".") -> List[Tuple[int, str]]:
    """(task index, message) of every task that would be an INVALID_INPUT or MODEL_ERROR row:
    ``build_task`` and ``LoadTask.validate``, as ``solve_spec`` does before solving (what
    ``--dry-run`` checks). Tasks that differ only in their position (finite by the sweep's
    checks) are checked once, on the first of them; the others get the same verdict."""
    cache = ModelCache([t.task_dict for t in study.tools], base_dir)
    verdict: Dict[Tuple[int, ...], Optional[str]] = {}
    out: List[Tuple[int, str]] = []
    for t in study.tasks:
        key = t[1:-1]  # every index but the task's own and the position's
        if key not in verdict:
            try:
                model, task = build_task(cache, study.spec(t))
                task.validate(model.joint_names)
                verdict[key] = None
            except LoadoptError as exc:
                verdict[key] = str(exc)
        message = verdict[key]
        if message is not None:
            out.append((t.index, message))
    return out


def solve_spec(cache: ModelCache, spec: TaskSpec) -> TaskRow:
    """Solve one task; every failure is a row (status INVALID_INPUT, MODEL_ERROR,
    INTERNAL_ERROR)."""
    try:
        model, task = build_task(cache, spec)
        return row_from_result(spec.index, solve(model, task), model.joint_names)
    except ModelError as exc:
        return error_row(spec.index, Status.MODEL_ERROR, str(exc))
    except (InvalidTask, LoadoptError) as exc:
        return error_row(spec.index, Status.INVALID_INPUT, str(exc))
    except Exception as exc:  # noqa: BLE001  (a bug in one task must not lose the study)
        return error_row(spec.index, Status.INTERNAL_ERROR, f"{type(exc).__name__}: {exc}")


def single_threaded() -> ContextManager[object]:
    """Limit BLAS / OpenMP to one thread (a context manager; also effective without ``with``)."""
    from threadpoolctl import threadpool_limits  # type: ignore[import-untyped]  # no hints

    return threadpool_limits(limits=1)


def solve_chunk(cache: ModelCache, specs: Sequence[TaskSpec]) -> List[TaskRow]:
    return [solve_spec(cache, s) for s in specs]
