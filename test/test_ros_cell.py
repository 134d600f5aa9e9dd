"""loadopt_ros.ros.task_options: Obstacle messages <-> collision.Obstacle, the request's geometry
and the cell file. No DDS: messages are built directly. The geometry check is independent of the
conversion: coal's distance from a sphere probe to the converted obstacle equals the distance
written out by hand from the message's own convention (shape_msgs order, a x + b y + c z + d)."""

import math

import numpy as np
import pinocchio as pin
import pytest
from loadopt_interfaces.msg import Obstacle as ObstacleMsg
from loadopt_interfaces.srv import ComputeBestConfiguration

from loadopt_ros.collision import Obstacle, obstacle_from_dict
from loadopt_ros.collision.cellfile import read_cell_file
from loadopt_ros.collision.geometry import _obstacle_geometry
from loadopt_ros.exceptions import InvalidTask
from loadopt_ros.request_rules import check_obstacles
from loadopt_ros.model_parameters import model_from_parameters
from loadopt_ros.ros import task_options as cell
from loadopt_ros.ros.task_options import obstacle_from_msg, obstacle_to_msg, request_geometry

VALUES = {"collision": True, "collision_margin": 0.01, "arm_angle_limits": []}


def msg_of(id="ob", kind=1, dims=(0.2, 0.3, 0.4), coef=(0, 0, 0, 0), pos=(0, 0, 0), quat=None):
    m = ObstacleMsg()
    m.id = id
    m.primitive.type = kind
    m.primitive.dimensions = [float(v) for v in dims]
    m.plane.coef = [float(v) for v in coef]
    m.pose.position.x, m.pose.position.y, m.pose.position.z = pos
    if quat is not None:
        o = m.pose.orientation
        o.x, o.y, o.z, o.w = quat
    return m


def _coal_distance(ob: Obstacle, centre, radius):
    """Signed distance (m) from coal between a sphere probe and the obstacle's coal shape."""
    import coal

    shape, local = _obstacle_geometry(ob)
    x, y, z, w = ob.orientation
    placement = pin.SE3(pin.Quaternion(w, x, y, z).matrix(), np.array(ob.position)) * local
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    req.enable_signed_distance = True
    t1 = coal.Transform3s(placement.rotation, placement.translation)
    t2 = coal.Transform3s(np.eye(3), np.asarray(centre, dtype=float))
    return coal.distance(shape, t1, coal.Sphere(radius), t2, req, res)


QUAT = (0.0, 0.0, math.sin(0.3), math.cos(0.3))  # 0.6 rad about z
R = pin.Quaternion(QUAT[3], *QUAT[:3]).matrix()
ORIGIN = np.array([0.5, -0.2, 0.1])


def _local(point):
    return R.T @ (np.asarray(point) - ORIGIN)


def _box_distance(p, half):  # outside: Euclidean; inside: minus the depth
    q = np.abs(p) - half
    return np.linalg.norm(np.maximum(q, 0)) + min(max(q), 0.0)


@pytest.mark.parametrize(
    "point", [(1.2, 0.3, 0.4), (0.5, -0.2, 0.6), (0.9, 0.5, -0.4), (0.2, -0.8, 0.1)]
)
def test_box_cylinder_plane_msg_are_the_geometry_the_message_means(point):
    r = 0.02
    box = obstacle_from_msg(msg_of("box", 1, (0.4, 0.2, 0.6), pos=ORIGIN, quat=QUAT))
    expect = _box_distance(_local(point), np.array([0.2, 0.1, 0.3])) - r
    assert _coal_distance(box, point, r) == pytest.approx(expect, abs=1e-6)

    # CYLINDER: shape_msgs order [height, radius]: height 0.5 along the pose's z, radius 0.15
    cyl = obstacle_from_msg(msg_of("cyl", 3, (0.5, 0.15), pos=ORIGIN, quat=QUAT))
    lp = _local(point)
    radial, axial = math.hypot(lp[0], lp[1]) - 0.15, abs(lp[2]) - 0.25
    outside = math.hypot(max(radial, 0), max(axial, 0))
    expect = (outside if outside > 0 else max(radial, axial)) - r
    assert _coal_distance(cyl, point, r) == pytest.approx(expect, abs=1e-6)

    # plane a x + b y + c z + d = 0, solid a x + b y + c z + d <= 0, in the pose's axes
    coef = (0.0, 0.6, 0.8, -0.1)
    plane = obstacle_from_msg(msg_of("plane", 0, (), coef=coef, pos=ORIGIN, quat=QUAT))
    n, d = np.array(coef[:3]), coef[3]
    expect = (n @ _local(point) + d) / np.linalg.norm(n) - r
    assert _coal_distance(plane, point, r) == pytest.approx(expect, abs=1e-6)


def test_msg_matches_the_task_file_form():
    task_file = [
        {"id": "b", "shape": "box", "dimensions": [0.4, 0.2, 0.6]},
        {"id": "c", "shape": "cylinder", "dimensions": [0.15, 0.5]},  # task file: [r, h]
        {"id": "s", "shape": "sphere", "dimensions": [0.1]},
        {"id": "p", "shape": "plane", "dimensions": [0.0, 0.0, 2.0, 0.5]},  # n . x <= 0.5
    ]
    for d in task_file:
        d["pose"] = {"position": list(ORIGIN), "orientation": list(QUAT)}
        d["frame"], d["touch_links"] = "yumi_link_7_r", ["yumi_link_6_r"]
    msgs = [
        msg_of("b", 1, (0.4, 0.2, 0.6)),
        msg_of("c", 3, (0.5, 0.15)),  # [height, radius]
        msg_of("s", 2, (0.1,)),
        msg_of("p", 0, (), coef=(0.0, 0.0, 2.0, -0.5)),  # 2 z - 0.5 <= 0
    ]
    for i, (d, m) in enumerate(zip(task_file, msgs)):
        m.pose.position.x, m.pose.position.y, m.pose.position.z = ORIGIN
        o = m.pose.orientation
        o.x, o.y, o.z, o.w = QUAT
        m.frame_id, m.touch_links = "/yumi_link_7_r", ["yumi_link_6_r"]
        assert obstacle_from_msg(m, i) == obstacle_from_dict(d, i)


def test_round_trip():
    obs = [
        Obstacle("b", "box", (0.4, 0.2, 0.6), (1.0, 2.0, 3.0), QUAT, "", ("a", "b")),
        Obstacle("c", "cylinder", (0.15, 0.5), (0.0, 0.0, 0.3)),
        Obstacle("s", "sphere", (0.1,), frame="yumi_link_7_r"),
        Obstacle("p", "plane", (0.0, 0.6, 0.8, -0.25)),
    ]
    for ob in obs:
        msg = obstacle_to_msg(ob)
        back = obstacle_from_msg(msg)
        assert (back.id, back.shape, back.dimensions, back.position, back.frame) == (
            ob.id,
            ob.shape,
            ob.dimensions,
            ob.position,
            ob.frame,
        )
        assert back.touch_links == ob.touch_links
        assert np.allclose(back.orientation, ob.orientation, atol=1e-15, rtol=0)
        if ob.orientation == (0.0, 0.0, 0.0, 1.0):  # msg -> Obstacle -> msg: the same msg
            assert obstacle_to_msg(obstacle_from_msg(msg)) == msg
    assert obstacle_to_msg(obs[1]).primitive.dimensions.tolist() == [0.5, 0.15]
    assert obstacle_to_msg(obs[3]).plane.coef.tolist() == [0.0, 0.6, 0.8, 0.25]
    # the task file's [] plane (pose x-y plane, solid below) goes out as z <= 0
    empty = obstacle_from_msg(obstacle_to_msg(Obstacle("t", "plane", ())))
    assert empty.dimensions == (0.0, 0.0, 1.0, 0.0)


def test_all_zero_quaternion_is_identity():
    ob = obstacle_from_msg(msg_of(quat=(0.0, 0.0, 0.0, 0.0)))
    assert ob.orientation == (0.0, 0.0, 0.0, 1.0)


@pytest.mark.parametrize(
    "msg, words",
    [
        (msg_of(kind=7), ["obstacles[0] 'ob'", "primitive.type 7"]),
        (msg_of(kind=4, dims=(0.1, 0.1)), ["CONE", "not supported"]),
        (msg_of(kind=5, dims=(0.1, 0.1)), ["PRISM"]),
        (msg_of(kind=1, dims=(0.1, 0.2)), ["BOX has 3", "got 2"]),
        (msg_of(kind=3, dims=(0.1, 0.0)), ["CYLINDER", "[0.1, 0.0]", "> 0"]),
        (msg_of(kind=2, dims=(-0.1,)), ["SPHERE", "-0.1"]),
        (msg_of(kind=2, dims=(float("nan"),)), ["dimensions[0] is nan"]),
        (msg_of(kind=0, dims=(), coef=(0, 0, 0, 1)), ["zero normal", "plane.coef"]),
        (msg_of(kind=0, dims=(1.0,), coef=(0, 0, 1, 0)), ["takes no primitive.dimensions"]),
        (msg_of(quat=(0.0, 0.0, 0.5, 0.5)), ["not a unit quaternion", "0.707"]),
        (msg_of(pos=(0.0, float("inf"), 0.0)), ["pose.position[1] is inf"]),
        (msg_of(id=""), ["obstacles[0].id is empty"]),
        (msg_of(id="x" * 129), ["obstacles[0].id has 129 characters", "at most 128"]),
        (msg_of(kind=1, dims=(2000.0, 1.0, 1.0)), ["exceed 1000 m"]),
    ],
)
def test_bad_obstacles_are_named(msg, words):
    with pytest.raises(InvalidTask) as exc:
        obstacle_from_msg(msg, 0)
    for w in words:
        assert w in str(exc.value)


def test_oversized_lists_are_refused():
    m = msg_of()
    m.touch_links = ["l"] * 257
    with pytest.raises(InvalidTask, match=r"touch_links has 257 entries: at most 256"):
        obstacle_from_msg(m)
    m.touch_links = ["l" * 300]
    with pytest.raises(InvalidTask, match=r"touch_links\[0\] has 300 characters"):
        obstacle_from_msg(m)
    req = ComputeBestConfiguration.Request()
    req.obstacles = [msg_of(f"o{i}") for i in range(257)]
    with pytest.raises(InvalidTask, match="obstacles has 257 entries: at most 256"):
        request_geometry(req, VALUES, ())
    req.obstacles = [msg_of(f"o{i}") for i in range(200)]
    cell_obs = tuple(Obstacle(f"c{i}", "sphere", (0.1,)) for i in range(60))
    with pytest.raises(InvalidTask, match="200 request obstacles and 60 cell obstacles"):
        request_geometry(req, VALUES, cell_obs)


def test_request_geometry_defaults_and_overrides():
    req = ComputeBestConfiguration.Request()
    assert req.collision_margin == -1.0  # the .srv default: the node's parameter
    table = Obstacle("table", "plane", (0.0, 0.0, 1.0, 0.0))
    got = request_geometry(req, VALUES, (table,))
    assert got == {
        "collision": True,
        "collision_margin": 0.01,
        "obstacles": (table,),
        "arm_angle_limits": None,
    }
    got = request_geometry(req, {**VALUES, "collision": False, "arm_angle_limits": [-1, 2]}, ())
    assert got["collision"] is False and got["arm_angle_limits"] == (-1.0, 2.0)
    req.collision = ComputeBestConfiguration.Request.COLLISION_ON
    req.collision_margin = 0.0
    req.arm_angle_limits = [-math.pi, math.pi]  # no bound for this request
    req.obstacles = [msg_of("ball", 2, (0.1,), pos=(0.4, 0.0, 0.3))]
    got = request_geometry(req, {**VALUES, "collision": False, "arm_angle_limits": [-1, 2]}, ())
    assert got["collision"] is True and got["collision_margin"] == 0.0
    assert got["arm_angle_limits"] is None
    assert [o.id for o in got["obstacles"]] == ["ball"]
    req.collision = ComputeBestConfiguration.Request.COLLISION_OFF
    got = request_geometry(req, VALUES, (table,))
    assert got["collision"] is False
    assert [o.id for o in got["obstacles"]] == ["table", "ball"]


@pytest.mark.parametrize(
    "field, value, words",
    [
        ("collision", 3, ["collision is 3", "COLLISION_OFF (2)"]),
        ("collision_margin", 1.5, ["collision_margin is 1.5", "[0, 1] m"]),
        ("collision_margin", float("nan"), ["collision_margin is nan"]),
        ("arm_angle_limits", [0.5], ["arm_angle_limits has 1 values"]),
        ("arm_angle_limits", [1.0, 0.5], ["[1.0, 0.5]", "min < max"]),
        ("arm_angle_limits", [-4.0, 0.5], ["-4.0"]),
    ],
)
def test_request_geometry_bad_values(field, value, words):
    req = ComputeBestConfiguration.Request()
    setattr(req, field, value)
    with pytest.raises(InvalidTask) as exc:
        request_geometry(req, VALUES, ())
    for w in words:
        assert w in str(exc.value)


def test_duplicate_ids():
    req = ComputeBestConfiguration.Request()
    req.obstacles = [msg_of("a"), msg_of("a")]
    with pytest.raises(InvalidTask, match=r"ids \['a'\] are used more than once"):
        request_geometry(req, VALUES, ())
    req.obstacles = [msg_of("table")]
    with pytest.raises(InvalidTask, match=r"\['table'\] are already ids of the cell"):
        request_geometry(req, VALUES, (Obstacle("table", "plane", ()),))


def test_check_obstacles_against_the_model():
    model = model_from_parameters({"robot_model": "yumi_right"})
    good = Obstacle(
        "w", "box", (0.1, 0.1, 0.1), frame="yumi_link_7_r", touch_links=("yumi_gripper_r",)
    )
    check_obstacles(model, [good, Obstacle("t", "plane", ())])
    with pytest.raises(InvalidTask, match=r"obstacle 'w': frame 'nowhere' is not a frame"):
        check_obstacles(model, [Obstacle("w", "sphere", (0.1,), frame="nowhere")])
    with pytest.raises(InvalidTask, match=r"touch_links names 'no_link', not a link"):
        check_obstacles(model, [Obstacle("w", "sphere", (0.1,), touch_links=("no_link",))])


def test_cell_file(tmp_path):
    path = tmp_path / "cell.yaml"
    path.write_text(
        "obstacles:\n"
        "  - {id: table, shape: plane, dimensions: [0, 0, 1, 0]}\n"
        "  - id: part\n    shape: box\n    dimensions: [0.2, 0.2, 0.1]\n"
        "    pose: {position: [0.5, 0.0, 0.05]}\n"
    )
    obs = read_cell_file(str(path), 2**20)
    assert [o.id for o in obs] == ["table", "part"] and obs[1].position == (0.5, 0.0, 0.05)
    path.write_text("obstacles:\n  - {id: t, shape: cone, dimensions: [1]}\n")
    with pytest.raises(InvalidTask, match=r"cell_obstacles_file .*shape 'cone' is not one of"):
        read_cell_file(str(path), 2**20, detail=True)
    path.write_text("obstacle: []\n")
    with pytest.raises(InvalidTask, match=r"unknown key 'obstacle'"):
        read_cell_file(str(path), 2**20, detail=True)
    path.write_text("obstacles: [\n")
    with pytest.raises(InvalidTask, match="is not valid YAML"):
        read_cell_file(str(path), 2**20, detail=True)
    path.write_text("obstacles:\n" + "  - {id: a, shape: sphere, dimensions: [0.1]}\n" * 2)
    with pytest.raises(InvalidTask, match=r"ids \['a'\] are used more than once"):
        read_cell_file(str(path), 2**20, detail=True)
    with pytest.raises(InvalidTask, match="at most 10"):
        read_cell_file(str(path), 10, detail=True)
    with pytest.raises(InvalidTask, match="cannot read cell_obstacles_file"):
        read_cell_file(str(tmp_path / "missing.yaml"), 2**20, detail=True)
    with pytest.raises(InvalidTask, match="is not a regular file"):
        read_cell_file(str(tmp_path), 2**20, detail=True)
    # without detail (what the node tells a peer): one text whatever the reason, no content
    texts = set()
    for content in ("obstacle: []\n", "obstacles: [\n", "secret: 1\n", b"\xff\xfe"):
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
        with pytest.raises(InvalidTask) as exc:
            read_cell_file(str(path), 2**20)
        texts.add(str(exc.value))
    for other in (tmp_path / "missing.yaml", tmp_path):
        with pytest.raises(InvalidTask) as exc:
            read_cell_file(str(other), 2**20)
        texts.add(str(exc.value).replace(repr(str(other)), repr(str(path))))
    assert len(texts) == 1 and "secret" not in texts.pop()


def test_constants_match_the_srv():
    req = ComputeBestConfiguration.Request
    assert (req.COLLISION_DEFAULT, req.COLLISION_ON, req.COLLISION_OFF) == (
        cell.COLLISION_DEFAULT,
        cell.COLLISION_ON,
        cell.COLLISION_OFF,
    )
    from shape_msgs.msg import SolidPrimitive as S

    assert (S.BOX, S.SPHERE, S.CYLINDER, S.CONE, S.PRISM) == (
        cell.BOX,
        cell.SPHERE,
        cell.CYLINDER,
        cell.CONE,
        cell.PRISM,
    )
    assert (S.CYLINDER_HEIGHT, S.CYLINDER_RADIUS) == (0, 1)


def test_request_limits_and_the_log_copy_cover_the_geometry_fields():
    from loadopt_ros.ros import conversions
    from loadopt_ros.ros.solving import trimmed_request

    req = ComputeBestConfiguration.Request()
    req.arm_angle_limits = [0.0] * 300
    with pytest.raises(InvalidTask, match="arm_angle_limits has 300 entries: at most 256"):
        conversions.check_request_limits(req)
    req.arm_angle_limits = [-1.0, 1.0]
    big = msg_of("x" * 200)
    req.obstacles = [msg_of("a", 2, (0.1,)), big, msg_of("b", 1)]
    req.collision, req.collision_margin = 2, 0.02
    with pytest.raises(InvalidTask, match=r"obstacles\[1\].id has 200 characters"):
        conversions.check_request_limits(req)
    copy = trimmed_request(req)  # the oversized obstacle left out, the rest kept
    assert [o.id for o in copy.obstacles] == ["a", "b"]
    assert (copy.collision, copy.collision_margin) == (2, 0.02)
    assert copy.arm_angle_limits.tolist() == [-1.0, 1.0]
    conversions.check_request_limits(copy)
    req.obstacles = [msg_of(f"o{i}") for i in range(300)]
    req.arm_angle_limits = [0.0] * 300
    copy = trimmed_request(req)
    assert len(copy.obstacles) == 0 and len(copy.arm_angle_limits) == 0


def test_distance_report_in_the_response():
    from loadopt_ros.result import SolveResult, Status
    from loadopt_ros.ros import conversions

    res = SolveResult(status=Status.SUCCESS, message="ok", joint_names=["j"], q=np.array([0.1]))
    res.min_distance, res.closest_pair = 0.0125, ("link_a", "table")
    res.start_min_distance, res.start_closest_pair = -0.004, ("link_a", "link_b")
    resp = ComputeBestConfiguration.Response()
    conversions.fill_response(resp, res, resp.configuration.header.stamp, "", True)
    assert resp.collision_checked and resp.min_distance == 0.0125
    assert list(resp.closest_pair) == ["link_a", "table"]
    assert resp.start_min_distance == -0.004 and list(resp.start_closest_pair) == [
        "link_a",
        "link_b",
    ]
    resp = ComputeBestConfiguration.Response()
    conversions.fill_response(resp, res, resp.configuration.header.stamp, "", False)
    assert not resp.collision_checked and math.isnan(resp.min_distance)
    assert math.isnan(resp.start_min_distance) and not resp.closest_pair
    res.q = None  # NO_ADMISSIBLE_CONFIGURATION: no answer, the start still reported
    res.status = Status.NO_ADMISSIBLE_CONFIGURATION
    resp = ComputeBestConfiguration.Response()
    conversions.fill_response(resp, res, resp.configuration.header.stamp, "", True)
    assert resp.collision_checked and math.isnan(resp.min_distance) and not resp.closest_pair
    assert resp.start_min_distance == -0.004 and resp.status == 14
    conversions.error_response(resp, Status.INVALID_INPUT, "bad")
    assert math.isnan(resp.min_distance) and not resp.start_closest_pair
    assert int(Status.NO_ADMISSIBLE_CONFIGURATION) == resp.STATUS_NO_ADMISSIBLE_CONFIGURATION


def test_request_message_round_trips_the_geometry():
    from loadopt_ros.ros.requests import request_from_task, request_message
    from loadopt_ros.task import LoadTask

    ball = Obstacle("ball", "sphere", (0.1,), position=(0.4, 0.0, 0.3))
    req = request_message((0.4, 0, 0.3), (0, 0, 0, 1), collision=False, obstacles=[ball])
    assert req.collision == req.COLLISION_OFF and req.collision_margin == -1.0
    got = request_geometry(req, VALUES, ())
    assert got["obstacles"] == (ball,) and got["collision"] is False
    task = LoadTask(
        position=[0.4, 0, 0.3],
        orientation=[0, 0, 0, 1],
        wrench=[0.0] * 6,
        obstacles=(ball,),
        collision_margin=0.02,
        arm_angle_limits=(-1.0, 0.5),
    )
    req = request_from_task(task, [], geometry=True)
    got = request_geometry(req, {**VALUES, "collision": False}, ())
    assert got == {
        "collision": True,
        "collision_margin": 0.02,
        "obstacles": (ball,),
        "arm_angle_limits": (-1.0, 0.5),
    }


def test_request_geometry_reads_a_path_goal():
    from loadopt_interfaces.action import ComputeBestPath

    goal = ComputeBestPath.Goal()
    goal.collision = goal.COLLISION_OFF
    goal.obstacles = [msg_of("ball", 2, (0.1,))]
    goal.arm_angle_limits = [-1.0, 1.0]
    got = request_geometry(goal, VALUES, (Obstacle("table", "plane", ()),))
    assert got["collision"] is False and got["collision_margin"] == 0.01
    assert [o.id for o in got["obstacles"]] == ["table", "ball"]
    assert got["arm_angle_limits"] == (-1.0, 1.0)
