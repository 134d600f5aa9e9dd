cmake_minimum_required(VERSION 3.16)
project(loadopt_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
# LOADOPT_PYTHON_ONLY (the venv set-up, scripts/bootstrap.sh): only what rclpy uses (the C
# structs, the C type supports for Fast DDS and introspection, the Python module), none of the
# C++ code, which is most of the compile time: the C++ generators, found above, are taken off
# rosidl's extension list before it runs. A ROS workspace build (OFF) generates everything.
option(LOADOPT_PYTHON_ONLY "generate only the C and Python interfaces rclpy uses" OFF)
if(LOADOPT_PYTHON_ONLY)
  set(_cpp_generators rosidl_generator_cpp rosidl_typesupport_cpp
    rosidl_typesupport_fastrtps_cpp rosidl_typesupport_introspection_cpp)
  set(_kept "")
  foreach(_extension IN LISTS AMENT_EXTENSIONS_rosidl_generate_idl_interfaces)
    string(REPLACE ":" ";" _parts "${_extension}")
    list(GET _parts 0 _package)
    if(NOT _package IN_LIST _cpp_generators)
      list(APPEND _kept "${_extension}")
    endif()
  endforeach()
  set(AMENT_EXTENSIONS_rosidl_generate_idl_interfaces ${_kept})
  message(STATUS "LOADOPT_PYTHON_ONLY: rosidl generators ${_kept}")
endif()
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
