"""Every package the code imports is declared where the tools read it: a ROS package as a
``package.xml`` exec_depend (rosdep, colcon), a Python library in ``setup.py`` (install_requires
or an extra) and pinned in ``requirements.lock``; the README's workspace ``pip install`` line pins
the run dependencies that have no rosdep key; each optional one is in ``optional.OPTIONAL``."""

import ast
import os
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from loadopt_ros import optional

REPO = Path(__file__).resolve().parent.parent
# import name -> PyPI distribution, where they differ
DISTRIBUTION = {"yaml": "pyyaml", "pinocchio": "pin", "mcap_ros2": "mcap-ros2-support"}
NO_ROSDEP_KEY = ("pin", "mcap", "mcap-ros2-support", "toppra", "rosbags")  # pip in a workspace


def imported_modules():
    """Top-level modules imported anywhere in loadopt_ros (absolute imports, stdlib left out)."""
    mods = set()
    for path in (REPO / "loadopt_ros").rglob("*.py"):
        for n in ast.walk(ast.parse(path.read_text())):
            if isinstance(n, ast.Import):
                mods.update(a.name.split(".")[0] for a in n.names)
            elif isinstance(n, ast.ImportFrom) and n.level == 0 and n.module:
                mods.add(n.module.split(".")[0])
    return {m for m in mods if m not in sys.stdlib_module_names and m != "loadopt_ros"}


def is_ros_package(module: str) -> bool:
    """A ROS package: in the ament index of AMENT_PREFIX_PATH (share/NAME/package.xml)."""
    prefixes = os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
    return any((Path(p) / "share" / module / "package.xml").is_file() for p in prefixes if p)


def setup_requirements():
    """(install_requires, every extra's requirements) of setup.py, read from its source."""
    call = next(
        n
        for n in ast.walk(ast.parse((REPO / "setup.py").read_text()))
        if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "setup"
    )
    kw = {
        k.arg: ast.literal_eval(k.value)
        for k in call.keywords
        if k.arg in ("install_requires", "extras_require")
    }
    extras = {r for reqs in kw.get("extras_require", {}).values() for r in reqs}
    return set(kw["install_requires"]), extras


def test_ros_imports_are_exec_depends_and_libraries_are_in_setup_py_and_the_lock():
    deps = {
        e.text
        for e in ET.parse(REPO / "package.xml").getroot()
        if e.tag in ("exec_depend", "depend")
    }
    required, extras = setup_requirements()
    lock = {
        line.split("==")[0].lower()
        for line in (REPO / "requirements.lock").read_text().splitlines()
        if "==" in line and not line.startswith("#")
    }
    mods = imported_modules()
    assert {"rclpy", "toppra", "rosbags", "diagnostic_msgs"} <= mods
    for m in sorted(mods):
        if is_ros_package(m):
            assert m in deps, f"{m} is imported but no package.xml exec_depend"
            continue
        dist = DISTRIBUTION.get(m, m)
        assert dist in required | extras, f"{m} ({dist}) is imported but not in setup.py"
        assert dist.lower() in lock, f"{dist} is not pinned in requirements.lock"
    assert {"python3-toppra-pip", "python3-rosbags-pip"} <= deps


def test_readme_workspace_line_pins_the_run_dependencies_without_a_rosdep_key():
    lock = dict(
        line.split("==")
        for line in (REPO / "requirements.lock").read_text().splitlines()
        if "==" in line and not line.startswith("#")
    )
    readme = (REPO / "README.md").read_text()
    lines = [x for x in readme.splitlines() if x.startswith("pip install pin==")]
    assert len(lines) == 1, lines
    for dist in NO_ROSDEP_KEY:
        assert re.search(rf"\b{re.escape(dist)}=={re.escape(lock[dist])}\b", lines[0]), dist


def test_every_optional_module_is_declared():
    required, extras = setup_requirements()
    for module, (dist, feature) in optional.OPTIONAL.items():
        assert dist in required | extras and feature, module
    assert optional.missing(optional.NODE_OPTIONAL) == []  # this venv has them all


def test_a_missing_optional_package_is_one_clear_line_not_an_internal_error(tmp_path):
    """``loadopt study`` without ray, ``study plot`` without matplotlib, ``replay`` without
    rosbags or mcap: exit code 2, one line naming the package and the install command."""
    import subprocess

    from test_node_ros_user import BLOCKER

    (tmp_path / "blocker").mkdir()
    (tmp_path / "blocker" / "sitecustomize.py").write_text(BLOCKER)
    base = dict(
        os.environ, PYTHONPATH=f"{tmp_path / 'blocker'}:{os.environ.get('PYTHONPATH', '')}"
    )
    study = str(REPO / "examples" / "yumi_plate_study.yaml")
    for blocked, args in (
        ("ray", ["study", study, "--output", str(tmp_path / "out.parquet")]),
        ("matplotlib", ["study", "plot", str(tmp_path / "out.parquet"), "--output", "x"]),
        ("rosbags", ["replay", str(REPO / "test" / "data" / "gantry.mcap")]),
        ("mcap", ["replay", str(REPO / "test" / "data" / "gantry.mcap")]),
    ):
        env = dict(base, LOADOPT_TEST_BLOCK=blocked)
        out = subprocess.run(
            [sys.executable, "-m", "loadopt_ros.cli", *args],
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
            cwd=tmp_path,
        )
        assert out.returncode == 2, out.stderr
        assert "internal error" not in out.stderr and "Traceback" not in out.stderr, out.stderr
        assert f"needs {blocked}, which is not installed: pip install {blocked}" in out.stderr
