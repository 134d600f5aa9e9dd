"""Collision geometry: the robot's ``<collision>`` elements, disabled pairs, the cell's obstacles.

Conventions (written once here; docs and the constraints refer to this docstring):

- Geometry: pinocchio ``GeometryModel`` (COLLISION) from the URDF's ``<collision>`` elements, with
  coal. Meshes are found by ``mesh_paths.resolve_mesh`` (the one lookup: ``package://`` through
  the package folders given, every ancestor folder of the URDF file and the ament index's
  ``share`` folders; relative paths against the URDF's folder); a mesh that cannot be found is a
  ``ModelError`` naming it, raised only when the collision model is built (collision on). Every
  mesh is replaced by its convex hull (coal, qhull), so that every pair has a signed distance
  (GJK/EPA): conservative, the hull contains the mesh.
- Locked joints: the geometry is reduced with the model (``pinocchio.buildReducedModel``); two
  geometries on the same body after the reduction never move relative to each other and are no
  pair.
- Signed distance d (m) of a pair: > 0 apart, < 0 penetrating (minus the penetration depth).
  coal's witness points p1, p2 and unit normal n satisfy p2 - p1 = d n, so that
  d d / d q = n . (J_p2 - J_p1) with J_p the linear Jacobian of the witness point as a point of
  its body (world axes). A pair is *admissible* when d >= margin - ``SLACK``.
- Disabled pairs: from an SRDF (MoveIt's ``<disable_collisions link1= link2= reason=/>``; any
  reason) when one is given; without an SRDF the automatic rule of ``pair_rule`` (MoveIt's
  setup assistant's Adjacent, Default and Always, plus Margin: pairs closer than the collision
  margin in nearly every configuration of a fixed sample of 1000, seed 14). Its pairs depend on
  the margin: every solve checks the pairs of its own ``collision_margin``.
- Culling: in the refinement, a bounding-sphere lower bound per pair (vectorised,
  ``broadphase.SphereBounds``; for a half-space obstacle the signed distance of the other
  geometry's sphere from the plane) selects the pairs within margin + ``CUTOFF`` (0.05 m); only
  those get the exact distance and a gradient row, the others a constant value and a zero row;
  a pair found beyond it keeps its exact distance while that distance less a bound on how far
  the joints moved (``broadphase.MotionBounds``) stays beyond it. SLSQP gets as rows only the
  pairs near at its start, with a re-solve when one left out ends below its margin
  (``search.slsqp_rows``).
  ``admissible`` runs coal's collision test with the margin as security margin (one C++ call
  for every pair, stop at the first hit), not the exact distance. The self pairs' GeometryModel
  and broad-phase arrays are built once per collision model; each solve gets its own pinocchio
  Data and GeometryData (``PairSet.sibling``).

Modules: ``obstacles`` (Obstacle, obstacle_from_dict), ``mesh_paths`` (where meshes are),
``pair_rule`` (the automatic disabled pairs and their reasons), ``srdf`` (SRDF read and written),
``geometry`` (CollisionModel), ``broadphase`` (SphereBounds, MotionBounds), ``distances``
(PairSet, Clearance), ``always`` (pairs closer than a margin everywhere), ``auto_srdf`` (the
automatic rule's SRDF), ``box_support`` (coal's box support factor, pinned), ``robot`` (the
``Robot`` protocol: what this package reads of a model).

Importing this package first pins coal's process-wide box support factor (``box_support``), so
that distances of pairs with a box do not depend on the box query a process made first.

This package is geometry: it imports nothing above it (``loadopt_ros.model`` satisfies its
``robot.Robot``; what the search asks of the collision constraints is ``search.collision_hooks``).
"""

from .box_support import BOX_INFLATE, box_inflation, pin_box_support  # pins it: first import
from .distances import CUTOFF, GJK_TOLERANCE, SLACK, Clearance, PairSet
from .geometry import CollisionModel, auto_disabled, collision_geometry, load_geometry
from .mesh_paths import package_folders, resolve_mesh
from .pair_rule import (
    ALWAYS_FRACTION,
    DEFAULT_MARGIN,
    REASONS,
    SAMPLE_SEED,
    SAMPLES,
    TOLERANCE,
    PairRule,
    PairStats,
    compute_rule,
)
from .srdf import read_srdf, read_srdf_reasons, srdf_text
from .obstacles import MAX_OBSTACLES, MAX_SIZE, OBSTACLE_KEYS, SHAPES, Obstacle, obstacle_from_dict

__all__ = [
    "BOX_INFLATE",
    "box_inflation",
    "pin_box_support",
    "Obstacle",
    "obstacle_from_dict",
    "OBSTACLE_KEYS",
    "SHAPES",
    "MAX_OBSTACLES",
    "MAX_SIZE",
    "CollisionModel",
    "read_srdf",
    "read_srdf_reasons",
    "srdf_text",
    "collision_geometry",
    "load_geometry",
    "resolve_mesh",
    "package_folders",
    "auto_disabled",
    "compute_rule",
    "PairRule",
    "PairStats",
    "REASONS",
    "SAMPLES",
    "ALWAYS_FRACTION",
    "SAMPLE_SEED",
    "TOLERANCE",
    "DEFAULT_MARGIN",
    "PairSet",
    "Clearance",
    "CUTOFF",
    "SLACK",
    "GJK_TOLERANCE",
]
