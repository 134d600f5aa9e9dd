"""A URDF's whole link tree and visual geometry: every link and joint, also those of locked and
fixed joints, which the solver's reduced pinocchio model folds away.

What the answers are drawn with: the log's ``/tf`` records (``solve_log.tf_records``) and the
node's ghost markers (``ros/markers.py``). The tree (links, joints, parents, visuals) is read
from the XML (``robot_xml.parse_urdf``, the one URDF reader); the link poses are pinocchio's
forward kinematics of the full URDF model (``pin.buildModelFromXML``: every joint, none locked
or reduced), the only forward kinematics of the package.

Conventions (URDF): a joint's ``<origin xyz rpy>`` places its frame in the parent link's frame
(``rotations``: rpy fixed-axis, R = Rz(yaw) Ry(pitch) Rx(roll)); the child link's frame is the
joint frame moved by the joint value about / along ``<axis>`` (default x, normalised): revolute
and continuous rotate by q (rad), prismatic translate by q (m), fixed do not move; a ``<mimic>``
joint takes multiplier * q(joint) + offset. Floating and planar joints (more than one value) are
drawn at their zero pose (pinocchio's neutral configuration). A joint without a value in the
configuration is at 0. Transforms are 4 x 4 homogeneous matrices (m); quaternions x y z w.
"""

import math
from dataclasses import dataclass
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np
import pinocchio as pin

from .robot_xml import Element, parse_urdf
from .rotations import rpy_to_matrix

MOVING = ("revolute", "continuous", "prismatic")
Colour = Tuple[float, float, float, float]  # rgba, 0..1


def _floats(text: Optional[str], default: Sequence[float], count: int) -> List[float]:
    if text is None or not text.split():
        return list(default)
    values = [float(v) for v in text.split()]
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ValueError(f"{text!r} is not {count} finite numbers")
    return values


def _origin(elem: Optional[Element]) -> np.ndarray:
    """The 4 x 4 transform of an ``<origin>`` child of ``elem`` (identity when absent)."""
    T = np.eye(4)
    o = None if elem is None else elem.find("origin")
    if o is not None:
        T[:3, :3] = rpy_to_matrix(*_floats(o.get("rpy"), (0, 0, 0), 3))
        T[:3, 3] = _floats(o.get("xyz"), (0, 0, 0), 3)
    return T


@dataclass(frozen=True)
class TreeJoint:
    """One URDF joint: ``origin`` (4 x 4, parent link -> joint frame at value 0), unit ``axis``,
    ``mimic`` (joint name, multiplier, offset) or None."""

    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    mimic: Optional[Tuple[str, float, float]] = None


@dataclass(frozen=True)
class Visual:
    """One ``<visual>`` of a link: ``origin`` (4 x 4, link -> visual), ``kind`` ``mesh`` |
    ``box`` | ``cylinder`` | ``sphere``, ``size`` (m: box x y z, cylinder radius and length,
    sphere radius; a mesh's scale), ``filename`` (a mesh's URI as the URDF gives it),
    ``rgba`` (the material colour or None)."""

    link: str
    origin: np.ndarray
    kind: str
    size: Tuple[float, ...]
    filename: str = ""
    rgba: Optional[Colour] = None


def _rgba(text: Optional[str]) -> Colour:
    """A ``<color rgba>`` (four numbers 0..1; grey when absent)."""
    r, g, b, a = _floats(text, (0.5, 0.5, 0.5, 1), 4)
    return r, g, b, a


def _visual(link: str, v: Element, colours: Dict[str, Colour]) -> Optional[Visual]:
    geo = v.find("geometry")
    if geo is None or not len(geo):
        return None
    g = geo[0]
    mat = v.find("material")
    rgba: Optional[Colour] = None
    if mat is not None:
        colour = mat.find("color")
        if colour is not None:
            rgba = _rgba(colour.get("rgba"))
        else:
            rgba = colours.get(mat.get("name", ""))
    if g.tag == "mesh":
        size = tuple(_floats(g.get("scale"), (1, 1, 1), 3))
        return Visual(link, _origin(v), "mesh", size, g.get("filename", ""), rgba)
    if g.tag == "box":
        return Visual(
            link, _origin(v), "box", tuple(_floats(g.get("size"), (0, 0, 0), 3)), "", rgba
        )
    if g.tag == "cylinder":
        size = (float(g.get("radius", 0)), float(g.get("length", 0)))
        return Visual(link, _origin(v), "cylinder", size, "", rgba)
    if g.tag == "sphere":
        return Visual(link, _origin(v), "sphere", (float(g.get("radius", 0)),), "", rgba)
    return None


def _kinematics(urdf_xml: str, links: List[str]) -> Tuple[Any, Dict[str, int]]:
    """(pinocchio's model of the whole URDF, {link: its BODY frame id}); ValueError when
    pinocchio cannot build the URDF."""
    try:
        model = pin.buildModelFromXML(urdf_xml)
    except Exception as exc:  # pinocchio raises ValueError / RuntimeError on a bad URDF
        raise ValueError(f"URDF could not be built by pinocchio: {exc}") from None
    missing = [ln for ln in links if not model.existFrame(ln, pin.FrameType.BODY)]
    if missing:
        raise ValueError(f"links {missing[:8]} are not links of pinocchio's model of the URDF")
    return model, {ln: model.getFrameId(ln, pin.FrameType.BODY) for ln in links}


def _ordered(root: str, joints: List[TreeJoint]) -> List[TreeJoint]:
    """The joints in tree order from ``root`` (breadth first, file order among siblings)."""
    ordered, frontier = [], [root]
    by_parent: Dict[str, List[TreeJoint]] = {}
    for j in joints:
        by_parent.setdefault(j.parent, []).append(j)
    while frontier:
        link = frontier.pop(0)
        for j in by_parent.get(link, []):
            ordered.append(j)
            frontier.append(j.child)
    return ordered


class UrdfTree:
    """The links and joints of a URDF, joints in tree order (every parent before its child);
    ``model``: pinocchio's model of the whole URDF (the link poses' kinematics)."""

    def __init__(
        self,
        root: str,
        joints: List[TreeJoint],
        visuals: List[Visual],
        links: List[str],
        model: Any,
        frame_ids: Dict[str, int],
    ):
        self.root = root
        self.joints = joints
        self.visuals = visuals
        self.links = links
        self.parent_joint = {j.child: j for j in joints}
        self.model, self._frame_ids = model, frame_ids
        self._slots = [
            (model.joints[model.getJointId(j.name)], j.name)
            for j in joints
            if j.type in MOVING and model.existJointName(j.name)
        ]

    @classmethod
    def from_urdf(cls, urdf_xml: str) -> "UrdfTree":
        """Parse the URDF text; ValueError names what is wrong (no single root, a joint naming
        an unknown link, a bad number, a URDF pinocchio cannot build)."""
        robot = parse_urdf(urdf_xml)
        colours: Dict[str, Colour] = {}
        for m in robot.findall("material"):
            c = m.find("color")
            if c is not None:
                colours[m.get("name", "")] = _rgba(c.get("rgba"))
        links = [ln.get("name", "") for ln in robot.findall("link")]
        joints = {}
        for j in robot.findall("joint"):
            joints[j.get("name", "")] = _joint(j)
        unknown = [j.name for j in joints.values() if {j.parent, j.child} - set(links)]
        if unknown:
            raise ValueError(f"joints {unknown[:8]} name links the URDF does not have")
        children = {j.child for j in joints.values()}
        roots = [ln for ln in links if ln not in children]
        if len(roots) != 1:
            raise ValueError(f"URDF has {len(roots)} root links {roots[:8]}, not one")
        visuals = [
            vis
            for ln in robot.findall("link")
            for v in ln.findall("visual")
            if (vis := _visual(ln.get("name", ""), v, colours)) is not None
        ]
        model, frame_ids = _kinematics(urdf_xml, links)
        ordered = _ordered(roots[0], list(joints.values()))
        return cls(roots[0], ordered, visuals, links, model, frame_ids)

    def joint_values(self, positions: Mapping[str, float]) -> Dict[str, float]:
        """Every joint's value: ``positions`` by name, mimic joints from their leader, others 0."""
        values = {j.name: float(positions.get(j.name, 0.0)) for j in self.joints}
        for j in self.joints:
            if j.mimic is not None:
                leader, mult, offset = j.mimic
                values[j.name] = mult * values.get(leader, 0.0) + offset
        return values

    def _placements(self, positions: Mapping[str, float]) -> Dict[str, Any]:
        """{link: pinocchio SE3 of the link in the root link's frame} at ``positions``."""
        values = self.joint_values(positions)
        q = pin.neutral(self.model)
        for jm, name in self._slots:
            v = values[name]
            if jm.nq == 1:
                q[jm.idx_q] = v
            elif jm.nq == 2 and jm.nv == 1:  # continuous: (cos, sin)
                q[jm.idx_q], q[jm.idx_q + 1] = math.cos(v), math.sin(v)
        data = self.model.createData()  # per call: a tree is shared between threads
        pin.framesForwardKinematics(self.model, data, q)
        root = data.oMf[self._frame_ids[self.root]]
        return {ln: root.actInv(data.oMf[f]) for ln, f in self._frame_ids.items()}

    def local_transforms(
        self, positions: Mapping[str, float]
    ) -> List[Tuple[str, str, np.ndarray]]:
        """[(parent link, child link, 4 x 4 parent -> child)] of every joint, tree order."""
        M = self._placements(positions)
        return [
            (j.parent, j.child, np.array(M[j.parent].actInv(M[j.child]).homogeneous))
            for j in self.joints
        ]

    def link_poses(self, positions: Mapping[str, float]) -> Dict[str, np.ndarray]:
        """Every link's 4 x 4 pose in the root link's frame."""
        return {ln: np.array(T.homogeneous) for ln, T in self._placements(positions).items()}

    def moving_joint_of(self, link: str) -> Optional[str]:
        """The nearest revolute / continuous / prismatic joint at or above ``link`` (the joint
        whose motion carries it), None for links only fixed joints hold to the root."""
        while link in self.parent_joint:
            j = self.parent_joint[link]
            if j.type in MOVING:
                return j.name
            link = j.parent
        return None


def _joint(j: Element) -> TreeJoint:
    name = j.get("name", "")
    parent, child = j.find("parent"), j.find("child")
    if parent is None or child is None:
        raise ValueError(f"joint {name!r} has no parent or child link")
    axis_el = j.find("axis")
    axis = np.array(_floats(None if axis_el is None else axis_el.get("xyz"), (1, 0, 0), 3))
    norm = float(np.linalg.norm(axis))
    kind = j.get("type", "fixed")
    if norm == 0 and kind in MOVING:
        raise ValueError(f"joint {name!r} has a zero axis")
    if norm == 0:  # a fixed joint's axis means nothing (TIAGo's, the Kinova's "0 0 0")
        axis, norm = np.array([1.0, 0.0, 0.0]), 1.0
    mimic_el = j.find("mimic")
    mimic = None
    if mimic_el is not None:
        mimic = (
            mimic_el.get("joint", ""),
            float(mimic_el.get("multiplier", 1.0)),
            float(mimic_el.get("offset", 0.0)),
        )
    return TreeJoint(
        name,
        kind,
        parent.get("link", ""),
        child.get("link", ""),
        _origin(j),
        axis / norm,
        mimic,
    )
