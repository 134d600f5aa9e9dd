"""The distance constraints' broad phase (loadopt_ros/collision/broadphase.py) and the shared
self-pair template (CollisionModel.self_pair_set): the culling never drops a pair that is within
margin + CUTOFF, checked against coal called on every pair (all-pairs, independent of PairSet),
on random configurations of every robot kind the benchmark uses (primitives, meshes' convex
hulls, boxes, spheres, cylinders and half-space obstacles).
"""

import numpy as np
import pinocchio as pin
import pytest

import coal
from loadopt_ros import collision
from loadopt_ros.collision import Obstacle
from solver_common import collision_models

OBSTACLES = (
    Obstacle("table", "plane", (0, 0, 1, 0.05)),
    Obstacle("tilted", "plane", (0.3, -0.2, 1.0, 0.1), position=(0.2, 0.0, 0.0)),
    Obstacle("box", "box", (0.2, 0.3, 0.1), position=(0.4, -0.2, 0.25)),
    Obstacle("ball", "sphere", (0.08,), position=(0.3, 0.1, 0.4)),
    Obstacle("post", "cylinder", (0.04, 0.5), position=(0.25, -0.3, 0.25)),
)


def _all_pairs_coal(ps, model, q):
    """Signed distance of every pair of ``ps`` by coal directly (geometry placed from a fresh
    pinocchio forward kinematics), m."""
    m = model.pin_model
    d = m.createData()
    pin.forwardKinematics(m, d, model.to_pinocchio(q))
    objs = ps.geom.geometryObjects
    out = np.empty(len(ps.pairs))
    for k, (i, j) in enumerate(ps.pairs):
        tf = []
        for o in (objs[i], objs[j]):
            M = d.oMi[o.parentJoint] * o.placement
            tf.append(coal.Transform3s(M.rotation, M.translation))
        req, res = coal.DistanceRequest(), coal.DistanceResult()
        req.gjk_tolerance = collision.GJK_TOLERANCE
        out[k] = coal.distance(objs[i].geometry, tf[0], objs[j].geometry, tf[1], req, res)
    return out


@pytest.fixture(scope="module")
def models():
    return collision_models()


@pytest.mark.parametrize("name", ["yumi", "ur5e_track", "panda"])
@pytest.mark.parametrize("kind", ["self", "obstacles"])
def test_culling_never_drops_a_pair_within_the_cutoff(models, name, kind):
    model = models[name]
    cm = model.collision_model()
    margin = 0.01
    ps = cm.self_pair_set(margin) if kind == "self" else cm.obstacle_pair_set(OBSTACLES, margin)
    thr = margin + collision.CUTOFF
    rng = np.random.default_rng(11)
    n_near = n_culled = n_planes = 0
    for q in rng.uniform(model.lower, model.upper, size=(40, model.nq)):
        ref = _all_pairs_coal(ps, model, q)
        bound = ps._lower_bounds(q)
        # a lower bound of every separated pair's distance (GJK: exact to 1e-9 m); coal's
        # penetration depth of some shape pairs (sphere in a cylinder) is not the smallest
        # translation, so a penetrating pair may have coal's d below the bound: it is never
        # culled either (its bound is below 0)
        sep = ref >= 0
        assert np.all(bound[sep] <= ref[sep] + 1e-9), np.array(ps.names)[sep][
            bound[sep] > ref[sep] + 1e-9
        ]
        assert np.all(bound[~sep] < 0)
        d = ps.distances(q)
        near = ref < thr
        # every pair within the cutoff has its exact distance ...
        assert np.allclose(d[near], ref[near], atol=1e-6), np.array(ps.names)[near]
        # ... the others a lower bound at or above the cutoff: value() is the constant CUTOFF
        assert np.all(d[~near] <= ref[~near] + 1e-6)  # exact (GJK tolerance) or a bound
        assert np.all(np.minimum(d, thr)[~near] == pytest.approx(thr))
        n_near += int(near.sum())
        n_culled += int((bound >= thr).sum())
        n_planes += sum(1 for k in np.flatnonzero(bound >= thr) if ps.names[k][1] in ("table",))
    assert n_near > 0 and n_culled > 0
    if kind == "obstacles":
        assert n_planes > 0  # the half-space bound culls links far above the table


def test_half_space_bound_is_the_sphere_distance_from_the_plane(models):
    model = models["ur5e_track"]
    ps = model.collision_model().obstacle_pair_set(OBSTACLES[:1], 0.0)
    b = ps._bounds
    q = model.neutral()
    bound = ps._lower_bounds(q)
    m, d = model.pin_model, model.pin_model.createData()
    pin.forwardKinematics(m, d, model.to_pinocchio(q))
    objs = ps.geom.geometryObjects
    for k, (i, j) in enumerate(ps.pairs):
        o = objs[i]  # the robot geometry; j is the plane on the base
        centre = d.oMi[o.parentJoint].act(b.centres[i])  # the sphere's centre, joint frame
        plane_z = (d.oMi[objs[j].parentJoint] * objs[j].placement).translation[2] + 0.05
        assert bound[k] == pytest.approx(centre[2] - plane_z - b.radii[i], abs=1e-12)


def test_self_pair_set_siblings_share_geometry_but_not_state(models):
    model = models["yumi"]
    cm = model.collision_model()
    a, b = cm.self_pair_set(0.01), cm.self_pair_set(0.02)
    assert a is not b and a.geom is b.geom and a._bounds is b._bounds
    assert a.data is not b.data and a.gdata is not b.gdata
    names = [(cm.links[i], cm.links[j]) for i, j in cm.self_pairs]
    fresh = collision.PairSet(model, cm.geom.copy(), cm.self_pairs, names, 0.02)
    rng = np.random.default_rng(12)
    q1, q2 = rng.uniform(model.lower, model.upper, size=(2, model.nq))
    va = a.value(q1).copy()
    vb = b.value(q2).copy()
    assert np.array_equal(a.value(q1), va)  # b's call left a's cache alone
    assert np.array_equal(vb, fresh.value(q2))
    assert np.array_equal(b.jacobian(q2), fresh.jacobian(q2))
    assert a.margin == 0.01 and b.margin == 0.02
    assert a.gdata.collisionRequests[0].security_margin == pytest.approx(0.01 - collision.SLACK)
    assert b.gdata.collisionRequests[0].security_margin == pytest.approx(0.02 - collision.SLACK)


@pytest.mark.parametrize("name", ["yumi", "panda"])
def test_closest_pair_is_the_all_pairs_minimum(models, name):
    """``closest`` stops early on the broad-phase bounds; it must still find the minimum of
    coal over every pair (with obstacles: a plane and a box)."""
    model = models[name]
    cm = model.collision_model()
    rng = np.random.default_rng(13)
    for ps in (cm.self_pair_set(0.01), cm.obstacle_pair_set(OBSTACLES[:3], 0.01)):
        for q in rng.uniform(model.lower, model.upper, size=(15, model.nq)):
            ref = _all_pairs_coal(ps, model, q)
            cl = ps.closest(q)
            assert cl.distance == pytest.approx(ref.min(), abs=1e-6)
            assert (cl.name_a, cl.name_b) == ps.names[int(np.argmin(ref))] or abs(
                ref[ps.names.index((cl.name_a, cl.name_b))] - ref.min()
            ) <= 1e-6


@pytest.mark.parametrize("name", ["yumi", "ur5e_track", "panda"])
@pytest.mark.parametrize("kind", ["self", "obstacles"])
def test_motion_bound_holds_against_coal(models, name, kind):
    """``MotionBounds``: d(q2) >= d(q1) - L |q2 - q1| for every usable pair apart at q1, with
    coal's distances over every pair at both (steps of 0.01-0.5 rad | m; ur5e_track has a
    prismatic track), and the bound is not void (it proves some pairs beyond the cutoff)."""
    model = models[name]
    cm = model.collision_model()
    ps = cm.self_pair_set(0.01) if kind == "self" else cm.obstacle_pair_set(OBSTACLES, 0.01)
    motion = ps._motion
    assert motion.usable.any()
    thr = 0.01 + collision.CUTOFF
    rng = np.random.default_rng(21)
    proved = 0
    for scale in (0.01, 0.1, 0.5):
        for q1 in rng.uniform(model.lower, model.upper, size=(6, model.nq)):
            q2 = np.clip(q1 + rng.normal(scale=scale, size=model.nq), model.lower, model.upper)
            d1, d2 = _all_pairs_coal(ps, model, q1), _all_pairs_coal(ps, model, q2)
            Q1 = np.tile(q1, (len(d1), 1))
            lb = motion.lower(q2, Q1, np.where(motion.usable & (d1 > 0), d1, -np.inf))
            assert np.all(lb <= d2 + 1e-9), np.array(ps.names)[lb > d2 + 1e-9]
            proved += int(np.sum(lb >= thr))
    assert proved > 0


@pytest.mark.parametrize("name", ["yumi", "panda"])
def test_distances_along_small_steps_with_the_motion_bound(models, name):
    """Along a walk of small steps (as SLSQP's iterates) ``PairSet.distances`` keeps the
    distances of pairs beyond the cutoff and skips their exact distance while the joints move
    little: still every pair within the cutoff exact and every other a lower bound at or above
    it (coal over every pair at every step); fewer exact distances than without the bound."""
    model = models[name]
    ps = model.collision_model().self_pair_set(0.01).fresh()
    thr = ps.margins + collision.CUTOFF
    rng = np.random.default_rng(22)
    for q in rng.uniform(model.lower + 0.3, model.upper - 0.3, size=(200, model.nq)):
        # a start where the sphere bound asks for exact distances of pairs beyond the cutoff
        if np.sum(ps._lower_bounds(q) < thr) > np.sum(_all_pairs_coal(ps, model, q) < thr) + 2:
            break
    exact = sphere = 0
    for _ in range(30):
        q = np.clip(q + rng.normal(scale=0.01, size=model.nq), model.lower, model.upper)
        ref = _all_pairs_coal(ps, model, q)
        d = ps.distances(q)
        near = ref < thr
        assert np.allclose(d[near], ref[near], atol=1e-6)
        assert np.all(d[~near] >= thr[~near]) and np.all(d[~near] <= ref[~near] + 1e-6)
        exact += len(ps._near)
        sphere += int(np.sum(ps._lower_bounds(q) < thr))
    assert exact < sphere


def _aabb_sphere(o):
    """coal's own bounding sphere of a geometry (its local AABB's centre and radius), m."""
    o.geometry.computeLocalAABB()
    return np.asarray(o.geometry.aabb_center, dtype=float), float(o.geometry.aabb_radius)


@pytest.mark.parametrize("name", ["yumi", "ur5e_track", "panda"])
def test_enclosing_spheres_hold_their_geometry_and_are_tighter(models, name):
    """``broadphase.enclosing_sphere``: never larger than coal's AABB sphere, smaller for the
    cylinders and convex hulls; every hull vertex inside; and, checked by coal itself, a small
    ball just outside the sphere in any of 200 directions does not touch the geometry."""
    objs = models[name].collision_model().geom.geometryObjects
    rng = np.random.default_rng(31)
    tighter = 0
    for o in objs:
        g = o.geometry
        c, r = collision.broadphase.enclosing_sphere(g)
        _, r0 = _aabb_sphere(o)
        assert r <= r0
        kind = type(g).__name__
        if kind in ("Cylinder", "Convex"):
            assert r < r0 - 1e-4, o.name
            tighter += 1
        if kind == "Convex":
            V = collision.broadphase._hull_vertices(g)
            assert np.all(np.linalg.norm(V - c, axis=1) <= r), o.name
        u = rng.normal(size=(200, 3))
        u /= np.linalg.norm(u, axis=1)[:, None]
        ball = coal.Sphere(1e-4)
        for p in c + (r + 2e-4) * u:
            req, res = coal.DistanceRequest(), coal.DistanceResult()
            d = coal.distance(
                g, coal.Transform3s(), ball, coal.Transform3s(np.eye(3), p), req, res
            )
            assert d > 0, (o.name, d)
    assert tighter > 0


@pytest.mark.parametrize("name", ["yumi", "ur5e_track", "panda"])
def test_sphere_bounds_are_lower_bounds_of_coal_on_many_configurations(models, name):
    """The bound of every pair (self pairs, and the cell with a floor plane) below coal's exact
    distance on 150 random configurations, and it proves more pairs beyond the cutoff than the
    bound with coal's AABB spheres would."""
    model = models[name]
    cm = model.collision_model()
    rng = np.random.default_rng(32)
    floor = (Obstacle("floor", "plane", (0, 0, 1, -0.02)),) + OBSTACLES[2:]
    for ps in (cm.self_pair_set(0.01), cm.obstacle_pair_set(floor, 0.01)):
        objs = ps.geom.geometryObjects
        finite = np.isfinite(ps._bounds.radii)
        # coal's AABB spheres in the joints' frames (the half-spaces' left out: no finite sphere)
        c0 = np.array(
            [
                o.placement.act(_aabb_sphere(o)[0]) if f else np.zeros(3)
                for o, f in zip(objs, finite)
            ]
        )
        r0 = np.array([_aabb_sphere(o)[1] if f else 0.0 for o, f in zip(objs, finite)])
        I, J = np.array(ps.pairs).T
        both = finite[I] & finite[J]
        thr = 0.01 + collision.CUTOFF
        culled = culled_aabb = 0
        m, d = model.pin_model, model.pin_model.createData()
        for q in rng.uniform(model.lower, model.upper, size=(150, model.nq)):
            ref = _all_pairs_coal(ps, model, q)
            bound = ps._lower_bounds(q)
            sep = ref >= 0
            assert np.all(bound[sep] <= ref[sep] + 1e-9), np.array(ps.names)[sep][
                bound[sep] > ref[sep] + 1e-9
            ]
            assert np.all(bound[~sep] < 0)
            pin.forwardKinematics(m, d, model.to_pinocchio(q))
            w = np.array([d.oMi[o.parentJoint].act(c) for o, c in zip(objs, c0)])
            old = np.linalg.norm(w[I] - w[J], axis=1) - r0[I] - r0[J]
            culled += int(np.sum(bound[both] >= thr))
            culled_aabb += int(np.sum(old[both] >= thr))
        print(
            name, len(ps.pairs), "pairs: proved beyond the cutoff", culled, "against", culled_aabb
        )
        assert culled > culled_aabb
