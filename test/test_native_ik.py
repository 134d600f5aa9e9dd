"""The compiled IK (loadopt_ros._native through loadopt_ros._native_ik) against the Python IK of
manifold.py on many random seeds of three robots, both checked against pinocchio's forward
kinematics computed here; the switch LOADOPT_NATIVE=0 and the fallback when the extension does
not import. In CI (CI=true) the extension must have been built."""

import os
import subprocess
import sys
import zlib

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from loadopt_ros import _native_ik
from loadopt_ros.manifold import POSE_TOL, TaskManifold, quat_to_matrix
from loadopt_ros.task import LoadTask

from loadopt_ros.model import RobotModel
from solver_common import PANDA_LOCKED, panda, panda_urdf, random_q, shipped


def _panda_on_link1():
    """The Panda from its link 1 on, joint 1 locked at 0.4 rad: a base frame that is not the
    root (rotated and raised), so the kernel's base transform is exercised."""
    locked = dict(PANDA_LOCKED, panda_joint1=0.4)
    model = RobotModel.from_urdf(panda_urdf(), "panda_hand_tcp", "panda_link1", locked)
    assert not model.base_is_root and model.plain_layout
    return model


ROBOTS = {
    "yumi_right": lambda: shipped("yumi_right"),
    "ur5e_track": lambda: shipped("ur5e_track"),
    "panda": panda,
    "panda_link1_base": _panda_on_link1,
}
# (fixed_axes, axis_tolerance): fully held, free rz, free z with a bounded rz
MASKS = {
    "fixed": ([1, 1, 1, 1, 1, 1], [0] * 6),
    "free_rz": ([1, 1, 1, 1, 1, 0], [0] * 6),
    "bounded_rz": ([1, 1, 0, 1, 1, 0], [0, 0, 0, 0, 0, 0.05]),
}
SAME = 1e-9  # rad | m: native and Python solutions agree within this
_models: dict = {}


def test_the_extension_is_built_in_ci():
    if os.environ.get("CI") == "true":
        assert _native_ik.available(), _native_ik.native_error()
    # wherever it is missing, it says why
    assert _native_ik.available() == (_native_ik.native_error() == "")


def _need_native():
    if not _native_ik.available():
        assert os.environ.get("CI") != "true", _native_ik.native_error()
        pytest.skip(f"loadopt_ros._native not built: {_native_ik.native_error()}")


def _model(name):
    if name not in _models:
        _models[name] = ROBOTS[name]()
    return _models[name]


def _task(model, q, mask):
    fixed, tol = MASKS[mask]
    p, quat = model.tcp_pose(q)
    return LoadTask(
        position=p,
        orientation=quat,
        wrench=[0, 0, -5, 0, 0, 0],
        fixed_axes=fixed,
        axis_tolerance=tol,
    )


def _manifolds(monkeypatch, model, task):
    """(native, python) manifolds of one task."""
    monkeypatch.setenv("LOADOPT_NATIVE", "1")
    native = TaskManifold(model, task)
    monkeypatch.setenv("LOADOPT_NATIVE", "0")
    python = TaskManifold(model, task)
    assert native._native is not None and python._native is None
    return native, python


def _seeds(man, rng, k):
    """Seeds over a box 20 % wider than the limits: many start clamped at a limit (the active
    set), the others inside."""
    span = man.seed_hi - man.seed_lo
    return rng.uniform(man.seed_lo - 0.2 * span, man.seed_hi + 0.2 * span, size=(k, len(span)))


def _fk_error(model, q, task):
    """e = [p - p*, rotation vector of R R*^T] (m, rad) from pinocchio's forward kinematics in
    the base frame, computed here (scipy's rotation vector, not the package's log3)."""
    m = model.pin_model
    d = m.createData()
    pin.framesForwardKinematics(m, d, q)
    bMf = d.oMf[model.base_id].actInv(d.oMf[model.tcp_id])
    R_target = quat_to_matrix(task.orientation)
    rotvec = Rotation.from_matrix(bMf.rotation @ R_target.T).as_rotvec()
    return np.concatenate((bMf.translation - task.position, rotvec))


def _check_against_fk(model, man, task, results):
    fixed, tol = (np.asarray(v) for v in MASKS[_mask_of(task)])
    for r in results:
        if not r.ok:
            continue
        e = _fk_error(model, r.q, task)
        assert np.abs(e[fixed == 1]).max() <= 2 * POSE_TOL
        bounded = (fixed == 0) & (tol > 0)
        assert np.all(np.abs(e[bounded]) <= tol[bounded] + 2 * POSE_TOL)
        assert np.all(r.q >= man.lo) and np.all(r.q <= man.hi)


def _mask_of(task):
    for name, (fixed, tol) in MASKS.items():
        if np.array_equal(task.fixed_axes, np.asarray(fixed, bool)) and np.array_equal(
            task.axis_tolerance, np.asarray(tol, float)
        ):
            return name
    raise AssertionError("not a mask of this test")


@pytest.mark.parametrize("mask", list(MASKS))
@pytest.mark.parametrize("name", list(ROBOTS))
def test_native_batch_matches_python(monkeypatch, name, mask):
    _need_native()
    model = _model(name)
    rng = np.random.default_rng(zlib.crc32(f"{name}/{mask}".encode()))
    n_ok = n_limit = 0
    for _ in range(4):
        task = _task(model, random_q(model, rng, 0.15), mask)
        native, python = _manifolds(monkeypatch, model, task)
        seeds = _seeds(native, rng, 40)
        n_limit += int(np.any((seeds <= native.lo) | (seeds >= native.hi), axis=1).sum())
        rn, rp = native.project_many(seeds), python.project_many(seeds)
        assert [r.ok for r in rn] == [r.ok for r in rp]
        for a, b in zip(rn, rp):
            if a.ok:
                np.testing.assert_allclose(a.q, b.q, rtol=0, atol=SAME)
                np.testing.assert_allclose(a.e, b.e, rtol=0, atol=SAME)
                np.testing.assert_allclose(a.J, b.J, rtol=0, atol=SAME)
        _check_against_fk(model, native, task, rn)
        n_ok += sum(r.ok for r in rn)
    assert n_ok >= 12 and n_limit >= 40  # the checks above ran on many solutions and limits


@pytest.mark.parametrize("name", list(ROBOTS))
def test_native_single_seed_matches_python_bit_for_bit_where_converged(monkeypatch, name):
    """One seed: the Python IK is the same per-seed iteration with pinocchio's log3 and a
    Cholesky solve, as the kernel."""
    _need_native()
    model = _model(name)
    rng = np.random.default_rng(11)
    for mask in MASKS:
        task = _task(model, random_q(model, rng, 0.15), mask)
        native, python = _manifolds(monkeypatch, model, task)
        for _ in range(15):
            q0 = random_q(model, rng, 0.05)
            a, b = native.project(q0), python.project(q0)
            assert a.ok == b.ok
            if a.ok:
                np.testing.assert_allclose(a.q, b.q, rtol=0, atol=SAME)
            _check_against_fk(model, native, task, [a])


def test_native_follows_a_moved_target(monkeypatch):
    """The online follower moves p_target / R_target of a manifold in place: the kernel reads
    them at each call."""
    _need_native()
    model = _model("yumi_right")
    rng = np.random.default_rng(5)
    q = random_q(model, rng, 0.2)
    native, python = _manifolds(monkeypatch, model, _task(model, q, "fixed"))
    q2 = np.clip(q + 0.05, native.lo, native.hi)
    p, quat = model.tcp_pose(q2)
    for man in (native, python):
        man.p_target = np.asarray(p, dtype=float).copy()
        man.R_target = quat_to_matrix(quat)
        man._RtT = np.ascontiguousarray(man.R_target.T)
    a, b = native.project(q), python.project(q)
    assert a.ok and b.ok
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=SAME)
    np.testing.assert_allclose(model.tcp_pose(a.q)[0], p, rtol=0, atol=2 * POSE_TOL)


def test_switch_off_uses_the_python_ik(monkeypatch):
    monkeypatch.setenv("LOADOPT_NATIVE", "0")
    model = _model("yumi_right")
    man = TaskManifold(model, _task(model, random_q(model, np.random.default_rng(1)), "fixed"))
    assert man._native is None and not _native_ik.enabled()


def test_the_package_works_when_the_extension_does_not_import():
    """A missing or broken build: the import of loadopt_ros._native fails, the Python IK runs."""
    code = (
        "import sys; sys.modules['loadopt_ros._native'] = None\n"
        "import numpy as np\n"
        "from loadopt_ros import _native_ik\n"
        "from loadopt_ros.manifold import TaskManifold\n"
        "from loadopt_ros.task import LoadTask\n"
        "sys.path.insert(0, 'test')\n"
        "from solver_common import shipped\n"
        "m = shipped('yumi_right'); q = (m.lower + m.upper) / 2\n"
        "p, quat = m.tcp_pose(q)\n"
        "man = TaskManifold(m, LoadTask(position=p, orientation=quat, wrench=[0]*6))\n"
        "r = man.project(q + 0.05)\n"
        "print(_native_ik.available(), man._native is None, r.ok, _native_ik.native_error())\n"
    )
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=root, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("False True True ModuleNotFoundError: import of"), out.stdout


def test_kernels_of_one_model_on_several_threads_give_the_serial_answers(monkeypatch):
    """The kernels of a model compute in one pinocchio Data per thread: four threads projecting
    the seeds of four tasks of one model at once, each many times, give bit for bit the answers
    of the same calls made one after the other (a Data shared between threads would mix their
    placements and Jacobians)."""
    from concurrent.futures import ThreadPoolExecutor

    _need_native()
    monkeypatch.setenv("LOADOPT_NATIVE", "1")
    model = _model("yumi_right")
    rng = np.random.default_rng(5)
    mans = [
        TaskManifold(model, _task(model, random_q(model, rng, 0.15), mask))
        for mask in ("fixed", "free_rz", "bounded_rz", "fixed")
    ]
    seeds = [_seeds(m, rng, 60) for m in mans]

    def run(i):
        return [np.concatenate([r.q, r.e]) for r in mans[i].project_many(seeds[i])]

    serial = [run(i) for i in range(4)]
    with ThreadPoolExecutor(4) as pool:
        for _ in range(5):
            for got, want in zip(pool.map(run, range(4)), serial):
                np.testing.assert_array_equal(np.array(got), np.array(want))


def test_a_kernel_per_waypoint_does_not_copy_the_model_data():
    """A path keeps one manifold, with its compiled IK kernel, per waypoint: 2000 kernels of
    yumi_right take well below one pinocchio Data (~100 kB) each (before they shared the
    thread's Data: 108 kB each, 216 kB a trace kernel)."""
    from pathlib import Path

    _need_native()
    model = _model("yumi_right")
    kin = _native_ik._model_kinematics(model)
    assert kin is not None
    lo = np.where(np.isfinite(model.lower), model.lower, -1.0)
    hi = np.where(np.isfinite(model.upper), model.upper, 1.0)

    def rss_kb():
        line = [x for x in Path("/proc/self/status").read_text().splitlines() if "VmRSS" in x]
        return int(line[0].split()[1])

    before = rss_kb()
    native = _native_ik.module()
    kernels = [native.IkKernel(kin, [0, 1, 2, 3, 4, 5], [], np.zeros(0), lo, hi, lo, hi)]
    kernels += [
        native.IkKernel(kin, [0, 1, 2], [], np.zeros(0), lo, hi, lo, hi) for _ in range(1999)
    ]
    per_kernel = (rss_kb() - before) / len(kernels)
    print(f"{len(kernels)} IK kernels of yumi_right: {per_kernel:.1f} kB each (RSS)")
    assert per_kernel < 20.0, per_kernel  # kB
    e, _, _ = kernels[-1].error_jacobian((lo + hi) / 2, np.zeros(3), np.eye(3))
    assert np.all(np.isfinite(e))
