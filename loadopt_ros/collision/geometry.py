"""The robot's collision geometry: meshes, SRDF and derived disabled pairs, ``CollisionModel``.

Conventions: see the package docstring (``loadopt_ros.collision``).
"""

import os
import re
import warnings
import xml.etree.ElementTree as ET
from typing import List, Optional, Sequence, Tuple

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidTask, ModelError
from .distances import PairSet
from .meshfiles import DEFAULT as DEFAULT_LIMITS
from .obstacles import Obstacle

SAMPLES = 1000
ALWAYS_FRACTION = 0.95
SAMPLE_SEED = 14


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


def _cut(text, limit: int = 64) -> str:
    """A name from the URDF or SRDF for a message: at most ``limit`` characters."""
    text = str(text)
    return text if len(text) <= limit else text[:limit] + f"…({len(text) - limit} more characters)"


def read_srdf(srdf) -> List[Tuple[str, str]]:
    """The ``disable_collisions`` pairs (link1, link2) of an SRDF (XML string or a path).
    Entity declarations are refused (no expansion); a malformed SRDF is a ``ModelError``."""
    if not isinstance(srdf, str) or not srdf.strip():
        raise ModelError(f"srdf must be an SRDF XML string or a file path, got {_cut(repr(srdf))}")
    text = srdf
    if not srdf.lstrip().startswith("<"):
        if not os.path.isfile(srdf):
            raise ModelError(f"SRDF file {_cut(srdf, 256)!r} does not exist")
        with open(srdf, "r", encoding="utf-8") as f:
            text = f.read()
    if re.search(r"<!(DOCTYPE|ENTITY)", text):
        raise ModelError("the SRDF declares a DOCTYPE or ENTITY: not allowed (no expansion)")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"the SRDF could not be parsed: {exc}") from None
    if root.tag != "robot":
        raise ModelError(f"the SRDF's root element is <{_cut(root.tag)}>, expected <robot>")
    pairs = []
    for el in root.iter("disable_collisions"):
        a, b = el.get("link1"), el.get("link2")
        if not a or not b:
            raise ModelError(
                f"SRDF disable_collisions without link1/link2: {_cut(repr(el.attrib), 200)}"
            )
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


def _mesh_candidates(filename, dirs, urdf_dir, explicit) -> List[Tuple[str, List[str]]]:
    """(path, its allowed roots) to try for a URDF mesh ``filename`` (``meshfiles`` docstring):
    ``package://NAME/rest`` in each package folder ``<d>/NAME`` (with a package.xml unless ``d``
    is an ``explicit`` package_dirs folder), a relative path in the URDF's folder, an absolute
    or ``file://`` path below the URDF's folder or an explicit package_dirs folder."""
    if filename.startswith("package://"):
        name, _, rest = filename[len("package://") :].partition("/")
        if name in ("", ".", "..") or not rest:
            return []
        out = []
        for d in dirs:
            pkg = os.path.join(d, name)
            if d in explicit or os.path.isfile(os.path.join(pkg, "package.xml")):
                out.append((os.path.join(pkg, rest), [pkg]))
        return out
    path = filename[len("file://") :] if filename.startswith("file://") else filename
    roots = [urdf_dir] if urdf_dir else []
    if os.path.isabs(path):
        return [(path, roots + list(explicit))]
    return [(os.path.join(urdf_dir, path), roots)] if urdf_dir else []


def _resolve_meshes(xml, dirs, urdf_dir, explicit, reader) -> str:
    """The URDF with every ``<collision>`` mesh filename replaced by the real path of the file
    ``reader`` (a ``meshfiles.MeshReader``) allowed, so that pinocchio opens exactly that file;
    the one ``meshfiles.refusal`` error for a mesh that is not allowed."""
    root = ET.fromstring(xml)
    if any("}" in el.tag for el in root.iter()):  # pinocchio ignores namespaces, iter() does not
        raise ModelError("the URDF's elements are in an XML namespace (xmlns=...): not supported")
    found = False
    for link in root.iter("link"):
        for col in link.iter("collision"):
            for mesh in col.iter("mesh"):
                name = mesh.get("filename") or ""
                candidates = _mesh_candidates(name, dirs, urdf_dir, explicit)
                mesh.set("filename", reader.check(name, link.get("name") or "", candidates))
                found = True
    return ET.tostring(root, encoding="unicode") if found else xml


def collision_geometry(full, xml, urdf_dir, package_dirs, limits=None):
    """The full model's collision GeometryModel; meshes (checked by ``meshfiles`` against
    ``limits``, a MeshLimits) replaced by their convex hulls."""
    from .meshfiles import DEFAULT, MeshReader

    reader = MeshReader(limits or DEFAULT)
    dirs = _package_dirs(urdf_dir, package_dirs)  # the URDF's folder first: relative paths
    explicit = [d for d in package_dirs if os.path.isdir(d)]
    urdf_dir = os.path.abspath(urdf_dir) if urdf_dir else None
    xml = _resolve_meshes(xml, dirs, urdf_dir, explicit, reader)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            geom = pin.buildGeomFromUrdfString(full, xml, pin.GeometryType.COLLISION, dirs)
    except ValueError:
        raise ModelError("collision geometry: a <collision> mesh could not be loaded") from None
    reader.check_loaded(
        (obj.meshPath, full.frames[obj.parentFrame].name, getattr(obj.geometry, "num_tris", 0))
        for obj in geom.geometryObjects
        if obj.meshPath
    )
    for obj in geom.geometryObjects:
        g = obj.geometry
        if hasattr(g, "buildConvexHull"):
            g.buildConvexHull(True, "Qt")
            obj.geometry = g.convex
    return geom


def _check_pair_bound(geom, bound: int, max_pairs: int) -> None:
    """ModelError if the geometries on different bodies make more than ``bound`` pairs, counted
    arithmetically (n (n - 1) / 2 minus the pairs on one body) before any pair is listed or
    sampled; ``bound`` is ``max_pairs`` for the automatic rule (it samples every pair), larger
    with an SRDF (its disabled pairs are taken off before ``max_pairs`` is checked)."""
    per_body = {}
    for o in geom.geometryObjects:
        per_body[o.parentJoint] = per_body.get(o.parentJoint, 0) + 1
    n = geom.ngeoms
    pairs = n * (n - 1) // 2 - sum(k * (k - 1) // 2 for k in per_body.values())
    if pairs > bound:
        raise ModelError(
            f"the collision geometry has {n} geometries on {len(per_body)} bodies, {pairs} pairs "
            f"on different bodies: more than max_collision_pairs {max_pairs} could be checked"
            + (" (an SRDF may disable some)" if bound == max_pairs else "")
        )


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
    """Link pairs in collision in >= ALWAYS_FRACTION of SAMPLES random full configurations.
    A pair that has missed more than (1 - ALWAYS_FRACTION) SAMPLES can no longer qualify and is
    no longer checked (the same result, a few per cent of the work for most pairs)."""
    if not candidates:
        return set()
    data = full.createData()
    rng = np.random.default_rng(SAMPLE_SEED)
    lo = np.where(np.isfinite(full.lowerPositionLimit), full.lowerPositionLimit, -np.pi)
    hi = np.where(np.isfinite(full.upperPositionLimit), full.upperPositionLimit, np.pi)
    keys = sorted({tuple(sorted((links[i], links[j]))) for i, j in candidates})
    col = np.array([keys.index(tuple(sorted((links[i], links[j])))) for i, j in candidates])
    hits = np.zeros(len(keys))
    allowed_misses = (1.0 - ALWAYS_FRACTION) * SAMPLES
    live = np.arange(len(candidates))
    gm = gdata = None
    for s in range(SAMPLES):
        q = pin.normalize(full, rng.uniform(lo, hi))
        if s % 25 == 0:  # drop the pairs that can no longer qualify
            live = live[s - hits[col[live]] <= allowed_misses]
            if not len(live):
                break
            gm = geom.copy()
            gm.removeAllCollisionPairs()
            for k in live:
                gm.addCollisionPair(pin.CollisionPair(*candidates[k]))
            gdata = pin.GeometryData(gm)
        pin.computeCollisions(full, data, gm, gdata, q, False)
        hit = np.zeros(len(keys), dtype=bool)
        hit[col[live[[r.isCollision() for r in gdata.collisionResults]]]] = True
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
                        f"SRDF disable_collisions names link {_cut(link)!r}: not in the URDF"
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
        self._self_template = None  # PairSet of the self pairs (self_pair_set)
        self._siblings = {}  # margin -> the PairSet last handed out (at most 2 margins)

    @classmethod
    def build(cls, model, srdf=None, package_dirs=()) -> Optional["CollisionModel"]:
        """The collision model of ``model`` (a RobotModel), None if its URDF has no
        ``<collision>`` elements. ``srdf``: XML string or path (None: the automatic rule)."""
        xml = model.urdf_xml
        full = pin.buildModelFromXML(xml)
        limits = getattr(model, "mesh_limits", None)
        geom = collision_geometry(full, xml, model.urdf_dir, package_dirs, limits)
        if geom.ngeoms == 0:
            return None
        max_pairs = (limits or DEFAULT_LIMITS).max_pairs
        _check_pair_bound(geom, max_pairs * (1 if srdf is None else 50), max_pairs)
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
        if len(pairs) > max_pairs:
            raise ModelError(
                f"the collision geometry has {len(pairs)} self pairs to check after the "
                f"disabled pairs: more than max_collision_pairs {max_pairs}"
            )
        return cls(model, rgeom, links, pairs, disabled, source)

    def self_pair_set(self, margin) -> "PairSet":
        """The self pairs' ``PairSet`` for ``margin`` (m): a sibling of one built on first use
        (the pairs' GeometryModel and broad-phase arrays are built once per collision model),
        kept for the next call with the same margin: its GeometryData costs 0.13 s with 40,000
        pairs. A model serves one solve at a time (the node's pool), as its pinocchio Data."""
        if self._self_template is None:
            names = [(self.links[i], self.links[j]) for i, j in self.self_pairs]
            self._self_template = PairSet(
                self.model, self.geom.copy(), self.self_pairs, names, margin
            )
        key = float(margin)
        if key not in self._siblings:
            if len(self._siblings) >= 2:
                self._siblings.pop(next(iter(self._siblings)))
            self._siblings[key] = self._self_template.sibling(margin)
        return self._siblings[key]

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
                f"obstacle {_cut(ob.id)!r}: frame {_cut(frame)!r} is not a frame of the robot; "
                f"frames are {[_cut(f.name) for f in list(m.frames)[:8]]}…"
            )
        known = set(self.links) | {f.name for f in m.frames}
        for link in ob.touch_links:
            if link not in known:
                some = [_cut(n) for n in sorted(set(self.links))[:8]]
                raise InvalidTask(
                    f"obstacle {_cut(ob.id)!r}: touch_links names {_cut(link)!r}, not a link of "
                    f"the robot; links with geometry are {some}"
                )
        f = m.frames[m.getFrameId(frame)]
        x, y, z, w = ob.orientation
        pose = pin.SE3(pin.Quaternion(w, x, y, z).matrix(), np.array(ob.position))
        return f.parentJoint, f.placement * pose
