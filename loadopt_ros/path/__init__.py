"""Along a path: one consistent least-load joint path for a sequence of tool poses.

``solve_path(model, PathTask) -> PathResult`` (solver.py; method and hooks there). Modules:
``spec`` (PathTask, path_task, Waypoint, default_max_step, line_waypoints), ``settings``
(PathSettings), ``candidates`` (per-waypoint candidates over every self-motion branch),
``graph`` (the layered graph and its dynamic programme), ``follower`` (the IK follower
baseline), ``refine`` (the continuous refinement), ``report`` (PathResult, PathStatus,
Progress), ``pathfile`` (path files), ``timing`` (``time_path``: the solved path timed by toppra
under velocity, acceleration and effort limits), ``timed`` (TimedPath, what limited the
timing), ``dynamics`` (RNEA + J^T w along it).
"""

from .graph import LayeredGraph
from .report import PathResult, PathStatus, Progress, Step
from .settings import DEFAULT_PATH, PathSettings
from .solver import solve_path
from .spec import PathTask, Waypoint, default_max_step, line_waypoints, path_task

__all__ = [
    "solve_path",
    "PathTask",
    "path_task",
    "Waypoint",
    "PathResult",
    "PathStatus",
    "Progress",
    "Step",
    "PathSettings",
    "DEFAULT_PATH",
    "LayeredGraph",
    "default_max_step",
    "line_waypoints",
]
