"""Broad phase of the distance constraints: conservative sphere lower bounds of every pair's
signed distance (m), reused between nearby configurations. ``SphereBounds``.

- Each geometry g has a bounding sphere: centre c_g (coal's local AABB centre, in its joint's
  frame) and radius r_g (coal's ``aabb_radius``). The bound of a pair (a, b) is
  |c_a - c_b| - r_a - r_b <= d (m); -inf when a geometry is unbounded (a half-space).
- Reuse (the lower bound at q' from the one at q, without kinematics): when q changes by dq the
  centre c_g moves by at most sum_i rho[i, g] |dq_i| (m), with rho[i, g] = 0 unless joint i
  supports g; 1 for a prismatic joint i; for a revolute joint i an upper bound of the distance
  from joint i's origin (its axis passes through it) to c_g, valid anywhere in the joint box:
  the lengths of the joint placements between them, the largest |limit| of each prismatic joint
  between them and |c_g|. So lb(q') >= lb(q) - L |q' - q| with L[k] = rho[:, a] + rho[:, b]
  for pair k = (a, b) (m per rad | m). A pair whose reused bound is still at or above the
  threshold cannot be closer than it at q'; the others get their fresh sphere bound or, when
  only a few more pairs than at the reference are left undecided (``REUSE_EXTRA``), the reused
  one (the caller computes their exact distances either way).
- The reuse is off (every call recomputes) for joints other than one-dof revolute or prismatic
  ones, for a prismatic joint without finite limits below a geometry, and whenever a prismatic
  joint is outside its limits (the rho bound assumes the box).

Every bound returned is a lower bound of the true signed distance (``test/test_collision_
broadphase.py`` checks it against coal on random configurations and SLSQP-like steps).
"""

import numpy as np

REUSE_EXTRA = 8  # pairs: how many more undecided pairs than at the reference a reuse may leave
REVOLUTE = ("JointModelR",)  # RX, RY, RZ, RevoluteUnaligned, RUB* (continuous): shortname prefix
PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


class SphereBounds:
    """Sphere lower bounds of the pairs (I[k], J[k]) of a pinocchio GeometryModel (m)."""

    def __init__(self, pin_model, geom, I, J):
        objs = geom.geometryObjects
        c, r = np.zeros((len(objs), 3)), np.zeros(len(objs))
        for g, o in enumerate(objs):
            o.geometry.computeLocalAABB()
            r[g] = o.geometry.aabb_radius
            if np.isfinite(r[g]):  # a half-space is unbounded: always a candidate
                c[g] = o.placement.act(np.asarray(o.geometry.aabb_center))
        self._c1 = np.hstack((c, np.ones((len(objs), 1))))[:, :, None]  # homogeneous, g x 4 x 1
        self._joint = np.array([o.parentJoint for o in objs], dtype=int)
        self._I, self._J = np.asarray(I, dtype=int), np.asarray(J, dtype=int)
        self._rr = r[self._I] + r[self._J]
        rho, self._prismatic, self._extent = _lipschitz(pin_model, self._joint, c)
        self._lips = None if rho is None else rho[self._I] + rho[self._J]  # pairs x nv
        self._ref = None  # (q, bounds at q, number of candidates at q) of the last fresh call

    def fresh(self, data) -> np.ndarray:
        """Sphere bounds at the joint placements of ``data`` (pinocchio Data after
        forwardKinematics at the configuration)."""
        H = np.array([M.homogeneous for M in data.oMi])[self._joint]
        centres = np.matmul(H, self._c1)[:, :3, 0]
        diff = centres[self._I] - centres[self._J]
        return np.sqrt(np.einsum("ij,ij->i", diff, diff)) - self._rr  # -inf with a half-space

    def lower_bounds(self, q, data, threshold) -> np.ndarray:
        """Lower bounds of every pair's signed distance at q (m): reused from the last fresh
        call where that decides the pair against ``threshold`` (module docstring), else the
        fresh sphere bounds (``data`` holds the joint placements at q)."""
        q = np.asarray(q, dtype=float)
        ref = self._ref
        if ref is not None and self._reusable(q, ref[0]):
            bound = ref[1] - self._lips.dot(np.abs(q - ref[0]))
            if np.count_nonzero(bound < threshold) <= ref[2] + REUSE_EXTRA:
                return bound
        bound = self.fresh(data)
        self._ref = (q.copy(), bound, int(np.count_nonzero(bound < threshold)))
        return bound.copy()

    def _reusable(self, q, q_ref) -> bool:
        if self._lips is None:
            return False
        p = self._prismatic
        return bool(
            np.all(np.abs(q[p]) <= self._extent) and np.all(np.abs(q_ref[p]) <= self._extent)
        )


def _lipschitz(m, joint_of_geom, centres):
    """(rho (geometries x nv, m per rad | m; module docstring), the prismatic joints' columns,
    their largest |limit| (m)) for the reuse, or (None, None, None) when it is off."""
    njoints = m.njoints
    kinds = [""] + [m.joints[k].shortname() for k in range(1, njoints)]
    if any(m.joints[k].nv != 1 for k in range(1, njoints)):
        return None, None, None
    col = {k: m.joints[k].idx_v for k in range(1, njoints)}
    prismatic = [k for k in range(1, njoints) if kinds[k].startswith(PRISMATIC)]
    extent = {}
    for k in prismatic:
        lo = m.lowerPositionLimit[m.joints[k].idx_q]
        hi = m.upperPositionLimit[m.joints[k].idx_q]
        extent[k] = max(abs(lo), abs(hi))
    rho = np.zeros((len(joint_of_geom), m.nv))
    for g, j in enumerate(joint_of_geom.tolist()):
        chain = [k for k in m.supports[j] if k > 0]  # root first, j last
        for n, i in enumerate(chain):
            if kinds[i].startswith(PRISMATIC):
                rho[g, col[i]] = 1.0
                continue
            if not kinds[i].startswith(REVOLUTE):
                return None, None, None
            lever = np.linalg.norm(centres[g])
            for k in chain[n + 1 :]:
                lever += np.linalg.norm(m.jointPlacements[k].translation)
                if k in extent:
                    lever += extent[k]
            rho[g, col[i]] = lever
    if not np.all(np.isfinite(rho)):
        return None, None, None
    pcols = np.array([col[k] for k in prismatic], dtype=int)
    ext = np.array([extent[k] for k in prismatic])
    return rho, pcols, ext
