"""Solve status codes and the solve result.

The numeric codes are part of the ROS interface: ``ComputeBestConfiguration.srv`` repeats them as
``STATUS_*`` constants (see docs/architecture.md). Units: q in rad (revolute) or m (prismatic),
tau in N m or N, costs in the unit of the objective (``rms``: N m / N; ``max``: dimensionless
utilisation; ``force``: the negated force scale), times in s.
"""

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Dict, List, NamedTuple, Optional, Tuple

import numpy as np


class Status(IntEnum):
    SUCCESS = 0
    EFFORT_LIMIT_EXCEEDED = 1
    TIME_BUDGET_REACHED = 2
    CONFIGURATION_INDEPENDENT = 3
    UNREACHABLE = 10
    INVALID_INPUT = 11
    MODEL_ERROR = 12
    NO_ADMISSIBLE_CONFIGURATION = 14
    INTERNAL_ERROR = 20
    BUSY = 13  # the node's request queue is full (or the budget was spent waiting in it)

    @property
    def success(self) -> bool:
        return self in (
            Status.SUCCESS,
            Status.TIME_BUDGET_REACHED,
            Status.CONFIGURATION_INDEPENDENT,
        )


class Alternative(NamedTuple):
    """Another distinct admissible local optimum of a solve (``SolveResult.alternatives``):
    q (rad | m, model order of the free joints), its joint loads tau (N m | N) and its cost (the
    objective's unit, lower is better)."""

    q: np.ndarray
    tau: np.ndarray
    cost: float


def _arr(x):
    return None if x is None else [float(v) for v in np.asarray(x).ravel()]


@dataclass
class SolveResult:
    """What one solve found. Arrays are in the model order of the free joints."""

    status: Status
    message: str
    joint_names: List[str] = field(default_factory=list)
    q: Optional[np.ndarray] = None  # best configuration
    tau: Optional[np.ndarray] = None  # joint loads at q (N m | N)
    cost: float = float("nan")  # objective value at q (lower is better)
    initial_cost: float = float("nan")  # at the projected start
    worst_cost: float = float("nan")  # worst found on the same manifold
    reduction: float = 0.0  # percent, 100 * (initial - cost) / initial
    utilization: Optional[np.ndarray] = None  # |tau_i| / tau_max_i at q (a fraction, 1 = limit)
    force_scale: float = float("nan")  # s: largest push along w within all effort limits
    pose_error: float = float("nan")  # max |Psi e(q)| (m or rad)
    evaluations: int = 0
    solve_time: float = 0.0  # s (the srv's name; ``solve_time_s`` is the old name)
    q_initial: Optional[np.ndarray] = None  # the projected start
    q_worst: Optional[np.ndarray] = None
    self_motion: Optional[dict] = (
        None  # {"s": [...], "cost": [...], "q": [[...]]} along a traced curve
    )
    exceeds_limits: bool = False
    # collision report (m; NaN and empty names when no collision constraint is active): the
    # smallest signed distance at q and its pair (link, link | obstacle id), the same at the start
    min_distance: float = float("nan")
    closest_pair: Tuple[str, str] = ("", "")
    start_min_distance: float = float("nan")
    start_closest_pair: Tuple[str, str] = ("", "")
    # other distinct admissible local optima, best first (LoadTask.max_alternatives, default none)
    alternatives: List[Alternative] = field(default_factory=list)
    # the collision constraints were on: collision asked for and the model has <collision>
    # geometry (asked for on a model without geometry: false, and the message says so)
    collision_checked: bool = False
    # joints off the chain / SRDF group, held at these values (rad | m; RobotModel.held_joints)
    held_joints: Dict[str, float] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status.success

    @property
    def solve_time_s(self) -> float:
        """The old name of ``solve_time`` (s)."""
        return self.solve_time

    @solve_time_s.setter
    def solve_time_s(self, value: float) -> None:
        self.solve_time = value

    def to_dict(self) -> dict:
        """The CLI's ``--json`` object (plain lists and floats). ``status`` is the name,
        ``status_code`` the number (as in the srv); ``utilization`` is a fraction (1 = at the
        limit); ``solve_time`` in s (the srv's name) and the same as ``solve_time_s`` (the key
        of ``loadopt path --json``); ``q_initial`` is the projected start;
        ``alternatives`` a list of {q, tau, cost}, best first; ``collision_checked`` whether the
        collision constraints were on."""
        return {
            "status": self.status.name,
            "status_code": int(self.status),
            "success": self.success,
            "message": self.message,
            "joint_names": list(self.joint_names),
            "held_joints": {k: float(v) for k, v in self.held_joints.items()},
            "q": _arr(self.q),
            "q_initial": _arr(self.q_initial),
            "tau": _arr(self.tau),
            "cost": float(self.cost),
            "initial_cost": float(self.initial_cost),
            "worst_cost": float(self.worst_cost),
            "reduction": float(self.reduction),
            "utilization": _arr(self.utilization),
            "force_scale": float(self.force_scale),
            "pose_error": float(self.pose_error),
            "solve_time": float(self.solve_time),
            "solve_time_s": float(self.solve_time),  # the key `loadopt path --json` uses
            "evaluations": int(self.evaluations),
            "min_distance": float(self.min_distance),
            "closest_pair": list(self.closest_pair),
            "start_min_distance": float(self.start_min_distance),
            "start_closest_pair": list(self.start_closest_pair),
            "alternatives": [
                {"q": _arr(a.q), "tau": _arr(a.tau), "cost": float(a.cost)}
                for a in self.alternatives
            ],
            "collision_checked": bool(self.collision_checked),
        }
