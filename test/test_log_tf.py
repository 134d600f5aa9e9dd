"""The log's Foxglove-facing channels: ``/robot_description`` and the proposals on ``/tf``.

Read back by an independent reader (rosbags' AnyReader, not the project's reader); the TF chain
of every logged proposal, composed from the base frame to the TCP, is checked against forward
kinematics computed here with pinocchio on the full URDF (locked joints at their values), and
the URDF tree's own FK against pinocchio for every link of the shipped models.
"""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from loadopt_interfaces.srv import ComputeBestConfiguration

from loadopt_ros import robots
from loadopt_ros.search import solve
from loadopt_ros.solve_log import SolveLog, read_solve_log
from loadopt_ros.solve_log.definitions import STRING_TYPE, TF_TYPE
from loadopt_ros.solve_log.tf_records import log_path_poses
from loadopt_ros.taskfile import load_task_file
from loadopt_ros.rotations import matrix_to_quat, rpy_to_matrix
from loadopt_ros.urdf_tree import UrdfTree

from solver_common import random_q, shipped
from test_log_schemas import foxglove_resolves

REPO = Path(__file__).resolve().parent.parent
SHIPPED = ("yumi_right", "yumi", "gantry", "ur5e_track")


def pin_full(urdf_xml):
    model = pin.buildModelFromXML(urdf_xml)
    return model, model.createData()


def pin_q(model, positions):
    """The full pinocchio q of ``positions`` (joint name -> value; others 0, continuous as
    cos/sin)."""
    q = pin.neutral(model)
    for j in range(1, model.njoints):
        name, jm = model.names[j], model.joints[j]
        v = float(positions.get(name, 0.0))
        if jm.nq == 2:  # continuous (revolute unbounded): cos, sin
            q[jm.idx_q : jm.idx_q + 2] = [np.cos(v), np.sin(v)]
        elif jm.nq == 1:
            q[jm.idx_q] = v
    return q


def pin_pose(model, data, q, base, frame):
    pin.framesForwardKinematics(model, data, q)
    M = data.oMf[model.getFrameId(base)].actInv(data.oMf[model.getFrameId(frame)])
    return M.homogeneous


def to_matrix(tr):
    T = np.eye(4)
    t, r = tr.translation, tr.rotation
    T[:3, 3] = [t.x, t.y, t.z]
    T[:3, :3] = pin.Quaternion(r.w, r.x, r.y, r.z).toRotationMatrix()
    return T


def chain(transforms, root, leaf):
    """Compose the TF chain root -> leaf from {child: (parent, T parent->child)}."""
    T, frame = np.eye(4), leaf
    while frame != root:
        parent, Tp = transforms[frame]
        T = Tp @ T
        frame = parent
    return T


def test_rpy_and_quaternion_against_pinocchio():
    rng = np.random.default_rng(3)
    for _ in range(50):
        rpy = rng.uniform(-np.pi, np.pi, 3)
        R = rpy_to_matrix(*rpy)
        assert np.allclose(R, pin.rpy.rpyToMatrix(*rpy), atol=1e-12)
        x, y, z, w = matrix_to_quat(R)
        assert w >= 0 and np.allclose(pin.Quaternion(w, x, y, z).toRotationMatrix(), R)


@pytest.mark.parametrize("name", SHIPPED)
def test_urdf_tree_poses_match_pinocchio_for_every_link(name):
    urdf = robots.model_info(name).urdf_path.read_text()
    tree = UrdfTree.from_urdf(urdf)
    model, data = pin_full(urdf)
    rng = np.random.default_rng(7)
    for _ in range(5):
        positions = {
            model.names[j]: float(
                rng.uniform(
                    max(model.lowerPositionLimit[model.joints[j].idx_q], -3.0),
                    min(model.upperPositionLimit[model.joints[j].idx_q], 3.0),
                )
            )
            for j in range(1, model.njoints)
        }
        poses = tree.link_poses(positions)
        q = pin_q(model, positions)
        assert set(poses) == set(tree.links)
        for link, T in poses.items():
            assert np.allclose(T, pin_pose(model, data, q, tree.root, link), atol=1e-9), link


STATIC: dict = {}  # path -> {child: (parent, T)} of its /tf_static


def with_static(path, transforms):
    """A proposal's /tf transforms and the file's /tf_static ones (a viewer's whole tree)."""
    return dict(STATIC.get(str(path), {}), **transforms)


def read_tf(path):
    """[(header stamp ns, {child: (parent, T)})] of /tf, and the /robot_description texts, by
    rosbags. The log times (write times) never decrease, as a reader of a killed node's file
    needs; the stamps carry the proposal's own time."""
    tfs, descriptions, log_times = [], [], []
    with AnyReader([Path(path)]) as reader:
        for con, t, raw in reader.messages():
            log_times.append(t)
            if con.topic == "/tf_static":  # the fixed joints, before any proposal
                assert con.msgtype == TF_TYPE and not tfs
                msg = reader.deserialize(raw, con.msgtype)
                STATIC[str(path)] = {
                    tr.child_frame_id: (tr.header.frame_id, to_matrix(tr.transform))
                    for tr in msg.transforms
                }
            if con.topic == "/tf":
                assert con.msgtype == TF_TYPE
                msg = reader.deserialize(raw, con.msgtype)
                stamps = {
                    tr.header.stamp.sec * 10**9 + tr.header.stamp.nanosec for tr in msg.transforms
                }
                assert len(stamps) == 1, stamps  # one proposal, one time
                tfs.append(
                    (
                        stamps.pop(),
                        {
                            tr.child_frame_id: (tr.header.frame_id, to_matrix(tr.transform))
                            for tr in msg.transforms
                        },
                    )
                )
            elif con.topic == "/robot_description":
                assert con.msgtype == "std_msgs/msg/String"
                descriptions.append(reader.deserialize(raw, con.msgtype).data)
    assert log_times == sorted(log_times)
    return tfs, descriptions


def test_a_logged_solve_on_tf_reproduces_its_tcp_pose(tmp_path):
    model, task = load_task_file(REPO / "examples" / "yumi_push.yaml")
    result = solve(model, task)
    assert result.q is not None
    info = robots.model_info("yumi_right")
    urdf = model.urdf_xml
    log = SolveLog(tmp_path, fsync=False)
    assert log.log_model("m1", urdf, {"robot_model": "yumi_right"}, model.locked_joints)
    response = ComputeBestConfiguration.Response(success=True, status=int(result.status))
    response.configuration.name = list(model.joint_names)
    response.configuration.position = [float(v) for v in result.q]
    request = ComputeBestConfiguration.Request()
    assert log.log_solve(request, response, model_id="m1")
    unreachable = ComputeBestConfiguration.Response(success=False, status=10)
    assert log.log_solve(request, unreachable, model_id="m1")  # no configuration: no /tf
    log.close()
    tfs, descriptions = read_tf(log.path)
    assert descriptions == [urdf]
    assert len(tfs) == 1  # only the answer with a configuration
    joints = UrdfTree.from_urdf(urdf).joints
    moving, fixed = tfs[0][1], STATIC[str(log.path)]
    assert {c.split("/", 1)[1] for c in moving} == {j.child for j in joints if j.type != "fixed"}
    assert {c.split("/", 1)[1] for c in fixed} == {j.child for j in joints if j.type == "fixed"}
    assert fixed and len(moving) + len(fixed) == len(joints)
    transforms = with_static(log.path, moving)
    assert all(child.startswith("loadopt/") for child in transforms)
    T = chain(transforms, "loadopt/" + info.base_frame, "loadopt/" + info.tcp_frame)
    full, data = pin_full(urdf)
    positions = dict(model.locked_joints, **dict(zip(model.joint_names, result.q)))
    expected = pin_pose(full, data, pin_q(full, positions), info.base_frame, info.tcp_frame)
    assert np.allclose(T, expected, atol=1e-9)
    p, R = model.fk(result.q)  # and the held pose: the task's TCP pose (residual ~1e-6)
    assert np.allclose(T[:3, 3], task.position, atol=1e-4)
    assert np.allclose(T[:3, :3], R, atol=1e-9)
    with open(log.path, "rb") as f:  # every schema of the fresh log passes Foxglove's rule
        schemas = make_reader(f).get_summary().schemas.values()
        assert {STRING_TYPE, TF_TYPE} <= {sc.name for sc in schemas}
        assert all(foxglove_resolves(sc.data.decode()) == [] for sc in schemas)
    # the project's own reader still reads the solves and ignores the new channels
    contents = read_solve_log(log.path)
    assert len(contents.solves) == 2 and contents.models["m1"].urdf == urdf


def test_path_waypoints_on_tf_in_order_with_locked_joints(tmp_path):
    model = shipped("ur5e_track")
    info = robots.model_info("ur5e_track")
    rng = np.random.default_rng(11)
    qs = [random_q(model, rng) for _ in range(4)]
    log = SolveLog(tmp_path, fsync=False, tf_prefix="ghost/")
    assert log.log_model("m2", model.urdf_xml, {}, model.locked_joints)
    result = {
        "trajectory": {
            "joint_names": list(model.joint_names),
            "points": [{"positions": list(q)} for q in qs],
        }
    }
    assert log_path_poses(log, "m2", result, 1_000_000_000, 1_300_000_000)
    assert not log_path_poses(log, "unknown", result, 0, 1)  # no tree for that model
    log.close()
    tfs, descriptions = read_tf(log.path)
    assert descriptions == [model.urdf_xml]
    assert [t for t, _ in tfs] == [1_000_000_000, 1_100_000_000, 1_200_000_000, 1_300_000_000]
    full, data = pin_full(model.urdf_xml)
    for (_t, transforms), q in zip(tfs, qs):
        transforms = with_static(log.path, transforms)
        T = chain(transforms, "ghost/" + info.base_frame, "ghost/" + info.tcp_frame)
        p, R = model.fk(q)
        assert np.allclose(T[:3, 3], p, atol=1e-9) and np.allclose(T[:3, :3], R, atol=1e-9)
        positions = dict(model.locked_joints, **dict(zip(model.joint_names, q)))
        expected = pin_pose(full, data, pin_q(full, positions), info.base_frame, info.tcp_frame)
        assert np.allclose(T, expected, atol=1e-9)


def test_mimic_joint_and_default_axis():
    urdf = """<robot name="m">
      <link name="a"/><link name="b"/><link name="c"/>
      <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
        <origin xyz="0 0 1" rpy="0 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
      </joint>
      <joint name="j2" type="prismatic"><parent link="b"/><child link="c"/>
        <axis xyz="0 2 0"/><mimic joint="j1" multiplier="2" offset="0.5"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/>
      </joint></robot>"""
    tree = UrdfTree.from_urdf(urdf)
    poses = tree.link_poses({"j1": 0.25})
    assert np.allclose(poses["b"][:3, :3], pin.rpy.rpyToMatrix(0.25, 0, 0))  # about x
    # j2 = 2 * 0.25 + 0.5 = 1 m along its normalised axis y of b
    assert np.allclose(poses["c"][:3, 3], [0, 0, 1] + poses["b"][:3, :3] @ [0, 1.0, 0])
    assert tree.moving_joint_of("c") == "j2" and tree.moving_joint_of("a") is None
    with pytest.raises(ValueError, match="root"):
        UrdfTree.from_urdf('<robot name="x"><link name="a"/><link name="b"/></robot>')
