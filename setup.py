"""ament_python build of loadopt_ros (also installs into a plain venv with pip)."""

from glob import glob
import os

from setuptools import find_packages, setup

PACKAGE = "loadopt_ros"


def _tree(folder):
    """data_files entries that install ``folder`` under share/loadopt_ros/, keeping sub-folders."""
    entries = {}
    for path in glob(os.path.join(folder, "**", "*"), recursive=True):
        if os.path.isfile(path):
            target = os.path.join("share", PACKAGE, os.path.dirname(path))
            entries.setdefault(target, []).append(path)
    return sorted(entries.items())


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    # the interface files the solve log writes that the ROS wheels lack (tf2_msgs)
    package_data={PACKAGE + ".solve_log": ["interfaces/*/msg/*.msg", "interfaces/README.md"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ]
    + _tree("config")
    + _tree("robots")
    + _tree("launch"),  # loadopt_ghost.launch.py (needs a ROS workspace) and its .rviz
    # what the code imports besides ROS (the ROS packages are package.xml's); the tested versions
    # are pinned in requirements.lock. Optional at run time (loadopt_ros/optional.py): the
    # "study" extra; toppra and rosbags are needed for the path timing and the solve log.
    install_requires=[
        "setuptools",
        "numpy",
        "scipy",
        "pyyaml",
        "pin",
        "coal",
        "mcap",
        "mcap-ros2-support",
        "toppra",
        "rosbags",
    ],
    extras_require={
        "study": ["ray", "pyarrow", "matplotlib", "threadpoolctl"],
        "sim": ["mujoco", "matplotlib"],
        "test": ["pytest"],
    },
    zip_safe=True,
    maintainer="loadopt_ros maintainers",
    maintainer_email="maintainers@loadopt.dev",
    description=(
        "Load-minimising robot configurations for contact tasks (ROS 2 node + offline CLI)."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "loadopt_node = loadopt_ros.ros.node:main",
            "loadopt = loadopt_ros.cli:main",
            "loadopt_sim_robot = loadopt_ros.ros.sim_robot:main",
        ],
    },
)
