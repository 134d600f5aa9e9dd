"""The URDF tree's link poses (pinocchio's forward kinematics of the whole URDF) against a chain
of the URDF's origins and joint motions composed here from the XML with scipy, for every shipped
robot and every robot of the zoo (example-robot-data, pinned in requirements.lock,
``bench/zoo.py``)."""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from loadopt_ros import robots
from loadopt_ros.urdf_tree import UrdfTree


def _origin(el):
    """4 x 4 of an <origin> child, composed with scipy (independent of the package)."""
    T = np.eye(4)
    o = el.find("origin")
    if o is not None:
        rpy = [float(v) for v in o.get("rpy", "0 0 0").split()]
        T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
        T[:3, 3] = [float(v) for v in o.get("xyz", "0 0 0").split()]
    return T


def chain_poses(urdf_xml, values):
    """{link: 4 x 4 in the root's frame}: every joint's origin, then its motion (rotation about
    or translation along the normalised axis), composed from the XML with scipy."""
    robot = ET.fromstring(urdf_xml)
    joints = robot.findall("joint")
    children = {j.find("child").get("link") for j in joints}
    root = next(ln.get("name") for ln in robot.findall("link") if ln.get("name") not in children)
    poses, todo = {root: np.eye(4)}, list(joints)
    while todo:
        j = next(j for j in todo if j.find("parent").get("link") in poses)
        todo.remove(j)
        axis_el = j.find("axis")
        text = axis_el.get("xyz") if axis_el is not None else "1 0 0"
        axis = np.array([float(v) for v in text.split()])
        M = np.eye(4)
        v = values.get(j.get("name"), 0.0)
        if j.get("type") in ("revolute", "continuous"):
            M[:3, :3] = Rotation.from_rotvec(axis / np.linalg.norm(axis) * v).as_matrix()
        elif j.get("type") == "prismatic":
            M[:3, 3] = axis / np.linalg.norm(axis) * v
        poses[j.find("child").get("link")] = poses[j.find("parent").get("link")] @ _origin(j) @ M
    return poses


def _values(urdf_xml, rng):
    """Random joint values within the limits (+-3 where unbounded), mimic joints from their
    leader (the URDF rule, computed here)."""
    out, mimic = {}, {}
    for j in ET.fromstring(urdf_xml).findall("joint"):
        lim = j.find("limit")
        bounded = lim is not None and j.get("type") != "continuous"
        lo = float(lim.get("lower", -3)) if bounded else -3.0
        hi = float(lim.get("upper", 3)) if bounded else 3.0
        out[j.get("name")] = float(rng.uniform(max(lo, -3.0), min(hi, 3.0)))
        m = j.find("mimic")
        if m is not None:
            mult, off = float(m.get("multiplier", 1)), float(m.get("offset", 0))
            mimic[j.get("name")] = (m.get("joint"), mult, off)
    given = dict(out)
    for name, (leader, mult, off) in mimic.items():
        given.pop(name)
        out[name] = mult * out[leader] + off
    return given, out


def _zoo_urdfs():
    """Every robot of the zoo (example-robot-data, pinned in requirements.lock, ``bench/zoo.py``):
    8 of its 21 have a fixed joint with a zero axis, which the tree once refused."""
    from bench.zoo import ROBOTS, urdf_path

    return [(r.name, urdf_path(r)) for r in ROBOTS]


CASES = [(n, str(robots.model_info(n).urdf_path)) for n in robots.model_names()] + _zoo_urdfs()


@pytest.mark.parametrize("name, path", CASES, ids=[c[0] for c in CASES])
def test_urdf_tree_link_poses_match_a_chain_composed_from_the_xml(name, path):
    urdf = Path(path).read_text()
    tree = UrdfTree.from_urdf(urdf)
    rng = np.random.default_rng(21)
    for _ in range(4):
        given, values = _values(urdf, rng)
        poses, expected = tree.link_poses(given), chain_poses(urdf, values)
        assert set(poses) == set(expected) == set(tree.links)
        for link, T in poses.items():
            assert np.allclose(T, expected[link], atol=1e-9), (name, link)
        for parent, child, T in tree.local_transforms(given):
            assert np.allclose(T, np.linalg.inv(expected[parent]) @ expected[child], atol=1e-9)


def test_tree_with_a_mimic_and_a_floating_joint_against_the_chain():
    urdf = """<robot name="m">
      <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
      <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
        <origin xyz="0.1 0 1" rpy="0.3 -0.2 0.5"/><axis xyz="1 1 0"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="j2" type="prismatic"><parent link="b"/><child link="c"/>
        <origin xyz="0 0.2 0" rpy="0 1.2 0"/><axis xyz="0 2 0"/>
        <mimic joint="j1" multiplier="-2" offset="0.5"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="free" type="floating"><parent link="c"/><child link="d"/>
        <origin xyz="1 2 3" rpy="0.1 0.2 0.3"/></joint></robot>"""
    tree = UrdfTree.from_urdf(urdf)
    poses = tree.link_poses({"j1": 0.4, "free": 7.0})  # a floating joint is drawn at zero
    expected = chain_poses(urdf, {"j1": 0.4, "j2": -2 * 0.4 + 0.5})
    for link in "abcd":
        assert np.allclose(poses[link], expected[link], atol=1e-12), link


def test_a_urdf_pinocchio_cannot_build_is_a_value_error():
    urdf = """<robot name="x"><link name="a"/><link name="b"/>
      <joint name="j" type="weird"><parent link="a"/><child link="b"/></joint></robot>"""
    with pytest.raises(ValueError, match="URDF could not be built by pinocchio"):
        UrdfTree.from_urdf(urdf)
    with pytest.raises(ValueError, match="URDF is not XML"):
        UrdfTree.from_urdf("<robot")


def test_a_fixed_joints_zero_axis_is_no_error_a_moving_ones_is():
    fixed = """<robot name="x"><link name="a"/><link name="b"/>
      <joint name="j" type="fixed"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/>
      <origin xyz="0 0 1"/></joint></robot>"""
    assert np.allclose(UrdfTree.from_urdf(fixed).link_poses({})["b"][:3, 3], [0, 0, 1])
    with pytest.raises(ValueError, match="zero axis"):
        UrdfTree.from_urdf(fixed.replace('type="fixed"', 'type="revolute"'))
