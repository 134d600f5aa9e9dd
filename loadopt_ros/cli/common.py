"""What the CLI verbs share: exit codes, JSON cleaning, the result table."""

import math

EXIT_OK, EXIT_FAILED, EXIT_INPUT = 0, 1, 2


def _clean(v):
    """JSON-safe: NaN/inf -> None."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, list):
        return [_clean(x) for x in v]
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    return v


def format_result(res) -> str:
    """Human-readable table of a SolveResult. Utilisation ``util`` is a fraction (1.000 = at the
    effort limit), the one convention of the srv, the JSON and the table."""
    lines = [
        f"status:       {res.status.name} ({int(res.status)})",
        f"message:      {res.message}",
    ]
    if res.q is not None:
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
            u = res.utilization[i]  # a fraction (1 = at the limit), as in the srv and the JSON
            us = f"{u:8.3f}" if math.isfinite(u) else f"{'-':>8}"
            q0 = res.q_initial[i] if res.q_initial is not None else float("nan")
            lines.append(f"{name:<28} {res.q[i]:10.4f} {q0:10.4f} {res.tau[i]:11.4f} {us}")
        for k, alt in enumerate(res.alternatives, 1):
            qs = " ".join(f"{v:.4f}" for v in alt.q)
            lines.append(f"alternative {k}: cost {alt.cost:.6g}, q {qs}")
    return "\n".join(lines)
