"""Rewrite the wheel builder's include folders in a venv's exported cmake files.

The ROS 2 Jazzy wheels export cmake targets that name
``/opt/python/cp3XX-cp3XX/include/python3.XX``
and ``/opt/python/cp3XX-cp3XX/lib/python3.XX/site-packages/numpy/_core/include``: folders of the
machine that built the wheels. cmake's generate step fails on them (README: "What make setup
does").
This script replaces them with this interpreter's include folder and numpy's include folder.
Usage: python scripts/fix_wheel_cmake.py VENV
"""

import pathlib
import re
import sys
import sysconfig

import numpy

NUMPY_RE = re.compile(
    r"/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages/numpy/_core/include"
)
PYINC_RE = re.compile(r"/opt/python/cp3\d+-cp3\d+/include/python3\.\d+")


def main(venv: str) -> int:
    root = pathlib.Path(venv)
    py_include = sysconfig.get_paths()["include"]
    np_include = numpy.get_include()
    changed = 0
    for path in sorted(root.glob("share/*/cmake/*.cmake")):
        text = path.read_text()
        if "/opt/python/" not in text:
            continue
        new = PYINC_RE.sub(py_include, NUMPY_RE.sub(np_include, text))
        if new != text:
            path.write_text(new)
            changed += 1
    left = [str(p) for p in root.glob("share/*/cmake/*.cmake") if "/opt/python/" in p.read_text()]
    if left:
        print(f"fix_wheel_cmake: /opt/python/ still named in {left}", file=sys.stderr)
        return 1
    print(f"fix_wheel_cmake: rewrote {changed} file(s) to {py_include} and {np_include}")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
