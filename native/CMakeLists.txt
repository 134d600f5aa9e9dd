# loadopt_ros._native: the compiled IK kernel, against the pin wheel's pinocchio (cmeel layout).
# Built and installed into loadopt_ros/ by scripts/bootstrap.sh; the package falls back to its
# Python IK when the module is missing (loadopt_ros/_native_ik.py).
cmake_minimum_required(VERSION 3.16)
project(loadopt_native LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
# pinocchio's own config pulls in every optional dependency of the wheel (urdfdom headers, coal,
# OpenMP), some of which the wheels do not ship; the kernel needs only the core library
# (libpinocchio_default, its explicit template instantiations), Eigen and Boost.Serialization,
# so it is declared here with the compile definitions of pinocchio's exported targets.
find_package(Eigen3 3.4 CONFIG REQUIRED)
find_package(Boost CONFIG REQUIRED COMPONENTS serialization)
find_path(PINOCCHIO_INCLUDE_DIR pinocchio/config.hpp REQUIRED)
find_library(PINOCCHIO_DEFAULT_LIBRARY pinocchio_default REQUIRED)
add_library(loadopt_pinocchio INTERFACE)
target_include_directories(loadopt_pinocchio INTERFACE "${PINOCCHIO_INCLUDE_DIR}")
target_compile_definitions(loadopt_pinocchio INTERFACE
  BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30
  BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS BOOST_FUSION_INVOKE_MAX_ARITY=12
  PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION)
target_link_libraries(loadopt_pinocchio INTERFACE
  "${PINOCCHIO_DEFAULT_LIBRARY}" Eigen3::Eigen Boost::serialization)

pybind11_add_module(_native MODULE src/module.cpp src/ik_kernel.cpp
  src/trace_kernel.cpp src/trace_module.cpp
  src/refine_terms.cpp src/refine_bind.cpp src/follow_terms.cpp
  src/collision_rows.cpp src/collision_coal.cpp src/collision_coal_bind.cpp)
target_link_libraries(_native PRIVATE loadopt_pinocchio)
# collision_coal.cpp: pinocchio's pair queries on the pin wheel's boost.python objects, with the
# definitions of the wheel's pinocchio_collision and coal targets (they shape GeometryData).
find_library(PINOCCHIO_COLLISION_LIBRARY pinocchio_collision REQUIRED)
find_library(COAL_LIBRARY coal REQUIRED)
find_library(BOOST_PYTHON_LIBRARY
  boost_python${Python3_VERSION_MAJOR}${Python3_VERSION_MINOR} REQUIRED)
set_source_files_properties(src/collision_coal.cpp PROPERTIES COMPILE_DEFINITIONS
  "PINOCCHIO_WITH_COLLISION;PINOCCHIO_WITH_HPP_FCL;COAL_BACKWARD_COMPATIBILITY_WITH_HPP_FCL;\
COAL_HAS_OCTOMAP;COAL_HAVE_OCTOMAP;OCTOMAP_MAJOR_VERSION=1;OCTOMAP_MINOR_VERSION=10;\
OCTOMAP_PATCH_VERSION=0")
target_link_libraries(_native PRIVATE
  "${PINOCCHIO_COLLISION_LIBRARY}" "${COAL_LIBRARY}" "${BOOST_PYTHON_LIBRARY}")
# No -march and no FP contraction: the same instructions, so the same answers, on every x86-64 CPU.
target_compile_options(_native PRIVATE -ffp-contract=off -fno-fast-math)
# pinocchio's libraries are found where the venv has them, without LD_LIBRARY_PATH.
get_filename_component(_pin_libdir "${PINOCCHIO_DEFAULT_LIBRARY}" DIRECTORY)
set_target_properties(_native PROPERTIES
  INSTALL_RPATH "${_pin_libdir}" BUILD_WITH_INSTALL_RPATH ON)

get_filename_component(_package_dir "${CMAKE_CURRENT_SOURCE_DIR}/../loadopt_ros" ABSOLUTE)
set(LOADOPT_PACKAGE_DIR "${_package_dir}" CACHE PATH
    "where the module is installed (the loadopt_ros package folder)")
install(TARGETS _native LIBRARY DESTINATION "${LOADOPT_PACKAGE_DIR}")
