"""ros/solving.py without DDS: one request answered in-process with a stand-in node
(scripts/request_way.py's), the worker model back in the pool after a request on a variant."""

import re
import sys
import time
from pathlib import Path

from loadopt_interfaces.srv import ComputeBestConfiguration
from sensor_msgs.msg import JointState

from loadopt_ros.ros.requests import request_message
from loadopt_ros.ros.solving import RequestContext, solve_request
from test_groups import SRDF, tiago_urdf

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))

import request_way  # noqa: E402


def test_a_group_request_leaves_the_worker_model_in_the_pool(tmp_path):
    xml = re.sub(r"<collision>.*?</collision>", "", open(tiago_urdf()).read(), flags=re.S)
    (tmp_path / "tiago.urdf").write_text(xml)
    (tmp_path / "tiago.srdf").write_text(SRDF)
    state = request_way.serving_state(
        robot_model=str(tmp_path / "tiago.urdf"),
        robot_description_semantic=str(tmp_path / "tiago.srdf"),
        tcp_frame="arm_tool_link",
        collision=False,
        time_budget=1.0,
    )
    worker = state.serving.model
    p, quat = worker.tcp_pose(worker.neutral())
    js = JointState(name=list(worker.joint_names), position=list(worker.neutral()))
    node = request_way.NodeStandIn(js)
    for group in ("arm", ""):
        req = request_message(p, quat, group=group)
        response = ComputeBestConfiguration.Response()
        ctx = RequestContext.at(time.monotonic(), node.latest_joint_state())
        solve_request(node, req, response, state, ctx)
        assert response.status in (0, 2), response.message
        assert state.pool.qsize() == 1 and state.pool.queue[0] is worker, group
    assert "group 'arm'" not in response.message  # the default group on the worker model
