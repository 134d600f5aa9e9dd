"""What the CLI verbs share: exit codes, JSON cleaning, the result table, a solving run."""

import argparse
import json
import math
import sys
from typing import Any, Callable, Dict, Protocol, TypeAlias, TypeVar

from ..exceptions import InvalidTask, LoadoptError, ModelError
from ..result import SolveResult

EXIT_OK, EXIT_FAILED, EXIT_INPUT = 0, 1, 2

# the sub-command parsers each verb's add_parser registers on (argparse names it privately)
Subparsers: TypeAlias = "argparse._SubParsersAction[argparse.ArgumentParser]"


class Printable(Protocol):
    """What a solving verb prints: a SolveResult or a PathResult."""

    @property
    def success(self) -> bool:
        """The status is a success."""
        ...

    def to_dict(self) -> Dict[str, Any]:
        """The result as plain JSON values."""
        ...


R = TypeVar("R", bound=Printable)


def _clean(v: Any) -> Any:
    """JSON-safe: NaN/inf -> None."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, list):
        return [_clean(x) for x in v]
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    return v


def solve_and_print(
    compute: Callable[[], R],
    table: Callable[[R], str],
    as_json: bool,
    bad_input: Callable[[Exception], str],
) -> int:
    """The run of a solving verb (``solve``, ``path``): ``compute()`` returns the result (a
    ``to_dict()`` and ``success``); a bad input it raises (InvalidTask, ModelError, LoadoptError)
    prints ``loadopt: <bad_input(exc)>`` on stderr and returns EXIT_INPUT. Else the result is
    printed as one JSON object (``as_json``; NaN/inf as null) or as ``table(result)``, and the exit
    code is EXIT_OK on success, EXIT_FAILED otherwise."""
    try:
        res = compute()
    except (InvalidTask, ModelError, LoadoptError) as exc:
        print(f"loadopt: {bad_input(exc)}", file=sys.stderr)
        return EXIT_INPUT
    if as_json:
        print(json.dumps(_clean(res.to_dict())))
    else:
        print(table(res))
    return EXIT_OK if res.success else EXIT_FAILED


def format_result(res: SolveResult) -> str:
    """Human-readable table of a SolveResult. Utilisation ``util`` is a fraction (1.000 = at the
    effort limit), the one convention of the srv, the JSON and the table."""
    lines = [
        f"status:       {res.status.name} ({int(res.status)})",
        f"message:      {res.message}",
    ]
    if res.q is not None:
        tau, util = res.tau, res.utilization
        assert tau is not None and util is not None  # set with q (search/driver.py)
        lines += [
            f"cost:         {res.cost:.6g}   (start {res.initial_cost:.6g}, worst "
            f"{res.worst_cost:.6g})",
            f"reduction:    {res.reduction:.2f} %",
            f"force scale:  {res.force_scale:.6g}",
            f"pose error:   {res.pose_error:.3g}",
            f"solve time:   {1e3 * res.solve_time:.1f} ms, {res.evaluations} evaluations",
            "",
            f"{'joint':<28} {'q':>10} {'q start':>10} {'tau':>11} {'util':>8}",
        ]
        for i, name in enumerate(res.joint_names):
            u = util[i]  # a fraction (1 = at the limit), as in the srv and the JSON
            us = f"{u:8.3f}" if math.isfinite(u) else f"{'-':>8}"
            q0 = res.q_initial[i] if res.q_initial is not None else float("nan")
            lines.append(f"{name:<28} {res.q[i]:10.4f} {q0:10.4f} {tau[i]:11.4f} {us}")

        for k, alt in enumerate(res.alternatives, 1):
            qs = " ".join(f"{v:.4f}" for v in alt.q)
            lines.append(f"alternative {k}: cost {alt.cost:.6g}, q {qs}")
    return "\n".join(lines)
