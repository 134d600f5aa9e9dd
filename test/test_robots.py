"""Shipped robot models (robots/*.urdf, config/*.yaml) and their registry loadopt_ros.robots.

Forward kinematics is checked against independent computations written here from the published
figures (robots/README.md): the YuMi origin table, the UR5e standard DH table.
"""

import sys
import types
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from loadopt_ros import robots
from loadopt_ros.exceptions import ModelError

NAMES = ["gantry", "ur5e_track", "yumi", "yumi_right"]
REVOLUTE = ("JointModelRZ", "JointModelRevoluteUnaligned")
PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


def load(name):
    model = pin.buildModelFromUrdf(str(robots.model_info(name).urdf_path))
    return model, model.createData()


def kinds(model):
    return [model.joints[i].shortname() for i in range(1, model.njoints)]


def se3(xyz, rpy):
    T = np.eye(4)
    T[:3, :3] = pin.rpy.rpyToMatrix(*rpy)
    T[:3, 3] = xyz
    return T


def rot_z(t):
    T = np.eye(4)
    T[:2, :2] = [[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]
    return T


def frame_pose(model, data, q, frame):
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(frame)].homogeneous


# -- loading, joint types, frames, inertias
# --------------------------------------------------------


def test_registry_lists_the_four_models():
    assert robots.model_names() == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_model_loads_with_primitive_geometry(name):
    info = robots.model_info(name)
    model, collision, visual = pin.buildModelsFromUrdf(str(info.urdf_path))
    assert collision.ngeoms > 0 and visual.ngeoms == collision.ngeoms
    text = info.urdf_path.read_text()
    assert "<mesh" not in text and "<capsule" not in text
    assert "<color rgba" in text
    for geom in collision.geometryObjects:
        assert type(geom.geometry).__name__ in ("Box", "Cylinder", "Sphere")
    for frame in (info.base_frame, info.tcp_frame):
        assert model.existFrame(frame), f"{name}: frame {frame} missing"


@pytest.mark.parametrize(
    "name, expected",
    [
        ("yumi_right", ["R"] * 7),
        ("yumi", ["R"] * 14),
        ("gantry", ["P"] * 4),
        ("ur5e_track", ["P"] + ["R"] * 6),
    ],
)
def test_joint_types_and_counts(name, expected):
    model, _ = load(name)
    got = ["R" if k in REVOLUTE else "P" if k in PRISMATIC else k for k in kinds(model)]
    assert got == expected
    assert model.nq == model.nv == len(expected)


@pytest.mark.parametrize("name", NAMES)
def test_inertias_physically_valid_and_limits_set(name):
    model, _ = load(name)
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        assert inertia.mass > 0
        ev = np.linalg.eigvalsh(inertia.inertia)  # about the COM
        assert ev.min() > 0
        assert ev[0] + ev[1] >= ev[2] - 1e-12
    assert np.all(model.effortLimit > 0)
    assert np.all(model.velocityLimit > 0)
    assert np.all(model.lowerPositionLimit < model.upperPositionLimit)


def test_yumi_masses_add_up_to_published_total():
    model, _ = load("yumi")
    assert sum(model.inertias[i].mass for i in range(model.njoints)) == pytest.approx(
        38.0, abs=1e-9
    )


def test_yumi_right_limits_from_table():
    model, _ = load("yumi_right")
    deg = {  # published, chain order (robots/README.md)
        "yumi_joint_1_r": (-168.5, 168.5),
        "yumi_joint_2_r": (-143.5, 43.5),
        "yumi_joint_7_r": (-168.5, 168.5),
        "yumi_joint_3_r": (-123.5, 80.0),
        "yumi_joint_4_r": (-290, 290),
        "yumi_joint_5_r": (-88, 138),
        "yumi_joint_6_r": (-229, 229),
    }
    assert [model.names[i] for i in range(1, model.njoints)] == list(deg)
    for name, (lo, hi) in deg.items():
        idx = model.idx_qs[model.getJointId(name)]
        assert model.lowerPositionLimit[idx] == pytest.approx(np.deg2rad(lo))
        assert model.upperPositionLimit[idx] == pytest.approx(np.deg2rad(hi))
    # small wrist, larger shoulder (estimates): wrist joints a few N m at most
    assert model.effortLimit[-3:].max() <= 5.0 and model.effortLimit[:2].min() >= 10.0


# -- forward kinematics against independent computations
# -------------------------------------------

YUMI_TABLE = [  # published origins xyz, rpy, chain order (robots/README.md)
    ((0.05355, -0.0725, 0.41492), (-0.9795, -0.5682, -2.3155)),
    ((0.03, 0.0, 0.1), (np.pi / 2, 0, 0)),
    ((-0.03, 0.17283, 0.0), (-np.pi / 2, 0, 0)),
    ((-0.04188, 0.0, 0.07873), (np.pi / 2, -np.pi / 2, 0)),
    ((0.0405, 0.16461, 0.0), (-np.pi / 2, 0, 0)),
    ((-0.027, 0, 0.10039), (np.pi / 2, 0, 0)),
    ((0.027, 0.029, 0.0), (-np.pi / 2, 0, 0)),
]


def yumi_tcp_by_hand(q):
    T = np.eye(4)
    for (xyz, rpy), qi in zip(YUMI_TABLE, q):
        T = T @ se3(xyz, rpy) @ rot_z(qi)
    return T @ se3((0, 0, 0.136), (0, 0, 0))


def test_yumi_right_fk_matches_the_origin_table():
    model, data = load("yumi_right")
    # joint 1 sits where the table puts it, whatever q
    pin.forwardKinematics(model, data, pin.randomConfiguration(model))
    assert np.allclose(data.oMi[1].translation, [0.05355, -0.0725, 0.41492])
    rng = np.random.default_rng(4)
    for q in [
        np.zeros(7),
        *(pin.randomConfiguration(model) for _ in range(3)),
        rng.uniform(-1, 1, 7),
    ]:
        assert np.allclose(
            frame_pose(model, data, q, "yumi_tcp_r"), yumi_tcp_by_hand(q), atol=1e-9
        )


def test_yumi_tcp_is_0136_from_link7_along_z():
    model, data = load("yumi_right")
    q = pin.randomConfiguration(model)
    l7 = frame_pose(model, data, q, "yumi_link_7_r")
    tcp = frame_pose(model, data, q, "yumi_tcp_r")
    assert np.allclose(tcp[:3, 3], l7[:3, 3] + 0.136 * l7[:3, 2])


def test_yumi_both_arms_right_arm_is_yumi_right_and_left_mirrors_it():
    both, dboth = load("yumi")
    one, done = load("yumi_right")
    q1 = pin.randomConfiguration(one)
    q = pin.neutral(both)
    for i in range(1, one.njoints):
        q[both.idx_qs[both.getJointId(one.names[i])]] = q1[one.idx_qs[i]]
    assert np.allclose(
        frame_pose(both, dboth, q, "yumi_tcp_r"), frame_pose(one, done, q1, "yumi_tcp_r")
    )
    # at q = 0 the left TCP is (to the ~1 mrad of the published left rpy) the y-mirror of the right
    q0 = pin.neutral(both)
    r = frame_pose(both, dboth, q0, "yumi_tcp_r")[:3, 3]
    l_ = frame_pose(both, dboth, q0, "yumi_tcp_l")[:3, 3]
    assert np.allclose(l_, r * [1, -1, 1], atol=3e-3)


UR5E_DH = [
    (0, 0.1625, np.pi / 2),
    (-0.425, 0, 0),
    (-0.3922, 0, 0),
    (0, 0.1333, np.pi / 2),
    (0, 0.0997, -np.pi / 2),
    (0, 0.0996, 0),
]
TRACK_HEIGHT = 0.25  # robots/README.md: UR base 0.25 m above track_base, track along x


def dh(a, d, alpha, theta):
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ]
    )


def ur5e_track_fk(q):
    T = np.eye(4)
    T[:3, 3] = [q[0], 0, TRACK_HEIGHT]
    for (a, d, alpha), theta in zip(UR5E_DH, q[1:]):
        T = T @ dh(a, d, alpha, theta)
    return T


def test_ur5e_track_fk_matches_published_dh():
    model, data = load("ur5e_track")
    rng = np.random.default_rng(7)
    configs = [
        np.zeros(7),
        np.r_[1.3, np.zeros(6)],
        np.r_[0.4, 0, -np.pi / 2, 0, -np.pi / 2, 0, 0],
        np.r_[2.0, 0.3, -1.2, 1.9, -0.4, 1.1, -2.5],
        *(np.r_[rng.uniform(0, 2), rng.uniform(-2 * np.pi, 2 * np.pi, 6)] for _ in range(4)),
    ]
    for q in configs:
        assert np.allclose(frame_pose(model, data, q, "tool0"), ur5e_track_fk(q), atol=1e-6), q
    # hand-checked: all zero -> the arm stretched along -x: x = -(0.425 + 0.3922), y = -(0.1333 +
    # 0.0996)
    tool0 = frame_pose(model, data, np.zeros(7), "tool0")[:3, 3]
    assert np.allclose(tool0, [-0.8172, -0.2329, 0.25 + 0.1625 - 0.0997], atol=1e-9)
    tcp = frame_pose(model, data, np.zeros(7), "tcp")
    assert np.allclose(
        tcp[:3, 3], tool0 + 0.10 * frame_pose(model, data, np.zeros(7), "tool0")[:3, 2]
    )


def test_ur5e_coms_are_the_published_ones_in_dh_frames():
    model, data = load("ur5e_track")
    coms = [
        (0, -0.02561, 0.00193),
        (0.2125, 0, 0.11336),
        (0.15, 0, 0.0265),
        (0, -0.0018, 0.01634),
        (0, 0.0018, 0.01634),
        (0, 0, -0.001159),
    ]
    masses = [3.761, 8.058, 2.846, 1.37, 1.3, 0.365]
    q = np.r_[0.7, 0.4, -1.0, 1.2, -0.5, 0.9, 0.3]
    pin.forwardKinematics(model, data, q)
    T = np.eye(4)
    T[:3, 3] = [q[0], 0, TRACK_HEIGHT]
    for i in range(6):
        T = T @ dh(*UR5E_DH[i], q[i + 1])
        jid = model.getJointId(
            ["shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3"][i]
            + "_joint"
        )
        mass, com = masses[i], T[:3, :3] @ coms[i] + T[:3, 3]
        # pinocchio merges the fixed 0.3 kg tool (COM 0.05 m along tool0 z = DH z6) into wrist_3
        if i == 5:
            tool_com = T[:3, 3] + 0.05 * T[:3, 2]
            com = (mass * com + 0.3 * tool_com) / (mass + 0.3)
            mass += 0.3
        inertia = model.inertias[jid]
        assert inertia.mass == pytest.approx(mass)
        assert np.allclose(data.oMi[jid].act(inertia.lever), com, atol=1e-9)
    assert list(model.effortLimit) == [1000.0, 150, 150, 150, 28, 28, 28]


def test_gantry_fk_by_hand():
    model, data = load("gantry")
    q = np.array([0.5, 0.7, -0.3, -0.1])
    tcp = frame_pose(model, data, q, "gantry_tcp")
    # x + 0.25 ram offset; y; 1.4 ram joint - 0.05 tool - 0.15 TCP + z + w; tool z pointing down
    assert np.allclose(tcp[:3, 3], [0.75, 0.7, 1.2 - 0.3 - 0.1])
    assert np.allclose(tcp[:3, :3], np.diag([1, -1, -1]), atol=1e-9)


def test_gantry_loads_do_not_depend_on_the_configuration():
    model, data = load("gantry")
    tcp = model.getFrameId("gantry_tcp")
    w = np.array([30.0, -20.0, 50.0, 1.0, 2.0, 3.0])
    loads = []
    for _ in range(10):
        q = pin.randomConfiguration(model)
        g = pin.computeGeneralizedGravity(model, data, q)
        J = pin.computeFrameJacobian(model, data, q, tcp, pin.LOCAL_WORLD_ALIGNED)
        loads.append(g + J.T @ w)
    assert np.allclose(loads, loads[0], atol=1e-9)
    # by hand: x, y see only the force; z holds ram + quill + tool (13 kg), w quill + tool (3 kg)
    assert np.allclose(loads[0], [30, -20, 13 * 9.81 + 50, 3 * 9.81 + 50], atol=1e-9)


# -- parameter files
# ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_config_parses_and_names_existing_frames_and_joints(name):
    path = robots.config_dir() / f"{name}.yaml"
    params = robots.parameters_from_file(path)
    assert params["robot_model"] == name
    model, _ = load(name)
    assert model.existFrame(params["base_frame"]) and model.existFrame(params["tcp_frame"])
    names, positions = (
        params.get("locked_joints.names", []),
        params.get("locked_joints.positions", []),
    )
    assert len(names) == len(positions)
    for joint, value in zip(names, positions):
        jid = model.getJointId(joint)
        assert jid < model.njoints, f"{name}: locked joint {joint} missing"
        idx = model.idx_qs[jid]
        assert model.lowerPositionLimit[idx] <= value <= model.upperPositionLimit[idx]
    assert params["objective"] in ("rms", "max", "force")
    assert params["service_introspection"] in ("off", "metadata", "contents")
    for key, value in params.items():  # ROS 2 cannot type an empty array
        assert value != [], f"{name}: parameter {key} is an empty list"


def test_yumi_locks_the_left_arm_and_uses_the_right_tcp():
    info = robots.model_info("yumi")
    assert info.tcp_frame == "yumi_tcp_r"
    assert sorted(info.locked_joints) == sorted(f"yumi_joint_{k}_l" for k in "1234567")
    model, _ = load("yumi")
    reduced = pin.buildReducedModel(
        model, [model.getJointId(j) for j in info.locked_joints], pin.neutral(model)
    )
    assert [reduced.names[i] for i in range(1, reduced.njoints)] == [
        f"yumi_joint_{k}_r" for k in "1273456"
    ]


# -- registry behaviour
# ------------------------------------------------------------------------------


def test_model_info_fields():
    info = robots.model_info("ur5e_track")
    assert isinstance(info, robots.ShippedModel)
    assert info.urdf_path == robots.robots_dir() / "ur5e_track.urdf" and info.urdf_path.is_file()
    assert (info.base_frame, info.tcp_frame, info.locked_joints) == ("track_base", "tcp", {})
    assert info.default_joint_weights is None and info.description
    with pytest.raises(Exception):
        info.name = "other"  # frozen


def test_unknown_name_lists_valid_names():
    with pytest.raises(ModelError) as err:
        robots.model_info("yumi_left")
    for name in NAMES:
        assert name in str(err.value)
    assert "yumi_left" in str(err.value)


def test_resolve_model_accepts_names_and_urdf_paths(tmp_path):
    assert robots.resolve_model("gantry") == robots.model_info("gantry")
    urdf = tmp_path / "mine.urdf"
    urdf.write_text(robots.model_info("gantry").urdf_path.read_text())
    user = robots.resolve_model(str(urdf))
    assert user.urdf_path == urdf.resolve() and user.base_frame is None and user.tcp_frame is None
    assert user.locked_joints == {} and user.name == "mine"
    assert robots.resolve_model(urdf).urdf_path == urdf.resolve()
    with pytest.raises(ModelError, match="valid names"):
        robots.resolve_model(str(tmp_path / "missing.urdf"))


def test_installed_layout_falls_back_to_ament_share(tmp_path, monkeypatch):
    share = tmp_path / "share" / "loadopt_ros"
    for sub in ("robots", "config"):
        (share / sub).mkdir(parents=True)
        src = getattr(robots, f"{sub}_dir")()
        for f in src.iterdir():
            if f.is_file():  # sub-folders (config/cells) are not needed here
                (share / sub / f.name).write_bytes(f.read_bytes())
    fake = types.ModuleType("ament_index_python.packages")
    fake.get_package_share_directory = lambda pkg: str(share) if pkg == "loadopt_ros" else None
    monkeypatch.setitem(sys.modules, "ament_index_python", types.ModuleType("ament_index_python"))
    monkeypatch.setitem(sys.modules, "ament_index_python.packages", fake)
    monkeypatch.setattr(robots, "_SOURCE_ROOT", tmp_path / "not_a_source_tree")
    assert robots.robots_dir() == share / "robots"
    assert robots.config_dir() == share / "config"
    assert robots.model_info("yumi").urdf_path == share / "robots" / "yumi.urdf"


def test_no_source_tree_and_no_ament_is_a_model_error(tmp_path, monkeypatch):
    monkeypatch.setattr(robots, "_SOURCE_ROOT", tmp_path)
    monkeypatch.setitem(sys.modules, "ament_index_python.packages", None)  # import fails
    with pytest.raises(ModelError, match="robots"):
        robots.robots_dir()


def test_source_tree_layout():
    root = Path(robots.__file__).resolve().parent.parent
    assert robots.robots_dir() == root / "robots"
    assert robots.config_dir() == root / "config"


@pytest.mark.parametrize("name", ["yumi_right", "yumi", "gantry", "ur5e_track"])
def test_urdf_survives_ros_args_yaml(name):
    """`-p robot_description:="$(cat robots/X.urdf)"`: rcl parses the value as YAML; it must come
    back as one string that is still the same robot."""

    text = (robots.robots_dir() / f"{name}.urdf").read_text()
    value = yaml.safe_load(text)
    assert isinstance(value, str)
    a = pin.buildModelFromXML(text)
    b = pin.buildModelFromXML(value)
    assert a.nq == b.nq and [a.names[i] for i in range(a.njoints)] == [
        b.names[i] for i in range(b.njoints)
    ]
