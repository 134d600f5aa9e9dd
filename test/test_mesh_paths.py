"""The one mesh lookup (collision/mesh_paths.py): relative paths against the URDF's
folder, ``package://`` through given package folders (holding the package, or the package
itself), the URDF's ancestor folders and the ament index; a URDF given as text with its folder;
a missing mesh is no error with collision off. The node side: test/test_node_meshes.py."""

import shutil

import numpy as np
import pytest

from loadopt_ros.collision import resolve_mesh
from loadopt_ros.exceptions import ModelError
from loadopt_ros.model import RobotModel
from loadopt_ros.search import solve
from loadopt_ros.task import LoadTask
from solver_common import DATA, panda_urdf

MESH = panda_urdf().replace("urdf/panda.urdf", "meshes/collision/link1.stl")


def meshy_urdf(l1_mesh="meshes/l1.stl", l4_mesh="meshes/l4.stl"):
    """solver_rrc.urdf with collision geometry: meshes on l1 and l4 (Panda link meshes scaled
    down), a box on l3."""
    xml = open(f"{DATA}/solver_rrc.urdf").read()

    def col(geometry, xyz="0 0 0"):
        return f'<collision><origin xyz="{xyz}"/><geometry>{geometry}</geometry></collision>'

    def mesh(name):
        return f'<mesh filename="{name}" scale="0.3 0.3 0.3"/>'

    for link, extra in [
        ("l1", col(mesh(l1_mesh), "0 0 0.1")),
        ("l3", col('<box size="0.04 0.04 0.04"/>')),
        ("l4", col(mesh(l4_mesh), "0.05 0 0")),
    ]:
        head = f'<link name="{link}">'
        xml = xml.replace(head, head + extra)
    return xml


def write_robot(folder, **kw):
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    shutil.copy(MESH, folder / "meshes" / "l1.stl")
    shutil.copy(MESH, folder / "meshes" / "l4.stl")
    path = folder / "robot.urdf"
    path.write_text(meshy_urdf(**kw))
    return path


def rrc_meshy(urdf, **kw):
    return RobotModel.from_urdf(str(urdf), "tool", base_frame="base", **kw)


def test_relative_paths_resolve_against_the_urdf_folder_only(tmp_path):
    path = write_robot(tmp_path / "robot")
    cm = rrc_meshy(path).collision_model()
    assert cm.geom.ngeoms == 3
    # not against an ancestor folder: meshes/x.stl beside robot/ is not robot/meshes/x.stl
    (tmp_path / "meshes").mkdir()
    shutil.copy(MESH, tmp_path / "meshes" / "up.stl")
    assert resolve_mesh("meshes/up.stl", str(tmp_path / "robot")) is None
    # the URDF as text with its folder given (what the node does for a robot_model file)
    model = RobotModel.from_urdf(
        path.read_text(), "tool", base_frame="base", urdf_dir=str(path.parent)
    )
    assert model.collision_model().geom.ngeoms == 3
    with pytest.raises(
        ModelError,
        match=r"collision mesh 'meshes/l1.stl' of link 'l1' is not a readable mesh file",
    ):
        RobotModel.from_urdf(path.read_text(), "tool", base_frame="base").collision_model()


def test_package_urls_through_package_folders_ancestors_and_the_ament_index(tmp_path, monkeypatch):
    pkg = tmp_path / "ws" / "src" / "my_robot"
    write_robot(pkg / "urdf")
    shutil.move(str(pkg / "urdf" / "meshes"), str(pkg / "meshes"))
    url = "package://my_robot/meshes/l1.stl"
    want = str(pkg / "meshes" / "l1.stl")
    monkeypatch.setenv("AMENT_PREFIX_PATH", "")
    assert resolve_mesh(url, None) is None
    assert resolve_mesh(url, None, [str(tmp_path / "ws" / "src")]) == want  # holds the package
    assert resolve_mesh(url, None, [str(pkg)]) == want  # the package folder itself
    assert resolve_mesh(url, str(pkg / "urdf")) == want  # an ancestor of the URDF's folder
    prefix = tmp_path / "install"
    (prefix / "share").mkdir(parents=True)
    (prefix / "share" / "my_robot").symlink_to(pkg)
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix))
    assert resolve_mesh(url, None) == str(prefix / "share" / "my_robot" / "meshes" / "l1.stl")
    assert resolve_mesh("file://" + want, None) == want


def test_a_missing_mesh_is_no_error_with_collision_off(tmp_path):
    path = write_robot(tmp_path, l4_mesh="meshes/gone.stl")
    model = rrc_meshy(path)
    q = np.array([0.3, 0.5, 0.05, 0.4])
    p, R = model.tcp_pose(q)
    res = solve(model, LoadTask(p, R, np.zeros(6), collision=False))
    assert res.success and not res.collision_checked
    with pytest.raises(
        ModelError, match="'meshes/gone.stl' of link 'l4' is not a readable mesh file"
    ):
        solve(model, LoadTask(p, R, np.zeros(6)))
    with pytest.raises(ModelError, match="gone.stl"):  # kept, raised again
        model.collision_model()


def test_collision_asked_for_without_collision_geometry_is_said():
    model = RobotModel.from_urdf(f"{DATA}/solver_rrc.urdf", "tool", base_frame="base")
    p, R = model.tcp_pose(np.array([0.3, 0.5, 0.05, 0.4]))
    res = solve(model, LoadTask(p, R, np.zeros(6)))
    assert res.success and res.collision_checked is False
    assert "collision not checked: the robot model has no <collision> geometry" in res.message
    off = solve(model, LoadTask(p, R, np.zeros(6), collision=False))
    assert (
        "collision not checked" not in off.message and off.to_dict()["collision_checked"] is False
    )
