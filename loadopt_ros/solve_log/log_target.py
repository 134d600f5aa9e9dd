"""What the record builders need of a solve log (``writer.SolveLog`` is the one implementation).

``solve_record``, ``path_log``, ``tf_records`` and ``follow_log`` build and commit records for a
``SolveLog`` without importing it (the writer imports them): they name it by this Protocol.
"""

from pathlib import Path
from typing import Optional, Protocol, Sequence

from .definitions import Payload


class RecordLog(Protocol):
    """A solve log that takes groups of encoded records (the fields ``SolveLog`` documents)."""

    node_name: str  # "/<node>" (the channels' prefix)
    service_name: str  # "/<node>/compute_best_configuration"
    max_record_bytes: int  # one group's bound (bytes) before it is summarised
    tf_prefix: str  # frame prefix of the proposals on /tf
    message: str  # what happened last
    path: Optional[Path]  # the current file

    @property
    def ok(self) -> bool:
        """True while records are written."""
        ...

    def next_sequence(self) -> int:
        """The next sequence number of the run."""
        ...

    def log_records(
        self, payloads: Sequence[Payload], model_id: str, sequence_number: int
    ) -> bool:
        """Commit one group of encoded records; True once on disk."""
        ...
