"""The follow loop's per-cycle messages: the status is published only while someone subscribes
(as its bytes), and built as a message only for the feedback cycles and the logged ones; the
trajectory only with a subscriber; the command always."""

import math
from types import SimpleNamespace
from typing import Any, List

import numpy as np
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from loadopt_interfaces.msg import FollowStatus
from loadopt_ros.online import Cycle
from loadopt_ros.ros import follow_loop
from loadopt_ros.ros.cdr_write import StatusBytes
from loadopt_ros.ros.follow_loop import FEEDBACK_EVERY, _Loop, command_bytes


class _Publisher:
    def __init__(self, subscribers: int) -> None:
        self.subscribers = subscribers
        self.sent: List[Any] = []

    def get_subscription_count(self) -> int:
        return self.subscribers

    def publish(self, msg: Any) -> None:
        self.sent.append(msg)


def _loop(status_subscribers: int, traj_subscribers: int = 0) -> Any:
    loop: Any = _Loop.__new__(_Loop)  # the publishing part only: no session, no node
    loop.action = SimpleNamespace(
        pub_cmd=_Publisher(1),
        pub_traj=_Publisher(traj_subscribers),
        pub_status=_Publisher(status_subscribers),
    )
    feedback: List[Any] = []
    loop.feedback = feedback
    loop.gh = SimpleNamespace(publish_feedback=feedback.append)
    loop.commands = command_bytes(["a", "b"], 0.01)
    loop.status_bytes = StatusBytes()
    loop.overruns = 0
    loop.counted, loop.readers = -math.inf, (False, False)
    return loop


def _cycle() -> Cycle:
    q = np.array([0.1, 0.2])
    return Cycle(q, False, "", "follow", 1.0, False, "", 0.0, 0.0, (), 0.0, None, None, 0.0)


STAMP_NS = 1_700_000_000_250_000_000


def test_status_only_for_a_subscriber_a_feedback_or_the_log() -> None:
    cycles = range(1, 3 * FEEDBACK_EVERY + 1)
    for subs in (0, 1):
        loop = _loop(subs)
        built = []
        for k in cycles:
            loop.k = k
            logged = k == 5
            st = loop.publish(_cycle(), STAMP_NS, logged)
            built.append(st is not None)
            if st is not None:
                assert st.cycle == k and st.cost == 1.0
                assert (st.header.stamp.sec, st.header.stamp.nanosec) == (
                    1_700_000_000,
                    250_000_000,
                )
        sent = [deserialize_message(b, FollowStatus) for b in loop.action.pub_status.sent]
        feedback_cycles = [k for k in cycles if k % FEEDBACK_EVERY == 1]
        assert [fb.status.cycle for fb in loop.feedback] == feedback_cycles
        assert len(loop.action.pub_cmd.sent) == 3 * FEEDBACK_EVERY  # every cycle's command
        assert loop.action.pub_traj.sent == []  # nobody reads the trajectory
        assert built == [k % FEEDBACK_EVERY == 1 or k == 5 for k in cycles]
        if subs:
            assert [s.cycle for s in sent] == list(cycles)
            assert all(s.cost == 1.0 and s.mode == "follow" for s in sent)
            assert sent[0].header.stamp.nanosec == 250_000_000
        else:
            assert sent == []


def test_trajectory_with_a_subscriber() -> None:
    loop = _loop(0, traj_subscribers=1)
    loop.k = 2
    loop.publish(_cycle(), STAMP_NS)
    (data,) = loop.action.pub_traj.sent
    traj = deserialize_message(data, JointTrajectory)
    assert list(traj.joint_names) == ["a", "b"]
    assert list(traj.points[0].positions) == [0.1, 0.2]
    assert traj.header.stamp.sec == 1_700_000_000
    cmd = deserialize_message(loop.action.pub_cmd.sent[0], Float64MultiArray)
    assert list(cmd.data) == [0.1, 0.2]


def test_subscriber_counts_read_every_period(monkeypatch: Any) -> None:
    """A subscriber that comes (or goes) is seen at the next read of the counts: every cycle with
    a period of 0, never again with an infinite one."""
    for period, seen in ((0.0, True), (math.inf, False)):
        monkeypatch.setattr(follow_loop, "COUNT_PERIOD", period)
        loop = _loop(0)
        loop.k = 2
        loop.publish(_cycle(), STAMP_NS)  # the first cycle reads the counts
        loop.action.pub_status.subscribers = loop.action.pub_traj.subscribers = 1
        loop.k = 3
        loop.publish(_cycle(), STAMP_NS)
        assert len(loop.action.pub_status.sent) == int(seen)
        assert len(loop.action.pub_traj.sent) == int(seen)
