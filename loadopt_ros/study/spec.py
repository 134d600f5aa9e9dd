"""A study: one base task (task-file format) and its sweeps, expanded into the list of tasks.

Study file (YAML; docs/studies.md)::

    name: yumi_plate_press            # optional, default the file name
    task: yumi_push.yaml              # the base task: a task file (relative to this file)
    sweep:
      combine: product                # product (every combination) | zip (element by element)
      positions: {plane: {...}}       # sweeps.py; default the base task's position
      orientations: [[qx, qy, qz, qw]]
      wrenches: {directions: [[0, 0, -1]], magnitudes: [20]}
      placements: [{name: a, xyz: [0, 0, 0], rpy: [0, 0, 0]}]
      tools: [{name: t, tcp_frame: ...}]
      fixed_axes: [[1, 1, 1, 1, 1, 1]]
      objectives: [rms]

Task order (the row order of the output): tools, placements, objectives, fixed_axes, wrenches,
orientations, positions, the last fastest. With ``zip`` every sweep given has one element or the
same number N of elements, and task k takes element k of each.
"""

import copy
import hashlib
import json
import os
from dataclasses import dataclass, field
from itertools import product
from typing import (
    TYPE_CHECKING,
    Any,
    Dict,
    Iterable,
    List,
    NamedTuple,
    Optional,
    Sequence,
    Tuple,
    Union,
)

import numpy as np
import yaml

from .. import yamltext
from ..exceptions import LoadoptError
from ..taskfile import task_from_dict
from . import checks, sweeps
from .checks import Raw
from .errors import StudyError
from .geometry import IDENTITY, Placement, to_base

if TYPE_CHECKING:
    from ..model import RobotModel
    from ..task import LoadTask

TOP_KEYS = ("name", "description", "task", "sweep")
SWEEP_KEYS = (
    "combine",
    "positions",
    "orientations",
    "wrenches",
    "placements",
    "tools",
    "fixed_axes",
    "objectives",
)


class Tool(NamedTuple):
    """A robot variant: ``name`` and the self-contained task-file mapping solved with it."""

    name: str
    task_dict: Dict[str, Any]


class TaskSpec(NamedTuple):
    """What a worker solves: the task ``index``, the ``tool`` index, and the pose (m, x y z w) and
    wrench (N, N m) already in the robot's base frame, the mask and the objective."""

    index: int  # type: ignore[assignment]  # the field shadows tuple.index (API name)
    tool: int
    position: tuple
    orientation: tuple
    wrench: tuple
    fixed_axes: tuple
    objective: str


class StudyTask(NamedTuple):
    """Indices of one task into the study's sweeps."""

    index: int  # type: ignore[assignment]  # the field shadows tuple.index (API name)
    tool: int
    placement: int
    objective: int
    fixed: int
    wrench: int
    orientation: int
    position: int


@dataclass
class Study:
    """A parsed study. ``tasks`` lists every task in output order."""

    name: str
    base_dir: str
    combine: str
    tools: List[Tool]
    placements: List[Placement]
    objectives: List[str]
    masks: np.ndarray
    wrenches: np.ndarray
    orientations: np.ndarray
    positions: sweeps.PositionSweep
    tasks: List[StudyTask]
    _specs: Optional[List[TaskSpec]] = field(default=None, repr=False, compare=False)

    @property
    def n_tasks(self) -> int:
        return len(self.tasks)

    def spec(self, t: StudyTask) -> TaskSpec:
        """The task ``t`` moved into the robot's base frame (geometry.to_base)."""
        p, q, w = to_base(
            self.placements[t.placement],
            self.positions.points[t.position],
            self.orientations[t.orientation],
            self.wrenches[t.wrench],
        )

        def fl(a: Iterable[float]) -> Tuple[float, ...]:
            return tuple(float(x) for x in a)

        return TaskSpec(
            t.index,
            t.tool,
            fl(p),
            fl(q),
            fl(w),
            tuple(int(x) for x in self.masks[t.fixed]),
            self.objectives[t.objective],
        )

    def specs(self) -> List[TaskSpec]:
        """Every task's spec, in task order (computed once)."""
        if self._specs is None:
            self._specs = [self.spec(t) for t in self.tasks]
        return self._specs

    def fingerprint(self) -> str:
        """sha256 of everything that is solved (tool task files, every task spec): a resumed run
        must be the same study."""
        blob = json.dumps(
            {"tools": [t.task_dict for t in self.tools], "tasks": [list(s) for s in self.specs()]},
            sort_keys=True,
        )
        return hashlib.sha256(blob.encode()).hexdigest()


def _enumerate(sizes: Sequence[int], combine: str) -> List[StudyTask]:
    """Index tuples over (tool, placement, objective, fixed, wrench, orientation, position)."""
    if combine == "product":
        combos: Iterable[Tuple[int, ...]] = product(*(range(n) for n in sizes))
    else:
        n = max(sizes)
        combos = (tuple(k if s > 1 else 0 for s in sizes) for k in range(n))
    return [StudyTask(i, *c) for i, c in enumerate(combos)]


def _check_zip(named_sizes: Dict[str, int]) -> None:
    n = max(named_sizes.values())
    bad = [k for k, s in named_sizes.items() if s not in (1, n)]
    if bad:
        raise StudyError(
            f"sweep.combine is zip but sweep.{bad[0]} has {named_sizes[bad[0]]} "
            f"elements, others {n}: zipped sweeps need 1 or the same number"
        )


def _base_task(v: Raw, study_dir: str) -> Tuple[Dict[str, Any], str]:
    """(task-file mapping, its folder) from ``task`` (a path or an inline mapping)."""
    if isinstance(v, str):
        path = v if os.path.isabs(v) else os.path.join(study_dir, v)
        try:
            d = yamltext.load(yamltext.read_text(path))
        except OSError as exc:
            raise StudyError(f"task: cannot read {v!r} ({exc.strerror})") from None
        except yaml.YAMLError as exc:
            raise StudyError(
                f"task: {v!r} is not valid YAML: {yamltext.describe_error(exc)}"
            ) from None
        return checks.mapping(d, f"task ({v})"), os.path.dirname(os.path.abspath(path))
    return checks.mapping(v, "task"), study_dir


def _inline_urdf(robot: Raw, base_dir: str) -> Dict[str, Any]:
    """The robot mapping with a ``urdf`` path replaced by its text, so that a worker on another
    machine needs no file of this one."""
    robot = dict(robot)
    if isinstance(robot.get("urdf"), str):
        path = os.path.join(base_dir, robot["urdf"])  # an absolute path stays itself
        if os.path.isfile(path):
            with open(path, encoding="utf-8") as f:
                robot["urdf_xml"] = f.read()
            del robot["urdf"]
    return robot


def _check_task(d: Dict[str, Any], base_dir: str, where: str) -> Tuple["RobotModel", "LoadTask"]:
    """Build (model, task) once here so that a bad base task or tool fails before anything runs."""
    try:
        return task_from_dict(d, base_dir)
    except LoadoptError as exc:
        raise StudyError(f"{where}: {exc}") from None


def _tools(v: Raw, base: Dict[str, Any], base_dir: str) -> List[Tool]:
    """Robot variants: the base task with each item's keys (but ``name``) overriding ``robot``."""
    if v is None:
        d = dict(base, robot=_inline_urdf(base.get("robot", {}), base_dir))
        _check_task(d, base_dir, "task")
        return [Tool("robot", d)]
    out = []
    for i, item in enumerate(checks.nonempty_list(v, "sweep.tools")):
        where = f"sweep.tools[{i}]"
        checks.mapping(item, where)
        name = item.get("name")
        if not isinstance(name, str) or not name:
            raise StudyError(f"{where}.name must be a non-empty string, got {checks.shown(name)}")
        robot = dict(checks.mapping(base.get("robot", {}), "task.robot"))
        over = {k: copy.deepcopy(x) for k, x in item.items() if k != "name"}
        if any(k in over for k in ("urdf", "urdf_xml", "model")):
            for k in ("urdf", "urdf_xml", "model"):
                robot.pop(k, None)
        robot.update(over)
        d = dict(base, robot=_inline_urdf(robot, base_dir))
        _check_task(d, base_dir, f"{where} ({name})")
        out.append(Tool(name, d))
    names = [t.name for t in out]
    dup = [n for n in names if names.count(n) > 1]
    if dup:
        raise StudyError(f"sweep.tools: tool name {checks.shown(dup[0])} is used twice")
    return out


def _sweep_values(
    sw: Dict[str, Any], tools: List[Tool], base_dir: str, task_dir: str
) -> Dict[str, Any]:
    """Every sweep's values, defaults from the base task (that of the first tool)."""
    base = _check_task(tools[0].task_dict, task_dir, "task")[1]
    upright = any(t.task_dict["robot"].get("gravity", True) for t in tools)
    pos = (
        sweeps.positions(sw["positions"], base_dir)
        if "positions" in sw
        else sweeps.PositionSweep(
            "base",
            base.position[None, :].copy(),
            np.full((1, 2), -1, dtype=np.int32),
            np.full((1, 2), np.nan),
            np.zeros(1, dtype=np.int32),
        )
    )
    return {
        "placements": (
            sweeps.placements(sw["placements"], upright) if "placements" in sw else [IDENTITY]
        ),
        "objectives": (
            sweeps.objectives(sw["objectives"]) if "objectives" in sw else [base.objective]
        ),
        "masks": (
            sweeps.masks(sw["fixed_axes"])
            if "fixed_axes" in sw
            else base.fixed_axes.astype(np.int8)[None, :]
        ),
        "wrenches": sweeps.wrenches(sw["wrenches"]) if "wrenches" in sw else base.wrench[None, :],
        "orientations": (
            sweeps.orientations(sw["orientations"])
            if "orientations" in sw
            else base.orientation[None, :]
        ),
        "positions": pos,
    }


def study_from_dict(d: Raw, base_dir: str = ".", default_name: str = "study") -> Study:
    """A ``Study`` from a parsed study file; relative paths resolve against ``base_dir``."""
    checks.mapping(d, "the study file")
    checks.no_unknown(d, TOP_KEYS, "the study file")
    if "task" not in d:
        raise StudyError("task is missing (the base task: a task file path or mapping)")
    name = d.get("name", default_name)
    if not isinstance(name, str) or not name:
        raise StudyError(f"name must be a non-empty string, got {checks.shown(name)}")
    sw = checks.mapping(d.get("sweep", {}) or {}, "sweep")
    checks.no_unknown(sw, SWEEP_KEYS, "sweep")
    combine = sw.get("combine", "product")
    if combine not in ("product", "zip"):
        raise StudyError(f"sweep.combine is {checks.shown(combine)}: must be product or zip")
    base, task_dir = _base_task(d["task"], base_dir)
    tools = _tools(sw.get("tools"), base, task_dir)
    v = _sweep_values(sw, tools, base_dir, task_dir)
    order = ("tools", "placements", "objectives", "masks", "wrenches", "orientations", "positions")
    sizes = {
        "tools": len(tools),
        "placements": len(v["placements"]),
        "objectives": len(v["objectives"]),
        "masks": len(v["masks"]),
        "wrenches": len(v["wrenches"]),
        "orientations": len(v["orientations"]),
        "positions": len(v["positions"].points),
    }
    if combine == "zip":
        _check_zip(sizes)
    n = int(np.prod([sizes[k] for k in order], dtype=object)) if combine == "product" else 0
    checks.at_most(n or max(sizes.values()), "the study (" + " x ".join(order) + ")", what="tasks")
    tasks = _enumerate([sizes[k] for k in order], combine)
    return Study(name, task_dir, combine, tools, tasks=tasks, **v)


def load_study(path: Union[str, "os.PathLike[str]"]) -> Study:
    """Read a study file (YAML); every bad key or value raises ``StudyError`` naming it."""
    path = os.fspath(path)
    try:
        d = yamltext.load(yamltext.read_text(path))
    except OSError as exc:
        raise StudyError(f"cannot read study file {path!r}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise StudyError(
            f"study file {path!r} is not valid YAML: {yamltext.describe_error(exc)}"
        ) from None
    stem = os.path.splitext(os.path.basename(path))[0]
    return study_from_dict(d, os.path.dirname(os.path.abspath(path)), stem)
