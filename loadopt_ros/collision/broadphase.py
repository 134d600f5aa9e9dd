"""Broad phase of the distance constraints: conservative sphere lower bounds of every pair's
signed distance (m). ``SphereBounds``.

Each geometry g has a bounding sphere: centre c_g (in its joint's frame) and radius r_g, the
smaller of two spheres that hold it (``enclosing_sphere``): coal's (the local AABB's centre and
``aabb_radius``, the radius of the sphere about that centre that holds the local AABB) and the
shape's own: a sphere itself, a cylinder's sqrt(r^2 + h^2 / 4) and a capsule's r + h / 2 about
the shape's centre, a convex hull's about a centre from the Badoiu-Clarkson iteration over its
vertices with the largest vertex distance from it as radius (the hull of the vertices is the
geometry coal measures, so a sphere that holds every vertex holds it), each plus the shape's
swept-sphere radius and ``SPHERE_PAD``. The bound of a pair (a, b) is
|c_a - c_b| - r_a - r_b <= d (m). For a half-space {x : n . x <= h} (coal's ``Halfspace``, n
unit, an obstacle plane) against a bounded geometry b it is n . c_b - h - r_b <= d, the signed
distance of b's sphere from the plane (both in world axes). A pair of two half-spaces has the
bound -inf (always computed exactly).
``PairSet`` computes the exact distance only for the pairs whose bound is below margin + CUTOFF;
``test/test_collision_broadphase.py`` checks on random configurations that no pair closer than
that is left out (against coal called on every pair).
"""

import math
from typing import Any, List, Optional, Tuple

import numpy as np

from ..arrays import ArrayLike, Vector

SPHERE_PAD = 1e-9  # m added to a computed radius: the rounding of its distances, with room
CENTRE_ITERATIONS = 200  # Badoiu-Clarkson steps for a convex hull's centre (any centre is safe)


def _hull_vertices(g: Any) -> Optional[Vector]:
    """The vertices of a coal convex hull (k x 3, its frame; m), None for another shape."""
    if not hasattr(g, "points") or not hasattr(g, "num_points"):
        return None
    P = g.points()
    return np.array([np.asarray(P[i], dtype=float) for i in range(int(g.num_points))])


def _vertex_sphere(V: Vector) -> Tuple[Vector, float]:
    """(centre, radius) of a sphere that holds the points V (k x 3, m): the centre after
    ``CENTRE_ITERATIONS`` Badoiu-Clarkson steps (each moves it 1 / (i + 2) of the way to the
    farthest point: towards the smallest enclosing sphere), the radius the largest distance of
    a point from that centre. Elementwise operations only (no reductions whose order a CPU's
    vector kernels could change), so the same sphere on every machine."""
    x, y, z = V[:, 0], V[:, 1], V[:, 2]
    c = np.array([0.5 * (x.min() + x.max()), 0.5 * (y.min() + y.max()), 0.5 * (z.min() + z.max())])
    for i in range(CENTRE_ITERATIONS):
        far = V[int(np.argmax((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2))]
        c = c + (far - c) / (i + 2)
    r2 = float(np.max((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2))
    return c, math.sqrt(r2)


def enclosing_sphere(g: Any) -> Tuple[Vector, float]:
    """Returns (centre in the geometry's frame, radius) (m) of a sphere that holds the coal
    geometry g: the smaller of coal's local AABB sphere and the shape's own (module
    docstring); radius inf for an unbounded shape (a half-space)."""
    g.computeLocalAABB()
    c0, r0 = np.asarray(g.aabb_center, dtype=float).copy(), float(g.aabb_radius)
    if not math.isfinite(r0):
        return c0, r0
    kind = type(g).__name__
    swept = float(getattr(g, "swept_sphere_radius", 0.0) or 0.0)
    c, r = np.zeros(3), math.inf
    if kind == "Sphere":
        r = float(g.radius)
    elif kind == "Cylinder":
        r = math.hypot(float(g.radius), float(g.halfLength))
    elif kind == "Capsule":
        r = float(g.radius) + float(g.halfLength)
    else:
        V = _hull_vertices(g)
        if V is not None and len(V):
            c, r = _vertex_sphere(V)
    r += swept + SPHERE_PAD
    return (c, r) if r < r0 else (c0, r0)


class SphereBounds:
    """Sphere lower bounds of the pairs (I[k], J[k]) of a pinocchio GeometryModel (m). The
    arrays are read-only after construction: one instance serves every PairSet of the pairs."""

    def __init__(self, geom: Any, I: ArrayLike, J: ArrayLike) -> None:
        objs = geom.geometryObjects
        c, r = np.zeros((len(objs), 3)), np.zeros(len(objs))
        for g, o in enumerate(objs):
            centre, r[g] = enclosing_sphere(o.geometry)
            if np.isfinite(r[g]):  # a half-space is unbounded: always a candidate
                c[g] = o.placement.act(centre)
        self.centres, self.radii = c, r  # in the joints' frames (m)
        self._c1 = np.hstack((c, np.ones((len(objs), 1))))[:, :, None]  # homogeneous, g x 4 x 1
        self._joint = np.array([o.parentJoint for o in objs], dtype=int)
        self._I, self._J = np.asarray(I, dtype=int), np.asarray(J, dtype=int)
        self._rr = r[self._I] + r[self._J]
        self._planes(objs, r)

    def _planes(self, objs: Any, r: Vector) -> None:
        """The pairs of a half-space with a bounded geometry: their indices, the plane (normal,
        offset in its joint's frame) and the other geometry."""
        k: List[int] = []
        plane: List[int] = []
        other: List[int] = []
        n: List[Vector] = []
        h: List[float] = []
        for p, (i, j) in enumerate(zip(self._I.tolist(), self._J.tolist())):
            for a, b in ((i, j), (j, i)):
                g = objs[a].geometry
                if not np.isfinite(r[a]) and np.isfinite(r[b]) and hasattr(g, "n"):
                    M = objs[a].placement
                    nj = M.rotation @ np.asarray(g.n)
                    k.append(p)
                    plane.append(a)
                    other.append(b)
                    n.append(nj)
                    h.append(float(g.d) + float(nj @ M.translation))
                    break
        self._pk = np.array(k, dtype=int)
        self._pplane, self._pother = np.array(plane, dtype=int), np.array(other, dtype=int)
        self._pn, self._ph = np.array(n).reshape(-1, 3), np.array(h)
        self._rother = r[self._pother]

    def __call__(self, data: Any, native: Any = None, placements: Any = None) -> Vector:
        """Returns the bound of every pair (m) at the joint placements of ``data`` (pinocchio Data
        after forwardKinematics). ``oMi.tolist()``: iterating pinocchio's vector wrapper directly
        costs ~6 us more for 8 joints. ``native``: ``loadopt_ros._native.sphere_bounds`` (the
        same formula in C++, one call instead of ~15 array operations; the same bounds within a
        few ulps), None for numpy. ``placements``: ``loadopt_ros._native.joint_homogeneous``
        (the same matrices read in C++, one call instead of one per joint), None for Python."""
        if placements is not None:
            Hj = placements(data)
        else:
            Hj = np.array([M.homogeneous for M in data.oMi.tolist()])
        if native is not None:
            return native(
                Hj, self._joint, self.centres, self._I, self._J, self._rr, self._pk,
                self._pplane, self._pother, self._pn, self._ph, self._rother,
            )  # fmt: skip
        H = Hj[self._joint]
        centres = np.matmul(H, self._c1)[:, :3, 0]
        diff = centres[self._I] - centres[self._J]
        bound = np.sqrt(np.einsum("ij,ij->i", diff, diff)) - self._rr  # -inf with a half-space
        if len(self._pk):
            Hp = H[self._pplane]  # the planes' joint placements
            n = np.einsum("gab,gb->ga", Hp[:, :3, :3], self._pn)  # world normals
            h = self._ph + np.einsum("ga,ga->g", n, Hp[:, :3, 3])
            c = centres[self._pother]
            bound[self._pk] = np.einsum("ga,ga->g", n, c) - h - self._rother
        return bound


class MotionBounds:
    """How far a pair's signed distance can move with the joints (m): |d(q) - d(q')| <=
    sum_j L[k, j] |q_j - q'_j| for pair k (``L``: pairs x nv, m per rad | m per m), for a pair
    apart at q (d > 0).

    A joint that supports both geometries moves them together (L = 0). Another joint j moves
    every point of the geometry g it supports by at most R |dq_j| (revolute; R bounds the
    distance of g's points from the joint's origin, on its axis: the lengths of the joint
    placements from j to g's joint, each prismatic joint on the way at its largest extension, plus
    |c_g| + r_g of the bounding sphere) or |dq_j| (prismatic), whatever the other joints do; a
    signed distance of two bodies apart moves by at most the largest motion of their points. A
    pair with an unbounded geometry on a moving body, or a model with other joint types (more
    than one velocity), gets no bound (``usable`` false)."""

    def __init__(
        self, model: Any, joint: Any, centres: Any, radii: Any, I: ArrayLike, J: ArrayLike
    ) -> None:
        self.L, self.usable = _pair_levers(model, joint, centres, radii, I, J)
        self.usable_f = self.usable.astype(float)  # for the compiled keep_far

    def lower(self, q: Vector, Qref: Any, dref: Vector, rows: Optional[Any] = None) -> Vector:
        """Returns dref - L |q - Qref| per pair (m): a lower bound of each pair's distance at q
        from its distance dref at Qref (pairs x nv; -inf where dref is -inf); with ``rows``
        (pair indices) for those pairs only, in that order (the same figures)."""
        if rows is None:
            return dref - np.einsum("kj,kj->k", self.L, np.abs(q - Qref))
        return dref[rows] - np.einsum("kj,kj->k", self.L[rows], np.abs(q - Qref[rows]))


def _joint_kind(jm: Any) -> str:
    """'R' (revolute, one velocity), 'P' (prismatic) or '' (another joint type)."""
    name = jm.shortname()
    if jm.nv != 1 or not name.startswith("JointModel"):
        return ""
    kind = name[len("JointModel") :][:1]
    return kind if kind in ("R", "P") else ""


def _geometry_levers(model: Any, joint: Any, centres: Any, radii: Any) -> Any:
    """L per geometry (g x nv, see ``MotionBounds``; inf where no bound holds)."""
    nv = model.nv
    kinds = [""] + [_joint_kind(model.joints[j]) for j in range(1, model.njoints)]
    seg = np.zeros(model.njoints)
    for k in range(1, model.njoints):
        seg[k] = np.linalg.norm(model.jointPlacements[k].translation)
        if kinds[k] == "P":
            iq = model.joints[k].idx_q
            seg[k] += max(abs(model.lowerPositionLimit[iq]), abs(model.upperPositionLimit[iq]))
    out = np.zeros((len(joint), nv))
    for g, pj in enumerate(np.asarray(joint).tolist()):
        chain = [j for j in model.supports[pj] if j > 0]
        for a, j in enumerate(chain):
            reach = seg[chain[a + 1 :]].sum() + np.linalg.norm(centres[g]) + radii[g]
            lever = {"R": reach, "P": 1.0}.get(kinds[j], np.inf)
            out[g, model.joints[j].idx_v] = lever if np.isfinite(lever) else np.inf
    return out


def _pair_levers(
    model: Any, joint: Any, centres: Any, radii: Any, I: ArrayLike, J: ArrayLike
) -> Any:
    """(L: pairs x nv, usable: pairs) of ``MotionBounds``."""
    Lg = _geometry_levers(model, joint, centres, radii)
    I, J = np.asarray(I, dtype=int), np.asarray(J, dtype=int)
    La, Lb = Lg[I], Lg[J]
    common = (La > 0) & (Lb > 0)  # a joint that supports both
    L = np.where(common, 0.0, La + Lb)
    usable = np.all(np.isfinite(L), axis=1)
    return np.where(usable[:, None], L, 0.0), usable
