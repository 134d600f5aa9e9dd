"""Gates: the style check (ruff, pinned in requirements.lock) and the architecture rule that only
``loadopt_ros.ros`` imports rclpy."""

import os
import subprocess
import sys
import textwrap

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CHECKED = ["loadopt_ros", "test", "bench", "scripts"]


def _ruff(*args):
    return subprocess.run(
        [sys.executable, "-m", "ruff", *args, *CHECKED],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_ruff_lint_clean():
    """pycodestyle + pyflakes at 99 columns (ruff.toml): no finding anywhere."""
    res = _ruff("check", "--no-cache")
    assert res.returncode == 0, res.stdout + res.stderr


def test_ruff_format_clean():
    """The tree is as ``ruff format`` writes it (so the formatter never makes unrelated diffs)."""
    res = _ruff("format", "--check", "--no-cache")
    assert res.returncode == 0, res.stdout + res.stderr


ARCHITECTURE_CHECK = textwrap.dedent("""
    import importlib, pkgutil, sys

    BLOCKED = ("rclpy", "rcl_interfaces", "sensor_msgs", "geometry_msgs", "std_msgs",
               "loadopt_interfaces", "builtin_interfaces", "service_msgs")

    class Block:
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in BLOCKED:
                raise ImportError(f"{name} is blocked by the architecture test")
            return None

    sys.meta_path.insert(0, Block())
    import loadopt_ros
    names = [m.name for m in pkgutil.walk_packages(loadopt_ros.__path__, "loadopt_ros.")]
    checked = 0
    for name in names:
        if name == "loadopt_ros.ros" or name.startswith("loadopt_ros.ros."):
            continue
        if name.endswith("__main__"):
            continue
        importlib.import_module(name)
        checked += 1
    assert checked >= 20, names
    try:
        importlib.import_module("loadopt_ros.ros.node")
    except ImportError as exc:
        assert "blocked" in str(exc)
    else:
        raise AssertionError("the blocker let rclpy through")
    print("ok", checked)
""")


def test_everything_outside_ros_imports_without_rclpy():
    """Every module of the package except ``loadopt_ros.ros.*`` imports with rclpy (and every ROS
    message package) made unimportable: the solver, the CLI and the log stay ROS-free."""
    res = subprocess.run(
        [sys.executable, "-c", ARCHITECTURE_CHECK],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0 and res.stdout.startswith("ok"), res.stdout + res.stderr
