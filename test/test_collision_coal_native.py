"""The compiled pair queries (loadopt_ros._native .coal_distances, .coal_first_collision,
.coal_closest; native/src/collision_coal.cpp) against the Python loops over pinocchio's own
Python calls (``pin.computeDistance`` / ``pin.computeCollision``, LOADOPT_NATIVE=0's path) on
many random configurations and walks of yumi (two arms), the Panda with its SRDF and a floor,
and ur5e_track: the same bits (the same pinocchio and coal code on the same state), and within
coal's tolerance of coal's own all-pairs distances by its Python module (an independent call);
bad objects and indices are errors that name them."""

import numpy as np
import pinocchio as pin
import pytest

from loadopt_ros import collision
from loadopt_ros.collision import Obstacle
from loadopt_ros.collision import distances as D
from solver_common import collision_models

pytestmark = pytest.mark.skipif(
    D._coal_native() is None, reason="loadopt_ros._native without coal_distances (not built)"
)

FLOOR = (Obstacle("floor", "plane", (0, 0, 1, 0.0)),)
NAMES = ["yumi", "panda", "ur5e_track"]


@pytest.fixture(scope="module")
def models():
    return collision_models()


def _pairs(model, name):
    """(compiled, Python) PairSets of the same pairs, both with fresh warm starts: the robot's
    self pairs, and for the Panda also its links against a floor."""
    cm = model.collision_model()
    sets = [cm.self_pair_set(0.01)]
    if name == "panda":
        sets.append(cm.obstacle_pair_set(FLOOR, 0.01))
    out = []
    for ps in sets:
        ref = ps.sibling(ps.margin, ps.margins)
        ps.fresh(), ref.fresh()
        ref._native_coal = ref._queries = None
        assert ps._native_coal is not None
        out.append((ps, ref))
    return out


def _witness(ps, idx):
    """(n, p2, p1) of the pairs idx from the GeometryData's distance results (pinocchio's
    Python accessors)."""
    res = ps.gdata.distanceResults
    return np.array(
        [[res[k].normal, res[k].getNearestPoint2(), res[k].getNearestPoint1()] for k in idx]
    ).reshape(-1, 3, 3)


def _walks(model, rng, starts, steps):
    """Random configurations, each followed by a walk of small steps (SLSQP's iterates)."""
    for q in rng.uniform(model.lower, model.upper, size=(starts, model.nq)):
        yield q
        for _ in range(steps):
            q = np.clip(q + rng.normal(scale=0.02, size=model.nq), model.lower, model.upper)
            yield q


@pytest.mark.parametrize("name", NAMES)
def test_compiled_distances_are_the_python_loops_bits(models, name):
    """distances, the witness data and the Jacobian of the compiled queries equal those of the
    Python loop bit for bit along the same sequence of configurations (coal's warm starts
    carried alike), and the distances within the cutoff are coal's all-pairs distances."""
    from test_collision_broadphase import _all_pairs_coal

    model = models[name]
    rng = np.random.default_rng(41)
    exact = 0
    for ps, ref in _pairs(model, name):
        thr = ps.margins + collision.CUTOFF
        for q in _walks(model, rng, 12, 10):
            a, b = ps.distances(q), ref.distances(q)
            assert ps._near == ref._near
            assert np.array_equal(a, b)
            assert ref._W is None and ps._W.shape == (len(ps._near), 3, 3)
            assert np.array_equal(ps._W, _witness(ref, ref._near))
            assert np.array_equal(ps.jacobian(q), ref.jacobian(q))
            exact += len(ps._near)
            if rng.uniform() < 0.2:  # coal's own Python distance, an independent call
                want = _all_pairs_coal(ps, model, q)
                inside, apart = want < thr, want > 0  # penetration depths: EPA, looser
                assert np.allclose(a[inside & apart], want[inside & apart], atol=1e-6)
                assert np.allclose(a[inside], want[inside], atol=1e-4)
    assert exact > 100


@pytest.mark.parametrize("name", NAMES)
def test_compiled_collision_test_is_the_python_loops_answer(models, name, monkeypatch):
    """collides with the compiled loop gives the Python loop's answer and coal's all-pairs
    computeCollisions' (every set through the prefilter here, so that every robot exercises
    it), on random configurations and at half of each."""
    monkeypatch.setattr(D, "PREFILTER_PAIRS", 0)
    model = models[name]
    rng = np.random.default_rng(42)
    hits = tests = 0
    for ps, ref in _pairs(model, name):
        whole = ps.sibling(ps.margin, ps.margins)
        for q in rng.uniform(model.lower, model.upper, size=(150, model.nq)):
            for qq in (q, 0.5 * q):
                want = pin.computeCollisions(
                    model.pin_model,
                    whole.data,
                    whole.geom,
                    whole.gdata,
                    model.to_pinocchio(qq),
                    True,
                )
                got = ps.collides(qq)
                assert got == ref.collides(qq) == bool(want)
                hits, tests = hits + int(got), tests + 1
    assert 0 < hits < tests


@pytest.mark.parametrize("name", NAMES)
def test_compiled_closest_is_the_python_loops_clearance(models, name):
    """closest with the compiled loop gives the Python loop's Clearance (the same distance bits,
    the same pair) and no pair is closer by coal's all-pairs distances."""
    from test_collision_broadphase import _all_pairs_coal

    model = models[name]
    rng = np.random.default_rng(43)
    for ps, ref in _pairs(model, name):
        for q in _walks(model, rng, 15, 2):
            got, want = ps.closest(q), ref.closest(q)
            assert got == want
            assert got.distance <= _all_pairs_coal(ps, model, q).min() + 1e-4


def test_bad_objects_and_indices_are_errors(models):
    native = D._coal_native()
    ps = models["panda"].collision_model().self_pair_set(0.01)
    n = len(ps.pairs)
    q = 0.5 * (models["panda"].lower + models["panda"].upper)
    ps.distances(q)  # placements at q
    d, W = native.coal_distances(ps.geom, ps.gdata, np.array([0, n - 1]))
    assert d.shape == (2,) and W.shape == (2, 3, 3)
    assert native.coal_distances(ps.geom, ps.gdata, np.zeros(0, int))[0].shape == (0,)
    with pytest.raises(ValueError, match=f"pair index {n} is not in \\[0, {n}\\)"):
        native.coal_distances(ps.geom, ps.gdata, np.array([0, n]))
    with pytest.raises(ValueError, match="pair index -1"):
        native.coal_first_collision(ps.geom, ps.gdata, np.array([-1]))
    with pytest.raises(ValueError, match="expected a pinocchio.GeometryData, got Data"):
        native.coal_distances(ps.geom, ps.data, np.array([0]))
    with pytest.raises(ValueError, match="expected a pinocchio.GeometryModel, got str"):
        native.coal_first_collision("geom", ps.gdata, np.array([0]))
    with pytest.raises(ValueError, match=f"closest: 3 bounds for {n} pairs"):
        native.coal_closest(ps.geom, ps.gdata, np.array([0]), np.zeros(3))
    with pytest.raises(ValueError, match="idx must be a vector, got 2 dimensions"):
        native.coal_distances(ps.geom, ps.gdata, np.zeros((1, 1), int))
    pm, nq = models["panda"].pin_model, models["panda"].pin_model.nq
    with pytest.raises(ValueError, match=f"place: q has {nq + 1} coordinates for nq {nq}"):
        ps._queries.collides(pm, ps.data, ps.gdata, np.zeros(nq + 1), ps._limit)
    with pytest.raises(ValueError, match="expected a pinocchio.Model, got Data"):
        ps._queries.collides(ps.data, ps.data, ps.gdata, np.zeros(nq), ps._limit)
    Jw = np.zeros((6, models["panda"].nq))
    with pytest.raises(ValueError, match="PairQueries.jacobian: inconsistent array shapes"):
        ps._queries.jacobian(Jw, np.zeros(n - 1), np.array([0]), np.zeros((1, 3, 3)), 7)
    with pytest.raises(ValueError, match=f"PairQueries.jacobian: pair index {n} outside"):
        ps._queries.jacobian(Jw, np.zeros(n), np.array([n]), np.zeros((1, 3, 3)), 7)
    other = pin.GeometryData(models["yumi"].collision_model().self_pair_set(0.01).geom)
    with pytest.raises(ValueError, match="the GeometryData has \\d+ pairs, its GeometryModel"):
        native.coal_distances(ps.geom, other, np.array([0]))


def test_switched_off_by_loadopt_native(monkeypatch):
    monkeypatch.setenv("LOADOPT_NATIVE", "0")
    assert D._coal_native() is None


@pytest.mark.parametrize("name", NAMES)
def test_joint_homogeneous_is_pinocchios_homogeneous(models, name):
    """joint_homogeneous reads the same matrices as pinocchio's SE3.homogeneous, bit for bit."""
    native = D._coal_native()
    model = models[name]
    data = model.pin_model.createData()
    rng = np.random.default_rng(44)
    for q in rng.uniform(model.lower, model.upper, size=(20, model.nq)):
        pin.forwardKinematics(model.pin_model, data, model.to_pinocchio(q))
        want = np.array([M.homogeneous for M in data.oMi.tolist()])
        assert np.array_equal(native.joint_homogeneous(data), want)
    with pytest.raises(ValueError, match="expected a pinocchio.Data, got GeometryData"):
        native.joint_homogeneous(pin.GeometryData(pin.GeometryModel()))


_HISTORY = """
import sys
sys.path.insert(0, "test")
from dataclasses import replace
import numpy as np
from loadopt_ros.search import solve
from loadopt_ros.taskfile import task_from_dict
from test_study_ray import _study
from test_study_common import REPO, base_task
if sys.argv[1] == "after_another_model":
    from loadopt_ros.manifold import TaskManifold
    from loadopt_ros.task import LoadTask
    from solver_common import shipped
    m = shipped("yumi_right")
    p, quat = m.tcp_pose((m.lower + m.upper) / 2)
    TaskManifold(m, LoadTask(position=p, orientation=quat, wrench=[0] * 6))
study = _study()
model, base = task_from_dict(base_task(), str(REPO / "examples"))
s = study.spec(study.tasks[12])
task = replace(base, position=np.array(s.position), wrench=np.array(s.wrench),
               orientation=np.array(s.orientation), fixed_axes=np.array(s.fixed_axes),
               objective=s.objective)
r = solve(model, task)
print(repr(r.cost), r.q.tobytes().hex())
"""


def test_a_solve_does_not_depend_on_another_models_pair_set_made_before():
    """A study's worker and its in-process loop gave different last bits for one task when a
    collision manifold of another model had been made first in the process (with the compiled
    prefiltered collision test: the process's first box query set coal's box support factor
    otherwise, loadopt_ros/collision/box_support.py): the same solve, alone and after such a
    manifold, in two new processes, gives the same cost and q bit for bit."""
    import os
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = []
    for mode in ("alone", "after_another_model"):
        run = subprocess.run(
            [sys.executable, "-c", _HISTORY, mode],
            cwd=root, capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        assert run.returncode == 0, run.stderr[-2000:]
        out.append(run.stdout.strip().splitlines()[-1])
    assert out[0] == out[1], out


# The PairSet of the history test's solve (examples/yumi_push.yaml: yumi_right, 122 pairs), its
# first distances at Q0 after one collision test at Q1 (the solve's first): by coal's all-pairs
# test (which starts with yumi_body_0's box first in its pair), by the compiled prefiltered
# test (whose first box query is a cylinder against a gripper box: the box second, a rotated
# pair), after coal's own Python distance of a rotated box second in its pair (a generic first
# support direction), or with no test before. Before coal's box support
# factor was pinned (loadopt_ros/collision/box_support.py) the first differed from the others
# at 8 box-cylinder pairs by 2e-18 to 3e-12 m (scripts/box_factor_effect.py).
_FIRST_QUERY = """
import sys
sys.path.insert(0, "test")
import numpy as np
import pinocchio as pin
from loadopt_ros.taskfile import task_from_dict
from test_study_common import REPO, base_task
Q1 = np.frombuffer(bytes.fromhex(sys.argv[2]), float)
Q0 = np.frombuffer(bytes.fromhex(sys.argv[3]), float)
model, base = task_from_dict(base_task(), str(REPO / "examples"))
ps = model.collision_model().self_pair_set(base.collision_margin)
m, qp = model.pin_model, model.to_pinocchio(Q1)
if sys.argv[1] == "all_pairs":
    hit = pin.computeCollisions(m, ps.data, ps.geom, ps.gdata, qp, True)
elif sys.argv[1] == "prefiltered":
    hit = ps._queries.collides(m, ps.data, ps.gdata, qp, ps._limit)
elif sys.argv[1] == "coal_python":
    import coal
    R = pin.rpy.rpyToMatrix(0.3, -0.4, 0.5)
    far = coal.Transform3s(np.eye(3), np.array([1.0, 0.0, 0.0]))
    coal.distance(coal.Cylinder(0.05, 0.2), far, coal.Box(0.1, 0.1, 0.1),
                  coal.Transform3s(R, np.zeros(3)), coal.DistanceRequest(),
                  coal.DistanceResult())
d = ps.distances(Q0)
print(d.tobytes().hex(), ps._W.tobytes().hex())
"""
_Q1 = (
    "fdda13dcdabffbbf1a04a768183303c0a0bbb59c6343e9bf7b69ce8eba69f23f1126937dbbc0b7bf1735aa2e7b"
    "dafe3ff568559fbd7eeebf"
)
_Q0 = (
    "c1af2b03ce14044069ef21507ef5dcbf8035eab611f2d2bf58fb5a651ac1ef3f2d211835fa22abbf2fbf81d0a9"
    "c50040023df34131b30640"
)


def test_pair_distances_do_not_depend_on_the_collision_test_before():
    """The same PairSet distances (values and witness data, bit for bit) at Q0 in four new
    processes whose first box query differed: coal's all-pairs collision test, the compiled
    prefiltered one, coal's Python distance of a rotated box, none."""
    import hashlib
    import os
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = {}
    for first in ("all_pairs", "prefiltered", "coal_python", "none"):
        run = subprocess.run(
            [sys.executable, "-c", _FIRST_QUERY, first, _Q1, _Q0],
            cwd=root, capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        assert run.returncode == 0, run.stderr[-2000:]
        out[first] = run.stdout.strip().splitlines()[-1]
    digest = {k: hashlib.sha1(v.encode()).hexdigest()[:12] for k, v in out.items()}
    assert len(set(out.values())) == 1, digest
