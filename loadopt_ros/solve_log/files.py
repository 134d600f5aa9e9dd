"""The solve log's files: the committing stream, the provisional end, names, the folder's cap.

Durability rule (the package docstring has the layout): the MCAP writer writes into a
``CommitFile``, which keeps the bytes in memory until ``commit(end)`` writes them plus a
provisional end (a DataEnd and a Footer without summary, ``provisional_end``) with one
``os.pwrite`` at the committed position and fsyncs; the next commit overwrites that end. A failed
write cuts the file back to the last commit and rewrites its end: every reader still opens the
file. ``create_file`` names a run's files (``loadopt_<start>[-<pid>[-<k>]]_<index>.mcap``, never
taking an existing one) and ``trim_folder`` keeps the folder's log files within a total size.
``default_log_dir`` is the folder when none is given (the ROS log area's ``loadopt``).
"""

import datetime
import os
from pathlib import Path
from typing import TYPE_CHECKING, List, Tuple

if TYPE_CHECKING:
    from mcap.writer import Writer


def provisional_end() -> bytes:
    """The bytes that end a committed file: DataEnd, a Footer with no summary, the magic."""
    from mcap.data_stream import RecordBuilder
    from mcap.records import DataEnd, Footer

    builder = RecordBuilder()
    DataEnd(data_section_crc=0).write(builder)
    Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(builder)
    return builder.end() + b"\x89MCAP0\r\n"


class CommitFile:
    """The stream ``mcap.writer.Writer`` writes into: bytes collect in memory; ``commit(end)``
    writes them, plus ``end`` (not counted as written), with one ``os.pwrite`` at the committed
    position, then fsyncs. The next commit starts where ``end`` started, overwriting it."""

    def __init__(self, fd: int, path: Path, fsync: bool) -> None:
        self.path = path
        self.fd = fd
        self.position = 0
        self.pending = bytearray()
        self.fsync = fsync
        self.end = b""  # the end written by the last commit (at ``position``)

    def write(self, data: bytes) -> int:
        self.pending += data
        return len(data)

    def tell(self) -> int:
        return self.position + len(self.pending)

    def flush(self) -> None:  # mcap's Writer.flush() calls it; commit() does the real work
        pass

    def commit(self, end: bytes = b"") -> None:
        """Write the pending bytes and ``end`` at the committed position. On an OS error (disk
        full, I/O error) the file is cut back to the last commit and that commit's end is
        written again (``restore``), then the error is raised: the file stays a valid MCAP."""
        data = bytes(self.pending) + end
        offset = 0
        try:
            while offset < len(data):
                offset += _pwrite(self.fd, data[offset:], self.position + offset)
            if not end:
                os.ftruncate(self.fd, self.position + len(self.pending))
            if self.fsync:
                os.fsync(self.fd)
        except OSError:
            self.restore()
            raise
        self.position += len(self.pending)
        self.pending.clear()
        self.end = end

    def restore(self) -> None:
        """Cut the file back to the last commit and rewrite that commit's end in place. The end's
        bytes were on disk there already, so this needs no new space. Best effort."""
        self.pending.clear()
        try:
            os.ftruncate(self.fd, self.position + len(self.end))
            written = 0
            while written < len(self.end):
                written += os.pwrite(self.fd, self.end[written:], self.position + written)
            os.fsync(self.fd)
        except OSError:
            pass

    def close(self) -> None:
        os.close(self.fd)


_pwrite = os.pwrite  # tests replace it to simulate a full disk


def mcap_writer(stream: CommitFile) -> "Writer":
    """A started MCAP writer (profile ros2, uncompressed chunks) over ``stream``."""
    from mcap.writer import CompressionType, Writer

    # mcap types the stream as a file; CommitFile has what it calls (write, tell, flush)
    writer = Writer(
        stream,  # type: ignore[arg-type]
        chunk_size=1 << 30,
        compression=CompressionType.NONE,
        use_chunking=True,
    )
    writer.start(profile="ros2", library="loadopt_ros solve_log")
    return writer


def create_file(
    log_dir: Path, started: datetime.datetime, stem: str, index: int
) -> Tuple[int, Path, str]:
    """(fd, path, stem) of a new file, created with O_EXCL so that no two writers share one.

    The first file of a run (``stem`` "") is ``loadopt_<start time>_0.mcap``; when that name is
    taken (another run, or another writer of this process, started in the same second) the stem
    gets ``-<pid>``, then ``-<pid>-<k>`` (k = 2, 3, ...). Rotations pass the stem back in and
    keep it (``index``: the file's number in the run)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL
    base = "loadopt_" + started.strftime("%Y_%m_%d-%H_%M_%S")
    stems = [stem] if stem else [base, f"{base}-{os.getpid()}"]
    stems += [f"{base}-{os.getpid()}-{k}" for k in range(2, 1000)]
    for candidate in stems:
        path = log_dir / f"{candidate}_{index}.mcap"
        try:
            fd = os.open(path, flags, 0o644)
        except FileExistsError:
            continue
        return fd, path, candidate
    raise FileExistsError(f"no free file name for {base} in {log_dir}")


def trim_folder(
    log_dir: Path, current: Path, current_bytes: int, cap: int, removed: List[Path]
) -> int:
    """Remove the oldest of the folder's other log files (``loadopt_*.mcap``; modification time,
    then name) until they and ``current`` (``current_bytes`` long, never removed, even when it
    alone is over the cap) total at most ``cap`` bytes; each removed path is appended to
    ``removed``. Returns the bytes of the other files that remain."""
    others = []
    for path in log_dir.glob("loadopt_*.mcap"):
        try:
            st = path.stat()
        except OSError:
            continue
        if path != current and path.is_file():
            others.append((st.st_mtime_ns, path.name, path, st.st_size))
    others.sort()
    total = current_bytes + sum(o[3] for o in others)
    for _, _, path, size in others:
        if total <= cap:
            break
        try:
            path.unlink()
        except FileNotFoundError:  # another writer removed it
            pass
        total -= size
        removed.append(path)
    return total - current_bytes


def default_log_dir() -> Path:
    """The ROS log area's ``loadopt`` folder: ``$ROS_LOG_DIR``, ``$ROS_HOME/log`` or
    ``~/.ros/log``."""
    if os.environ.get("ROS_LOG_DIR"):
        base = Path(os.environ["ROS_LOG_DIR"])
    elif os.environ.get("ROS_HOME"):
        base = Path(os.environ["ROS_HOME"]) / "log"
    else:
        base = Path.home() / ".ros" / "log"
    return base.expanduser() / "loadopt"
