"""Collision model, distances and their gradients, obstacles, the SRDF.

Independent checks: coal called directly on the geometry placed by the model's own forward
kinematics, closed-form sphere distances, central finite differences of the distances.
"""

import numpy as np
import pinocchio as pin
import pytest

import coal
from loadopt_ros import collision
from loadopt_ros.collision import Obstacle, obstacle_from_dict
from loadopt_ros.exceptions import InvalidTask, ModelError
from loadopt_ros.manifold import TaskManifold
from loadopt_ros.task import LoadTask
from solver_common import panda, panda_srdf, panda_urdf, shipped

PUSH = [0.0, 0.0, -5.0, 0.0, 0.0, 0.0]


@pytest.fixture(scope="module")
def yumi():
    return shipped("yumi")


def _coal_distance(model, cm, pair, q):
    """Signed distance of one pair by coal directly, placing both geometries with pinocchio's
    joint placements of the model at q (not through PairSet)."""
    m = model.pin_model
    d = m.createData()
    pin.forwardKinematics(m, d, model.to_pinocchio(q))
    objs = [cm.geom.geometryObjects[g] for g in pair]
    tf = []
    for o in objs:
        M = d.oMi[o.parentJoint] * o.placement
        tf.append(coal.Transform3s(M.rotation, M.translation))
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    req.gjk_tolerance = 1e-9
    return coal.distance(objs[0].geometry, tf[0], objs[1].geometry, tf[1], req, res)


def test_self_distances_match_coal_called_directly(yumi):
    cm = yumi.collision_model()
    ps = cm.self_pair_set(0.01)
    rng = np.random.default_rng(3)
    checked = 0
    for q in rng.uniform(yumi.lower, yumi.upper, size=(10, yumi.nq)):
        d = ps.distances(q)
        for k, pair in enumerate(ps.pairs):
            ref = _coal_distance(yumi, cm, pair, q)
            if ref < ps.margin + collision.CUTOFF:
                assert d[k] == pytest.approx(ref, abs=1e-6), ps.names[k]
                checked += 1
            else:  # culled: the sphere bound is a lower bound, above the cutoff
                assert ps.margin + collision.CUTOFF <= d[k] <= ref + 1e-9
    assert checked > 20


def _fd_errors(ps, q, h=1e-5):
    v, J = ps.value(q).copy(), ps.jacobian(q).copy()
    Jn = np.zeros_like(J)
    for k in range(len(q)):
        dq = np.zeros(len(q))
        dq[k] = h
        Jn[:, k] = (ps.value(q + dq) - ps.value(q - dq)) / (2 * h)
    return v, J, Jn


def test_distance_gradient_matches_finite_differences(yumi):
    ps = yumi.collision_model().self_pair_set(0.01)
    rng = np.random.default_rng(4)
    n_sep = n_pen = 0
    for q in rng.uniform(yumi.lower, yumi.upper, size=(25, yumi.nq)):
        v, J, Jn = _fd_errors(ps, q)
        for k in np.flatnonzero(v < collision.CUTOFF - 1e-3):
            scale = max(1.0, np.abs(Jn[k]).max())
            if v[k] + ps.margin > 1e-4:  # separated: GJK, smooth
                assert np.abs(J[k] - Jn[k]).max() <= 1e-4 * scale, ps.names[k]
                n_sep += 1
            else:  # penetrating: EPA (its tolerance 1e-6 m makes the differences noisier)
                assert np.abs(J[k] - Jn[k]).max() <= 5e-2 * scale, ps.names[k]
                n_pen += 1
    assert n_sep > 20 and n_pen > 0


def test_sphere_obstacle_distance_closed_form():
    model = shipped("yumi_right")
    cm = model.collision_model()
    ob = Obstacle("ball", "sphere", (0.05,), position=(0.4, -0.2, 0.3))
    ps = cm.obstacle_pair_set([ob], 0.0)
    # the shoulder sphere of link_1 (radius 0.05 at the joint origin): a closed form
    k = next(
        i
        for i, (a, _) in enumerate(ps.names)
        if a == "yumi_link_1_r"
        and isinstance(cm.geom.geometryObjects[ps.pairs[i][0]].geometry, coal.Sphere)
    )
    rng = np.random.default_rng(5)
    for q in rng.uniform(model.lower, model.upper, size=(5, model.nq)):
        pin.forwardKinematics(model.pin_model, model.data, model.to_pinocchio(q))
        o = model.oMb.actInv(model.data.oMi[1].translation)
        ref = np.linalg.norm(o - np.array(ob.position)) - 0.05 - 0.05
        assert ps.closest(q) is not None
        assert ps.distances(q)[k] == pytest.approx(ref, abs=1e-7)
        v, J, Jn = _fd_errors(ps, q)
        assert np.abs(J - Jn).max() <= 1e-4


def test_plane_obstacle_is_the_solid_below():
    model = shipped("ur5e_track")
    cm = model.collision_model()
    below = Obstacle("floor", "plane", (), position=(0, 0, -5.0))
    above = Obstacle("ceiling", "plane", (0, 0, -1, -5.0))  # solid z >= 5 m
    q = model.neutral()
    for ob in (below, above):
        d = cm.obstacle_pair_set([ob], 0.0).closest(q).distance
        assert 3.0 < d < 6.0, ob


def test_auto_rule_disables_adjacent_links_and_matches_the_shipped_srdf():
    auto = shipped("yumi_right").collision_model()
    assert auto.source == "auto"
    assert ("yumi_link_1_r", "yumi_link_2_r") in auto.disabled
    assert ("yumi_body", "yumi_link_1_r") in auto.disabled
    from loadopt_ros import robots

    srdf = robots.model_info("yumi_right").urdf_path.with_suffix(".srdf")
    from_file = shipped("yumi_right", srdf=str(srdf)).collision_model()
    assert from_file.source == "srdf" and from_file.disabled == auto.disabled


def test_yumi_wrist_geometry_is_tight():
    """The wrist as first modelled: link_5 / link_7 overlapped in 69 % of random configurations."""
    model = shipped("yumi_right")
    ps = model.collision_model().self_pair_set(0.0)
    k = ps.names.index(("yumi_link_5_r", "yumi_link_7_r"))
    rng = np.random.default_rng(6)
    hits = sum(ps.distances(q)[k] < 0 for q in rng.uniform(model.lower, model.upper, (400, 7)))
    assert hits / 400 < 0.01


def test_panda_meshes_through_package_urls_and_its_srdf():
    srdf = panda_srdf()
    model = panda(srdf=srdf)
    cm = model.collision_model()
    assert cm.source == "srdf" and cm.geom.ngeoms >= 9
    # meshes became convex hulls: signed distances
    assert all(not hasattr(o.geometry, "buildConvexHull") for o in cm.geom.geometryObjects)
    assert ("panda_link0", "panda_link1") in cm.disabled
    assert len(cm.self_pairs) > 0


def test_missing_mesh_is_a_clear_error(tmp_path):
    xml = open(panda_urdf()).read().replace("collision/link3.stl", "collision/nope3.stl")
    path = tmp_path / "panda.urdf"
    path.write_text(xml)
    from loadopt_ros.model import RobotModel

    share = panda_urdf().split("example-robot-data")[0]
    model = RobotModel.from_urdf(str(path), "panda_hand_tcp", package_dirs=[share])
    with pytest.raises(
        ModelError, match="nope3.stl' of link 'panda_link3' is not a readable mesh file"
    ):
        model.collision_model()


def test_relative_mesh_path_resolves_against_the_urdf_folder(tmp_path):
    import shutil

    mesh = panda_urdf().replace("urdf/panda.urdf", "meshes/collision/link1.stl")
    (tmp_path / "meshes").mkdir()
    shutil.copy(mesh, tmp_path / "meshes" / "l1.stl")
    xml = (
        '<robot name="r"><link name="a"><collision><geometry><box size="0.1 0.1 0.1"/>'
        '</geometry></collision></link><link name="b"><collision><origin xyz="0 0 0.5"/>'
        '<geometry><mesh filename="meshes/l1.stl"/></geometry></collision></link>'
        '<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    (tmp_path / "r.urdf").write_text(xml)
    from loadopt_ros.model import RobotModel

    cm = RobotModel.from_urdf(str(tmp_path / "r.urdf"), "b").collision_model()
    assert cm.geom.ngeoms == 2


@pytest.mark.parametrize(
    "srdf, match",
    [
        ("<robot><disable_collisions link1='yumi_body'/></robot>", "link1/link2"),
        ("<robot><disable_collisions link1='yumi_body' link2='nope'/>", "could not be parsed"),
        ("<robot><disable_collisions link1='a_link' link2='yumi_body'/></robot>", "'a_link'"),
        ('<!DOCTYPE r [<!ENTITY a "x">]><robot/>', "ENTITY"),
        ("<srdf/>", "root element"),
        ("/nonexistent/robot.srdf", "does not exist"),
    ],
)
def test_bad_srdf_is_a_clear_error(srdf, match):
    with pytest.raises(ModelError, match=match):
        shipped("yumi_right", srdf=srdf).collision_model()


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(shape="box", dimensions=(0.1, 0.0, 0.2)), "must be 3 values > 0"),
        (dict(shape="sphere", dimensions=(-1.0,)), "must be 1 values > 0"),
        (dict(shape="cylinder", dimensions=(0.1,)), "must be 2 values > 0"),
        (dict(shape="plane", dimensions=(0, 0, 0, 1.0)), "non-zero normal"),
        (dict(shape="cone", dimensions=(1.0,)), "not one of"),
        (dict(shape="box", dimensions=(1, 1, float("nan"))), "finite"),
        (dict(shape="box", dimensions=(1, 1, 1), orientation=(0, 0, 0, 2)), "unit quaternion"),
        (dict(shape="sphere", dimensions=(1e9,)), "exceed"),
        (dict(shape="sphere", dimensions=(1.0,), position=(0, 0, 1e6)), "beyond"),
    ],
)
def test_degenerate_obstacle_is_a_clear_error(kw, match):
    with pytest.raises(InvalidTask, match=match):
        Obstacle("thing", **kw)


def _task(model, **kw):
    p, quat = model.tcp_pose(model.neutral())
    return LoadTask(position=p, orientation=quat, wrench=PUSH, **kw)


def test_unknown_touch_link_and_frame_are_clear_errors():
    model = shipped("yumi_right")
    ob = Obstacle("w", "box", (0.1, 0.1, 0.1), touch_links=("yumi_gripper_x",))
    with pytest.raises(InvalidTask, match="yumi_gripper_x"):
        TaskManifold(model, _task(model, obstacles=(ob,)))
    ob = Obstacle("w", "box", (0.1, 0.1, 0.1), frame="no_frame")
    with pytest.raises(InvalidTask, match="no_frame"):
        TaskManifold(model, _task(model, obstacles=(ob,)))


def test_task_validation_of_the_new_fields():
    model = shipped("yumi_right")
    with pytest.raises(InvalidTask, match="collision_margin"):
        _task(model, collision_margin=-0.1)
    with pytest.raises(InvalidTask, match="collision is"):
        _task(model, collision="yes")
    ob = Obstacle("a", "sphere", (0.1,))
    with pytest.raises(InvalidTask, match="used twice"):
        _task(model, obstacles=(ob, ob))
    with pytest.raises(InvalidTask, match="arm_angle_limits"):
        _task(model, arm_angle_limits=(0.5, 0.1))


def test_collision_off_or_no_geometry_builds_no_collision_constraint(tmp_path):
    model = shipped("yumi_right")
    names = {c.name for c in TaskManifold(model, _task(model, collision=False)).constraints}
    assert "self-collision" not in names and "obstacles" not in names
    names = {c.name for c in TaskManifold(model, _task(model)).constraints}
    assert "self-collision" in names


def test_obstacle_dict_round_trip():
    d = {
        "id": "table",
        "shape": "plane",
        "dimensions": [0, 0, 1, 0.05],
        "pose": {"position": [0.1, 0, 0], "orientation": [0, 0, 0, 1]},
        "frame": "",
        "touch_links": ["tool0"],
    }
    ob = obstacle_from_dict(d)
    assert obstacle_from_dict(ob.to_dict()) == ob
    with pytest.raises(InvalidTask, match="unknown key 'colour'"):
        obstacle_from_dict({**d, "colour": "red"})
