"""The worked example with the collision constraints: scripts/seed_example.py.

The example itself (docs/seed-example.md) is solved without collision checking, as the method
does; this module adds, for the same start and the same three masks (gravity off and on), the
solve with the collision constraints on, an independent check of the answers (coal called
directly on every self pair, ``bench.collision_bench.check_distance``), a dense IK sample of the
fully held pose (the largest clearance any configuration of it has), and the pictures: the
model's collision primitives drawn in the base frame, with the closest pair in red.

Margins (m): the default ``collision_margin`` 0.01 and ``MARGIN`` = 0 (no overlap; used for the
collision-free answers of the pictures, because no configuration of the fully held pose keeps
0.01 m: see ``dense_clearance``).
"""

import dataclasses
import time

import numpy as np
import pinocchio as pin

from bench import collision_bench
from bench.collision_bench import check_distance
from loadopt_ros import search

MARGIN = 0.0  # m: the collision-free answers of the pictures (d >= 0: no overlap)
DEFAULT_MARGIN = 0.01  # m: LoadTask's default collision_margin, reported beside
DENSE_SEEDS = 3000  # IK seeds of the dense sample of the fully held pose (dense_clearance)
DENSE_SEED = 7
BODY = "yumi_body"


def solve_cases(build_model, make_task, cases, q0, margin=MARGIN, reference=False):
    """{gravity: {case key: (SolveResult, s, checked (distance m, pair)[, reference
    SolveResult])}} with collision on; ``reference``: also ``solve(..., reference=True)``."""
    out = {}
    for gravity in (False, True):
        model = build_model(gravity)
        out[gravity] = {}
        for key, mask, *_ in cases:
            task = dataclasses.replace(
                make_task(model, q0, mask), collision=True, collision_margin=margin
            )
            t0 = time.perf_counter()
            res = search.solve(model, task)
            dt = time.perf_counter() - t0
            checked = check_distance(model, res.q) if res.q is not None else (np.nan, None)
            out[gravity][key] = (res, dt, checked)
            if reference:
                out[gravity][key] += (search.solve(model, task, reference=True),)
    return out


def dense_clearance(model, task):
    """(number of IK solutions, the largest smallest-distance among them (m), its pair, the
    fraction with d >= 0) of the pose of ``task``: ``bench.collision_bench.dense_clearance``
    with ``DENSE_SEEDS`` seeds (coal directly on every pair): how much clearance the pose's
    self-motion offers at best."""
    r = collision_bench.dense_clearance(model, task, DENSE_SEEDS, DENSE_SEED)
    return r["solutions"], r["best"], tuple(r["pair"]), r["free"]


def run(model0, q0, runs, build_model, make_task, cases, img_dir, figure_case, quick):
    """The collision part of scripts/seed_example.py's run: the solves, the checks and the
    picture ``6_collision.png`` (``figure_case`` of the script). Returns the context keys of
    ``markdown`` and "image" (its path relative to the document and caption)."""
    rf = runs[False]
    coll = solve_cases(build_model, make_task, cases, q0, reference=not quick)
    coll_default = solve_cases(build_model, make_task, cases[:1], q0, DEFAULT_MARGIN)
    dense = dense_clearance(model0, make_task(model0, q0, cases[0][1]))
    off_check = {key: check_distance(model0, rf[key][0].q) for key, *_ in cases}
    start = check_distance(model0, q0)
    free, best_off = coll[False]["fixed"], rf["fixed"][0]
    name = "6_collision.png"
    figure_case(
        img_dir / name,
        model0,
        [
            (
                q0,
                f"start: {start[1][0][5:]} / {start[1][1][5:]} {1000 * start[0]:.1f} mm",
                start[1],
            ),
            (
                best_off.q,
                f"best without collision: {best_off.cost:.4f} N m, "
                f"{1000 * off_check['fixed'][0]:.1f} mm",
                off_check["fixed"][1],
            ),
            (
                free[0].q,
                f"collision-free best: {free[0].cost:.4f} N m, {1000 * free[2][0]:.1f} mm",
                free[2][1],
            ),
        ],
        "Psi = I, gravity off, collision primitives drawn (red: the closest pair, distance "
        "by coal)",
    )
    caption = (
        "Psi = I, gravity off: the start, the best configuration without collision checking and "
        "the collision-free best (margin 0), with the collision primitives (red: the closest pair)"
    )
    return {
        "coll": coll,
        "coll_default": coll_default,
        "dense": dense,
        "off_check": off_check,
        "start_check": start,
        "image": (f"img/seed-example/{name}", caption),
    }


# ------------------------------------------------------------------ drawing


def _placements(model, q):
    """[(GeometryObject, link, placement in the base frame)] of the collision model at q."""
    cm = model.collision_model()
    m, d = model.pin_model, model.pin_model.createData()
    pin.forwardKinematics(m, d, model.to_pinocchio(q))
    inv = model.oMb.inverse()
    return [
        (o, link, inv * d.oMi[o.parentJoint] * o.placement)
        for o, link in zip(cm.geom.geometryObjects, cm.links)
    ]


def _box_faces(M, half):
    s = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    corners = (M.rotation @ (s * half).T).T + M.translation
    idx = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [[corners[i] for i in f] for f in idx]


def _surface(ax, M, kind, radius, half_length, color, alpha):
    """A sphere or a cylinder (axis along the placement's z) as a coarse translucent mesh."""
    u = np.linspace(0, 2 * np.pi, 14)
    if kind == "sphere":
        v = np.linspace(0, np.pi, 8)
        P = radius * np.stack(
            (
                np.outer(np.cos(u), np.sin(v)),
                np.outer(np.sin(u), np.sin(v)),
                np.outer(u * 0 + 1, np.cos(v)),
            )
        )
    else:
        z = np.array([-half_length, half_length])
        P = np.stack(
            (
                radius * np.outer(np.cos(u), [1, 1]),
                radius * np.outer(np.sin(u), [1, 1]),
                np.outer(u * 0 + 1, z),
            )
        )
    W = np.einsum("ab,bij->aij", M.rotation, P) + M.translation[:, None, None]
    ax.plot_surface(W[0], W[1], W[2], color=color, alpha=alpha, linewidth=0, shade=False)


def draw_geometry(ax, model, q, highlight=(), links=None):
    """The collision primitives of ``model`` at q (base frame, m): the body column grey, the arm's
    links light blue, the links named in ``highlight`` red. ``links``: only those (None: all)."""
    import coal
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    for o, link, M in _placements(model, q):
        if links is not None and link not in links:
            continue
        if link in highlight:
            color, alpha = "tab:red", 0.45
        elif link == BODY:
            color, alpha = "0.55", 0.18
        else:
            color, alpha = "tab:blue", 0.12
        g = o.geometry
        if isinstance(g, coal.Box):
            faces = _box_faces(M, np.asarray(g.halfSide))
            ax.add_collection3d(
                Poly3DCollection(faces, facecolor=color, edgecolor=color, alpha=alpha, lw=0.4)
            )
        elif isinstance(g, coal.Sphere):
            _surface(ax, M, "sphere", g.radius, 0.0, color, alpha)
        elif isinstance(g, (coal.Cylinder, coal.Capsule)):
            _surface(ax, M, "cylinder", g.radius, g.halfLength, color, alpha)
            if isinstance(g, coal.Capsule):
                for s in (-1, 1):
                    end = M * pin.SE3(np.eye(3), np.array([0, 0, s * g.halfLength]))
                    _surface(ax, end, "sphere", g.radius, 0.0, color, alpha)
        else:  # a mesh's convex hull: its local AABB as a box
            g.computeLocalAABB()
            box = pin.SE3(M.rotation, M.act(np.asarray(g.aabb_center)))
            half = 0.5 * (np.asarray(g.aabb_local.max_) - np.asarray(g.aabb_local.min_))
            ax.add_collection3d(
                Poly3DCollection(_box_faces(box, half), facecolor=color, alpha=alpha, lw=0.4)
            )


def draw_body(ax, model, q):
    """The body column only (the stick figures of docs/seed-example.md)."""
    draw_geometry(ax, model, q, links={BODY})


# ------------------------------------------------------------------ the document


def _pair(pair):
    return f"{pair[0]} / {pair[1]}" if pair else "-"


def markdown(ctx, cases) -> list:
    """The lines of the section "With the collision constraints" of docs/seed-example.md."""
    runs, coll, dflt = ctx["runs"], ctx["coll"], ctx["coll_default"]
    n_ik, best_d, best_pair, free_frac = ctx["dense"]
    st, off = ctx["start_check"], ctx["off_check"]
    r_off = runs[False]["fixed"][0]
    L = ["## With the collision constraints", ""]
    L.append(
        "The example above is solved without collision checking, as the method's is. The same "
        "start and masks with the collision constraints on (`collision: true`; the model's "
        "collision primitives and disabled pairs, docs/collision.md), every distance below "
        "checked by coal called directly on every pair (`bench.collision_bench.check_distance`), "
        "not by the solver's own flag:"
    )
    L.append("")
    L.append(
        f"- The start itself collides: {_pair(st[1])}, {1000 * st[0]:.1f} mm (it was chosen by "
        "kinematics only, see above)."
    )
    L.append(
        f"- The best configuration of Psi = I, gravity off ({r_off.cost:.4f} N m) collides: "
        f"{_pair(off['fixed'][1])}, {1000 * off['fixed'][0]:.1f} mm."
    )
    for gravity in (False, True):
        r = dflt[gravity]["fixed"][0]
        L.append(
            f"- With the default `collision_margin` {DEFAULT_MARGIN:g} m, Psi = I, gravity "
            f"{'on' if gravity else 'off'}: status {r.status.name}"
            + (f" ({r.message})" if r.q is None else f", cost {r.cost:.4f} N m")
            + "."
        )
    L.append(
        f"- Independent check of that: {n_ik} IK solutions of the fully held pose from "
        f"{DENSE_SEEDS} random seeds (fixed RNG), each judged by coal directly: the largest "
        f"clearance among them is {1000 * best_d:.1f} mm ({_pair(best_pair)}), and "
        f"{100 * free_frac:.0f} % of them are free of overlap (d >= 0). No configuration of this "
        f"pose keeps {1000 * DEFAULT_MARGIN:.0f} mm, so the collision-free answers below use "
        f"`collision_margin: {MARGIN:g}` (no overlap)."
    )
    L.append("")
    has_ref = len(next(iter(coll[False].values()))) > 3
    L.append(
        "| case | gravity | best without collision (N m) | its closest pair, mm | "
        "collision-free best (N m) | status | its closest pair, mm | cost increase | time (s) |"
        + (" reference mode, collision on (N m) |" if has_ref else "")
    )
    L.append("|---|---|---|---|---|---|---|---|---|" + ("---|" if has_ref else ""))
    worst = np.inf
    for key, mask, label, *_ in cases:
        for gravity in (False, True):
            r0 = runs[gravity][key][0]
            d0 = check_distance_of(ctx, gravity, key)
            r, dt, (d, pair), *rr = coll[gravity][key]
            worst = min(worst, d)
            inc = 100 * (r.cost - r0.cost) / abs(r0.cost) if abs(r0.cost) > 1e-9 else np.nan
            inc_txt = f"{inc:+.1f} %" if np.isfinite(inc) else f"{r.cost - r0.cost:+.1e} N m"
            L.append(
                f"| {label} | {'on' if gravity else 'off'} | {r0.cost:.4f} | "
                f"{_pair(d0[1])}, {1000 * d0[0]:.1f} | {r.cost:.4f} | {r.status.name} | "
                f"{_pair(pair)}, {1000 * d:.1f} | {inc_txt} | {dt:.2f} |"
                + (f" {rr[0].cost:.4f} |" if rr else "")
            )
    L.append("")
    if not has_ref:
        L.append(
            "The reference-mode check of these answers runs in the full mode (`make example`)."
        )
        L.append("")
    L.append(
        f"Smallest distance of the collision-free answers by coal: {worst:.2e} m (the "
        "solver accepts d >= margin - 1e-5 m). The start collides, so each of these solves "
        "started from the nearest collision-free IK solution and its message says so "
        '("the start itself collides: ..."); "never worse than the start" refers to that '
        "substitute. The picture `6_collision.png` below shows the start, the best "
        "configuration without collision checking and the collision-free best of Psi = I, "
        "gravity off, with every collision primitive."
    )
    return L


def check_distance_of(ctx, gravity, key):
    """(distance m, pair) by coal of the collision-off answer of a case (the gravity-off ones
    are in ctx["off_check"]; the gravity-on ones are computed here)."""
    if not gravity:
        return ctx["off_check"][key]
    return check_distance(ctx["model0"], ctx["runs"][True][key][0].q)
