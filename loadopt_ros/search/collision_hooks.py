"""What the search and its report ask of the collision constraints (search/driver.py): whether
one is active, the IK results a trace may start from, the trace step, the distance report of a
result and the status-14 answer with its remedy.

The adapter between ``loadopt_ros.collision`` (geometry, distances) and the search: it sits in
the search layer, above the constraints and the manifold it reads. Conventions: see the
``loadopt_ros.collision`` package docstring.
"""

import time
from dataclasses import replace
from typing import TYPE_CHECKING, List, Optional, Sequence

from ..arrays import Matrix, Vector
from ..collision.distances import SLACK, Clearance
from ..collision.pair_rule import SAMPLES
from ..constraints import Point
from ..constraints.pair_distances import PairDistances, clearance
from ..manifold import TaskManifold
from ..result import SolveResult, Status

if TYPE_CHECKING:
    from ..constraints import Constraint
    from ..manifold import Projection
    from ..model import RobotModel
    from ..task import LoadTask
    from .settings import SearchSettings


def _is_distance(constraint: "Constraint") -> bool:
    """A self-collision or obstacle constraint (the ones with a closest pair)."""
    return isinstance(constraint, PairDistances)


def start_text(cl: Clearance, margin: float) -> str:
    """Returns the message part for a start closer than the margin (see ``search.driver``)."""
    if cl.distance < 0:
        return f"the start itself collides: {cl.text()}"
    return f"the start is closer than collision_margin = {margin:g} m: {cl.text()}"


def report(man: TaskManifold, res: SolveResult, first: "Projection") -> None:
    """Returns None; fills the collision fields of a finished ``SolveResult`` (in place): the
    answer's smallest distance and pair, and the start's: the start's own IK projection ``first``
    when it holds the pose within the joint box (even if it collides), else the start the search
    used. A start closer than the margin is said in the message: the search then started from the
    nearest admissible IK solution, and "never worse than the start" holds against that one."""
    cons = man.constraints
    if res.q is None or not any(_is_distance(c) for c in cons):
        return
    cl = clearance(cons, res.q)
    if cl is not None:
        res.min_distance, res.closest_pair = cl.distance, (cl.name_a, cl.name_b)
        res.message += reduced_text(man, cl)
    pose_ok = man.residual(first.e) <= 1e-6 and man.in_box(first.q)
    q_start = first.q if pose_ok else res.q_initial
    st = None if q_start is None else clearance(cons, q_start)
    if st is None:
        return
    res.start_min_distance, res.start_closest_pair = st.distance, (st.name_a, st.name_b)
    margin = man.task.collision_margin
    if pose_ok and not first.ok and st.distance < margin - SLACK:
        res.message += (
            f"; {start_text(st, margin)}: the search started from the nearest collision-free IK "
            "solution instead (cost compared with that one)"
        )


def reduced_text(man: TaskManifold, cl: Clearance) -> str:
    """The message part for an answer whose closest pair is closer than the collision margin
    because the automatic rule holds it to a smaller one (``pair_rule.REDUCED_MARGIN``: close,
    but it can interpenetrate); "" otherwise."""
    margin = man.task.collision_margin
    cm = man.model.collision_model() if cl.distance < margin - SLACK else None
    if cm is None or not hasattr(cm, "reduced_at"):
        return ""
    a, b = sorted((cl.name_a, cl.name_b))
    own = cm.reduced_at(margin).get((a, b))
    if own is None:
        return ""
    return (
        f"; the closest pair {cl.name_a} / {cl.name_b} ({1000 * cl.distance:.1f} mm) is checked "
        f"at margin {1000 * own:g} mm, not {1000 * margin:g} mm: the automatic rule's pair that "
        "is closer than the margin nearly everywhere but can interpenetrate (docs/collision.md)"
    )


TRACE_STEP = 0.25  # rad: the self-motion trace step after an inadmissible point, collision on


def search_settings(cfg: "SearchSettings") -> "SearchSettings":
    """Returns the search settings with collision on: after an inadmissible traced point the step
    is at most TRACE_STEP until the next admissible one (``SearchSettings.colliding_step``), so
    that short collision-free pieces inside colliding stretches are not stepped over
    (bench/collision_bench.py: at 0.5 rad everywhere one ur5e_track task's best piece was missed,
    5.4 % worse); free stretches keep the default step, as with collision off."""
    return replace(cfg, colliding_step=min(cfg.trace_step, TRACE_STEP))


def mark_checked(model: "RobotModel", task: "LoadTask", res: SolveResult) -> None:
    """Returns None; sets ``res.collision_checked`` (collision asked for and the model has
    collision geometry); when asked for on a model without ``<collision>`` elements, say so in the
    message."""
    if not task.collision:
        res.collision_checked = False
        return
    res.collision_checked = model.collision_model() is not None
    if not res.collision_checked:
        res.message += (
            "; collision not checked: the robot model has no <collision> geometry (its URDF "
            "has no <collision> elements)"
        )


def active(man: TaskManifold) -> bool:
    """Returns whether some collision constraint (self-collision, obstacles) is active on the
    manifold."""
    return any(_is_distance(c) for c in man.constraints)


def pose_points(man: TaskManifold, projections: Sequence["Projection"]) -> List[Vector]:
    """Returns q (rad | m) of the IK results (``manifold.Projection``) that are admissible or fail
    only a collision constraint: start points of self-motion traces (the trace marks the
    collision-free pieces)."""
    out: List[Vector] = []
    for p in projections:
        if p.ok:
            out.append(p.q)
        elif man.residual(p.e) <= 1e-6:
            point = constraints_point(p)
            if all(c.admissible(point) for c in man.constraints if not _is_distance(c)):
                out.append(p.q)
    return out


def constraints_point(p: "Projection") -> "Point":
    """Returns the constraints' ``Point`` (q, e, J) of an IK result."""
    return Point(p.q, p.e, p.J)


def pose_solutions(man: TaskManifold, seeds: Matrix) -> List[Vector]:
    """Returns the IK solutions (rad | m) from ``seeds`` admissible but for collision (empty when
    no collision constraint is active): the candidates when every admissible search found
    nothing."""
    task = man.task
    if not task.collision or not any(_is_distance(c) for c in man.constraints):
        return []
    free = TaskManifold(man.model, replace(task, collision=False))
    return [p.q for p in free.project_many(seeds) if p.ok]


def no_admissible_result(
    man: TaskManifold, seeds: Matrix, t_start: float
) -> Optional[SolveResult]:
    """Returns the ``SolveResult`` of status NO_ADMISSIBLE_CONFIGURATION when the pose is reachable
    within the joint box but every IK solution from ``seeds`` collides (None otherwise: the caller
    reports UNREACHABLE). The message names the least-colliding candidate's closest pair, its
    distance range over a sample of the free joints and the remedy (``blocking_text``); no
    configuration is returned."""
    task = man.task
    cands = pose_solutions(man, seeds)
    if not cands:
        return None
    found = [clearance(man.constraints, q) for q in cands]  # a distance constraint is active
    best = max((c for c in found if c is not None), key=lambda x: x.distance)
    res = SolveResult(
        status=Status.NO_ADMISSIBLE_CONFIGURATION,
        message=(
            f"no collision-free configuration holds the pose: {len(cands)} IK solutions all "
            f"closer than collision_margin = {task.collision_margin:g} m; the best candidate's "
            f"closest pair: {best.text()}. {blocking_text(man.model, best, task.collision_margin)}"
        ),
        joint_names=list(man.model.joint_names),
    )
    res.min_distance, res.closest_pair = best.distance, (best.name_a, best.name_b)
    res.solve_time = time.perf_counter() - t_start
    return res


def blocking_text(model: "RobotModel", best: Clearance, margin: float) -> str:
    """Returns what blocks a status-14 answer and the remedy: for a self pair its signed distance
    range over the rule's sample of the free joints (``CollisionModel.sampled_range``) and an SRDF
    ``disable_collisions`` entry; for an obstacle its touch_links; and a smaller margin when the
    best candidate does not penetrate."""
    a, b = best.name_a, best.name_b
    smaller = (
        f" or a collision_margin below {1000 * best.distance:.1f} mm (the best candidate's "
        "distance)"
        if best.distance > 0
        else " (a smaller collision_margin does not help: the pair penetrates in every candidate)"
    )
    cm = model.collision_model()
    assert cm is not None  # a pair was checked
    if b not in cm.links:  # an obstacle
        return (
            f"Remedy: move obstacle {b!r}, add {a!r} to its touch_links if the contact is "
            f"intended,{smaller}"
        )
    stats = cm.sampled_range(a, b)
    entry = f'<disable_collisions link1="{a}" link2="{b}" reason="User"/>'
    where = (
        "robot_description_semantic or the task file's robot.srdf; `loadopt srdf URDF` writes "
        "the automatic rule's SRDF to start from"
    )
    kept = "the SRDF given keeps it" if cm.source == "srdf" else "the automatic pair rule keeps it"
    if stats is not None and stats.high < margin:
        return (
            f"Over {SAMPLES} sampled configurations of the free joints that pair is "
            f"{1000 * stats.low:.1f} to {1000 * stats.high:.1f} mm apart: no configuration "
            f"keeps it {1000 * margin:g} mm apart ({kept}). Remedy: disable the pair ({entry} "
            f"in {where}){smaller}"
        )
    spread = (
        ""
        if stats is None
        else f"Over {SAMPLES} sampled configurations of the free joints that pair is "
        f"{1000 * stats.low:.1f} to {1000 * stats.high:.1f} mm apart: other configurations "
        "separate it, this pose does not. "
    )
    return (
        f"{spread}Remedy: another pose or more free axes (fixed_axes, axis_tolerance); if the "
        f"contact is intended, disable the pair ({entry} in {where}){smaller}"
    )
