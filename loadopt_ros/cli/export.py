"""``loadopt export LOG DIR``: write each logged solve as a task file (solve_log/replay.py)."""

import argparse

from ..solve_log.replay import export
from .common import Subparsers


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser("export", help="write each logged solve as a task file (MCAP solve log)")
    p.add_argument("log", help="solve log .mcap file or a folder of them")
    p.add_argument("dir", help="output folder (created)")
    p.add_argument(
        "--urdf-files",
        action="store_true",
        help="write each model's URDF once next to the task files and refer to it "
        "(default: inline in every task file)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    return export([args.log], args.dir, args.urdf_files)
