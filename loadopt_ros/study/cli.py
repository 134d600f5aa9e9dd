"""``loadopt study``: run a study file on Ray, or draw its pictures.

    loadopt study STUDY.yaml --output OUT.parquet [--address HOST:PORT] [--workers N]
                  [--resume | --overwrite] [--chunk N] [--object-store-mb MB] [--dry-run]
    loadopt study plot OUT.parquet --output DIR [--limit U]

The task count is printed before anything runs. Exit codes: 0 the study ran (failed tasks are
rows with their status), 2 bad input (study file, base task, output of another study, Ray
address), 130 interrupted (finished tasks are kept: rerun with ``--resume``).
"""

import argparse
import sys
from typing import TYPE_CHECKING, Optional

if TYPE_CHECKING:
    from .spec import Study

EXIT_OK, EXIT_INPUT, EXIT_INTERRUPTED = 0, 2, 130


def add_parser(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """Register the ``study`` verb on the ``loadopt`` sub-command parsers."""
    p = subparsers.add_parser(
        "study",
        help="run a study (thousands of tasks) on Ray, or plot it",
        description=__doc__,
        formatter_class=argparse.RawTextHelpFormatter,
    )
    p.add_argument("study", metavar="STUDY.yaml|plot", help="study file, or `plot`")
    p.add_argument("file", nargs="?", metavar="OUT.parquet", help="with plot: the study output")
    p.add_argument(
        "--output",
        "-o",
        required=True,
        help="run: the Parquet file to write; plot: the folder for the PNG files",
    )
    p.add_argument("--address", help="an existing Ray cluster (HOST:PORT); default a local Ray")
    p.add_argument("--workers", type=int, help="worker actors (default every CPU; 0 in-process)")
    p.add_argument("--resume", action="store_true", help="finish an interrupted run of OUT")
    p.add_argument("--overwrite", action="store_true", help="replace an earlier OUT")
    p.add_argument("--chunk", type=int, help="tasks per worker call (default automatic, <= 16)")
    p.add_argument("--object-store-mb", type=int, default=200, help="local Ray object store (MB)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--dry-run", action="store_true", help="print the task count and stop")
    p.add_argument(
        "--limit",
        type=float,
        default=1.0,
        help="plot: the utilisation outlined as the feasible limit (default 1.0)",
    )
    p.set_defaults(run=run)


def _err(msg: str) -> int:
    print(f"loadopt study: {msg}", file=sys.stderr)
    return EXIT_INPUT


def describe(study: "Study") -> str:
    """``N tasks = a tools x b placements x ...`` (the sizes of the sweeps)."""
    sizes = [
        (len(study.tools), "tools"),
        (len(study.placements), "placements"),
        (len(study.objectives), "objectives"),
        (len(study.masks), "masks"),
        (len(study.wrenches), "wrenches"),
        (len(study.orientations), "orientations"),
        (len(study.positions.points), f"positions ({study.positions.kind})"),
    ]
    join = " x " if study.combine == "product" else " zip "
    return (
        f"study {study.name}: {study.n_tasks} tasks = "
        + join.join(f"{n} {what}" for n, what in sizes)
        + f" ({study.combine})"
    )


def _check_numbers(args: argparse.Namespace) -> Optional[str]:
    if args.workers is not None and args.workers < 0:
        return "--workers must be >= 0"
    if args.chunk is not None and args.chunk < 1:
        return "--chunk must be >= 1"
    if args.object_store_mb < 80:
        return "--object-store-mb must be >= 80 (Ray's minimum is about 75 MB)"
    if args.resume and args.overwrite:
        return "--resume and --overwrite exclude each other"
    return None


def _run_plot(args: argparse.Namespace) -> int:
    from .plot import PlotError, plot_study

    if not args.file:
        return _err("plot needs the study output: loadopt study plot OUT.parquet --output DIR")
    try:
        paths = plot_study(args.file, args.output, limit=args.limit)
    except PlotError as exc:
        return _err(str(exc))
    for path in paths:
        print(path)
    return EXIT_OK


def _dry_run(study: "Study") -> int:
    """Every task checked as a worker checks it before solving (``solving.invalid_tasks``):
    exit 2 naming the first bad task and the count if any would fail as a row."""
    from .solving import invalid_tasks

    bad = invalid_tasks(study, study.base_dir)
    if bad:
        index, message = bad[0]
        return _err(
            f"{len(bad)} of {study.n_tasks} tasks are invalid; the first, task {index}: "
            f"{message[:400]}"
        )
    print(f"all {study.n_tasks} tasks are valid")
    return EXIT_OK


def _run_study(args: argparse.Namespace) -> int:
    from .errors import StudyError
    from .runner import RunSettings, run_study, summary_path
    from .spec import load_study
    from .summary import format_summary

    bad = _check_numbers(args)
    if bad:
        return _err(bad)
    try:
        study = load_study(args.study)
    except StudyError as exc:
        return _err(f"bad study file {args.study}: {exc}")
    print(describe(study), flush=True)
    if args.dry_run:
        return _dry_run(study)
    settings = RunSettings(
        address=args.address,
        workers=args.workers,
        chunk=args.chunk,
        object_store_mb=args.object_store_mb,
        progress=False if args.no_progress else None,
    )
    try:
        report = run_study(
            study, args.output, settings, resume=args.resume, overwrite=args.overwrite
        )
    except StudyError as exc:
        return _err(str(exc))
    except KeyboardInterrupt:
        print(
            f"\nloadopt study: interrupted; finished tasks are kept in {args.output}.parts: "
            f"rerun with --resume",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    except ConnectionError as exc:
        return _err(f"cannot reach the Ray cluster at --address {args.address}: {exc}")
    print(
        f"solved {report.n_solved} tasks ({report.n_resumed} resumed) in {report.wall_s:.1f} s "
        f"on {report.workers or 'no'} Ray workers: {report.rate:.1f} tasks/s"
    )
    print(format_summary(report.summary))
    print(f"wrote {args.output} and {summary_path(args.output)}")
    return EXIT_OK


def run(args: argparse.Namespace) -> int:
    """Entry of ``loadopt study`` (both forms). A missing optional package (pyarrow, matplotlib,
    ray: ``loadopt_ros/optional.py``) is one line naming it and the install command."""
    from .. import optional

    try:
        if args.study == "plot":
            optional.require("pyarrow")
            optional.require("matplotlib")
            return _run_plot(args)
        optional.require("pyarrow")
        return _run_study(args)
    except optional.MissingDependency as exc:
        return _err(str(exc))
