"""Which joints move: the kinematic chain from ``base_frame`` to ``tcp_frame`` (the default), or
an SRDF planning group (MoveIt's way); every other movable joint is *held* at a given value.

Rules (``free_joint_names``):

- Default: the movable joints (revolute, continuous, prismatic) on the chain from the base
  frame's body to the TCP frame's body, i.e. the TCP body's supporting joints that do not also
  support the base body. A mobile manipulator's wheels, its head, another arm are held; joints
  above the base frame (which must not move) are held too.
- ``group``: the movable joints of the SRDF ``<group name="...">``, in MoveIt's forms:
  ``<chain base_link="A" tip_link="B"/>`` (the joints between the two links), ``<joint
  name="J"/>``, ``<link name="L"/>`` (the joint whose child is L) and ``<group name="G"/>``
  (nested, recursively; a cycle is an error). Fixed joints of a group are ignored, as MoveIt
  does. The SRDF (XML text or a path) is read by ``robot_xml.parse_srdf``, the one SRDF reader
  (bounded file read, no entities).
- ``locked_joints`` (``RobotModel.from_urdf``) still override: a locked joint is held at its
  given value even when it is on the chain or in the group.

Held values (``held_value``): the caller's value for the joint (the node: the latest
``joint_states``), else the joint's neutral value (0 rad | m, continuous 0 rad), clipped into its
limits. A held value moves bodies and masses, so it is part of the model (rebuilt when it
changes: ``variants.py``).
"""

from typing import Dict, List, Optional

import numpy as np

from .exceptions import JointNotFound, ModelError
from .frame_ids import frame_id
from .robot_xml import parse_srdf


def group_names(srdf) -> List[str]:
    """The planning groups an SRDF defines, in file order."""
    return [g.get("name") for g in parse_srdf(srdf).findall("group") if g.get("name")]


def _movable(model, jid) -> bool:
    return model.joints[jid].nv == 1


def _body_joint(model, link, where) -> int:
    """The joint a link (body frame) hangs from (0: the root), or ModelError naming ``where``."""
    if not model.existFrame(link):
        raise ModelError(f"{where}: link {link!r} is not a link of the URDF")
    return model.frames[frame_id(model, link)].parentJoint


def _between(model, base_link, tip_link, where) -> List[int]:
    """Joint ids on the chain from base_link's body to tip_link's body."""
    jb = _body_joint(model, base_link, where)
    jt = _body_joint(model, tip_link, where)
    below = set(model.supports[jt]) - set(model.supports[jb])
    return [j for j in model.supports[jt] if j in below and j > 0]


def chain_joint_ids(model, base_frame: str, tcp_frame: str) -> List[int]:
    """The movable joints (pinocchio ids, model order) between base_frame and tcp_frame."""
    return [j for j in _between(model, base_frame, tcp_frame, "chain") if _movable(model, j)]


def _group_ids(model, groups, name, stack) -> List[int]:
    if name not in groups:
        raise ModelError(
            f"group {name!r} is not a planning group of the SRDF; groups are {list(groups)}"
        )
    if name in stack:
        raise ModelError(f"SRDF group {name!r} contains itself ({' -> '.join(stack + [name])})")
    where = f"SRDF group {name!r}"
    ids: List[int] = []
    for el in groups[name]:
        if el.tag == "chain":
            ids += _between(model, el.get("base_link", ""), el.get("tip_link", ""), where)
        elif el.tag == "joint":
            jn = el.get("name", "")
            if model.existJointName(jn):
                ids.append(model.getJointId(jn))
            elif not _is_fixed_joint(model, jn):
                raise ModelError(f"{where}: joint {jn!r} is not a joint of the URDF")
        elif el.tag == "link":
            ids.append(_body_joint(model, el.get("name", ""), where))
        elif el.tag == "group":
            ids += _group_ids(model, groups, el.get("name", ""), stack + [name])
    return ids


def _is_fixed_joint(model, name) -> bool:
    """A URDF fixed joint: pinocchio keeps it as a frame of type FIXED_JOINT."""
    import pinocchio as pin

    return any(f.name == name and f.type == pin.FrameType.FIXED_JOINT for f in model.frames)


def group_joint_ids(model, srdf, name: str) -> List[int]:
    """The movable joints (pinocchio ids, model order, no duplicates) of SRDF group ``name``."""
    if srdf is None:
        raise ModelError(f"group {name!r} needs an SRDF (robot_description_semantic / srdf)")
    groups = {g.get("name"): list(g) for g in parse_srdf(srdf).findall("group")}
    ids = sorted({j for j in _group_ids(model, groups, name, []) if j > 0})
    ids = [j for j in ids if _movable(model, j)]
    if not ids:
        raise ModelError(f"SRDF group {name!r} has no movable joint")
    return ids


def free_joint_names(model, base_frame, tcp_frame, group=None, srdf=None) -> List[str]:
    """The names of the joints the search moves (before ``locked_joints``), model order."""
    if group:
        ids = group_joint_ids(model, srdf, group)
    else:
        ids = chain_joint_ids(model, base_frame, tcp_frame)
        if not ids:
            raise ModelError(
                f"no movable joint between base_frame {base_frame!r} and tcp_frame "
                f"{tcp_frame!r}: the TCP does not move relative to the base"
            )
    return [model.names[j] for j in ids]


def held_value(model, name: str, values: Optional[Dict[str, float]]) -> float:
    """The value a held joint takes (rad | m): ``values[name]`` when given, else 0, clipped into
    the joint's limits (a continuous joint: the angle as given)."""
    jm = model.joints[model.getJointId(name)]
    v = 0.0
    if values and name in values:
        try:
            v = float(values[name])
        except (TypeError, ValueError):
            raise ModelError(f"held value of joint {name!r} is {values[name]!r}: not a number")
        if not np.isfinite(v):
            raise ModelError(f"held value of joint {name!r} is {v}: not finite")
    if jm.nq == 1:
        v = float(
            np.clip(v, model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q])
        )
    return v


def check_names(model, values, what) -> None:
    """JointNotFound when a key of ``values`` is not a joint of the model."""
    for name in values or {}:
        if not model.existJointName(name):
            names = [model.names[j] for j in range(1, model.njoints)]
            raise JointNotFound(
                f"{what}: {name!r} is not a joint of the robot; joints are {names}"
            )
