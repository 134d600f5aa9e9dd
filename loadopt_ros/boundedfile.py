"""The one bounded file read of the package: URDFs and SRDFs (``urdf_bounds``, the node's
``robot_model`` and SRDF files too), user YAML files (``yamltext.read_text``), cell files
(``collision.cellfile``) and the collision meshes' check (``collision.meshfiles``) open files
here.

A file is read only if it is a regular file of 1 to ``max_bytes`` bytes: it is opened
``O_NONBLOCK | O_NOCTTY`` (a FIFO never blocks, a terminal never becomes ours), its size comes
from ``fstat`` before any byte is read (a 1 GB file costs nothing, a device or a directory is
never read), an empty file is refused (``/proc`` files report 0 bytes) and at most
``size + 1`` bytes are read (never a buffer of ``max_bytes``, which may be 1e12), so a file that
grew after ``fstat`` is refused too. Each caller words the refusal its own way from
``FileRefused.kind`` (its texts are part of its contract). ``regular_file`` is the same open and
check for a caller that reads only part of a file (``collision.meshfiles``).
"""

import errno
import os
import stat
from contextlib import contextmanager
from typing import Iterator, Tuple, Union

KINDS = ("special", "empty", "too_large", "grew")


class FileRefused(OSError):
    """A file ``read_bounded`` does not read: ``kind`` one of ``KINDS`` (not a regular file,
    0 bytes, more than the bound by ``fstat``, more than the bound when read), ``size`` its
    ``fstat`` size (bytes), ``max_bytes`` the bound; ``strerror`` says it in words."""

    def __init__(self, kind: str, size: int, max_bytes: int) -> None:
        texts = {
            "special": (errno.EINVAL, "not a regular file"),
            "empty": (errno.ENODATA, "an empty file (0 bytes)"),
            "too_large": (errno.EFBIG, f"{size} bytes: at most {max_bytes}"),
            "grew": (errno.EFBIG, f"more than {max_bytes} bytes"),
        }
        code, text = texts[kind]
        super().__init__(code, text)
        self.kind, self.size, self.max_bytes = kind, size, max_bytes


@contextmanager
def regular_file(
    path: Union[str, "os.PathLike[str]"], expand_user: bool = True, max_bytes: int = 0
) -> Iterator[Tuple[int, int]]:
    """Opens ``path`` ``O_RDONLY | O_NONBLOCK | O_NOCTTY`` and yields (its descriptor, its size
    in bytes by ``fstat``) when it is a regular file, closing it afterwards; nothing is read.
    Raises ``FileRefused`` ("special") for anything else, and what ``os.open`` / ``os.fstat``
    raise unchanged (``max_bytes``: the caller's bound, recorded in the refusal). For a caller
    that reads only part of a file (``collision.meshfiles``: an STL header) or counts it against
    a total."""
    name = os.fspath(path)
    if expand_user:
        name = os.path.expanduser(name)
    fd = os.open(name, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY)
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise FileRefused("special", info.st_size, max_bytes)
        yield fd, info.st_size
    finally:
        os.close(fd)


def read_bounded(
    path: Union[str, "os.PathLike[str]"], max_bytes: int, expand_user: bool = True
) -> bytes:
    """Returns the bytes of the regular file ``path`` of 1 to ``max_bytes`` bytes (module
    docstring); ``expand_user``: ``~`` names the home folder. Raises ``FileRefused`` for a file
    it does not read, and what ``os.open`` / ``os.fstat`` / ``os.read`` raise (``OSError``:
    missing, unreadable; ``ValueError``: a path with a NUL byte) unchanged."""
    with regular_file(path, expand_user, max_bytes) as (fd, size):
        if size == 0:
            raise FileRefused("empty", 0, max_bytes)
        if size > max_bytes:
            raise FileRefused("too_large", size, max_bytes)
        data = os.read(fd, size + 1)
    if len(data) > max_bytes:
        raise FileRefused("grew", size, max_bytes)
    return data
