"""The smallest signed distance along a joint path (collision checking on): for the path
action's result and the path log.

Every waypoint's task of a ``PathTask`` shares the geometry (self-collision, the obstacles, the
margin), so the distance constraints of the first waypoint's manifold hold for all of them; the
distances come from ``constraints.pair_distances.clearance`` (coal's exact signed distances,
conventions in ``loadopt_ros.collision``), evaluated at each configuration of the path.
"""

from typing import TYPE_CHECKING, NamedTuple, Optional

import numpy as np

from ..arrays import Matrix
from ..constraints.pair_distances import clearance
from ..manifold import TaskManifold
from .spec import PathTask

if TYPE_CHECKING:
    from ..model import RobotModel


class PathClearance(NamedTuple):
    """The smallest signed distance (m, < 0: penetration) over a path, its pair and waypoint."""

    distance: float
    name_a: str  # link
    name_b: str  # link, or the obstacle id
    waypoint: int  # 0-based


def path_clearance(
    model: "RobotModel", path_task: PathTask, Q: Optional[Matrix]
) -> Optional[PathClearance]:
    """Returns the ``PathClearance``: the smallest signed distance (m) over the rows of ``Q`` (k x
    n, the first k waypoints) and where; None when the task checks no distance pair (collision off,
    or a model without collision geometry) or ``Q`` is empty."""
    if Q is None or len(Q) == 0:
        return None
    constraints = TaskManifold(model, path_task.tasks[0]).constraints
    best = None
    for i, q in enumerate(np.asarray(Q, dtype=float)):
        cl = clearance(constraints, q)
        if cl is None:
            return None
        if best is None or cl.distance < best.distance:
            best = PathClearance(float(cl.distance), cl.name_a, cl.name_b, i)
    return best
