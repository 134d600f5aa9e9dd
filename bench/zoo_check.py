"""The zoo's own collision check, independent of ``loadopt_ros.collision``.

Written for the zoo tests and the zoo benchmark, with pinocchio and coal only: its own geometry
(``pinocchio.buildGeomFromUrdf`` with example-robot-data's folder, each mesh replaced by its convex
hull built here: the hull contains the mesh, so a configuration free on the hulls is free on the
meshes), its own pair rule (MoveIt's setup-assistant idea in three lines, not the product's code):

- ``Adjacent``: a link with geometry and its nearest ancestor link with geometry;
- ``Default``: in collision at MoveIt's default configuration (0, or the middle of the range
  where 0 is outside the limits);
- ``Always``: in collision in at least ``ALWAYS`` (95 %) of ``SAMPLES`` configurations drawn
  uniformly within the full URDF's limits (seed ``SEED``; continuous joints over one turn).

Every other pair of geometries on bodies that move relative to each other in the task is *kept*
and checked: ``Checker.clearance(q)`` is the smallest signed distance (m, coal, GJK/EPA) over the
kept pairs at the free joints' values q, with the pair's link names.
"""

import warnings
import xml.etree.ElementTree as ET
from typing import Dict, List, Tuple

import numpy as np
import pinocchio as pin

SAMPLES = 300
ALWAYS = 0.95
SEED = 18


def _geometry(full, urdf, package_dir):
    """The full model's collision geometry, meshes as convex hulls (coal, qhull; a mesh whose
    hull qhull cannot build stays the mesh: coal's exact triangle tests, distance >= 0)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        geom = pin.buildGeomFromUrdf(full, urdf, pin.GeometryType.COLLISION, [package_dir])
    for obj in geom.geometryObjects:
        if hasattr(obj.geometry, "buildConvexHull"):
            try:
                obj.geometry.buildConvexHull(True, "Qt")
            except RuntimeError:
                continue
            obj.geometry = obj.geometry.convex
    return geom


def _parents(urdf) -> Dict[str, str]:
    root = ET.parse(urdf).getroot()
    return {
        j.find("child").get("link"): j.find("parent").get("link") for j in root.findall("joint")
    }


def default_configuration(full) -> np.ndarray:
    """MoveIt's default state: 0 for every joint, the middle of its range where 0 is outside."""
    q = pin.neutral(full)
    for j in range(1, full.njoints):
        jm = full.joints[j]
        if jm.nq != 1:
            continue  # continuous: (cos 0, sin 0) is pinocchio's neutral already
        lo, hi = full.lowerPositionLimit[jm.idx_q], full.upperPositionLimit[jm.idx_q]
        if not lo <= 0.0 <= hi:
            q[jm.idx_q] = 0.5 * (lo + hi)
    return q


class Checker:
    """The rule's kept pairs for one robot as the product loaded it (``model``: a RobotModel;
    which joints are free and the values of the others are read from it), and the clearance."""

    def __init__(self, model, urdf, package_dir, samples=SAMPLES, seed=SEED):
        full = pin.buildModelFromUrdf(urdf)
        self.full, self.fdata = full, full.createData()
        self.geom = _geometry(full, urdf, package_dir)
        objs = self.geom.geometryObjects
        self.links = [full.frames[o.parentFrame].name for o in objs]
        self.reasons = self._rule(urdf, samples, seed)
        self.q_fixed = self._held_values(model)
        body = self._task_bodies(model)
        self.kept = [
            (i, j)
            for i in range(len(objs))
            for j in range(i + 1, len(objs))
            if body[i] != body[j] and self._key(i, j) not in self.reasons
        ]
        self.geom.removeAllCollisionPairs()
        for i, j in self.kept:
            self.geom.addCollisionPair(pin.CollisionPair(i, j))
        self.gdata = pin.GeometryData(self.geom)
        self.free_names = list(model.joint_names)

    def _key(self, i, j) -> Tuple[str, str]:
        return tuple(sorted((self.links[i], self.links[j])))

    def _rule(self, urdf, samples, seed) -> Dict[Tuple[str, str], str]:
        """{(link, link) sorted: "Adjacent" | "Default" | "Always"} over the full URDF."""
        with_geom = set(self.links)
        parent, out = _parents(urdf), {}
        for link in with_geom:
            up = parent.get(link)
            while up is not None and up not in with_geom:
                up = parent.get(up)
            if up is not None:
                out[tuple(sorted((link, up)))] = "Adjacent"
        objs = self.geom.geometryObjects
        pairs = [
            (i, j)
            for i in range(len(objs))
            for j in range(i + 1, len(objs))
            if self.links[i] != self.links[j] and self._key(i, j) not in out
        ]
        gm = self.geom.copy()
        gm.removeAllCollisionPairs()
        for i, j in pairs:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        gd = pin.GeometryData(gm)

        def colliding(q) -> set:
            pin.computeCollisions(self.full, self.fdata, gm, gd, q, False)
            return {
                self._key(*pairs[k]) for k, r in enumerate(gd.collisionResults) if r.isCollision()
            }

        for key in colliding(default_configuration(self.full)):
            out.setdefault(key, "Default")
        full = self.full
        lo = np.where(np.isfinite(full.lowerPositionLimit), full.lowerPositionLimit, -np.pi)
        hi = np.where(np.isfinite(full.upperPositionLimit), full.upperPositionLimit, np.pi)
        rng = np.random.default_rng(seed)
        counts: Dict[Tuple[str, str], int] = {}
        for _ in range(samples):
            for key in colliding(pin.normalize(full, rng.uniform(lo, hi))):
                counts[key] = counts.get(key, 0) + 1
        for key, c in counts.items():
            if c >= ALWAYS * samples:
                out.setdefault(key, "Always")
        return out

    def _held_values(self, model) -> np.ndarray:
        """The full configuration with every joint the product does not move at the value it
        holds it at (``model.locked_joints`` and ``model.held_joints``; else pinocchio's
        neutral)."""
        q = pin.neutral(self.full)
        fixed = {**getattr(model, "held_joints", {}), **model.locked_joints}
        for name, value in fixed.items():
            self._set(q, name, value)
        return q

    def _set(self, q, name, value):
        jm = self.full.joints[self.full.getJointId(name)]
        if jm.nq == 2:
            q[jm.idx_q : jm.idx_q + 2] = np.cos(value), np.sin(value)
        else:
            q[jm.idx_q] = value

    def _task_bodies(self, model) -> List[int]:
        """Per geometry, its nearest ancestor joint that is free in ``model`` (0: the base):
        two geometries with the same one never move relative to each other in the task."""
        free = {self.full.getJointId(n) for n in model.joint_names}
        out = []
        for o in self.geom.geometryObjects:
            j = o.parentJoint
            while j != 0 and j not in free:
                j = self.full.parents[j]
            out.append(j)
        return out

    def full_q(self, q) -> np.ndarray:
        """The full model's configuration for the free joints' values ``q`` (model order)."""
        out = self.q_fixed.copy()
        for name, value in zip(self.free_names, np.asarray(q, dtype=float)):
            self._set(out, name, float(value))
        return out

    def distances(self, q) -> np.ndarray:
        """Signed distance (m, coal GJK/EPA: < 0 penetrating) of every kept pair at free values
        ``q`` (pinocchio's loop over the pairs; coal's requests compute signed distances)."""
        for req in self.gdata.distanceRequests:
            req.enable_signed_distance = True
        pin.computeDistances(self.full, self.fdata, self.geom, self.gdata, self.full_q(q))
        return np.array([r.min_distance for r in self.gdata.distanceResults])

    def clearance(self, q) -> Tuple[float, Tuple[str, str]]:
        """(smallest signed distance over the kept pairs (m), its pair) at free values ``q``."""
        if not self.kept:
            return float("inf"), ("", "")
        d = self.distances(q)
        k = int(np.argmin(d))
        i, j = self.kept[k]
        return float(d[k]), (self.links[i], self.links[j])

    def frame_pose(self, q, frame, base):
        """(position (m), rotation) of ``frame`` in ``base`` at free values ``q``, on the full
        model (its own forward kinematics, not the product's)."""
        pin.framesForwardKinematics(self.full, self.fdata, self.full_q(q))
        oMb = self.fdata.oMf[self.full.getFrameId(base, pin.BODY)]
        oMf = self.fdata.oMf[self.full.getFrameId(frame, pin.BODY)]
        bMf = oMb.actInv(oMf)
        return bMf.translation.copy(), bMf.rotation.copy()

    def loads(self, q, wrench, tcp, base) -> np.ndarray:
        """tau = G(q) + J(q)^T w of the free joints (N m | N) on the full model: ``wrench``
        [F, M] (N, N m) exerted by the tool, ``base`` axes, about the ``tcp`` origin."""
        m, d = self.full, self.fdata
        qf = self.full_q(q)
        g = pin.computeGeneralizedGravity(m, d, qf)
        pin.computeJointJacobians(m, d, qf)
        pin.framesForwardKinematics(m, d, qf)
        J = pin.getFrameJacobian(m, d, m.getFrameId(tcp, pin.BODY), pin.LOCAL_WORLD_ALIGNED)
        R = d.oMf[m.getFrameId(base, pin.BODY)].rotation
        w = np.concatenate([R @ np.asarray(wrench[:3]), R @ np.asarray(wrench[3:])])
        tau = g + J.T @ w
        return np.array([tau[m.joints[m.getJointId(n)].idx_v] for n in self.free_names])

    def colliding(self, q) -> bool:
        """Whether any kept pair is in collision at free values ``q`` (coal's boolean test)."""
        pin.computeCollisions(self.full, self.fdata, self.geom, self.gdata, self.full_q(q), True)
        return any(r.isCollision() for r in self.gdata.collisionResults)

    def summary(self) -> Dict[str, int]:
        """Pairs kept and disabled by reason (counts over link pairs)."""
        out = {"kept": len({self._key(i, j) for i, j in self.kept})}
        for reason in ("Adjacent", "Default", "Always"):
            out[reason] = sum(1 for r in self.reasons.values() if r == reason)
        return out


def checker(robot, model, samples=SAMPLES) -> Checker:
    """The zoo robot's ``Checker`` (bench.zoo's ROBOTS entry, the loaded RobotModel)."""
    from bench.zoo import share_folder, urdf_path

    return Checker(model, urdf_path(robot), share_folder(), samples)


def sample_range(model, margin=0.1):
    """(low, high) of the free joints' sample box: the limits less ``margin`` (rad | m; a quarter
    of the range where that is less, but at least 0.06, beyond the default zeta1 = 0.05), one
    turn for a joint without limits."""
    inner = np.minimum(margin, np.maximum(0.06, 0.25 * (model.upper - model.lower)))
    lo = np.where(np.isfinite(model.lower), model.lower + inner, -np.pi)
    hi = np.where(np.isfinite(model.upper), model.upper - inner, np.pi)
    mid = 0.5 * (lo + hi)
    return np.minimum(lo, mid), np.maximum(hi, mid)


def separable(check, model, rng, margin=0.01, probe=60) -> np.ndarray:
    """Per kept pair: whether it is farther apart than ``margin`` + 2 mm in at least one of
    ``probe`` random configurations (``rng``). A pair that never is (e.g. a wrist whose
    primitives are always 6 mm apart) cannot keep a 10 mm margin anywhere."""
    lo, hi = sample_range(model)
    far = np.zeros(len(check.kept), dtype=bool)
    for _ in range(probe if check.kept else 0):
        far |= check.distances(rng.uniform(lo, hi)) >= margin + 0.002
    return far


def keeps_margin(check, far, q, margin=0.01, tol=1e-4) -> bool:
    """Whether q keeps ``margin`` (m) on every separable kept pair (``far``) and is
    collision-free on the others, by the test's check (``tol``: coal's GJK tolerance)."""
    return bool(np.all(check.distances(q) >= np.where(far, margin, 0.0) - tol))


def reachable_configurations(check, model, rng, count, margin=0.01, tries=400, probe=60):
    """``count`` configurations of the free joints, uniform within ``sample_range`` (``rng``),
    that an arm holding the ``margin`` (m) can be asked for: collision-free on every kept pair,
    and at least ``margin`` + 2 mm apart on every ``separable`` one. Fewer when ``tries`` draws
    do not give ``count``."""
    lo, hi = sample_range(model)
    far = separable(check, model, rng, margin, probe)
    need = np.where(far, margin + 0.002, 0.0)
    out = []
    for _ in range(tries):
        q = rng.uniform(lo, hi)
        if np.all(check.distances(q) >= need):
            out.append(q)
            if len(out) == count:
                break
    return out
