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
from typing import Dict, Optional, Sequence, Union

import numpy as np
import pinocchio as pin

from .exceptions import FrameNotFound, JointNotFound, ModelError

GRAVITY = 9.81


def _joint_kind(shortname: str) -> Optional[str]:
    if "RevoluteUnbounded" in shortname or shortname.startswith("JointModelRUB"):
        return "continuous"
    if shortname.startswith("JointModelR"):
        return "revolute"
    if shortname.startswith("JointModelP") and "Planar" not in shortname:
        return "prismatic"
    return None


def _read_urdf(urdf: str) -> str:
    if not isinstance(urdf, str) or not urdf.strip():
        raise ModelError(f"urdf must be a file path or URDF XML string, got {urdf!r}")
    if urdf.lstrip().startswith("<"):
        return urdf
    if not os.path.isfile(urdf):
        raise ModelError(f"URDF file {urdf!r} does not exist")
    with open(urdf, "r", encoding="utf-8") as f:
        return f.read()


class RobotModel:
    """A robot reduced to its free joints. Build it with ``RobotModel.from_urdf``."""

    def __init__(
        self,
        pin_model,
        urdf_xml,
        tcp_frame,
        base_frame,
        locked_joints,
        gravity,
        payload_mass,
        payload_com,
        lower,
        upper,
        effort_limit,
    ):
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
        self.tcp_id = m.getFrameId(tcp_frame)
        self.base_id = m.getFrameId(base_frame)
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
        payload_com: Sequence[float] = (0.0, 0.0, 0.0),
        effort_limits: Union[None, Dict[str, float], Sequence[float]] = None,
        position_limits: Union[None, Dict[str, Sequence[float]], Sequence] = None,
        srdf: Optional[str] = None,
        package_dirs: Sequence[str] = (),
        urdf_dir: Optional[str] = None,
    ) -> "RobotModel":
        """Build the model. ``urdf`` is a file path or an XML string (starts with ``<``).
        ``srdf`` (XML or a path), ``package_dirs`` and ``urdf_dir`` (the folder relative mesh
        paths are relative to; default the URDF file's folder, none for XML text) are for the
        collision model (``collision_model()``, built on first use; meshes:
        ``loadopt_ros.collision.mesh_paths``)."""
        xml = _read_urdf(urdf)
        try:
            full = pin.buildModelFromXML(xml)
        except Exception as exc:  # pinocchio raises ValueError/RuntimeError on bad XML
            raise ModelError(f"the URDF could not be parsed: {exc}") from None
        locked_joints = dict(locked_joints or {})
        all_joints = [full.names[j] for j in range(1, full.njoints)]
        q_ref = pin.neutral(full)
        lock_ids = []
        for name, value in locked_joints.items():
            if not full.existJointName(name):
                raise JointNotFound(
                    f"locked joint {name!r} is not a joint of the robot; joints are {all_joints}"
                )
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ModelError(
                    f"locked joint {name!r} value {value!r} is not a number"
                ) from None
            if not np.isfinite(value):
                raise ModelError(f"locked joint {name!r} value {value} is not finite")
            jid = full.getJointId(name)
            jm = full.joints[jid]
            kind = _joint_kind(jm.shortname())
            if kind is None:
                raise ModelError(f"locked joint {name!r} has unsupported type {jm.shortname()}")
            if jm.nq == 2:
                q_ref[jm.idx_q : jm.idx_q + 2] = [np.cos(value), np.sin(value)]
            else:
                q_ref[jm.idx_q] = value
            lock_ids.append(jid)
        model = pin.buildReducedModel(full, sorted(lock_ids), q_ref) if lock_ids else full
        for j in range(1, model.njoints):
            if _joint_kind(model.joints[j].shortname()) is None or model.joints[j].nv != 1:
                raise ModelError(
                    f"joint {model.names[j]!r} ({model.joints[j].shortname()}) is not revolute, "
                    f"continuous or prismatic; lock it (locked_joints) to use this URDF"
                )
        if model.njoints <= 1:
            raise ModelError(f"the robot has no free joints (locked: {sorted(locked_joints)})")
        frames = [f.name for f in model.frames]
        if not isinstance(tcp_frame, str) or not model.existFrame(tcp_frame):
            raise FrameNotFound(
                f"tcp_frame {tcp_frame!r} is not a frame of the robot; frames are {frames}"
            )
        if base_frame is None:
            base_frame = model.frames[1].name if len(model.frames) > 1 else "universe"
        if not isinstance(base_frame, str) or not model.existFrame(base_frame):
            raise FrameNotFound(
                f"base_frame {base_frame!r} is not a frame of the robot; frames are {frames}"
            )
        if model.frames[model.getFrameId(base_frame)].parentJoint != 0:
            raise ModelError(
                f"base_frame {base_frame!r} moves with the free joints; choose a fixed frame "
                f"(or lock the joints below it)"
            )
        # payload: a point mass on the TCP's parent body
        try:
            payload_mass = float(payload_mass)
            payload_com = np.asarray(payload_com, dtype=float).ravel()
        except (TypeError, ValueError):
            raise ModelError(
                f"payload must be a mass and a 3-vector com, got {payload_mass!r}, {payload_com!r}"
            ) from None
        if not np.isfinite(payload_mass) or payload_mass < 0:
            raise ModelError(f"payload mass {payload_mass} must be finite and >= 0")
        if payload_com.size != 3 or not np.all(np.isfinite(payload_com)):
            raise ModelError(
                f"payload com {list(payload_com)} must be 3 finite values (m, TCP frame)"
            )
        if payload_mass > 0:
            frame = model.frames[model.getFrameId(tcp_frame)]
            lever = frame.placement.act(payload_com)
            model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + pin.Inertia(
                payload_mass, lever, np.zeros((3, 3))
            )
        model.gravity = pin.Motion(np.array([0, 0, -GRAVITY if gravity else 0.0, 0, 0, 0]))
        names = [model.names[j] for j in range(1, model.njoints)]
        kinds = [_joint_kind(model.joints[j].shortname()) for j in range(1, model.njoints)]
        lower = np.empty(len(names))
        upper = np.empty(len(names))
        effort = np.empty(len(names))
        for i, j in enumerate(range(1, model.njoints)):
            jm = model.joints[j]
            if kinds[i] == "continuous":
                lower[i], upper[i] = -np.inf, np.inf
            else:
                lower[i] = model.lowerPositionLimit[jm.idx_q]
                upper[i] = model.upperPositionLimit[jm.idx_q]
            e = model.effortLimit[jm.idx_v]
            effort[i] = np.inf if (not np.isfinite(e) or e <= 0) else e
        if effort_limits is not None:
            for i, v in _overrides(effort_limits, names, "effort_limits").items():
                try:
                    v = float(v)
                except (TypeError, ValueError):
                    raise ModelError(
                        f"effort_limits[{names[i]!r}] = {v!r} is not a number"
                    ) from None
                if not v > 0:
                    raise ModelError(f"effort_limits[{names[i]!r}] = {v} must be > 0")
                effort[i] = v
        if position_limits is not None:
            for i, v in _overrides(position_limits, names, "position_limits").items():
                try:
                    lo, hi = (float(x) for x in v)
                except (TypeError, ValueError):
                    raise ModelError(
                        f"position_limits[{names[i]!r}] = {v!r} must be [lower, upper]"
                    ) from None
                if not lo < hi:
                    raise ModelError(
                        f"position_limits[{names[i]!r}] = [{lo}, {hi}]: lower must be < upper"
                    )
                lower[i], upper[i] = lo, hi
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
        if urdf_dir is None and not urdf.lstrip().startswith("<"):
            urdf_dir = os.path.dirname(os.path.abspath(urdf))
        out.urdf_dir = urdf_dir
        out.srdf, out.package_dirs = srdf, tuple(package_dirs)
        if srdf is not None:
            from .collision import read_srdf

            read_srdf(srdf)  # a bad SRDF is an error when the model is built, not at a solve
        return out

    # ------------------------------------------------------------------ collision geometry
    urdf_dir: Optional[str] = None  # the URDF file's folder (meshes, package:// lookup)
    srdf: Optional[str] = None  # SRDF XML or path: disabled collision pairs
    package_dirs: tuple = ()
    _collision = False  # not built yet

    def collision_model(self):
        """The ``collision.CollisionModel`` (None: no ``<collision>`` elements), built on the
        first call and kept; a ModelError (a missing mesh, a bad SRDF) is kept and raised again
        at every call."""
        if self._collision is False:
            from .collision import CollisionModel

            try:
                self._collision = CollisionModel.build(self, self.srdf, self.package_dirs)
            except ModelError as exc:
                self._collision = exc
        if isinstance(self._collision, ModelError):
            raise ModelError(str(self._collision))
        return self._collision

    # ------------------------------------------------------------------ configuration
    def to_pinocchio(self, q) -> np.ndarray:
        """Our q (one value per free joint) -> pinocchio configuration vector."""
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

    def from_pinocchio(self, qp) -> np.ndarray:
        q = np.empty(self.nq)
        for i, iq in enumerate(self._idx_q):
            q[i] = np.arctan2(qp[iq + 1], qp[iq]) if self.continuous[i] else qp[iq]
        return q

    def check_q(self, q, name="q") -> np.ndarray:
        q = np.asarray(q, dtype=float).ravel()
        if q.size != self.nq:
            from .exceptions import InvalidTask

            raise InvalidTask(
                f"{name} has {q.size} values, the model has {self.nq} free joints "
                f"{self.joint_names}"
            )
        return q

    def neutral(self) -> np.ndarray:
        """Mid-range of finite limits, 0 where a limit is infinite."""
        lo, hi = self.lower, self.upper
        mid = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
        return mid

    # ------------------------------------------------------------------ kinematics
    def frame_pose(self, q, frame: str):
        """Pose of ``frame`` in the base frame: (position (3,) m, quaternion (4,) x y z w)."""
        m = self.pin_model
        if not m.existFrame(frame):
            raise FrameNotFound(
                f"frame {frame!r} is not a frame of the robot; frames are "
                f"{[f.name for f in m.frames]}"
            )
        pin.framesForwardKinematics(m, self.data, self.to_pinocchio(self.check_q(q)))
        bMf = self.oMb.actInv(self.data.oMf[m.getFrameId(frame)])
        quat = pin.Quaternion(bMf.rotation).coeffs()  # x y z w
        return bMf.translation.copy(), np.array(quat)

    def tcp_pose(self, q):
        return self.frame_pose(q, self.tcp_frame)

    def kinematics(self, q):
        """(p, R, J) of the TCP: position and rotation in base axes, and the 6 x n Jacobian
        LOCAL_WORLD_ALIGNED rotated into base axes ([linear; angular])."""
        m, d = self.pin_model, self.data
        qp = self.to_pinocchio(q)
        pin.computeJointJacobians(m, d, qp)
        oMf = pin.updateFramePlacement(m, d, self.tcp_id)
        J = pin.getFrameJacobian(m, d, self.tcp_id, pin.LOCAL_WORLD_ALIGNED)
        if self.base_is_root:
            return oMf.translation.copy(), oMf.rotation.copy(), J
        Rb = self.R_base
        p = Rb.T @ (oMf.translation - self.oMb.translation)
        R = Rb.T @ oMf.rotation
        Jb = np.empty_like(J)
        Jb[:3] = Rb.T @ J[:3]
        Jb[3:] = Rb.T @ J[3:]
        return p, R, Jb

    def fk(self, q):
        """(p, R) of the TCP in the base frame (no Jacobian)."""
        m, d = self.pin_model, self.data
        pin.forwardKinematics(m, d, self.to_pinocchio(q))
        oMf = pin.updateFramePlacement(m, d, self.tcp_id)
        if self.base_is_root:
            return oMf.translation.copy(), oMf.rotation.copy()
        Rb = self.R_base
        return Rb.T @ (oMf.translation - self.oMb.translation), Rb.T @ oMf.rotation

    def wrap(self, q) -> np.ndarray:
        """Continuous joints wrapped to (-pi, pi]."""
        q = np.array(q, dtype=float)
        q[self.continuous] = np.arctan2(np.sin(q[self.continuous]), np.cos(q[self.continuous]))
        return q

    def __repr__(self):
        return (
            f"RobotModel({len(self.joint_names)} free joints {self.joint_names}, "
            f"tcp={self.tcp_frame!r}, "
            f"base={self.base_frame!r})"
        )


def _overrides(values, names, what) -> Dict[int, object]:
    """dict name -> value or a sequence in model order -> {index: value}."""
    if isinstance(values, dict):
        out = {}
        for name, v in values.items():
            if name not in names:
                raise JointNotFound(
                    f"{what}: {name!r} is not a free joint; free joints are {names}"
                )
            out[names.index(name)] = v
        return out
    values = list(values)
    if len(values) != len(names):
        raise ModelError(
            f"{what} has {len(values)} values, the model has {len(names)} free joints {names}"
        )
    return dict(enumerate(values))
