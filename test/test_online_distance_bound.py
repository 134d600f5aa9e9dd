"""online/distance_bound.py: the Lipschitz bound that lets a follow cycle leave out the
self-collision rows, checked against coal's distances themselves (finite moves, the rows'
products) on random configurations of the shipped yumi_right, and the follower's commands the
same with and without leaving them out."""

import numpy as np
import pytest

from loadopt_ros.constraints import Point
from loadopt_ros.online import CycleInputs, FollowSession, FollowSettings, PoseInput, WrenchInput
from loadopt_ros.online.distance_bound import DistanceBound, reach_radius
from loadopt_ros.robots import model_info
from loadopt_ros.model import RobotModel
from loadopt_ros.task import LoadTask

Q0 = np.array([-0.5882, -1.199, -0.5882, -0.7348, -1.0123, 0.0419, -0.7994])  # rad


def yumi_with_srdf() -> RobotModel:
    """The shipped yumi_right with its SRDF (its self pairs checked)."""
    info = model_info("yumi_right")
    return RobotModel.from_urdf(
        str(info.urdf_path),
        info.tcp_frame,
        info.base_frame,
        info.locked_joints,
        srdf=str(info.urdf_path.with_suffix(".srdf")),
    )


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return yumi_with_srdf()


def _session(model: RobotModel, q0: np.ndarray = Q0) -> FollowSession:
    p, quat = model.tcp_pose(q0)
    task = LoadTask(position=p, orientation=quat, wrench=np.zeros(6), q_init=q0)
    return FollowSession(model, task, FollowSettings(), measured_wrench=True)


def _random_q(model: RobotModel, rng: np.random.Generator) -> np.ndarray:
    lo, hi = np.maximum(model.lower, -np.pi), np.minimum(model.upper, np.pi)
    return lo + rng.random(model.nq) * (hi - lo)


def test_reach_radius_holds_every_geometry(model: RobotModel) -> None:
    """Every moving geometry's bounding sphere lies within R of the world origin at random
    configurations (pinocchio's geometry placements, not the chain sum the bound uses)."""
    import pinocchio as pin

    c = _session(model).follower.ineq[0]
    geom = c.pairs.geom
    R = reach_radius(model, geom)
    assert 0.1 < R < 5.0
    data, gdata = model.pin_model.createData(), pin.GeometryData(geom)
    rng = np.random.default_rng(4)
    far = 0.0
    for _ in range(200):
        pin.updateGeometryPlacements(
            model.pin_model, data, geom, gdata, model.to_pinocchio(_random_q(model, rng))
        )
        for o, M in zip(geom.geometryObjects, gdata.oMg):
            if o.parentJoint == 0:
                continue
            centre = M.act(np.asarray(o.geometry.aabb_center))
            far = max(far, float(np.linalg.norm(centre)) + float(o.geometry.aabb_radius))
    assert far <= R
    assert far > 0.5 * R  # the bound is not vacuous


def test_distances_move_within_the_bound(model: RobotModel) -> None:
    """|c(q + dq) - c(q)| <= L |dq|_1 and |A dq| <= L |dq|_1 for coal's distances and the
    constraint's Jacobian, on random configurations and moves of 0.001 to 0.3 rad."""
    c = _session(model).follower.ineq[0]
    L = DistanceBound(model, c).lipschitz
    rng = np.random.default_rng(8)
    worst = 0.0
    for _ in range(150):
        q = _random_q(model, rng)
        dq = rng.normal(size=model.nq)
        dq *= 10.0 ** rng.uniform(-3, np.log10(0.3)) / np.abs(dq).sum()
        v0 = c.value(Point(q, None, None)).copy()
        A = c.jacobian(Point(q, None, None)).copy()
        v1 = c.value(Point(q + dq, None, None))
        moved = float(np.abs(dq).sum())
        assert float(np.abs(v1 - v0).max()) <= L * moved + 1e-6
        assert float(np.abs(A @ dq).max()) <= L * moved + 1e-12
        worst = max(worst, float(np.abs(v1 - v0).max()) / (L * moved))
    assert worst > 0.01  # some pair moved at an appreciable fraction of the bound


def test_bound_refuses_without_room(model: RobotModel) -> None:
    c = _session(model).follower.ineq[0]
    b = DistanceBound(model, c)
    q = Q0.copy()
    assert not b.cannot_bind(q, np.zeros(7))  # nothing remembered yet
    values = np.full(len(b.margins), 0.02)
    b.remember(q, values)
    assert b.cannot_bind(q, np.full(7, 1e-9))
    assert not b.cannot_bind(q + 0.01, np.zeros(7))  # moved too far for 0.02 m of room
    values[3] = 0.0005  # a pair within SLACK of its margin
    b.remember(q, values)
    assert not b.cannot_bind(q, np.zeros(7))
    values[3], values[5] = 0.02, -0.015  # margin 0.01: inside contact
    b.remember(q, values)
    assert not b.cannot_bind(q, np.zeros(7))


def _run(model: RobotModel, skip: bool, cycles: int) -> tuple:
    """Commands of a session on an ideal robot: 1 s holding with a force ramp, then a line."""
    s = _session(model)
    if not skip:
        s.follower._bounds = [None] * len(s.follower._bounds)
    p0, quat = (tuple(float(v) for v in a) for a in model.tcp_pose(Q0))
    names, q = tuple(model.joint_names), tuple(float(v) for v in Q0)
    out, partial = [], 0
    for k in range(cycles):
        t = 0.01 * k
        p = tuple(
            p0[i] + (0.04 * min(max(t - 1.0, 0.0), 1.0) if i == 1 else 0.0) for i in range(3)
        )
        force = (0.0, 0.0, 20.0 * min(t / 0.5, 1.0))
        inp = CycleInputs(
            t,
            names,
            q,
            t - 0.002,
            PoseInput("", p, quat, t - 0.003),
            WrenchInput("", force, (0.0, 0.0, 0.0), t - 0.003),
        )
        c = s.cycle(inp)
        partial += bool(getattr(s.follower, "_partial", False))
        assert c.q is not None
        out.append(c.q.copy())
        q = tuple(float(v) for v in c.q)
    return np.array(out), partial


def test_commands_equal_with_and_without_the_bound(model: RobotModel) -> None:
    with_bound, partial = _run(model, True, 300)
    without, none = _run(model, False, 300)
    assert none == 0 and partial >= 100  # the rows were left out in many cycles
    assert float(np.abs(with_bound - without).max()) <= 1e-12
