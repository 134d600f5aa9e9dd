"""Rotation conventions, written once: the quaternion orders and the rpy angles the package meets,
and the few conversions pinocchio and scipy do not give in that form.

- Quaternions are (x, y, z, w) everywhere in the package, the order of ROS messages
  (``geometry_msgs/Quaternion``), of pinocchio's ``Quaternion.coeffs()`` and of scipy's
  ``Rotation.from_quat`` / ``as_quat``. pinocchio's constructor ``Quaternion(w, x, y, z)``
  takes w first; MuJoCo stores (w, x, y, z) (``xyzw_to_wxyz``, ``wxyz_to_xyzw``).
- ``rpy`` is the URDF's fixed-axis roll-pitch-yaw (rad): R = Rz(yaw) Ry(pitch) Rx(roll),
  scipy's extrinsic ``"xyz"`` Euler angles and pinocchio's ``rpy.rpyToMatrix``.
- Rotation matrices are 3 x 3, active (they turn vectors of the child frame into the parent's).

Everything else (frame placements, exp3 / log3, Jacobians) is pinocchio's, called where it is
needed; forward kinematics is only pinocchio's.
"""

from typing import Sequence, Tuple

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from .arrays import Matrix, Vector


def quat_to_matrix(quat_xyzw: Sequence[float] | Vector) -> Matrix:
    """Returns the rotation matrix (3 x 3) of a unit quaternion (x, y, z, w). Written out (not
    pinocchio's) so that the solver's target rotation is the same bit for bit as the solver has
    always used (``scripts/solver_snapshot.py``)."""
    x, y, z, w = quat_xyzw
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(R: Matrix) -> Tuple[float, float, float, float]:
    """Returns the unit quaternion (x, y, z, w) of a rotation matrix, w >= 0 (of the two
    quaternions of a rotation, the one a ROS message conventionally carries); pinocchio's
    conversion, normalised."""
    q = np.asarray(pin.Quaternion(np.asarray(R, dtype=float)).coeffs(), dtype=float)
    q = q / np.linalg.norm(q)
    if q[3] < 0:
        q = -q
    x, y, z, w = (float(v) for v in q)
    return x, y, z, w


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> Matrix:
    """Returns R = Rz(yaw) Ry(pitch) Rx(roll) (rad), the URDF's fixed-axis rpy (pinocchio's
    ``rpy.rpyToMatrix``)."""
    return np.asarray(pin.rpy.rpyToMatrix(float(roll), float(pitch), float(yaw)))


def matrix_to_rpy(R: Matrix) -> Vector:
    """Returns (roll, pitch, yaw) (rad, URDF convention, pitch in [-pi/2, pi/2]) of a rotation
    matrix (scipy's extrinsic ``"xyz"`` Euler angles)."""
    return np.asarray(Rotation.from_matrix(R).as_euler("xyz"))


def xyzw_to_wxyz(q: Sequence[float] | Vector) -> Vector:
    """Returns a quaternion (x, y, z, w) in MuJoCo's and pinocchio's constructor order
    (w, x, y, z)."""
    x, y, z, w = q
    return np.array([w, x, y, z], dtype=float)


def wxyz_to_xyzw(q: Sequence[float] | Vector) -> Vector:
    """Returns a quaternion (w, x, y, z) in the package's order (x, y, z, w)."""
    w, x, y, z = q
    return np.array([x, y, z, w], dtype=float)


def quat_z_onto(d: Vector) -> Vector:
    """Returns the unit quaternion (w, x, y, z: MuJoCo's order) of the shortest rotation that
    turns the z axis onto the unit vector ``d`` (a half turn about x when ``d`` is -z)."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, d))
    if c < -1 + 1e-12:
        return np.array([0.0, 1.0, 0.0, 0.0])
    axis = np.cross(z, d)
    q = np.array([1.0 + c, *axis])
    return np.asarray(q / np.linalg.norm(q))
