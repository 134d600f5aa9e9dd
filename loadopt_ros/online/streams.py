"""The input streams of a follow session as plain values, and their conversion to the solver's
conventions (task.py, statics.py).

- ``PoseInput``: the commanded TCP pose in ``frame`` ("" = the model's base frame, or any frame of
  the model that does not move with the free joints: a target fixed in the cell). Position m,
  orientation a quaternion x y z w (normalised here when its norm is within ``QUAT_SLACK`` of 1).
- ``WrenchInput``: a wrench [F; M] (N, N m) in the axes of ``frame``, moment about that frame's
  origin ("" = the base frame, moment about the TCP). ``frame`` may move with the robot (a
  force/torque sensor in the flange or the TCP frame): it is placed at the configuration the
  cycle starts from.

Sign (the one place it is written for the follow mode): a force/torque sensor between flange
and tool reports, with the tool's weight compensated, the wrench the ENVIRONMENT exerts on the
tool (pressing down on a table with 20 N reads +20 N up). The solver's w is the wrench the tool
exerts on the environment, base axes, about the TCP (statics.py). So, with R, p the sensor frame
in the base frame and p_tcp the TCP position:

    w = sign * [R F;  R M + (p - p_tcp) x (R F)],   sign = -1 for a sensor (``measured=True``,
                                                    the default), +1 when the stream already
                                                    carries the wrench the tool exerts

(the moment about the TCP of a force F acting at p is M + (p - p_tcp) x F).
"""

from typing import TYPE_CHECKING, NamedTuple, Sequence, Tuple

import functools
import math

import numpy as np
import pinocchio as pin

from .. import rules
from ..arrays import ArrayLike

if TYPE_CHECKING:
    from ..model import RobotModel

QUAT_SLACK = 1e-2  # |norm - 1| normalised (a stream: wider than rules.QUATERNION_TOLERANCE)
# beyond these a stream value is no physical reading for an arm (the cycle holds, saying so)
NEAR = 0.99  # a squared norm below NEAR x bound^2 is within the bound without its root
MAX_FORCE = 1e5  # N
MAX_TORQUE = 1e5  # N m
MAX_POSITION = 1e3  # m from the frame's origin


class PoseInput(NamedTuple):
    frame: str
    position: Tuple[float, ...]  # m: x y z
    orientation: Tuple[float, ...]  # x y z w
    time: float  # s, when it arrived (the session's clock)


class WrenchInput(NamedTuple):
    frame: str
    force: Tuple[float, ...]  # N: x y z
    torque: Tuple[float, ...]  # N m: x y z, about the frame's origin
    time: float  # s, when it arrived


class StreamError(ValueError):
    """A stream value the cycle cannot use; the message says which and why."""


def _frame_id(model: "RobotModel", frame: str, what: str) -> int:
    m = model.pin_model
    kinds = (pin.FrameType.BODY, pin.FrameType.OP_FRAME)
    if frame in ("", model.base_frame):
        return -1
    if not m.existFrame(frame) or m.frames[m.getFrameId(frame)].type not in kinds:
        names = [f.name for f in m.frames if f.type in kinds and f.name != "universe"]
        raise StreamError(
            f"{what} frame {frame[:64]!r} is not a frame of the model (TF is not consulted); "
            f"use '' or {model.base_frame!r}, or one of {names[:8]}"
        )
    return m.getFrameId(frame)


def _finite(what: str, values: ArrayLike, bound: float = np.inf, unit: str = "") -> np.ndarray:
    arr = np.array(values, dtype=float)
    if arr.ndim != 1:
        arr = arr.ravel()
    sq = float(arr.dot(arr))  # np.linalg.norm's own formula for a vector, squared
    if not math.isfinite(sq):  # a value not finite, or finite ones whose squares overflow
        finite = np.isfinite(arr)
        if not finite.all():
            bad = int(np.flatnonzero(~finite)[0])
            raise StreamError(f"{what}[{bad}] is {arr[bad]}: every value must be finite")
    if sq < NEAR * bound * bound:  # far inside the bound (the usual case): no square root
        return arr
    norm = math.sqrt(sq)
    if norm > bound:
        raise StreamError(
            f"{what} {arr.tolist()} has the norm {norm:.4g} {unit} > {bound:g} {unit}: not a "
            "physical value for an arm"
        )
    return arr


def pose_in_base(model: "RobotModel", pose: PoseInput) -> Tuple[np.ndarray, np.ndarray]:
    """(position m, quaternion x y z w) of the commanded pose in the base frame; StreamError for
    a non-finite value, a bad quaternion, a frame not in the model or one that moves."""
    p = _finite("pose.position", pose.position, MAX_POSITION, "m")
    quat = _finite("pose.orientation", pose.orientation)
    norm = math.sqrt(float(quat.dot(quat)))  # rules.quaternion_norm's value, bit for bit
    if not rules.is_unit_norm(norm, QUAT_SLACK):
        raise StreamError(
            f"pose.orientation {quat.tolist()} is not a unit quaternion ({norm:.4g})"
        )
    quat = quat / norm
    fid = _frame_id(model, pose.frame, "pose")
    if fid < 0:
        return p, quat
    m = model.pin_model
    if m.frames[fid].parentJoint != 0:
        raise StreamError(
            f"pose frame {pose.frame!r} moves with the robot's joints: a commanded pose must be "
            "given in a frame fixed to the base"
        )
    fp, fq = model.frame_pose(model.neutral(), pose.frame)
    R = pin.Quaternion(np.asarray(fq)).toRotationMatrix()
    Rq = R @ pin.Quaternion(quat).toRotationMatrix()
    return R @ p + fp, np.array(pin.Quaternion(Rq).coeffs())


def tool_wrench(
    model: "RobotModel", q: ArrayLike, wrench: WrenchInput, measured: bool = True
) -> np.ndarray:
    """w (6: N, N m; base axes, about the TCP, exerted by the tool) from a wrench stream value at
    configuration q (the module docstring's formula); StreamError for a bad value or frame."""
    F = _finite("wrench.force", wrench.force, MAX_FORCE, "N")
    M = _finite("wrench.torque", wrench.torque, MAX_TORQUE, "N m")
    sign = -1.0 if measured else 1.0
    fid = _frame_id(model, wrench.frame, "wrench")
    if fid < 0:
        return sign * np.concatenate((F, M))
    p, quat = model.frame_pose(q, wrench.frame)
    R = pin.Quaternion(np.asarray(quat)).toRotationMatrix()
    p_tcp, _ = model.frame_pose(q, model.tcp_frame)
    Fb = R @ F
    Mb = R @ M + np.cross(p - p_tcp, Fb)
    return sign * np.concatenate((Fb, Mb))


def joint_positions(
    names: Sequence[str], positions: Sequence[float], joint_names: Sequence[str]
) -> np.ndarray:
    """The free joints' positions (model order) from a joint_states (names, positions);
    StreamError naming a missing joint or a non-finite value."""
    if len(positions) < len(names):
        raise StreamError(f"joint_states has {len(names)} names and {len(positions)} positions")
    q = np.array(positions, dtype=float)[_order(tuple(names), tuple(joint_names))]
    if not math.isfinite(float(q.dot(q))):  # else every position is finite
        bad = np.flatnonzero(~np.isfinite(q))
        if bad.size:
            name = joint_names[int(bad[0])]
            raise StreamError(f"joint_states position of {name!r} is {q[bad[0]]}")
    return q


@functools.lru_cache(maxsize=16)
def _order(names: Tuple[str, ...], joint_names: Tuple[str, ...]) -> np.ndarray:
    """Where each of ``joint_names`` is among ``names`` (a joint_states' names; the same each
    message, so computed once); StreamError naming the missing joints."""
    index = {n: i for i, n in enumerate(names)}
    missing = [j for j in joint_names if j not in index]
    if missing:
        raise StreamError(f"joint_states lack the joints {missing[:8]}")
    order = np.array([index[j] for j in joint_names], dtype=np.intp)
    order.flags.writeable = False
    return order
