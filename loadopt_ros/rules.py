"""The input rules every front end applies, each written once (task, task and path files, the
node's requests, goals and parameters, studies, the CLI call these; none copies them).

- Axes: the six task components ``AXES`` (x, y, z, rx, ry, rz), the order of ``fixed_axes``,
  ``axis_tolerance`` and the task error (``loadopt_ros/task.py``).
- Unit quaternion (x, y, z, w): accepted when |norm - 1| <= ``QUATERNION_TOLERANCE`` (then
  divided by its norm); each front end words its own refusal (its field names, its exception).
- Joint margin zeta1 (rad | m): a joint keeps the range [lower + zeta1, upper - zeta1], which must
  have a positive width: upper - lower > 2 zeta1. A zeta1 of exactly half a joint's range leaves
  it one position, no motion, and is refused like a larger one (the IK and the search need room
  between the two bounds).
- Arm angle limits (rad): [min, max] with -pi <= min < max <= pi (within ``ARM_ANGLE_SLACK``, then
  clipped to [-pi, pi]) and at least ``MIN_ARM_ANGLE_WIDTH`` wide.
- Time budget (s): a request's or goal's budget is finite and >= 0 (0 = the front end's default),
  at most a front end's maximum when it has one.
"""

import math
from typing import Callable, Optional, Tuple

import numpy as np

from .arrays import ArrayLike
from .exceptions import InvalidTask

AXES = ("x", "y", "z", "rx", "ry", "rz")
QUATERNION_TOLERANCE = 1e-3  # |norm - 1| accepted (then normalised)
MIN_ARM_ANGLE_WIDTH = 0.2  # rad: the narrowest arm_angle_limits band accepted
ARM_ANGLE_SLACK = 1e-9  # rad: bounds this far beyond +-pi are taken as +-pi
TEXT_LIMIT = 64  # characters of a text a message echoes


def cut_text(text: str, limit: int = TEXT_LIMIT) -> str:
    """Returns ``text`` for a message: cut to ``limit`` characters, saying how many were left
    out (any peer may send a long text; a refusal repeats a bounded part of it)."""
    if len(text) <= limit:
        return text
    return text[:limit] + f"…({len(text) - limit} more characters)"


def quaternion_norm(values: ArrayLike) -> float:
    """The Euclidean norm (-) of a quaternion x y z w, as every front end computes it."""
    return float(np.linalg.norm(np.asarray(values, dtype=float)))


def is_unit_norm(norm: float, tolerance: float = QUATERNION_TOLERANCE) -> bool:
    """True when a quaternion of this ``norm`` is accepted as a unit one: |norm - 1| <=
    ``tolerance`` (a zero quaternion is not)."""
    return abs(norm - 1.0) <= tolerance


def joints_without_range(lower: np.ndarray, upper: np.ndarray, zeta1: float) -> np.ndarray:
    """Indices of the joints that the margin ``zeta1`` (rad | m) leaves no motion: the range
    upper - lower is at most 2 zeta1, or the bounds the solver keeps, lower + zeta1 and
    upper - zeta1, meet once rounded (an infinite limit always leaves a range)."""
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    no_width = upper - zeta1 <= lower + zeta1
    return np.flatnonzero(no_width | (upper - lower <= 2 * zeta1))


def arm_angle_too_narrow(lim) -> str:
    """The refusal of an arm_angle_limits band narrower than MIN_ARM_ANGLE_WIDTH."""
    return (
        f"arm_angle_limits {list(lim)} is {lim[1] - lim[0]:.4g} rad wide: at least "
        f"{MIN_ARM_ANGLE_WIDTH} rad (a narrower band leaves almost no configuration admissible)"
    )


def arm_angle_range(
    lo: float, hi: float, what: str = "arm_angle_limits", shown: Callable = list
) -> Tuple[float, float]:
    """(min, max) rad of arm angle limits ``lo``, ``hi`` (finite numbers), clipped to [-pi, pi].

    Raises InvalidTask naming ``what`` (the values written by ``shown``) when not
    -pi <= min < max <= pi (within ``ARM_ANGLE_SLACK``) or narrower than MIN_ARM_ANGLE_WIDTH."""
    lo, hi = float(lo), float(hi)
    if not -math.pi - ARM_ANGLE_SLACK <= lo < hi <= math.pi + ARM_ANGLE_SLACK:
        raise InvalidTask(
            f"{what} {shown([lo, hi])} must be [min, max] rad with -pi <= min < max <= pi"
        )
    if hi - lo < MIN_ARM_ANGLE_WIDTH - ARM_ANGLE_SLACK:
        raise InvalidTask(arm_angle_too_narrow([lo, hi]))
    return max(lo, -math.pi), min(hi, math.pi)


def is_whole_circle(lo: float, hi: float) -> bool:
    """True when arm angle limits ``lo``, ``hi`` (rad) cover [-pi, pi]: no bound at all."""
    return lo <= -math.pi + 1e-12 and hi >= math.pi - 1e-12


def time_budget(
    budget: float,
    default: float,
    maximum: Optional[float] = None,
    default_name: str = "default",
) -> float:
    """The budget (s) to solve with: ``budget``, or ``default`` for 0.

    Raises InvalidTask when ``budget`` is not finite, negative or above ``maximum`` (s; None: no
    maximum); the message calls the default "the node's <default_name>"."""
    budget = float(budget)
    if maximum is None:
        if not math.isfinite(budget) or budget < 0:
            raise InvalidTask(
                f"time_budget is {budget}: must be >= 0 s (0 = the node's {default_name})"
            )
    elif not math.isfinite(budget) or budget < 0 or budget > maximum:
        raise InvalidTask(
            f"time_budget is {budget}: must be within [0, {maximum:g}] s (0 = the "
            f"node's {default_name})"
        )
    return budget or float(default)
