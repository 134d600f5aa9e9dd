"""The automatic collision-pair rule (collision/pair_rule.py): its pairs and reasons on
TIAGo and the Panda from their URDFs alone (example-robot-data, pinned), checked against the
Franka SRDF and against distances computed here independently (pinocchio's own URDF and mesh
loading, our own sample, coal called directly); determinism; the tolerance at the margin; pairs
that follow each solve's margin; TIAGo's reachable poses answered with collision on.

The SRDF verb and the status-14 report: test/test_srdf_verb.py."""

import math

import coal
import numpy as np
import pinocchio as pin
import pytest

from loadopt_ros.collision import pair_rule as pr
from loadopt_ros.collision.geometry import load_geometry
from loadopt_ros.collision.srdf import read_srdf_reasons
from loadopt_ros.model import RobotModel
from loadopt_ros.search import solve
from loadopt_ros.task import LoadTask
from solver_common import erd_file, panda_urdf

TIAGO = erd_file("tiago_description/robots/tiago_no_hand.urdf")
TIAGO_HELD = {"wheel_left_joint": 0.0, "wheel_right_joint": 0.0}
TIAGO_HELD.update({"head_1_joint": 0.0, "head_2_joint": 0.0})


def tiago(**kw):
    return RobotModel.from_urdf(TIAGO, "arm_tool_link", "base_footprint", TIAGO_HELD, **kw)


def rule_of(path):
    xml = open(path).read()
    full = pin.buildModelFromXML(xml)
    geom, meshes = load_geometry(full, xml, str(pin_dir(path)), ())
    return pr.compute_rule(full, geom, xml, meshes=meshes)


def pin_dir(path):
    import pathlib

    return pathlib.Path(path).parent


class Independent:
    """The URDF's collision geometry loaded by pinocchio itself (its own mesh lookup through the
    share folder), convex hulls, and coal's signed distance of a link pair at a configuration."""

    def __init__(self, path):
        share = path.split("example-robot-data")[0]
        self.model = pin.buildModelFromUrdf(path)
        self.geom = pin.buildGeomFromUrdf(
            self.model, path, pin.GeometryType.COLLISION, package_dirs=[share]
        )
        for o in self.geom.geometryObjects:
            if hasattr(o.geometry, "buildConvexHull"):
                o.geometry.buildConvexHull(True, "Qt")
                o.geometry = o.geometry.convex
        self.data = self.model.createData()
        self.links = [self.model.frames[o.parentFrame].name for o in self.geom.geometryObjects]

    def sample(self, n, seed):
        """n configurations uniform in the limits (continuous joints: an angle in [-pi, pi])."""
        rng, m, out = np.random.default_rng(seed), self.model, []
        for _ in range(n):
            q = pin.neutral(m)
            for j in range(1, m.njoints):
                jm = m.joints[j]
                if jm.nq == 2:
                    a = rng.uniform(-math.pi, math.pi)
                    q[jm.idx_q : jm.idx_q + 2] = [math.cos(a), math.sin(a)]
                else:
                    lo, hi = m.lowerPositionLimit[jm.idx_q], m.upperPositionLimit[jm.idx_q]
                    q[jm.idx_q] = rng.uniform(lo, hi)
            out.append(q)
        return out

    def distance(self, q, a, b):
        pin.forwardKinematics(self.model, self.data, q)
        req = coal.DistanceRequest()
        req.enable_signed_distance = True
        best = np.inf
        objs = self.geom.geometryObjects
        for i, oi in enumerate(objs):
            for j, oj in enumerate(objs):
                if self.links[i] != a or self.links[j] != b:
                    continue
                Mi = self.data.oMi[oi.parentJoint] * oi.placement
                Mj = self.data.oMi[oj.parentJoint] * oj.placement
                d = coal.distance(
                    oi.geometry,
                    coal.Transform3s(Mi.rotation, Mi.translation),
                    oj.geometry,
                    coal.Transform3s(Mj.rotation, Mj.translation),
                    req,
                    coal.DistanceResult(),
                )
                best = min(best, d)
        return best

    def fraction_below(self, a, b, x, n=300, seed=2024):
        return float(np.mean([self.distance(q, a, b) < x for q in self.sample(n, seed)]))


@pytest.fixture(scope="module")
def tiago_rule():
    return rule_of(TIAGO)


@pytest.fixture(scope="module")
def tiago_own():
    return Independent(TIAGO)


def test_tiago_wrist_pairs_are_disabled_by_the_margin_rule(tiago_rule, tiago_own):
    reasons = tiago_rule.reasons(0.01)
    # the wrist pairs the issue names: never 10 mm apart, whatever the joints do
    assert reasons[("arm_5_link", "arm_tool_link")] == "Margin"
    assert reasons[("arm_5_link", "wrist_ft_link")] == "Margin"
    for a, b in (("arm_5_link", "arm_tool_link"), ("arm_5_link", "wrist_ft_link")):
        assert tiago_own.fraction_below(a, b, 0.01) >= pr.ALWAYS_FRACTION
    # a pair kept at 0.01 m that no configuration separates by 15 mm: Margin at 0.015 m
    pair = ("arm_6_link", "wrist_ft_tool_link")
    assert pair not in reasons and tiago_rule.reasons(0.015)[pair] == "Margin"
    assert tiago_own.fraction_below(*pair, 0.01) < pr.ALWAYS_FRACTION
    assert tiago_own.fraction_below(*pair, 0.015) >= pr.ALWAYS_FRACTION
    # MoveIt's adjacency: through the geometry-less arm_7_link and caster_*_1_link, and through
    # fixed joints only (the antennas on the base)
    assert "arm_7_link" not in tiago_rule.links
    assert reasons[("arm_6_link", "arm_tool_link")] == "Adjacent"
    assert reasons[("base_link", "caster_front_left_2_link")] == "Adjacent"
    assert reasons[("base_antenna_left_link", "torso_fixed_link")] == "Adjacent"
    for k in range(1, 6):
        assert reasons[(f"arm_{k}_link", f"arm_{k + 1}_link")] == "Adjacent"
    # the arm against the wheels stays checked (2 of the 8 poses put the arm there)
    wheels = [p for p in tiago_rule.stats if "wheel" in p[0] + p[1] and "arm" in p[0] + p[1]]
    assert wheels and not any(p in reasons for p in wheels)
    assert set(reasons.values()) <= set(pr.REASONS) - {"Never"}


def test_panda_default_and_adjacent_pairs_are_the_franka_srdfs():
    franka = read_srdf_reasons(panda_urdf().replace("urdf/panda.urdf", "srdf/panda.srdf"))
    ours = rule_of(panda_urdf()).reasons(0.01)
    for reason in ("Adjacent", "Default"):
        theirs = {p for p, r in franka.items() if r == reason}
        assert {p for p, r in ours.items() if r == reason} == theirs, reason
    assert ("panda_link5", "panda_link7") in ours  # the pair that made 5 of 24 answers worse
    # independently: MoveIt's default state (0, or the middle of a range without 0) collides
    own = Independent(panda_urdf())
    m = own.model
    q = pin.neutral(m)
    for j in range(1, m.njoints):
        i = m.joints[j].idx_q
        lo, hi = m.lowerPositionLimit[i], m.upperPositionLimit[i]
        q[i] = 0.0 if lo <= 0.0 <= hi else 0.5 * (lo + hi)
    assert own.distance(q, "panda_link5", "panda_link7") < 0
    assert own.distance(q, "panda_hand", "panda_link5") < 0


def test_far_links_colliding_in_the_default_pose_stay_checked():
    """YuMi's all-zero pose crosses its arms: MoveIt's Default would drop the gripper pairs."""
    from loadopt_ros import robots

    path = str(robots.model_info("yumi").urdf_path)
    rule = rule_of(path)
    pair = ("yumi_gripper_l", "yumi_gripper_r")
    stats = rule.stats[pair]
    assert stats.joints > pr.DEFAULT_JOINTS and stats.high > 1.0
    assert pair not in rule.reasons(0.01)
    own = Independent(path)
    assert own.distance(pin.neutral(own.model), *pair) < 0  # they do collide at all zeros


def test_the_rule_is_deterministic_and_independent_of_the_sample_order(tiago_rule):
    xml = open(TIAGO).read()
    full = pin.buildModelFromXML(xml)
    geom, _ = load_geometry(full, xml, str(pin_dir(TIAGO)), ())
    pr._cache.clear()
    again = rule_of(TIAGO)
    assert again is not tiago_rule and again.stats == tiago_rule.stats
    assert again.reasons(0.01) == tiago_rule.reasons(0.01)
    Q = pr.sample_configurations(full, 200, 7)
    assert np.array_equal(Q, pr.sample_configurations(full, 200, 7))
    links, moving, _ = pr._link_pairs(full, geom)
    groups = [moving[p] for p in sorted(moving)]
    D = pr.pair_distances(full, geom, groups, Q)
    d0 = D[0]
    perm = np.random.default_rng(1).permutation(len(Q))
    D2 = pr.pair_distances(full, geom, groups, Q[perm])
    assert pr.statistics(D2, d0) == pr.statistics(D, d0)


def _spheres_urdf(gap_b, gap_c):
    """Base sphere a (r 0.1); a box link m one revolute joint up; on m, spheres b and c on the
    common joint axis (their distance to a cannot change): a-b apart by gap_b, a-c by gap_c (m);
    and a box e joined to m through the geometry-less link n."""

    def sphere(z, r=0.1):
        return (
            f'<collision><origin xyz="0 0 {z!r}"/><geometry><sphere radius="{r}"/></geometry>'
            "</collision>"
        )

    def box(x, z):
        return (
            f'<collision><origin xyz="{x} 0 {z}"/><geometry><box size="0.05 0.05 0.05"/>'
            "</geometry></collision>"
        )

    def joint(name, parent, child):
        return (
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link='
            f'"{child}"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" '
            'velocity="1"/></joint>'
        )

    return (
        '<robot name="spheres">'
        f'<link name="a">{sphere(0.0)}</link><link name="m">{box(0.8, 0.0)}</link>'
        f'<link name="b">{sphere(0.2 + gap_b)}</link><link name="c">{sphere(-0.2 - gap_c)}</link>'
        f'<link name="n"/><link name="e">{box(0.8, 0.5)}</link>'
        f"{joint('j1', 'a', 'm')}{joint('j2', 'm', 'b')}{joint('j3', 'm', 'c')}"
        f"{joint('j4', 'm', 'n')}{joint('j5', 'n', 'e')}"
        "</robot>"
    )


def test_a_constant_distance_at_the_margin_is_disabled_on_every_machine():
    xml = _spheres_urdf(0.01, 0.0105)
    full = pin.buildModelFromXML(xml)
    geom, _ = load_geometry(full, xml, None, ())
    rule = pr.compute_rule(full, geom, xml, samples=100)
    ab, ac = rule.stats[("a", "b")], rule.stats[("a", "c")]
    # 0.2 + 0.01 - 0.2 is not 0.01 in floating point: the tolerance decides, not the rounding
    assert abs(ab.low - 0.01) < 1e-9 and abs(ab.high - ab.low) < 1e-9 and ab.joints == 2
    assert rule.reasons(0.01)[("a", "b")] == "Margin"
    assert ("a", "c") not in rule.reasons(0.01)  # 10.5 mm: separable by 10 mm, kept
    assert rule.reasons(0.011)[("a", "c")] == "Margin"
    assert abs(ac.near - 0.0105) < 1e-9
    # MoveIt's adjacency: one joint, or through the geometry-less n
    assert {("a", "m"), ("b", "m"), ("c", "m"), ("e", "m")} == rule.adjacent


def test_each_solve_checks_the_pairs_of_its_own_margin(tiago_rule):
    assert pr.DEFAULT_MARGIN == LoadTask([0, 0, 0], [0, 0, 0, 1], [0] * 6).collision_margin
    cm = tiago().collision_model()
    assert cm.source == "auto" and cm.rule.stats == tiago_rule.stats

    def names(margin):
        return {tuple(sorted(n)) for n in cm.self_pair_set(margin).names}

    wrist = ("arm_5_link", "arm_tool_link")
    assert wrist not in names(0.01) and wrist in names(0.004)  # 4.3 .. 6.6 mm apart
    assert cm.disabled == cm.disabled_at(0.01) and wrist in cm.disabled
    assert len(cm.self_pairs_at(0.004)) > len(cm.self_pairs_at(0.01))


def _kept_distances(model, q, margin):
    """Smallest signed distance (m) over the pairs the rule keeps at ``margin``, coal at
    pinocchio's placements (not the solver's PairSet)."""
    cm = model.collision_model()
    m, d = model.pin_model, model.pin_model.createData()
    pin.forwardKinematics(m, d, model.to_pinocchio(q))
    objs = cm.geom.geometryObjects
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    best = np.inf
    for i, j in cm.self_pairs_at(margin):
        Mi = d.oMi[objs[i].parentJoint] * objs[i].placement
        Mj = d.oMi[objs[j].parentJoint] * objs[j].placement
        dist = coal.distance(
            objs[i].geometry,
            coal.Transform3s(Mi.rotation, Mi.translation),
            objs[j].geometry,
            coal.Transform3s(Mj.rotation, Mj.translation),
            req,
            coal.DistanceResult(),
        )
        best = min(best, dist)
    return best


def tiago_poses(model, n=8, seed=3):
    """TCP poses of n random configurations that are collision-free over every pair the rule
    keeps (the issue's 8 reachable poses were answered 14 before)."""
    rng, out = np.random.default_rng(seed), []
    while len(out) < n:
        q = model.lower + rng.random(model.nq) * (model.upper - model.lower)
        if _kept_distances(model, q, 0.0) > 0.0:
            out.append(model.tcp_pose(q))
    return out


def test_tiago_reachable_poses_are_answered_with_collision_on_by_default():
    model = tiago()
    for p, R in tiago_poses(model):
        task = LoadTask(p, R, np.array([0.0, 0.0, -20.0, 0.0, 0.0, 0.0]), time_budget=2.0)
        assert task.collision  # the default
        res = solve(model, task)
        assert res.success and res.collision_checked, res.message
        assert _kept_distances(model, res.q, 0.01) >= 0.01 - 1e-4
