"""Arm angle (elbow swivel) limits: min <= psi(q) <= max (rad), ``task.arm_angle_limits``.

Definition (the one place it is written; docs/seed-example.md and scripts/seed_example.py use the
same): S, E, W are the origins of the shoulder, elbow and wrist joints (``STRUCTURES``) in the
base frame; u = (W - S) / |W - S| the shoulder-wrist line; the elbow offset o = (E - S) minus
its component along u; the reference "down" d = -z of the base frame minus its component along
u, normalised; side = u x d. Then psi = atan2(o . side, o . d): 0 = elbow straight down, for the
YuMi right arm reaching forward -pi/2 = elbow straight out to the robot's right (base -y).

c = [psi - min; max - psi]; d psi / d q analytic (``swivel_gradient``: the partial derivatives
of psi in S, E, W times the joint origins' Jacobians; psi is smooth away from the wrap at +-pi and
from u parallel to the base z axis). Robots without a known shoulder-elbow-wrist structure among
their free joints reject the limits with ``InvalidTask``.
"""

from typing import TYPE_CHECKING, List, Optional, Sequence, Tuple

import numpy as np
import pinocchio as pin

from ..arrays import Matrix, Vector
from ..exceptions import InvalidTask
from .base import TOLERANCE, Constraint, Point, TaskView

if TYPE_CHECKING:
    from ..model import RobotModel

# (shoulder, elbow, wrist) joints whose origins define psi
STRUCTURES = (
    ("yumi_joint_2_r", "yumi_joint_3_r", "yumi_joint_5_r"),
    ("yumi_joint_2_l", "yumi_joint_3_l", "yumi_joint_5_l"),
    ("panda_joint2", "panda_joint4", "panda_joint6"),
)


def find_structure(joint_names: Sequence[str]) -> Optional[Tuple[str, str, str]]:
    """Returns the first of ``STRUCTURES`` whose (shoulder, elbow, wrist) joints are all among
    ``joint_names`` (the model's free joints), or None: the one structure search of the
    constraint and the node's start-up check."""
    free = set(joint_names)
    return next((s for s in STRUCTURES if all(j in free for j in s)), None)


def swivel(S: Vector, E: Vector, W: Vector) -> float:
    """Returns psi (rad) of shoulder, elbow and wrist points S, E, W (base frame, m)."""
    u = (W - S) / np.linalg.norm(W - S)
    off = (E - S) - u * ((E - S) @ u)
    down = np.array([0.0, 0.0, -1.0]) - u * (-u[2])
    down /= np.linalg.norm(down)
    return float(np.arctan2(off @ np.cross(u, down), off @ down))


def _skew(v: Vector) -> Matrix:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def swivel_gradient(S: Vector, E: Vector, W: Vector) -> Tuple[Vector, Vector, Vector]:
    """Returns (d psi / d S, d psi / d E, d psi / d W) (3 each, rad/m). With r = E - S, x = d . r
    and y = s . r (d, s are normal to u): d psi / d E = (x s - y d) / (x^2 + y^2); W moves only u
    (du = (I - u u^T) dW / |W - S|, and d, s = u x d follow); psi is invariant to moving all three
    points together, so d psi / d S = -(d psi / d E + d psi / d W)."""
    w = W - S
    u = w / np.linalg.norm(w)
    zm = np.array([0.0, 0.0, -1.0])
    dt = zm - u * (u @ zm)
    d = dt / np.linalg.norm(dt)
    s = np.cross(u, d)
    r = E - S
    x, y = d @ r, s @ r
    h = x * x + y * y
    A = (np.eye(3) - np.outer(u, u)) / np.linalg.norm(w)  # du / dW
    B = -((u @ zm) * np.eye(3) + np.outer(u, zm))  # d dt / du
    C = (np.eye(3) - np.outer(d, d)) / np.linalg.norm(dt)  # d d / d dt
    dd = C @ B @ A  # d d / dW
    dx = r @ dd
    dy = r @ (-_skew(d) @ A + _skew(u) @ dd)
    gW = (x * dy - y * dx) / h
    gE = (x * s - y * d) / h
    return -(gE + gW), gE, gW


class ArmAngle(Constraint):
    """[psi - min; max - psi] >= 0 (rad), psi the elbow swivel angle."""

    name = "arm angle"

    def __init__(self, model: "RobotModel", joints: Sequence[str], lo: float, hi: float) -> None:
        self.model, self.lo, self.hi = model, lo, hi
        self.ids = [model.pin_model.getJointId(j) for j in joints]
        self.joints = joints
        self.data = model.pin_model.createData()  # own data: model.data is shared

    @classmethod
    def from_task(cls, manifold: TaskView) -> Optional["ArmAngle"]:
        lim = manifold.task.arm_angle_limits
        if lim is None:
            return None
        model = manifold.model
        joints = find_structure(model.joint_names)
        if joints is not None:
            return cls(model, joints, lim[0], lim[1])
        raise InvalidTask(
            f"arm_angle_limits {list(lim)}: the robot has no shoulder-elbow-wrist structure "
            f"among its free joints (known: {[list(s) for s in STRUCTURES]})"
        )

    def _points(self, q: Vector, jacobians: bool = False) -> Tuple[List[Vector], List[Matrix]]:
        """S, E, W (base frame, m) and, with ``jacobians``, their 3 x n Jacobians."""
        m, d = self.model.pin_model, self.data
        qp = self.model.to_pinocchio(q)
        if jacobians:
            pin.computeJointJacobians(m, d, qp)
        else:
            pin.forwardKinematics(m, d, qp)
        oMb = self.model.oMb
        pts = [oMb.actInv(d.oMi[j].translation) for j in self.ids]
        if not jacobians:
            return pts, []
        Rt = oMb.rotation.T
        jac = [Rt @ pin.getJointJacobian(m, d, j, pin.LOCAL_WORLD_ALIGNED)[:3] for j in self.ids]
        return pts, jac

    def angle(self, q: Vector) -> float:
        """Returns psi(q) (rad), see the module docstring."""
        return swivel(*self._points(q)[0])

    def value(self, point: Point) -> Vector:
        psi = self.angle(point.q)
        return np.array([psi - self.lo, self.hi - psi])

    def jacobian(self, point: Point) -> Matrix:
        pts, jac = self._points(point.q, jacobians=True)
        g = sum(gp @ Jp for gp, Jp in zip(swivel_gradient(*pts), jac))
        return np.vstack((g, -g))

    def admissible(self, point: Point) -> bool:
        psi = self.angle(point.q)
        return bool(self.lo - TOLERANCE <= psi <= self.hi + TOLERANCE)
