"""The robot model: a URDF reduced to its free joints, with payload, gravity switch and limits.

``RobotModel`` wraps a pinocchio model built from a URDF (file path or XML string).

- Locked joints (name -> value, rad or m) are reduced away with ``pinocchio.buildReducedModel``;
  what remains are the *free joints*, in model (URDF tree) order. ``q`` always means the free
  joints in that order, one value per joint: a continuous joint is ONE angle (rad) here even though
  pinocchio stores it as (cos, sin); the conversion is ``to_pinocchio`` / ``from_pinocchio``.
  Only revolute, continuous and prismatic joints may stay free (others raise ``ModelError``).
- Base frame: ``base_frame`` (default the URDF root link). It must not move with the free joints.
  Every pose, vector and Jacobian this package returns is in base-frame axes (see task.py).
- Payload: a point mass ``payload_mass`` (kg) at ``payload_com`` (m, in the TCP frame), rigidly
  attached to the TCP's parent body; it enters the gravity loads G(q).
- Gravity: ``gravity=False`` sets g = 0 (G(q) = 0); otherwise g = (0, 0, -9.81) m/s^2 in the URDF
  root (world) frame.
- Position limits: from the URDF, overridable (``position_limits``). Continuous joints have
  infinite limits. Effort limits ``effort_limit`` (N m revolute, N prismatic): from the URDF,
  overridable (``effort_limits``). A missing (continuous joint without ``<limit>``) or zero URDF
  effort limit means "unknown" and is stored as ``inf``: such a joint never counts as exceeding its
  limit, its utilisation is reported as NaN, and the ``max`` / ``force`` objectives refuse to run
  with it weighted (give an override or weight it 0).
"""

import os
from typing import Any, Dict, Literal, NamedTuple, Optional, Sequence, Union

import numpy as np
import pinocchio as pin

from . import joints, model_build
from .arrays import ArrayLike, Matrix, Vector
from .collision.geometry import CollisionModel
from .collision.srdf import read_srdf
from .exceptions import FrameNotFound, ModelError
from .frame_ids import frame_id
from .model_build import joint_kind as _joint_kind


class FramePose(NamedTuple):
    """A frame's pose in the base frame (a tuple: ``p, quat = ...``)."""

    position: Vector  # (3; m)
    orientation: Vector  # unit quaternion (4; x y z w)


class Placement(NamedTuple):
    """The TCP placement in the base frame (a tuple: ``p, R = ...``)."""

    p: Vector  # position (3; m)
    R: Matrix  # rotation (3 x 3)


class Kinematics(NamedTuple):
    """The TCP placement and Jacobian in base axes (a tuple: ``p, R, J = ...``)."""

    p: Vector  # position (3; m)
    R: Matrix  # rotation (3 x 3)
    J: Matrix  # [linear; angular] (6 x n), LOCAL_WORLD_ALIGNED rotated into base axes


GRAVITY = 9.81


class RobotModel:
    """A robot reduced to its free joints. Build it with ``RobotModel.from_urdf``."""

    def __init__(
        self,
        pin_model: Any,
        urdf_xml: str,
        tcp_frame: str,
        base_frame: str,
        locked_joints: Dict[str, float],
        gravity: bool,
        payload_mass: float,
        payload_com: Sequence[float],
        lower: ArrayLike,
        upper: ArrayLike,
        effort_limit: ArrayLike,
    ) -> None:
        self.pin_model = pin_model
        self.data = pin_model.createData()
        self.urdf_xml = urdf_xml
        self.tcp_frame = tcp_frame
        self.base_frame = base_frame
        self.locked_joints = dict(locked_joints)
        self.gravity = bool(gravity)
        self.payload_mass = float(payload_mass)
        self.payload_com = tuple(float(c) for c in payload_com)
        m = pin_model
        self.joint_names = [m.names[j] for j in range(1, m.njoints)]
        self.joint_types = [_joint_kind(m.joints[j].shortname()) for j in range(1, m.njoints)]
        self.nq = len(self.joint_names)
        self._idx_q = np.array([m.joints[j].idx_q for j in range(1, m.njoints)], dtype=int)
        self.continuous = np.array([t == "continuous" for t in self.joint_types], dtype=bool)
        self.plain_layout = (
            (not np.any(self.continuous))
            and np.array_equal(self._idx_q, np.arange(self.nq))
            and pin_model.nq == self.nq
        )
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.effort_limit = np.asarray(effort_limit, dtype=float)
        # bounded | multi_turn | continuous by the URDF limits (loadopt_ros.joints)
        self.joint_classes = joints.classify(self.joint_types, self.lower, self.upper)
        self.multi_turn = joints.mask(self.joint_classes, joints.JointClass.MULTI_TURN)
        self.tcp_id = frame_id(m, tcp_frame)
        self.base_id = frame_id(m, base_frame)
        # base pose in the world (root) frame; constant because base_frame is fixed
        pin.framesForwardKinematics(m, self.data, pin.neutral(m))
        self.oMb = self.data.oMf[self.base_id].copy()
        self.R_base = self.oMb.rotation.copy()  # world <- base
        self.base_is_root = bool(
            np.allclose(self.R_base, np.eye(3), atol=0, rtol=0)
            and not np.any(self.oMb.translation)
        )
        # ancestor[i, k] = 1 if free joint k is a strict ancestor of free joint i
        self.ancestor = np.zeros((self.nq, self.nq))
        for j in range(1, m.njoints):
            for k in m.supports[j]:
                if 0 < k < j:
                    self.ancestor[j - 1, k - 1] = 1.0

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(
        cls,
        urdf: str,
        tcp_frame: str,
        base_frame: Optional[str] = None,
        locked_joints: Optional[Dict[str, float]] = None,
        gravity: bool = True,
        payload_mass: float = 0.0,
        payload_com: Union[Sequence[float], Vector] = (0.0, 0.0, 0.0),
        effort_limits: Union[None, Dict[str, float], Sequence[float]] = None,
        position_limits: Union[None, Dict[str, Sequence[float]], Sequence] = None,
        srdf: Optional[str] = None,
        package_dirs: Sequence[str] = (),
        urdf_dir: Optional[str] = None,
        group: Optional[str] = None,
        held_values: Optional[Dict[str, float]] = None,
    ) -> "RobotModel":
        """Build the model. ``urdf`` is a file path or an XML string (starts with ``<``).
        ``srdf`` (XML or a path), ``package_dirs`` and ``urdf_dir`` (the folder relative mesh
        paths are relative to; default the URDF file's folder, none for XML text) are for the
        collision model (``collision_model()``, built on first use; meshes:
        ``loadopt_ros.collision.mesh_paths``).
        Free joints (``loadopt_ros.groups``): the chain from ``base_frame`` to ``tcp_frame``,
        or the SRDF planning group ``group``, minus ``locked_joints``; every other joint is held
        at ``held_values[name]`` (rad | m) if given, else at 0 clipped into its limits
        (``held_joints`` says which and where)."""
        xml, full = model_build.parse_urdf(urdf)
        locked_joints = dict(locked_joints or {})
        q_ref, lock_ids = model_build.locked_reference(full, locked_joints)
        held = model_build.held_joints(
            full, tcp_frame, base_frame, group, srdf, held_values, locked_joints
        )
        model_build.hold_joints(full, held, q_ref, lock_ids)
        model = model_build.reduce_model(full, lock_ids, q_ref, locked_joints)
        base_frame = model_build.checked_frames(model, tcp_frame, base_frame)
        payload_mass, payload_com = model_build.add_payload(
            model, tcp_frame, payload_mass, payload_com
        )
        model.gravity = pin.Motion(np.array([0, 0, -GRAVITY if gravity else 0.0, 0, 0, 0]))
        names, lower, upper, effort = model_build.joint_limits(
            model, effort_limits, position_limits
        )
        out = cls(
            model,
            xml,
            tcp_frame,
            base_frame,
            locked_joints,
            gravity,
            payload_mass,
            tuple(payload_com),
            lower,
            upper,
            effort,
        )
        out.held_joints, out.group = held, group or None
        out.build_args = dict(  # what reselect builds another joint selection from
            urdf=xml, tcp_frame=tcp_frame, base_frame=base_frame, locked_joints=locked_joints,
            gravity=gravity, payload_mass=payload_mass, payload_com=tuple(payload_com),
            srdf=srdf, package_dirs=tuple(package_dirs),
            effort=dict(zip(names, effort)), position=dict(zip(names, zip(lower, upper))),
        )  # fmt: skip
        if urdf_dir is None and not urdf.lstrip().startswith("<"):
            urdf_dir = os.path.dirname(os.path.abspath(urdf))
        out.urdf_dir = urdf_dir
        out.srdf, out.package_dirs = srdf, tuple(package_dirs)
        if srdf is not None:
            read_srdf(srdf)  # a bad SRDF is an error when the model is built, not at a solve
        return out

    # ------------------------------------------------------------------ joint selection
    held_joints: Dict[str, float] = {}  # off the chain / group, held at these values (rad | m)
    group: Optional[str] = None  # the SRDF planning group the free joints come from (None: chain)

    def reselect(
        self, group: Optional[str] = None, held_values: Optional[Dict[str, float]] = None
    ) -> "RobotModel":
        """Returns a model like this one (same URDF, frames, locked joints, payload, SRDF, effort
        and position limits of the joints both have) with the free joints of ``group`` (None: the
        chain, ``loadopt_ros.groups``) and the joints off it held at ``held_values`` (rad | m;
        else 0 clipped into the limits)."""
        a = dict(self.build_args)
        effort, position = a.pop("effort"), a.pop("position")
        out = RobotModel.from_urdf(**a, group=group, held_values=held_values)
        out.urdf_dir = self.urdf_dir  # meshes relative to the URDF's folder
        for i, name in enumerate(out.joint_names):
            if name in effort:
                out.effort_limit[i] = effort[name]
            if name in position:
                out.lower[i], out.upper[i] = position[name]
        out.joint_classes = joints.classify(out.joint_types, out.lower, out.upper)
        out.multi_turn = joints.mask(out.joint_classes, joints.JointClass.MULTI_TURN)
        return out

    # ------------------------------------------------------------------ collision geometry
    urdf_dir: Optional[str] = None  # the URDF file's folder (meshes, package:// lookup)
    srdf: Optional[str] = None  # SRDF XML or path: disabled collision pairs
    package_dirs: tuple = ()
    _collision: Union[Literal[False], CollisionModel, None, ModelError] = False  # not built yet
    # set by from_urdf: what reselect builds another joint selection from
    build_args: Dict[str, Any]

    def collision_model(self) -> Optional[CollisionModel]:
        """Returns the ``collision.CollisionModel`` (None: no ``<collision>`` elements), built on
        the first call and kept; a ModelError (a missing mesh, a bad SRDF) is kept and raised again
        at every call."""
        if self._collision is False:
            try:
                self._collision = CollisionModel.build(self, self.srdf, self.package_dirs)
            except ModelError as exc:
                self._collision = exc
        if isinstance(self._collision, ModelError):
            raise ModelError(str(self._collision))
        assert self._collision is not False
        return self._collision

    # ------------------------------------------------------------------ configuration
    def to_pinocchio(self, q: ArrayLike) -> Vector:
        """Returns the pinocchio configuration vector (nq; rad | m, cos/sin of continuous joints)
        of our q (one value per free joint, rad | m)."""
        q = np.asarray(q, dtype=float)
        if self.plain_layout:
            return q.copy()
        qp = np.empty(self.pin_model.nq)
        for i, iq in enumerate(self._idx_q):
            if self.continuous[i]:
                qp[iq], qp[iq + 1] = np.cos(q[i]), np.sin(q[i])
            else:
                qp[iq] = q[i]
        return qp

    def from_pinocchio(self, qp: Vector) -> Vector:
        """Returns our q (n; rad | m) of a pinocchio configuration vector."""
        q = np.empty(self.nq)
        for i, iq in enumerate(self._idx_q):
            q[i] = np.arctan2(qp[iq + 1], qp[iq]) if self.continuous[i] else qp[iq]
        return q

    def check_q(self, q: ArrayLike, name: str = "q") -> Vector:
        """Returns q as a float vector (n; rad | m); InvalidTask naming ``name`` if not n
        values."""
        q = np.asarray(q, dtype=float).ravel()
        if q.size != self.nq:
            from .exceptions import InvalidTask

            raise InvalidTask(
                f"{name} has {q.size} values, the model has {self.nq} free joints "
                f"{self.joint_names}"
            )
        return q

    def neutral(self) -> Vector:
        """Returns the mid-range (n; rad | m) of finite limits, 0 where a limit is infinite."""
        lo, hi = self.lower, self.upper
        fin = np.isfinite(lo) & np.isfinite(hi)
        return 0.5 * (np.where(fin, lo, 0.0) + np.where(fin, hi, 0.0))  # no inf - inf

    # ------------------------------------------------------------------ kinematics
    def frame_pose(self, q: ArrayLike, frame: str) -> FramePose:
        """Returns the ``FramePose`` of ``frame`` in the base frame: (position (3,) m, quaternion
        (4,) x y z w)."""
        m = self.pin_model
        if not m.existFrame(frame):
            raise FrameNotFound(
                f"frame {frame!r} is not a frame of the robot; frames are "
                f"{[f.name for f in m.frames]}"
            )
        pin.framesForwardKinematics(m, self.data, self.to_pinocchio(self.check_q(q)))
        bMf = self.oMb.actInv(self.data.oMf[frame_id(m, frame)])
        quat = pin.Quaternion(bMf.rotation).coeffs()  # x y z w
        return FramePose(bMf.translation.copy(), np.array(quat))

    def tcp_pose(self, q: ArrayLike) -> FramePose:
        """Returns the TCP's ``FramePose`` (position m, quaternion x y z w) in the base frame."""
        return self.frame_pose(q, self.tcp_frame)

    def kinematics(self, q: ArrayLike) -> Kinematics:
        """Returns ``Kinematics`` (p (m), R, J) of the TCP: position and rotation in base axes, and
        the 6 x n Jacobian LOCAL_WORLD_ALIGNED rotated into base axes ([linear; angular])."""
        m, d = self.pin_model, self.data
        qp = self.to_pinocchio(q)
        pin.computeJointJacobians(m, d, qp)
        oMf = pin.updateFramePlacement(m, d, self.tcp_id)
        J = pin.getFrameJacobian(m, d, self.tcp_id, pin.LOCAL_WORLD_ALIGNED)
        if self.base_is_root:
            return Kinematics(oMf.translation.copy(), oMf.rotation.copy(), J)
        Rb = self.R_base
        p = Rb.T @ (oMf.translation - self.oMb.translation)
        R = Rb.T @ oMf.rotation
        Jb = np.empty_like(J)
        Jb[:3] = Rb.T @ J[:3]
        Jb[3:] = Rb.T @ J[3:]
        return Kinematics(p, R, Jb)

    def fk(self, q: ArrayLike) -> Placement:
        """Returns the ``Placement`` (p (m), R) of the TCP in the base frame (no Jacobian)."""
        m, d = self.pin_model, self.data
        pin.forwardKinematics(m, d, self.to_pinocchio(q))
        oMf = pin.updateFramePlacement(m, d, self.tcp_id)
        if self.base_is_root:
            return Placement(oMf.translation.copy(), oMf.rotation.copy())
        Rb = self.R_base
        return Placement(Rb.T @ (oMf.translation - self.oMb.translation), Rb.T @ oMf.rotation)

    def wrap(self, q: ArrayLike) -> Vector:
        """Returns q (rad | m) with the continuous joints wrapped to (-pi, pi]."""
        q = np.array(q, dtype=float)
        q[self.continuous] = np.arctan2(np.sin(q[self.continuous]), np.cos(q[self.continuous]))
        return q

    def __repr__(self) -> str:
        return (
            f"RobotModel({len(self.joint_names)} free joints {self.joint_names}, "
            f"tcp={self.tcp_frame!r}, "
            f"base={self.base_frame!r})"
        )
