"""loadopt_node's collision interface over real DDS on loopback: request obstacles,
the collision switch and margin, the cell file parameter, the distance report, bad geometry and
bad models at run time. Every distance is checked here independently: coal called on each
(link, link) and (link, obstacle) pair at pinocchio's placements, not the response's number."""

import subprocess
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
from rclpy.parameter import Parameter

from conftest import node_command
from loadopt_interfaces.srv import ComputeBestConfiguration as Srv
from loadopt_ros.collision import Obstacle
from loadopt_ros.robots import load_parameters
from loadopt_ros.ros.requests import request_message
from loadopt_ros.model_parameters import model_from_parameters, read_cell

REPO = Path(__file__).resolve().parent.parent
CELL = REPO / "config" / "cells" / "ur5e_track_cell.yaml"
MARGIN = 0.01
# the tool pressing down on the cell's workpiece (tool z down, free about z)
ON_WORKPIECE = dict(
    position=(0.5, -0.3, 0.1),
    orientation=(1.0, 0.0, 0.0, 0.0),
    wrench=(0.0, 0.0, -40.0, 0.0, 0.0, 0.0),
    fixed_axes=(1, 1, 1, 1, 1, 0),
    time_budget=30.0,
)
OK = (Srv.Response.STATUS_SUCCESS, Srv.Response.STATUS_TIME_BUDGET_REACHED)


def _shape(ob):
    if ob.shape == "box":
        return coal.Box(*ob.dimensions)
    if ob.shape == "sphere":
        return coal.Sphere(ob.dimensions[0])
    if ob.shape == "plane":
        n = np.array(ob.dimensions[:3])
        return coal.Halfspace(n / np.linalg.norm(n), ob.dimensions[3] / np.linalg.norm(n))
    raise AssertionError(ob.shape)


def distances(model, q, obstacles=()):
    """{(name, name): signed distance (m)} of every self pair and every (link, base-frame
    obstacle) pair at q, each by coal at pinocchio's joint placements."""
    cm = model.collision_model()
    m = model.pin_model
    d = m.createData()
    pin.forwardKinematics(m, d, model.to_pinocchio(np.asarray(q, float)))
    objs = cm.geom.geometryObjects
    req = coal.DistanceRequest()
    req.enable_signed_distance = True

    def tf(o):
        M = d.oMi[o.parentJoint] * o.placement
        return coal.Transform3s(M.rotation, M.translation)

    def dist(g1, t1, g2, t2):
        return coal.distance(g1, t1, g2, t2, req, coal.DistanceResult())

    out = {}
    for i, j in cm.self_pairs:
        key = (cm.links[i], cm.links[j])
        out[key] = min(
            out.get(key, 1e9), dist(objs[i].geometry, tf(objs[i]), objs[j].geometry, tf(objs[j]))
        )
    for ob in obstacles:
        x, y, z, w = ob.orientation
        M = model.oMb * pin.SE3(pin.Quaternion(w, x, y, z).matrix(), np.array(ob.position))
        t_ob = coal.Transform3s(M.rotation, M.translation)
        for g, o in enumerate(objs):
            if cm.links[g] in ob.touch_links or o.parentJoint == 0:
                continue
            key = (cm.links[g], ob.id)
            out[key] = min(out.get(key, 1e9), dist(o.geometry, tf(o), _shape(ob), t_ob))
    return out


def closest(model, q, obstacles=()):
    pairs = distances(model, q, obstacles)
    key = min(pairs, key=pairs.get)
    return pairs[key], key


@pytest.fixture(scope="module")
def ur():
    return model_from_parameters(load_parameters("ur5e_track"))


@pytest.fixture(scope="module")
def cell():
    return read_cell({"cell_obstacles_file": str(CELL)})


@pytest.fixture(scope="module")
def ur_cell_node(start_node):
    return start_node(
        "--params-file",
        str(REPO / "config" / "ur5e_track.yaml"),
        "-p",
        f"cell_obstacles_file:={CELL}",
    )


@pytest.fixture(scope="module")
def yumi():
    return model_from_parameters(load_parameters("yumi_right"))


@pytest.fixture(scope="module")
def yumi_node(start_node):
    return start_node("--params-file", str(REPO / "config" / "yumi_right.yaml"))


def _q(resp):
    return np.array(resp.configuration.position)


def test_cell_file_keeps_the_margin_and_collision_off_is_unconstrained(ur_cell_node, ur, cell):
    on = ur_cell_node.call(request_message(**ON_WORKPIECE))
    assert on.status in OK, on.message
    d, pair = closest(ur, _q(on), cell)
    assert d >= MARGIN - 1e-5, (d, pair)
    assert on.collision_checked
    assert on.min_distance == pytest.approx(d, abs=1e-6)
    assert set(on.closest_pair) == set(pair)
    off = ur_cell_node.call(request_message(**ON_WORKPIECE, collision=False))
    assert off.status in OK, off.message
    assert not off.collision_checked and np.isnan(off.min_distance) and not off.closest_pair
    d_off, pair_off = closest(ur, _q(off), cell)
    assert d_off < 0, (d_off, pair_off)  # the unconstrained optimum collides here
    assert off.cost < on.cost


def test_start_in_collision_is_reported(ur_cell_node, ur, cell):
    off = ur_cell_node.call(request_message(**ON_WORKPIECE, collision=False))
    q_bad = _q(off)
    d_bad, pair_bad = closest(ur, q_bad, cell)
    assert d_bad < 0
    resp = ur_cell_node.call(request_message(**ON_WORKPIECE, initial=(ur.joint_names, q_bad)))
    assert resp.status in OK, resp.message
    assert "the start itself collides" in resp.message
    assert resp.start_min_distance == pytest.approx(d_bad, abs=1e-6)
    assert resp.start_min_distance < 0 and set(resp.start_closest_pair) == set(pair_bad)
    assert closest(ur, _q(resp), cell)[0] >= MARGIN - 1e-5


def test_request_obstacle_changes_the_answer(yumi_node, yumi):
    q0 = yumi.lower + 0.4 * (yumi.upper - yumi.lower)
    pos, quat = yumi.tcp_pose(q0)
    ask = dict(wrench=(0.0, 0.0, -5.0, 0.0, 0.0, 0.0), time_budget=30.0)
    free = yumi_node.call(request_message(pos, quat, initial=(yumi.joint_names, q0), **ask))
    assert free.status in OK, free.message
    # a ball where the answer's elbow is: the same pose asks for another elbow position
    elbow, _ = yumi.frame_pose(_q(free), "yumi_link_4_r")
    ball = Obstacle("ball", "sphere", (0.06,), position=tuple(float(v) for v in elbow))
    assert closest(yumi, _q(free), [ball])[0] < 0
    req = request_message(pos, quat, initial=(yumi.joint_names, q0), obstacles=[ball], **ask)
    resp = yumi_node.call(req)
    assert resp.status in OK, resp.message
    q = _q(resp)
    assert np.max(np.abs(q - _q(free))) > 0.05
    p_new, quat_new = yumi.tcp_pose(q)
    assert np.linalg.norm(p_new - pos) < 1e-5 and abs(abs(quat_new @ quat) - 1) < 1e-8
    d, pair = closest(yumi, q, [ball])
    assert d >= MARGIN - 1e-5, (d, pair)
    assert resp.min_distance == pytest.approx(d, abs=1e-6)
    ball_d = min(v for k, v in distances(yumi, q, [ball]).items() if k[1] == "ball")
    assert ball_d >= MARGIN - 1e-5


@pytest.mark.parametrize(
    "change, words",
    [
        (
            dict(obstacles=[Obstacle("b", "box", (0.1, 0.1, 0.1))]),
            ["obstacles[0] 'b'", "BOX primitive.dimensions", "[0.1, 0.0, 0.1]", "> 0 m"],
        ),
        (
            dict(obstacles=[Obstacle("b", "sphere", (0.1,), touch_links=("no_such_link",))]),
            ["obstacle 'b'", "touch_links names 'no_such_link'"],
        ),
        (dict(collision_margin=2.0), ["collision_margin is 2.0", "[0, 1] m"]),
        (dict(obstacles=[Obstacle("table", "sphere", (0.1,))]), ["['table']", "cell"]),
        (dict(arm_angle_limits=(-1.0, 0.5)), ["arm_angle_limits", "shoulder-elbow-wrist"]),
    ],
)
def test_bad_geometry_is_invalid_input_and_the_node_serves_on(ur_cell_node, change, words):
    req = request_message(**ON_WORKPIECE, **change)
    if change.get("obstacles") and change["obstacles"][0].shape == "box":
        req.obstacles[0].primitive.dimensions = [0.1, 0.0, 0.1]  # degenerate: one side 0 m
    resp = ur_cell_node.call(req)
    assert resp.status == Srv.Response.STATUS_INVALID_INPUT, resp.message
    for w in words:
        assert w in resp.message
    assert np.isnan(resp.min_distance) and not resp.collision_checked
    good = ur_cell_node.call(request_message(**dict(ON_WORKPIECE, time_budget=5.0)))
    assert good.status in OK, good.message


def _refused(node, name, value, words):
    res = node.set_parameters([Parameter(name, value=value)])
    assert not res[0].successful
    for w in words:
        assert w in res[0].reason, res[0].reason
    return res[0].reason


def test_bad_models_and_cells_at_run_time_are_refused(ur_cell_node, tmp_path):
    node = ur_cell_node
    # an SRDF that is not XML, and one that names a link the robot does not have
    _refused(node, "robot_description_semantic", "<robot name='ur5e_track'>", ["SRDF"])
    srdf = "<robot name='x'><disable_collisions link1='nope' link2='tool' reason='Never'/></robot>"
    _refused(node, "robot_description_semantic", srdf, ["nope"])
    # a path: one that holds no file is refused, the shipped SRDF's path is taken
    _refused(node, "robot_description_semantic", str(tmp_path / "none.srdf"), ["neither SRDF"])
    shipped = str(REPO / "robots" / "ur5e_track.srdf")
    res = node.set_parameters([Parameter("robot_description_semantic", value=shipped)])
    assert res[0].successful, res[0].reason
    res = node.set_parameters([Parameter("robot_description_semantic", value="")])
    assert res[0].successful, res[0].reason  # back to the default for what follows
    # a URDF whose collision mesh does not exist
    urdf = (REPO / "robots" / "ur5e_track.urdf").read_text()
    missing = "package://loadopt_ros/meshes/no_such_tool.stl"
    one = '<geometry><cylinder radius="0.02" length="0.1"/></geometry></collision>'
    assert one in urdf
    urdf = urdf.replace(one, f'<geometry><mesh filename="{missing}"/></geometry></collision>')
    _refused(node, "robot_description", urdf, ["no_such_tool.stl"])
    # cell files: missing, an unknown touch_links link, and a frame the model lacks
    _refused(
        node, "cell_obstacles_file", str(tmp_path / "none.yaml"), ["not a readable cell file"]
    )
    bad = tmp_path / "bad_cell.yaml"
    bad.write_text(
        "obstacles:\n  - {id: t, shape: plane, dimensions: [], touch_links: [no_such_link]}\n"
    )
    _refused(node, "cell_obstacles_file", str(bad), ["no_such_link", "cell obstacle 't'"])
    bad.write_text("obstacles:\n  - {id: t, shape: sphere, dimensions: [0.1], frame: nowhere}\n")
    _refused(node, "cell_obstacles_file", str(bad), ["frame 'nowhere'"])
    # another robot: the cell's touch_links (track_base, ...) are not its links
    res = node.set_parameters(
        [
            Parameter("robot_model", value="yumi_right"),
            Parameter("base_frame", value=""),
            Parameter("tcp_frame", value=""),
        ],
        atomically=True,
    )
    assert not res[0].successful
    assert "cell obstacle 'table'" in res[0].reason and "'track_base'" in res[0].reason
    _refused(node, "collision_margin", 1.5, ["collision_margin"])
    _refused(node, "arm_angle_limits", [-1.0, 0.5], ["shoulder-elbow-wrist"])
    # the node still serves with its cell (the workpiece id is taken)
    resp = node.call(request_message(**ON_WORKPIECE))
    assert resp.status in OK and resp.collision_checked, resp.message
    dup = request_message(**ON_WORKPIECE, obstacles=[Obstacle("workpiece", "sphere", (0.1,))])
    assert "cell" in node.call(dup).message


def test_cell_file_change_at_run_time_and_margin_parameter(start_node, ur, cell, tmp_path):
    node = start_node("--params-file", str(REPO / "config" / "ur5e_track.yaml"))
    free = node.call(request_message(**ON_WORKPIECE))
    assert free.status in OK and free.collision_checked, free.message
    assert closest(ur, _q(free), cell)[0] < MARGIN  # without the cell the answer hits it
    res = node.set_parameters([Parameter("cell_obstacles_file", value=str(CELL))])
    assert res[0].successful, res[0].reason
    # 30 mm: the arm's own base_link - upper_arm_link pair is closer in every configuration, so
    # the parameter is refused naming the pair (reliability N12); a request may still ask for it
    res = node.set_parameters([Parameter("collision_margin", value=0.03)])
    assert not res[0].successful and "'base_link' and 'upper_arm_link'" in res[0].reason
    resp = node.call(request_message(**ON_WORKPIECE, collision_margin=0.03))
    assert resp.status == Srv.Response.STATUS_NO_ADMISSIBLE_CONFIGURATION == 14, resp.message
    assert not resp.success and "closest pair" in resp.message and not resp.configuration.name
    assert resp.collision_checked and np.isnan(resp.min_distance) and not resp.closest_pair
    res = node.set_parameters([Parameter("collision_margin", value=0.02)])
    assert res[0].successful, res[0].reason
    resp = node.call(request_message(**ON_WORKPIECE))
    assert resp.status in OK, resp.message
    d, pair = closest(ur, _q(resp), cell)
    assert d >= 0.02 - 1e-5, (d, pair)
    resp = node.call(request_message(**ON_WORKPIECE, collision_margin=0.0))
    assert resp.status in OK and closest(ur, _q(resp), cell)[0] >= -1e-5, resp.message
    # the log: the first solve's model record has no cell, the last one's has it
    import json

    from loadopt_ros.solve_log import read_solve_log

    assert resp.logged, resp.log_message
    assert node.close() == 0
    (path,) = (node.tmp / "log").glob("*.mcap")
    content = read_solve_log(path)
    first, last = content.solves[0], content.solves[-1]
    before, after = content.models[first.model_id], content.models[last.model_id]
    assert (
        before.parameters["cell_obstacles_file"] == ""
        and before.parameters["cell_obstacles"] == "[]"
    )
    assert after.parameters["cell_obstacles_file"] == str(CELL)
    assert json.loads(after.parameters["cell_obstacles"]) == [o.to_dict() for o in cell]
    assert len(content.models) == 2  # the margin change is no new model
    assert [o["id"] for o in last.task["obstacles"]] == ["table", "workpiece"]


def test_bad_cell_file_at_start_up_exits_with_one_line(tmp_path):
    bad = tmp_path / "cell.yaml"
    bad.write_text("obstacles:\n  - {id: t, shape: cone, dimensions: [0.1]}\n")
    out = subprocess.run(
        node_command()
        + ["--ros-args", "-p", f"log_dir:={tmp_path}", "-p", f"cell_obstacles_file:={bad}"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    lines = [x for x in out.stderr.splitlines() if x.strip()]
    assert out.returncode == 2
    assert len(lines) == 1 and "shape 'cone'" in lines[0] and str(bad) in lines[0], out.stderr
    assert "Traceback" not in out.stderr + out.stdout


def test_collision_parameters_are_described(ur_cell_node):
    from rcl_interfaces.srv import DescribeParameters

    names = ["collision", "collision_margin", "arm_angle_limits", "cell_obstacles_file"]
    cli = ur_cell_node.client_node.create_client(
        DescribeParameters, f"{ur_cell_node.fqn}/describe_parameters"
    )
    assert cli.wait_for_service(timeout_sec=10)
    fut = cli.call_async(DescribeParameters.Request(names=names))
    ur_cell_node.spin_until(fut, 10)
    d = {x.name: x for x in fut.result().descriptors}
    ur_cell_node.client_node.destroy_client(cli)
    r = d["collision_margin"].floating_point_range[0]
    assert (r.from_value, r.to_value) == (0.0, 1.0)
    assert all(d[n].description for n in names)
    assert "YAML" in d["cell_obstacles_file"].description


def test_obstacles_through_the_node_log_replay_export_and_solve(
    start_node, ur, cell, tmp_path, capsys
):
    """A request with its own obstacle on a node with the cell: the log holds both (the task) and
    the cell (the model record); replay gives the same answer; the exported task file keeps the
    obstacles and the collision keys, and ``loadopt solve`` of it gives the node's answer."""
    import json

    import yaml

    from loadopt_ros import cli
    from loadopt_ros.solve_log import read_solve_log

    node = start_node(
        "--params-file",
        str(REPO / "config" / "ur5e_track.yaml"),
        "-p",
        f"cell_obstacles_file:={CELL}",
        "-p",
        "log_enabled:=true",
    )
    post = Obstacle("post", "cylinder", (0.05, 1.0), position=(1.2, 0.4, 0.5))
    req = request_message(**ON_WORKPIECE, obstacles=[post], collision_margin=0.015)
    resp = node.call(req)
    assert resp.status in OK and resp.logged, (resp.message, resp.log_message)
    off = node.call(request_message(**ON_WORKPIECE, collision=False))
    assert off.logged
    assert node.close() == 0
    (path,) = (node.tmp / "log").glob("*.mcap")
    content = read_solve_log(path)
    (model_record,) = (
        content.models.values() if isinstance(content.models, dict) else content.models
    )
    assert json.loads(model_record.parameters["cell_obstacles"]) == [o.to_dict() for o in cell]
    assert model_record.parameters["cell_obstacles_file"] == str(CELL)
    first, second = content.solves
    assert [o["id"] for o in first.task["obstacles"]] == ["table", "workpiece", "post"]
    assert first.task["collision_margin"] == 0.015 and first.task["collision"] is True
    assert second.task["collision"] is False
    assert len(first.request.obstacles) == 1 and first.request.obstacles[0].id == "post"

    assert cli.main(["replay", str(path)]) == 0
    assert "2 same answer" in capsys.readouterr().out
    out_dir = tmp_path / "out"
    assert cli.main(["export", str(path), str(out_dir)]) == 0
    files = sorted(out_dir.glob("*.yaml"))
    assert len(files) == 2
    exported = yaml.safe_load(files[0].read_text())
    assert [o["id"] for o in exported["obstacles"]] == ["table", "workpiece", "post"]
    assert exported["obstacles"][2]["dimensions"] == [0.05, 1.0]  # task file: [r, h]
    capsys.readouterr()
    for f, answer in zip(files, (resp, off)):
        assert cli.main(["solve", "--json", str(f)]) == 0
        got = json.loads(capsys.readouterr().out)
        assert got["cost"] == pytest.approx(answer.cost, rel=1e-9, abs=1e-12)
        np.testing.assert_allclose(got["q"], answer.configuration.position, atol=1e-9)
