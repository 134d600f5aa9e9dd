"""``loadopt sim [SCENARIO ...]``: the robot in MuJoCo, measured against predicted (docs/sim.md).

For each scenario (default: all of ``loadopt_ros.sim.scenarios.SCENARIOS``) the service's answer
is solved, then run (a) (the start posture presses) and run (b) (the answer, reached by a timed
move, presses) in MuJoCo; with ``--follow`` also run (c) (``sim.follow_run``: the follow
mode's session in lockstep with MuJoCo while the force ramps and turns); the per-joint table
goes to stdout. ``--json FILE`` writes every
figure, ``--plots DIR`` the pictures, ``--update-doc FILE`` replaces the part of FILE between
``<!-- sim-results:begin -->`` and ``<!-- sim-results:end -->`` with the Markdown tables.
Exit codes: 0 every difference MuJoCo - predicted is within 2 % of its joint's effort limit,
1 one is not (the table says which), 2 bad input.
"""

import argparse
import os
import re
import sys
from typing import TYPE_CHECKING, Any, Dict, List

from ..exceptions import LoadoptError
from .common import EXIT_FAILED, EXIT_INPUT, EXIT_OK, Subparsers

if TYPE_CHECKING:
    from ..sim import SimSettings
    from ..sim.follow_run import FollowRun

PathFigures = Dict[str, Any]  # one executed path's figures (sim/report.py run_path_file)

BEGIN = "<!-- sim-results:begin -->"
END = "<!-- sim-results:end -->"


def add_parser(sub: Subparsers) -> None:
    p = sub.add_parser(
        "sim", help="press in MuJoCo: start posture vs the service's answer, torques measured"
    )
    p.add_argument("scenarios", nargs="*", help="scenario names (default: all)")
    p.add_argument("--force", type=float, help="contact force target, N (default: the scenario's)")
    p.add_argument(
        "--path",
        metavar="PATHFILE",
        action="append",
        default=[],
        help="also solve, time and execute this path file in MuJoCo while pressing along it "
        "(repeatable; docs/sim.md 'Paths')",
    )
    p.add_argument(
        "--servo-bandwidth",
        type=float,
        metavar="HZ",
        help="the joint servos' bandwidth, Hz (default: SimSettings' 15 Hz; docs/sim.md 'Measured "
        "against predicted')",
    )
    p.add_argument(
        "--sampling",
        choices=("cubic", "quintic"),
        help="how --path points are sampled: cubic Hermite from positions and velocities (the "
        "default, a JointTrajectoryController without accelerations) or quintic with the "
        "timing's accelerations",
    )
    p.add_argument(
        "--follow",
        action="store_true",
        help="also run (c) per scenario: the follow mode's session in lockstep with MuJoCo "
        "while the force ramps and turns (docs/sim.md 'Run (c)')",
    )
    p.add_argument("--json", metavar="FILE", help="write every figure as JSON")
    p.add_argument("--plots", metavar="DIR", help="write the PNG plots into DIR")
    p.add_argument(
        "--update-doc",
        metavar="FILE",
        help=f"replace the text between {BEGIN} and {END} in FILE with the Markdown tables",
    )
    p.set_defaults(run=run)


def _names(args: argparse.Namespace) -> List[str]:
    from ..sim.scenarios import SCENARIOS

    names = args.scenarios or ([] if args.path else list(SCENARIOS))
    bad = [n for n in names if n not in SCENARIOS]
    if bad:
        raise LoadoptError(f"no sim scenario {bad[0]!r}; scenarios are {sorted(SCENARIOS)}")
    if args.force is not None and not (0 < args.force <= 1000):
        raise LoadoptError(f"--force must be in (0, 1000] N, got {args.force:g}")
    bw = args.servo_bandwidth
    if bw is not None and not (0 < bw <= 200):
        raise LoadoptError(f"--servo-bandwidth must be in (0, 200] Hz, got {bw:g}")
    return names


def _settings(args: argparse.Namespace, **kw: Any) -> "SimSettings":
    from ..sim import SimSettings

    if args.servo_bandwidth is not None:
        kw["servo_bandwidth"] = args.servo_bandwidth
    if args.sampling is not None:
        kw["sampling"] = args.sampling
    return SimSettings(**kw)


def update_doc(path: str, body: str) -> None:
    """Replaces the text between the markers of ``path`` with ``body``."""
    with open(path, encoding="utf-8") as f:
        text = f.read()
    pattern = re.compile(re.escape(BEGIN) + r".*?" + re.escape(END), re.S)
    if not pattern.search(text):
        raise LoadoptError(f"{path} has no {BEGIN} ... {END} section")
    text = pattern.sub(lambda _m: f"{BEGIN}\n{body}\n{END}", text)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)


def run(args: argparse.Namespace) -> int:
    from ..sim import report
    from ..sim.scenarios import SCENARIOS

    try:
        names = _names(args)
    except LoadoptError as exc:
        print(f"loadopt sim: {exc}", file=sys.stderr)
        return EXIT_INPUT
    results = []
    for name in names:
        force = args.force if args.force is not None else SCENARIOS[name].force
        result = report.run_scenario(name, _settings(args, force_target=force))
        results.append(result)
        print(report.text(result), flush=True)
        print()
        if args.plots:
            for path in report.plot(result, args.plots):
                print(f"wrote {path}", file=sys.stderr)
    follows: List["FollowRun"] = []
    if args.follow:
        from ..sim import follow_run

        for name in names:
            follows.append(follow_run.run_follow(name))
            print(follow_run.markdown(follows[-1]), flush=True)
    paths: List[PathFigures] = []
    for path_file in args.path:
        run_, text, figs = report.run_path_file(path_file, _settings(args))
        paths.append(figs)
        print(f"{path_file}: {text}", flush=True)
        if args.plots:
            name = os.path.splitext(os.path.basename(path_file))[0]
            print(f"wrote {report.plot_path(run_, name, args.plots)}", file=sys.stderr)
    if args.json:
        report.write_json(results, args.json, paths, follows)
    if args.update_doc:
        body = "\n\n".join(
            [report.markdown(r) for r in results] + _follow_lines(follows) + _path_lines(paths)
        )
        try:
            update_doc(args.update_doc, body)
        except (LoadoptError, OSError) as exc:
            print(f"loadopt sim: {exc}", file=sys.stderr)
            return EXIT_INPUT
    worst = max([r.worst_agreement() for r in results] + _follow_worst(follows), default=0.0)
    return EXIT_OK if worst <= report.AGREEMENT_TARGET else EXIT_FAILED


def _follow_lines(follows: List["FollowRun"]) -> List[str]:
    from ..sim import follow_run

    if not follows:
        return []
    return ["**Run (c)** (`--follow`):"] + [follow_run.markdown(r) for r in follows]


def _follow_worst(follows: List["FollowRun"]) -> List[float]:
    from ..sim import follow_run

    return [follow_run.worst_agreement(r) for r in follows]


def _path_lines(paths: List[PathFigures]) -> List[str]:
    if not paths:
        return []
    rows = [
        "**Paths executed** (`--path`):",
        "",
        "| path file | duration (approach) | peak util. measured / predicted | largest "
        "\\|MuJoCo - predicted\\| / limit (median over time) | the same farther than 50 ms from "
        "the load steps (steps) | tracking error | TCP off the path | force error max / rms |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for f in paths:
        rows.append(
            f"| `{f['path_file']}` | {f['duration']:.2f} s ({f['approach_duration']:.2f} s) "
            f"| {100 * f['peak_utilization_measured']:.1f} % / "
            f"{100 * f['peak_utilization_predicted']:.1f} % "
            f"| {100 * f['max_torque_difference_share']:.2f} % "
            f"({100 * f['median_torque_difference_share']:.2f} %) "
            f"| {100 * f['max_torque_difference_off_steps_share']:.2f} % ({f['load_steps']}) "
            f"| {f['max_tracking_error']:.2e} rad | {1000 * f['max_path_error']:.2f} mm "
            f"| {f['max_force_error']:.2f} / {f['rms_force_error']:.2f} N |"
        )
    return ["\n".join(rows)]


__all__ = ["add_parser", "run", "update_doc", "BEGIN", "END"]
