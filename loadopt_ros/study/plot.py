"""Pictures of a study output: heatmaps over the swept plane and a bar chart of placements.

``plot_study(OUT.parquet, DIR)`` writes PNG files:

- ``map_<tool>_<placement>.png``: one panel per combination of the other sweeps (objective,
  mask, wrench, orientation, box layer). Colour: for objective ``force`` the force capability
  s |F| (N, the largest push along the wrench direction within every effort limit); otherwise the
  maximum joint utilisation max_i |tau_i| / tau_max_i (a fraction of the effort limit, 1 = at the
  limit, as everywhere in loadopt_ros). **One colour scale per quantity** across every map of the
  file (all tools and placements; ``colour_scales``), so placements compare by colour. Grey: no
  configuration (unreachable or error). The feasible region (status SUCCESS and utilisation <=
  ``limit``) is outlined in black.
  Positions on a plane or box are drawn over the grid axes (u, v in m); a list of points as
  coloured dots over x, y (m).
- ``placements.png``: per tool, the share of feasible tasks (%) and the median utilisation of
  the feasible ones (a fraction), one bar per placement.
"""

import os
import re
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..exceptions import LoadoptError

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.cm import ScalarMappable

Columns = Dict[str, List[Any]]  # the output's columns by name (table.py; pyarrow to_pydict)
Segment = List[Tuple[float, float]]  # a line segment's two (u, v) ends (m)


class PlotError(LoadoptError):
    """The file is not a study output (or has nothing to draw); the message names it."""


PANEL_KEYS = (
    "objective",
    "fixed_axes",
    "fx",
    "fy",
    "fz",
    "mx",
    "my",
    "mz",
    "qx",
    "qy",
    "qz",
    "qw",
    "layer",
)
MAX_PANELS = 12
UTILISATION_LABEL = "max joint utilisation (fraction of the effort limit)"


def _read(path: str) -> Columns:
    import pyarrow.parquet as pq
    from .table import read_metadata

    if not os.path.isfile(path):
        raise PlotError(f"{path} does not exist")
    try:
        table = pq.read_table(path)
    except Exception as exc:  # noqa: BLE001  (pyarrow raises several kinds for a bad file)
        raise PlotError(f"{path} is not a Parquet file: {exc}") from None
    if not read_metadata(table) or table.num_rows == 0:
        raise PlotError(f"{path} is not the output of `loadopt study` (or has no rows)")
    return table.to_pydict()


def _rows_of(d: Columns, tool: str, placement: str) -> List[int]:
    return [
        i
        for i, (t, p) in enumerate(zip(d["tool"], d["placement"]))
        if t == tool and p == placement
    ]


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def _metric(d: Columns, idx: Sequence[int]) -> Tuple[np.ndarray, str]:
    """(values, label) of the rows ``idx``: force capability (N) or max utilisation (fraction)."""
    if d["objective"][idx[0]] == "force":
        fnorm = np.array([np.linalg.norm([d[k][i] for k in ("fx", "fy", "fz")]) for i in idx])
        return np.array([d["force_scale"][i] for i in idx]) * fnorm, "force capability s|F| (N)"
    values = np.array([d["max_utilization"][i] for i in idx], dtype=float)
    return values, UTILISATION_LABEL


def _feasible(d: Columns, idx: Sequence[int], limit: float) -> np.ndarray:
    return np.array(
        [d["status"][i] == "SUCCESS" and d["max_utilization"][i] <= limit for i in idx]
    )


def _panel_title(d: Columns, i: int) -> str:
    f = [d[k][i] for k in ("fx", "fy", "fz")]
    return (
        f"{d['objective'][i]}, axes {d['fixed_axes'][i]}, "
        f"F [{f[0]:.3g} {f[1]:.3g} {f[2]:.3g}] N"
        + (f", layer {d['layer'][i]}" if d["layer"][i] else "")
    )


def _cell_edges(uu: np.ndarray, vv: np.ndarray, ok: np.ndarray) -> List[Segment]:
    """Line segments around the feasible cells (each cell edge with an infeasible neighbour)."""
    hu = np.diff(uu).min() / 2 if uu.size > 1 else 0.5
    hv = np.diff(vv).min() / 2 if vv.size > 1 else 0.5
    nv, nu = ok.shape
    segs: List[Segment] = []
    for j in range(nv):
        for i in range(nu):
            if not ok[j, i]:
                continue
            u0, u1, v0, v1 = uu[i] - hu, uu[i] + hu, vv[j] - hv, vv[j] + hv
            if i == 0 or not ok[j, i - 1]:
                segs.append([(u0, v0), (u0, v1)])
            if i == nu - 1 or not ok[j, i + 1]:
                segs.append([(u1, v0), (u1, v1)])
            if j == 0 or not ok[j - 1, i]:
                segs.append([(u0, v0), (u1, v0)])
            if j == nv - 1 or not ok[j + 1, i]:
                segs.append([(u0, v1), (u1, v1)])
    return segs


def _draw_grid(
    ax: "Axes", d: Columns, idx: Sequence[int], values: np.ndarray, feasible: np.ndarray
) -> "ScalarMappable":
    from matplotlib.collections import LineCollection

    gi = np.array([d["grid_i"][i] for i in idx])
    gj = np.array([d["grid_j"][i] for i in idx])
    nu, nv = gi.max() + 1, gj.max() + 1
    z = np.full((nv, nu), np.nan)
    ok = np.zeros((nv, nu), dtype=bool)
    uu, vv = np.zeros(nu), np.zeros(nv)
    for k, i in enumerate(idx):
        z[gj[k], gi[k]] = values[k]
        ok[gj[k], gi[k]] = bool(feasible[k])
        uu[gi[k]], vv[gj[k]] = d["u"][i], d["v"][i]
    ax.set_facecolor("0.82")
    mesh = ax.pcolormesh(uu, vv, np.ma.masked_invalid(z), shading="nearest", cmap="viridis")
    ax.add_collection(LineCollection(_cell_edges(uu, vv, ok), colors="k", linewidths=1.8))
    ax.set_xlabel("u (m)")
    ax.set_ylabel("v (m)")
    return mesh


def _draw_points(
    ax: "Axes", d: Columns, idx: Sequence[int], values: np.ndarray, feasible: np.ndarray
) -> "ScalarMappable":
    x = np.array([d["x"][i] for i in idx])
    y = np.array([d["y"][i] for i in idx])
    ax.scatter(x[~np.isfinite(values)], y[~np.isfinite(values)], c="0.8", s=20)
    fin = np.isfinite(values)
    sc = ax.scatter(
        x[fin],
        y[fin],
        c=values[fin],
        cmap="viridis",
        s=70,
        linewidths=1.8,
        edgecolors=np.where(feasible[fin], "k", "none").tolist(),
    )
    ax.margins(0.15)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return sc


def _clim(values: np.ndarray) -> Optional[Tuple[float, float]]:
    """(lo, hi) of the finite ``values``, at least 1 % of the value (or 1e-3) wide, so that a
    constant quantity stays one colour instead of showing rounding noise; None if none is
    finite."""
    fin = values[np.isfinite(values)]
    if not fin.size:
        return None
    lo, hi = float(fin.min()), float(fin.max())
    span = max(0.01 * max(abs(lo), abs(hi)), 1e-3)
    if hi - lo < span:
        mid = 0.5 * (lo + hi)
        return mid - span / 2, mid + span / 2
    return lo, hi


def colour_scales(d: Columns) -> Dict[str, Tuple[float, float]]:
    """{quantity label: (lo, hi)}: one colour range per quantity (force capability, utilisation)
    over every row of the study, whatever its tool or placement."""
    groups: Dict[bool, List[int]] = {}
    for i, objective in enumerate(d["objective"]):
        groups.setdefault(objective == "force", []).append(i)
    scales: Dict[str, Tuple[float, float]] = {}
    for idx in groups.values():
        values, label = _metric(d, idx)
        clim = _clim(values)
        if clim is not None:
            scales[label] = clim
    return scales


def _panels(d: Columns, idx: Sequence[int]) -> List[List[int]]:
    groups: Dict[tuple, List[int]] = {}
    for i in idx:
        groups.setdefault(tuple(d[k][i] for k in PANEL_KEYS), []).append(i)
    return list(groups.values())[:MAX_PANELS]


def _map_figure(
    d: Columns,
    idx: Sequence[int],
    title: str,
    limit: float,
    path: str,
    scales: Dict[str, Tuple[float, float]],
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = _panels(d, idx)
    cols = min(3, len(panels))
    rows = (len(panels) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(max(6.4, 5.4 * cols), 4.8 * rows), squeeze=False)
    grid = d["grid_i"][idx[0]] >= 0
    for ax, p in zip(axes.ravel(), panels):
        values, label = _metric(d, p)
        feas = _feasible(d, p, limit)
        draw = _draw_grid if grid else _draw_points
        art = draw(ax, d, p, values, feas)
        if label in scales:
            art.set_clim(*scales[label])
        cbar = fig.colorbar(art, ax=ax, label=label)
        # a colorbar's default formatter is a ScalarFormatter (typed as the Formatter base)
        cbar.formatter.set_useOffset(False)  # type: ignore[attr-defined]
        ax.set_title(_panel_title(d, p[0]) + f"\nfeasible {feas.sum()}/{len(p)}", fontsize=9)
        ax.set_aspect("equal", adjustable="box" if grid else "datalim")
    for ax in axes.ravel()[len(panels) :]:
        ax.set_visible(False)
    what = "outline" if grid else "black ring"
    fig.suptitle(
        f"{title}\n({what}: SUCCESS and utilisation <= {limit:g}; grey: no configuration; "
        "one colour scale per quantity for every map of the study)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _bars(d: Columns, limit: float, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tools = list(dict.fromkeys(d["tool"]))
    places = list(dict.fromkeys(d["placement"]))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(max(8, 1.2 * len(places) * len(tools) + 4), 4.2))
    width = 0.8 / len(tools)
    x = np.arange(len(places))
    for k, tool in enumerate(tools):
        share: List[float] = []
        med: List[float] = []
        for pl in places:
            idx = _rows_of(d, tool, pl)
            feas = _feasible(d, idx, limit) if idx else np.zeros(0, bool)
            share.append(100.0 * feas.mean() if idx else 0.0)
            u = [d["max_utilization"][i] for i, f in zip(idx, feas) if f]
            med.append(float(np.median(u)) if u else np.nan)
        a1.bar(x + k * width, share, width, label=tool)
        a2.bar(x + k * width, med, width, label=tool)
    for ax, label in (
        (a1, f"feasible tasks (%, utilisation <= {limit:g})"),
        (a2, "median max utilisation of feasible tasks (fraction)"),
    ):
        ax.set_xticks(x + width * (len(tools) - 1) / 2, places, rotation=30, ha="right")
        ax.set_ylabel(label, fontsize=9)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_study(path: str, outdir: str, limit: float = 1.0) -> List[str]:
    """Write the PNG files of a study output into ``outdir``; their paths."""
    if not (limit > 0):
        raise PlotError(f"--limit is {limit}: must be > 0 (a utilisation, 1.0 = at the limit)")
    d = _read(path)
    os.makedirs(outdir, exist_ok=True)
    out = []
    keys = list(dict.fromkeys(zip(d["tool"], d["placement"])))
    scales = colour_scales(d)
    for tool, place in keys:
        idx = _rows_of(d, tool, place)
        p = os.path.join(outdir, f"map_{_safe(tool)}_{_safe(place)}.png")
        _map_figure(d, idx, f"{tool} at {place}", limit, p, scales)
        out.append(p)
    p = os.path.join(outdir, "placements.png")
    _bars(d, limit, p)
    out.append(p)
    return out
