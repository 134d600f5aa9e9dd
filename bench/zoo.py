"""The robot zoo: every arm of six or more joints of example-robot-data, as a user loads it.

One table (``ROBOTS``) shared by the zoo tests (``test/test_zoo.py``) and the zoo benchmark
(``bench/zoo_bench.py``): the URDF (a path inside example-robot-data's ``robots`` folder), the TCP
frame (the flange or end-effector link the package names), the base frame when the URDF's root is
not the one a user would pick, and the joints a user would lock explicitly (only where the robot
has a second arm that the task does not move). Nothing else: no SRDF, no joint weights, no
effort limits, no collision settings. Collision is on (the default) and the product's automatic
pair rule decides which pairs are checked, as for a user's own URDF.

What example-robot-data 6.0.0 ships and what the zoo does with it (``SHIPPED`` lists the URDFs
that are not zoo entries and why): fixed-base arms (Panda, UR3/UR5/UR10, Kinova Jaco2 j2s6s200
(the package has no Gen3), xArm7, Z1, SO-101, the TALOS left arm), mobile manipulators (TIAGo,
TIAGo Pro, PR2, Baxter), arms mounted on legged robots (ANYmal + Kinova, B1 + Z1) and the arms
of the humanoids (TALOS, Romeo, iCub, G1, Centauro, Alex), each from its torso link.

Every entry either works (``expected_failure`` None) or says why it cannot
(``expected_failure``: the reason; the test asserts that it fails that way).
"""

import importlib.metadata
import os
from dataclasses import dataclass, field
from typing import Dict, Optional

PACKAGE = "example-robot-data"


@dataclass(frozen=True)
class ZooRobot:
    """One arm of the zoo. ``urdf``: relative to example-robot-data's ``robots`` folder;
    ``locked``: joint name -> value (rad | m) a user would lock; ``push``: N, the force the tool
    exerts in the zoo's tasks (a light press that the arm's effort limits carry);
    ``expected_failure``: None, or why this robot cannot work (the tests assert that it fails
    with a message containing ``match``)."""

    name: str
    urdf: str
    tcp_frame: str
    base_frame: Optional[str] = None
    locked: Dict[str, float] = field(default_factory=dict)
    push: float = 10.0
    expected_failure: Optional[str] = None
    match: str = ""  # with expected_failure: a text the failure's message contains
    srdf: Optional[str] = None  # the package's SRDF (robots/ relative): bench comparison only
    note: str = ""


_BAXTER_LEFT = ("left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2")
# Baxter's left arm held where the robot's own "tucked"-like neutral keeps it clear of the torso
# (s1 -1.0 rad raises the shoulder; e1 2.0 rad folds the elbow)
BAXTER_LEFT_TUCKED = dict(zip(_BAXTER_LEFT, (0.0, -1.0, 0.0, 2.0, 0.0, 0.0, 0.0)))

ROBOTS = (
    ZooRobot(
        "panda",
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        push=20.0,
        srdf="panda_description/srdf/panda.srdf",
    ),
    ZooRobot("ur3", "ur_description/urdf/ur3_robot.urdf", "tool0", push=10.0),
    ZooRobot("ur5", "ur_description/urdf/ur5_robot.urdf", "tool0", push=20.0),
    ZooRobot("ur10", "ur_description/urdf/ur10_robot.urdf", "tool0", push=20.0),
    ZooRobot(
        "kinova_j2s6s200",
        "kinova_description/robots/kinova.urdf",
        "j2s6s200_end_effector",
        push=10.0,
    ),
    ZooRobot("xarm7", "xarm_description/urdf/xarm7.urdf", "link_eef", push=10.0),
    ZooRobot("z1", "z1_description/urdf/z1.urdf", "gripperStator", push=5.0),
    ZooRobot("so101", "so_arm_description/urdf/so101.urdf", "gripper_frame_link", push=0.5),
    ZooRobot(
        "talos_left_arm",
        "talos_data/robots/talos_left_arm.urdf",
        "gripper_left_base_link",
        push=10.0,
    ),
    ZooRobot("tiago", "tiago_description/robots/tiago_no_hand.urdf", "arm_tool_link", push=10.0),
    ZooRobot(
        "tiago_pro",
        "tiago_pro_description/robots/tiago_pro.urdf",
        "arm_right_tool_link",
        push=10.0,
    ),
    ZooRobot("pr2_right", "pr2_description/urdf/pr2.urdf", "r_gripper_tool_frame", push=10.0),
    ZooRobot(
        "baxter_right",
        "baxter_description/urdf/baxter.urdf",
        "right_gripper",
        locked=BAXTER_LEFT_TUCKED,
        push=10.0,
        note="right_upper_shoulder / right_upper_elbow is closer than 10 mm in >= 95 % of the "
        "rule's sample but can overlap (-45 mm there): checked at margin 0 "
        "(pair_rule.REDUCED_MARGIN), not dropped",
    ),
    ZooRobot(
        "anymal_kinova",
        "anymal_b_simple_description/robots/anymal-kinova.urdf",
        "j2s6s200_end_effector",
        push=10.0,
    ),
    ZooRobot("b1_z1", "b1_description/urdf/b1-z1.urdf", "gripperStator", push=5.0),
    # humanoids: one arm each, from the torso link (the legs, the waist and the other arm held)
    ZooRobot(
        "talos_arm",
        "talos_data/robots/talos_reduced.urdf",
        "gripper_left_base_link",
        base_frame="torso_2_link",
    ),
    ZooRobot(
        "romeo_arm",
        "romeo_description/urdf/romeo_small.urdf",
        "l_wrist",
        "torso",
        push=5.0,
        note="as Baxter's: LElbowYawLink / l_wrist is never more than 6.2 mm apart in the rule's "
        "sample but can overlap (-1.4 mm there): checked at margin 0, not dropped",
    ),
    ZooRobot(
        "icub_arm",
        "icub_description/robots/icub_reduced.urdf",
        "l_hand",
        "chest",
        push=2.0,
        note="the convex hull of the chest mesh covers much of the space in front of the chest "
        "and chest / l_forearm is kept: some poses are NO_ADMISSIBLE (zoo bench)",
    ),
    ZooRobot(
        "g1_arm",
        "g1_description/urdf/g1_29dof_rev_1_0.urdf",
        "left_rubber_hand",
        "torso_link",
        push=5.0,
    ),
    ZooRobot(
        "centauro_arm",
        "centauro_description/urdf/centauro.urdf",
        "arm1_8",
        "torso_2",
        expected_failure="coal cannot build the convex hull of the pelvis collision mesh (a hull "
        "vertex with more than 255 neighbours), and every pair needs a hull for its signed "
        "distance: the model is refused with collision on (it works with collision false)",
        match="coal cannot build the convex hull of the mesh of 'pelvis_0'",
    ),
    ZooRobot(
        "alex_arm", "alex_description/urdf/alex_nub_hands.urdf", "leftNub", "Torso", push=5.0
    ),
)
BY_NAME = {r.name: r for r in ROBOTS}

# URDFs of the package that are no zoo entry, and why (the zoo's docstring and docs/benchmarks.md)
SHIPPED = {
    "ur_description/urdf/ur3.urdf": "an empty robot (no joints)",
    "ur_description/urdf/ur*_joint_limited_robot.urdf, ur*_gripper.urdf": "the same UR arms "
    "with +-pi limits or a gripper: the zoo takes the full-range *_robot.urdf",
    "tiago_description/robots/tiago.urdf, tiago_dual.urdf": "the TIAGo arm of tiago_no_hand.urdf "
    "with a hand (and a second arm): the issue's case is tiago_no_hand.urdf",
    "talos_full_v2*.urdf, talos_reduced_*.urdf, romeo.urdf, romeo_laas_small.urdf, icub.urdf, "
    "g1_29dof_with_hand_rev_1_0.urdf, alex_psyonic_hands.urdf, alex_sake_hands.urdf": "other "
    "variants of the humanoids whose arm the zoo takes (more hand joints, other shapes)",
    "legged robots, hands, flying arms, pendulums, human": "no arm of six or more joints",
}


def share_folder() -> str:
    """example-robot-data's ``share`` folder (what ``package://example-robot-data/`` means)."""
    for f in importlib.metadata.files(PACKAGE):
        s = str(f)
        if s.endswith("robots/panda_description/urdf/panda.urdf"):
            return str(f.locate()).split(os.sep + "example-robot-data" + os.sep)[0]
    raise FileNotFoundError(f"{PACKAGE} is not installed (requirements.lock pins it)")


def urdf_path(robot: ZooRobot, relative: Optional[str] = None) -> str:
    """The absolute path of the robot's URDF file (or of another file of the package)."""
    relative = relative or robot.urdf
    path = os.path.join(share_folder(), PACKAGE, "robots", relative)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{PACKAGE} has no {relative}")
    return path


def load(robot: ZooRobot, **kw):
    """The robot as a user loads it: ``RobotModel.from_urdf(URDF file, tcp_frame)`` (+ the base
    frame and locked joints of the table), no SRDF; keyword arguments go to ``from_urdf``
    (``locked_joints`` adds to the table's)."""
    from loadopt_ros.model import RobotModel

    locked = {**robot.locked, **(kw.pop("locked_joints", None) or {})}
    return RobotModel.from_urdf(
        urdf_path(robot), robot.tcp_frame, robot.base_frame, locked or None, **kw
    )
