"""``loadopt srdf URDF [--output FILE]``: the SRDF of the automatic collision-pair rule.

Writes, in MoveIt's format, every link pair ``loadopt_ros.collision.pair_rule`` does not check
for this URDF at the given collision margin, with MoveIt's reason words (Adjacent, Default,
Always; Margin is ours; Never only with ``--never``) and each sampled pair's distance range as a
comment, so that a user can review it, edit it and pass it back (node parameter
``robot_description_semantic``, task-file key ``robot.srdf``). Without ``--output`` the SRDF goes
to stdout; the summary (pairs per reason, pairs kept, the time the geometry and the sample took)
always goes to stderr.

Bounded before any work as the node is (``urdf_bounds``: a file of at most 4 MiB, read only after
its size is known; at most 64 joints, 1024 visuals and 1024 collisions; at most
``max_collision_pairs`` = 20,000 pairs to sample), and in time: ``--time-budget`` (s, default
``DEFAULT_BUDGET``) bounds the sample, refused at once when the rate measured over its first
configurations says it cannot finish in time; a sample that runs longer than ``PROGRESS_S``
prints a progress line on stderr every ``PROGRESS_S``. Exit code 2 for every bad file or flag.
"""

import math
import os
import sys
import time
from collections import Counter
from typing import Optional, Tuple

from ..exceptions import LoadoptError
from .common import EXIT_INPUT, EXIT_OK

MAX_SAMPLES = 100_000  # the sample costs ~1 ms per configuration on a 25-link robot
DEFAULT_BUDGET = 600.0  # s: --time-budget
MAX_BUDGET = 86_400.0  # s
PROGRESS_S = 5.0  # s between two progress lines
ESTIMATE_AFTER = 20  # configurations measured before the time the sample needs is estimated


def add_parser(sub):
    from ..collision.pair_rule import DEFAULT_MARGIN, SAMPLE_SEED, SAMPLES

    p = sub.add_parser(
        "srdf", help="write the SRDF of the automatic collision-pair rule for a URDF"
    )
    p.add_argument("urdf", help="URDF file, or the name of a shipped model")
    p.add_argument("--output", "-o", help="SRDF file to write (default: stdout)")
    p.add_argument(
        "--margin",
        type=float,
        default=DEFAULT_MARGIN,
        help=f"collision margin the Margin rule uses, m, 0..1 (default {DEFAULT_MARGIN:g}, the "
        "default collision_margin)",
    )
    p.add_argument(
        "--samples",
        type=int,
        default=SAMPLES,
        help=f"configurations sampled, 1..{MAX_SAMPLES} (default {SAMPLES})",
    )
    p.add_argument(
        "--seed", type=int, default=SAMPLE_SEED, help=f"sample seed (default {SAMPLE_SEED})"
    )
    p.add_argument(
        "--time-budget",
        type=float,
        default=DEFAULT_BUDGET,
        help=f"most time the sample may take, s, 0..{MAX_BUDGET:g} (default {DEFAULT_BUDGET:g}; "
        "refused at once when the measured rate says it cannot finish in time)",
    )
    p.add_argument(
        "--never",
        action="store_true",
        help="also disable pairs never closer than the margin in the sample (MoveIt's Never; a "
        "speed-up that drops real constraints, off in the automatic rule)",
    )
    p.add_argument(
        "--package-dir",
        action="append",
        default=[],
        metavar="DIR",
        help="folder holding the packages package:// meshes name (repeatable; the URDF's "
        "ancestor folders and the ament index are searched anyway)",
    )
    p.set_defaults(run=run)


def _check(args) -> str:
    """The problem with the arguments, "" if none."""
    if not (math.isfinite(args.margin) and 0.0 <= args.margin <= 1.0):
        return f"--margin {args.margin}: must be within 0..1 m"
    if not 1 <= args.samples <= MAX_SAMPLES:
        return f"--samples {args.samples}: must be within 1..{MAX_SAMPLES}"
    if args.seed < 0:
        return f"--seed {args.seed}: must be >= 0"
    if not (math.isfinite(args.time_budget) and 0.0 < args.time_budget <= MAX_BUDGET):
        return f"--time-budget {args.time_budget}: must be within 0..{MAX_BUDGET:g} s"
    return ""


class SampleProgress:
    """The sample's progress callback (``pair_rule.pair_distances``): a line on stderr every
    ``PROGRESS_S`` s; ModelError when the budget ``budget`` (s, counted from this object's
    creation: the geometry's loading counts) is spent, or at once when the rate over
    ``ESTIMATE_AFTER`` configurations after the first progress call (the sample's own set-up
    left out) says the sample needs more."""

    def __init__(self, budget: float, out=None) -> None:
        self.budget, self.out = budget, out or sys.stderr
        self.t0 = self.last = time.perf_counter()
        self.first: Optional[Tuple[int, float]] = None  # (configurations, time) at the first call
        self.lines = 0

    def __call__(self, done: int, total: int) -> None:
        now = time.perf_counter()
        spent = now - self.t0
        if self.first is None:
            self.first = (done, now)
        k0, t_first = self.first
        need = spent
        if done > k0:
            need += (now - t_first) / (done - k0) * (total - done)
        if spent > self.budget or (done - k0 >= ESTIMATE_AFTER and need > self.budget):
            raise LoadoptError(
                f"the sample of {total} configurations needs about {need:.0f} s ({done} took "
                f"{spent:.2f} s): more than --time-budget {self.budget:g} s; lower --samples or "
                "raise --time-budget"
            )
        if now - self.last >= PROGRESS_S:
            self.last = now
            self.lines += 1
            print(
                f"loadopt srdf: {done} of {total} configurations sampled, {spent:.0f} s, about "
                f"{need - spent:.0f} s left",
                file=self.out,
                flush=True,
            )


def _urdf_path(name: str) -> str:
    """A URDF file, or a shipped model's URDF; LoadoptError when neither."""
    if os.path.exists(name):  # a file of any kind: urdf_bounds says what is wrong with it
        return name
    from .. import robots

    if name in robots.model_names():
        return str(robots.model_info(name).urdf_path)
    raise LoadoptError(
        f"{name!r} is neither a URDF file nor a shipped model ({robots.model_names()})"
    )


def run(args) -> int:
    from ..collision.auto_srdf import auto_srdf

    problem = _check(args)
    if problem:
        print(f"loadopt: {problem}", file=sys.stderr)
        return EXIT_INPUT
    t0 = time.perf_counter()
    reduced: dict = {}
    try:
        path = _urdf_path(args.urdf)
        text, reasons, checked = auto_srdf(
            path,
            args.margin,
            args.samples,
            args.seed,
            args.never,
            args.package_dir,
            progress=SampleProgress(args.time_budget),
            reduced_out=reduced,
        )
    except (LoadoptError, OSError, UnicodeDecodeError) as exc:
        print(f"loadopt: {args.urdf}: {exc}", file=sys.stderr)
        return EXIT_INPUT
    if args.output:
        try:
            with open(args.output, "w", encoding="utf-8") as f:
                f.write(text)
        except OSError as exc:
            print(f"loadopt: cannot write {args.output}: {exc}", file=sys.stderr)
            return EXIT_INPUT
    else:
        sys.stdout.write(text)
    counts = ", ".join(f"{r} {n}" for r, n in sorted(Counter(reasons.values()).items()))
    where = args.output or "stdout"
    print(
        f"loadopt srdf: {where}: {len(reasons)} link pairs disabled ({counts or 'none'}), "
        f"{checked} checked, at collision_margin {args.margin:g} m over {args.samples} "
        f"configurations (seed {args.seed}), {time.perf_counter() - t0:.2f} s",
        file=sys.stderr,
    )
    for (a, b), (m, text) in sorted(reduced.items()):
        print(
            f"loadopt srdf: {a} / {b} checked at margin {1000 * m:g} mm, not "
            f"{1000 * args.margin:g} mm: close in >= 95 % of the sample but it can "
            f"interpenetrate ({text})",
            file=sys.stderr,
        )
    return EXIT_OK
