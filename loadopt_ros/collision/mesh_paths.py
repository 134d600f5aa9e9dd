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
files found, so that pinocchio reads exactly those, after ``meshfiles`` has checked them (below
an allowed folder, regular, within the byte and triangle bounds); a mesh not found or not allowed
is the one ``meshfiles.refusal`` ``ModelError`` naming it and its link (no folders).

Symlinks (``colcon build --symlink-install`` installs a package's meshes, URDFs and
``package.xml`` as symlinks into ``src/``): a candidate whose real path leaves its allowed folder
is still read when the path as written lies below that folder (``..`` applied, no symlink
followed) and its real path lies inside a ROS package folder (the nearest folder holding a
``package.xml``) of the same package as the allowed folder
(``ros_packages.followed_into_package``; the installed ``share/NAME`` and ``src/NAME`` both name
NAME). A symlink into any other folder
(``/etc``, another package, a folder without ``package.xml``) stays refused.

``mesh_uri`` is the URI a marker gives RViz for a ``<visual>`` mesh: ``package://NAME/...``
when NAME is in the ament index (RViz resolves it there), else ``file://`` and the file found
(a relative path, an absolute path, a ``package://`` of a package found only beside the URDF);
as given when nothing is found.
"""

import os
from functools import lru_cache
from typing import TYPE_CHECKING, Any, List, Optional, Sequence, Tuple

from ..exceptions import ModelError
from ..robot_xml import parse_urdf, to_text

if TYPE_CHECKING:
    from .meshfiles import MeshReader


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


def _candidates(
    filename: str, urdf_dir: Optional[str], package_dirs: Sequence[str], folders: List[str]
) -> List[str]:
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


def allowed_roots(
    filename: str, urdf_dir: Optional[str], package_dirs: Sequence[str], folders: List[str]
) -> List[str]:
    """The folders a mesh ``filename`` may resolve below (``meshfiles``): for
    ``package://NAME/...`` the package folders ``<d>/NAME`` that hold a ``package.xml`` (any for a
    ``package_dirs`` folder, and a given folder named NAME itself); else the URDF's folder and
    the ``package_dirs`` folders (``meshfiles.MeshLimits.roots`` are added by the reader)."""
    given = [os.path.abspath(d) for d in package_dirs]
    if filename.startswith("package://"):
        name = filename[len("package://") :].split("/", 1)[0]
        if name in ("", ".", ".."):
            return []
        roots = [d for d in given if os.path.basename(os.path.normpath(d)) == name]
        for d in folders:
            pkg = os.path.join(d, name)
            if d in given or os.path.isfile(os.path.join(pkg, "package.xml")):
                roots.append(pkg)
        return roots
    return ([os.path.abspath(urdf_dir)] if urdf_dir else []) + given


def collision_urdf(
    xml: str,
    urdf_dir: Optional[str],
    package_dirs: Sequence[str] = (),
    reader: Optional["MeshReader"] = None,
) -> Tuple[str, List[str]]:
    """Returns (the URDF with every ``<collision>`` mesh's filename replaced by the file found and
    allowed, those files in document order). ``reader``: a ``meshfiles.MeshReader`` (default
    bounds) that checks each candidate against its ``allowed_roots`` and the bounds; a mesh not
    found or not allowed is its one refusal (no folders named). ``<visual>`` elements are left as
    they are (not read). A URDF whose robot, link, collision, geometry or mesh elements are in an
    XML namespace is refused (ElementTree would not see those meshes, pinocchio would load them);
    namespaced extension elements (Gazebo's, PR2's ``controller:`` ...) are fine."""
    from .meshfiles import MeshReader

    reader = reader or MeshReader()
    root = parse_urdf(xml)
    if any(_namespaced_urdf_tag(el.tag) for el in root.iter()):
        raise ModelError("the URDF's elements are in an XML namespace (xmlns=...): not supported")
    folders = package_folders(urdf_dir, package_dirs)
    found = []
    for link in root.iter("link"):
        for col in link.iter("collision"):
            for mesh in col.iter("mesh"):
                name = mesh.get("filename") or ""
                roots = allowed_roots(name, urdf_dir, package_dirs, folders)
                cands = [(c, roots) for c in _candidates(name, urdf_dir, package_dirs, folders)]
                path = reader.check(name, link.get("name") or "", cands)
                mesh.set("filename", path)
                found.append(path)
    if not found:
        return xml, []
    return to_text(root), found


_URDF_TAGS = ("robot", "link", "collision", "geometry", "mesh")


def _namespaced_urdf_tag(tag: Any) -> bool:
    """True for a URDF element of ``collision_urdf``'s walk in an XML namespace (``{uri}link``)."""
    return isinstance(tag, str) and tag.startswith("{") and tag.split("}", 1)[1] in _URDF_TAGS


def _in_ament_index(name: str) -> bool:
    """True if ``<prefix>/share/NAME`` exists for a prefix of ``AMENT_PREFIX_PATH`` (where
    RViz's resource retriever resolves ``package://NAME``)."""
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix and os.path.isdir(os.path.join(prefix, "share", name)):
            return True
    return False


def mesh_uri(filename: str, urdf_dir: Optional[str], package_dirs: Sequence[str] = ()) -> str:
    """The URI RViz can load for the URDF mesh ``filename`` (module docstring). A path with a
    ``..`` component is left as given (no lookup outside the folders it names)."""
    return _mesh_uri(
        filename, urdf_dir, tuple(package_dirs), os.environ.get("AMENT_PREFIX_PATH", "")
    )


@lru_cache(maxsize=256)
def _mesh_uri(filename: str, urdf_dir: Optional[str], package_dirs: tuple, _ament: str) -> str:
    if filename.startswith("file://"):
        return filename
    if filename.startswith("package://"):
        name = filename[len("package://") :].split("/", 1)[0]
        if name and _in_ament_index(name):
            return filename
    elif os.path.isabs(filename):
        return "file://" + filename
    if ".." in filename.replace("\\", "/").split("/"):
        return filename
    found = resolve_mesh(filename, urdf_dir, package_dirs)
    return "file://" + found if found else filename
