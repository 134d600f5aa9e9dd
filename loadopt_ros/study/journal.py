"""Incremental output: finished rows go to part files as they arrive; the final file is built
from them at the end.

``OUT.parquet.parts/`` holds ``study.json`` (name, fingerprint, task count) and one
``part-NNNNNN.parquet`` per finished chunk of tasks, each written to a temporary name, fsynced and
renamed, so a part file is either whole or absent: a driver killed at any instant (kill -9, power
loss after the fsync) loses only the tasks still being solved. ``--resume`` reads the parts, skips
their tasks and goes on; when every task has a row the final ``OUT.parquet`` is written the same
way (temporary, fsync, rename) and the parts folder is removed.
"""

import json
import os
import shutil
from typing import TYPE_CHECKING, Callable, List

from .errors import StudyError
from .solving import TaskRow

if TYPE_CHECKING:
    import pyarrow as pa


def _fsync_write(path: str, write: Callable[[str], object]) -> None:
    tmp = path + ".tmp"
    write(tmp)
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)


class Journal:
    """The part files of one output; ``rows`` are the tasks already finished (after ``open``)."""

    def __init__(self, output: str, fingerprint: str, n_tasks: int, name: str) -> None:
        self.output = os.fspath(output)
        self.parts = self.output + ".parts"
        self.meta = {"name": name, "fingerprint": fingerprint, "n_tasks": n_tasks}
        self.rows: List[TaskRow] = []
        self._seq = 0

    def open(self, resume: bool, overwrite: bool) -> None:
        """Start a run: fresh (refusing to clobber an earlier one unless ``overwrite``) or
        resumed."""
        exists = os.path.exists(self.parts) or os.path.exists(self.output)
        if exists and overwrite:
            shutil.rmtree(self.parts, ignore_errors=True)
            if os.path.exists(self.output):
                os.remove(self.output)
        elif exists and not resume:
            raise StudyError(
                f"{self.output} (or its .parts folder) already exists: pass --resume "
                f"to finish that run or --overwrite to start again"
            )
        if resume and os.path.isdir(self.parts):
            self._load()
        os.makedirs(self.parts, exist_ok=True)
        meta_path = os.path.join(self.parts, "study.json")
        if not os.path.exists(meta_path):
            _fsync_write(meta_path, lambda p: open(p, "w").write(json.dumps(self.meta)))

    def _load(self) -> None:
        import pyarrow.parquet as pq
        from .table import table_to_rows

        meta_path = os.path.join(self.parts, "study.json")
        if os.path.exists(meta_path):
            with open(meta_path) as f:
                old = json.load(f)
            if old.get("fingerprint") != self.meta["fingerprint"]:
                raise StudyError(
                    f"--resume: {self.parts} belongs to another study "
                    f"({old.get('name')!r}, {old.get('n_tasks')} tasks): the study "
                    f"file changed; use --overwrite to start again"
                )
        seen = set()
        for name in sorted(os.listdir(self.parts)):
            if name.endswith(".tmp"):  # a part being written when the driver died
                os.remove(os.path.join(self.parts, name))
                continue
            if name.startswith("part-") and name.endswith(".parquet"):
                self._seq = max(self._seq, int(name[5:-8]) + 1)
                for r in table_to_rows(pq.read_table(os.path.join(self.parts, name))):
                    if r.index not in seen:
                        seen.add(r.index)
                        self.rows.append(r)

    @property
    def done(self) -> set:
        return {r.index for r in self.rows}

    def write(self, rows: List[TaskRow]) -> None:
        """Append finished rows as one part file (whole or absent)."""
        import pyarrow.parquet as pq
        from .table import rows_to_table

        path = os.path.join(self.parts, f"part-{self._seq:06d}.parquet")
        self._seq += 1
        table = rows_to_table(rows)
        _fsync_write(path, lambda p: pq.write_table(table, p))
        self.rows.extend(rows)

    def finalise(self, table: "pa.Table") -> None:
        """Write the final file (temporary, fsync, rename) and remove the parts folder."""
        import pyarrow.parquet as pq

        _fsync_write(self.output, lambda p: pq.write_table(table, p))
        shutil.rmtree(self.parts, ignore_errors=True)
