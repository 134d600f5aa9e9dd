"""The automatic collision-pair rule: the link pairs not checked without an SRDF, and why.

MoveIt's setup assistant's rule (``compute_default_collisions``), with signed distances and one
rule of ours for the collision margin. Over the links with ``<collision>`` geometry of the full
URDF (every joint free, locked joints are a task's choice), a link pair is disabled, first
reason wins, when it is

- ``Adjacent``: joined by one joint, or only through links without collision geometry (MoveIt's
  connection graph: every neighbour of a geometry-less link becomes adjacent to every other),
  or only through fixed joints (one rigid body: the pair can never move);
- ``Default``: in collision at the default configuration (MoveIt's: each joint at 0, or at the
  middle of its range when 0 is outside it) and at most ``DEFAULT_JOINTS`` = 2 moving joints
  apart in the kinematic tree. The second condition is ours: an overlap of near neighbours in the
  default pose is a modelling artefact (the Panda's link5 / link7 and hand / link5, which the
  Franka SRDF disables as Default), an overlap of far-apart links is a real collision of that pose
  which must stay checked (YuMi's all-zero pose crosses its two arms: MoveIt's rule would drop
  every gripper-to-gripper pair);
- ``Always``: in collision in at least ``ALWAYS_FRACTION`` = 95 % of ``SAMPLES`` = 1000
  configurations drawn uniformly within the joint limits (continuous joints over [-pi, pi]) with
  numpy's PCG64 generator seeded ``SAMPLE_SEED`` = 14;
- ``Margin`` (ours): closer than the collision margin in at least 95 % of the same sample, and
  never in collision in it: a pair that cannot be separated by the margin is not a constraint
  the robot can meet (e.g. the TIAGo wrist, arm_5_link / arm_tool_link, never more than ~6 mm
  apart). A pair that is as close but *can interpenetrate* (in collision somewhere in the sample:
  Baxter's right_upper_shoulder / right_upper_elbow, -45 ... +4 mm; Romeo's LElbowYawLink /
  l_wrist, -1.4 ... +6.2 mm) is not dropped: it is checked at ``REDUCED_MARGIN`` = 0 m, the
  largest margin its free configurations allow (a larger one would hold in fewer than 5 % of
  them), so that it never penetrates (``PairRule.reduced``, ``loadopt srdf``'s comments,
  ``CollisionModel.reduced_at``);
- ``Never`` (only when asked for, ``never=True``; the verb ``loadopt srdf --never``): never
  closer than the margin in the sample. MoveIt disables these to save time; here the broad phase
  (``broadphase.py``) already makes far pairs cheap, and a finite sample can miss the
  configurations where such a pair meets, so the automatic rule keeps them.

"In collision" is a signed distance d < ``TOLERANCE`` (0.1 mm: touching counts), "closer than
the margin" d < margin + ``TOLERANCE``. The tolerance keeps a pair whose distance the joints
cannot change (a constant distance, often a round number of the URDF, e.g. exactly the margin)
on one side of the threshold on every machine: a flip needs a sampled distance within rounding
(~1e-12 m) of margin + 0.1 mm. Sampling and the order statistics are deterministic (PCG64 is the
same on every platform; the counts do not depend on the order of the sample).

Per pair the sample keeps ``PairStats`` (the default distance, the smallest and largest sampled
distance, and ``near``: the ceil(0.95 n)-th smallest, so that "closer than x in >= 95 %" is
``near < x``), so the rule for any margin is a comparison: the pairs depend on the margin in
force, and each solve uses the pairs of its own ``collision_margin`` (``CollisionModel``). An SRDF
given by the user replaces the rule entirely. Units: m.
"""

import hashlib
import math
import os
import threading
from collections import OrderedDict
from typing import (
    TYPE_CHECKING,
    Any,
    Callable,
    Dict,
    List,
    NamedTuple,
    Optional,
    Sequence,
    Set,
    Tuple,
    Union,
    cast,
)

import numpy as np
import pinocchio as pin

from ..arrays import Matrix, Vector
from ..robot_xml import parse_urdf

if TYPE_CHECKING:
    from .robot import Robot

SAMPLES = 1000
SAMPLE_SEED = 14
ALWAYS_FRACTION = 0.95
TOLERANCE = 1e-4  # m
DEFAULT_JOINTS = 2  # most moving joints between the links of a Default pair
DEFAULT_MARGIN = 0.01  # m: LoadTask's default collision_margin (the shipped SRDFs' margin)
REDUCED_MARGIN = 0.0  # m: the margin of a close pair that can interpenetrate (module docstring)
REASONS = ("Adjacent", "Default", "Always", "Margin", "Never")
_CACHE_SIZE = 8  # rules kept per process (the node builds a model per worker)
PROGRESS_EVERY = 10  # configurations between two progress calls of the sample

Pair = Tuple[str, str]  # link names, sorted


class PairStats(NamedTuple):
    """A link pair's signed distance (m; the smallest over its geometries) at the default
    configuration and over the sample: smallest, largest, and ``near``, the ceil(0.95 n)-th
    smallest (the pair is at most ``near`` apart in >= 95 % of the sample); ``joints``: the
    moving joints between the two links in the kinematic tree."""

    default: float
    low: float
    high: float
    near: float
    joints: int = 0

    def text(self) -> str:
        """Returns the pair's distances as one line (mm)."""
        return (
            f"{1000 * self.low:.1f} to {1000 * self.high:.1f} mm over the sample "
            f"(<= {1000 * self.near:.1f} mm in 95 %), {1000 * self.default:.1f} mm at the "
            f"default configuration, {self.joints} moving joint(s) apart"
        )


class PairRule:
    """The sample's outcome for one URDF: ``links`` (links with collision geometry), ``adjacent``
    (pairs), ``stats`` ({pair: PairStats} of every other pair of links on different bodies),
    ``samples`` and ``seed``. ``reasons(margin)`` applies the rule (module docstring)."""

    def __init__(
        self,
        links: List[str],
        adjacent: Set[Pair],
        stats: Dict[Pair, PairStats],
        samples: int,
        seed: int,
    ) -> None:
        self.links, self.adjacent, self.stats = links, adjacent, stats
        self.samples, self.seed = samples, seed

    def reasons(self, margin: float = DEFAULT_MARGIN, never: bool = False) -> Dict[Pair, str]:
        """Returns {pair: reason} of the disabled pairs at collision margin ``margin`` (m)."""
        out = {p: "Adjacent" for p in self.adjacent}
        for p, s in self.stats.items():
            reason = classify(s, margin, never)
            if reason:
                out[p] = reason
        return dict(sorted(out.items()))

    def disabled(self, margin: float = DEFAULT_MARGIN) -> frozenset:
        """Returns the disabled pairs at ``margin`` (m)."""
        return frozenset(self.reasons(margin))

    def reduced(self, margin: float = DEFAULT_MARGIN) -> Dict[Pair, float]:
        """Returns {pair: its own margin (m)} of the checked pairs that keep less than
        ``margin``: close in >= 95 % of the sample but in collision somewhere in it (module
        docstring), checked at ``REDUCED_MARGIN``."""
        return {
            p: min(REDUCED_MARGIN, margin)
            for p, s in sorted(self.stats.items())
            if not classify(s, margin) and reduced(s, margin)
        }


def classify(s: PairStats, margin: float, never: bool = False) -> str:
    """Returns the reason a sampled pair is disabled at ``margin`` (m), "" when it is checked."""
    if s.default < TOLERANCE and s.joints <= DEFAULT_JOINTS:
        return "Default"
    if s.near < TOLERANCE:
        return "Always"
    if s.near < margin + TOLERANCE and not s.low < TOLERANCE:  # never in collision
        return "Margin"
    if never and s.low >= margin + TOLERANCE:
        return "Never"
    return ""


def reduced(s: PairStats, margin: float) -> bool:
    """Whether a checked pair keeps ``REDUCED_MARGIN`` instead of ``margin`` (m): closer than
    the margin in >= 95 % of the sample and in collision somewhere in it."""
    return s.near < margin + TOLERANCE and s.low < TOLERANCE


# ------------------------------------------------------------------ configurations


def _joint_box(full: Any) -> List[Optional[Tuple[int, int, float, float]]]:
    """Per joint of ``full`` (1..njoints-1): (idx_q, nq, lower, upper) of its one value; None for
    a joint that is not one value (planar, spherical, free: held at neutral)."""
    out: List[Optional[Tuple[int, int, float, float]]] = []
    for j in range(1, full.njoints):
        jm = full.joints[j]
        if jm.nv != 1:
            out.append(None)
            continue
        if jm.nq == 2:  # continuous: (cos, sin)
            out.append((jm.idx_q, 2, -math.pi, math.pi))
            continue
        lo, hi = full.lowerPositionLimit[jm.idx_q], full.upperPositionLimit[jm.idx_q]
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            lo, hi = -math.pi, math.pi
        out.append((jm.idx_q, 1, float(lo), float(hi)))
    return out


def _put(
    full: Any,
    box: List[Optional[Tuple[int, int, float, float]]],
    values: Union[Sequence[float], Vector],
) -> Vector:
    q = pin.neutral(full)
    for b, v in zip(box, values):
        if b is None:
            continue
        iq, nq, _, _ = b
        if nq == 2:
            q[iq], q[iq + 1] = math.cos(v), math.sin(v)
        else:
            q[iq] = v
    return q


def default_configuration(full: Any) -> Vector:
    """Returns MoveIt's default state: each joint at 0, or at the middle of its range when 0 is not
    in it (pinocchio configuration vector)."""
    box = _joint_box(full)
    vals = [0.0 if b is None or b[2] <= 0.0 <= b[3] else 0.5 * (b[2] + b[3]) for b in box]
    return _put(full, box, vals)


def sample_configurations(full: Any, n: int = SAMPLES, seed: int = SAMPLE_SEED) -> Matrix:
    """Returns ``n`` configurations (n x full.nq) uniform within the joint limits (continuous
    joints and joints without finite limits over [-pi, pi]), numpy PCG64 seeded ``seed``."""
    box = _joint_box(full)
    u = np.random.default_rng(seed).random((n, len(box)))
    lo = np.array([b[2] if b else 0.0 for b in box])
    hi = np.array([b[3] if b else 0.0 for b in box])
    vals = lo + u * (hi - lo)
    return np.array([_put(full, box, row) for row in vals])


# ------------------------------------------------------------------ adjacency


def adjacent_pairs(
    xml: str, links_with_geometry: Set[str], rigid: Sequence[Pair] = ()
) -> Set[Pair]:
    """Returns MoveIt's adjacent pairs over the URDF's joint graph (module docstring), plus
    ``rigid`` (pairs on one rigid body)."""
    graph: Dict[str, set] = {}
    for j in parse_urdf(xml).iter("joint"):
        p, c = j.find("parent"), j.find("child")
        if p is None or c is None:
            continue
        a, b = cast(str, p.get("link")), cast(str, c.get("link"))
        graph.setdefault(a, set()).add(b)
        graph.setdefault(b, set()).add(a)
    changed = True
    while changed:
        changed = False
        for link in sorted(graph):
            if link not in links_with_geometry:
                changed = _join_neighbours(graph, link) or changed
    out = {tuple(sorted(p)) for p in rigid}
    for a, near in graph.items():
        for b in near:
            if a != b and a in links_with_geometry and b in links_with_geometry:
                out.add(tuple(sorted((a, b))))
    return cast(Set[Pair], out)


def _join_neighbours(graph: Dict[str, set], link: str) -> bool:
    """Connect every two neighbours of ``link`` in the link graph (a link without geometry
    passes adjacency through). Returns True when an edge was added."""
    changed = False
    near = sorted(graph[link])
    for i, a in enumerate(near):
        for b in near[i + 1 :]:
            if b not in graph[a]:
                graph[a].add(b)
                graph[b].add(a)
                changed = True
    return changed


# ------------------------------------------------------------------ distances


def joints_between(full: Any, joint_a: int, joint_b: int) -> int:
    """Returns the number of moving joints on the kinematic tree's path between two joints (bodies)
    of ``full``."""
    return len(set(full.supports[joint_a]) ^ set(full.supports[joint_b]))


def _link_pairs(
    full: Any, geom: Any
) -> Tuple[List[str], Dict[Pair, List[Tuple[int, int]]], List[Pair]]:
    """(link name per geometry, {link pair: geometry index pairs} on different bodies, link
    pairs on one body)."""
    objs = geom.geometryObjects
    links = [full.frames[o.parentFrame].name for o in objs]
    moving: Dict[Pair, List[Tuple[int, int]]] = {}
    rigid = set()
    for i in range(len(objs)):
        for j in range(i + 1, len(objs)):
            if links[i] == links[j]:
                continue
            key = tuple(sorted((links[i], links[j])))
            if objs[i].parentJoint == objs[j].parentJoint:
                rigid.add(key)
            else:
                moving.setdefault(key, []).append((i, j))
    return links, moving, sorted(rigid - set(moving))


def pair_distances(
    full: Any,
    geom: Any,
    groups: Sequence[List[Tuple[int, int]]],
    Q: Union[Matrix, Sequence[Vector]],
    progress: Optional[Callable[[int, int], None]] = None,
) -> Matrix:
    """Returns the signed distance (m) of each group of geometry pairs (its smallest) at each
    configuration of ``Q`` (rows: pinocchio configurations): len(Q) x len(groups). coal starts GJK
    from the previous call's result (pinocchio keeps it in the requests): the guesses are reset
    before each configuration, so that a distance does not depend on the ones computed before it
    (it did, by up to 2e-8 m on TIAGo) and the sample's order does not matter. ``progress(k,
    n)`` is called after every ``PROGRESS_EVERY`` configurations (k done of n); it may raise to
    stop the sample (``loadopt srdf``'s time budget)."""
    from .distances import GJK_TOLERANCE

    flat = [p for g in groups for p in g]
    if not flat:
        return np.zeros((len(Q), 0))
    gm = geom.copy()
    gm.removeAllCollisionPairs()
    for i, j in flat:
        gm.addCollisionPair(pin.CollisionPair(i, j))
    data, gdata = full.createData(), pin.GeometryData(gm)
    requests = list(gdata.distanceRequests)
    for req in requests:
        req.gjk_tolerance = GJK_TOLERANCE
    guess = [(r.cached_gjk_guess.copy(), r.cached_support_func_guess.copy()) for r in requests]
    starts = np.cumsum([0] + [len(g) for g in groups[:-1]])
    out = np.empty((len(Q), len(groups)))
    results = gdata.distanceResults
    for k, q in enumerate(Q):
        for req, (g, s) in zip(requests, guess):
            req.cached_gjk_guess, req.cached_support_func_guess = g, s
        pin.computeDistances(full, data, gm, gdata, np.asarray(q))
        d = np.fromiter((r.min_distance for r in results), float, len(flat))
        out[k] = np.minimum.reduceat(d, starts)
        if progress is not None and (k + 1) % PROGRESS_EVERY == 0:
            progress(k + 1, len(Q))
    return out


def statistics(
    D: Matrix, d_default: Vector, joints: Optional[Sequence[int]] = None
) -> List[PairStats]:
    """Returns the ``PairStats`` per column of the sampled distances ``D`` (samples x pairs, m),
    with the default distances ``d_default`` and the joints between (``joints``, default 0)."""
    n = D.shape[0]
    k = max(1, math.ceil(ALWAYS_FRACTION * n - 1e-9))  # count >= 0.95 n  <=>  k-th smallest
    srt = np.sort(D, axis=0)
    joints = [0] * D.shape[1] if joints is None else joints
    return [
        PairStats(
            float(d_default[c]),
            float(srt[0, c]),
            float(srt[-1, c]),
            float(srt[k - 1, c]),
            int(joints[c]),
        )
        for c in range(D.shape[1])
    ]


# ------------------------------------------------------------------ the rule

_cache: "OrderedDict[tuple, PairRule]" = OrderedDict()
_cache_lock = threading.Lock()


def _key(xml: str, meshes: Sequence[str], samples: int, seed: int) -> tuple:
    h = hashlib.sha256(xml.encode("utf-8", "replace"))
    for path in meshes:
        try:
            st = os.stat(path)
            h.update(f"{path}:{st.st_size}:{st.st_mtime_ns}".encode())
        except OSError:
            h.update(path.encode())
    return (h.hexdigest(), int(samples), int(seed))


def compute_rule(
    full: Any,
    geom: Any,
    xml: str,
    samples: int = SAMPLES,
    seed: int = SAMPLE_SEED,
    meshes: Sequence[str] = (),
    progress: Optional[Callable[[int, int], None]] = None,
) -> PairRule:
    """Returns the rule's sample for the full model ``full`` and its collision ``geom`` (built from
    the URDF ``xml`` with the mesh files ``meshes``); kept per process (the same URDF, meshes,
    sample size and seed give the same sample), at most 8 URDFs. ``progress``: as
    ``pair_distances``'s, over the sample."""
    key = _key(xml, meshes, samples, seed)
    with _cache_lock:
        if key in _cache:
            _cache.move_to_end(key)
            return _cache[key]
    links, moving, rigid = _link_pairs(full, geom)
    adjacent = adjacent_pairs(xml, set(links), rigid)
    sampled = [p for p in sorted(moving) if p not in adjacent]
    groups = [moving[p] for p in sampled]
    Q = sample_configurations(full, samples, seed)
    d0 = pair_distances(full, geom, groups, [default_configuration(full)])[0]
    objs = geom.geometryObjects
    apart = [
        joints_between(full, objs[g[0][0]].parentJoint, objs[g[0][1]].parentJoint) for g in groups
    ]
    stats = statistics(pair_distances(full, geom, groups, Q, progress), d0, apart)
    rule = PairRule(sorted(set(links)), adjacent, dict(zip(sampled, stats)), samples, seed)
    with _cache_lock:
        _cache[key] = rule
        while len(_cache) > _CACHE_SIZE:
            _cache.popitem(last=False)
    return rule


def sampled_range(
    model: "Robot", geom: Any, links: List[str], pair: Pair, samples: int = SAMPLES
) -> Optional[PairStats]:
    """Returns the ``PairStats`` of one link pair over ``samples`` configurations of a
    ``RobotModel``'s free joints (its reduced model and ``geom``; the rule's seed), None if the
    pair has no geometry pair on different bodies. For the status-14 report: can the free joints
    separate the pair?"""
    m = model.pin_model
    objs = geom.geometryObjects
    want = set(pair)
    group = [
        (i, j)
        for i in range(len(objs))
        for j in range(i + 1, len(objs))
        if {links[i], links[j]} == want and objs[i].parentJoint != objs[j].parentJoint
    ]
    if not group:
        return None
    rng = np.random.default_rng(SAMPLE_SEED)
    lo = np.where(np.isfinite(model.lower), model.lower, -math.pi)
    hi = np.where(np.isfinite(model.upper), model.upper, math.pi)
    Q = [model.to_pinocchio(q) for q in lo + rng.random((samples, model.nq)) * (hi - lo)]
    D = pair_distances(m, geom, [group], Q)
    d0 = pair_distances(m, geom, [group], [model.to_pinocchio(model.neutral())])[0]
    return statistics(D, d0)[0]
