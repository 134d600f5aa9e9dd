"""The constraint interface (constraints/): values and Jacobians against finite differences and
direct computations, the registry, and the extension point itself (a new constraint class
registered in one line changes what the search may return)."""

import numpy as np
import pytest

from loadopt_ros import constraints, search, statics
from loadopt_ros.constraints import Point
from loadopt_ros.manifold import TaskManifold
from loadopt_ros.task import LoadTask

from solver_common import random_q, shipped


def _task(model, q, **kw):
    p, quat = model.tcp_pose(q)
    kw.setdefault("wrench", [0, 0, -5, 0, 0, 0])
    kw.setdefault("collision", False)  # these tests are about the other constraints
    return LoadTask(position=p, orientation=quat, q_init=q, **kw)


def _point(man, q):
    e, Je, J = man.error_jacobian(q)
    return Point(q, e, J, Je, None)


def _fd_jacobian(c, man, q, h=1e-6):
    cols = [
        (c.value(_point(man, q + h * d)) - c.value(_point(man, q - h * d))) / (2 * h)
        for d in np.eye(q.size)
    ]
    return np.array(cols).T


def test_registry_builds_only_active_constraints():
    model = shipped("yumi_right")
    q = random_q(model, np.random.default_rng(0), 0.2)
    kinds = [type(c) for c in TaskManifold(model, _task(model, q)).constraints]
    assert kinds == [constraints.JointMargin]
    task = _task(
        model, q, fixed_axes=[1, 1, 1, 1, 1, 0], axis_tolerance=[0] * 5 + [0.1], zeta2=0.01
    )
    kinds = [type(c) for c in TaskManifold(model, task).constraints]
    assert kinds == [
        constraints.JointMargin,
        constraints.AxisTolerance,
        constraints.SingularityMargin,
    ]


def test_axis_tolerance_value_and_jacobian():
    model = shipped("yumi_right")
    rng = np.random.default_rng(1)
    q = random_q(model, rng, 0.2)
    task = _task(model, q, fixed_axes=[1, 1, 0, 1, 1, 0], axis_tolerance=[0, 0, 0.02, 0, 0, 0.1])
    man = TaskManifold(model, task)
    c = next(x for x in man.constraints if isinstance(x, constraints.AxisTolerance))
    q2 = q + rng.normal(scale=0.05, size=q.size)
    pt = _point(man, q2)
    assert np.allclose(
        c.value(pt), np.concatenate(([0.02, 0.1] - pt.e[[2, 5]], [0.02, 0.1] + pt.e[[2, 5]]))
    )
    assert np.allclose(c.jacobian(pt), _fd_jacobian(c, man, q2), atol=1e-6)
    assert c.admissible(pt) == bool(np.all(np.abs(pt.e[[2, 5]]) <= [0.02, 0.1]))


def test_singularity_margin_against_numpy_svd_and_finite_differences():
    model = shipped("yumi_right")
    rng = np.random.default_rng(4)
    q = random_q(model, rng, 0.2)
    man = TaskManifold(model, _task(model, q, zeta2=0.02))
    c = next(x for x in man.constraints if isinstance(x, constraints.SingularityMargin))
    for _ in range(3):
        q2 = random_q(model, rng, 0.2)
        pt = _point(man, q2)
        s = np.linalg.svd(pt.J, compute_uv=False).min()
        assert c.value(pt)[0] == pytest.approx(s - 0.02, abs=1e-12)
        assert np.allclose(c.jacobian(pt), _fd_jacobian(c, man, q2), atol=1e-5)


class _FirstJointLoadBound(constraints.Constraint):
    """A test-only constraint: |tau_0| <= LIMIT (N m), i.e. c = LIMIT -+ tau_0 >= 0."""

    name = "first joint load"
    LIMIT = None

    def __init__(self, model, wrench):
        self.model, self.wrench = model, wrench

    @classmethod
    def from_task(cls, manifold):
        return cls(manifold.model, manifold.task.wrench)

    def value(self, point):
        t0 = statics.joint_loads(self.model, point.q, self.wrench)[0]
        return np.array([self.LIMIT - t0, self.LIMIT + t0])

    def jacobian(self, point):
        _, dtau = statics.joint_loads_derivative(self.model, point.q, self.wrench)
        return np.vstack((-dtau[0], dtau[0]))


def test_a_new_constraint_is_one_class_and_one_registry_line(monkeypatch):
    model = shipped("yumi_right")
    q = np.array([-0.995, 0.066, -1.043, -1.556, 1.97, 0.244, 2.33])
    task = _task(model, q, wrench=[0, 0, -20, 0, 0, 0], objective="max")
    free = search.solve(model, task)
    tau0 = abs(free.tau[0])
    # a bound that the unconstrained answer violates, but the start's branch can satisfy
    monkeypatch.setattr(_FirstJointLoadBound, "LIMIT", 0.8 * tau0)
    monkeypatch.setattr(constraints, "REGISTRY", constraints.REGISTRY + [_FirstJointLoadBound])
    bound = search.solve(model, task)
    assert bound.success
    assert abs(bound.tau[0]) <= 0.8 * tau0 + 1e-6
    assert bound.cost >= free.cost - 1e-9


def test_pair_distances_admissible_is_coal_with_repeats_and_a_new_pair_set():
    """PairDistances.admissible keeps its collision answers per q: on yumi_right (self pairs)
    it equals coal's test (PairSet.collides) at random q, asked again at the same q, and after its
    PairSet is replaced by one of a much larger margin (the kept answers are forgotten: the same q
    then collide)."""
    from loadopt_ros.constraints.self_collision import SelfCollision

    model = shipped("yumi_right")
    cm = model.collision_model()
    c = SelfCollision(cm.self_pair_set(0.01), 0.01)
    rng = np.random.default_rng(4)
    Q = [random_q(model, rng) for _ in range(25)]
    want = [not c.pairs.collides(q) for q in Q]
    assert any(want) and not all(want)  # both kinds occur
    for _ in range(2):
        assert [c.admissible(Point(q, None, None)) for q in Q] == want
    c.pairs = cm.self_pair_set(0.5)
    wide = [not c.pairs.collides(q) for q in Q]
    assert wide != want
    assert [c.admissible(Point(q, None, None)) for q in Q] == wide
