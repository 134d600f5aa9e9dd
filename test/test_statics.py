"""Loads tau = G + J^T w against independent computations, analytic derivatives against finite
differences."""

import numpy as np
import pinocchio as pin
import pytest

from loadopt_ros import statics
from loadopt_ros.manifold import pose_error_jacobian, task_error
from loadopt_ros.task import LoadTask

from solver_common import panda, random_q, rrc, shipped

ROBOTS = {
    "yumi_right": lambda: shipped("yumi_right", payload_mass=0.3, payload_com=(0, 0, 0.02)),
    "yumi": lambda: shipped("yumi"),
    "ur5e_track": lambda: shipped("ur5e_track", payload_mass=1.0, payload_com=(0.01, 0, 0.05)),
    "gantry": lambda: shipped("gantry", payload_mass=2.0),
    "panda": lambda: panda(payload_mass=0.5, payload_com=(0, 0.01, 0.03)),
    "solver_rrc": lambda: rrc(payload_mass=0.2, payload_com=(0.02, 0, 0)),
}


def potential_energy(model, q):
    """V(q) = -sum m_i g . c_i over the links, payload included (pinocchio's link masses and
    COMs)."""
    m, d = model.pin_model, model.data
    pin.forwardKinematics(m, d, model.to_pinocchio(q))
    g = m.gravity.linear
    return -sum(
        m.inertias[j].mass * g @ d.oMi[j].act(m.inertias[j].lever) for j in range(1, m.njoints)
    )


def tcp_twist_fd(model, q, i, h=1e-6):
    """Finite-difference TCP displacement and rotation (base axes) per unit motion of joint i."""
    dq = np.zeros(model.nq)
    dq[i] = h
    p1, x1 = model.tcp_pose(q + dq)
    p0, x0 = model.tcp_pose(q - dq)
    R1 = pin.Quaternion(np.array(x1)).toRotationMatrix()
    R0 = pin.Quaternion(np.array(x0)).toRotationMatrix()
    return np.concatenate(((p1 - p0) / (2 * h), pin.log3(R1 @ R0.T) / (2 * h)))


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_gravity_is_gradient_of_potential_energy(name):
    model = ROBOTS[name]()
    rng = np.random.default_rng(1)
    h = 1e-6
    for _ in range(3):
        q = random_q(model, rng)
        G = statics.gravity_loads(model, q)
        fd = np.array(
            [
                (potential_energy(model, q + h * e) - potential_energy(model, q - h * e)) / (2 * h)
                for e in np.eye(model.nq)
            ]
        )
        assert np.allclose(G, fd, atol=1e-5 * max(1.0, np.abs(G).max())), (G, fd)


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_jacobian_transpose_wrench_is_virtual_work(name):
    model = ROBOTS[name]()
    rng = np.random.default_rng(2)
    for _ in range(3):
        q = random_q(model, rng)
        w = rng.normal(size=6) * [20, 20, 20, 2, 2, 2]
        a = statics.joint_loads(model, q, w) - statics.gravity_loads(model, q)
        vw = np.array([w @ tcp_twist_fd(model, q, i) for i in range(model.nq)])
        assert np.allclose(a, vw, atol=1e-5 * max(1.0, np.abs(a).max())), (a, vw)


def test_gravity_off_and_payload():
    model = panda(gravity=False)
    q = panda().neutral()
    assert np.allclose(statics.gravity_loads(model, q), 0.0)
    heavy, light = panda(payload_mass=2.0), panda()
    dG = statics.gravity_loads(heavy, q) - statics.gravity_loads(light, q)
    # a point mass at the TCP origin pulls the tool down with m g: the same loads as the tool
    # exerting m g UPWARDS on its environment (w is what the tool exerts, see statics.py)
    expected = statics.joint_loads(light, q, [0, 0, 2.0 * 9.81, 0, 0, 0]) - statics.gravity_loads(
        light, q
    )
    assert np.allclose(dG, expected, atol=1e-9)
    assert np.abs(dG).max() > 1.0


@pytest.mark.parametrize("name", ["yumi_right", "ur5e_track", "panda", "solver_rrc"])
def test_load_derivative_matches_finite_differences(name):
    model = ROBOTS[name]()
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(3):
        q = random_q(model, rng)
        w = rng.normal(size=6) * [20, 20, 20, 2, 2, 2]
        t = statics.load_terms(model, q, w)
        fd = np.array(
            [
                (
                    statics.joint_loads(model, q + h * e, w)
                    - statics.joint_loads(model, q - h * e, w)
                )
                / (2 * h)
                for e in np.eye(model.nq)
            ]
        ).T
        assert np.allclose(t.dtau, fd, atol=1e-5 * max(1.0, np.abs(fd).max()))
        fdG = np.array(
            [
                (statics.gravity_loads(model, q + h * e) - statics.gravity_loads(model, q - h * e))
                / (2 * h)
                for e in np.eye(model.nq)
            ]
        ).T
        assert np.allclose(t.dG, fdG, atol=1e-5 * max(1.0, np.abs(fdG).max()))
        J, dJ = statics.jacobian_derivative(model, q)
        fdJ = np.stack(
            [
                (
                    statics.loads_and_jacobian(model, q + h * e, w)[1]
                    - statics.loads_and_jacobian(model, q - h * e, w)[1]
                )
                / (2 * h)
                for e in np.eye(model.nq)
            ],
            axis=2,
        )
        assert np.allclose(dJ, fdJ, atol=1e-6)
        assert np.allclose(J, t.J, atol=1e-12)


@pytest.mark.parametrize("name", ["yumi_right", "solver_rrc"])
def test_task_error_jacobian_matches_finite_differences(name):
    model = ROBOTS[name]()
    rng = np.random.default_rng(4)
    q = random_q(model, rng)
    p, quat = model.tcp_pose(random_q(model, rng))
    task = LoadTask(position=p, orientation=quat, wrench=np.zeros(6))
    _, R, J = model.kinematics(q)
    from loadopt_ros.manifold import quat_to_matrix as _quat_to_matrix

    Je = pose_error_jacobian(R, J, _quat_to_matrix(task.orientation))
    h = 1e-6
    fd = np.array(
        [
            (task_error(model, task, q + h * e) - task_error(model, task, q - h * e)) / (2 * h)
            for e in np.eye(model.nq)
        ]
    ).T
    assert np.allclose(Je, fd, atol=1e-6)


@pytest.mark.parametrize("name", ROBOTS)
def test_load_terms_kinematics_equal_a_fresh_jacobian_pass(name):
    """load_terms takes the joint Jacobians and placements from pinocchio's gravity-derivative
    pass (no computeJointJacobians of its own). That pass leaves data.J and data.oMi equal, bit
    for bit, to a computeJointJacobians pass on fresh data; and load_terms' p, R, J agree with
    model.kinematics (its own pass, LOCAL_WORLD_ALIGNED from pinocchio)."""
    model = ROBOTS[name]()
    m = model.pin_model
    w = np.array([1.0, -2.0, -30.0, 0.3, 0.2, -0.1])
    rng = np.random.default_rng(5)
    for _ in range(4):
        q = random_q(model, rng)
        qp = model.to_pinocchio(q)
        d1, d2 = m.createData(), m.createData()
        pin.computeGeneralizedGravityDerivatives(m, d1, qp)
        pin.computeJointJacobians(m, d2, qp)
        assert np.array_equal(d1.J, d2.J)
        for j in range(m.njoints):
            assert np.array_equal(d1.oMi[j].homogeneous, d2.oMi[j].homogeneous)
        t = statics.load_terms(model, q, w)
        p, R, J = model.kinematics(q)
        np.testing.assert_allclose(t.p, p, rtol=0, atol=1e-12)
        np.testing.assert_allclose(t.R, R, rtol=0, atol=1e-12)
        np.testing.assert_allclose(t.J, J, rtol=0, atol=1e-12)
