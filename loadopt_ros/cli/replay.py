"""``loadopt replay LOG...``: solve every logged request again and compare
(solve_log/replay.py). A tolerance or budget factor that is not a finite number >= 0 (> 0 for
the factor) is a bad flag: exit 2, before any log is read."""

import argparse
import math

from typing import Callable

from ..solve_log.replay import DEFAULT_BUDGET_FACTOR, DEFAULT_EQUIVALENT_TOL, DEFAULT_TOL, replay
from .common import Subparsers


def _number(positive: bool) -> Callable[[str], float]:
    """An argparse type: a finite float >= 0 (> 0 with ``positive``)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(value) or value < 0 or (positive and value == 0):
            raise argparse.ArgumentTypeError(
                f"{text!r}: must be a finite number {'> 0' if positive else '>= 0'}"
            )
        return value

    return parse


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "replay", help="solve every logged request again and compare (MCAP solve log)"
    )
    p.add_argument("logs", nargs="+", help="solve log .mcap files or folders of them")
    p.add_argument(
        "--tol",
        type=_number(False),
        default=DEFAULT_TOL,
        help="match tolerance: configuration (rad | m) and cost (relative); default 1e-9",
    )
    p.add_argument(
        "--budget-factor",
        type=_number(True),
        default=DEFAULT_BUDGET_FACTOR,
        help="time budget multiplier for solves that finished within their budget (default 10)",
    )
    p.add_argument(
        "--equivalent-tol",
        type=_number(False),
        default=DEFAULT_EQUIVALENT_TOL,
        help="relative cost tolerance of an 'equivalent answer' (another admissible "
        "configuration of the same cost); default 1e-7",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    return replay(args.logs, args.tol, args.budget_factor, equivalent_tol=args.equivalent_tol)
