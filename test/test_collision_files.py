"""collision.meshfiles (which mesh files a URDF may make the process read) and collision.always
(pairs closer than the margin everywhere), on URDFs built here and the shipped models."""

import os
import shutil

import pytest

from loadopt_ros.collision.always import always_closer
from loadopt_ros.collision.meshfiles import MeshLimits
from loadopt_ros.exceptions import ModelError
from loadopt_ros.model import RobotModel
from solver_common import panda_urdf, shipped


def mesh_robot(filename: str) -> str:
    return (
        '<robot name="r"><link name="a"><collision><geometry><box size="0.1 0.1 0.1"/>'
        '</geometry></collision></link><link name="b"><collision><origin xyz="0 0 0.5"/>'
        f'<geometry><mesh filename="{filename}"/></geometry></collision></link>'
        '<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )


def build(tmp_path, filename, limits=None, package_dirs=()):
    (tmp_path / "r.urdf").write_text(mesh_robot(filename))
    model = RobotModel.from_urdf(str(tmp_path / "r.urdf"), "b", package_dirs=package_dirs)
    if limits is not None:
        model.mesh_limits = limits
    return model.collision_model()


STL = panda_urdf().replace("urdf/panda.urdf", "meshes/collision/link1.stl")


def test_package_folders_need_a_package_xml_and_cannot_be_escaped(tmp_path):
    pkg = tmp_path / "pkgs" / "tool_description"
    (pkg / "meshes").mkdir(parents=True)
    shutil.copy(STL, pkg / "meshes" / "t.stl")
    urdf_dir = pkg / "urdf"
    urdf_dir.mkdir()
    url = "package://tool_description/meshes/t.stl"
    with pytest.raises(ModelError, match="is not a readable mesh file"):
        build(urdf_dir, url)  # an ancestor folder without package.xml is no package
    (pkg / "package.xml").write_text("<package/>")
    assert build(urdf_dir, url).geom.ngeoms == 2
    for bad in ("package://tool_description/../../../../../../etc/passwd", "package://etc/passwd"):
        with pytest.raises(ModelError, match="is not a readable mesh file"):
            build(urdf_dir, bad)


def test_absolute_paths_only_below_the_urdf_folder_or_the_roots(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    shutil.copy(STL, elsewhere / "m.stl")
    urdf_dir = tmp_path / "robot"
    urdf_dir.mkdir()
    with pytest.raises(ModelError) as exc:
        build(urdf_dir, str(elsewhere / "m.stl"))
    assert str(tmp_path) not in str(exc.value).replace(str(elsewhere / "m.stl"), "")
    roots = MeshLimits(roots=(str(elsewhere),))
    assert build(urdf_dir, str(elsewhere / "m.stl"), roots).geom.ngeoms == 2
    os.symlink("/etc/passwd", urdf_dir / "link.stl")  # a symlink out of the folder
    with pytest.raises(ModelError, match="is not a readable mesh file"):
        build(urdf_dir, "link.stl")


def test_byte_and_pair_bounds(tmp_path):
    shutil.copy(STL, tmp_path / "m.stl")
    size = os.path.getsize(tmp_path / "m.stl")
    with pytest.raises(ModelError, match=f"max_mesh_bytes {size - 1}"):
        build(tmp_path, "m.stl", MeshLimits(max_bytes=size - 1))
    assert build(tmp_path, "m.stl", MeshLimits(max_bytes=size)).geom.ngeoms == 2
    model = shipped("yumi_right")
    model.mesh_limits = MeshLimits(max_pairs=3)
    with pytest.raises(ModelError, match="more than max_collision_pairs 3"):
        model.collision_model()


def test_always_closer_names_the_pair_for_poisoned_values():
    from loadopt_ros import robots

    srdf = str(robots.model_info("yumi_right").urdf_path.with_suffix(".srdf"))
    model = shipped(
        "yumi_right", srdf=srdf
    )  # the node's model: its pairs do not follow the margin
    assert always_closer(model, 0.01) is None
    assert always_closer(model, 1.0) == ("yumi_body", "yumi_link_2_r")
    srdf = "<robot name='yumi_right'/>"  # disables nothing: adjacent links touch
    assert always_closer(shipped("yumi_right", srdf=srdf), 0.01) == ("yumi_body", "yumi_link_1_r")


def test_a_namespaced_urdf_cannot_hide_its_meshes(tmp_path):
    """ElementTree sees ``{ns}link`` where pinocchio sees ``link``: refused, not unchecked."""
    xml = mesh_robot("/etc/passwd").replace('<robot name="r">', '<robot name="r" xmlns="urn:x">')
    model = RobotModel.from_urdf(xml, "b")
    with pytest.raises(ModelError, match="XML namespace"):
        model.collision_model()


def test_namespaced_extension_elements_are_fine():
    """PR2's URDF declares Gazebo namespaces (``xmlns:controller=...``) for extension elements:
    its links are plain URDF, so the mesh walk sees them and the URDF is accepted."""
    from loadopt_ros.collision.mesh_paths import collision_urdf

    xml = (
        '<robot name="r" xmlns:gz="urn:g"><gz:plugin name="p"/>'
        '<link name="a"><collision><geometry><box size="1 1 1"/></geometry></collision></link>'
        "</robot>"
    )
    assert collision_urdf(xml, None) == (xml, [])
    with pytest.raises(ModelError, match="XML namespace"):
        collision_urdf(xml.replace('xmlns:gz="urn:g"', 'xmlns="urn:x" xmlns:gz="urn:g"'), None)
