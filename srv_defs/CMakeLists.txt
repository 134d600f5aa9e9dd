cmake_minimum_required(VERSION 3.16)
project(loadopt_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(shape_msgs REQUIRED)
find_package(nav_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)
find_package(action_msgs REQUIRED)

# Message files (the cell's Obstacle and the solve log's records) are listed in LOADOPT_MSGS.
file(GLOB LOADOPT_MSGS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS msg/*.msg)
list(SORT LOADOPT_MSGS)

rosidl_generate_interfaces(${PROJECT_NAME}
  "srv/ComputeBestConfiguration.srv"
  "action/ComputeBestPath.action"
  "action/Follow.action"
  ${LOADOPT_MSGS}
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs sensor_msgs shape_msgs nav_msgs
    trajectory_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
