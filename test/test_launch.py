"""launch/loadopt_ghost.launch.py without a ROS workspace: imported with the launch modules
stubbed (``launch``, ``launch_ros`` and ``ament_index_python`` replaced by recorders; the venv
has no launch system), its description generated and its nodes built for each shipped robot
from a share folder laid out as colcon installs it; the RViz config parsed and checked against
the topics the node publishes; setup.py installs both.

What this cannot check: that ``ros2 launch`` runs it, and that RViz draws (a ROS workspace).
"""

import ast
import importlib.util
import sys
import types
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
LAUNCH = REPO / "launch" / "loadopt_ghost.launch.py"
RVIZ = REPO / "launch" / "loadopt_ghost.rviz"


class Recorder:
    """Any launch class: keeps its arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class LaunchConfiguration(Recorder):
    def perform(self, context):
        return context[self.args[0]]


def stub_modules(monkeypatch, share: Path):
    mods = {
        "launch": {"LaunchDescription": Recorder},
        "launch.actions": {"DeclareLaunchArgument": Recorder, "OpaqueFunction": Recorder},
        "launch.conditions": {"IfCondition": Recorder},
        "launch.substitutions": {"LaunchConfiguration": LaunchConfiguration},
        "launch_ros": {},
        "launch_ros.actions": {"Node": Recorder},
        "ament_index_python": {},
        "ament_index_python.packages": {"get_package_share_directory": lambda pkg: str(share)},
    }
    for name, attrs in mods.items():
        mod = types.ModuleType(name)
        for k, v in attrs.items():
            setattr(mod, k, v)
        monkeypatch.setitem(sys.modules, name, mod)


def load(monkeypatch, share):
    stub_modules(monkeypatch, share)
    spec = importlib.util.spec_from_file_location("loadopt_ghost_launch", LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def share_folder(tmp_path):
    """``share/loadopt_ros`` as setup.py's data_files install it (config, robots, launch)."""
    share = tmp_path / "share" / "loadopt_ros"
    for folder in ("config", "robots", "launch"):
        (share / folder).mkdir(parents=True)
        for f in (REPO / folder).iterdir():
            if f.is_file():
                (share / folder / f.name).write_bytes(f.read_bytes())
    return share


@pytest.mark.parametrize("robot", ["yumi_right", "ur5e_track"])
def test_the_launch_file_builds_the_ghost_nodes(monkeypatch, tmp_path, robot):
    from loadopt_ros.robots import model_info

    share = share_folder(tmp_path)
    module = load(monkeypatch, share)
    desc = module.generate_launch_description()
    actions = desc.args[0]
    declared = {
        a.args[0]: a.kwargs["default_value"] for a in actions if "default_value" in a.kwargs
    }
    assert declared == {
        "robot": "yumi_right",
        "prefix": "loadopt/",
        "attach": "false",
        "rviz": "true",
    }
    opaque = actions[-1].kwargs["function"]
    context = dict(declared, robot=robot)
    nodes = {n.kwargs["executable"]: n.kwargs for n in opaque(context)}
    assert set(nodes) == {
        "loadopt_node",
        "robot_state_publisher",
        "static_transform_publisher",
        "rviz2",
    }
    node = nodes["loadopt_node"]
    assert node["package"] == "loadopt_ros" and node["name"] == "loadopt_node"
    params_file, overrides = node["parameters"]
    assert Path(params_file) == share / "config" / f"{robot}.yaml" and Path(params_file).is_file()
    assert overrides == {"marker_frame_prefix": "loadopt/"}
    rsp = nodes["robot_state_publisher"]
    assert rsp["namespace"] == "loadopt_ghost"
    assert rsp["remappings"] == [("joint_states", "/loadopt_node/best_configuration")]
    (rsp_params,) = rsp["parameters"]
    assert rsp_params["frame_prefix"] == "loadopt/"
    assert rsp_params["robot_description"] == (REPO / "robots" / f"{robot}.urdf").read_text()
    base = model_info(robot).base_frame
    static = nodes["static_transform_publisher"]
    assert static["arguments"] == ["--frame-id", base, "--child-frame-id", "loadopt/" + base]
    assert static["condition"].args[0].args == ("attach",)
    rviz = nodes["rviz2"]["arguments"]
    assert Path(rviz[1]) == share / "launch" / "loadopt_ghost.rviz" and Path(rviz[1]).is_file()
    assert rviz[2:] == ["-f", "loadopt/" + base]


def test_the_launch_file_says_it_needs_a_ros_workspace():
    doc = ast.get_docstring(ast.parse(LAUNCH.read_text()))
    assert "Needs a ROS 2 Jazzy workspace" in doc and "ros2 launch loadopt_ros" in doc


def test_the_rviz_config_shows_the_ghost_and_the_node_topics():
    cfg = yaml.safe_load(RVIZ.read_text())
    displays = {d["Class"]: d for d in cfg["Visualization Manager"]["Displays"]}
    robot = displays["rviz_default_plugins/RobotModel"]
    assert robot["Description Topic"]["Value"] == "/loadopt_ghost/robot_description"
    assert robot["TF Prefix"] == "loadopt"
    topics = {
        d["Topic"]["Value"]: d["Topic"]["Durability Policy"]
        for d in cfg["Visualization Manager"]["Displays"]
        if d["Class"] == "rviz_default_plugins/MarkerArray"
    }
    assert topics == {
        "/loadopt_node/best_configuration_markers": "Transient Local",
        "/loadopt_node/best_path_markers": "Transient Local",
    }


def test_setup_installs_the_launch_folder_and_the_shipped_definitions():
    text = (REPO / "setup.py").read_text()
    assert '_tree("launch")' in text
    assert "interfaces/*/msg/*.msg" in text
