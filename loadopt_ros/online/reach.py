"""Where the TCP can be at all: a sphere around the first joint of the chain that holds every
reachable TCP position (the follow session's "unreachable" check, session.py).

The TCP hangs off its chain of joints j_1 (the root-most, whose origin does not move) ... j_k;
whatever the joint angles, |p_tcp - o_1| <= sum over j_2..j_k of |t_j| + |t_tcp| + the prismatic
joints' largest travel, with t_j the translation of joint j's placement in its parent and t_tcp
the TCP frame's in its joint (rotations do not change lengths). A target outside that sphere is
unreachable by any configuration; inside it may still be (``FollowSession`` also watches the pose
error stall).
"""

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from ..model import RobotModel


class Reach(NamedTuple):
    center: np.ndarray  # m, base frame: the origin of the chain's root-most joint
    radius: float  # m


def reach_sphere(model: "RobotModel") -> Reach:
    """The ``Reach`` of the model's TCP (module docstring)."""
    m = model.pin_model
    frame = m.frames[m.getFrameId(model.tcp_frame)]
    radius = float(np.linalg.norm(frame.placement.translation))
    j = int(frame.parentJoint)
    while j > 0 and m.parents[j] > 0:
        radius += float(np.linalg.norm(m.jointPlacements[j].translation))
        radius += _travel(m, j)
        j = int(m.parents[j])
    if j > 0:
        radius += _travel(m, j)
    data = m.createData()
    pin.forwardKinematics(m, data, pin.neutral(m))
    origin = data.oMi[j].translation if j > 0 else np.zeros(3)
    center = model.oMb.actInv(pin.SE3(np.eye(3), np.asarray(origin))).translation
    return Reach(np.array(center, dtype=float), radius)


def _travel(m: "pin.Model", j: int) -> float:  # pinocchio has no type hints: Any
    """The largest |position| a prismatic joint j reaches (m; 0 for a revolute one)."""
    name = m.joints[j].shortname()
    if "Prismatic" not in name and name not in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        return 0.0
    i = m.joints[j].idx_q
    lo, hi = m.lowerPositionLimit[i], m.upperPositionLimit[i]
    return float(max(abs(lo), abs(hi))) if np.isfinite(lo) and np.isfinite(hi) else np.inf
