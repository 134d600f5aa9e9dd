"""Symlinked meshes (collision/ros_packages.followed_into_package, collision/meshfiles): a
``colcon build --symlink-install`` workspace's installed meshes are symlinks into ``src/``; they
are followed into a folder of the same ROS package, never elsewhere. And the marker URIs
(``mesh_uri``). A real colcon build of each layout: test/test_colcon_meshes.py."""

import os
import shutil

import pytest

from loadopt_ros.collision.mesh_paths import mesh_uri
from loadopt_ros.collision.meshfiles import MeshLimits
from loadopt_ros.exceptions import ModelError
from loadopt_ros.model import RobotModel
from test_collision_files import STL, mesh_robot


def package(folder, name):
    (folder / "meshes").mkdir(parents=True)
    (folder / "package.xml").write_text(f'<package format="3"><name>{name}</name></package>')
    shutil.copy(STL, folder / "meshes" / "m.stl")
    return folder


def symlink_installed(ws, name="arm_description"):
    """ws/src/NAME (the sources) and ws/install/NAME/share/NAME, every file a symlink to its
    source, as ``colcon build --symlink-install`` installs an ament_cmake package."""
    src = package(ws / "src" / name, name)
    share = ws / "install" / name / "share" / name
    (share / "meshes").mkdir(parents=True)
    (share / "urdf").mkdir()
    os.symlink(src / "package.xml", share / "package.xml")
    os.symlink(src / "meshes" / "m.stl", share / "meshes" / "m.stl")
    return src, share


def collision_of(urdf_dir, filename, **kw):
    urdf_dir.mkdir(parents=True, exist_ok=True)
    (urdf_dir / "r.urdf").write_text(mesh_robot(filename))
    return RobotModel.from_urdf(str(urdf_dir / "r.urdf"), "b", **kw).collision_model()


def test_symlink_installed_package_meshes_are_followed(tmp_path, monkeypatch):
    src, share = symlink_installed(tmp_path / "ws")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "ws" / "install" / "arm_description"))
    url = "package://arm_description/meshes/m.stl"
    assert collision_of(share / "urdf", url).geom.ngeoms == 2  # from the ancestor folder
    assert collision_of(tmp_path / "elsewhere", url).geom.ngeoms == 2  # the ament index
    # an absolute path to the installed symlink: below the URDF's package folder? no: below
    # the URDF's own folder only, so it needs mesh_roots (a configured root) like any other
    absolute = str(share / "meshes" / "m.stl")
    with pytest.raises(ModelError, match="is not a readable mesh file"):
        collision_of(tmp_path / "u", absolute)
    model = RobotModel.from_urdf(mesh_robot(absolute), "b")
    model.mesh_limits = MeshLimits(roots=(str(tmp_path / "ws" / "install"),))
    assert model.collision_model().geom.ngeoms == 2


def test_relative_symlinked_mesh_beside_the_urdf(tmp_path):
    src, share = symlink_installed(tmp_path / "ws")
    (src / "urdf" / "meshes").mkdir(parents=True)
    shutil.copy(STL, src / "urdf" / "meshes" / "r.stl")
    (share / "urdf" / "meshes").mkdir()
    os.symlink(src / "urdf" / "meshes" / "r.stl", share / "urdf" / "meshes" / "r.stl")
    assert collision_of(share / "urdf", "meshes/r.stl").geom.ngeoms == 2


def test_symlinks_out_of_the_package_stay_refused(tmp_path, monkeypatch):
    src, share = symlink_installed(tmp_path / "ws")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "ws" / "install" / "arm_description"))
    other = package(tmp_path / "ws" / "src" / "other_pkg", "other_pkg")
    loose = tmp_path / "loose"
    loose.mkdir()
    shutil.copy(STL, loose / "x.stl")
    os.symlink(other / "meshes" / "m.stl", share / "meshes" / "other.stl")  # another package
    os.symlink(loose / "x.stl", share / "meshes" / "loose.stl")  # no package folder
    os.symlink("/etc/hostname", share / "meshes" / "host.stl")  # a system file
    for name in ("other.stl", "loose.stl", "host.stl"):
        with pytest.raises(ModelError, match="is not a readable mesh file"):
            collision_of(share / "urdf", f"package://arm_description/meshes/{name}")
    # '..' out of the package folder is applied before anything is followed
    for bad in (
        "package://arm_description/../../../../src/other_pkg/meshes/m.stl",
        "package://arm_description/meshes/../../../../../loose/x.stl",
    ):
        with pytest.raises(ModelError, match="is not a readable mesh file"):
            collision_of(share / "urdf", bad)
    # a package folder named like the package whose package.xml names another one
    (share / "meshes" / "fake").mkdir()
    os.symlink(other / "package.xml", share / "meshes" / "fake" / "package.xml")
    os.symlink(other / "meshes" / "m.stl", share / "meshes" / "fake" / "f.stl")
    with pytest.raises(ModelError, match="is not a readable mesh file"):
        collision_of(share / "urdf", "package://arm_description/meshes/fake/f.stl")


def test_marker_uris_rviz_can_load(tmp_path, monkeypatch):
    src, share = symlink_installed(tmp_path / "ws")
    prefix = tmp_path / "ws" / "install" / "arm_description"
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix))
    url = "package://arm_description/meshes/m.stl"
    assert mesh_uri(url, None) == url  # in the ament index: RViz resolves it
    assert mesh_uri("file:///x/y.stl", None) == "file:///x/y.stl"
    assert mesh_uri("/x/y.stl", None) == "file:///x/y.stl"
    assert mesh_uri("meshes/m.stl", str(src)) == "file://" + str(src / "meshes" / "m.stl")
    assert mesh_uri("meshes/gone.stl", str(src)) == "meshes/gone.stl"  # nothing found
    assert mesh_uri("../arm_description/meshes/m.stl", str(src)) == (
        "../arm_description/meshes/m.stl"  # no lookup through '..'
    )
    monkeypatch.setenv("AMENT_PREFIX_PATH", "")
    # found only beside the URDF (an ancestor folder holds the package): a file URI
    assert mesh_uri(url, str(src / "urdf")) == "file://" + str(src / "meshes" / "m.stl")
