"""ROS package folders on disk, as the mesh lookup needs them: the package folder a path lies
in (the nearest ``package.xml`` at or above it, symlinks not resolved), its ``<name>``, and the
symlink rule of ``mesh_paths`` / ``meshfiles`` (``followed_into_package``: a symlinked mesh is
followed only into a folder of the same package, as a ``colcon build --symlink-install``
workspace lays them out).
"""

import os
import xml.etree.ElementTree as ET
from typing import Optional, Sequence

MAX_PACKAGE_XML_BYTES = 1 << 20  # a package.xml larger than this names no package here


def package_folder_of(folder: str) -> Optional[str]:
    """The nearest folder at or above ``folder`` (as written, symlinks not resolved) that
    holds a ``package.xml``: the ROS package folder ``folder`` lies in; None if there is none."""
    d = os.path.abspath(folder)
    while True:
        if os.path.isfile(os.path.join(d, "package.xml")):
            return d
        up = os.path.dirname(d)
        if up == d:
            return None
        d = up


def package_name(folder: Optional[str]) -> str:
    """The ``<name>`` of the ``package.xml`` in ``folder`` ("" when there is none, it is
    larger than ``MAX_PACKAGE_XML_BYTES`` or it does not parse)."""
    if not folder:
        return ""
    try:
        with open(os.path.join(folder, "package.xml"), "rb") as f:
            data = f.read(MAX_PACKAGE_XML_BYTES + 1)
        if len(data) > MAX_PACKAGE_XML_BYTES:
            return ""
        el = ET.fromstring(data).find("name")
    except (OSError, ET.ParseError):
        return ""
    return (el.text or "").strip() if el is not None else ""


def followed_into_package(path: str, real: str, roots: Sequence[str]) -> bool:
    """True if the candidate ``path`` (real path ``real``) lies, as written (``..`` applied, no
    symlink resolved), below one of the allowed folders ``roots``, and its real path lies in a
    ROS package folder of the same package (``package.xml`` ``<name>``) as that root (the
    package folder at or above it; for a root in no package, such as a ``mesh_roots`` folder,
    the package of the path as written): module docstring, symlink-installed workspaces."""
    written = os.path.normpath(os.path.abspath(path))
    target = package_name(package_folder_of(os.path.dirname(real)))
    if not target:
        return False
    for root in roots:
        r = os.path.normpath(os.path.abspath(root))
        if written != r and not written.startswith(r.rstrip(os.sep) + os.sep):
            continue
        owner = package_name(package_folder_of(r)) or package_name(
            package_folder_of(os.path.dirname(written))
        )
        if owner == target:
            return True
    return False
