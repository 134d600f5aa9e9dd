"""study/plot.py: one colour scale per quantity across every map of a study (placements compare
by colour), utilisation as a fraction of the effort limit like every other front end."""

import numpy as np
import pytest

from loadopt_ros.study import plot


def study_rows(placements=("near", "far"), objectives=("max", "force")):
    """A synthetic study output (the columns plot.py reads): a 3 x 2 grid per placement and
    objective; the far placement carries twice the load."""
    d = {k: [] for k in plot.PANEL_KEYS}
    for k in ("tool", "placement", "grid_i", "grid_j", "u", "v", "x", "y", "status"):
        d[k] = []
    d["max_utilization"], d["force_scale"] = [], []
    for pl_k, pl in enumerate(placements):
        for obj in objectives:
            for i in range(3):
                for j in range(2):
                    row = dict(
                        tool="t",
                        placement=pl,
                        objective=obj,
                        fixed_axes="111111",
                        fx=0.0,
                        fy=0.0,
                        fz=-20.0,
                        mx=0.0,
                        my=0.0,
                        mz=0.0,
                        qx=0.0,
                        qy=0.0,
                        qz=0.0,
                        qw=1.0,
                        layer="",
                        grid_i=i,
                        grid_j=j,
                        u=0.1 * i,
                        v=0.1 * j,
                        x=0.1 * i,
                        y=0.1 * j,
                        status="SUCCESS",
                        max_utilization=(0.1 + 0.1 * i + 0.05 * j) * (1 + pl_k),
                        force_scale=(3.0 - i) / (1 + pl_k),
                    )
                    for k, v in row.items():
                        d[k].append(v)
    return d


def test_colour_scales_span_every_placement():
    d = study_rows()
    scales = plot.colour_scales(d)
    util = [u for u, o in zip(d["max_utilization"], d["objective"]) if o != "force"]
    assert scales[plot.UTILISATION_LABEL] == pytest.approx((min(util), max(util)))
    force = [20.0 * s for s, o in zip(d["force_scale"], d["objective"]) if o == "force"]
    assert scales["force capability s|F| (N)"] == pytest.approx((min(force), max(force)))
    assert scales[plot.UTILISATION_LABEL][1] == pytest.approx(0.7)  # a fraction, not a percentage


def test_every_map_of_a_quantity_has_the_same_colour_range(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    d = study_rows()
    scales = plot.colour_scales(d)
    seen = {}
    close = plt.close

    def keep(fig):
        for ax in fig.axes:
            if ax.collections and ax.get_title():
                seen.setdefault(fig.texts[0].get_text().split("\n")[0], []).append(
                    ax.collections[0].get_clim()
                )
        close(fig)

    monkeypatch.setattr(plt, "close", keep)
    for pl in ("near", "far"):
        idx = plot._rows_of(d, "t", pl)
        plot._map_figure(d, idx, f"t at {pl}", 1.0, str(tmp_path / f"{pl}.png"), scales)
    assert set(seen) == {"t at near", "t at far"}
    for title, clims in seen.items():
        # panel 1: max (utilisation), panel 2: force, the same ranges on both placements
        assert clims[0] == pytest.approx(scales[plot.UTILISATION_LABEL]), title
        assert clims[1] == pytest.approx(scales["force capability s|F| (N)"]), title
    assert (tmp_path / "near.png").stat().st_size > 0


def test_a_constant_quantity_keeps_one_colour():
    assert plot._clim(np.array([0.5, 0.5, np.nan])) == pytest.approx((0.4975, 0.5025))
    assert plot._clim(np.array([np.nan])) is None
