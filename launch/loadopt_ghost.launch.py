"""The proposal as a ghost robot in RViz: loadopt_node, a ghost robot_state_publisher and RViz.

**Needs a ROS 2 Jazzy workspace** (``ros2 launch``, ``launch_ros``, ``robot_state_publisher``,
``rviz2``, ``tf2_ros``): this repository's venv has none of them (the PyPI ROS wheels bring no
launch system), so there this file is only checked (``test/test_launch.py`` imports it with the
launch modules stubbed). In a workspace where loadopt_ros is built (README "In a ROS 2 Jazzy
workspace")::

    ros2 launch loadopt_ros loadopt_ghost.launch.py robot:=yumi_right
    ros2 launch loadopt_ros loadopt_ghost.launch.py robot:=ur5e_track attach:=true

Arguments:

- ``robot`` (``yumi_right``): a shipped model; its ``config/<robot>.yaml`` and
  ``robots/<robot>.urdf`` from the package's share folder.
- ``prefix`` (``loadopt/``): the ghost's TF frame prefix, given to the ghost
  robot_state_publisher as ``frame_prefix`` and to the node as ``marker_frame_prefix``, so the
  ghost's frames (``loadopt/<link>``) never clash with the real robot's.
- ``attach`` (``false``): also publish a static identity transform from the real robot's base
  frame to the ghost's (``<base>`` -> ``<prefix><base>``), so the ghost stands on the real
  robot; without it RViz's fixed frame is the ghost's base.
- ``rviz`` (``true``): start RViz with ``loadopt_ghost.rviz`` (installed next to this file).

The ghost robot_state_publisher runs in the namespace ``loadopt_ghost`` (its robot_description
topic is ``/loadopt_ghost/robot_description``, not the real robot's) and takes
``/loadopt_node/best_configuration`` as its ``joint_states``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "loadopt_ros"


def _base_frame(robot: str) -> str:
    """The shipped model's base frame (loadopt_ros is installed in the workspace)."""
    from loadopt_ros.robots import model_info

    return model_info(robot).base_frame


def _nodes(context):
    robot = LaunchConfiguration("robot").perform(context)
    prefix = LaunchConfiguration("prefix").perform(context)
    share = get_package_share_directory(PACKAGE)
    params = os.path.join(share, "config", f"{robot}.yaml")
    with open(os.path.join(share, "robots", f"{robot}.urdf")) as f:
        urdf = f.read()
    base = _base_frame(robot)
    nodes = [
        Node(
            package=PACKAGE,
            executable="loadopt_node",
            name="loadopt_node",
            parameters=[params, {"marker_frame_prefix": prefix}],
            output="screen",
        ),
        Node(
            package="robot_state_publisher",
            executable="robot_state_publisher",
            name="ghost_state_publisher",
            namespace="loadopt_ghost",
            parameters=[{"robot_description": urdf, "frame_prefix": prefix}],
            remappings=[("joint_states", "/loadopt_node/best_configuration")],
        ),
        Node(
            package="tf2_ros",
            executable="static_transform_publisher",
            name="ghost_on_robot",
            arguments=["--frame-id", base, "--child-frame-id", prefix + base],
            condition=IfCondition(LaunchConfiguration("attach")),
        ),
        Node(
            package="rviz2",
            executable="rviz2",
            name="rviz2",
            arguments=[
                "-d",
                os.path.join(share, "launch", "loadopt_ghost.rviz"),
                "-f",
                prefix + base,
            ],
            condition=IfCondition(LaunchConfiguration("rviz")),
        ),
    ]
    return nodes


def generate_launch_description():
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "robot",
                default_value="yumi_right",
                description="shipped model: config/<robot>.yaml",
            ),
            DeclareLaunchArgument(
                "prefix", default_value="loadopt/", description="the ghost's TF frame prefix"
            ),
            DeclareLaunchArgument(
                "attach",
                default_value="false",
                description="static transform real base -> ghost base",
            ),
            DeclareLaunchArgument("rviz", default_value="true", description="start RViz"),
            OpaqueFunction(function=_nodes),
        ]
    )
