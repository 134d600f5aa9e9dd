"""Arm angle (elbow swivel) limits: min <= psi(q) <= max (rad), ``task.arm_angle_limits``.

Definition (the one place it is written; docs/seed-example.md and scripts/seed_example.py use the
same): S, E, W are the origins of the shoulder, elbow and wrist joints (``STRUCTURES``) in the
base frame; u = (W - S) / |W - S| the shoulder-wrist line; the elbow offset o = (E - S) minus
its component along u; the reference "down" d = -z of the base frame minus its component along
u, normalised; side = u x d. Then psi = atan2(o . side, o . d): 0 = elbow straight down, for the
YuMi right arm reaching forward -pi/2 = elbow straight out to the robot's right (base -y).

c = [psi - min; max - psi]; d c / d q by central finite differences of psi (step ``FD_STEP``
rad; psi is smooth away from the wrap at +-pi and from u parallel to the base z axis). Robots
without a known shoulder-elbow-wrist structure among their free joints reject the limits with
``InvalidTask``.
"""

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidTask
from .base import TOLERANCE, Constraint

# (shoulder, elbow, wrist) joints whose origins define psi
STRUCTURES = (
    ("yumi_joint_2_r", "yumi_joint_3_r", "yumi_joint_5_r"),
    ("yumi_joint_2_l", "yumi_joint_3_l", "yumi_joint_5_l"),
    ("panda_joint2", "panda_joint4", "panda_joint6"),
)
FD_STEP = 1e-6  # rad | m


def swivel(S, E, W) -> float:
    """psi (rad) of shoulder, elbow and wrist points S, E, W (base frame, m)."""
    u = (W - S) / np.linalg.norm(W - S)
    off = (E - S) - u * ((E - S) @ u)
    down = np.array([0.0, 0.0, -1.0]) - u * (-u[2])
    down /= np.linalg.norm(down)
    return float(np.arctan2(off @ np.cross(u, down), off @ down))


class ArmAngle(Constraint):
    name = "arm angle"

    def __init__(self, model, joints, lo, hi):
        self.model, self.lo, self.hi = model, lo, hi
        self.ids = [model.pin_model.getJointId(j) for j in joints]
        self.joints = joints
        self.data = model.pin_model.createData()  # own data: model.data is shared

    @classmethod
    def from_task(cls, manifold):
        lim = manifold.task.arm_angle_limits
        if lim is None:
            return None
        model = manifold.model
        free = set(model.joint_names)
        for joints in STRUCTURES:
            if all(j in free for j in joints):
                return cls(model, joints, lim[0], lim[1])
        raise InvalidTask(
            f"arm_angle_limits {list(lim)}: the robot has no shoulder-elbow-wrist structure "
            f"among its free joints (known: {[list(s) for s in STRUCTURES]})"
        )

    def angle(self, q) -> float:
        """psi(q) (rad), see the module docstring."""
        m, d = self.model.pin_model, self.data
        pin.forwardKinematics(m, d, self.model.to_pinocchio(q))
        oMb = self.model.oMb
        S, E, W = (oMb.actInv(d.oMi[j].translation) for j in self.ids)
        return swivel(S, E, W)

    def value(self, point):
        psi = self.angle(point.q)
        return np.array([psi - self.lo, self.hi - psi])

    def jacobian(self, point):
        q, n = point.q, self.model.nq
        g = np.empty(n)
        for k in range(n):
            dq = np.zeros(n)
            dq[k] = FD_STEP
            a, b = self.angle(q + dq), self.angle(q - dq)
            g[k] = np.arctan2(np.sin(a - b), np.cos(a - b)) / (2 * FD_STEP)
        return np.vstack((g, -g))

    def admissible(self, point):
        psi = self.angle(point.q)
        return bool(self.lo - TOLERANCE <= psi <= self.hi + TOLERANCE)

    def describe(self):
        return f"arm angle within [{self.lo:g}, {self.hi:g}] rad ({'/'.join(self.joints)})"
