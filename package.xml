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
  <!-- Python libraries (rosdep keys as in rosdistro's python.yaml; the versions this package is
       tested with are pinned in requirements.lock: pin, numpy, scipy, pyyaml, mcap,
       mcap-ros2-support). Where your rosdep has no key for the MCAP libraries, install them with
       pip as the README says. -->
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-mcap-ros2-support</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-rosbags</test_depend>
  <test_depend>launch_testing</test_depend>  <!-- domain_coordinator: private test domain ids -->
  <test_depend>ament_index_python</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
