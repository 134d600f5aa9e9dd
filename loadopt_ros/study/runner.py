"""Running a study: on Ray (a local Ray by default, or a cluster at ``address``) or in-process.

Workers are Ray actors (one CPU each) that build each tool's robot model once and keep it
(solving.ModelCache). The driver sends chunks of tasks (contiguous task indices), keeps two chunks
in flight per actor, and writes each finished chunk to a part file at once (journal.py), so a
crash or Ctrl-C of the driver loses only unfinished chunks and ``resume`` skips the finished ones.
A worker process that dies is restarted by Ray and its chunk retried; a chunk that still fails
becomes rows with status INTERNAL_ERROR. Results do not depend on the worker count or order: each
task is solved by the deterministic solver on a model built from the same task-file mapping, and
rows are sorted by task index.

Network: a local Ray listens on 127.0.0.1 only (node IP 127.0.0.1, no dashboard) and never
reports usage (RAY_USAGE_STATS_ENABLED=0); see ``ray_environment``.
"""

import os
import socket
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Callable, Deque, Dict, List, Optional, Sequence, Tuple

from ..result import Status
from .journal import Journal
from .progress import Progress
from .solving import ModelCache, TaskRow, error_row, single_threaded, solve_chunk
from .spec import Study, TaskSpec
from .summary import StudySummary, summarise, write_summary
from .table import study_table

LOOPBACK = "127.0.0.1"
# Set in this process before Ray starts, inherited by every Ray process it starts. The second
# makes Ray on Linux take 127.0.0.1 as the node IP (its gRPC servers then bind to it).
OnRows = Callable[[List[TaskRow]], None]  # called with each finished chunk's rows

RAY_ENV = {"RAY_USAGE_STATS_ENABLED": "0", "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}


@dataclass
class RunSettings:
    """How to run. ``workers``: actors (None: every CPU of the Ray cluster; 0: in-process, no
    Ray). ``chunk``: tasks per call (None: automatic). ``object_store_mb``: a local Ray's object
    store (MB). ``temp_dir``: a local Ray's session folder (None: Ray's default)."""

    address: Optional[str] = None
    workers: Optional[int] = None
    chunk: Optional[int] = None
    object_store_mb: int = 200
    progress: Optional[bool] = None
    temp_dir: Optional[str] = None
    inflight: int = 2


@dataclass
class RunReport:
    """What a run did: tasks in all, finished before (resumed), solved now, wall time (s), rate
    (tasks/s solved now), the worker count and the summary."""

    n_tasks: int
    n_resumed: int
    n_solved: int
    wall_s: float
    rate: float
    workers: int
    summary: StudySummary = field(repr=False)
    first_rows_s: float = 0.0  # s from the start until the first chunk was back (startup)


def is_loopback(address: Optional[str]) -> bool:
    host = (address or "").replace("ray://", "").rsplit(":", 1)[0]
    return host in ("127.0.0.1", "localhost", "::1", "[::1]")


def ray_environment(address: Optional[str]) -> None:
    """Usage stats off always; the loopback node IP for a local Ray or a loopback cluster."""
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    if address is None or is_loopback(address):
        os.environ.update(RAY_ENV)


def probe(address: str, timeout: float = 5.0) -> None:
    """Fail fast (ConnectionError) when nothing listens at ``HOST:PORT``: Ray itself would keep
    retrying for minutes. ``ray://`` client addresses are left to Ray."""
    if address.startswith("ray://") or ":" not in address:
        return
    host, port = address.rsplit(":", 1)
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout).close()
    except (OSError, ValueError) as exc:
        raise ConnectionError(f"nothing answers at {address} ({exc})") from None


def start_ray(settings: RunSettings, n_cpus: int) -> bool:
    """Connect to ``settings.address`` or start a local Ray on loopback; True if this call
    started or connected it (and so must shut it down)."""
    from .. import optional

    optional.require("ray")  # MissingDependency: loadopt study says which and how to install
    ray_environment(settings.address)
    import ray

    if ray.is_initialized():
        return False
    common: Dict[str, Any] = {"log_to_driver": False, "configure_logging": False}
    if settings.address:
        probe(settings.address)
        ray.init(address=settings.address, **common)
    else:
        ray.init(
            address="local",
            num_cpus=n_cpus,
            _node_ip_address=LOOPBACK,
            include_dashboard=False,
            object_store_memory=settings.object_store_mb * 1024 * 1024,
            _temp_dir=settings.temp_dir,
            **common,
        )
    return True


def _worker_class() -> Any:  # a Ray actor class (ray.remote makes its type dynamic)
    import ray

    @ray.remote(num_cpus=1, max_restarts=2, max_task_retries=1)
    class StudyWorker:
        """A Ray actor that keeps the tools' robot models (solving.ModelCache)."""

        def __init__(self, tool_dicts: Sequence[Dict[str, Any]], base_dir: str) -> None:
            self.cache = ModelCache(tool_dicts, base_dir)
            self._limits = single_threaded()  # for the actor's lifetime

        def solve(self, specs: Sequence[TaskSpec]) -> List[TaskRow]:
            return solve_chunk(self.cache, specs)

    return StudyWorker


def _chunks(specs: List[TaskSpec], size: int) -> Deque[List[TaskSpec]]:
    return deque(specs[i : i + size] for i in range(0, len(specs), size))


def _chunk_size(settings: RunSettings, n_todo: int, workers: int) -> int:
    if settings.chunk:
        return settings.chunk
    return max(1, min(16, n_todo // max(1, 8 * workers)))


def _run_ray(
    study: Study, todo: List[TaskSpec], settings: RunSettings, workers: int, on_rows: OnRows
) -> None:
    """Solve ``todo`` on ``workers`` actors; ``on_rows(rows)`` as each chunk finishes."""
    import ray
    from ray.exceptions import RayError

    cls = _worker_class()
    tools = [t.task_dict for t in study.tools]
    actors = [cls.remote(tools, study.base_dir) for _ in range(workers)]
    queue = _chunks(todo, _chunk_size(settings, len(todo), workers))
    pending: Dict[Any, Tuple[Any, List[TaskSpec]]] = {}  # object ref -> (actor, chunk)
    for _ in range(settings.inflight):
        for a in actors:
            if queue:
                chunk = queue.popleft()
                pending[a.solve.remote(chunk)] = (a, chunk)
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            actor, chunk = pending.pop(ref)
            try:
                rows = ray.get(ref)
            except RayError as exc:
                msg = f"worker failed: {type(exc).__name__}: {str(exc).splitlines()[0][:300]}"
                rows = [error_row(s.index, Status.INTERNAL_ERROR, msg) for s in chunk]
            on_rows(rows)
            if queue:
                nxt = queue.popleft()
                pending[actor.solve.remote(nxt)] = (actor, nxt)
    for a in actors:
        ray.kill(a)


def _run_local(study: Study, todo: List[TaskSpec], on_rows: OnRows) -> None:
    cache = ModelCache([t.task_dict for t in study.tools], study.base_dir)
    with single_threaded():
        for chunk in _chunks(todo, 8):
            on_rows(solve_chunk(cache, chunk))


def _worker_count(settings: RunSettings) -> int:
    if settings.workers is not None:
        return settings.workers
    import ray

    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def summary_path(output: str) -> str:
    """``OUT.summary.json`` next to ``OUT.parquet``."""
    root = output[:-8] if output.endswith(".parquet") else output
    return root + ".summary.json"


def joint_names(study: Study) -> Dict[str, List[str]]:
    """Tool name -> the names of its free joints (the order of the ``q`` column)."""
    cache = ModelCache([t.task_dict for t in study.tools], study.base_dir)
    return {t.name: list(cache.get(i)[0].joint_names) for i, t in enumerate(study.tools)}


def _finish(study: Study, journal: Journal) -> StudySummary:
    table = study_table(study, journal.rows, joint_names(study))
    journal.finalise(table)
    summ = summarise(table, study.name)
    write_summary(summ, summary_path(journal.output))
    return summ


def _already_done(study: Study, journal: Journal) -> Optional[StudySummary]:
    """The summary of a finished output of this very study (resume of a finished run)."""
    if os.path.isdir(journal.parts) or not os.path.exists(journal.output):
        return None
    import pyarrow.parquet as pq
    from .errors import StudyError
    from .table import read_metadata

    table = pq.read_table(journal.output)
    if read_metadata(table).get("fingerprint") != study.fingerprint():
        raise StudyError(
            f"--resume: {journal.output} is the output of another study; "
            f"use --overwrite to replace it"
        )
    return summarise(table, study.name)


def _solve(study: Study, todo: List[TaskSpec], settings: RunSettings, on_rows: OnRows) -> int:
    """Solve ``todo`` (in-process for workers == 0, else on Ray); the number of workers used."""
    if not todo:
        return 0
    if settings.workers == 0:
        _run_local(study, todo, on_rows)
        return 0
    started = start_ray(settings, settings.workers or os.cpu_count() or 1)
    try:
        workers = _worker_count(settings)
        _run_ray(study, todo, settings, workers, on_rows)
        return workers
    finally:
        if started:
            import ray

            ray.shutdown()


def run_study(
    study: Study,
    output: str,
    settings: Optional[RunSettings] = None,
    resume: bool = False,
    overwrite: bool = False,
) -> RunReport:
    """Solve every task of ``study`` not yet finished and write ``output`` (Parquet, table.py)
    and its summary (``OUT.summary.json``). Raises ``StudyError`` for an output that exists
    (without ``resume`` / ``overwrite``) or belongs to another study."""
    settings = settings or RunSettings()
    output = os.fspath(output)
    journal = Journal(output, study.fingerprint(), study.n_tasks, study.name)
    if resume:
        summ = _already_done(study, journal)
        if summ is not None:
            return RunReport(study.n_tasks, study.n_tasks, 0, 0.0, 0.0, 0, summ)
    if settings.address and settings.workers != 0:
        probe(settings.address)  # before any file is written
    journal.open(resume, overwrite)
    done = journal.done
    todo = [s for s in study.specs() if s.index not in done]
    progress = Progress(study.n_tasks, len(done), enabled=settings.progress)

    first: List[float] = []

    def on_rows(rows: List[TaskRow]) -> None:
        if not first:
            first.append(time.perf_counter() - t0)
        journal.write(rows)
        progress.update(len(rows))

    t0 = time.perf_counter()
    try:
        workers = _solve(study, todo, settings, on_rows)
    finally:
        progress.close()
    wall = time.perf_counter() - t0
    summ = _finish(study, journal)
    return RunReport(
        study.n_tasks,
        len(done),
        len(todo),
        wall,
        len(todo) / wall if wall > 0 else 0.0,
        workers,
        summ,
        first[0] if first else 0.0,
    )
