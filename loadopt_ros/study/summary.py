"""The study summary: counts by status, the best and worst task per objective, and per
(tool, placement) the share of feasible tasks (status SUCCESS: every joint within its limit) and
their load / force figures. Printed by the CLI and written next to the output as
``OUT.summary.json``.
"""

import json
import math
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Dict, List, Sequence

import numpy as np

if TYPE_CHECKING:
    import pyarrow as pa  # no type hints: its names are Any to mypy

Columns = Dict[str, List[Any]]  # a table's columns by name (pyarrow to_pydict)


@dataclass
class Extreme:
    """One task (best or worst cost of an objective): index, cost, where and with what."""

    task: int
    cost: float
    tool: str
    placement: str
    position: List[float]


@dataclass
class GroupSummary:
    """One (tool, placement): task count, feasible count and share, median and max of the max
    utilisation over the feasible tasks, median force scale over the feasible tasks."""

    tool: str
    placement: str
    n: int
    n_feasible: int
    feasible_share: float
    median_max_utilization: float
    max_max_utilization: float
    median_force_scale: float


@dataclass
class StudySummary:
    name: str
    n_tasks: int
    counts: Dict[str, int]
    best: Dict[str, Extreme] = field(default_factory=dict)
    worst: Dict[str, Extreme] = field(default_factory=dict)
    groups: List[GroupSummary] = field(default_factory=list)


def _extreme(d: Columns, i: int) -> Extreme:
    return Extreme(
        int(d["task"][i]),
        float(d["cost"][i]),
        d["tool"][i],
        d["placement"][i],
        [float(d[k][i]) for k in "xyz"],
    )


def _stat(fn: Callable[[np.ndarray], Any], values: Sequence[float]) -> float:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(fn(v)) if v.size else math.nan


def _groups(d: Columns) -> List[GroupSummary]:
    keys = sorted(
        set(zip(d["tool"], d["placement"])),
        key=lambda k: (d["tool"].index(k[0]), d["placement"].index(k[1])),
    )
    out = []
    for tool, place in keys:
        idx = [
            i
            for i, (t, p) in enumerate(zip(d["tool"], d["placement"]))
            if t == tool and p == place
        ]
        ok = [i for i in idx if d["status"][i] == "SUCCESS"]
        util = [d["max_utilization"][i] for i in ok]
        out.append(
            GroupSummary(
                tool,
                place,
                len(idx),
                len(ok),
                len(ok) / len(idx),
                _stat(np.median, util),
                _stat(np.max, util),
                _stat(np.median, [d["force_scale"][i] for i in ok]),
            )
        )
    return out


def summarise(table: "pa.Table", name: str) -> StudySummary:
    """The summary of a study table (table.py columns)."""
    d = table.select(
        [
            "task",
            "tool",
            "placement",
            "objective",
            "status",
            "success",
            "cost",
            "max_utilization",
            "force_scale",
            "x",
            "y",
            "z",
        ]
    ).to_pydict()
    counts: Dict[str, int] = {}
    for s in d["status"]:
        counts[s] = counts.get(s, 0) + 1
    summ = StudySummary(name, len(d["task"]), dict(sorted(counts.items())))
    for obj in dict.fromkeys(d["objective"]):
        idx = [
            i
            for i, o in enumerate(d["objective"])
            if o == obj and d["success"][i] and math.isfinite(d["cost"][i])
        ]
        if idx:
            summ.best[obj] = _extreme(d, min(idx, key=lambda i: (d["cost"][i], i)))
            summ.worst[obj] = _extreme(d, max(idx, key=lambda i: (d["cost"][i], -i)))
    summ.groups = _groups(d)
    return summ


def _fmt(v: float, spec: str = ".3g") -> str:
    return format(v, spec) if math.isfinite(v) else "-"


def format_summary(s: StudySummary) -> str:
    """Human-readable summary (a few lines per placement)."""
    lines = [
        f"study {s.name}: {s.n_tasks} tasks; " + ", ".join(f"{k} {v}" for k, v in s.counts.items())
    ]
    for obj, b in s.best.items():
        w = s.worst[obj]
        lines.append(
            f"  {obj}: best task {b.task} cost {_fmt(b.cost, '.4g')} ({b.tool}, "
            f"{b.placement}, at {[round(c, 3) for c in b.position]}); worst task "
            f"{w.task} cost {_fmt(w.cost, '.4g')} ({w.tool}, {w.placement})"
        )
    lines.append(
        f"  {'tool':<14} {'placement':<14} {'feasible':>12} {'med util':>9} "
        f"{'max util':>9} {'med s':>9}"
    )
    for g in s.groups:
        lines.append(
            f"  {g.tool:<14} {g.placement:<14} {g.n_feasible:>5}/{g.n:<4} "
            f"{100 * g.feasible_share:3.0f}% {_fmt(g.median_max_utilization):>9} "
            f"{_fmt(g.max_max_utilization):>9} {_fmt(g.median_force_scale):>9}"
        )
    return "\n".join(lines)


def write_summary(s: StudySummary, path: str) -> None:
    def clean(v: Any) -> Any:
        if isinstance(v, float):
            return v if math.isfinite(v) else None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list):
            return [clean(x) for x in v]
        return v

    with open(path, "w", encoding="utf-8") as f:
        json.dump(clean(asdict(s)), f, indent=1)
