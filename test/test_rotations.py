"""The rotation helpers (``loadopt_ros.rotations``) against scipy's ``Rotation`` on random
rotations, in both quaternion orders (x y z w: ROS, pinocchio's coeffs, scipy; w x y z: MuJoCo)."""

import numpy as np
from scipy.spatial.transform import Rotation

from loadopt_ros import rotations


def _random_rotations(n, seed):
    return Rotation.random(n, random_state=np.random.default_rng(seed))


def test_quaternion_helpers_match_scipy_in_both_orders():
    rots = _random_rotations(200, 5)
    for r in rots:
        xyzw = r.as_quat()  # scipy: scalar last, the package's order
        wxyz = r.as_quat(scalar_first=True)
        R = r.as_matrix()
        assert np.allclose(rotations.quat_to_matrix(xyzw), R, atol=1e-12)
        assert np.allclose(rotations.quat_to_matrix(-xyzw), R, atol=1e-12)  # q and -q
        q = np.array(rotations.matrix_to_quat(R))
        assert q[3] >= 0 and np.isclose(np.linalg.norm(q), 1.0)
        assert np.allclose(q, xyzw if xyzw[3] >= 0 else -xyzw, atol=1e-9)
        assert np.array_equal(rotations.xyzw_to_wxyz(xyzw), wxyz)
        assert np.array_equal(rotations.wxyz_to_xyzw(wxyz), xyzw)


def test_rpy_helpers_match_scipy_extrinsic_xyz():
    rng = np.random.default_rng(6)
    for rpy in rng.uniform([-np.pi, -np.pi / 2, -np.pi], [np.pi, np.pi / 2, np.pi], (200, 3)):
        R = Rotation.from_euler("xyz", rpy).as_matrix()
        assert np.allclose(rotations.rpy_to_matrix(*rpy), R, atol=1e-12)
        # R = Rz(yaw) Ry(pitch) Rx(roll), each factor by scipy's single-axis rotations
        Rx, Ry, Rz = (Rotation.from_rotvec(a * e).as_matrix() for a, e in zip(rpy, np.eye(3)))
        assert np.allclose(Rz @ Ry @ Rx, R, atol=1e-12)
        assert np.allclose(rotations.matrix_to_rpy(R), rpy, atol=1e-9)


def test_shortest_arc_turns_z_onto_the_direction():
    for d in [*np.random.default_rng(8).normal(size=(50, 3)), [0, 0, -1.0], [0, 0, 1.0]]:
        d = np.asarray(d, float) / np.linalg.norm(d)
        w, x, y, z = rotations.quat_z_onto(d)
        turned = Rotation.from_quat([x, y, z, w]).apply([0, 0, 1.0])
        assert np.allclose(turned, d, atol=1e-12)
