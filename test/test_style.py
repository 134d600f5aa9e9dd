"""Gates: the style check (ruff, pinned in requirements.lock), the type check of the core (mypy,
pinned too; mypy.ini says what it checks) and the architecture rule that only ``loadopt_ros.ros``
imports rclpy."""

import os
import subprocess
import sys
import textwrap

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CHECKED = ["loadopt_ros", "test", "bench", "scripts", "setup.py"]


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


def _mypy_sections():
    """The mypy.ini section names (``mypy-<modules>``) with their options."""
    import configparser

    cfg = configparser.ConfigParser()
    cfg.read(os.path.join(ROOT, "mypy.ini"))
    return cfg


def test_mypy_clean(tmp_path):
    """The type checker (mypy, pinned in requirements.lock) finds no error in the modules mypy.ini
    checks (its header says which are checked, which strict and which not yet)."""
    res = subprocess.run(
        [sys.executable, "-m", "mypy", "--config-file", "mypy.ini", "--cache-dir", str(tmp_path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0 and "Success" in res.stdout, res.stdout + res.stderr


def _strict_modules():
    """The module names of the sections with disallow_untyped_defs (``pkg.*``: every module of
    the package)."""
    cfg = _mypy_sections()
    out = []
    for section in cfg.sections():
        if section.startswith("mypy-") and cfg[section].getboolean("disallow_untyped_defs"):
            for name in (m.strip() for m in section[len("mypy-") :].split(",")):
                if not name.endswith(".*"):
                    out.append(name)
                    continue
                folder = os.path.join(ROOT, *name[:-2].split("."))
                out += [
                    f"{name[:-2]}.{f[:-3]}"
                    for f in sorted(os.listdir(folder))
                    if f.endswith(".py") and f != "__init__.py"
                ]
    return sorted(set(out))


def _module_file(module):
    rel = module.replace(".", os.sep)
    if os.path.isdir(os.path.join(ROOT, rel)):
        return os.path.join(rel, "__init__.py")
    return rel + ".py"


# checked modules whose public signatures are all hinted though private helpers are not (yet)
PUBLIC_HINTED: list = []  # none at present: every checked module is strict


def test_strict_modules_fully_hinted():
    """Every module mypy.ini marks strict has every argument and return hinted, and the modules of
    ``PUBLIC_HINTED`` every public one (scripts/type_coverage.py counts them with ast)."""
    sys.path.insert(0, os.path.join(ROOT, "scripts"))
    try:
        import type_coverage
    finally:
        sys.path.pop(0)
    strict = _strict_modules()
    assert len(strict) >= 10, strict
    files = [f.strip() for f in _mypy_sections()["mypy"]["files"].split(",") if f.strip()]
    short = []
    for module in strict + PUBLIC_HINTED:
        path = _module_file(module)
        assert os.path.isfile(os.path.join(ROOT, path)), path
        assert any(path == f or path.startswith(f.rstrip("/") + os.sep) for f in files), (
            f"{module} is not among the files mypy.ini checks"
        )
        cov = type_coverage.module_coverage(path)
        counts = cov.every if module in strict else cov.public
        if counts.hinted != counts.total:
            short.append(f"{module}: {counts.hinted}/{counts.total}")
    assert not short, short


FRONT_ENDS = ("solve_log", "study", "cli", "online", "ros")


def test_front_ends_strict_or_named_not_checked():
    """Every module of the front ends (``loadopt_ros/<front end>/``) is strict (checked by mypy,
    every signature hinted: ``test_strict_modules_fully_hinted``) or named in mypy.ini's "Not
    checked yet" header (``ros/node.py``): no front-end module is unchecked silently."""
    import re

    with open(os.path.join(ROOT, "mypy.ini"), encoding="utf-8") as f:
        text = f.read()
    header = text[text.index("# Not checked yet") : text.index("[mypy]")]
    named = set(re.findall(r"\b([a-z_]+/[a-z_]+\.py)\b", header))
    strict = set(_strict_modules())
    unlisted, both = [], []
    for folder in FRONT_ENDS:
        for name in sorted(os.listdir(os.path.join(ROOT, "loadopt_ros", folder))):
            if not name.endswith(".py"):
                continue
            stem = name[:-3]
            module = f"loadopt_ros.{folder}" + ("" if stem == "__init__" else f".{stem}")
            listed = f"{folder}/{name}" in named
            if module in strict and listed:
                both.append(module)
            elif module not in strict and not listed:
                unlisted.append(module)
    assert not unlisted, f"front-end modules neither strict nor named not checked: {unlisted}"
    assert not both, f"strict modules still named not checked in mypy.ini: {both}"
