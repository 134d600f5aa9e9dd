"""The repository builds with colcon in a ROS workspace (both packages), as the README says; a
robot description package's meshes are found in every workspace layout (source tree, ``colcon
build``, ``colcon build --symlink-install``; package://, relative and file:// paths), by the
model, by the node and in the ghost markers' URIs."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def test_colcon_build_of_both_packages(tmp_path):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    ws = tmp_path / "ws"
    proc = subprocess.run(
        ["bash", str(REPO / "scripts" / "colcon_check.sh"), str(ws)],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "Summary: 2 packages finished" in out, out
    assert "[colcon-check] ok" in out
    # ros2 run looks for executables in <prefix>/lib/<package>
    assert (ws / "install" / "loadopt_ros" / "lib" / "loadopt_ros" / "loadopt_node").exists()
    assert (
        ws
        / "install"
        / "loadopt_interfaces"
        / "share"
        / "loadopt_interfaces"
        / "srv"
        / "ComputeBestConfiguration.srv"
    ).exists()


# ---------------------------------------------------------------- meshes in a colcon workspace
PKG = "arm_description"
PACKAGE_XML = f"""<?xml version="1.0"?>
<package format="3">
  <name>{PKG}</name>
  <version>0.0.1</version>
  <description>A test robot description with meshes (test/test_colcon.py)</description>
  <maintainer email="maintainers@loadopt.dev">loadopt_ros maintainers</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <export><build_type>ament_cmake</build_type></export>
</package>
"""
CMAKELISTS = f"""cmake_minimum_required(VERSION 3.16)
project({PKG})
find_package(ament_cmake REQUIRED)
install(DIRECTORY urdf meshes DESTINATION share/${{PROJECT_NAME}})
ament_package()
"""


def description_package(src: Path) -> Path:
    """src/arm_description: an ament_cmake package with a URDF whose meshes are named the three
    ways a URDF does: package:// (l1), relative to the URDF (l4), file:// (l3's visual: the
    file at FILE_URI, filled in per layout); visuals and collisions alike."""
    from test_mesh_paths import MESH, meshy_urdf

    pkg = src / PKG
    (pkg / "meshes").mkdir(parents=True)
    (pkg / "urdf" / "meshes").mkdir(parents=True)
    shutil.copy(MESH, pkg / "meshes" / "l1.stl")
    shutil.copy(MESH, pkg / "urdf" / "meshes" / "l4.stl")
    shutil.copy(MESH, pkg / "meshes" / "l3.stl")
    xml = meshy_urdf(l1_mesh=f"package://{PKG}/meshes/l1.stl", l4_mesh="meshes/l4.stl")
    for name in ("l1", "l4"):  # each collision mesh also as the link's visual
        head = f'<link name="{name}">'
        at = xml.index(head) + len(head)
        col = xml[at : xml.index("</collision>", at) + len("</collision>")]
        xml = xml[:at] + col.replace("collision>", "visual>") + xml[at:]
    l3 = '<visual><geometry><mesh filename="FILE_URI"/></geometry></visual>'
    xml = xml.replace('<link name="l3">', '<link name="l3">' + l3)
    (pkg / "urdf" / "arm.urdf").write_text(xml)
    (pkg / "package.xml").write_text(PACKAGE_XML)
    (pkg / "CMakeLists.txt").write_text(CMAKELISTS)
    return pkg


def colcon_build(ws: Path, *args: str) -> Path:
    """``colcon build`` of ws/src against the venv's ROS prefix; returns the package's prefix."""
    venv = REPO / ".venv"
    env = dict(
        os.environ,
        PATH=f"{venv / 'bin'}:/usr/local/bin:/usr/bin:/bin",
        AMENT_PREFIX_PATH=str(venv),
        CMAKE_PREFIX_PATH=str(venv),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
    )
    env.pop("PYTHONPATH", None)
    cmd = ["colcon", "--log-base", "log", "build", "--base-paths", "src", *args]
    cmd += ["--cmake-args", "-DBUILD_TESTING=OFF", "--event-handlers", "console_cohesion-"]
    proc = subprocess.run(cmd, cwd=ws, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return ws / "install" / PKG


LAYOUTS = {
    "source": (),  # no build: the URDF in src/, package:// through its ancestor folders
    "colcon build": ("--no-symlink",),
    "colcon build --symlink-install": ("--symlink-install",),
}


def _layout(tmp_path, layout):
    """(the URDF file a user gives robot_model, AMENT_PREFIX_PATH, the l3 mesh file)."""
    ws = tmp_path / "ws"
    pkg = description_package(ws / "src")
    if layout == "source":
        share, ament = pkg, os.environ.get("AMENT_PREFIX_PATH", "")
    else:
        args = [a for a in LAYOUTS[layout] if a != "--no-symlink"]
        prefix = colcon_build(ws, *args)
        share = prefix / "share" / PKG
        ament = f"{prefix}:{os.environ.get('AMENT_PREFIX_PATH', '')}"
        installed = share / "meshes" / "l1.stl"
        assert installed.is_symlink() == ("--symlink-install" in args), installed
    mesh = share / "meshes" / "l3.stl"
    for urdf in {pkg / "urdf" / "arm.urdf", share / "urdf" / "arm.urdf"}:
        if not urdf.is_symlink():  # --symlink-install: the installed URDF is the source's
            urdf.write_text(urdf.read_text().replace("FILE_URI", f"file://{mesh}"))
    return share / "urdf" / "arm.urdf", ament, mesh


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_meshes_in_every_workspace_layout(tmp_path, monkeypatch, layout):
    """The model's collision meshes load from the URDF where a user has it (source tree,
    colcon install, symlink install), and the ghost markers name URIs RViz can load."""
    from loadopt_ros.model import RobotModel
    from loadopt_ros.ros.markers import ghost

    urdf, ament, mesh = _layout(tmp_path, layout)
    monkeypatch.setenv("AMENT_PREFIX_PATH", ament)
    model = RobotModel.from_urdf(str(urdf), "tool", base_frame="base")
    assert model.collision_model().geom.ngeoms == 3  # l1, l3 (a box), l4
    from builtin_interfaces.msg import Time

    markers = ghost(model, [0.3, 0.5, 0.05, 0.4], [0.1] * 4, "g", "base", Time())
    uris = {m.mesh_resource for m in markers}
    l4 = "file://" + str(urdf.parent / "meshes" / "l4.stl")
    l1 = f"package://{PKG}/meshes/l1.stl"
    if layout == "source":  # not in the ament index: the file found
        l1 = "file://" + str(urdf.parent.parent / "meshes" / "l1.stl")
    assert uris == {l1, l4, f"file://{mesh}"}, uris


def test_node_serves_a_symlink_installed_description_with_its_meshes(
    tmp_path, monkeypatch, start_node, ros
):
    """The user's day: ``colcon build --symlink-install``, then the node with robot_model = the
    installed URDF: the collision meshes load (no MODEL_ERROR), a solve checks collision, and the
    ghost markers carry the URIs RViz loads."""
    import numpy as np
    from visualization_msgs.msg import MarkerArray

    from loadopt_ros.model import RobotModel
    from loadopt_ros.ros import qos
    from test_node import make_request

    urdf, ament, mesh = _layout(tmp_path, "colcon build --symlink-install")
    monkeypatch.setenv("AMENT_PREFIX_PATH", ament)
    node = start_node(
        "-p", f"robot_model:={urdf}", "-p", "tcp_frame:=tool", "-p", "base_frame:=base"
    )
    got = []
    sub = node.client_node.create_subscription(
        MarkerArray, node.topic("~/best_configuration_markers"), got.append, qos.latched()
    )
    model = RobotModel.from_urdf(str(urdf), "tool", base_frame="base")
    q0 = np.array([0.3, 0.5, 0.05, 0.4])
    resp = node.call(make_request(model, q0, wrench=(0, 0, -5.0, 0, 0, 0), initial=q0))
    assert resp.success and resp.collision_checked, resp.message
    for _ in range(100):
        if got:
            break
        node.executor.spin_once(timeout_sec=0.1)
    node.client_node.destroy_subscription(sub)
    assert got, "no ghost markers"
    uris = {m.mesh_resource for m in got[-1].markers if m.type == m.MESH_RESOURCE}
    assert uris == {
        f"package://{PKG}/meshes/l1.stl",
        "file://" + str(urdf.parent / "meshes" / "l4.stl"),
        f"file://{mesh}",
    }, uris
