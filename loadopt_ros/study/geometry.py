"""Rigid transforms of a study: base placements and the frame change of poses and wrenches.

Convention (docs/studies.md): a *placement* T_place = (R_p, t_p) is the pose of the robot's base
frame (the model's ``base_frame``) in the *study frame*, the frame in which the study's TCP
positions (m), orientations (quaternion x, y, z, w) and wrenches (N, N m) are given. Each task is
moved into the robot's base frame before it is solved:

    p_base = R_p^T (p_study - t_p)            (m)
    R_base = R_p^T R_study                     (orientation)
    F_base = R_p^T F_study, M_base = R_p^T M_study   (N, N m; moment stays about the TCP origin)

The URDF is never edited. Gravity acts along the model's -z, so with gravity on a placement may
only turn the base about the vertical (yaw); a tilted mount is refused (``StudyError``).
``rpy`` is the URDF convention: fixed axes x, y, z, R = Rz(yaw) Ry(pitch) Rx(roll) (rad).
"""

from typing import NamedTuple, Optional, Tuple

import numpy as np
from scipy.spatial.transform import Rotation

from .. import rules
from ..arrays import ArrayLike, Vector
from ..rotations import matrix_to_rpy
from .errors import StudyError


class Placement(NamedTuple):
    """A named base placement: translation ``xyz`` (m) and rotation ``rotation`` (3 x 3)."""

    name: str
    xyz: np.ndarray
    rotation: np.ndarray

    @property
    def is_identity(self) -> bool:
        return bool(np.all(self.xyz == 0.0) and np.all(self.rotation == np.eye(3)))

    def rpy(self) -> np.ndarray:
        """Roll, pitch, yaw (rad) of the rotation (URDF convention)."""
        return matrix_to_rpy(self.rotation)


IDENTITY = Placement("base", np.zeros(3), np.eye(3))


def rotation_from(
    rpy: Optional[ArrayLike] = None,
    quaternion: Optional[ArrayLike] = None,
    where: str = "placement",
) -> np.ndarray:
    """3 x 3 rotation from ``rpy`` (rad, URDF fixed-axis order) or a unit ``quaternion``
    (x y z w)."""
    if rpy is not None and quaternion is not None:
        raise StudyError(f"{where}: give rpy or quaternion, not both")
    if quaternion is not None:
        q = np.asarray(quaternion, dtype=float)
        n = rules.quaternion_norm(q)
        if not rules.is_unit_norm(n):
            raise StudyError(
                f"{where}.quaternion {q.tolist()} is not a unit quaternion (norm {n:.6g})"
            )
        return Rotation.from_quat(q / n).as_matrix()
    if rpy is None:
        return np.eye(3)
    rpy = np.asarray(rpy, dtype=float)
    if np.all(rpy == 0.0):
        return np.eye(3)
    return Rotation.from_euler("xyz", rpy).as_matrix()


def check_upright(rotation: np.ndarray, where: str) -> None:
    """Refuse a rotation that tilts the base's z axis (gravity is along the model's -z)."""
    tilt = float(np.degrees(np.arccos(np.clip(rotation[2, 2], -1.0, 1.0))))
    if tilt > 1e-6:
        raise StudyError(
            f"{where} tilts the base by {tilt:.3g} deg: with gravity on, a placement "
            f"may only rotate about z (yaw); set robot.gravity false or use "
            f"rpy [0, 0, yaw]"
        )


def to_base(
    placement: Placement, position: ArrayLike, orientation: ArrayLike, wrench: ArrayLike
) -> Tuple[Vector, Vector, Vector]:
    """(position m, quaternion x y z w, wrench N | N m) moved from the study frame into the robot's
    base frame. The identity placement returns the inputs unchanged (bit for bit)."""
    position = np.asarray(position, dtype=float)
    orientation = np.asarray(orientation, dtype=float)
    wrench = np.asarray(wrench, dtype=float)
    if placement.is_identity:
        return position, orientation, wrench
    rt = placement.rotation.T
    p = rt @ (position - placement.xyz)
    q = Rotation.from_matrix(rt @ Rotation.from_quat(orientation).as_matrix()).as_quat()
    w = np.concatenate([rt @ wrench[:3], rt @ wrench[3:]])
    return p, q, w
