"""Broad phase of the distance constraints: conservative sphere lower bounds of every pair's
signed distance (m). ``SphereBounds``.

Each geometry g has a bounding sphere: centre c_g (coal's local AABB centre, in its joint's
frame) and radius r_g (coal's ``aabb_radius``, the radius of the sphere about that centre that
holds the local AABB). The bound of a pair (a, b) is |c_a - c_b| - r_a - r_b <= d (m), -inf
when a geometry is unbounded (a half-space). ``PairSet`` computes the exact distance only for
the pairs whose bound is below margin + CUTOFF; ``test/test_collision_broadphase.py`` checks on
random configurations that no pair closer than that is left out (against coal called on every
pair).
"""

import numpy as np


class SphereBounds:
    """Sphere lower bounds of the pairs (I[k], J[k]) of a pinocchio GeometryModel (m). The
    arrays are read-only after construction: one instance serves every PairSet of the pairs."""

    def __init__(self, geom, I, J):
        objs = geom.geometryObjects
        c, r = np.zeros((len(objs), 3)), np.zeros(len(objs))
        for g, o in enumerate(objs):
            o.geometry.computeLocalAABB()
            r[g] = o.geometry.aabb_radius
            if np.isfinite(r[g]):  # a half-space is unbounded: always a candidate
                c[g] = o.placement.act(np.asarray(o.geometry.aabb_center))
        self.centres, self.radii = c, r  # in the joints' frames (m)
        self._c1 = np.hstack((c, np.ones((len(objs), 1))))[:, :, None]  # homogeneous, g x 4 x 1
        self._joint = np.array([o.parentJoint for o in objs], dtype=int)
        self._I, self._J = np.asarray(I, dtype=int), np.asarray(J, dtype=int)
        self._rr = r[self._I] + r[self._J]

    def __call__(self, data) -> np.ndarray:
        """The bound of every pair (m) at the joint placements of ``data`` (pinocchio Data after
        forwardKinematics). ``oMi.tolist()``: iterating pinocchio's vector wrapper directly
        costs ~6 us more for 8 joints."""
        H = np.array([M.homogeneous for M in data.oMi.tolist()])[self._joint]
        centres = np.matmul(H, self._c1)[:, :3, 0]
        diff = centres[self._I] - centres[self._J]
        return np.sqrt(np.einsum("ij,ij->i", diff, diff)) - self._rr  # -inf with a half-space
