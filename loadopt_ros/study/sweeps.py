"""The sweeps of a study file, each parsed into arrays (units m, rad, N, N m).

``positions`` (TCP positions in the study frame) is one of::

    plane: {origin: [x, y, z], u: [ux, uy, uz], v: [vx, vy, vz], nu: 5, nv: 4}
        # origin + a u + b v, a = i / (nu - 1), b = j / (nv - 1): a patch spanned by edges u, v
    box: {min: [x, y, z], max: [x, y, z], n: [nx, ny, nz]}   # a regular grid, x fastest
    list: [[x, y, z], ...]
    file: points.csv            # CSV with a header naming x, y, z (or Parquet), relative

``wrenches``: ``{directions: [[dx, dy, dz], ...], magnitudes: [N, ...], moment: [Mx, My, Mz]}``
(every direction, normalised, times every magnitude) or
``{list: [[Fx, Fy, Fz, Mx, My, Mz], ...]}``.
``orientations``: quaternions ``[qx, qy, qz, qw]`` or ``{rpy: [r, p, y]}`` items. ``placements``:
``{name, xyz, rpy | quaternion}`` items or ``{line: {from, to, n, rpy}}``. ``tools``:
``{name, ...}``
items whose other keys override the base task's ``robot`` mapping (tcp_frame, payload,
locked_joints, ...). ``fixed_axes``: 6-element masks. ``objectives``: names registered in
``objectives.REGISTRY`` (rms | max | force).
"""

import csv
import os
from typing import List, NamedTuple

import numpy as np

from .. import rules
from . import checks
from .checks import Raw
from .errors import StudyError
from .geometry import Placement, check_upright, rotation_from


class PositionSweep(NamedTuple):
    """TCP positions (N x 3, m). For a plane or box: grid indices (N x 2; box: x, y index), the
    coordinates along the grid axes (N x 2, m) and the layer (box: z index; else 0)."""

    kind: str
    points: np.ndarray
    grid: np.ndarray
    uv: np.ndarray
    layer: np.ndarray


def _no_grid(points: np.ndarray, kind: str) -> PositionSweep:
    n = len(points)
    return PositionSweep(
        kind,
        points,
        np.full((n, 2), -1, dtype=np.int32),
        np.full((n, 2), np.nan),
        np.zeros(n, dtype=np.int32),
    )


def _plane(d: Raw, where: str) -> PositionSweep:
    checks.mapping(d, where)
    checks.no_unknown(d, ("origin", "u", "v", "nu", "nv"), where)
    for key in ("origin", "u", "v", "nu", "nv"):
        if key not in d:
            raise StudyError(f"{where}.{key} is missing")
    o, u, v = (checks.vector(d[k], 3, f"{where}.{k}") for k in ("origin", "u", "v"))
    nu, nv = checks.count(d["nu"], f"{where}.nu"), checks.count(d["nv"], f"{where}.nv")
    checks.at_most(nu * nv, f"{where} (nu x nv)")
    a = np.linspace(0.0, 1.0, nu) if nu > 1 else np.zeros(1)
    b = np.linspace(0.0, 1.0, nv) if nv > 1 else np.zeros(1)
    ii: np.ndarray  # the grid's indices: 2-D here, raveled below
    jj: np.ndarray
    jj, ii = np.meshgrid(np.arange(nv), np.arange(nu), indexing="ij")  # i (along u) fastest

    ii, jj = ii.ravel(), jj.ravel()
    points = o + a[ii, None] * u + b[jj, None] * v
    uv = np.stack([a[ii] * np.linalg.norm(u), b[jj] * np.linalg.norm(v)], axis=1)
    grid = np.stack([ii, jj], axis=1).astype(np.int32)
    return PositionSweep("plane", points, grid, uv, np.zeros(len(points), dtype=np.int32))


def _box(d: Raw, where: str) -> PositionSweep:
    checks.mapping(d, where)
    checks.no_unknown(d, ("min", "max", "n"), where)
    for key in ("min", "max", "n"):
        if key not in d:
            raise StudyError(f"{where}.{key} is missing")
    lo, hi = checks.vector(d["min"], 3, f"{where}.min"), checks.vector(d["max"], 3, f"{where}.max")
    n = d["n"]
    if not isinstance(n, (list, tuple)) or len(n) != 3:
        raise StudyError(f"{where}.n must be 3 counts [nx, ny, nz], got {checks.shown(n)}")
    n = [checks.count(c, f"{where}.n[{i}]") for i, c in enumerate(n)]
    checks.at_most(n[0] * n[1] * n[2], f"{where}.n (nx x ny x nz)")
    axes = [np.linspace(lo[k], hi[k], n[k]) if n[k] > 1 else np.array([lo[k]]) for k in range(3)]
    kk, jj, ii = (g.ravel() for g in np.meshgrid(*(np.arange(c) for c in n[::-1]), indexing="ij"))
    points = np.stack([axes[0][ii], axes[1][jj], axes[2][kk]], axis=1)
    uv = points[:, :2] - lo[:2]
    return PositionSweep(
        "box", points, np.stack([ii, jj], axis=1).astype(np.int32), uv, kk.astype(np.int32)
    )


def _point_list(v: Raw, where: str) -> np.ndarray:
    items = checks.nonempty_list(v, where)
    return np.array([checks.vector(p, 3, f"{where}[{i}]") for i, p in enumerate(items)])


def _read_points_file(path: str, where: str) -> np.ndarray:
    if not os.path.isfile(path):
        raise StudyError(f"{where}: file {path!r} does not exist")
    if path.endswith(".parquet"):
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        cols = {name: table.column(name).to_pylist() for name in table.column_names}
    else:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        cols = {k.strip(): [r[k] for r in rows] for k in (rows[0].keys() if rows else [])}
    missing = [c for c in ("x", "y", "z") if c not in cols]
    if missing:
        raise StudyError(
            f"{where}: {path!r} has no column {checks.shown(missing[0])} (needs x, y, z in m)"
        )
    try:
        pts = np.array([[float(v) for v in cols[c]] for c in ("x", "y", "z")]).T
    except (TypeError, ValueError) as exc:
        raise StudyError(f"{where}: {path!r} has a value that is not a number ({exc})") from None
    if pts.size == 0 or not np.all(np.isfinite(pts)):
        raise StudyError(f"{where}: {path!r} has no rows or a non-finite value")
    return pts


def positions(d: Raw, base_dir: str, where: str = "sweep.positions") -> PositionSweep:
    """Parse ``sweep.positions`` (see the module docstring)."""
    checks.mapping(d, where)
    kinds = [k for k in ("plane", "box", "list", "file") if k in d]
    checks.no_unknown(d, ("plane", "box", "list", "file"), where)
    if len(kinds) != 1:
        raise StudyError(
            f"{where} needs exactly one of plane, box, list, file; got {kinds or 'none'}"
        )
    kind = kinds[0]
    if kind == "plane":
        return _plane(d["plane"], f"{where}.plane")
    if kind == "box":
        return _box(d["box"], f"{where}.box")
    if kind == "list":
        return _no_grid(_point_list(d["list"], f"{where}.list"), "list")
    if not isinstance(d["file"], str):
        raise StudyError(f"{where}.file must be a path, got {d['file']!r}")
    path = d["file"] if os.path.isabs(d["file"]) else os.path.join(base_dir, d["file"])
    return _no_grid(_read_points_file(path, f"{where}.file"), "file")


def orientations(v: Raw, where: str = "sweep.orientations") -> np.ndarray:
    """Quaternions (N x 4, x y z w) from quaternion or ``{rpy: [...]}`` items."""
    out = []
    for i, item in enumerate(checks.nonempty_list(v, where)):
        w = f"{where}[{i}]"
        if isinstance(item, dict):
            checks.no_unknown(item, ("rpy",), w)
            if "rpy" not in item:
                raise StudyError(f"{w} needs rpy: [roll, pitch, yaw] (rad)")
            from scipy.spatial.transform import Rotation

            rpy = checks.vector(item["rpy"], 3, f"{w}.rpy")
            out.append(Rotation.from_euler("xyz", rpy).as_quat())
            continue
        q = checks.vector(item, 4, w)
        if not rules.is_unit_norm(rules.quaternion_norm(q)):
            raise StudyError(f"{w} {q.tolist()} is not a unit quaternion [qx, qy, qz, qw]")
        out.append(q)
    return np.array(out)


def wrenches(d: Raw, where: str = "sweep.wrenches") -> np.ndarray:
    """Wrenches (N x 6, N and N m, study frame)."""
    checks.mapping(d, where)
    checks.no_unknown(d, ("directions", "magnitudes", "moment", "list"), where)
    if "list" in d:
        if len(d) != 1:
            raise StudyError(f"{where}: list cannot be combined with directions / magnitudes")
        items = checks.nonempty_list(d["list"], f"{where}.list")
        return np.array([checks.vector(w, 6, f"{where}.list[{i}]") for i, w in enumerate(items)])
    if "directions" not in d or "magnitudes" not in d:
        raise StudyError(f"{where} needs directions and magnitudes (or list)")
    moment = checks.vector(d.get("moment", [0, 0, 0]), 3, f"{where}.moment")
    dirs = checks.nonempty_list(d["directions"], f"{where}.directions")
    mags = checks.nonempty_list(d["magnitudes"], f"{where}.magnitudes")
    checks.at_most(len(dirs) * len(mags), f"{where} (directions x magnitudes)")
    out = []
    for i, dv in enumerate(checks.nonempty_list(d["directions"], f"{where}.directions")):
        dv = checks.vector(dv, 3, f"{where}.directions[{i}]")
        norm = float(np.linalg.norm(dv))
        if norm < 1e-12:
            raise StudyError(f"{where}.directions[{i}] is the zero vector")
        for j, m in enumerate(checks.nonempty_list(d["magnitudes"], f"{where}.magnitudes")):
            m = checks.number(m, f"{where}.magnitudes[{j}]")
            out.append(np.concatenate([m * dv / norm, moment]))
    return np.array(out)


def _placement_item(item: Raw, i: int, where: str, upright: bool) -> Placement:
    w = f"{where}[{i}]"
    checks.mapping(item, w)
    checks.no_unknown(item, ("name", "xyz", "rpy", "quaternion"), w)
    name = item.get("name", f"p{i}")
    if not isinstance(name, str) or not name:
        raise StudyError(f"{w}.name must be a non-empty string, got {checks.shown(name)}")
    xyz = checks.vector(item.get("xyz", [0, 0, 0]), 3, f"{w}.xyz")
    rpy = checks.vector(item["rpy"], 3, f"{w}.rpy") if "rpy" in item else None
    quat = (
        checks.vector(item["quaternion"], 4, f"{w}.quaternion") if "quaternion" in item else None
    )
    rot = rotation_from(rpy, quat, w)
    if upright:
        check_upright(rot, w)
    return Placement(name, xyz, rot)


def _placement_line(d: Raw, where: str, upright: bool) -> List[Placement]:
    checks.mapping(d, where)
    checks.no_unknown(d, ("from", "to", "n", "rpy", "name"), where)
    for key in ("from", "to", "n"):
        if key not in d:
            raise StudyError(f"{where}.{key} is missing")
    a, b = checks.vector(d["from"], 3, f"{where}.from"), checks.vector(d["to"], 3, f"{where}.to")
    n = checks.at_most(checks.count(d["n"], f"{where}.n"), f"{where}.n")
    prefix = d.get("name", "p")
    rpy = d.get("rpy", [0, 0, 0])
    out = []
    for k, s in enumerate(np.linspace(0.0, 1.0, n) if n > 1 else [0.0]):
        xyz = a + s * (b - a)
        item = {"name": f"{prefix}{k}", "xyz": [float(c) for c in xyz], "rpy": rpy}
        out.append(_placement_item(item, k, where, upright))
    return out


def placements(v: Raw, upright: bool, where: str = "sweep.placements") -> List[Placement]:
    """Base placements (pose of the robot's base in the study frame), unique names."""
    if isinstance(v, dict) and "line" in v:
        checks.no_unknown(v, ("line",), where)
        out = _placement_line(v["line"], f"{where}.line", upright)
    else:
        items = checks.nonempty_list(v, where)
        out = [_placement_item(it, i, where, upright) for i, it in enumerate(items)]
    names = [p.name for p in out]
    dup = [n for n in names if names.count(n) > 1]
    if dup:
        raise StudyError(f"{where}: placement name {checks.shown(dup[0])} is used twice")
    return out


def masks(v: Raw, where: str = "sweep.fixed_axes") -> np.ndarray:
    """fixed_axes masks (N x 6 of 0/1)."""
    out = []
    for i, m in enumerate(checks.nonempty_list(v, where)):
        if not isinstance(m, (list, tuple)) or len(m) != 6 or any(x not in (0, 1) for x in m):
            raise StudyError(
                f"{where}[{i}] is {checks.shown(m)}: must be 6 values 0/1 (x y z rx ry rz)"
            )
        out.append([int(x) for x in m])
    return np.array(out, dtype=np.int8)


def objectives(v: Raw, where: str = "sweep.objectives") -> List[str]:
    """The objective names of a sweep, each one registered (``options.objective_names``, the
    rule of the task option: read at call time, so an objective registered after import is
    accepted); StudyError otherwise."""
    from ..options import objective_names

    allowed = objective_names()
    out = checks.nonempty_list(v, where)
    for i, o in enumerate(out):
        if o not in allowed:
            raise StudyError(f"{where}[{i}] is {checks.shown(o)}: must be one of {list(allowed)}")
    return out
