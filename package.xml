<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>loadopt_ros</name>
  <version>0.1.0</version>
  <description>Finds the joint configuration of a (redundant) robot that holds a TCP pose with the least
    joint load while the tool exerts a wrench; ROS 2 node, offline CLI and MCAP solve log.</description>
  <maintainer email="maintainers@loadopt.dev">loadopt_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS packages (rosdep keys = package names) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>service_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>loadopt_interfaces</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <!-- launch/loadopt_ghost.launch.py (a ROS workspace; not in the PyPI wheels) -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>rviz2</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>      <!-- /diagnostics -->
  <exec_depend>action_msgs</exec_depend>          <!-- the follow loop reads its goal's GoalStatus -->
  <!-- Python libraries, with the rosdep keys rosdistro's rosdep/python.yaml has (checked against
       ros/rosdistro, 2026-08); the versions this package is tested with are pinned in
       requirements.lock. pin (pinocchio's PyPI name, with coal), mcap, mcap-ros2-support, ray,
       pyarrow and threadpoolctl have no rosdep key: install them with pip as the README's workspace section says.
       Optional ones (loadopt_ros/optional.py): a missing one is one warning at start-up and its
       feature says why it is off. -->
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>      <!-- loadopt study plot -->
  <exec_depend>python3-toppra-pip</exec_depend>      <!-- the path action's timing -->
  <exec_depend>python3-rosbags-pip</exec_depend>     <!-- the MCAP solve log's CDR encoding -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>launch_testing</test_depend>  <!-- domain_coordinator: private test domain ids -->
  <test_depend>ament_index_python</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
