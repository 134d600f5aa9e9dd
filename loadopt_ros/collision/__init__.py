"""Collision geometry: the robot's ``<collision>`` elements, disabled pairs, the cell's obstacles.

Conventions (written once here; docs and the constraints refer to this docstring):

- Geometry: pinocchio ``GeometryModel`` (COLLISION) from the URDF's ``<collision>`` elements, with
  coal. Meshes are resolved through ``package://`` (package folders: every ancestor folder of the
  URDF file, the ``share`` folders of ``AMENT_PREFIX_PATH``, and any ``package_dirs`` given) and
  relative paths; a mesh that cannot be found is a ``ModelError`` naming it. Every mesh is
  replaced by its convex hull (coal, qhull), so that every pair has a signed distance (GJK/EPA):
  conservative, the hull contains the mesh.
- Locked joints: the geometry is reduced with the model (``pinocchio.buildReducedModel``); two
  geometries on the same body after the reduction never move relative to each other and are no
  pair.
- Signed distance d (m) of a pair: > 0 apart, < 0 penetrating (minus the penetration depth).
  coal's witness points p1, p2 and unit normal n satisfy p2 - p1 = d n, so that
  d d / d q = n . (J_p2 - J_p1) with J_p the linear Jacobian of the witness point as a point of
  its body (world axes). A pair is *admissible* when d >= margin - ``SLACK``.
- Disabled pairs: from an SRDF (MoveIt's ``<disable_collisions link1= link2= reason=/>``; any
  reason) when one is given; without an SRDF: adjacent links (each link with geometry and its
  nearest ancestor link with geometry) and the pairs in collision in at least
  ``ALWAYS_FRACTION`` = 95 % of ``SAMPLES`` = 1000 configurations drawn uniformly within the
  joint limits of the full URDF (seed ``SAMPLE_SEED`` = 14), as MoveIt's setup assistant does.
- Culling: in the refinement, a bounding-sphere lower bound per pair (vectorised,
  ``broadphase.SphereBounds``; for a half-space obstacle the signed distance of the other
  geometry's sphere from the plane) selects the pairs within margin + ``CUTOFF`` (0.05 m); only
  those get the exact distance and a gradient row, the others a constant value and a zero row.
  ``admissible`` runs coal's collision test with the margin as security margin (one C++ call
  for every pair, stop at the first hit), not the exact distance. The self pairs' GeometryModel
  and broad-phase arrays are built once per collision model; each solve gets its own pinocchio
  Data and GeometryData (``PairSet.sibling``).

Modules: ``obstacles`` (Obstacle, obstacle_from_dict), ``geometry`` (meshes, SRDF, disabled pairs,
CollisionModel), ``broadphase`` (SphereBounds), ``distances`` (PairSet, Clearance), ``hooks``
(what the search driver asks).
"""

from .distances import CUTOFF, GJK_TOLERANCE, SLACK, Clearance, PairSet
from .geometry import (
    ALWAYS_FRACTION,
    SAMPLE_SEED,
    SAMPLES,
    CollisionModel,
    auto_disabled,
    collision_geometry,
    read_srdf,
)
from .hooks import (
    TRACE_STEP,
    active,
    clearance,
    constraints_point,
    no_admissible_result,
    pose_points,
    pose_solutions,
    report,
    search_settings,
    start_text,
)
from .obstacles import MAX_OBSTACLES, MAX_SIZE, OBSTACLE_KEYS, SHAPES, Obstacle, obstacle_from_dict

__all__ = [
    "Obstacle",
    "obstacle_from_dict",
    "OBSTACLE_KEYS",
    "SHAPES",
    "MAX_OBSTACLES",
    "MAX_SIZE",
    "CollisionModel",
    "read_srdf",
    "collision_geometry",
    "auto_disabled",
    "SAMPLES",
    "ALWAYS_FRACTION",
    "SAMPLE_SEED",
    "PairSet",
    "Clearance",
    "CUTOFF",
    "SLACK",
    "GJK_TOLERANCE",
    "TRACE_STEP",
    "active",
    "clearance",
    "constraints_point",
    "no_admissible_result",
    "pose_points",
    "pose_solutions",
    "report",
    "search_settings",
    "start_text",
]
