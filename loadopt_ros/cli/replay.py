"""``loadopt replay LOG...``: solve every logged request again and compare
(solve_log/replay.py)."""

from ..solve_log.replay import DEFAULT_BUDGET_FACTOR, DEFAULT_EQUIVALENT_TOL, DEFAULT_TOL, replay


def add_parser(sub):
    p = sub.add_parser(
        "replay", help="solve every logged request again and compare (MCAP solve log)"
    )
    p.add_argument("logs", nargs="+", help="solve log .mcap files or folders of them")
    p.add_argument(
        "--tol",
        type=float,
        default=DEFAULT_TOL,
        help="match tolerance: configuration (rad | m) and cost (relative); default 1e-9",
    )
    p.add_argument(
        "--budget-factor",
        type=float,
        default=DEFAULT_BUDGET_FACTOR,
        help="time budget multiplier for solves that finished within their budget (default 10)",
    )
    p.add_argument(
        "--equivalent-tol",
        type=float,
        default=DEFAULT_EQUIVALENT_TOL,
        help="relative cost tolerance of an 'equivalent answer' (another admissible "
        "configuration of the same cost); default 1e-7",
    )
    p.set_defaults(run=run)


def run(args) -> int:
    return replay(args.logs, args.tol, args.budget_factor, equivalent_tol=args.equivalent_tol)
