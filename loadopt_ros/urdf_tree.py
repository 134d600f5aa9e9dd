"""A URDF's kinematic tree and visual geometry, read from the XML alone (no pinocchio).

What the answers are drawn with: the log's ``/tf`` records (``solve_log.tf_records``) and the
node's ghost markers (``ros/markers.py``) need every link of the URDF, also those of locked and
fixed joints, which the solver's reduced pinocchio model folds away.

Conventions (URDF): a joint's ``<origin xyz rpy>`` places its frame in the parent link's frame,
``rpy`` fixed-axis roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)); the child link's frame is the
joint frame moved by the joint value about / along ``<axis>`` (default x, normalised): revolute
and continuous rotate by q (rad), prismatic translate by q (m), fixed do not move; a ``<mimic>``
joint takes multiplier * q(joint) + offset. Floating and planar joints (more than one value) are
drawn at their zero pose. A joint without a value in the configuration is at 0. Transforms are
4 x 4 homogeneous matrices (m); quaternions x y z w.
"""

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Dict, List, Mapping, Optional, Tuple

import numpy as np

MOVING = ("revolute", "continuous", "prismatic")


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (rad), the URDF's fixed-axis rpy."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def axis_angle_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` (rad) about the unit vector ``axis`` (Rodrigues)."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def quaternion_xyzw(R: np.ndarray) -> Tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w), w >= 0, of a rotation matrix."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = ((R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4)
    elif R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = (s / 4, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s)
    elif R[1, 1] >= R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = ((R[0, 1] + R[1, 0]) / s, s / 4, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = ((R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4, (R[1, 0] - R[0, 1]) / s)
    n = math.sqrt(sum(v * v for v in q))
    sign = -1.0 if q[3] < 0 else 1.0
    return tuple(sign * v / n for v in q)


def _floats(text: Optional[str], default, count: int) -> List[float]:
    if text is None or not text.split():
        return list(default)
    values = [float(v) for v in text.split()]
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ValueError(f"{text!r} is not {count} finite numbers")
    return values


def _origin(elem) -> np.ndarray:
    """The 4 x 4 transform of an ``<origin>`` child of ``elem`` (identity when absent)."""
    T = np.eye(4)
    o = None if elem is None else elem.find("origin")
    if o is not None:
        T[:3, :3] = rpy_matrix(*_floats(o.get("rpy"), (0, 0, 0), 3))
        T[:3, 3] = _floats(o.get("xyz"), (0, 0, 0), 3)
    return T


@dataclass(frozen=True)
class TreeJoint:
    """One URDF joint: ``origin`` (4 x 4, parent link -> joint frame), unit ``axis``,
    ``mimic`` (joint name, multiplier, offset) or None."""

    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    mimic: Optional[Tuple[str, float, float]] = None

    def motion(self, value: float) -> np.ndarray:
        """The joint's own motion at ``value`` (rad | m) as a 4 x 4 transform."""
        M = np.eye(4)
        if self.type in ("revolute", "continuous"):
            M[:3, :3] = axis_angle_matrix(self.axis, value)
        elif self.type == "prismatic":
            M[:3, 3] = self.axis * value
        return M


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
    rgba: Optional[Tuple[float, float, float, float]] = None


def _visual(link: str, v, colours: Dict[str, tuple]) -> Optional[Visual]:
    geo = v.find("geometry")
    if geo is None or not len(geo):
        return None
    g = geo[0]
    mat = v.find("material")
    rgba = None
    if mat is not None:
        colour = mat.find("color")
        if colour is not None:
            rgba = tuple(_floats(colour.get("rgba"), (0.5, 0.5, 0.5, 1), 4))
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


class UrdfTree:
    """The links and joints of a URDF, joints in tree order (every parent before its child)."""

    def __init__(
        self, root: str, joints: List[TreeJoint], visuals: List[Visual], links: List[str]
    ):
        self.root = root
        self.joints = joints
        self.visuals = visuals
        self.links = links
        self.parent_joint = {j.child: j for j in joints}

    @classmethod
    def from_urdf(cls, urdf_xml: str) -> "UrdfTree":
        """Parse the URDF text; ValueError names what is wrong (no single root, a joint naming
        an unknown link, a bad number)."""
        try:
            robot = ET.fromstring(urdf_xml)
        except ET.ParseError as exc:
            raise ValueError(f"URDF is not XML: {exc}") from None
        colours = {}
        for m in robot.findall("material"):
            c = m.find("color")
            if c is not None:
                colours[m.get("name", "")] = tuple(_floats(c.get("rgba"), (0.5,) * 4, 4))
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
        ordered, frontier = [], [roots[0]]
        by_parent: Dict[str, List[TreeJoint]] = {}
        for j in joints.values():
            by_parent.setdefault(j.parent, []).append(j)
        while frontier:
            link = frontier.pop(0)
            for j in by_parent.get(link, []):
                ordered.append(j)
                frontier.append(j.child)
        visuals = [
            vis
            for ln in robot.findall("link")
            for v in ln.findall("visual")
            if (vis := _visual(ln.get("name", ""), v, colours)) is not None
        ]
        return cls(roots[0], ordered, visuals, links)

    def joint_values(self, positions: Mapping[str, float]) -> Dict[str, float]:
        """Every joint's value: ``positions`` by name, mimic joints from their leader, others 0."""
        values = {j.name: float(positions.get(j.name, 0.0)) for j in self.joints}
        for j in self.joints:
            if j.mimic is not None:
                leader, mult, offset = j.mimic
                values[j.name] = mult * values.get(leader, 0.0) + offset
        return values

    def local_transforms(
        self, positions: Mapping[str, float]
    ) -> List[Tuple[str, str, np.ndarray]]:
        """[(parent link, child link, 4 x 4 parent -> child)] of every joint, tree order."""
        values = self.joint_values(positions)
        return [(j.parent, j.child, j.origin @ j.motion(values[j.name])) for j in self.joints]

    def link_poses(self, positions: Mapping[str, float]) -> Dict[str, np.ndarray]:
        """Every link's 4 x 4 pose in the root link's frame."""
        poses = {self.root: np.eye(4)}
        for parent, child, T in self.local_transforms(positions):
            poses[child] = poses[parent] @ T
        return poses

    def moving_joint_of(self, link: str) -> Optional[str]:
        """The nearest revolute / continuous / prismatic joint at or above ``link`` (the joint
        whose motion carries it), None for links only fixed joints hold to the root."""
        while link in self.parent_joint:
            j = self.parent_joint[link]
            if j.type in MOVING:
                return j.name
            link = j.parent
        return None


def _joint(j) -> TreeJoint:
    name = j.get("name", "")
    parent, child = j.find("parent"), j.find("child")
    if parent is None or child is None:
        raise ValueError(f"joint {name!r} has no parent or child link")
    axis_el = j.find("axis")
    axis = np.array(_floats(None if axis_el is None else axis_el.get("xyz"), (1, 0, 0), 3))
    norm = np.linalg.norm(axis)
    if norm == 0:
        raise ValueError(f"joint {name!r} has a zero axis")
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
        j.get("type", "fixed"),
        parent.get("link", ""),
        child.get("link", ""),
        _origin(j),
        axis / norm,
        mimic,
    )
