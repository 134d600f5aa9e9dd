"""The path bench's paths beside its lines: hole grids, free-rz rows and turning arcs.

Deterministic (one fixed seed per kind and candidate index), built only from the path API that
commit 15192bc already had (``PathTask``, ``Waypoint``, ``RobotModel.tcp_pose``), so that
``--baseline 15192bc`` runs the same paths with the older solver: ``bench/times_worker.py`` loads
this file from the newer checkout by its file name, whatever checkout is first on ``PYTHONPATH``.

Each path starts at the TCP pose of a random configuration q0 (uniform within the limits minus
0.2 rad | m, ``q_start`` = q0, not connected), the tool pushing down as on the lines (5 N YuMi,
40 N UR5e, 20 N panda; ``bench.path_bench.PUSH``), default ``max_joint_step``, objective rms,
collision on. Waypoints are spaced evenly along each segment (every corner is a waypoint).

- ``hole_grid`` (yumi_right, panda): a 2 x 3 grid of holes (pitch 3 cm YuMi, 5 cm panda) in the
  plane through the start perpendicular to the tool axis, visited in a serpentine order; at each
  hole the tool backs off 2 cm along its axis, goes to the hole and backs off again, then moves to
  the next hole's backed-off point. Every pose fully held, constant orientation.
- ``free_rz_row`` (ur5e_track, yumi_right): a straight horizontal row (0.6 m UR5e track, 0.15 m
  YuMi) from the start in a random horizontal direction, the rotation about the base z axis (the
  pushing axis) free (``fixed_axes`` 1 1 1 1 1 0), as the solver bench's free_rz tasks.
- ``turning_arc`` (panda, yumi_right, ur5e_track): a horizontal circular arc (radius 0.12 m YuMi,
  0.2 m panda, 0.35 m UR5e track) of 120 deg through the start, the tool turning about the base z
  axis with the tangent (the orientation at arc angle phi is the start's turned by phi), fully
  held.
"""

from typing import Callable, Dict, List, Tuple

import numpy as np
import pinocchio as pin

from loadopt_ros.path import PathTask, Waypoint

PUSH = {"yumi_right": 5.0, "ur5e_track": 40.0, "panda": 20.0}  # N, as the lines
HOLE_PITCH = {"yumi_right": 0.03, "panda": 0.05}  # m
HOLE_DEPTH = 0.02  # m, backed off along the tool axis
ROW_LENGTH = {"yumi_right": 0.15, "ur5e_track": 0.6}  # m
ARC_RADIUS = {"yumi_right": 0.12, "panda": 0.2, "ur5e_track": 0.35}  # m
ARC_ANGLE = np.deg2rad(120.0)  # rad
KIND_ROBOTS = {
    "hole_grid": ("yumi_right", "panda"),
    "free_rz_row": ("ur5e_track", "yumi_right"),
    "turning_arc": ("panda", "yumi_right", "ur5e_track"),
}
KIND_IDS = {"hole_grid": 1, "free_rz_row": 2, "turning_arc": 3}  # path id = 1000 * this + k


def _start(model, rng) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(q0, p (m), quat x y z w, R) of a random configuration's TCP."""
    q0 = rng.uniform(model.lower + 0.2, model.upper - 0.2)
    p, quat = model.tcp_pose(q0)
    quat = np.asarray(quat, float)
    R = pin.Quaternion(quat).normalized().toRotationMatrix()  # coeffs x y z w
    return q0, np.asarray(p, float), quat, R


def _polyline(points: List[np.ndarray], count: int) -> List[np.ndarray]:
    """``count`` positions along the polyline through ``points``: every vertex, the rest spread
    over the segments in proportion to their lengths (each at least one step)."""
    seg = [np.linalg.norm(b - a) for a, b in zip(points[:-1], points[1:])]
    inner = count - len(points)
    share = np.array(seg) / max(sum(seg), 1e-12) * inner
    extra = np.floor(share).astype(int)
    for j in np.argsort(-(share - extra), kind="stable")[: inner - int(extra.sum())]:
        extra[j] += 1
    out = [points[0]]
    for (a, b), m in zip(zip(points[:-1], points[1:]), extra):
        out += [a + s * (b - a) for s in np.linspace(0, 1, m + 2)[1:]]
    return out


def hole_grid(model, name, rng, count):
    """A PathTask visiting a 2 x 3 grid of holes (module docstring)."""
    q0, p, quat, R = _start(model, rng)
    u, v, axis = R[:, 0], R[:, 1], R[:, 2]
    pitch = HOLE_PITCH[name]
    pts: List[np.ndarray] = []
    for r in range(2):
        cols = range(3) if r % 2 == 0 else range(2, -1, -1)
        for c in cols:
            hole = p + pitch * (c * u + r * v)
            above = hole - HOLE_DEPTH * axis
            pts += [above, hole, above]
    wps = [Waypoint(position=x, orientation=quat.copy()) for x in _polyline(pts, count)]
    pt = PathTask(waypoints=wps, wrench=[0, 0, -PUSH[name], 0, 0, 0], q_start=q0)
    pt.validate(model)
    return pt


def free_rz_row(model, name, rng, count):
    """A PathTask along a horizontal row with rz free (module docstring)."""
    q0, p, quat, _ = _start(model, rng)
    az = rng.uniform(-np.pi, np.pi)
    d = np.array([np.cos(az), np.sin(az), 0.0])
    free = np.array([1, 1, 1, 1, 1, 0], dtype=bool)
    wps = [
        Waypoint(position=p + s * ROW_LENGTH[name] * d, orientation=quat.copy(), fixed_axes=free)
        for s in np.linspace(0.0, 1.0, count)
    ]
    pt = PathTask(waypoints=wps, wrench=[0, 0, -PUSH[name], 0, 0, 0], q_start=q0)
    pt.validate(model)
    return pt


def turning_arc(model, name, rng, count):
    """A PathTask along a horizontal arc, the tool turning with it (module docstring)."""
    q0, p, quat, R = _start(model, rng)
    rad = ARC_RADIUS[name]
    az = rng.uniform(-np.pi, np.pi)
    centre = p - rad * np.array([np.cos(az), np.sin(az), 0.0])
    wps = []
    for phi in np.linspace(0.0, ARC_ANGLE, count):
        x = centre + rad * np.array([np.cos(az + phi), np.sin(az + phi), 0.0])
        Rz = pin.exp3(np.array([0.0, 0.0, phi]))
        wps.append(Waypoint(position=x, orientation=np.asarray(pin.Quaternion(Rz @ R).coeffs())))
    pt = PathTask(waypoints=wps, wrench=[0, 0, -PUSH[name], 0, 0, 0], q_start=q0)
    pt.validate(model)
    return pt


MAKERS: Dict[str, Callable] = {
    "hole_grid": hole_grid,
    "free_rz_row": free_rz_row,
    "turning_arc": turning_arc,
}


def candidate(kind: str, name: str, model, k: int, count: int) -> PathTask:
    """Candidate k (0, 1, ...) of ``kind`` on robot ``name``: its own fixed seed, so any
    candidate is drawn without the ones before it."""
    seed = [KIND_IDS[kind], sorted(PUSH).index(name), k, count]
    return MAKERS[kind](model, name, np.random.default_rng(seed), count)


def path_id(kind: str, name: str, k: int) -> int:
    """The integer id of candidate k of (kind, robot): 1000 kind + 100 robot + k (k < 100)."""
    return 1000 * KIND_IDS[kind] + 100 * sorted(PUSH).index(name) + k


def from_id(pid: int) -> Tuple[str, str, int]:
    """(kind, robot name, k) of a ``path_id``."""
    kind = next(kd for kd, v in KIND_IDS.items() if v == pid // 1000)
    return kind, sorted(PUSH)[(pid % 1000) // 100], pid % 100


def kept(
    models, count: int, per_robot: int, complete: Callable
) -> List[Tuple[int, str, PathTask]]:
    """Per kind and robot the first ``per_robot`` candidates for which ``complete(model, pt)``
    holds (the bench's rule: the IK follower reaches every waypoint), as (id, robot, PathTask),
    at most 40 candidates tried each."""
    out = []
    for kind, robots in KIND_ROBOTS.items():
        for name in robots:
            got = 0
            for k in range(40):
                pt = candidate(kind, name, models[name], k, count)
                if complete(models[name], pt):
                    out.append((path_id(kind, name, k), name, pt))
                    got += 1
                    if got == per_robot:
                        break
    return out
