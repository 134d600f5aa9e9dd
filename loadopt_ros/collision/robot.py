"""What the collision geometry reads of a robot model: the ``Robot`` protocol.

``collision/`` sits below the model (``docs/architecture.md``, the layers): it never imports
``loadopt_ros.model``. ``RobotModel`` satisfies ``Robot`` (mypy checks it where a RobotModel is
passed in, e.g. ``RobotModel.collision_model``), and so may any other object with these members.
Units and conventions are the model's (``loadopt_ros/model.py``): q is one value per free joint
(rad | m), ``to_pinocchio`` gives pinocchio's configuration vector of it.
"""

from typing import Any, Dict, Optional, Protocol

from ..arrays import ArrayLike, Vector


class Robot(Protocol):
    """A URDF reduced to its free joints, as the collision geometry uses it."""

    pin_model: Any  # pinocchio Model reduced to the free joints (locked and held ones away)
    nq: int  # free joints
    lower: Vector  # position limits (nq; rad | m, -inf / inf when unlimited)
    upper: Vector
    urdf_xml: str  # the URDF text the model was built from
    urdf_dir: Optional[str]  # the URDF file's folder (relative meshes, package:// lookup)
    base_frame: str  # the frame poses and obstacles are given in by default
    locked_joints: Dict[str, float]  # reduced away at these values (rad | m)
    held_joints: Dict[str, float]  # off the chain / group, held at these values (rad | m)

    def to_pinocchio(self, q: ArrayLike) -> Vector:
        """pinocchio's configuration vector (pin_model.nq) of q (nq; rad | m)."""
        ...

    def neutral(self) -> Vector:
        """The neutral q (nq; rad | m)."""
        ...
