"""The compiled gradient rows of the distance constraints (loadopt_ros._native.pair_rows,
native/src/collision_rows.cpp) against the numpy rows of ``PairSet._rows`` (LOADOPT_NATIVE=0)
and both against central finite differences of coal's distances, on random configurations of
yumi (two arms), the Panda with its SRDF and a floor, and ur5e_track; bad arrays are errors that
name the shape."""

import numpy as np
import pytest

from loadopt_ros import collision
from loadopt_ros.collision import Obstacle
from loadopt_ros.collision import distances as D
from solver_common import collision_models

pytestmark = pytest.mark.skipif(
    D._PAIR_ROWS is None, reason="loadopt_ros._native without pair_rows (not built)"
)

FLOOR = (Obstacle("floor", "plane", (0, 0, 1, 0.0)),)


@pytest.fixture(scope="module")
def models():
    return collision_models()


def _sets(model, name):
    cm = model.collision_model()
    out = [cm.self_pair_set(0.01)]
    if name == "panda":
        out.append(cm.obstacle_pair_set(FLOOR, 0.01))
    return out


def _rows_both(ps, q, monkeypatch):
    """(native, numpy) rows of the pairs within the cutoff at q, and their indices."""
    d = ps.distances(q)
    near = [k for k in ps._near if d[k] < ps.margins[k] + collision.CUTOFF]
    if not near:
        return None, None, near
    native = ps._rows(q, near)
    monkeypatch.setenv("LOADOPT_NATIVE", "0")
    ps._native_rows = D._pair_rows()
    assert ps._native_rows is None
    numpy_rows = ps._rows(q, near)
    monkeypatch.delenv("LOADOPT_NATIVE")
    ps._native_rows = D._pair_rows()
    return native, numpy_rows, near


@pytest.mark.parametrize("name", ["yumi", "panda", "ur5e_track"])
def test_native_rows_equal_the_numpy_rows(models, name, monkeypatch):
    model = models[name]
    rng = np.random.default_rng(31)
    compared = 0
    for ps in _sets(model, name):
        for q in rng.uniform(model.lower, model.upper, size=(60, model.nq)):
            native, numpy_rows, near = _rows_both(ps, q, monkeypatch)
            if near:
                scale = max(1.0, float(np.abs(numpy_rows).max()))
                assert np.abs(native - numpy_rows).max() <= 1e-13 * scale
                compared += len(near)
    assert compared > 20


@pytest.mark.parametrize("name", ["yumi", "panda", "ur5e_track"])
def test_native_rows_match_finite_differences(models, name):
    """Central differences (h = 1e-5) of the values, at pairs separated by more than 1e-4 m
    (GJK: smooth there) and well inside the cutoff."""
    model = models[name]
    rng = np.random.default_rng(32)
    checked, h = 0, 1e-5
    for ps in _sets(model, name):
        assert ps._native_rows is not None
        for q in rng.uniform(model.lower + h, model.upper - h, size=(30, model.nq)):
            v, J = ps.value(q).copy(), ps.jacobian(q).copy()
            rows = np.flatnonzero((v < collision.CUTOFF - 1e-3) & (v + ps.margins > 1e-4))
            if not rows.size:
                continue
            Jn = np.zeros((len(rows), model.nq))
            for j in range(model.nq):
                dq = np.zeros(model.nq)
                dq[j] = h
                Jn[:, j] = (ps.value(q + dq)[rows] - ps.value(q - dq)[rows]) / (2 * h)
            for r, k in enumerate(rows):
                scale = max(1.0, float(np.abs(Jn[r]).max()))
                assert np.abs(J[k] - Jn[r]).max() <= 1e-4 * scale, ps.names[k]
                checked += 1
    assert checked > 10


def test_bad_arrays_are_errors_naming_the_shape():
    f = D._PAIR_ROWS
    W, Jw, S = np.zeros((2, 3, 3)), np.zeros((6, 4)), np.zeros((5, 4))
    idx = np.array([0, 4])
    assert f(W, Jw, S, S, idx).shape == (2, 4)
    with pytest.raises(ValueError, match="W must be k x 3 x 3, got 2 x 3 x 2"):
        f(np.zeros((2, 3, 2)), Jw, S, S, idx)
    with pytest.raises(ValueError, match="Jw must be 6 x nv, got 5 x 4"):
        f(W, np.zeros((5, 4)), S, S, idx)
    with pytest.raises(ValueError, match="S1, S2 must be pairs x 4"):
        f(W, Jw, np.zeros((5, 3)), S, idx)
    with pytest.raises(ValueError, match="idx must have 2 entries"):
        f(W, Jw, S, S, np.array([0]))
    with pytest.raises(ValueError, match="pair index 5 outside 0..4"):
        f(W, Jw, S, S, np.array([0, 5]))


@pytest.mark.skipif(D._SPHERE_BOUNDS is None, reason="loadopt_ros._native without sphere_bounds")
@pytest.mark.parametrize("name", ["yumi", "panda", "ur5e_track"])
def test_native_sphere_bounds_equal_numpy_and_hold_against_coal(models, name):
    """The compiled sphere bounds equal the numpy ones (1e-12 m) and are below coal's distance
    of every pair (test_collision_broadphase's all-pairs coal), floor and tilted planes too."""
    from test_collision_broadphase import OBSTACLES, _all_pairs_coal

    model = models[name]
    cm = model.collision_model()
    rng = np.random.default_rng(33)
    for ps in (cm.self_pair_set(0.01), cm.obstacle_pair_set(FLOOR + OBSTACLES, 0.01)):
        for q in rng.uniform(model.lower, model.upper, size=(25, model.nq)):
            native = ps._lower_bounds(q)
            numpy_bounds = ps._bounds(ps.data)  # the placements at q, left by _lower_bounds
            finite = np.isfinite(numpy_bounds)
            assert np.array_equal(finite, np.isfinite(native))
            assert np.abs(native[finite] - numpy_bounds[finite]).max() <= 1e-12
            assert np.all(native <= _all_pairs_coal(ps, model, q) + 1e-9)


def test_bad_bound_arrays_are_errors():
    f = D._SPHERE_BOUNDS
    if f is None:
        pytest.skip("loadopt_ros._native without sphere_bounds")
    H = np.tile(np.eye(4), (2, 1, 1))
    i, e, z = np.array([0]), np.zeros(0, dtype=np.int64), np.zeros(0)
    ok = (np.array([0, 1]), np.zeros((2, 3)), i, np.array([1]), np.zeros(1))
    assert f(H, *ok, e, e, e, np.zeros((0, 3)), z, z).shape == (1,)
    with pytest.raises(ValueError, match="H must be joints x 4 x 4, got 2 x 3 x 4"):
        f(H[:, :3], *ok, e, e, e, np.zeros((0, 3)), z, z)
    with pytest.raises(ValueError, match="joint index 2 outside 0..1"):
        f(H, np.array([0, 2]), *ok[1:], e, e, e, np.zeros((0, 3)), z, z)
    with pytest.raises(ValueError, match="geometry index 3 outside 0..1"):
        f(H, ok[0], ok[1], np.array([3]), *ok[3:], e, e, e, np.zeros((0, 3)), z, z)


@pytest.mark.skipif(D._motion_native() is None, reason="loadopt_ros._native without keep_far")
@pytest.mark.parametrize("name", ["yumi", "panda", "ur5e_track"])
def test_native_motion_bound_selects_the_numpy_pairs(models, name):
    """Along walks of small steps (SLSQP's iterates) a PairSet with the compiled motion bound
    and a sibling with the numpy one ask coal for the same pairs and give the same distances
    (1e-12 m), and the motion bound proves pairs far on the way; every pair within the cutoff
    is coal's all-pairs distance (1e-6 m apart, 1e-4 m for EPA's penetration depths)."""
    from test_collision_broadphase import _all_pairs_coal

    model = models[name]
    rng = np.random.default_rng(34)
    proved = 0
    for ps in _sets(model, name):
        ref = ps.sibling(ps.margin, ps.margins)
        ref._native_motion = ref._queries = None  # the numpy motion bound
        thr = ps.margins + collision.CUTOFF
        for q in rng.uniform(model.lower + 0.3, model.upper - 0.3, size=(4, model.nq)):
            for _ in range(15):
                q = np.clip(q + rng.normal(scale=0.01, size=model.nq), model.lower, model.upper)
                a, b = ps.distances(q).copy(), ref.distances(q)
                assert ps._near == ref._near
                assert np.abs(a - b).max() <= 1e-12
                proved += int(np.sum(ps._lower_bounds(q) < thr)) - len(ps._near)
                exact = _all_pairs_coal(ps, model, q)
                inside, apart = exact < thr, exact > 0  # penetration depths: EPA, looser
                assert np.allclose(a[inside & apart], exact[inside & apart], atol=1e-6)
                assert np.allclose(a[inside], exact[inside], atol=1e-4)
                assert np.all(a[~inside] >= thr[~inside])
    assert proved > 0


def test_bad_motion_arrays_are_errors():
    native = D._motion_native()
    if native is None:
        pytest.skip("loadopt_ros._native without keep_far")
    d, thr, L, q = np.zeros(3), np.ones(3), np.ones((3, 2)), np.zeros(2)
    Q, dref = np.zeros((3, 2)), np.full(3, 2.0)
    assert list(native.near_pairs(d, thr, L, q, Q, dref)) == []  # every pair proved far
    assert np.array_equal(d, [2.0, 2.0, 2.0])
    with pytest.raises(ValueError, match="d must be a writeable C-ordered float64 array of 3"):
        native.near_pairs(np.zeros(3, dtype=np.float32), thr, L, q, Q, dref)
    with pytest.raises(ValueError, match="Qref must be a writeable C-ordered float64 array"):
        native.keep_far(np.array([0]), d, thr, np.ones(3), q, np.zeros((3, 2)).T, dref)
    with pytest.raises(ValueError, match="pair index 3 outside 0..2"):
        native.keep_far(np.array([3]), d, thr, np.ones(3), q, Q, dref)


@pytest.mark.skipif(D._SPHERE_BOUNDS is None, reason="loadopt_ros._native without sphere_bounds")
def test_prefiltered_collision_test_gives_coals_all_pairs_answer(models):
    """yumi's 378 pairs take the sphere prefilter; its answers equal coal's all-pairs
    computeCollisions (a sibling GeometryData) on random configurations and at half of each."""
    import pinocchio as pin

    model = models["yumi"]
    ps = model.collision_model().self_pair_set(0.01)
    assert len(ps.pairs) >= D.PREFILTER_PAIRS and ps._native_bounds is not None
    ref = ps.sibling(ps.margin, ps.margins)
    rng = np.random.default_rng(35)
    hits = 0
    for q in rng.uniform(model.lower, model.upper, size=(300, model.nq)):
        for qq in (q, 0.5 * q):
            want = pin.computeCollisions(
                model.pin_model, ref.data, ref.geom, ref.gdata, model.to_pinocchio(qq), True
            )
            assert ps.collides(qq) == bool(want)
            hits += int(want)
    assert 20 < hits < 580
