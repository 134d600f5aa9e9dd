"""Collision geometry: the robot's ``<collision>`` elements, disabled pairs, the cell's obstacles.

Conventions (written once here; docs and the constraints refer to this docstring):

- Geometry: pinocchio ``GeometryModel`` (COLLISION) from the URDF's ``<collision>`` elements, with
  coal. Meshes are resolved through ``package://`` (package folders: every ancestor folder of the
  URDF file, the ``share`` folders of ``AMENT_PREFIX_PATH``, and any ``package_dirs`` given) and
  relative paths; a mesh that cannot be found is a ``ModelError`` naming it. Every mesh is
  replaced by its convex hull (coal, qhull), so that every pair has a signed distance (GJK/EPA):
  conservative, the hull contains the mesh.
- Locked joints: the geometry is reduced with the model (``pinocchio.buildReducedModel``); two
  geometries on the same body after the reduction never move relative to each other and are no
  pair.
- Signed distance d (m) of a pair: > 0 apart, < 0 penetrating (minus the penetration depth).
  coal's witness points p1, p2 and unit normal n satisfy p2 - p1 = d n, so that
  d d / d q = n . (J_p2 - J_p1) with J_p the linear Jacobian of the witness point as a point of
  its body (world axes). A pair is *admissible* when d >= margin - ``SLACK``.
- Disabled pairs: from an SRDF (MoveIt's ``<disable_collisions link1= link2= reason=/>``; any
  reason) when one is given; without an SRDF: adjacent links (each link with geometry and its
  nearest ancestor link with geometry) and the pairs in collision in at least
  ``ALWAYS_FRACTION`` = 95 % of ``SAMPLES`` = 1000 configurations drawn uniformly within the
  joint limits of the full URDF (seed ``SAMPLE_SEED`` = 14), as MoveIt's setup assistant does.
- Culling: in the refinement, a bounding-sphere lower bound per pair (vectorised) selects the
  pairs within margin + ``CUTOFF`` (0.05 m); only those get the exact distance and a gradient
  row, the others a constant value and a zero row. ``admissible`` runs coal's collision test
  with the margin as security margin (one C++ call for every pair, stop at the first hit), not
  the exact distance.
"""

import math
import os
import re
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import List, NamedTuple, Optional, Sequence, Tuple

import numpy as np
import pinocchio as pin

from .exceptions import InvalidTask, ModelError

SAMPLES = 1000
ALWAYS_FRACTION = 0.95
SAMPLE_SEED = 14
CUTOFF = 0.05  # m
SLACK = 1e-5  # m: admissibility tolerance on d >= margin (the refinement's SLSQP accuracy)
GJK_TOLERANCE = 1e-9  # m: coal's GJK/EPA tolerance for the exact distances
SHAPES = ("box", "sphere", "cylinder", "plane")
MAX_OBSTACLES = 256  # obstacles per task, and touch_links per obstacle
MAX_SIZE = 1000.0  # m: bound on obstacle dimensions and positions (any DDS peer may send them)


class Clearance(NamedTuple):
    """The smallest signed distance at a configuration and the pair that has it."""

    distance: float  # m (< 0: penetration)
    name_a: str  # link
    name_b: str  # link, or the obstacle id

    def text(self) -> str:
        return f"{self.name_a} with {self.name_b}, {1000 * self.distance:.1f} mm"


# ------------------------------------------------------------------ obstacles


def _floats(what, v, n=None):
    try:
        arr = [float(x) for x in v]
    except (TypeError, ValueError):
        raise InvalidTask(f"{what} must be a list of numbers, got {v!r}") from None
    if n is not None and len(arr) != n:
        raise InvalidTask(f"{what} must have {n} values, got {len(arr)}: {arr}")
    if not all(math.isfinite(x) for x in arr):
        raise InvalidTask(f"{what} is {arr}: every value must be finite")
    return tuple(arr)


_DIMS = {"box": 3, "sphere": 1, "cylinder": 2}


@dataclass(frozen=True)
class Obstacle:
    """A static obstacle of the cell. ``dimensions``: box (x, y, z) full side lengths (m); sphere
    (r,); cylinder (r, h), axis along the pose's z; plane (nx, ny, nz, d): the solid half-space
    n . x <= d in the pose's axes, or () for the pose's x-y plane with the solid below it (-z).
    ``position`` (m) and ``orientation`` (x, y, z, w) place it in ``frame`` ("" = the model's base
    frame); ``touch_links`` may touch it (no pair with it)."""

    id: str
    shape: str
    dimensions: Tuple[float, ...]
    position: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: Tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    frame: str = ""
    touch_links: Tuple[str, ...] = ()

    def __post_init__(self):
        where = f"obstacle {self.id!r}"
        if not isinstance(self.id, str) or not self.id or len(self.id) > 128:
            raise InvalidTask(f"obstacle id {self.id!r} must be a non-empty string (<= 128)")
        if self.shape not in SHAPES:
            raise InvalidTask(f"{where}: shape {self.shape!r} is not one of {list(SHAPES)}")
        dims = _floats(f"{where} dimensions", self.dimensions)
        if self.shape == "plane":
            _check_plane(where, dims)
        else:
            n = _DIMS[self.shape]
            if len(dims) != n or min(dims) <= 0:
                raise InvalidTask(
                    f"{where}: {self.shape} dimensions {list(dims)} must be {n} values > 0 (m)"
                )
        if max((abs(x) for x in dims), default=0.0) > MAX_SIZE:
            raise InvalidTask(f"{where}: dimensions {list(dims)} exceed {MAX_SIZE:g} m")
        quat = _floats(f"{where} orientation", self.orientation, 4)
        norm = math.sqrt(sum(c * c for c in quat))
        if abs(norm - 1.0) > 1e-3:
            raise InvalidTask(f"{where}: orientation {list(quat)} is not a unit quaternion")
        if not isinstance(self.frame, str):
            raise InvalidTask(f"{where}: frame {self.frame!r} must be a string")
        links = tuple(self.touch_links)
        if not all(isinstance(x, str) for x in links):
            raise InvalidTask(f"{where}: touch_links {list(links)} must be link names")
        object.__setattr__(self, "dimensions", dims)
        position = _floats(f"{where} position", self.position, 3)
        if max(abs(x) for x in position) > MAX_SIZE or len(links) > MAX_OBSTACLES:
            raise InvalidTask(
                f"{where}: position {list(position)} beyond {MAX_SIZE:g} m or more than "
                f"{MAX_OBSTACLES} touch_links"
            )
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "orientation", tuple(c / norm for c in quat))
        object.__setattr__(self, "touch_links", links)

    def to_dict(self) -> dict:
        """The task-file mapping (``obstacle_from_dict`` reads it back)."""
        return {
            "id": self.id,
            "shape": self.shape,
            "dimensions": list(self.dimensions),
            "pose": {"position": list(self.position), "orientation": list(self.orientation)},
            "frame": self.frame,
            "touch_links": list(self.touch_links),
        }


def _check_plane(where, dims):
    if len(dims) == 0:
        return
    if len(dims) != 4 or math.sqrt(sum(c * c for c in dims[:3])) < 1e-9:
        raise InvalidTask(
            f"{where}: plane dimensions {list(dims)} must be [nx, ny, nz, d] with a non-zero "
            "normal, or [] (the pose's x-y plane)"
        )


OBSTACLE_KEYS = ("id", "shape", "dimensions", "pose", "frame", "touch_links")


def obstacle_from_dict(d, index=0) -> Obstacle:
    """An ``Obstacle`` from a task-file mapping (keys ``OBSTACLE_KEYS``)."""
    where = f"obstacles[{index}]"
    if not isinstance(d, dict):
        raise InvalidTask(f"{where} must be a mapping, got {d!r}")
    extra = [k for k in d if k not in OBSTACLE_KEYS]
    if extra:
        raise InvalidTask(f"unknown key {extra[0]!r} in {where}; allowed {list(OBSTACLE_KEYS)}")
    for key in ("id", "shape"):
        if key not in d:
            raise InvalidTask(f"{where}.{key} is missing")
    pose = d.get("pose") or {}
    if not isinstance(pose, dict) or any(k not in ("position", "orientation") for k in pose):
        raise InvalidTask(f"{where}.pose must be a mapping of position and orientation")
    touch = d.get("touch_links") or []
    if not isinstance(touch, (list, tuple)):
        raise InvalidTask(f"{where}.touch_links must be a list of link names, got {touch!r}")
    dims = d.get("dimensions", [])
    if not isinstance(dims, (list, tuple)):
        raise InvalidTask(f"{where}.dimensions must be a list, got {dims!r}")
    return Obstacle(
        id=d["id"],
        shape=d["shape"],
        dimensions=tuple(dims),
        position=tuple(pose.get("position", (0.0, 0.0, 0.0))),
        orientation=tuple(pose.get("orientation", (0.0, 0.0, 0.0, 1.0))),
        frame=d.get("frame", "") or "",
        touch_links=tuple(touch),
    )


def _obstacle_geometry(ob: Obstacle):
    """(coal geometry, placement in the obstacle's pose) of an obstacle."""
    import coal

    dims = ob.dimensions
    if ob.shape == "box":
        return coal.Box(*dims), pin.SE3.Identity()
    if ob.shape == "sphere":
        return coal.Sphere(dims[0]), pin.SE3.Identity()
    if ob.shape == "cylinder":
        return coal.Cylinder(dims[0], dims[1]), pin.SE3.Identity()
    if not dims:
        return coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0), pin.SE3.Identity()
    n = np.array(dims[:3]) / np.linalg.norm(dims[:3])
    return coal.Halfspace(n, dims[3] / np.linalg.norm(dims[:3])), pin.SE3.Identity()


# ------------------------------------------------------------------ SRDF


def read_srdf(srdf) -> List[Tuple[str, str]]:
    """The ``disable_collisions`` pairs (link1, link2) of an SRDF (XML string or a path).
    Entity declarations are refused (no expansion); a malformed SRDF is a ``ModelError``."""
    if not isinstance(srdf, str) or not srdf.strip():
        raise ModelError(f"srdf must be an SRDF XML string or a file path, got {srdf!r}")
    text = srdf
    if not srdf.lstrip().startswith("<"):
        if not os.path.isfile(srdf):
            raise ModelError(f"SRDF file {srdf!r} does not exist")
        with open(srdf, "r", encoding="utf-8") as f:
            text = f.read()
    if re.search(r"<!(DOCTYPE|ENTITY)", text):
        raise ModelError("the SRDF declares a DOCTYPE or ENTITY: not allowed (no expansion)")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"the SRDF could not be parsed: {exc}") from None
    if root.tag != "robot":
        raise ModelError(f"the SRDF's root element is <{root.tag}>, expected <robot>")
    pairs = []
    for el in root.iter("disable_collisions"):
        a, b = el.get("link1"), el.get("link2")
        if not a or not b:
            raise ModelError(f"SRDF disable_collisions without link1/link2: {el.attrib}")
        pairs.append((a, b))
    return pairs


# ------------------------------------------------------------------ building


def _package_dirs(urdf_dir, extra=()) -> List[str]:
    """Folders ``package://NAME/...`` is looked up in (see the module docstring)."""
    dirs = list(extra)
    if urdf_dir:
        d = os.path.abspath(urdf_dir)
        while True:
            dirs.append(d)
            up = os.path.dirname(d)
            if up == d:
                break
            d = up
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            dirs.append(os.path.join(prefix, "share"))
    return [d for d in dirs if os.path.isdir(d)]


def _mesh_candidates(filename, dirs) -> List[str]:
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        return [os.path.join(d, rest) for d in dirs]
    if filename.startswith("file://"):
        return [filename[len("file://") :]]
    if os.path.isabs(filename):
        return [filename]
    return [os.path.join(d, filename) for d in dirs]


def _check_meshes(xml, dirs) -> None:
    """Every ``<collision>`` mesh of the URDF exists: else a ModelError naming it and its link."""
    for link in ET.fromstring(xml).iter("link"):
        for col in link.iter("collision"):
            for mesh in col.iter("mesh"):
                name = mesh.get("filename") or ""
                if not any(os.path.isfile(c) for c in _mesh_candidates(name, dirs)):
                    raise ModelError(
                        f"collision mesh {name!r} of link {link.get('name')!r} not found "
                        f"(package folders and the URDF's folder searched: {dirs})"
                    )


def collision_geometry(full, xml, urdf_dir, package_dirs):
    """The full model's collision GeometryModel; meshes replaced by their convex hulls."""
    dirs = _package_dirs(urdf_dir, package_dirs)  # the URDF's folder first: relative paths
    _check_meshes(xml, dirs)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            geom = pin.buildGeomFromUrdfString(full, xml, pin.GeometryType.COLLISION, dirs)
    except ValueError as exc:
        raise ModelError(f"collision geometry: {exc} (looked in {dirs})") from None
    for obj in geom.geometryObjects:
        g = obj.geometry
        if hasattr(g, "buildConvexHull"):
            g.buildConvexHull(True, "Qt")
            obj.geometry = g.convex
    return geom


def _link_names(model, geom) -> List[str]:
    return [model.frames[o.parentFrame].name for o in geom.geometryObjects]


def _adjacent(xml, links_with_geometry) -> set:
    """Pairs (a, b) sorted: each link with geometry and its nearest ancestor link with geometry."""
    root = ET.fromstring(xml)
    parent = {}
    for j in root.iter("joint"):
        p, c = j.find("parent"), j.find("child")
        if p is not None and c is not None:
            parent[c.get("link")] = p.get("link")
    out = set()
    for link in links_with_geometry:
        up = parent.get(link)
        while up is not None and up not in links_with_geometry:
            up = parent.get(up)
        if up is not None:
            out.add(tuple(sorted((link, up))))
    return out


def _always_colliding(full, geom, links, candidates) -> set:
    """Link pairs in collision in >= ALWAYS_FRACTION of SAMPLES random full configurations."""
    if not candidates:
        return set()
    gm = geom.copy()
    gm.removeAllCollisionPairs()
    for i, j in candidates:
        gm.addCollisionPair(pin.CollisionPair(i, j))
    data, gdata = full.createData(), pin.GeometryData(gm)
    rng = np.random.default_rng(SAMPLE_SEED)
    lo = np.where(np.isfinite(full.lowerPositionLimit), full.lowerPositionLimit, -np.pi)
    hi = np.where(np.isfinite(full.upperPositionLimit), full.upperPositionLimit, np.pi)
    keys = sorted({tuple(sorted((links[i], links[j]))) for i, j in candidates})
    col = np.array([keys.index(tuple(sorted((links[i], links[j])))) for i, j in candidates])
    hits = np.zeros(len(keys))
    for _ in range(SAMPLES):
        q = pin.normalize(full, rng.uniform(lo, hi))
        pin.computeCollisions(full, data, gm, gdata, q, False)
        hit = np.zeros(len(keys), dtype=bool)
        hit[col[[r.isCollision() for r in gdata.collisionResults]]] = True
        hits += hit
    return {k for k, h in zip(keys, hits) if h >= ALWAYS_FRACTION * SAMPLES}


def _reference(full, locked):
    """(joint ids to lock, the full configuration with the locked values) as model.py does."""
    q_ref = pin.neutral(full)
    ids = []
    for name, value in locked.items():
        jid = full.getJointId(name)
        jm = full.joints[jid]
        if jm.nq == 2:
            q_ref[jm.idx_q : jm.idx_q + 2] = [np.cos(value), np.sin(value)]
        else:
            q_ref[jm.idx_q] = value
        ids.append(jid)
    return sorted(ids), q_ref


def _disabled(full, geom, xml, srdf) -> Tuple[set, str]:
    """(disabled link pairs (sorted tuples), "srdf" | "auto") for the full model's geometry."""
    if srdf is not None:
        known = {f.name for f in full.frames}
        pairs = read_srdf(srdf)
        for a, b in pairs:
            for link in (a, b):
                if link not in known:
                    raise ModelError(
                        f"SRDF disable_collisions names link {link!r}: not in the URDF"
                    )
        return {tuple(sorted(p)) for p in pairs}, "srdf"
    reasons = auto_disabled(full, geom, xml)
    return set(reasons), "auto"


def auto_disabled(full, geom, xml) -> dict:
    """The automatic rule (module docstring): {(link a, link b) sorted: "Adjacent" | "Always"}
    for the full model's geometry (what ``scripts/make_srdf.py`` writes)."""
    links = _link_names(full, geom)
    off = _adjacent(xml, set(links))
    objs = geom.geometryObjects
    cand = [
        (i, j)
        for i in range(len(objs))
        for j in range(i + 1, len(objs))
        if objs[i].parentJoint != objs[j].parentJoint
        and links[i] != links[j]
        and tuple(sorted((links[i], links[j]))) not in off
    ]
    out = {p: "Adjacent" for p in off}
    out.update({p: "Always" for p in _always_colliding(full, geom, links, cand)})
    return out


class CollisionModel:
    """A ``RobotModel``'s collision geometry, reduced like the model, and its self pairs.

    ``geom`` (pinocchio GeometryModel on ``model.pin_model``'s joints), ``links`` (link name of
    each geometry), ``self_pairs`` (index pairs checked for self-collision), ``disabled`` (link
    pairs not checked) and ``source`` ("srdf" or "auto", see the module docstring)."""

    def __init__(self, model, geom, links, self_pairs, disabled, source):
        self.model, self.geom, self.links = model, geom, links
        self.self_pairs, self.disabled, self.source = self_pairs, disabled, source

    @classmethod
    def build(cls, model, srdf=None, package_dirs=()) -> Optional["CollisionModel"]:
        """The collision model of ``model`` (a RobotModel), None if its URDF has no
        ``<collision>`` elements. ``srdf``: XML string or path (None: the automatic rule)."""
        xml = model.urdf_xml
        full = pin.buildModelFromXML(xml)
        geom = collision_geometry(full, xml, model.urdf_dir, package_dirs)
        if geom.ngeoms == 0:
            return None
        disabled, source = _disabled(full, geom, xml, srdf)
        ids, q_ref = _reference(full, model.locked_joints)
        red, rgeom = pin.buildReducedModel(full, geom, ids, q_ref) if ids else (full, geom)
        if list(red.names) != list(model.pin_model.names):
            raise ModelError("collision geometry: the reduced joints differ from the model's")
        links = _link_names(red, rgeom)
        objs = rgeom.geometryObjects
        pairs = [
            (i, j)
            for i in range(len(objs))
            for j in range(i + 1, len(objs))
            if objs[i].parentJoint != objs[j].parentJoint
            and tuple(sorted((links[i], links[j]))) not in disabled
        ]
        return cls(model, rgeom, links, pairs, disabled, source)

    def self_pair_set(self, margin) -> "PairSet":
        names = [(self.links[i], self.links[j]) for i, j in self.self_pairs]
        return PairSet(self.model, self.geom.copy(), self.self_pairs, names, margin)

    def obstacle_pair_set(self, obstacles: Sequence[Obstacle], margin) -> "PairSet":
        """Every robot geometry against every obstacle, except its touch_links and geometries on
        the obstacle's own body; unknown frames and links are ``InvalidTask`` errors."""
        gm = self.geom.copy()
        n_robot = gm.ngeoms
        pairs, names = [], []
        for ob in obstacles:
            joint, placement = self._obstacle_placement(ob)
            shape, local = _obstacle_geometry(ob)
            k = gm.addGeometryObject(
                pin.GeometryObject(f"obstacle:{ob.id}", joint, placement * local, shape)
            )
            for i in range(n_robot):
                if self.links[i] in ob.touch_links or gm.geometryObjects[i].parentJoint == joint:
                    continue
                pairs.append((i, k))
                names.append((self.links[i], ob.id))
        return PairSet(self.model, gm, pairs, names, margin)

    def _obstacle_placement(self, ob: Obstacle):
        """(parent joint, placement in that joint's frame) of an obstacle; checks its names."""
        model = self.model
        m = model.pin_model
        frame = ob.frame or model.base_frame
        if not m.existFrame(frame):
            raise InvalidTask(
                f"obstacle {ob.id!r}: frame {frame!r} is not a frame of the robot; frames are "
                f"{[f.name for f in m.frames]}"
            )
        known = set(self.links) | {f.name for f in m.frames}
        for link in ob.touch_links:
            if link not in known:
                raise InvalidTask(
                    f"obstacle {ob.id!r}: touch_links names {link!r}, not a link of the robot; "
                    f"links with geometry are {sorted(set(self.links))}"
                )
        f = m.frames[m.getFrameId(frame)]
        x, y, z, w = ob.orientation
        pose = pin.SE3(pin.Quaternion(w, x, y, z).matrix(), np.array(ob.position))
        return f.parentJoint, f.placement * pose


def _cross(a, b):
    """Row-wise a x b of k x 3 arrays (np.cross costs several times more at these sizes)."""
    return np.stack(
        (
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ),
        axis=1,
    )


class PairSet:
    """Signed distances of a fixed list of geometry pairs, with their gradients and a collision
    test (own pinocchio Data and GeometryData: the model's ``data`` is shared). Units: m."""

    def __init__(self, model, geom, pairs, names, margin):
        self.model, self.geom, self.names = model, geom, names
        self.pairs, self.margin = list(pairs), float(margin)
        geom.removeAllCollisionPairs()
        for i, j in self.pairs:
            geom.addCollisionPair(pin.CollisionPair(i, j))
        self.data = model.pin_model.createData()
        self.gdata = pin.GeometryData(geom)
        for req in self.gdata.collisionRequests:
            req.security_margin = self.margin - SLACK
            req.enable_contact = False
        for req in self.gdata.distanceRequests:
            req.gjk_tolerance = GJK_TOLERANCE  # the default 1e-6 leaves gradients too noisy
        self._spheres(geom)
        self._key = None

    def _spheres(self, geom):
        """Bounding sphere of each geometry (centre in its joint's frame, radius; m) and the pair
        index arrays: the broad phase of ``distances``."""
        objs = geom.geometryObjects
        c, r = np.zeros((len(objs), 3)), np.zeros(len(objs))
        for g, o in enumerate(objs):
            o.geometry.computeLocalAABB()
            r[g] = o.geometry.aabb_radius
            if np.isfinite(r[g]):  # a half-space is unbounded: always an exact distance
                c[g] = o.placement.act(np.asarray(o.geometry.aabb_center))
        self._c, self._r = c, r
        self._joint = np.array([o.parentJoint for o in objs], dtype=int)
        m = self.model.pin_model
        self._support = np.zeros((m.njoints, m.nv))  # joint -> its supporting joints' columns
        for j in range(1, m.njoints):
            self._support[j, [k - 1 for k in m.supports[j] if k > 0]] = 1.0
        self._I = np.array([i for i, _ in self.pairs], dtype=int)
        self._J = np.array([j for _, j in self.pairs], dtype=int)

    def __len__(self):
        return len(self.pairs)

    def collides(self, q) -> bool:
        """Some pair closer than margin - SLACK: coal's collision test with the margin as
        security margin, every pair in one C++ call that stops at the first hit (2.5-4x faster
        than this module's sphere broad phase in Python, measured on yumi and the Panda)."""
        m = self.model
        return bool(
            pin.computeCollisions(
                m.pin_model, self.data, self.geom, self.gdata, m.to_pinocchio(q), True
            )
        )

    def _lower_bounds(self, q) -> np.ndarray:
        """Sphere lower bounds of every pair's distance at q (m; -inf for unbounded shapes);
        leaves the joint and geometry placements at q."""
        m, d = self.model.pin_model, self.data
        pin.forwardKinematics(m, d, self.model.to_pinocchio(q))
        pin.updateGeometryPlacements(m, d, self.geom, self.gdata)
        H = np.array([M.homogeneous for M in d.oMi])[self._joint]  # each geometry's joint
        centres = np.einsum("gab,gb->ga", H[:, :3, :3], self._c) + H[:, :3, 3]
        diff = centres[self._I] - centres[self._J]
        gap = np.sqrt(np.einsum("ij,ij->i", diff, diff))
        return gap - self._r[self._I] - self._r[self._J]  # -inf with a half-space

    def distances(self, q) -> np.ndarray:
        """Signed distance of every pair within margin + CUTOFF of the sphere bound (m), and the
        sphere lower bound (>= margin + CUTOFF) for the others; computed once per q."""
        key = np.asarray(q, dtype=float).tobytes()
        if key != self._key:
            d = self._lower_bounds(q)
            self._near = np.flatnonzero(d < self.margin + CUTOFF).tolist()
            for k in self._near:
                d[k] = pin.computeDistance(self.geom, self.gdata, k).min_distance
            self._d, self._jac, self._key = d, None, key
        return self._d

    def value(self, q) -> np.ndarray:
        """min(d, margin + CUTOFF) - margin per pair (>= 0 where admissible)."""
        return np.minimum(self.distances(q), self.margin + CUTOFF) - self.margin

    def jacobian(self, q) -> np.ndarray:
        """d value / d q (pairs x n): n . (J_p2 - J_p1) within the cutoff, 0 beyond."""
        d = self.distances(q)
        if self._jac is None:
            m = self.model
            J = np.zeros((len(self.pairs), m.nq))
            near = [k for k in self._near if d[k] < self.margin + CUTOFF]
            if near:
                J[near] = self._rows(q, near)
            self._jac = J
        return self._jac

    def _rows(self, q, near):
        """n . (J_p2 - J_p1) for the pairs ``near``. With pinocchio's WORLD-frame joint
        Jacobian (linear part: velocity of the body point at the world origin) the velocity of a
        body point p is v + w x p, so n . v_p = n . v + (p x n) . w, over the columns of the
        body's supporting joints."""
        m = self.model
        pin.computeJointJacobians(m.pin_model, self.data, m.to_pinocchio(q))
        Jw = self.data.J
        res = [self.gdata.distanceResults[k] for k in near]
        N = np.array([r.normal for r in res])
        P1 = np.array([r.getNearestPoint1() for r in res])
        P2 = np.array([r.getNearestPoint2() for r in res])
        g1, g2 = self._I[near], self._J[near]
        nv = N.dot(Jw[:3])
        row2 = (nv + _cross(P2, N).dot(Jw[3:])) * self._support[self._joint[g2]]
        row1 = (nv + _cross(P1, N).dot(Jw[3:])) * self._support[self._joint[g1]]
        return row2 - row1

    def closest(self, q) -> Optional[Clearance]:
        """The pair with the smallest signed distance at q (None without pairs)."""
        if not self.pairs:
            return None
        m = self.model
        pin.computeDistances(m.pin_model, self.data, self.geom, self.gdata, m.to_pinocchio(q))
        d = np.array([r.min_distance for r in self.gdata.distanceResults])
        self._key = None
        k = int(np.argmin(d))
        return Clearance(float(d[k]), *self.names[k])


# ------------------------------------------------------------------ reports


def clearance(constraints, q) -> Optional[Clearance]:
    """The smallest ``Clearance`` at q over the constraints that have ``closest`` (self-collision,
    obstacles); None when none is active."""
    found = [c.closest(q) for c in constraints if hasattr(c, "closest")]
    found = [x for x in found if x is not None]
    return min(found, key=lambda x: x.distance) if found else None


def start_text(cl: Clearance, margin: float) -> str:
    """The message part for a start closer than the margin (see ``search.driver``)."""
    if cl.distance < 0:
        return f"the start itself collides: {cl.text()}"
    return f"the start is closer than collision_margin = {margin:g} m: {cl.text()}"


def report(man, res, first) -> None:
    """Fill the collision fields of a finished ``SolveResult`` (in place): the answer's smallest
    distance and pair, and the start's: the start's own IK projection ``first`` when it holds
    the pose within the joint box (even if it collides), else the start the search used. A start
    closer than the margin is said in the message: the search then started from the nearest
    admissible IK solution, and "never worse than the start" holds against that one."""
    cons = man.constraints
    if res.q is None or not any(hasattr(c, "closest") for c in cons):
        return
    cl = clearance(cons, res.q)
    if cl is not None:
        res.min_distance, res.closest_pair = cl.distance, (cl.name_a, cl.name_b)
    pose_ok = man.residual(first.e) <= 1e-6 and man.in_box(first.q)
    q_start = first.q if pose_ok else res.q_initial
    st = None if q_start is None else clearance(cons, q_start)
    if st is None:
        return
    res.start_min_distance, res.start_closest_pair = st.distance, (st.name_a, st.name_b)
    margin = man.task.collision_margin
    if pose_ok and not first.ok and st.distance < margin - SLACK:
        res.message += (
            f"; {start_text(st, margin)}: the search started from the nearest collision-free IK "
            "solution instead (cost compared with that one)"
        )


TRACE_STEP = 0.25  # rad: the self-motion trace step with collision on (the default's is 0.5)


def search_settings(cfg):
    """The search settings with collision on: a trace step of at most TRACE_STEP, so that short
    collision-free pieces of a self-motion are not stepped over (bench/collision_bench.py: at
    0.5 rad one ur5e_track task's best piece was missed, 5.4 % worse)."""
    from dataclasses import replace

    return replace(cfg, trace_step=min(cfg.trace_step, TRACE_STEP))


def active(man) -> bool:
    """Some collision constraint (self-collision, obstacles) is active on the manifold."""
    return any(hasattr(c, "closest") for c in man.constraints)


def pose_points(man, projections) -> list:
    """q of the IK results (``manifold.Projection``) that are admissible or fail only a collision
    constraint: start points of self-motion traces (the trace marks the collision-free pieces)."""
    out = []
    for p in projections:
        if p.ok:
            out.append(p.q)
        elif man.residual(p.e) <= 1e-6:
            point = constraints_point(p)
            if all(c.admissible(point) for c in man.constraints if not hasattr(c, "closest")):
                out.append(p.q)
    return out


def constraints_point(p):
    from .constraints import Point

    return Point(p.q, p.e, p.J)


def pose_solutions(man, seeds) -> list:
    """IK solutions from ``seeds`` admissible but for collision (empty when no collision
    constraint is active): the candidates when every admissible search found nothing."""
    from dataclasses import replace

    from .manifold import TaskManifold

    task = man.task
    if not task.collision or not any(hasattr(c, "closest") for c in man.constraints):
        return []
    free = TaskManifold(man.model, replace(task, collision=False))
    return [p.q for p in free.project_many(seeds) if p.ok]


def no_admissible_result(man, seeds, t_start):
    """The ``SolveResult`` of status NO_ADMISSIBLE_CONFIGURATION when the pose is reachable within
    the joint box but every IK solution from ``seeds`` collides (None otherwise: the caller
    reports UNREACHABLE). The message names the least-colliding candidate's closest pair; no
    configuration is returned."""
    import time

    from .result import SolveResult, Status

    task = man.task
    cands = pose_solutions(man, seeds)
    if not cands:
        return None
    best = max((clearance(man.constraints, q) for q in cands), key=lambda x: x.distance)
    res = SolveResult(
        status=Status.NO_ADMISSIBLE_CONFIGURATION,
        message=(
            f"no collision-free configuration holds the pose: {len(cands)} IK solutions all "
            f"closer than collision_margin = {task.collision_margin:g} m; the best candidate's "
            f"closest pair: {best.text()}"
        ),
        joint_names=list(man.model.joint_names),
    )
    res.min_distance, res.closest_pair = best.distance, (best.name_a, best.name_b)
    res.solve_time = time.perf_counter() - t_start
    return res
