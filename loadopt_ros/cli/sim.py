"""``loadopt sim [SCENARIO ...]``: the robot in MuJoCo, measured against predicted (docs/sim.md).

For each scenario (default: all of ``loadopt_ros.sim.scenarios.SCENARIOS``) the service's answer
is solved, then run (a) (the start posture presses) and run (b) (the answer, reached by a timed
move, presses) in MuJoCo; the per-joint table goes to stdout. ``--json FILE`` writes every
figure, ``--plots DIR`` the pictures, ``--update-doc FILE`` replaces the part of FILE between
``<!-- sim-results:begin -->`` and ``<!-- sim-results:end -->`` with the Markdown tables.
Exit codes: 0 every difference MuJoCo - predicted is within 2 % of its joint's effort limit,
1 one is not (the table says which), 2 bad input.
"""

import re
import sys

from ..exceptions import LoadoptError
from .common import EXIT_FAILED, EXIT_INPUT, EXIT_OK

BEGIN = "<!-- sim-results:begin -->"
END = "<!-- sim-results:end -->"


def add_parser(sub):
    p = sub.add_parser(
        "sim", help="press in MuJoCo: start posture vs the service's answer, torques measured"
    )
    p.add_argument("scenarios", nargs="*", help="scenario names (default: all)")
    p.add_argument("--force", type=float, help="contact force target, N (default: the scenario's)")
    p.add_argument("--json", metavar="FILE", help="write every figure as JSON")
    p.add_argument("--plots", metavar="DIR", help="write the PNG plots into DIR")
    p.add_argument(
        "--update-doc",
        metavar="FILE",
        help=f"replace the text between {BEGIN} and {END} in FILE with the Markdown tables",
    )
    p.set_defaults(run=run)


def _names(args):
    from ..sim.scenarios import SCENARIOS

    names = args.scenarios or list(SCENARIOS)
    bad = [n for n in names if n not in SCENARIOS]
    if bad:
        raise LoadoptError(f"no sim scenario {bad[0]!r}; scenarios are {sorted(SCENARIOS)}")
    if args.force is not None and not (0 < args.force <= 1000):
        raise LoadoptError(f"--force must be in (0, 1000] N, got {args.force:g}")
    return names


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


def run(args) -> int:
    from ..sim import SimSettings, report
    from ..sim.scenarios import SCENARIOS

    try:
        names = _names(args)
    except LoadoptError as exc:
        print(f"loadopt sim: {exc}", file=sys.stderr)
        return EXIT_INPUT
    results = []
    for name in names:
        force = args.force if args.force is not None else SCENARIOS[name].force
        result = report.run_scenario(name, SimSettings(force_target=force))
        results.append(result)
        print(report.text(result), flush=True)
        print()
        if args.plots:
            for path in report.plot(result, args.plots):
                print(f"wrote {path}", file=sys.stderr)
    if args.json:
        report.write_json(results, args.json)
    if args.update_doc:
        body = "\n\n".join(report.markdown(r) for r in results)
        try:
            update_doc(args.update_doc, body)
        except (LoadoptError, OSError) as exc:
            print(f"loadopt sim: {exc}", file=sys.stderr)
            return EXIT_INPUT
    worst = max(r.worst_agreement() for r in results)
    return EXIT_OK if worst <= report.AGREEMENT_TARGET else EXIT_FAILED


__all__ = ["add_parser", "run", "update_doc", "BEGIN", "END"]
