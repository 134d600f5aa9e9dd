"""The steps of ``RobotModel.from_urdf`` (``loadopt_ros/model.py`` states the conventions): the
URDF text, the locked and held joints' reference configuration, the reduction and its checks, the
frames, the payload and the joint limits.
"""

import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import pinocchio as pin

from . import groups
from .arrays import Vector
from .exceptions import FrameNotFound, JointNotFound, ModelError
from .frame_ids import frame_id


def joint_kind(shortname: str) -> Optional[str]:
    """ "revolute", "continuous" or "prismatic" for a pinocchio joint model's ``shortname()``,
    None for any other joint type."""
    if "RevoluteUnbounded" in shortname or shortname.startswith("JointModelRUB"):
        return "continuous"
    if shortname.startswith("JointModelR"):
        return "revolute"
    if shortname.startswith("JointModelP") and "Planar" not in shortname:
        return "prismatic"
    return None


def read_urdf(urdf: str) -> str:
    """Returns the URDF XML text of ``urdf`` (a file path or the XML itself), after the size and
    element counts of ``urdf_bounds`` (a file's size before it is read; entity declarations, such
    as an external entity, refused before anything is expanded; joints are not bounded here, the
    node bounds them). Raises ModelError."""
    from .urdf_bounds import count_urdf
    from .urdf_bounds import read_urdf as read_bounded_urdf

    if not isinstance(urdf, str) or not urdf.strip():
        raise ModelError(f"urdf must be a file path or URDF XML string, got {urdf!r}")
    if urdf.lstrip().startswith("<"):
        count_urdf(urdf, "the URDF", 2**31)
        return urdf
    if not os.path.isfile(urdf):
        raise ModelError(f"URDF file {urdf!r} does not exist")
    return read_bounded_urdf(urdf, f"URDF file {urdf!r}", max_joints=2**31)


def parse_urdf(urdf: str) -> Tuple[str, Any]:
    """Returns (URDF XML text, the full pinocchio model) of ``urdf`` (a path or XML). Raises
    ModelError when it cannot be read or parsed."""
    xml = read_urdf(urdf)
    try:
        full = pin.buildModelFromXML(xml)
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError on bad XML
        raise ModelError(f"the URDF could not be parsed: {exc}") from None
    return xml, full


def locked_reference(full: Any, locked_joints: Dict[str, float]) -> Tuple[Vector, List[int]]:
    """Returns (q_ref, lock_ids): the full model's neutral configuration with each locked joint at
    its value (rad | m; (cos, sin) for a continuous joint) and the ids of those joints. Raises
    JointNotFound / ModelError naming a bad joint or value."""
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
            raise ModelError(f"locked joint {name!r} value {value!r} is not a number") from None
        if not np.isfinite(value):
            raise ModelError(f"locked joint {name!r} value {value} is not finite")
        jid = full.getJointId(name)
        jm = full.joints[jid]
        kind = joint_kind(jm.shortname())
        if kind is None:
            raise ModelError(f"locked joint {name!r} has unsupported type {jm.shortname()}")
        if jm.nq == 2:
            q_ref[jm.idx_q : jm.idx_q + 2] = [np.cos(value), np.sin(value)]
        else:
            q_ref[jm.idx_q] = value
        lock_ids.append(jid)
    return q_ref, lock_ids


def hold_joints(full: Any, held: Dict[str, float], q_ref: Vector, lock_ids: List[int]) -> None:
    """Returns None; puts the held joints' values (rad | m) into ``q_ref`` and their ids into
    ``lock_ids``."""
    for name, value in held.items():
        jm = full.joints[full.getJointId(name)]
        if jm.nq == 2:
            q_ref[jm.idx_q : jm.idx_q + 2] = [np.cos(value), np.sin(value)]
        elif jm.nq == 1:
            q_ref[jm.idx_q] = value
        lock_ids.append(full.getJointId(name))


def reduce_model(
    full: Any, lock_ids: List[int], q_ref: Vector, locked_joints: Dict[str, float]
) -> Any:
    """Returns the full model reduced at ``q_ref`` by the joints ``lock_ids`` (the full model
    itself when none). Raises ModelError when a remaining joint is not revolute, continuous or
    prismatic, or when none remains."""
    model = pin.buildReducedModel(full, sorted(lock_ids), q_ref) if lock_ids else full
    for j in range(1, model.njoints):
        if joint_kind(model.joints[j].shortname()) is None or model.joints[j].nv != 1:
            raise ModelError(
                f"joint {model.names[j]!r} ({model.joints[j].shortname()}) is not revolute, "
                f"continuous or prismatic; lock it (locked_joints) to use this URDF"
            )
    if model.njoints <= 1:
        raise ModelError(f"the robot has no free joints (locked: {sorted(locked_joints)})")
    return model


def checked_frames(model: Any, tcp_frame: Any, base_frame: Any) -> str:
    """Returns the base frame's name (``base_frame``, default the model's first frame after the
    universe) once ``tcp_frame`` and it are frames of ``model`` and the base is fixed. Raises
    FrameNotFound / ModelError."""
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
    if model.frames[frame_id(model, base_frame)].parentJoint != 0:
        raise ModelError(
            f"base_frame {base_frame!r} moves with the free joints; choose a fixed frame "
            f"(or lock the joints below it)"
        )
    return base_frame


def add_payload(
    model: Any, tcp_frame: str, payload_mass: Any, payload_com: Any
) -> Tuple[float, Vector]:
    """Adds the payload to ``model`` (a point mass on the TCP's parent body) and returns it as
    (mass in kg, com in m in the TCP frame, a 3-array). Raises ModelError for bad values."""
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
        raise ModelError(f"payload com {list(payload_com)} must be 3 finite values (m, TCP frame)")
    if payload_mass > 0:
        frame = model.frames[frame_id(model, tcp_frame)]
        lever = frame.placement.act(payload_com)
        model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + pin.Inertia(
            payload_mass, lever, np.zeros((3, 3))
        )
    return payload_mass, payload_com


def joint_limits(
    model: Any,
    effort_limits: Union[None, Dict[str, Any], Sequence[Any]],
    position_limits: Union[None, Dict[str, Any], Sequence[Any]],
) -> Tuple[List[str], Vector, Vector, Vector]:
    """Returns (names, lower, upper, effort) of the reduced model's joints: the URDF's position
    limits (rad | m; infinite for continuous joints) and effort limits (N m | N; inf when missing
    or zero), with the ``effort_limits`` and ``position_limits`` overrides applied (a dict by name
    or a sequence in joint order). Raises JointNotFound / ModelError."""
    names = [model.names[j] for j in range(1, model.njoints)]
    kinds = [joint_kind(model.joints[j].shortname()) for j in range(1, model.njoints)]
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
        for i, v in overrides(effort_limits, names, "effort_limits").items():
            try:
                v = float(v)
            except (TypeError, ValueError):
                raise ModelError(f"effort_limits[{names[i]!r}] = {v!r} is not a number") from None
            if not v > 0:
                raise ModelError(f"effort_limits[{names[i]!r}] = {v} must be > 0")
            effort[i] = v
    if position_limits is not None:
        for i, v in overrides(position_limits, names, "position_limits").items():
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
    return names, lower, upper, effort


def held_joints(
    full: Any,
    tcp_frame: Any,
    base_frame: Optional[str],
    group: Optional[str],
    srdf: Optional[str],
    held_values: Optional[Dict[str, float]],
    locked: Dict[str, float],
) -> Dict[str, float]:
    """Returns {name: value} of the joints off the chain / group (``loadopt_ros.groups``), not
    locked. Nothing when the frames are unknown (the frame checks after the reduction say so)."""
    groups.check_names(full, held_values, "held_values")
    if base_frame is None:
        base_frame = full.frames[1].name if len(full.frames) > 1 else "universe"
    if not group and not (
        isinstance(tcp_frame, str)
        and isinstance(base_frame, str)
        and full.existFrame(tcp_frame)
        and full.existFrame(base_frame)
    ):
        return {}
    free = set(groups.free_joint_names(full, base_frame, tcp_frame, group, srdf))
    names = [full.names[j] for j in range(1, full.njoints)]
    return {
        n: groups.held_value(full, n, held_values)
        for n in names
        if n not in free and n not in locked
    }


def overrides(
    values: Union[Dict[str, Any], Sequence[Any]], names: List[str], what: str
) -> Dict[int, Any]:
    """Returns {joint index: value} of a dict name -> value or of a sequence in model order."""
    if isinstance(values, dict):
        out: Dict[int, Any] = {}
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
