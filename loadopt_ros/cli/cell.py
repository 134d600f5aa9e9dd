"""``loadopt cell FILE [--max-bytes N]``: check a cell file (``cell_obstacles_file``) and name
what is wrong with it.

The node refuses a bad cell file with one text whatever the reason (a DDS peer may name any
path, ``collision.cellfile``); on the node's host the operator runs this verb for the reason.
"""

import argparse
import sys

from ..exceptions import InvalidTask
from .common import EXIT_INPUT, EXIT_OK, Subparsers

DEFAULT_MAX_BYTES = 4 * 2**20  # the node's max_urdf_bytes default, which bounds cell files
MAX_MAX_BYTES = 2**30  # the largest --max-bytes (the node's max_urdf_bytes allows as much)


def byte_count(text: str) -> int:
    """``--max-bytes``: a whole number of bytes, written as an integer or as 1e6; 1 to
    ``MAX_MAX_BYTES`` (argparse's error, exit 2, otherwise)."""
    import math

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of bytes") from None
    if not (math.isfinite(value) and value == int(value) and 1 <= value <= MAX_MAX_BYTES):
        raise argparse.ArgumentTypeError(
            f"{text!r}: must be a whole number of bytes within 1..{MAX_MAX_BYTES}"
        )
    return int(value)


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser("cell", help="check a cell file and print its obstacles or the reason")
    p.add_argument("file", help="cell file (YAML or JSON with the key 'obstacles')")
    p.add_argument(
        "--max-bytes",
        type=byte_count,
        default=DEFAULT_MAX_BYTES,
        help=f"largest file accepted, bytes (the node's max_urdf_bytes; {DEFAULT_MAX_BYTES})",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..collision.cellfile import read_cell_file

    try:
        obstacles = read_cell_file(args.file, args.max_bytes, detail=True)
    except InvalidTask as exc:
        print(f"invalid cell file: {exc}", file=sys.stderr)
        return EXIT_INPUT
    for ob in obstacles:
        frame = ob.frame or "(base frame)"
        print(f"{ob.id}: {ob.shape} {list(ob.dimensions)} in {frame}")
    print(f"{len(obstacles)} obstacles")
    return EXIT_OK
