"""The study's output: one Parquet file, one row per task, in task order.

Columns (units m, rad, N, N m; the study frame unless said):
  task, tool, placement, objective, fixed_axes ("111111" = x y z rx ry rz held),
  grid_i, grid_j, layer (plane / box grid indices, -1 when the positions are a list), u, v (m along
  the grid axes), x, y, z (TCP position), qx, qy, qz, qw (TCP orientation), fx, fy, fz, mx, my, mz
  (wrench the tool exerts), place_x, place_y, place_z, place_roll, place_pitch, place_yaw (base
  placement), then the results (solving.TaskRow): status, status_code, success, message, cost,
  initial_cost, reduction (%), force_scale, max_utilization, max_util_joint, q (list, rad | m, the
  model order of the tool's free joints), evaluations.
The schema metadata holds ``loadopt.study`` (name, fingerprint, joint names per tool).
No column depends on time or on which worker solved the task, so two runs of a study are equal.
"""

import json
from dataclasses import fields
from types import ModuleType
from typing import TYPE_CHECKING, Any, Dict, List, Sequence

import numpy as np

from .solving import TaskRow
from .spec import Study

if TYPE_CHECKING:
    import pyarrow as pa  # no type hints: its names are Any to mypy

RESULT_FIELDS = [f.name for f in fields(TaskRow)]


def _pa() -> ModuleType:
    import pyarrow as pa  # lazily: the node and the solver never need pyarrow

    return pa


def result_schema() -> "pa.Schema":
    pa = _pa()
    types = {
        "index": pa.int64(),
        "status": pa.string(),
        "status_code": pa.int16(),
        "success": pa.bool_(),
        "message": pa.string(),
        "max_util_joint": pa.string(),
        "q": pa.list_(pa.float64()),
        "evaluations": pa.int64(),
    }
    return pa.schema([(n, types.get(n, pa.float64())) for n in RESULT_FIELDS])


def rows_to_table(rows: Sequence[TaskRow]) -> "pa.Table":
    """Arrow table of result rows (the part files of a run)."""
    pa = _pa()
    cols = {n: [getattr(r, n) for r in rows] for n in RESULT_FIELDS}
    cols["q"] = [list(r.q) for r in rows]
    return pa.table(cols, schema=result_schema())


def table_to_rows(table: "pa.Table") -> List[TaskRow]:
    d = table.to_pydict()
    return [TaskRow(**_row_fields(d, i)) for i in range(table.num_rows)]


def _row_fields(d: Dict[str, List[Any]], i: int) -> Dict[str, Any]:
    """Row ``i``'s TaskRow fields of a table's columns (``to_pydict``)."""
    return {n: (tuple(d[n][i]) if n == "q" else d[n][i]) for n in RESULT_FIELDS}


def _input_columns(study: Study) -> Dict[str, List[Any]]:
    """The inputs of every task, in task order (study frame)."""
    t = np.array([list(x) for x in study.tasks], dtype=np.int64).reshape(-1, 8)
    pos, pl = study.positions, study.placements
    p, q, w = pos.points[t[:, 7]], study.orientations[t[:, 6]], study.wrenches[t[:, 5]]
    rpy = np.array([pl[k].rpy() for k in t[:, 2]]).reshape(-1, 3)
    xyz = np.array([pl[k].xyz for k in t[:, 2]]).reshape(-1, 3)
    cols = {
        "task": t[:, 0].tolist(),
        "tool": [study.tools[k].name for k in t[:, 1]],
        "placement": [pl[k].name for k in t[:, 2]],
        "objective": [study.objectives[k] for k in t[:, 3]],
        "fixed_axes": ["".join(str(int(v)) for v in study.masks[k]) for k in t[:, 4]],
        "grid_i": pos.grid[t[:, 7], 0].tolist(),
        "grid_j": pos.grid[t[:, 7], 1].tolist(),
        "layer": pos.layer[t[:, 7]].tolist(),
        "u": pos.uv[t[:, 7], 0].tolist(),
        "v": pos.uv[t[:, 7], 1].tolist(),
    }
    for k, name in enumerate("xyz"):
        cols[name] = p[:, k].tolist()
        cols[f"place_{name}"] = xyz[:, k].tolist()
    for k, name in enumerate(("qx", "qy", "qz", "qw")):
        cols[name] = q[:, k].tolist()
    for k, name in enumerate(("fx", "fy", "fz", "mx", "my", "mz")):
        cols[name] = w[:, k].tolist()
    for k, name in enumerate(("roll", "pitch", "yaw")):
        cols[f"place_{name}"] = rpy[:, k].tolist()
    return cols


def study_metadata(study: Study, joint_names: Dict[str, List[str]]) -> Dict[str, Any]:
    return {
        "name": study.name,
        "fingerprint": study.fingerprint(),
        "n_tasks": study.n_tasks,
        "combine": study.combine,
        "joint_names": joint_names,
        "position_kind": study.positions.kind,
    }


def study_table(
    study: Study, rows: Sequence[TaskRow], joint_names: Dict[str, List[str]]
) -> "pa.Table":
    """The final table: every task's inputs and its result, in task order. ``rows`` must hold
    exactly one row per task."""
    pa = _pa()
    by_index = {r.index: r for r in rows}
    missing = [i for i in range(study.n_tasks) if i not in by_index]
    if missing or len(by_index) != study.n_tasks:
        raise ValueError(
            f"{len(missing)} of {study.n_tasks} tasks have no result (first {missing[:3]})"
        )
    ordered = [by_index[i] for i in range(study.n_tasks)]
    cols = _input_columns(study)
    res = rows_to_table(ordered)
    table = pa.table(cols)
    for name in RESULT_FIELDS[1:]:
        table = table.append_column(name, res.column(name))
    meta = {b"loadopt.study": json.dumps(study_metadata(study, joint_names)).encode()}
    return table.replace_schema_metadata(meta)


def read_metadata(table_or_schema: "pa.Table | pa.Schema") -> Dict[str, Any]:
    schema = getattr(table_or_schema, "schema", table_or_schema)
    raw = (schema.metadata or {}).get(b"loadopt.study")
    return json.loads(raw) if raw else {}
