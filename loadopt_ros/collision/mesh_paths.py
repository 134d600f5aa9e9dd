"""Where a URDF's collision meshes are: the one lookup of the CLI, the node and the library.

A ``<mesh filename=...>`` is found by ``resolve_mesh``:

- ``package://NAME/rest``: ``NAME/rest`` under each package folder (``package_folders``): the
  folders given (``package_dirs``: folders that hold package folders, or a package folder named
  ``NAME`` itself), every ancestor folder of the URDF's folder (a source tree or an installed
  ``share`` folder holding ``NAME``), then the ``share`` folder of every prefix of
  ``AMENT_PREFIX_PATH`` (the ament index: ``<prefix>/share/NAME``);
- ``file:///abs/path`` and an absolute path: that file;
- a relative path: relative to the URDF's folder, then to each folder given.

The first regular file found wins. A URDF given as XML text (``robot_description``) has no folder
unless one is given (``RobotModel.from_urdf(urdf_dir=...)``; the node gives the folder of a
``robot_model`` file). ``collision_urdf`` rewrites the ``<collision>`` meshes of a URDF to the
files found, so that pinocchio reads exactly those; a mesh not found is a ``ModelError`` naming
it, its link and the folders searched.
"""

import os
import xml.etree.ElementTree as ET
from typing import List, Optional, Sequence, Tuple

from ..exceptions import ModelError


def package_folders(urdf_dir: Optional[str], package_dirs: Sequence[str] = ()) -> List[str]:
    """The folders ``package://NAME/...`` is looked up in, in order (module docstring)."""
    dirs = [os.path.abspath(d) for d in package_dirs]
    if urdf_dir:
        d = os.path.abspath(urdf_dir)
        while True:
            dirs.append(d)
            up = os.path.dirname(d)
            if up == d:
                break
            d = up
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            dirs.append(os.path.join(os.path.abspath(prefix), "share"))
    out = []
    for d in dirs:
        if d not in out and os.path.isdir(d):
            out.append(d)
    return out


def _candidates(filename: str, urdf_dir, package_dirs, folders) -> List[str]:
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        name = rest.split("/", 1)[0]
        tail = rest[len(name) + 1 :]
        own = [d for d in package_dirs if os.path.basename(os.path.normpath(d)) == name]
        return [os.path.join(d, tail) for d in own] + [os.path.join(d, rest) for d in folders]
    if filename.startswith("file://"):
        return [filename[len("file://") :]]
    if os.path.isabs(filename):
        return [filename]
    roots = ([urdf_dir] if urdf_dir else []) + list(package_dirs)
    return [os.path.join(os.path.abspath(d), filename) for d in roots]


def resolve_mesh(
    filename: str,
    urdf_dir: Optional[str],
    package_dirs: Sequence[str] = (),
    folders: Optional[List[str]] = None,
) -> Optional[str]:
    """The file a URDF mesh ``filename`` names (absolute path), None if none is found.
    ``folders``: ``package_folders(urdf_dir, package_dirs)`` when already computed."""
    if folders is None:
        folders = package_folders(urdf_dir, package_dirs)
    for path in _candidates(filename, urdf_dir, package_dirs, folders):
        if os.path.isfile(path):
            return os.path.abspath(path)
    return None


def collision_urdf(xml: str, urdf_dir, package_dirs=()) -> Tuple[str, List[str]]:
    """(the URDF with every ``<collision>`` mesh's filename replaced by the file found, those
    files in document order). A mesh not found: ModelError naming it, its link and the folders
    searched. ``<visual>`` elements are left as they are (not read)."""
    root = ET.fromstring(xml)
    folders = package_folders(urdf_dir, package_dirs)
    found = []
    for link in root.iter("link"):
        for col in link.iter("collision"):
            for mesh in col.iter("mesh"):
                name = mesh.get("filename") or ""
                path = resolve_mesh(name, urdf_dir, package_dirs, folders)
                if path is None:
                    raise ModelError(
                        f"collision mesh {name!r} of link {link.get('name')!r} not found "
                        f"(the URDF's folder {urdf_dir!r}, package folders searched: {folders})"
                    )
                mesh.set("filename", path)
                found.append(path)
    if not found:
        return xml, []
    return ET.tostring(root, encoding="unicode"), found
