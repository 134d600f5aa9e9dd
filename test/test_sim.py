"""The robot in MuJoCo (loadopt_ros/sim, docs/sim.md): yumi_right's start posture (a) and the
service's answer (b) press on the surface; MuJoCo's actuator torques drop as predicted and agree
with the project's loads G + J^T w within 2 % of every effort limit. Checks against independent
computations: MuJoCo's gravity forces vs pinocchio's G (two engines, one URDF), the F/T sensor vs
MuJoCo's contact list, the move's speed by finite differences. A few seconds in all."""

import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from loadopt_ros.exceptions import ModelError
from loadopt_ros.sim import SimSettings
from loadopt_ros.sim import mjmodel, report, runs
from loadopt_ros.sim.force_loop import ForceLoop, contact_wrench, ft_wrench
from loadopt_ros.sim.servo import JointServos
from loadopt_ros.sim.scenarios import SCENARIOS, scenario_task
from loadopt_ros.statics import gravity_loads

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def yumi():
    return report.run_scenario("yumi_right")


def test_reduction_measured_in_mujoco(yumi):
    """(b) loads the joints less than (a), measured in MuJoCo, by the reduction the service
    predicted (rms, within 2 points), and joint 5 (89 % of its limit in (a)) well below."""
    assert yumi.status == "SUCCESS"
    assert yumi.predicted_reduction > 10.0
    assert yumi.measured_reduction > 10.0
    assert abs(yumi.measured_reduction - yumi.predicted_reduction) < 2.0
    j5 = yumi.joint_names.index("yumi_joint_5_r")
    assert yumi.a.utilization[j5] > 0.8
    assert yumi.b.utilization[j5] < 0.2
    for run in (yumi.a, yumi.b):
        assert not run.saturated
        assert np.all(run.utilization < 1.0)


def test_agreement_within_two_percent_of_each_limit(yumi):
    for run in (yumi.a, yumi.b):
        share = np.abs(run.torque - run.predicted) / run.effort
        assert np.all(share <= report.AGREEMENT_TARGET), share
        # the project's model at MuJoCo's own state and measured wrench: the physics alone
        assert np.allclose(run.torque, run.model_at_state, atol=1e-3 * run.effort.max())
        # steady: the window's spread is far below the agreement
        assert np.all(run.torque_std < 1e-3 * run.effort)


def test_contact_force_reached_and_sensor_matches_contacts(yumi):
    d = np.array(SCENARIOS["yumi_right"].direction)
    for run in (yumi.a, yumi.b):
        assert run.wrench[:3] @ d == pytest.approx(20.0, abs=0.05)
        np.testing.assert_allclose(run.wrench[:3], 20.0 * d, atol=0.05)
        # the F/T sensor against MuJoCo's contact list (mj_contactForce): same wrench
        np.testing.assert_allclose(run.wrench, run.contact, atol=1e-6)
    assert yumi.b.move_time > 0.5
    assert yumi.b.approach_clearance < -0.005  # the move crosses the plane: contacts were off


def test_mujoco_gravity_equals_pinocchio_gravity():
    """MuJoCo's own model of the URDF (bias forces at rest) against pinocchio's G(q)."""
    for name in ("yumi_right", "panda"):
        _, model, task = scenario_task(name)
        s = SimSettings()
        surface = mjmodel.Surface(point=np.array([5.0, 5.0, 5.0]), normal=np.array([0, 0, 1.0]))
        sim = mjmodel.build(model, s, surface)
        rng = np.random.default_rng(4)
        for _ in range(5):
            q = model.lower + (model.upper - model.lower) * rng.random(model.nq)
            sim.set_q(np.concatenate([q, [sim.held[j] for j in sim.joint_names[model.nq :]]]))
            g_mj = sim.data.qfrc_bias[sim.dof_adr[: model.nq]]
            np.testing.assert_allclose(g_mj, gravity_loads(model, q), atol=1e-8)


def test_sensor_sign_in_a_static_push():
    """A press held by hand-set joint references: the F/T wrench is the tool's push (the task's
    sign) and equals the contact list's."""
    sc, model, task = scenario_task("panda")
    s = SimSettings()
    R = model.oMb.rotation
    d = np.array(sc.direction)
    point = model.oMb.translation + R @ task.position + (s.tip_radius - 0.002) * (R @ d)
    sim = mjmodel.build(model, s, mjmodel.Surface(point=point, normal=-(R @ d)))
    q = np.concatenate([task.q_init, np.zeros(len(sim.joint_names) - model.nq)])
    sim.set_q(q)
    servos = JointServos(sim, s)
    servos.set_gains()
    for _ in range(300):
        servos.command(q)
        mujoco.mj_step(sim.model, sim.data)
    w = ft_wrench(sim)
    assert w[:3] @ d > 1.0  # the tool pushes along d (2 mm into the surface)
    np.testing.assert_allclose(w, contact_wrench(sim), atol=1e-6)
    loop = ForceLoop(sim, s, d)
    assert loop.force() == pytest.approx(w[:3] @ d)


def test_move_trajectory_speed_by_finite_differences():
    q0, q1 = np.array([0.0, 1.0, -0.5]), np.array([1.0, 0.5, 0.5])
    vmax = np.array([2.0, 1.0, np.inf])
    T, at = runs.move_trajectory(q0, q1, vmax, 0.5, min_time=0.1)
    t = np.linspace(0, T, 2001)
    r = np.array([at(x) for x in t])
    v = np.diff(r, axis=0) / np.diff(t)[:, None]
    limit = 0.5 * np.array([2.0, 1.0, 1.0])  # no limit (inf): taken as 1 rad/s
    assert np.all(np.abs(v).max(axis=0) <= limit * (1 + 1e-3))
    # the binding joint (|dq| / limit largest: joint 2) reaches its limit
    assert np.abs(v).max(axis=0)[2] == pytest.approx(limit[2], rel=1e-3)
    np.testing.assert_allclose(r[0], q0)
    np.testing.assert_allclose(r[-1], q1)
    assert runs.move_trajectory(q0, q0, vmax, 0.5, 0.5)[0] == 0.0


def test_settings_refuse_bad_values():
    with pytest.raises(ValueError, match="force_target"):
        SimSettings(force_target=-1.0).check()
    with pytest.raises(ValueError, match="contact_timeconst"):
        SimSettings(contact_timeconst=0.001, timestep=0.001).check()
    with pytest.raises(ValueError, match="average_time"):
        SimSettings(average_time=2.0, hold_time=1.0).check()


def test_missing_mesh_is_the_mesh_lookups_refusal(tmp_path):
    from loadopt_ros.model import RobotModel

    urdf = tmp_path / "r.urdf"
    urdf.write_text(
        '<robot name="r"><link name="a"><collision><geometry><mesh filename="nope.stl"/>'
        '</geometry></collision></link><link name="b"><inertial><mass value="1"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="5" velocity="1"/></joint></robot>'
    )
    model = RobotModel.from_urdf(str(urdf), "b")
    surface = mjmodel.Surface(point=np.zeros(3), normal=np.array([0, 0, 1.0]))
    with pytest.raises(ModelError, match="nope.stl"):
        mjmodel.build(model, SimSettings(), surface)


def test_cli_bad_scenario_is_exit_2():
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = subprocess.run(
        [sys.executable, "-m", "loadopt_ros.cli", "sim", "nosuchrobot"],
        capture_output=True, text=True, env=env, timeout=60,
    )  # fmt: skip
    assert out.returncode == 2
    assert "nosuchrobot" in out.stderr and "yumi_right" in out.stderr
    assert "Traceback" not in out.stderr
