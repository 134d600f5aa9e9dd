"""Joint torques along a moving path: inverse dynamics plus the tool's wrench.

Conventions: those of ``loadopt_ros.statics`` (q, qd, qdd of the model's free joints in model
order, rad | m, rad/s | m/s, rad/s^2 | m/s^2; w = [F; M] the wrench the tool exerts, N and N m,
base axes, about the TCP). The torque the drives must produce is

    tau(q, qd, qdd, w) = M(q) qdd + C(q, qd) qd + G(q) + J(q)^T w    (N m | N)

i.e. pinocchio's recursive Newton-Euler algorithm (RNEA: inertia, Coriolis and centrifugal
terms, gravity and the payload of the model; no friction) plus the static wrench term of
``statics.joint_loads``. With qd = qdd = 0 it is exactly ``statics.joint_loads``.

Along a path the wrench changes from waypoint to waypoint: between two waypoints it is
interpolated linearly in the path parameter s (``WrenchAlongPath``), so at a waypoint it is
that waypoint's wrench exactly.
"""

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .. import statics
from ..arrays import ArrayLike, Vector

if TYPE_CHECKING:
    from ..model import RobotModel


class InverseDynamics:
    """RNEA of one ``RobotModel`` in its free-joint order (uses the model's pinocchio Data: one
    thread at a time, like every other computation on a model)."""

    def __init__(self, model: "RobotModel") -> None:
        self.model = model
        m = model.pin_model
        self._idx_v = np.array([m.joints[j].idx_v for j in range(1, m.njoints)], dtype=int)
        self._nv = m.nv

    def _vec(self, x: ArrayLike) -> Vector:
        out = np.zeros(self._nv)
        out[self._idx_v] = np.asarray(x, dtype=float)
        return out

    def rnea(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Vector:
        """Returns M(q) qdd + C(q, qd) qd + G(q) (N m | N), free joints in model order."""
        m, d = self.model.pin_model, self.model.data
        qp = self.model.to_pinocchio(q)
        tau = pin.rnea(m, d, qp, self._vec(qd), self._vec(qdd))
        return np.asarray(tau)[self._idx_v].copy()

    def wrench_term(self, q: ArrayLike, wrench: ArrayLike) -> Vector:
        """Returns J(q)^T w (N m | N): the wrench part of ``statics.joint_loads``."""
        _, J = statics.loads_and_jacobian(self.model, q, wrench)
        return J.T @ np.asarray(wrench, dtype=float)

    def torque(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, wrench: ArrayLike) -> Vector:
        """Returns tau = RNEA(q, qd, qdd) + J(q)^T w (N m | N; module docstring)."""
        return self.rnea(q, qd, qdd) + self.wrench_term(q, wrench)


class WrenchAlongPath:
    """w(s): the waypoints' wrenches (k x 6, base axes) at the path parameters ``s`` (k,),
    linear in s between consecutive waypoints, constant beyond the ends."""

    def __init__(self, s: ArrayLike, wrenches: ArrayLike) -> None:
        self.s = np.asarray(s, dtype=float)
        self.W = np.asarray(wrenches, dtype=float).reshape(len(self.s), 6)
        self.constant = bool(np.all(self.W == self.W[0]))

    def __call__(self, s: float) -> Vector:
        """Returns w(s) (6; N, N m), base axes."""
        if self.constant:
            return self.W[0].copy()
        return np.array([np.interp(float(s), self.s, self.W[:, k]) for k in range(6)])
