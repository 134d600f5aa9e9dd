"""The robot's collision geometry: meshes, SRDF and derived disabled pairs, ``CollisionModel``.

Conventions: see the package docstring (``loadopt_ros.collision``).
"""

import warnings
from collections import OrderedDict
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Sequence, Tuple, cast

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidTask, ModelError
from ..frame_ids import frame_id
from .distances import PairSet
from .mesh_paths import collision_urdf
from .obstacles import Obstacle
from .pair_rule import DEFAULT_MARGIN, PairRule, PairStats, compute_rule, sampled_range
from .meshfiles import DEFAULT as DEFAULT_LIMITS
from .meshfiles import MAX_RULE_PAIRS
from .meshfiles import MeshReader
from .srdf import cut, read_srdf_reasons

if TYPE_CHECKING:
    from .meshfiles import MeshLimits
    from .robot import Robot

Pair = Tuple[str, str]  # (link a, link b) sorted

_TEMPLATES = 8  # self-pair PairSet templates kept per collision model (one per distinct pair set)


def _obstacle_geometry(ob: Obstacle) -> Tuple[Any, Any]:
    """Returns (coal geometry, placement in the obstacle's pose) of an obstacle."""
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


# ------------------------------------------------------------------ building


def load_geometry(
    full: Any,
    xml: str,
    urdf_dir: Optional[str],
    package_dirs: Sequence[str],
    limits: Optional["MeshLimits"] = None,
) -> Tuple[Any, Any]:
    """Returns (the full model's collision GeometryModel, the mesh files read): meshes found by
    ``mesh_paths`` and checked by ``meshfiles`` against ``limits`` (a MeshLimits; a mesh not
    found or not allowed is the one ``meshfiles.refusal`` ModelError), replaced by their convex
    hulls."""
    reader = MeshReader(limits or DEFAULT_LIMITS)
    resolved, meshes = collision_urdf(xml, urdf_dir, package_dirs, reader)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            geom = pin.buildGeomFromUrdfString(full, resolved, pin.GeometryType.COLLISION, [])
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
            try:
                g.buildConvexHull(True, "Qt")
            except RuntimeError as exc:  # coal: e.g. "Too many neighbors" (> 255 at a vertex)
                why = str(exc).strip().splitlines()[-1].replace("message: ", "")
                raise ModelError(
                    f"collision geometry: coal cannot build the convex hull of the mesh of "
                    f"{obj.name!r} (link {full.frames[obj.parentFrame].name!r}): {why}; "
                    "simplify that mesh or replace it by a primitive, or set collision false"
                ) from None
            obj.geometry = g.convex
    return geom, meshes


def collision_geometry(
    full: Any, xml: str, urdf_dir: Optional[str], package_dirs: Sequence[str]
) -> Any:
    """Returns the full model's collision GeometryModel (``load_geometry`` without the mesh
    list)."""
    return load_geometry(full, xml, urdf_dir, package_dirs)[0]


def _pair_count(geom: Any) -> Tuple[int, int, int]:
    """(geometries, bodies, geometry pairs on different bodies), counted arithmetically
    (n (n - 1) / 2 minus the pairs on one body) before any pair is listed."""
    per_body: Dict[int, int] = {}
    for o in geom.geometryObjects:
        per_body[o.parentJoint] = per_body.get(o.parentJoint, 0) + 1
    n = geom.ngeoms
    return n, len(per_body), n * (n - 1) // 2 - sum(k * (k - 1) // 2 for k in per_body.values())


def check_rule_bound(geom: Any, max_rule_pairs: int) -> None:
    """ModelError if the automatic pair rule would sample more than ``max_rule_pairs`` geometry
    pairs (``meshfiles.MAX_RULE_PAIRS``; each in 1000 configurations), counted before any pair is
    listed: 199 boxes on a 64-joint chain (19,488 pairs) took 74 s and 921 MB to accept."""
    n, bodies, pairs = _pair_count(geom)
    if pairs > max_rule_pairs:
        raise ModelError(
            f"the automatic collision-pair rule would sample {pairs} geometry pairs ({n} "
            f"geometries on {bodies} bodies) in 1000 configurations each: at most "
            f"{max_rule_pairs}; give an SRDF that disables pairs (robot_description_semantic, "
            "`loadopt srdf URDF` writes one), or fewer <collision> elements"
        )


def _check_pair_bound(geom: Any, bound: int, max_pairs: int) -> None:
    """ModelError if the geometries on different bodies make more than ``bound`` pairs, counted
    arithmetically (n (n - 1) / 2 minus the pairs on one body) before any pair is listed or
    sampled; ``bound`` is ``max_pairs`` for the automatic rule (it samples every pair), larger
    with an SRDF (its disabled pairs are taken off before ``max_pairs`` is checked)."""
    n, bodies, pairs = _pair_count(geom)
    if pairs > bound:
        raise ModelError(
            f"the collision geometry has {n} geometries on {bodies} bodies, {pairs} pairs "
            f"on different bodies: more than max_collision_pairs {max_pairs} could be checked"
            + (" (an SRDF may disable some)" if bound == max_pairs else "")
        )


def _link_names(model: Any, geom: Any) -> List[str]:
    return [model.frames[o.parentFrame].name for o in geom.geometryObjects]


def _reference(full: Any, locked: Dict[str, float]) -> Tuple[List[int], Any]:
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


def _srdf_reasons(full: Any, srdf: str) -> Dict[Pair, str]:
    """{pair: reason} of an SRDF, every link checked against the URDF."""
    known = {f.name for f in full.frames}
    reasons = read_srdf_reasons(srdf)
    for pair in reasons:
        for link in pair:
            if link not in known:
                raise ModelError(
                    f"SRDF disable_collisions names link {cut(link)!r}: not in the URDF"
                )
    return reasons


def auto_disabled(
    full: Any,
    geom: Any,
    xml: str,
    margin: float = DEFAULT_MARGIN,
    never: bool = False,
    meshes: Any = (),
) -> Dict[Pair, str]:
    """Returns the automatic rule (``pair_rule``) at ``margin`` (m): {(link a, link b) sorted:
    reason} for the full model's geometry (what ``loadopt srdf`` and ``scripts/make_srdf.py``
    write)."""
    return compute_rule(full, geom, xml, meshes=meshes).reasons(margin, never)


class CollisionModel:
    """A ``RobotModel``'s collision geometry, reduced like the model, and its self pairs.

    ``geom`` (pinocchio GeometryModel on ``model.pin_model``'s joints), ``links`` (link name of
    each geometry), ``source`` ("srdf" or "auto"), ``rule`` (the automatic rule's
    ``pair_rule.PairRule``, None with an SRDF) and ``srdf_reasons`` ({pair: reason} of the SRDF,
    None without). Which pairs are checked depends on the collision margin with the automatic
    rule (``pair_rule``): ``reasons_at(margin)``, ``disabled_at(margin)``,
    ``self_pairs_at(margin)`` (geometry index pairs checked); ``reasons``, ``disabled`` and
    ``self_pairs`` are those at ``pair_rule.DEFAULT_MARGIN`` (0.01 m)."""

    def __init__(
        self,
        model: "Robot",
        geom: Any,
        links: List[str],
        source: str,
        rule: Optional[PairRule] = None,
        srdf_reasons: Optional[Dict[Pair, str]] = None,
    ) -> None:
        self.model, self.geom, self.links, self.source = model, geom, links, source
        self.rule, self.srdf_reasons = rule, srdf_reasons
        objs = geom.geometryObjects
        self._moving = [
            (i, j)
            for i in range(len(objs))
            for j in range(i + 1, len(objs))
            if objs[i].parentJoint != objs[j].parentJoint
        ]
        self._templates: "OrderedDict[tuple, PairSet]" = OrderedDict()
        self._siblings: Dict[float, PairSet] = {}  # margin -> the PairSet last handed out
        self._ranges: Dict[tuple, Optional[PairStats]] = {}

    @classmethod
    def build(
        cls, model: "Robot", srdf: Optional[str] = None, package_dirs: Sequence[str] = ()
    ) -> Optional["CollisionModel"]:
        """Returns the collision model of ``model`` (a RobotModel), None if its URDF has no
        ``<collision>`` elements. ``srdf``: XML string or path (None: the automatic rule)."""
        xml = model.urdf_xml
        full = pin.buildModelFromXML(xml)
        limits = getattr(model, "mesh_limits", None) or DEFAULT_LIMITS
        geom, meshes = load_geometry(full, xml, model.urdf_dir, package_dirs, limits)
        if geom.ngeoms == 0:
            return None
        _check_pair_bound(geom, limits.max_pairs * (1 if srdf is None else 50), limits.max_pairs)
        if srdf is not None:
            rule, reasons, source = None, _srdf_reasons(full, srdf), "srdf"
        else:
            check_rule_bound(geom, getattr(limits, "max_rule_pairs", MAX_RULE_PAIRS))
            rule, reasons, source = compute_rule(full, geom, xml, meshes=meshes), None, "auto"
        held = {**getattr(model, "held_joints", {}), **model.locked_joints}
        ids, q_ref = _reference(full, held)  # every joint the model does not move
        red, rgeom = pin.buildReducedModel(full, geom, ids, q_ref) if ids else (full, geom)
        if list(red.names) != list(model.pin_model.names):
            raise ModelError("collision geometry: the reduced joints differ from the model's")
        out = cls(model, rgeom, _link_names(red, rgeom), source, rule, reasons)
        if len(out.self_pairs) > limits.max_pairs:
            raise ModelError(
                f"the collision geometry has {len(out.self_pairs)} self pairs to check after the "
                f"disabled pairs: more than max_collision_pairs {limits.max_pairs}"
            )
        return out

    # ------------------------------------------------------------------ pairs per margin
    def reasons_at(self, margin: float = DEFAULT_MARGIN, never: bool = False) -> Dict[Pair, str]:
        """Returns {(link a, link b) sorted: reason} of the pairs not checked at ``margin`` (m)."""
        if self.rule is None:
            assert self.srdf_reasons is not None  # the SRDF's
            return dict(self.srdf_reasons)
        return self.rule.reasons(margin, never)

    def disabled_at(self, margin: float = DEFAULT_MARGIN) -> frozenset:
        """Returns the link pairs not checked at ``margin`` (m)."""
        return frozenset(self.reasons_at(margin))

    def self_pairs_at(self, margin: float = DEFAULT_MARGIN) -> List[tuple]:
        """Returns the geometry index pairs checked for self-collision at ``margin`` (m)."""
        off, links = self.disabled_at(margin), self.links
        return [(i, j) for i, j in self._moving if tuple(sorted((links[i], links[j]))) not in off]

    def reduced_at(self, margin: float = DEFAULT_MARGIN) -> Dict[Pair, float]:
        """Returns {(link a, link b) sorted: its own margin (m)} of the checked pairs held to less
        than ``margin``: the automatic rule's close pairs that can interpenetrate
        (``pair_rule.PairRule.reduced``); none with an SRDF (every pair it keeps gets the
        margin)."""
        return {} if self.rule is None else self.rule.reduced(margin)

    def self_margins_at(self, margin: float = DEFAULT_MARGIN) -> List[float]:
        """Returns the margin (m) of each pair of ``self_pairs_at(margin)``: ``margin``, or the
        pair's own from ``reduced_at``."""
        own, links = self.reduced_at(margin), self.links
        return [
            own.get(cast(Pair, tuple(sorted((links[i], links[j])))), float(margin))
            for i, j in self.self_pairs_at(margin)
        ]

    @property
    def reasons(self) -> Dict[Pair, str]:
        """Returns ``reasons_at`` the default margin."""
        return self.reasons_at(DEFAULT_MARGIN)

    @property
    def disabled(self) -> frozenset:
        """Returns ``disabled_at`` the default margin."""
        return self.disabled_at(DEFAULT_MARGIN)

    @property
    def self_pairs(self) -> List[tuple]:
        """Returns ``self_pairs_at`` the default margin."""
        return self.self_pairs_at(DEFAULT_MARGIN)

    def self_pair_set(self, margin: float) -> "PairSet":
        """Returns the self pairs' ``PairSet`` for ``margin`` (m): a sibling of a template built on
        first use for that set of pairs (its GeometryModel and broad-phase arrays are built once;
        at most 8 templates are kept, one per distinct set of checked pairs)."""
        cached = self._siblings.get(float(margin))
        if cached is not None:  # a model serves one solve at a time (the node's pool)
            return cached.fresh()
        pairs = self.self_pairs_at(margin)
        key = tuple(pairs)
        template = self._templates.get(key)
        if template is None:
            names = [(self.links[i], self.links[j]) for i, j in pairs]
            margins = self.self_margins_at(margin)
            template = PairSet(self.model, self.geom.copy(), pairs, names, margin, margins)
            self._templates[key] = template
            while len(self._templates) > _TEMPLATES:
                self._templates.popitem(last=False)
        self._templates.move_to_end(key)
        out = template.sibling(margin, self.self_margins_at(margin))
        if len(self._siblings) >= 2:  # the last two margins: GeometryData costs 0.13-0.26 s with
            self._siblings.pop(next(iter(self._siblings)))  # 20,000-43,000 pairs per solve
        self._siblings[float(margin)] = out
        return out.fresh()

    def sampled_range(self, link_a: str, link_b: str) -> Optional[PairStats]:
        """Returns the pair's signed distances (m) over the rule's sample of the model's free
        joints (``pair_rule.sampled_range``; kept), None for a pair without geometry on two
        bodies."""
        key = cast(Pair, tuple(sorted((link_a, link_b))))
        if key not in self._ranges:
            self._ranges[key] = sampled_range(self.model, self.geom, self.links, key)
        return self._ranges[key]

    def obstacle_pair_set(self, obstacles: Sequence[Obstacle], margin: float) -> "PairSet":
        """Returns the ``PairSet`` of every robot geometry against every obstacle, except its
        touch_links and geometries on the obstacle's own body; unknown frames and links are
        ``InvalidTask`` errors."""
        gm = self.geom.copy()
        n_robot = gm.ngeoms
        pairs: List[Tuple[int, int]] = []
        names: List[Tuple[str, str]] = []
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

    def _obstacle_placement(self, ob: Obstacle) -> Tuple[int, Any]:
        """(parent joint, placement in that joint's frame) of an obstacle; checks its names."""
        model = self.model
        m = model.pin_model
        frame = ob.frame or model.base_frame
        if not m.existFrame(frame):
            raise InvalidTask(
                f"obstacle {cut(ob.id)!r}: frame {cut(frame)!r} is not a frame of the robot; "
                f"frames are {[cut(f.name) for f in list(m.frames)[:8]]}"
            )
        known = set(self.links) | {f.name for f in m.frames}
        for link in ob.touch_links:
            if link not in known:
                some = [cut(n) for n in sorted(set(self.links))[:8]]
                raise InvalidTask(
                    f"obstacle {cut(ob.id)!r}: touch_links names {cut(link)!r}, not a link of "
                    f"the robot; links with geometry are {some}"
                )
        f = m.frames[frame_id(m, frame)]
        x, y, z, w = ob.orientation
        pose = pin.SE3(pin.Quaternion(w, x, y, z).matrix(), np.array(ob.position))
        return f.parentJoint, f.placement * pose
