"""Constraints of the admissible set, c(q) >= 0 (see ``base.Constraint`` for the contract).

``REGISTRY`` lists the constraint classes in the order the search applies them; ``build`` makes
the active ones for a task manifold. Adding a constraint: one file with a ``Constraint`` subclass
(its ``from_task`` reads what it needs from the manifold's model and task) and one line here.
"""

from typing import List, Type

from .arm_angle import ArmAngle
from .axis_tolerance import AxisTolerance
from .base import TOLERANCE, Constraint, Point, TaskView
from .joint_margin import JointMargin
from .obstacles import Obstacles
from .self_collision import SelfCollision
from .singularity import SingularityMargin, sigma_min

REGISTRY: List[Type[Constraint]] = [
    JointMargin,
    AxisTolerance,
    SingularityMargin,
    ArmAngle,
    SelfCollision,
    Obstacles,
]

__all__ = [
    "Constraint",
    "Point",
    "TOLERANCE",
    "REGISTRY",
    "build",
    "JointMargin",
    "AxisTolerance",
    "SingularityMargin",
    "ArmAngle",
    "SelfCollision",
    "Obstacles",
    "sigma_min",
]


def build(manifold: TaskView) -> List[Constraint]:
    """Returns the active constraints of ``manifold`` (a ``TaskManifold``), in registry order."""
    out = []
    for cls in REGISTRY:
        c = cls.from_task(manifold)
        if c is not None:
            out.append(c)
    return out
