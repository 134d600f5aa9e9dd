"""Which mesh files a URDF may make the process read, and how much of them.

A URDF comes from any DDS peer (``robot_description``), so its ``<mesh filename=...>`` must not
open any file the process can read. A mesh file is read only when

- its real path (symlinks resolved, ``..`` applied) lies below an allowed folder, a *root*: for
  ``package://NAME/rest`` the folder of package NAME (a folder ``<d>/NAME`` holding a
  ``package.xml``, ``d`` an ancestor of the URDF file's folder or a ``share`` folder of the ament
  prefixes, or any ``<d>/NAME`` for a ``package_dirs`` folder the caller gave); for a relative path
  the URDF file's folder; for an absolute or ``file://`` path any of those, or a folder the
  operator allowed (``MeshLimits.roots``, the node's read-only ``mesh_roots``); a symlink
  whose path as written lies below one of those folders is followed into a folder of the same
  ROS package as that path's (``ros_packages.followed_into_package``: a ``--symlink-install``
  workspace), nowhere else;
- it is a regular file (``fstat`` after ``O_NONBLOCK`` open: no FIFO, device or /proc file);
- the model's collision mesh files hold at most ``max_bytes`` bytes and ``max_triangles``
  triangles in all. Triangles are counted before the mesh is loaded for STL (the binary header's
  count, checked against the file size; an ASCII file's ``facet`` lines), after loading (before
  the convex hull) for other formats.

Every refusal is one text per mesh (``refusal``): the URDF's filename as given and the link,
whatever the reason (missing, outside the roots, special, too large, too many triangles), and no
folder of this machine, so that a peer learns nothing about which files exist.
"""

import os
from typing import Callable, Dict, Iterable, List, NamedTuple, Optional, Tuple

from ..boundedfile import regular_file
from ..exceptions import ModelError
from .ros_packages import followed_into_package

MAX_MESH_BYTES = 32 * 2**20  # bytes of all collision mesh files of a model
MAX_MESH_TRIANGLES = 1_000_000  # triangles of all collision meshes of a model
MAX_PAIRS = 20_000  # collision pairs a model (self pairs and obstacle pairs) may have checked
# geometry pairs on different bodies the automatic pair rule samples (no SRDF): 1000
# configurations each; the zoo's largest robot has 1,221 (ANYmal + Kinova), 199 boxes 19,488
MAX_RULE_PAIRS = 5_000


class MeshLimits(NamedTuple):
    """Bounds on the collision geometry of one model: its meshes (module docstring) and the
    number of pairs checked (``max_pairs``: self pairs, and robot geometries x obstacles;
    ``geometry.CollisionModel.build``, ``pair_count``)."""

    max_bytes: int = MAX_MESH_BYTES
    max_triangles: int = MAX_MESH_TRIANGLES
    roots: Tuple[str, ...] = ()  # further folders absolute mesh paths may lie below
    max_pairs: int = MAX_PAIRS
    max_rule_pairs: int = MAX_RULE_PAIRS  # pairs the automatic rule may sample (no SRDF)


DEFAULT = MeshLimits()


def refusal(filename: str, link: str, limits: MeshLimits) -> ModelError:
    """The one error of a mesh that is not read (names only what the URDF says)."""
    name = filename if len(filename) <= 256 else filename[:256] + "…"
    link = link if len(link) <= 64 else link[:64] + "…"
    return ModelError(
        f"collision mesh {name!r} of link {link!r} is not a readable mesh file below the URDF "
        "file's folder, its ROS package's folder (package://NAME with a package.xml) or "
        f"mesh_roots, within max_mesh_bytes {limits.max_bytes} and max_mesh_triangles "
        f"{limits.max_triangles} for all the model's meshes"
    )


def below(path: str, root: str) -> bool:
    """True if the real path ``path`` lies in the folder ``root`` (real path too)."""
    return path == root or path.startswith(root.rstrip(os.sep) + os.sep)


def stl_triangles(head: bytes, size: int, data_reader: Callable[[], bytes]) -> Optional[int]:
    """Returns the triangles of an STL file of ``size`` bytes whose first 84 bytes are ``head``:
    the binary count when the size matches it, else (an ASCII STL) the ``facet`` lines read with
    ``data_reader()`` (the whole file); None if it is no STL."""
    if len(head) >= 84:
        n = int.from_bytes(head[80:84], "little")
        if size == 84 + 50 * n:
            return n
    if head.lstrip().lower().startswith(b"solid"):
        return data_reader().lower().count(b"endfacet")
    return None


class MeshReader:
    """Checks each mesh a model's lookup found against the roots and the bounds, keeping the
    totals (one reader per model build)."""

    def __init__(self, limits: MeshLimits = DEFAULT) -> None:
        self.limits = limits
        self.bytes = 0
        self.triangles = 0
        self._seen: Dict[str, Optional[int]] = {}  # real path -> triangles (None: not counted)

    def check(self, filename: str, link: str, candidates: Iterable[Tuple[str, List[str]]]) -> str:
        """The real path of the first candidate (path, its roots) that is an allowed regular
        file within the bounds; else ``refusal``. The roots are folders (made real here)."""
        for path, roots in candidates:
            real = os.path.realpath(path)
            allowed = [os.path.realpath(r) for r in (*roots, *self.limits.roots) if r]
            if not any(below(real, r) for r in allowed) and not followed_into_package(
                path, real, (*roots, *self.limits.roots)
            ):
                continue
            if real in self._seen or self._take(real):
                return real
        raise refusal(filename, link, self.limits)

    def _take(self, real: str) -> bool:
        """Count the file ``real`` into the totals: False if it is not a regular file or the
        totals would exceed the bounds."""
        try:
            with regular_file(real, expand_user=False) as (fd, size):
                if size == 0 or self.bytes + size > self.limits.max_bytes:
                    return False
                head = os.pread(fd, 84, 0)
                tris = stl_triangles(head, size, lambda: os.pread(fd, size, 0))
        except OSError:  # missing, unreadable, not a regular file (FileRefused)
            return False
        if tris is not None and self.triangles + tris > self.limits.max_triangles:
            return False
        self.bytes += size
        self.triangles += tris or 0
        self._seen[real] = tris
        return True

    def check_loaded(self, loaded: Iterable[Tuple[str, str, int]]) -> None:
        """After loading: (filename, link, triangles) of every mesh; the meshes whose triangles
        were not counted before (not STL) are added now, ``refusal`` past the bound."""
        total = self.triangles
        for filename, link, tris in loaded:
            real = os.path.realpath(filename)
            if self._seen.get(real, 0) is None:
                total += tris
                self._seen[real] = tris
                if total > self.limits.max_triangles:
                    raise refusal(filename, link, self.limits)
        self.triangles = total
