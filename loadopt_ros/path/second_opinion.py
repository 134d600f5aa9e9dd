"""The second opinion on a path found with basin points (basins.py): the graph ranks basins by
their candidates' costs, the refinement can change the order, so when the DP path without the
basin points (and their projections onto later waypoints) lies in other basins, that path is
refined too and the cheaper of the two refined paths is kept (docs/path.md "Basin points")."""

from typing import Callable, List, Optional, Protocol, Tuple

import numpy as np

from ..arrays import Mask, Matrix, Vector
from ..search.problem import Problem
from .graph import LayeredGraph
from .refine import refine_path
from .report import path_objective, step_matrix
from .settings import PathSettings
from .spec import PathTask


class Search(Protocol):
    """What of a path solve's shared state (solver._PathSearch) the second opinion reads."""

    pt: PathTask
    cfg: PathSettings
    step: Vector
    probs: List[Problem]
    costs: List[Vector]
    basin: List[Mask]  # per waypoint: which candidates are basin points or their projections

    @property
    def layers(self) -> LayeredGraph: ...


def _other_basin_path(sr: Search) -> Optional[Tuple[Matrix, Vector]]:
    """The DP path over the candidates without the basin points (basins.py) and their
    projections onto later waypoints, or None when it
    is in the DP path's basins: every joint within ``2 max_joint_step`` of the DP path's at
    every waypoint (then the refinement ends alike), or when there is none."""
    lay = sr.layers
    main = lay.path()
    if not any(sr.basin[i][j] for i, j in enumerate(main)):
        return None  # the DP path has none of them: it is the path without them
    start = sr.pt.q_start if sr.pt.connect_start else None
    g = LayeredGraph(sr.step, lay.continuous, sr.pt.path_objective, start, lay.multi_turn)
    for i in range(lay.n_waypoints):
        C = np.where(sr.basin[i], np.inf, sr.costs[i])
        if not np.isfinite(C).any() or g.add(lay.candidates(i), C) is not None:
            return None
    idx = g.path()
    Q = np.array([lay.candidates(i)[j] for i, j in enumerate(idx)])
    C = np.array([sr.costs[i][j] for i, j in enumerate(idx)])
    Q0 = np.array([lay.candidates(i)[j] for i, j in enumerate(main)])
    far = np.abs(step_matrix(Q, Q0, lay.continuous)) > 2 * sr.step
    return (Q, C) if far.any() else None


def second_opinion(
    sr: Search, Q: Matrix, C: Vector, start: Optional[Vector], halt: Callable[[], bool]
) -> Tuple[Matrix, Vector]:
    """(Q, C): the refined DP path, or the refined DP path without the basin points when that
    one lies in other basins and ends cheaper (the graph ranks basins by their candidates, the
    refinement can change the order; docs/path.md "Basin points")."""
    if sr.cfg.basin_points <= 0 or halt():
        return Q, C
    other = _other_basin_path(sr)
    if other is None:
        return Q, C
    Q2, C2 = other
    refine_path(sr.probs, Q2, C2, sr.step, sr.cfg, halt, start, None)
    kind = sr.pt.path_objective
    if path_objective(C2, kind) < path_objective(C, kind) - 1e-12:
        return Q2, C2
    return Q, C
