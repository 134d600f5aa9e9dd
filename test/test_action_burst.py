"""N4 over DDS: the path action loses nothing in a burst. 100 goals sent at once each get
a goal response (accepted or rejected), every accepted goal's result arrives, and 400 cancel
requests sent at once each get an answer. With rclpy's default action QoS (keep last 10) the
node's DDS readers dropped most of them (63 of 100 goals unanswered, 10 of 30 results, 17 of 400
cancels); the server now keeps ``service_queue_depth`` (ros/path_action.action_qos)."""

import time

import pytest
from rclpy.action import ActionClient
from rclpy.qos import QoSProfile

from loadopt_interfaces.action import ComputeBestPath
from test_node import REPO, shipped_model
from test_path_action import line_goal

DEEP = QoSProfile(depth=1000)  # the client side keeps everything too


def spin_until_all(handle, futures, timeout):
    end = time.monotonic() + timeout
    while not all(f.done() for f in futures) and time.monotonic() < end:
        handle.executor.spin_once(timeout_sec=0.05)
    return [f for f in futures if f.done()]


def _probe(node, ac, goal, attempts=6):
    """One goal, its result and a cancel answered before the burst: Fast DDS drops a response
    to a reader the node has not discovered yet (a fixed sleep was not enough on a loaded
    machine), so the burst must start once the goal, result and cancel responses all reach us."""
    for _ in range(attempts):
        fut = ac.send_goal_async(goal)
        if not spin_until_all(node, [fut], 10):
            continue  # the goal response was dropped: discovery not finished, send again
        gh = fut.result()
        if gh.accepted and not spin_until_all(node, [gh.get_result_async()], 30):
            continue
        if spin_until_all(node, [gh.cancel_goal_async()], 10):
            return
    raise AssertionError("the node never answered a probe goal, its result and a cancel")


@pytest.mark.slow
def test_a_burst_of_100_goals_and_400_cancels_is_answered_in_full(start_node):
    node = start_node("--params-file", str(REPO / "config" / "yumi_right.yaml"))
    model = shipped_model("yumi_right")
    ac = ActionClient(
        node.client_node,
        ComputeBestPath,
        f"{node.fqn}/compute_best_path",
        goal_service_qos_profile=DEEP,
        result_service_qos_profile=DEEP,
        cancel_service_qos_profile=DEEP,
        feedback_sub_qos_profile=DEEP,
    )
    assert ac.wait_for_server(timeout_sec=20)
    goal, _ = line_goal(model, 3, budget=0.5)
    _probe(node, ac, goal)
    sent = [ac.send_goal_async(goal) for _ in range(100)]
    answered = spin_until_all(node, sent, 90)
    handles = [f.result() for f in answered]
    accepted = [h for h in handles if h.accepted]
    print(f"100 goals at once: {len(answered)} goal responses, {len(accepted)} accepted")
    assert len(answered) == 100, f"{100 - len(answered)} goals got no response"
    assert accepted
    results = spin_until_all(node, [h.get_result_async() for h in accepted], 120)
    print(f"results: {len(results)} of {len(accepted)} accepted goals")
    assert len(results) == len(accepted)
    # success, budget reached (a goal that waited in the queue has less of it), BUSY
    odd = [r.result().result for r in results if r.result().result.status not in (0, 2, 13)]
    assert not odd, [(r.status, r.message[:300]) for r in odd[:3]]
    cancels = [handles[i % len(handles)].cancel_goal_async() for i in range(400)]
    cancelled = spin_until_all(node, cancels, 90)
    print(f"400 cancels at once: {len(cancelled)} answered")
    assert len(cancelled) == 400, f"{400 - len(cancelled)} cancels got no answer"
    ac.destroy()
    assert node.proc.alive(), node.proc.output()
