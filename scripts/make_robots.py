#!/usr/bin/env python3
"""Generate the shipped robot models robots/*.urdf (plain URDF, no xacro, no mesh files).

    python scripts/make_robots.py            # rewrites
    robots/{yumi_right,yumi,gantry,ur5e_track}.urdf

Every figure below is either a published one (manufacturer data, named as such) or an
estimate of this project (named as such, with the method); robots/README.md lists them all. The
YuMi effort limits are computed here with pinocchio (worst static gravity torque over random
configurations, arm + 0.5 kg rated payload at the TCP, times a 1.25 margin), so the generator needs
numpy and pinocchio; the committed URDFs do not.

Geometry is primitives only (box, cylinder, sphere): a "capsule" is a cylinder plus a sphere at
each joint, because urdfdom (and so pinocchio) rejects the <capsule> element. Visual and collision
geometry are the same shapes, so RViz shows what a collision checker sees.
"""

from dataclasses import dataclass, field
from pathlib import Path
from typing import List, Optional, Tuple

import re

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "robots"
G = 9.81
PI = np.pi

# -- small geometry helpers
# ------------------------------------------------------------------------


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rpy_matrix(rpy):
    """URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    return rot_z(y) @ rot_y(p) @ rot_x(r)


def matrix_rpy(R):
    """Inverse of rpy_matrix (pitch in [-pi/2, pi/2])."""
    p = np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))
    if abs(np.cos(p)) < 1e-9:  # gimbal lock: put everything into roll
        return np.array([np.arctan2(-R[1, 2], R[1, 1]), p, 0.0])
    return np.array([np.arctan2(R[2, 1], R[2, 2]), p, np.arctan2(R[1, 0], R[0, 0])])


def z_to(d):
    """A rotation whose z axis is the direction d."""
    z = np.asarray(d, float) / np.linalg.norm(d)
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def fmt(v):
    return " ".join(f"{x:.12g}" if abs(x) > 1e-12 else "0" for x in np.atleast_1d(v))


def cylinder_inertia(m, r, h, R=np.eye(3)):
    """Solid cylinder (axis = z of R) about its centre, expressed in the parent frame."""
    I = np.diag([m * (3 * r * r + h * h) / 12, m * (3 * r * r + h * h) / 12, m * r * r / 2])
    return R @ I @ R.T


def box_inertia(m, sx, sy, sz):
    return np.diag([m * (sy**2 + sz**2), m * (sx**2 + sz**2), m * (sx**2 + sy**2)]) / 12


def check_inertia(name, I):
    ev = np.linalg.eigvalsh(I)
    assert ev.min() > 0, f"{name}: inertia not positive definite"
    a, b, c = ev
    assert a + b >= c - 1e-12, f"{name}: triangle inequality"


# -- URDF building blocks
# --------------------------------------------------------------------------


@dataclass
class Shape:
    kind: str  # box | cylinder | sphere
    dims: Tuple[float, ...]  # box (sx, sy, sz); cylinder (r, length); sphere (r,)
    xyz: Tuple[float, float, float] = (0, 0, 0)
    rpy: Tuple[float, float, float] = (0, 0, 0)

    def xml(self):
        if self.kind == "box":
            g = f'<box size="{fmt(self.dims)}"/>'
        elif self.kind == "cylinder":
            g = f'<cylinder radius="{self.dims[0]:.6g}" length="{self.dims[1]:.6g}"/>'
        else:
            g = f'<sphere radius="{self.dims[0]:.6g}"/>'
        return f'<origin xyz="{fmt(self.xyz)}" rpy="{fmt(self.rpy)}"/><geometry>{g}</geometry>'


def segment(p0, p1, r):
    """Cylinder from p0 to p1 (the straight part of a capsule) or None if they coincide."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    if np.linalg.norm(d) < 1e-6:
        return None
    return Shape(
        "cylinder", (r, float(np.linalg.norm(d))), tuple((p0 + p1) / 2), tuple(matrix_rpy(z_to(d)))
    )


@dataclass
class Link:
    name: str
    mass: float = 0.0
    com: Tuple[float, float, float] = (0, 0, 0)
    inertia: Optional[np.ndarray] = None
    shapes: List[Shape] = field(default_factory=list)
    material: str = "grey"
    comment: str = ""

    def xml(self):
        out = []
        if self.comment:
            out.append(f"  <!-- {self.comment} -->")
        out.append(f'  <link name="{self.name}">')
        if self.mass > 0:
            I = self.inertia
            check_inertia(self.name, I)
            out.append(
                f'    <inertial><origin xyz="{fmt(self.com)}" rpy="0 0 0"/><mass '
                f'value="{self.mass:.6g}"/>'
                f'<inertia ixx="{I[0, 0]:.6g}" ixy="{I[0, 1]:.6g}" ixz="{I[0, 2]:.6g}" '
                f'iyy="{I[1, 1]:.6g}" iyz="{I[1, 2]:.6g}" izz="{I[2, 2]:.6g}"/></inertial>'
            )
        for s in self.shapes:
            if s is None:
                continue
            out.append(f'    <visual>{s.xml()}<material name="{self.material}"/></visual>')
            out.append(f"    <collision>{s.xml()}</collision>")
        out.append("  </link>")
        return "\n".join(out)


@dataclass
class Joint:
    name: str
    kind: str  # revolute | prismatic | fixed
    parent: str
    child: str
    xyz: Tuple[float, float, float] = (0, 0, 0)
    rpy: Tuple[float, float, float] = (0, 0, 0)
    axis: Tuple[float, float, float] = (0, 0, 1)
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 0.0
    velocity: float = 0.0
    comment: str = ""

    def xml(self):
        out = []
        if self.comment:
            out.append(f"  <!-- {self.comment} -->")
        out.append(f'  <joint name="{self.name}" type="{self.kind}">')
        out.append(f'    <parent link="{self.parent}"/><child link="{self.child}"/>')
        out.append(f'    <origin xyz="{fmt(self.xyz)}" rpy="{fmt(self.rpy)}"/>')
        if self.kind != "fixed":
            out.append(f'    <axis xyz="{fmt(self.axis)}"/>')
            out.append(
                f'    <limit lower="{self.lower:.12g}" upper="{self.upper:.12g}" '
                f'effort="{self.effort:.6g}" velocity="{self.velocity:.6g}"/>'
            )
        out.append("  </joint>")
        return "\n".join(out)


MATERIALS = {
    "grey": (0.6, 0.6, 0.62, 1),
    "dark": (0.2, 0.2, 0.22, 1),
    "white": (0.92, 0.92, 0.9, 1),
    "orange": (1.0, 0.45, 0.1, 1),
    "blue": (0.2, 0.45, 0.8, 1),
    "yellow": (0.95, 0.8, 0.15, 1),
    "red": (0.85, 0.15, 0.15, 1),
}


def urdf(name, header, links, joints):
    mats = "\n".join(
        f'  <material name="{k}"><color rgba="{fmt(v)}"/></material>' for k, v in MATERIALS.items()
    )
    body = "\n".join([*(l.xml() for l in links), *(j.xml() for j in joints)])
    return (
        '<?xml version="1.0"?>\n'
        f"<!-- GENERATED by scripts/make_robots.py: edit that script, not this file. -->\n"
        f"<!-- {header} -->\n"
        f'<robot name="{name}">\n{mats}\n{body}\n</robot>\n'
    )


# -- YuMi IRB 14000
# --------------------------------------------------------------------------------

# Published (manufacturer data, robots/README.md): chain, origins, position limits.
# Chain order: ABB axes 1, 2, 7, 3, 4, 5, 6.
YUMI_CHAIN = [
    # (joint suffix, origin xyz, origin rpy, lower deg, upper deg, ABB axis number)
    ("1", (0.05355, -0.0725, 0.41492), (-0.9795, -0.5682, -2.3155), -168.5, 168.5, 1),
    ("2", (0.03, 0.0, 0.1), (PI / 2, 0, 0), -143.5, 43.5, 2),
    ("7", (-0.03, 0.17283, 0.0), (-PI / 2, 0, 0), -168.5, 168.5, 7),
    ("3", (-0.04188, 0.0, 0.07873), (PI / 2, -PI / 2, 0), -123.5, 80.0, 3),
    ("4", (0.0405, 0.16461, 0.0), (-PI / 2, 0, 0), -290.0, 290.0, 4),
    ("5", (-0.027, 0, 0.10039), (PI / 2, 0, 0), -88.0, 138.0, 5),
    ("6", (0.027, 0.029, 0.0), (-PI / 2, 0, 0), -229.0, 229.0, 6),
]
YUMI_LEFT_J1 = ((0.05355, 0.0725, 0.41492), (0.9781, -0.5716, 2.3180))
# Joint speeds (deg/s) per ABB axis as quoted in ABB's IRB 14000 product data: axes 1-3 and 7
# 180 deg/s, axes 4-6 400 deg/s.
YUMI_SPEED = {1: 180, 2: 180, 3: 180, 4: 400, 5: 400, 6: 400, 7: 180}
# ESTIMATES (ABB publishes no link masses): 38 kg total = 17.4 kg body + 2 x 10.3 kg arm
# (published: "15 kg-class body"; the body holds the controller, so a little more).
# An arm's mass is split over its links roughly by the volume of each housing (shoulder links
# largest), decreasing towards the wrist; the gripper is ABB's servo gripper class (~0.3 kg).
YUMI_LINK_MASS = [2.0, 2.0, 1.7, 1.5, 1.2, 1.0, 0.6]  # link_1 .. link_7 (kg), estimates
YUMI_LINK_RADIUS = [0.05, 0.05, 0.045, 0.045, 0.04, 0.035, 0.03]  # housing radius (m), estimates
# Collision/visual housings: link_5's straight housing stops this far (m) short of the next joint
# (ABB axis 5): the axis-5 joint housing is link_6's sphere, and the flange (link_7) and gripper
# swing past the end of link_5 as on the real wrist. Before: link_5 reached the joint, and
# link_5 / link_7 overlapped in 69.8 % of 2000 random configurations, after: < 0.3 % (link_5 /
# gripper 17.1 -> 4.0 %; any pair 73.4 -> 15.7 %; robots/README.md).
YUMI_HOUSING_SHORT = {4: 0.065}
YUMI_GRIPPER_MASS = 0.3  # kg, estimate (servo gripper body + two fingers)
YUMI_BODY_MASS = 17.4  # kg, estimate: 38 - 2 * 10.3
YUMI_PAYLOAD = 0.5  # kg per arm, published
YUMI_TCP_Z = 0.136  # m from link_7 origin along its z (published, commonly used figure)
YUMI_EFFORT_MARGIN = 1.25
YUMI_PAYLOAD_OFFSET = 0.05  # m, off-centre payload COM used for the effort estimate
YUMI_EFFORT_FLOOR = 0.5  # N m, smallest effort limit given to any joint


def yumi_arm(side, efforts):
    """Links and joints of one YuMi arm; side 'r' or 'l'. efforts: 7 values (N m) or None (1e3)."""
    links, joints = [], []
    parent = "yumi_body"
    for i, (suffix, xyz, rpy, lo, hi, axis_no) in enumerate(YUMI_CHAIN):
        if i == 0 and side == "l":
            xyz, rpy = YUMI_LEFT_J1
        child = f"yumi_link_{i + 1}_{side}"
        # the next joint's origin in this link's frame: the link's extent
        nxt = (
            np.array(YUMI_CHAIN[i + 1][1]) if i + 1 < len(YUMI_CHAIN) else np.array([0, 0, 0.007])
        )
        m, r = YUMI_LINK_MASS[i], YUMI_LINK_RADIUS[i]
        if i + 1 < len(YUMI_CHAIN):
            com = nxt / 2  # estimate: centre of the straight housing between the two joints
            length = max(float(np.linalg.norm(nxt)), 2 * r)
            I = cylinder_inertia(m, r, length, z_to(nxt))
            short = YUMI_HOUSING_SHORT.get(i, 0.0)
            end = nxt * (1.0 - short / float(np.linalg.norm(nxt)))
            shapes = [Shape("sphere", (r,)), segment((0, 0, 0), end, r)]
        else:  # link_7: a short flange below the gripper
            com = np.array([0, 0, -0.005])
            I = cylinder_inertia(m, r, 0.03)
            shapes = [Shape("cylinder", (r, 0.03), (0, 0, -0.008))]
        links.append(
            Link(
                child,
                m,
                tuple(com),
                I,
                shapes,
                "white" if i % 2 == 0 else "grey",
                f"mass {m} kg ESTIMATE; COM mid-housing, inertia of a solid cylinder r={r} m "
                "(estimate)",
            )
        )
        eff = 1e3 if efforts is None else efforts[i]
        joints.append(
            Joint(
                f"yumi_joint_{suffix}_{side}",
                "revolute",
                parent,
                child,
                xyz,
                rpy,
                (0, 0, 1),
                np.deg2rad(lo),
                np.deg2rad(hi),
                eff,
                np.deg2rad(YUMI_SPEED[axis_no]),
                f"ABB axis {axis_no}; origin and limits published; velocity ABB product data; "
                f"effort {eff:g} N m ESTIMATE (worst static gravity torque, arm + 0.5 kg payload, "
                "x 1.25)",
            )
        )
        parent = child
    gr = f"yumi_gripper_{side}"
    gripper_shapes = [
        Shape("box", (0.05, 0.08, 0.075), (0, 0, 0.0425)),  # servo gripper body
        Shape("box", (0.012, 0.02, 0.0453), (0, 0.015, 0.0837 + 0.0227)),  # fingers (closed-ish)
        Shape("box", (0.012, 0.02, 0.0453), (0, -0.015, 0.0837 + 0.0227)),
    ]
    links.append(
        Link(
            gr,
            YUMI_GRIPPER_MASS,
            (0, 0, 0.045),
            box_inertia(YUMI_GRIPPER_MASS, 0.05, 0.08, 0.09),
            gripper_shapes,
            "dark",
            "servo gripper, fixed fingers: mass ESTIMATE, box inertia (estimate)",
        )
    )
    joints.append(
        Joint(
            f"yumi_gripper_joint_{side}",
            "fixed",
            f"yumi_link_7_{side}",
            gr,
            (0, 0, 0.007),
            (0, 0, PI),
            comment="gripper base 0.007 m along link_7 z, turned pi about z (published)",
        )
    )
    links.append(Link(f"yumi_tcp_{side}"))
    joints.append(
        Joint(
            f"yumi_tcp_joint_{side}",
            "fixed",
            f"yumi_link_7_{side}",
            f"yumi_tcp_{side}",
            (0, 0, YUMI_TCP_Z),
            comment="TCP between the finger tips, 0.136 m along link_7 z (published figure)",
        )
    )
    return links, joints


def yumi_body():
    # ESTIMATE: body as a footed torso; COM low and behind the shoulders.
    shapes = [
        Shape("box", (0.40, 0.50, 0.08), (-0.05, 0, 0.04)),  # foot
        Shape("box", (0.22, 0.20, 0.30), (-0.07, 0, 0.23)),  # torso
        Shape("box", (0.14, 0.16, 0.06), (-0.04, 0, 0.40)),  # head between the shoulders
    ]
    I = box_inertia(YUMI_BODY_MASS, 0.35, 0.45, 0.35)
    return Link(
        "yumi_body",
        YUMI_BODY_MASS,
        (-0.06, 0, 0.13),
        I,
        shapes,
        "grey",
        "body with integrated controller: 17.4 kg ESTIMATE (38 kg published minus two arms); "
        "fixed base",
    )


def yumi_efforts():
    """Per-joint effort limits (N m): worst static gravity torque over the joint ranges, with 0.5
    kg at the TCP."""
    import pinocchio as pin

    links, joints = yumi_arm("r", None)
    xml = urdf("yumi_right_tmp", "tmp", [yumi_body(), *links], joints)
    model = pin.buildModelFromXML(xml)
    tcp = model.getFrameId("yumi_tcp_r")
    frame = model.frames[tcp]
    # the payload as a point mass 0.05 m off the TCP (an off-centre load, so that the last joint,
    # whose axis passes through the TCP, gets a non-zero figure), added to link_7's inertia
    offset = frame.placement * pin.SE3(np.eye(3), np.array([YUMI_PAYLOAD_OFFSET, 0.0, 0.0]))
    model.appendBodyToJoint(frame.parentJoint, pin.Inertia.FromSphere(YUMI_PAYLOAD, 1e-3), offset)
    data = model.createData()
    rng = np.random.default_rng(0)
    worst = np.zeros(model.nv)
    for _ in range(20000):
        q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        worst = np.maximum(worst, np.abs(pin.computeGeneralizedGravity(model, data, q)))
    raw = worst * YUMI_EFFORT_MARGIN
    # round up: 1 N m steps above 10 N m, 0.5 N m steps below
    steps = [float(np.ceil(t) if t > 10 else np.ceil(2 * t) / 2) for t in raw]
    return [max(YUMI_EFFORT_FLOOR, t) for t in steps], worst


def make_yumi(efforts):
    header = (
        "ABB YuMi IRB 14000 (project model). Kinematics and position limits published; masses, "
        "inertias and effort limits are ESTIMATES (robots/README.md). Base frame yumi_body, z up."
    )
    rl, rj = yumi_arm("r", efforts)
    ll, lj = yumi_arm("l", efforts)
    right = urdf("yumi_right", "Right arm only. " + header, [yumi_body(), *rl], rj)
    both = urdf("yumi", "Both arms. " + header, [yumi_body(), *rl, *ll], rj + lj)
    return right, both


# -- Cartesian gantry (project design)
# -------------------------------------------------------------

# Design (all figures are this project's choice, robots/README.md):
#   x: bridge travelling on two floor rails, 2.0 m stroke, moving mass 60 kg, 1500 N
#   y: carriage on the bridge beam, 1.5 m stroke, 20 kg, 800 N
# z: vertical ram, 0.8 m stroke, 10 kg, 600 N (holds 10 + 3 + 2 kg and a 5 kg payload with margin)
#   w: tool quill inside the ram, along z, 0.2 m stroke, 2 kg, 200 N (redundant with z on purpose)
#   tool: 1 kg spindle/probe, TCP 0.15 m below the quill flange
GANTRY_HEIGHT = 1.5  # m: the ram carriage's z at q_z = 0


def make_gantry():
    links = [
        Link(
            "gantry_base",
            0,
            shapes=[
                Shape("box", (2.6, 0.1, 0.1), (1.0, -0.1, 0.05)),
                Shape("box", (2.6, 0.1, 0.1), (1.0, 1.6, 0.05)),
            ],
            material="dark",
            comment="floor rails (fixed base)",
        ),
        Link(
            "gantry_bridge",
            60.0,
            (0, 0.75, GANTRY_HEIGHT + 0.2),
            box_inertia(60.0, 0.2, 1.9, 0.2) + 0,
            [
                Shape("box", (0.2, 1.9, 0.2), (0, 0.75, GANTRY_HEIGHT + 0.2)),
                Shape(
                    "box",
                    (0.15, 0.15, GANTRY_HEIGHT + 0.1),
                    (0, -0.1, (GANTRY_HEIGHT + 0.1) / 2 + 0.1),
                ),
                Shape(
                    "box",
                    (0.15, 0.15, GANTRY_HEIGHT + 0.1),
                    (0, 1.6, (GANTRY_HEIGHT + 0.1) / 2 + 0.1),
                ),
            ],
            "orange",
            "bridge with legs, 60 kg (design)",
        ),
        Link(
            "gantry_carriage",
            20.0,
            (0.15, 0, GANTRY_HEIGHT + 0.2),
            box_inertia(20.0, 0.1, 0.25, 0.3),
            [Shape("box", (0.1, 0.25, 0.3), (0.15, 0, GANTRY_HEIGHT + 0.2))],
            "blue",
            "y carriage, 20 kg (design)",
        ),
        Link(
            "gantry_ram",
            10.0,
            (0, 0, 0.5),
            box_inertia(10.0, 0.1, 0.1, 1.0),
            [Shape("box", (0.1, 0.1, 1.0), (0, 0, 0.5))],
            "grey",
            "z ram, 10 kg (design); its frame is at the ram's lower end",
        ),
        Link(
            "gantry_quill",
            2.0,
            (0, 0, 0.1),
            cylinder_inertia(2.0, 0.03, 0.3),
            [Shape("cylinder", (0.03, 0.3), (0, 0, 0.1))],
            "white",
            "tool quill, 2 kg (design)",
        ),
        Link(
            "gantry_tool",
            1.0,
            (0, 0, -0.07),
            cylinder_inertia(1.0, 0.025, 0.14),
            [
                Shape("cylinder", (0.025, 0.13), (0, 0, -0.065)),
                Shape("sphere", (0.01,), (0, 0, -0.14)),
            ],
            "yellow",
            "tool (spindle or probe), 1 kg (design)",
        ),
        Link("gantry_tcp"),
    ]
    joints = [
        Joint(
            "gantry_x",
            "prismatic",
            "gantry_base",
            "gantry_bridge",
            axis=(1, 0, 0),
            lower=0,
            upper=2.0,
            effort=1500,
            velocity=1.0,
            comment="x: 2.0 m stroke, 1500 N, 1.0 m/s (design)",
        ),
        Joint(
            "gantry_y",
            "prismatic",
            "gantry_bridge",
            "gantry_carriage",
            axis=(0, 1, 0),
            lower=0,
            upper=1.5,
            effort=800,
            velocity=1.0,
            comment="y: 1.5 m stroke, 800 N, 1.0 m/s (design)",
        ),
        Joint(
            "gantry_z",
            "prismatic",
            "gantry_carriage",
            "gantry_ram",
            xyz=(0.25, 0, GANTRY_HEIGHT - 0.1),
            axis=(0, 0, 1),
            lower=-0.8,
            upper=0.0,
            effort=600,
            velocity=0.5,
            comment="z: 0.8 m stroke (0 = top, negative = down), 600 N, 0.5 m/s (design)",
        ),
        Joint(
            "gantry_w",
            "prismatic",
            "gantry_ram",
            "gantry_quill",
            axis=(0, 0, 1),
            lower=-0.2,
            upper=0.0,
            effort=200,
            velocity=0.2,
            comment="w: quill, 0.2 m stroke along z, 200 N, 0.2 m/s (design)",
        ),
        Joint("gantry_tool_joint", "fixed", "gantry_quill", "gantry_tool", xyz=(0, 0, -0.05)),
        Joint(
            "gantry_tcp_joint",
            "fixed",
            "gantry_tool",
            "gantry_tcp",
            xyz=(0, 0, -0.15),
            rpy=(PI, 0, 0),
            comment="TCP at the tool tip, z pointing down (out of the tool)",
        ),
    ]
    return urdf(
        "gantry",
        "Cartesian gantry x-y-z-w, all prismatic: a project design (robots/README.md).",
        links,
        joints,
    )


# -- UR5e on a linear track
# ------------------------------------------------------------------------

# Published standard DH (Universal Robots): T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
UR5E_DH = [  # a, d, alpha
    (0.0, 0.1625, PI / 2),
    (-0.425, 0.0, 0.0),
    (-0.3922, 0.0, 0.0),
    (0.0, 0.1333, PI / 2),
    (0.0, 0.0997, -PI / 2),
    (0.0, 0.0996, 0.0),
]
UR5E_MASS = [3.761, 8.058, 2.846, 1.37, 1.3, 0.365]  # published
UR5E_COM_DH = [  # published, in DH link frame i
    (0, -0.02561, 0.00193),
    (0.2125, 0, 0.11336),
    (0.15, 0, 0.0265),
    (0, -0.0018, 0.01634),
    (0, 0.0018, 0.01634),
    (0, 0, -0.001159),
]
UR5E_EFFORT = [150, 150, 150, 28, 28, 28]  # N m, published
UR5E_SPEED = np.deg2rad(180.0)  # rad/s, UR5e data sheet: 180 deg/s every joint
UR5E_NAMES = ["shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3"]
UR5E_LINKS = [
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
]
# ESTIMATED inertias: solid cylinders (radius, length) about the COM; upper arm and forearm along
# the DH x axis (the tube), the others along the joint housing axis (DH z of the link frame).
UR5E_CYL = [
    (0.06, 0.15, "z"),
    (0.054, 0.50, "x"),
    (0.04, 0.45, "x"),
    (0.04, 0.12, "z"),
    (0.04, 0.12, "z"),
    (0.032, 0.04, "z"),
]
UR5E_BASE_MASS = 2.9  # kg, estimate: 20.6 kg published arm weight minus the six link masses

# Track design (a project choice): floor rail along x, 0 .. 2.0 m stroke,
# carriage 25 kg (carriage + adapter plate), drive 1000 N continuous (rack and pinion class:
# 46 kg moving at 2 m/s^2 is ~100 N, the rest is for process forces along the rail), 1.0 m/s.
TRACK_STROKE = 2.0
TRACK_HEIGHT = 0.25  # m: UR base frame (DH frame 0) above the track base frame at any stroke
TRACK_CARRIAGE_MASS = 25.0
TRACK_FORCE = 1000.0


def dh_transform(a, d, alpha, theta=0.0):
    T = np.eye(4)
    T[:3, :3] = rot_z(theta) @ rot_x(alpha)
    T[:3, 3] = rot_z(theta) @ np.array([a, 0, d])
    return T


def make_ur5e_track():
    links = [
        Link(
            "track_base",
            0,
            shapes=[Shape("box", (TRACK_STROKE + 0.6, 0.3, 0.08), (TRACK_STROKE / 2, 0, 0.04))],
            material="dark",
            comment="floor rail (fixed base), 2.0 m stroke",
        ),
        Link(
            "track_carriage",
            TRACK_CARRIAGE_MASS,
            (0, 0, 0.165),
            box_inertia(TRACK_CARRIAGE_MASS, 0.5, 0.4, 0.17),
            [Shape("box", (0.5, 0.4, 0.17), (0, 0, 0.165))],
            "orange",
            "carriage 25 kg (design): from the rail top (0.08 m) to the UR base (0.25 m)",
        ),
        Link(
            "base_link",
            UR5E_BASE_MASS,
            (0, 0, 0.03),
            cylinder_inertia(UR5E_BASE_MASS, 0.075, 0.09),
            [Shape("cylinder", (0.075, 0.09), (0, 0, 0.045))],
            "blue",
            "UR5e base = DH frame 0; mass 2.9 kg ESTIMATE (20.6 kg minus links)",
        ),
    ]
    joints = [
        Joint(
            "track_joint",
            "prismatic",
            "track_base",
            "track_carriage",
            axis=(1, 0, 0),
            lower=0.0,
            upper=TRACK_STROKE,
            effort=TRACK_FORCE,
            velocity=1.0,
            comment="linear track: 2.0 m stroke, 1000 N, 1.0 m/s (design)",
        ),
        Joint(
            "track_mount",
            "fixed",
            "track_carriage",
            "base_link",
            xyz=(0, 0, TRACK_HEIGHT),
            comment="UR base (DH frame 0) 0.25 m above the track base frame, on the carriage top "
            "(design)",
        ),
    ]
    # URDF link i frame = DH frame i-1 turned by theta_i, so that joint i turns about its own z:
    # joint i origin = Tz(d_{i-1}) Tx(a_{i-1}) Rx(alpha_{i-1}) (identity for joint 1).
    parent = "base_link"
    prev = (0.0, 0.0, 0.0)
    for i in range(6):
        a, d, alpha = UR5E_DH[i]
        A = dh_transform(a, d, alpha)  # link i frame -> DH frame i (fixed in link i)
        com = A[:3, :3] @ np.array(UR5E_COM_DH[i]) + A[:3, 3]
        r, h, ax = UR5E_CYL[i]
        R_cyl = A[:3, :3] @ (z_to((1, 0, 0)) if ax == "x" else np.eye(3))
        I = cylinder_inertia(UR5E_MASS[i], r, h, R_cyl)
        nxt = A[:3, 3]
        housing_r = 0.045 if i < 3 else 0.038
        shapes = [
            Shape("cylinder", (housing_r, 0.12 if i < 3 else 0.09), (0, 0, 0)),
            segment((0, 0, 0), nxt, housing_r * 0.8),
        ]
        links.append(
            Link(
                UR5E_LINKS[i],
                UR5E_MASS[i],
                tuple(com),
                I,
                shapes,
                "grey" if i % 2 else "blue",
                f"mass and COM published (COM moved from DH frame {i + 1} into this frame); "
                f"inertia ESTIMATE: solid cylinder r={r} h={h} along DH {ax}",
            )
        )
        pa, pd, palpha = prev
        joints.append(
            Joint(
                f"{UR5E_NAMES[i]}_joint",
                "revolute",
                parent,
                UR5E_LINKS[i],
                (pa, 0, pd),
                (palpha, 0, 0),
                (0, 0, 1),
                -2 * PI,
                2 * PI,
                UR5E_EFFORT[i],
                UR5E_SPEED,
                comment=f"DH joint {i + 1}: origin = DH row {i} (a, d, alpha); effort published",
            )
        )
        parent = UR5E_LINKS[i]
        prev = (a, d, alpha)
    a, d, alpha = prev
    links.append(Link("tool0"))
    joints.append(
        Joint(
            "wrist_3_link-tool0_fixed_joint",
            "fixed",
            "wrist_3_link",
            "tool0",
            (a, 0, d),
            (alpha, 0, 0),
            comment="tool0 = DH frame 6 (flange)",
        )
    )
    links.append(
        Link(
            "tool",
            0.3,
            (0, 0, 0.05),
            cylinder_inertia(0.3, 0.02, 0.1),
            [Shape("cylinder", (0.02, 0.1), (0, 0, 0.05))],
            "yellow",
            "generic 0.3 kg tool (design)",
        )
    )
    joints.append(Joint("tool0-tool_fixed_joint", "fixed", "tool0", "tool"))
    links.append(Link("tcp"))
    joints.append(
        Joint(
            "tool-tcp_fixed_joint",
            "fixed",
            "tool",
            "tcp",
            (0, 0, 0.1),
            comment="TCP 0.10 m along tool0 z (design)",
        )
    )
    return urdf(
        "ur5e_track",
        "UR5e (published DH, masses, COMs, torques) on a linear track (design); "
        "inertias ESTIMATES (robots/README.md).",
        links,
        joints,
    )


def yaml_safe(text: str) -> str:
    """Keep the URDF a valid YAML plain scalar, so that ``-p robot_description:="$(cat f.urdf)"``
    (rcl parses the value as YAML) works: no ': ' or ' #' in comments."""

    def fix(m):
        return "<!--" + m.group(1).replace(": ", " - ").replace(" #", " no. ") + "-->"

    text = re.sub(r"<!--(.*?)-->", fix, text, flags=re.S)
    assert ": " not in text and " #" not in text, (
        "a ': ' or ' #' outside comments breaks -p robot_description"
    )
    return text


def main():
    OUT.mkdir(exist_ok=True)
    efforts, worst = yumi_efforts()
    print(
        "yumi worst static gravity torque (N m):",
        np.round(worst, 3).tolist(),
        "-> effort",
        efforts,
    )
    right, both = make_yumi(efforts)
    files = {
        "yumi_right": right,
        "yumi": both,
        "gantry": make_gantry(),
        "ur5e_track": make_ur5e_track(),
    }
    for name, text in files.items():
        (OUT / f"{name}.urdf").write_text(yaml_safe(text))
        print("wrote", OUT / f"{name}.urdf")


if __name__ == "__main__":
    main()
