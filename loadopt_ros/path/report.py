"""The path result: per waypoint the configuration, loads, cost and utilisation; for the path its
cost, the worst waypoint and the largest joint step (and where).

Units: q in rad | m, tau in N m | N, costs in the objective's unit (``loadopt_ros.objectives``),
steps in rad | m, times in s. Waypoint indices in the result are 0-based; messages count from 1
("waypoint 17 of 40").

Status codes: the numbers of ``result.Status`` where the meaning is the same (0, 1, 2, 10, 11, 20)
plus ``CANCELLED`` (4: the cancel hook stopped the search, the best connected path found so far is
returned, possibly a prefix) and ``NO_CONNECTION`` (15: a gap between two consecutive waypoints
that no edge within ``max_joint_step`` bridges). ``UNREACHABLE`` and ``NO_CONNECTION`` are said
only after a waypoint's full search; when the budget cut it short, the status is
``TIME_BUDGET_REACHED`` with the connected prefix.
"""

from dataclasses import dataclass, field
from enum import IntEnum
from typing import TYPE_CHECKING, Any, Dict, List, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np

from .. import joints
from ..arrays import ArrayLike, Matrix, Vector

if TYPE_CHECKING:
    from ..task import LoadTask


class PathStatus(IntEnum):
    SUCCESS = 0
    EFFORT_LIMIT_EXCEEDED = 1
    TIME_BUDGET_REACHED = 2
    CANCELLED = 4
    UNREACHABLE = 10
    INVALID_INPUT = 11
    NO_CONNECTION = 15  # 14 is result.Status.NO_ADMISSIBLE_CONFIGURATION
    INTERNAL_ERROR = 20

    @property
    def success(self) -> bool:
        return self in (PathStatus.SUCCESS, PathStatus.TIME_BUDGET_REACHED)


class Progress(NamedTuple):
    """What the progress callback receives (the CLI bar; the action's feedback)."""

    waypoints_done: int  # candidates: waypoints with DP values so far; refine: waypoints refined
    n_waypoints: int
    best_cost: float  # candidates: best connected path to the last done waypoint; refine, done:
    # the whole path's objective so far
    elapsed_s: float
    stage: str  # "candidates" | "refine" | "done"


class Step(NamedTuple):
    """The largest joint step of a path: its size, the joint, and the waypoint pair (i, i + 1)."""

    size: float  # rad | m
    joint: int  # index of the free joint
    at: int  # the step goes from waypoint ``at`` to ``at + 1``


def largest_step(Q: Matrix, continuous: ArrayLike) -> Optional[Step]:
    """Returns the ``Step`` of the largest |q_{i+1} - q_i| over joints and consecutive pairs of the
    rows of Q: real differences, only the ``continuous`` joints' (mask) wrapped to [-pi, pi]
    (``loadopt_ros.joints.steps``); None for fewer than two rows."""
    if len(Q) < 2:
        return None
    D = np.abs(step_matrix(Q[1:], Q[:-1], continuous))
    at, joint = np.unravel_index(int(np.argmax(D)), D.shape)
    return Step(float(D[at, joint]), int(joint), int(at))


def step_matrix(A: ArrayLike, B: ArrayLike, continuous: ArrayLike) -> Matrix:
    """Returns A - B (rad | m) with only the ``continuous`` joints' (mask) differences wrapped to
    [-pi, pi] (any leading shape): ``loadopt_ros.joints.steps``. Pass ``TaskManifold.continuous``
    (or ``RobotModel.continuous``), never ``periodic``: a multi-turn joint's step is its real
    one."""
    return joints.steps(A, B, continuous)


@dataclass
class PathResult:
    """What one path solve found. Rows of ``q``/``tau``/``utilization`` are waypoints, columns the
    model's free joints."""

    status: PathStatus
    message: str
    joint_names: List[str] = field(default_factory=list)
    n_waypoints: int = 0
    q: Optional[Matrix] = None  # (k x n) joint path, k = waypoints covered
    tau: Optional[Matrix] = None  # (k x n) loads (N m | N)
    costs: Optional[Matrix] = None  # (k,) each waypoint's objective value
    utilization: Optional[Matrix] = None  # (k x n) |tau| / tau_max (nan: no limit)
    path_cost: float = float("nan")  # sum or max of ``costs`` (``path_objective``)
    path_objective: str = "sum"
    worst_waypoint: int = -1
    worst_cost: float = float("nan")
    step: Optional[Step] = None  # the largest joint step
    max_joint_step: Optional[Matrix] = None  # the limit used (rad | m per joint)
    complete: bool = False  # q covers every waypoint
    exceeds_limits: bool = False
    candidates: List[int] = field(default_factory=list)  # candidates per waypoint
    follower_cost: float = float("nan")  # path objective of the IK follower from the start
    dp_cost: float = float("nan")  # path objective of the DP path before the refinement
    solve_time_s: float = 0.0
    # joints off the chain / SRDF group, held at these values (rad | m; RobotModel.held_joints)
    held_joints: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """Returns whether the status is a success (``PathStatus.success``)."""
        return self.status.success

    def to_dict(self) -> Dict[str, Any]:
        """Returns the CLI's ``--json`` object (plain lists and floats; NaN stays NaN here)."""
        rows = [] if self.q is None else range(len(self.q))
        return {
            "status": self.status.name,
            "success": self.success,
            "message": self.message,
            "joint_names": list(self.joint_names),
            "held_joints": {k: float(v) for k, v in self.held_joints.items()},
            "n_waypoints": self.n_waypoints,
            "complete": self.complete,
            "path_objective": self.path_objective,
            "path_cost": float(self.path_cost),
            "dp_cost": float(self.dp_cost),
            "follower_cost": float(self.follower_cost),
            "worst_waypoint": self.worst_waypoint,
            "worst_cost": float(self.worst_cost),
            "largest_step": None if self.step is None else self.step._asdict(),
            "max_joint_step": _floats(self.max_joint_step),
            "joint_path": [_floats(_row(self.q, i)) for i in rows],
            "waypoints": [self._waypoint(i) for i in rows],
            "candidates": list(self.candidates),
            "exceeds_limits": self.exceeds_limits,
            "solve_time_s": float(self.solve_time_s),
        }

    def _waypoint(self, i: int) -> Dict[str, Any]:
        return {
            "index": i,
            "q": _floats(_row(self.q, i)),
            "tau": _floats(_row(self.tau, i)),
            "cost": float(_row(self.costs, i)),
            "utilization": _floats(_row(self.utilization, i)),
        }


def _row(rows: Optional[Matrix], i: int) -> Any:
    """rows[i] of a field that a result with waypoints has."""
    assert rows is not None
    return rows[i]


def _floats(x: Optional[ArrayLike]) -> Optional[List[float]]:
    return None if x is None else [float(v) for v in np.asarray(x).ravel()]


def path_objective(costs: Union[Sequence[float], Vector], kind: str) -> float:
    """Returns the ``sum`` or ``max`` of the waypoints' costs (nan for none)."""
    if len(costs) == 0:
        return float("nan")
    return float(np.sum(costs) if kind == "sum" else np.max(costs))


def unreachable_message(i: int, n: int, task: "LoadTask") -> str:
    fl = lambda a: [round(float(x), 6) for x in a]  # noqa: E731
    return (
        f"waypoint {i + 1} of {n} is unreachable: no admissible configuration holds its pose "
        f"(position {fl(task.position)}, orientation {fl(task.orientation)}, fixed_axes "
        f"{[int(x) for x in task.fixed_axes]}) within the joint limits minus zeta1 = {task.zeta1}"
    )


def cut_short(i: int, n: int, what: str) -> Tuple[PathStatus, str]:
    """(TIME_BUDGET_REACHED, message) for waypoint i (0-based) of n whose search the budget cut."""
    return PathStatus.TIME_BUDGET_REACHED, (
        f"time budget spent at waypoint {i + 1} of {n} before its search finished ({what}): "
        "the path is the best connected prefix (a complete path needs a larger time_budget)"
    )
