"""Reliability N2 and N3 over DDS: a large path goal's memory and time are bounded.

- N2: a 1000-waypoint goal took ~0.85 MB per waypoint (one collision PairSet, with its own
  pinocchio Data and GeometryData, per waypoint), and RSS stayed there. Now the path shares one
  PairSet; RSS after two such goals stays within ``RSS_MARGIN_MB`` of the RSS after a small
  warm-up goal (the result rclpy keeps 60 s is a trajectory of 1000 points, ~0.2 MB).
- N3: the budget (from acceptance, seen by the client from sending the goal to receiving the
  result) is held whatever the waypoint count (docs/path.md "Time budget"): 2000 waypoints with
  a 5 s budget took 174 s before, 5000 with 10 s ~80 s (17 ms per waypoint past the budget); a
  budget below 2 ms per waypoint (0.01 s for 5000 took 17.6 s) is refused at once. The time is
  printed; the assertion allows ``LOAD_FACTOR`` x the budget + ``OVERSHOOT_S``, because the
  per-waypoint reserves for timing, result and log are measured at nominal speed and a machine
  running two test suites on 2 cores took 7.2 s for 2000 waypoints and 5 s (on a machine running
  one suite: within the budget + 1.5 s); the old behaviour fails it by a factor of 15.
"""

import time
from pathlib import Path

import pytest

from loadopt_interfaces.action import ComputeBestPath
from test_node import REPO, shipped_model
from test_path_action import Client, line_goal

R = ComputeBestPath.Result
RSS_MARGIN_MB = 150.0  # main: +850 MB for one 1000-waypoint goal
OVERSHOOT_S = 1.5  # s, over DDS; one suite on 2 cores: at most 0.74 s past the budget
LOAD_FACTOR = 2.0  # the reserves scale with the machine's speed, which load halves


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise AssertionError("no VmRSS")


@pytest.fixture(scope="module")
def node(start_node):
    return start_node("--params-file", str(REPO / "config" / "yumi_right.yaml"))


@pytest.fixture(scope="module")
def client(node):
    return Client(node)


def timed_goal(client, goal):
    t0 = time.monotonic()
    res = client.result(client.send(goal), timeout=300.0)
    return res.result, time.monotonic() - t0


@pytest.mark.slow
def test_n2_memory_of_large_goals_returns_near_baseline(node, client):
    model = shipped_model("yumi_right")
    r, _ = timed_goal(client, line_goal(model, 20, budget=2.0)[0])  # warm-up: imports, caches
    assert r.status in (R.STATUS_SUCCESS, R.STATUS_TIME_BUDGET_REACHED), r.message
    base = rss_mb(node.proc.proc.pid)
    seen = []
    for _ in range(2):
        r, _ = timed_goal(client, line_goal(model, 1000, budget=3.0)[0])
        assert r.status in (R.STATUS_SUCCESS, R.STATUS_TIME_BUDGET_REACHED), r.message
        seen.append(rss_mb(node.proc.proc.pid) - base)
    print(f"RSS {base:.0f} MB after warm-up; after each 1000-waypoint goal: +{seen} MB")
    assert max(seen) < RSS_MARGIN_MB, seen


@pytest.mark.parametrize("budget", [0.01, 3.9])
def test_n3_a_budget_below_2_ms_per_waypoint_is_refused_at_once(node, client, budget):
    goal, _ = line_goal(shipped_model("yumi_right"), 2000, budget=budget)
    r, seconds = timed_goal(client, goal)
    assert r.status == R.STATUS_INVALID_INPUT, r.message
    assert f"time_budget {budget:g} s is too short for 2000 waypoints" in r.message, r.message
    assert "2 ms per waypoint (4 s)" in r.message and seconds < 5.0


@pytest.mark.slow
@pytest.mark.parametrize("n, budget", [(2000, 5.0), (5000, 10.0), (300, 2.0)])
def test_n3_the_budget_is_held_whatever_the_waypoint_count(node, client, n, budget):
    model = shipped_model("yumi_right")
    goal, _ = line_goal(model, n, budget=budget)
    r, seconds = timed_goal(client, goal)
    k = len(r.waypoint_points)  # the timed trajectory has points between the waypoints
    print(f"{n} waypoints, budget {budget} s: result after {seconds:.2f} s, {k} waypoints")
    assert r.status in (R.STATUS_SUCCESS, R.STATUS_TIME_BUDGET_REACHED), r.message
    assert seconds < LOAD_FACTOR * budget + OVERSHOOT_S, (seconds, budget)
    assert r.logged, r.log_message
    assert 1 <= k <= n and r.complete == (k == n)
