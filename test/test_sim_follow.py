"""Run (c) in MuJoCo (loadopt_ros/sim/follow_run.py, docs/sim.md "Run (c)"): the follow mode's
session in lockstep with the simulated yumi_right while the force ramps 5 -> 20 N and the
surface turns 20°. Checks: the contact force turns as commanded (MuJoCo's contact list, not the
F/T sensor the loop reads), the measured torques drop by what the service's answer predicts,
and agree with the project's loads at the last command within 2 % of every effort limit.
About 10 s."""

import numpy as np
import pytest

from loadopt_ros.sim import follow_run
from loadopt_ros.sim.force_loop import contact_wrench
from loadopt_ros.sim.live import LiveRobot, default_turn_axis
from loadopt_ros.sim.scenarios import SCENARIOS


@pytest.fixture(scope="module")
def run():
    return follow_run.run_follow("yumi_right", duration=3.0, solve_budget=2.0)


def _angle(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.degrees(np.arccos(a @ b / np.linalg.norm(a) / np.linalg.norm(b))))


def test_force_turns_in_mujoco():
    """A tilted surface turns the contact force: MuJoCo's contact list (independent of the F/T
    sensor the force loop reads) gives 20 N at 20° from the press axis, about the TCP (no
    moment: a frictionless face through the tip sphere's centre)."""
    robot = LiveRobot("yumi_right")
    d = np.array(SCENARIOS["yumi_right"].direction)
    robot.tilt_surface(np.deg2rad(20.0), default_turn_axis(d))
    robot.set_force(20.0)
    for _ in range(300):
        robot.advance(0.01)
    w = contact_wrench(robot.sim)
    assert np.linalg.norm(w[:3]) == pytest.approx(20.0, abs=0.05)
    assert _angle(w[:3], d) == pytest.approx(20.0, abs=0.2)
    assert np.linalg.norm(w[3:]) < 1e-3


def test_follow_reduces_the_measured_torques(run):
    """(c) loads the joints less than the start posture pressing the same turned force (a'),
    measured in MuJoCo, by what the service's answer predicts (within 1 point); every cycle ran
    (the session's clock is the simulation's) and none held."""
    assert run.cycles == 300 and run.held == 0
    measured = follow_run._pct(run.torque_start, run.torque_follow)
    service = follow_run._pct(run.torque_start, run.predicted_global)
    assert measured > 5.0
    assert abs(measured - service) < 1.0
    assert run.max_pose_error < 1e-3


def test_follow_agrees_with_the_predicted_loads(run):
    """MuJoCo's torques at the end of (c) against statics.joint_loads at the last command with
    the turned force: within 2 % of every effort limit; the F/T reading turned by 20°."""
    assert follow_run.worst_agreement(run) < 0.02
    d = np.array(SCENARIOS["yumi_right"].direction)
    assert _angle(run.wrench_measured[:3], d) == pytest.approx(20.0, abs=0.2)
    assert run.force_measured == pytest.approx(20.0, abs=0.1)


def test_bad_tilt_is_refused_by_name():
    robot = LiveRobot("yumi_right")
    with pytest.raises(ValueError, match="nan"):
        robot.tilt_surface(float("nan"), np.array([1.0, 0, 0]))
    with pytest.raises(ValueError, match="along the press axis"):
        robot.tilt_surface(0.1, np.array([0.0, 0, 1.0]))


def test_markdown_names_every_joint(run):
    text = follow_run.markdown(run)
    for j in run.joint_names:
        assert f"| {j} |" in text
    assert "measured reduction" in text
