"""loadopt_node over real DDS on loopback: the node in its own process, a client node here."""

import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from loadopt_interfaces.srv import ComputeBestConfiguration as Srv
from loadopt_ros.ros.requests import request_message
from loadopt_ros.model import RobotModel
from loadopt_ros.model_parameters import model_from_parameters
from loadopt_ros.robots import load_parameters, model_info, robots_dir
from loadopt_ros.statics import joint_loads

REPO = Path(__file__).resolve().parent.parent
ROBOTS = ["yumi_right", "yumi", "gantry", "ur5e_track"]


def shipped_model(name) -> RobotModel:
    return model_from_parameters(load_parameters(name))


def generic_q(model, frac=0.4):
    q = model.lower + frac * (model.upper - model.lower)
    return np.where(np.isfinite(q), q, 0.3)


def make_request(
    model, q_pose, wrench=(5.0, 0, 0, 0, 0, 0), fixed=(1, 1, 1, 1, 1, 1), initial=None, **kw
):
    pos, quat = model.tcp_pose(q_pose)
    req = request_message(
        pos, quat, wrench, fixed, initial=None if initial is None else (model.joint_names, initial)
    )
    for k, v in kw.items():
        setattr(req, k, v)
    return req


def rms_cost(model, q, wrench, weights=None):
    tau = joint_loads(model, np.asarray(q, float), np.asarray(wrench, float))
    lam = np.ones(model.nq) if weights is None else np.asarray(weights)
    return math.sqrt(float(tau @ (lam * tau)))


@pytest.fixture(scope="module")
def yumi_node(start_node):
    return start_node("--params-file", str(REPO / "config" / "yumi_right.yaml"))


@pytest.fixture(scope="module")
def yumi_model():
    return shipped_model("yumi_right")


@pytest.mark.parametrize("robot", ROBOTS)
def test_round_trip_on_each_shipped_config(start_node, robot):
    node = start_node("--params-file", str(REPO / "config" / f"{robot}.yaml"))
    model = shipped_model(robot)
    q0 = generic_q(model)
    resp = node.call(make_request(model, q0, initial=q0))
    assert resp.status in (
        Srv.Response.STATUS_SUCCESS,
        Srv.Response.STATUS_TIME_BUDGET_REACHED,
        Srv.Response.STATUS_CONFIGURATION_INDEPENDENT,
        Srv.Response.STATUS_EFFORT_LIMIT_EXCEEDED,
    ), resp.message
    assert list(resp.configuration.name) == list(model.joint_names)
    assert (
        len(resp.configuration.position)
        == model.nq
        == len(resp.configuration.effort)
        == len(resp.utilization)
    )
    q = np.array(resp.configuration.position)
    # the proposal holds the pose (independently: forward kinematics here)
    p_best, quat_best = model.tcp_pose(q)
    p_goal, quat_goal = model.tcp_pose(q0)
    assert np.linalg.norm(p_best - p_goal) < 1e-5
    assert abs(abs(float(np.dot(quat_best, quat_goal))) - 1.0) < 1e-8
    # predicted loads are the loads of the proposed configuration
    np.testing.assert_allclose(
        resp.configuration.effort, joint_loads(model, q, np.array([5.0, 0, 0, 0, 0, 0])), atol=1e-9
    )
    assert resp.cost <= resp.initial_cost + 1e-9
    assert resp.initial_cost == pytest.approx(rms_cost(model, q0, [5, 0, 0, 0, 0, 0]), rel=1e-6)
    if robot == "gantry":
        assert resp.status == Srv.Response.STATUS_CONFIGURATION_INDEPENDENT
        assert resp.reduction == pytest.approx(0.0, abs=1e-9)
    assert "start: request.initial" in resp.message
    assert node.proc.alive()


def test_start_from_published_joint_states(yumi_node, yumi_model, ros):
    model = yumi_model
    q_pub = generic_q(model, 0.45)
    pub_node = ros.create_node("test_js_publisher")
    pub = pub_node.create_publisher(JointState, yumi_node.topic("joint_states"), 10)
    # a joint_states message with the joints shuffled and an extra (other arm) joint
    order = list(reversed(range(model.nq)))
    msg = JointState(
        name=[model.joint_names[i] for i in order] + ["yumi_joint_1_l"],
        position=[float(q_pub[i]) for i in order] + [0.3],
    )
    stop = threading.Event()

    def publish():
        while not stop.is_set():
            msg.header.stamp = pub_node.get_clock().now().to_msg()
            pub.publish(msg)
            time.sleep(0.02)

    th = threading.Thread(target=publish, daemon=True)
    th.start()
    try:
        time.sleep(1.0)
        resp = yumi_node.call(make_request(model, q_pub))
    finally:
        stop.set()
        th.join()
        pub_node.destroy_node()
    assert resp.success, resp.message
    assert "start: joint_states" in resp.message
    assert resp.initial_cost == pytest.approx(rms_cost(model, q_pub, [5, 0, 0, 0, 0, 0]), rel=1e-6)


def test_initial_overrides_joint_states_and_stale_states_are_not_used(yumi_node, yumi_model, ros):
    model = yumi_model
    q_a = generic_q(model, 0.45)
    # the same pose reached from another start: pick q_b on the same manifold via the solver's
    # worst
    resp_a = yumi_node.call(make_request(model, q_a, initial=q_a))
    q_b = np.array(resp_a.configuration.position)
    assert rms_cost(model, q_b, [5, 0, 0, 0, 0, 0]) != pytest.approx(
        rms_cost(model, q_a, [5, 0, 0, 0, 0, 0])
    )
    pub_node = ros.create_node("test_js_publisher2")
    pub = pub_node.create_publisher(JointState, yumi_node.topic("joint_states"), 10)
    for _ in range(20):
        pub.publish(JointState(name=list(model.joint_names), position=[float(v) for v in q_a]))
        time.sleep(0.02)
    resp = yumi_node.call(make_request(model, q_a, initial=q_b))
    assert "start: request.initial" in resp.message
    assert resp.initial_cost == pytest.approx(rms_cost(model, q_b, [5, 0, 0, 0, 0, 0]), rel=1e-6)
    # joint_states now older than stale_joint_states_s (0.5 s): the solver starts from its own
    # seeds
    time.sleep(1.0)
    resp = yumi_node.call(make_request(model, q_a))
    pub_node.destroy_node()
    assert resp.success, resp.message
    assert "stale" in resp.message and "IK seeds" in resp.message


def test_result_published_on_best_configuration(yumi_node, yumi_model, ros):
    got = []
    sub_node = ros.create_node("test_best_sub")
    sub_node.create_subscription(
        JointState, yumi_node.topic("~/best_configuration"), got.append, 10
    )
    time.sleep(0.5)
    model = yumi_model
    q0 = generic_q(model)
    resp = yumi_node.call(make_request(model, q0, initial=q0))
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor()
    ex.add_node(sub_node)
    deadline = time.monotonic() + 5
    while not got and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.1)
    ex.shutdown()
    sub_node.destroy_node()
    assert got, "nothing on ~/best_configuration"
    assert list(got[-1].name)[: model.nq] == list(model.joint_names)
    np.testing.assert_allclose(got[-1].position[: model.nq], resp.configuration.position)


def _nan_pose(req):
    req.tcp_pose.pose.position.x = float("nan")


def _inf_wrench(req):
    req.wrench.wrench.force.y = float("inf")


def _zero_quat(req):
    o = req.tcp_pose.pose.orientation
    o.x = o.y = o.z = o.w = 0.0


def _unnormalised_quat(req):
    req.tcp_pose.pose.orientation.w *= 2.0


INVALID = {
    "nan_position": (_nan_pose, "tcp_pose.pose.position"),
    "inf_wrench": (_inf_wrench, "wrench"),
    "zero_quaternion": (_zero_quat, "zero quaternion"),
    "unnormalised_quaternion": (_unnormalised_quat, "not normalised"),
    "wrong_weight_length": (
        lambda r: setattr(r, "joint_weights", [1.0, 2.0]),
        "joint_weights has 2 values",
    ),
    "wrong_tolerance_length": (
        lambda r: setattr(r, "axis_tolerance", [0.1] * 5),
        "axis_tolerance",
    ),
    "unknown_pose_frame": (
        lambda r: setattr(r.tcp_pose.header, "frame_id", "no_such_frame"),
        "no_such_frame",
    ),
    "unknown_wrench_frame": (lambda r: setattr(r.wrench.header, "frame_id", "nowhere"), "nowhere"),
    "unknown_weight_joint": (
        lambda r: (
            setattr(r, "joint_weight_names", ["elbow"]),
            setattr(r, "joint_weights", [1.0]),
        ),
        "'elbow'",
    ),
    "initial_missing_joints": (
        lambda r: setattr(r, "initial", JointState(name=["yumi_joint_1_r"], position=[0.0])),
        "lacks the model joints",
    ),
    "negative_weight": (
        lambda r: setattr(r, "joint_weights", [1.0, 1.0, 1.0, -1.0, 1.0, 1.0, 1.0]),
        "-1.0",
    ),
    "unknown_objective": (lambda r: setattr(r, "objective", "fastest"), "'fastest'"),
    "negative_budget": (lambda r: setattr(r, "time_budget", -1.0), "time_budget"),
}


@pytest.mark.parametrize("case", sorted(INVALID))
def test_invalid_requests_answered_with_status(yumi_node, yumi_model, case):
    mutate, expected = INVALID[case]
    q0 = generic_q(yumi_model)
    req = make_request(yumi_model, q0, initial=q0)
    mutate(req)
    resp = yumi_node.call(req)
    assert not resp.success
    assert resp.status == Srv.Response.STATUS_INVALID_INPUT, (resp.status, resp.message)
    assert expected in resp.message, resp.message
    assert yumi_node.proc.alive()
    assert "Traceback" not in yumi_node.proc.output()


def test_unreachable_pose(yumi_node, yumi_model):
    q0 = generic_q(yumi_model)
    req = make_request(yumi_model, q0, initial=q0)
    req.tcp_pose.pose.position.x = 3.0  # 3 m away: beyond the 0.56 m reach
    resp = yumi_node.call(req)
    assert not resp.success and resp.status == Srv.Response.STATUS_UNREACHABLE, resp.message


def test_pose_and_wrench_in_other_frames(yumi_node, yumi_model):
    model = yumi_model
    q0 = generic_q(model)
    base = yumi_node.call(make_request(model, q0, wrench=(0, 0, 3.0, 0, 0, 0), initial=q0))
    # the same wrench written in TCP axes (rotated with the desired orientation) gives the same
    # answer
    pos, quat = model.tcp_pose(q0)
    import pinocchio as pin

    R = pin.Quaternion(np.array(quat)).toRotationMatrix()
    f_tcp = R.T @ np.array([0, 0, 3.0])
    req = make_request(model, q0, wrench=(*f_tcp, 0, 0, 0), initial=q0)
    req.wrench.header.frame_id = model.tcp_frame
    other = yumi_node.call(req)
    assert base.success and other.success, (base.message, other.message)
    assert other.cost == pytest.approx(base.cost, rel=1e-6)
    np.testing.assert_allclose(
        other.configuration.position, base.configuration.position, atol=1e-7
    )


def test_concurrent_requests_and_joint_states_during_a_long_solve(start_node, ros):
    """Two requests in flight at once are both answered correctly; joint_states published while the
    first (long) solve runs reach the node: the second request, sent during it without `initial`,
    starts from them."""
    node = start_node(
        "--params-file",
        str(REPO / "config" / "yumi.yaml"),
        "-p",
        "time_budget:=3.0",
        "-p",
        "search_mode:=reference",
        "-p",
        "stale_joint_states_s:=1.0",
    )
    model = shipped_model("yumi")
    q_a = generic_q(model, 0.4)
    q_b = generic_q(model, 0.45)
    # long: a 3-D free set (translation y, z and rotation about x free) with the max objective
    long_req = make_request(
        model, q_a, fixed=(1, 0, 0, 0, 1, 1), initial=q_a, objective="max", time_budget=3.0
    )
    pub_node = ros.create_node("test_js_publisher3")
    pub = pub_node.create_publisher(JointState, node.topic("joint_states"), 10)

    f_long = node.client.call_async(long_req)
    t_sent = time.monotonic()
    time.sleep(0.2)
    for _ in range(10):
        pub.publish(JointState(name=list(model.joint_names), position=[float(v) for v in q_b]))
        time.sleep(0.02)
    # one solver worker: the short request waits for the long one (3 s budget, which a loaded
    # machine overruns), so its own budget, counted from arrival, must outlast that wait
    f_short = node.client.call_async(make_request(model, q_b, time_budget=10.0))
    node.spin_until(f_short, 30)
    node.spin_until(f_long, 30)
    pub_node.destroy_node()
    r_long, r_short = f_long.result(), f_short.result()
    assert r_long is not None and r_short is not None
    assert r_long.solve_time > 0.3, f"the 'long' solve took only {r_long.solve_time:.3f} s"
    assert r_long.success or r_long.status == Srv.Response.STATUS_EFFORT_LIMIT_EXCEEDED, (
        r_long.message
    )
    assert r_short.success, r_short.message
    assert "start: joint_states" in r_short.message, r_short.message
    assert r_short.initial_cost == pytest.approx(
        rms_cost(model, q_b, [5, 0, 0, 0, 0, 0]), rel=1e-6
    )
    assert time.monotonic() - t_sent > r_long.solve_time * 0.5


def test_parameter_change_rebuilds_model_and_invalid_change_is_rejected(start_node):
    node = start_node("--params-file", str(REPO / "config" / "ur5e_track.yaml"))
    ur = shipped_model("ur5e_track")
    q = generic_q(ur)
    r = node.call(make_request(ur, q, initial=q))
    assert list(r.configuration.name) == list(ur.joint_names)
    # an invalid value: rejected with a reason, the old model keeps serving
    res = node.set_parameters([Parameter("robot_model", Parameter.Type.STRING, "no_such_robot")])
    assert not res[0].successful and "no_such_robot" in res[0].reason
    res = node.set_parameters(
        [Parameter("effort_limits", Parameter.Type.DOUBLE_ARRAY, [1.0, 2.0])]
    )
    assert not res[0].successful and "effort" in res[0].reason.lower(), res[0].reason
    r = node.call(make_request(ur, q, initial=q))
    assert list(r.configuration.name) == list(ur.joint_names) and r.success, r.message
    # a valid change: the whole model is swapped (frames come from the new shipped model)
    yumi = shipped_model("yumi_right")
    res = node.set_parameters(
        [
            Parameter("robot_model", Parameter.Type.STRING, "yumi_right"),
            Parameter("base_frame", Parameter.Type.STRING, ""),
            Parameter("tcp_frame", Parameter.Type.STRING, ""),
        ],
        atomically=True,
    )
    assert all(x.successful for x in res), [x.reason for x in res]
    qy = generic_q(yumi)
    r = node.call(make_request(yumi, qy, initial=qy))
    assert r.success, r.message
    assert list(r.configuration.name) == list(yumi.joint_names)
    # a scalar out of range is rejected too
    res = node.set_parameters([Parameter("zeta1", Parameter.Type.DOUBLE, -1.0)])
    assert not res[0].successful and "zeta1" in res[0].reason


def test_start_with_robot_description_parameter(start_node):
    urdf = (robots_dir() / "yumi_right.urdf").read_text()
    info = model_info("yumi_right")
    # robot_description wins over robot_model (whose default, yumi_right, would be another model)
    node = start_node(
        "-p",
        f"robot_description:={urdf}",
        "-p",
        f"tcp_frame:={info.tcp_frame}",
        "-p",
        "robot_model:=ur5e_track",
    )
    model = RobotModel.from_urdf(urdf, tcp_frame=info.tcp_frame)
    q0 = generic_q(model)
    r = node.call(make_request(model, q0, initial=q0))
    assert r.success, r.message
    assert list(r.configuration.name) == list(model.joint_names)


def test_bad_startup_model_keeps_node_alive(start_node):
    node = start_node("-p", "robot_model:=/no/such/file.urdf")
    req = Srv.Request()
    req.tcp_pose.pose.orientation.w = 1.0
    r = node.call(req)
    assert not r.success and r.status == Srv.Response.STATUS_MODEL_ERROR
    assert "/no/such/file.urdf" in r.message
    assert node.proc.alive()


def test_service_introspection_is_configurable(start_node, ros):
    from rclpy.executors import SingleThreadedExecutor

    from loadopt_interfaces.srv import ComputeBestConfiguration

    Event = ComputeBestConfiguration.Event
    node = start_node("--params-file", str(REPO / "config" / "yumi_right.yaml"))
    events = []
    sub_node = ros.create_node("test_event_sub")
    sub_node.create_subscription(Event, node.srv_name + "/_service_event", events.append, 10)
    ex = SingleThreadedExecutor()
    ex.add_node(sub_node)
    model = shipped_model("yumi_right")
    q0 = generic_q(model)

    def call_and_collect():
        events.clear()
        time.sleep(0.5)
        assert node.call(make_request(model, q0, initial=q0)).success
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        return list(events)

    try:
        assert call_and_collect() == []  # off by default
        res = node.set_parameters(
            [Parameter("service_introspection", Parameter.Type.STRING, "contents")]
        )
        assert res[0].successful, res[0].reason
        got = call_and_collect()
        assert len(got) >= 2, f"expected request and response events, got {len(got)}"
        assert any(len(e.request) == 1 for e in got) and any(len(e.response) == 1 for e in got)
        res = node.set_parameters(
            [Parameter("service_introspection", Parameter.Type.STRING, "loud")]
        )
        assert not res[0].successful and "loud" in res[0].reason
    finally:
        ex.shutdown()
        sub_node.destroy_node()


# ------------------------------------------------------------------ ROS conventions
def _spin_for(ros_node, seconds, until=lambda: False):
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor()
    ex.add_node(ros_node)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and not until():
        ex.spin_once(timeout_sec=0.05)
    ex.shutdown()


def test_best_effort_joint_states_publisher_is_used_as_the_start(yumi_node, yumi_model, ros):
    from rclpy.qos import qos_profile_sensor_data

    model = yumi_model
    q_pub = generic_q(model, 0.42)
    pub_node = ros.create_node("test_js_best_effort")
    pub = pub_node.create_publisher(
        JointState, yumi_node.topic("joint_states"), qos_profile_sensor_data
    )
    msg = JointState(name=list(model.joint_names), position=[float(v) for v in q_pub])
    stop = threading.Event()

    def publish():
        while not stop.is_set():
            pub.publish(msg)
            time.sleep(0.02)

    th = threading.Thread(target=publish, daemon=True)
    th.start()
    try:
        time.sleep(1.0)
        resp = yumi_node.call(make_request(model, q_pub))
    finally:
        stop.set()
        th.join()
        pub_node.destroy_node()
    assert "start: joint_states" in resp.message, resp.message
    assert resp.initial_cost == pytest.approx(rms_cost(model, q_pub, [5, 0, 0, 0, 0, 0]), rel=1e-6)


def test_malformed_joint_states_bytes_do_not_stop_the_node(yumi_node, yumi_model, ros):
    """A peer publishing bytes on joint_states that do not decode as a JointState: the service
    answers from its own start (the bytes count as no message) and the node stays up."""
    model = yumi_model
    pub_node = ros.create_node("test_js_malformed")
    pub = pub_node.create_publisher(JointState, yumi_node.topic("joint_states"), 10)
    stop = threading.Event()

    def publish():
        while not stop.is_set():
            pub.publish(b"\x00\x01\x00\x00" + b"\xff" * 40)  # serialized bytes, published raw
            time.sleep(0.02)

    th = threading.Thread(target=publish, daemon=True)
    th.start()
    try:
        time.sleep(1.0)
        resp = yumi_node.call(make_request(model, generic_q(model, 0.4)))
    finally:
        stop.set()
        th.join()
        pub_node.destroy_node()
    assert resp.success, resp.message
    assert "start: joint_states" not in resp.message
    assert yumi_node.proc.alive()
    resp = yumi_node.call(make_request(model, generic_q(model, 0.4)))
    assert resp.success, resp.message


def test_model_from_transient_local_robot_description_topic(start_node, ros):
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import String

    info = model_info("gantry")
    urdf = info.urdf_path.read_text()
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub_node = ros.create_node("test_rsp_like")
    pub = pub_node.create_publisher(String, "/rd0/robot_description", latched)
    pub.publish(String(data=urdf))  # before the node exists, as robot_state_publisher does
    try:
        node = start_node("-p", "robot_model:=''", "-p", f"tcp_frame:={info.tcp_frame}", ns="rd0")
        model = RobotModel.from_urdf(urdf, tcp_frame=info.tcp_frame)
        q0 = generic_q(model)
        deadline = time.monotonic() + 10
        while True:
            r = node.call(make_request(model, q0, initial=q0))
            if r.status != Srv.Response.STATUS_MODEL_ERROR or time.monotonic() > deadline:
                break
            time.sleep(0.2)
        assert r.success, r.message
        assert list(r.configuration.name) == list(model.joint_names)
        # a change on the topic rebuilds the model, like a parameter change
        ur = model_info("ur5e_track")
        res = node.set_parameters([Parameter("tcp_frame", value=ur.tcp_frame)])
        assert not res[0].successful  # the gantry URDF has no such frame: rejected, still gantry
        pub.publish(String(data=ur.urdf_path.read_text()))
        time.sleep(1.0)
        res = node.set_parameters([Parameter("tcp_frame", value=ur.tcp_frame)])
        assert res[0].successful, res[0].reason
        urm = RobotModel.from_urdf(str(ur.urdf_path), tcp_frame=ur.tcp_frame)
        q1 = generic_q(urm)
        r = node.call(make_request(urm, q1, initial=q1))
        assert list(r.configuration.name) == list(urm.joint_names), r.message
    finally:
        pub_node.destroy_node()


def test_late_subscriber_gets_the_last_proposal(yumi_node, yumi_model, ros):
    from rclpy.qos import DurabilityPolicy, QoSProfile

    q0 = generic_q(yumi_model, 0.38)
    resp = yumi_node.call(make_request(yumi_model, q0, initial=q0))
    assert resp.success
    got = []
    late = ros.create_node("test_late_rviz")
    qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    late.create_subscription(JointState, yumi_node.topic("~/best_configuration"), got.append, qos)
    _spin_for(late, 5.0, until=lambda: bool(got))
    late.destroy_node()
    assert got, "a late transient-local subscriber got no proposal"
    np.testing.assert_allclose(got[-1].position[: yumi_model.nq], resp.configuration.position)


def test_integer_values_accepted_for_double_parameters(start_node, yumi_model):
    node = start_node(
        "--params-file", str(REPO / "config" / "yumi_right.yaml"), "-p", "time_budget:=2"
    )
    res = node.set_parameters([Parameter("zeta1", Parameter.Type.INTEGER, 0)])
    assert res[0].successful, res[0].reason
    res = node.set_parameters([Parameter("payload_com", Parameter.Type.INTEGER_ARRAY, [0, 0, 1])])
    assert res[0].successful, res[0].reason
    res = node.set_parameters([Parameter("time_budget", Parameter.Type.BOOL, True)])
    assert not res[0].successful, res[0].reason
    assert "time_budget is True ('Type.BOOL'), expected 'Type.DOUBLE'" in res[0].reason
    q0 = generic_q(yumi_model)
    r = node.call(make_request(yumi_model, q0, initial=q0))
    assert r.success, r.message


def test_descriptors_have_ranges_and_read_only(yumi_node):
    from rcl_interfaces.srv import DescribeParameters

    cli = yumi_node.client_node.create_client(
        DescribeParameters, f"{yumi_node.fqn}/describe_parameters"
    )
    assert cli.wait_for_service(timeout_sec=10)
    fut = cli.call_async(DescribeParameters.Request(names=["time_budget", "max_queue", "zeta1"]))
    yumi_node.spin_until(fut, 10)
    d = {x.name: x for x in fut.result().descriptors}
    yumi_node.client_node.destroy_client(cli)
    assert d["time_budget"].floating_point_range[0].to_value == 3600.0
    assert d["max_queue"].read_only and d["max_queue"].integer_range[0].to_value == 1000
    assert not d["zeta1"].read_only and d["zeta1"].floating_point_range[0].from_value == 0.0


@pytest.mark.parametrize(
    "args, text",
    [
        (["-p", "zeta1:=-1.0"], "zeta1 out of range"),
        (["-p", "zeta1:=9.0"], "leaves no position range"),
        (["-p", "time_budget:=fast"], "time_budget"),
        (["-p", "max_queue:=-3"], "max_queue"),
        (["-p", "objective:=least"], "objective 'least'"),
    ],
)
def test_invalid_startup_value_exits_nonzero_with_one_line(args, text, tmp_path):
    import subprocess

    from conftest import node_command

    out = subprocess.run(
        node_command() + ["--ros-args", "-p", f"log_dir:={tmp_path}"] + args,
        capture_output=True,
        text=True,
        timeout=60,
    )
    lines = [x for x in out.stderr.splitlines() if x.strip()]
    assert out.returncode != 0
    assert len(lines) == 1 and text in lines[0], out.stderr
    assert "Traceback" not in out.stderr + out.stdout


def test_param_dump_style_file_works(start_node, tmp_path):
    from loadopt_ros.robots import parameters_from_file
    from loadopt_ros.ros.param_files import parameters_from_yaml

    src = (REPO / "config" / "ur5e_track.yaml").read_text()
    dumped = tmp_path / "dump.yaml"
    # `ros2 param dump` keys the entry with the node's full name
    dumped.write_text(src.replace("/**/loadopt_node:", "/left_arm/loadopt_node:"))
    assert "/left_arm/loadopt_node:" in dumped.read_text()
    values, ns = parameters_from_yaml(dumped)
    assert ns == "/left_arm" and values["tcp_frame"] == model_info("ur5e_track").tcp_frame
    assert parameters_from_file(dumped)["tcp_frame"] == values["tcp_frame"]
    node = start_node("--params-file", str(dumped), ns="left_arm")
    ur = shipped_model("ur5e_track")
    q = generic_q(ur)
    r = node.call(make_request(ur, q, initial=q))
    assert r.success and list(r.configuration.name) == list(ur.joint_names), r.message


def test_demo_leaves_no_log_folder_behind(tmp_path):
    import os
    import subprocess
    import sys

    env = dict(os.environ, TMPDIR=str(tmp_path))
    out = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "demo.py")],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "logged: True" in out.stdout
    assert not list(tmp_path.glob("loadopt-demo-*")), list(tmp_path.iterdir())


def test_readme_parameter_table_matches_the_node():
    """Every declared parameter is in the README's table, with the node's default."""
    from loadopt_ros.ros.params import PARAMETERS

    rows = {}
    for line in (REPO / "README.md").read_text().splitlines():
        cells = [c.strip() for c in line.split("|")[1:-1]]
        if len(cells) == 3 and cells[0].startswith("`"):
            names = [n.strip("` ") for n in cells[0].split(",")]
            defaults = [d.strip("` ") for d in cells[1].split("`,")]
            for i, n in enumerate(names):
                rows[n] = (defaults[i] if len(defaults) == len(names) else cells[1], cells[2])
    missing = sorted(set(PARAMETERS) - set(rows))
    assert not missing, f"README lacks the parameters {missing}"
    for name, spec in PARAMETERS.items():
        shown = rows[name][0].strip("` ")
        default = spec.default
        if isinstance(default, bool):
            assert shown == str(default).lower(), (name, shown)
        elif isinstance(default, (int, float)):
            assert float(shown) == float(default), (name, shown, default)
        elif isinstance(default, str):
            assert shown.strip('"') == default, (name, shown)
    assert "shipped model's" in rows["default_joint_weights"][1]


def test_alternatives_over_dds(yumi_node, yumi_model):
    """max_alternatives: distinct configurations that hold the pose (forward kinematics here),
    with the loads of each (statics here) and costs no better than the best."""
    model = yumi_model
    q0 = generic_q(model)
    req = make_request(model, q0, initial=q0)
    req.max_alternatives = 3
    r = yumi_node.call(req)
    assert r.success, r.message
    assert 1 <= len(r.alternatives) == len(r.alternative_costs) <= 3
    p_goal, quat_goal = model.tcp_pose(q0)
    best = np.array(r.configuration.position)
    for alt, cost in zip(r.alternatives, r.alternative_costs):
        q = np.array(alt.position)
        assert list(alt.name) == list(model.joint_names)
        p, quat = model.tcp_pose(q)
        assert np.linalg.norm(p - p_goal) < 1e-5
        assert abs(abs(float(np.dot(quat, quat_goal))) - 1.0) < 1e-8
        np.testing.assert_allclose(
            alt.effort, joint_loads(model, q, np.array([5.0, 0, 0, 0, 0, 0])), atol=1e-9
        )
        assert cost == pytest.approx(rms_cost(model, q, [5, 0, 0, 0, 0, 0]), rel=1e-6)
        assert cost >= r.cost - 1e-9 and np.linalg.norm(q - best) > 1e-3
    r0 = yumi_node.call(make_request(model, q0, initial=q0))
    assert list(r0.alternatives) == [] and list(r0.alternative_costs) == []
