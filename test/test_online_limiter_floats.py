"""The command limiter's box and approach in plain floats (online/limiter.py) against the same
formulas written here in numpy arrays (the module docstring's braking bound, velocity and
acceleration box, the approach scaling): the same bits on random states, joints at and past their
limits, steps too fast towards a limit (crossing bounds), unbounded joints; and the array path the
limiter keeps for an a dt^2 that underflowed to 0."""

import numpy as np
import pytest

from loadopt_ros.online.limiter import CommandLimiter

DT = 0.01


def _reference_box(vmax, amax, lo, hi, q, d):
    """The docstring's bounds, in arrays: braking s + s^2 / (2 a dt^2) + s / 2 <= room."""
    a, v = amax * DT * DT, vmax * DT
    with np.errstate(invalid="ignore", divide="ignore"):
        room_up, room_down = hi - q, q - lo
        up = a * (np.sqrt(2.25 + 2.0 * np.maximum(room_up, 0.0) / a) - 1.5)
        down = a * (np.sqrt(2.25 + 2.0 * np.maximum(room_down, 0.0) / a) - 1.5)
    b_lo = np.maximum(np.maximum(-v, d - a), -down)
    b_hi = np.minimum(np.minimum(v, d + a), up)
    bad = b_lo > b_hi
    b_lo = np.where(bad, np.maximum(-v, -down), b_lo)
    b_hi = np.where(bad, np.maximum(np.minimum(v, up), b_lo), b_hi)
    return b_lo, b_hi, bool(bad.any())


def _reference_approach(amax, want, remaining):
    r = np.abs(remaining)
    nw, nr = np.sqrt(want @ want), np.sqrt(r @ r)
    if nw == 0.0 or nr == 0.0:
        return want if nr > 0.0 else np.zeros_like(want)
    A = np.min(amax[r > 0] * DT * DT / r[r > 0])
    sigma = A * (np.sqrt(2.25 + 2.0 / A) - 1.5)
    return want * min(1.0, sigma * nr / nw)


def _limits(rng, n):
    vmax = rng.uniform(0.5, 3.0, n)
    amax = vmax / 0.1 * rng.uniform(0.2, 1.0, n)
    lo, hi = -rng.uniform(1.0, 3.0, n), rng.uniform(1.0, 3.0, n)
    lo[0], hi[0] = -np.inf, np.inf  # an unbounded joint
    return vmax, amax, lo, hi


def _states(rng, lo, hi, vmax):
    n = lo.size
    for kind in range(400):
        q = rng.uniform(np.maximum(lo, -4.0), np.minimum(hi, 4.0))
        if kind % 4 == 1:  # at / just past a limit
            q = np.where(rng.random(n) < 0.5, np.minimum(hi, 5.0), np.maximum(lo, -5.0))
            q = q + rng.normal(0.0, 1e-3, n)
        d = rng.uniform(-1.0, 1.0, n) * vmax * DT
        if kind % 4 == 2:  # full speed towards a limit: the bounds cross
            d = np.sign(rng.normal(size=n)) * vmax * DT
            q = np.where(d > 0, np.minimum(hi, 5.0), np.maximum(lo, -5.0)) - 1e-4 * np.sign(d)
        if kind % 4 == 3:
            d = np.zeros(n)
        yield q, d


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_box_in_floats_has_the_arrays_bits(seed):
    rng = np.random.default_rng(seed)
    n = 7
    vmax, amax, lo, hi = _limits(rng, n)
    lim = CommandLimiter(vmax, amax, lo, hi, DT)
    assert lim._scalar
    crossed = 0
    for q, d in _states(rng, lo, hi, vmax):
        ref_lo, ref_hi, bad = _reference_box(vmax, amax, lo, hi, q, d)
        got_lo, got_hi = lim.box(q, d)
        arr_lo, arr_hi = lim._box_arrays(q, d)
        for got in ((got_lo, got_hi), (arr_lo, arr_hi)):
            assert np.array_equal(got[0], ref_lo) and np.array_equal(got[1], ref_hi)
        assert (got_lo <= got_hi).all()
        crossed += bad
    assert crossed > 0  # the crossing branch was taken


@pytest.mark.parametrize("seed", [0, 1])
def test_approach_in_floats_has_the_arrays_bits(seed):
    rng = np.random.default_rng(seed)
    vmax, amax, lo, hi = _limits(rng, 7)
    lim = CommandLimiter(vmax, amax, lo, hi, DT)
    for k in range(500):
        want = rng.normal(0.0, 10.0 ** rng.uniform(-6, -1), 7)
        r = rng.normal(0.0, 10.0 ** rng.uniform(-8, 0), 7)
        if k % 5 == 0:
            r[rng.random(7) < 0.5] = 0.0  # joints at rest
        if k % 50 == 1:
            want[:] = 0.0
        if k % 50 == 2:
            r[:] = 0.0
        ref = _reference_approach(amax, want, r)
        assert np.array_equal(lim.approach(want, r), ref)


def test_limit_commands_the_same_through_the_array_path():
    """limit's fast path (floats) and its cut paths against the limiter's own array box: the
    same commands, bit for bit, over a random walk that hits the limits."""
    rng = np.random.default_rng(5)
    vmax, amax, lo, hi = _limits(rng, 7)
    lim = CommandLimiter(vmax, amax, lo, hi, DT)
    arrays = CommandLimiter(vmax, amax, lo, hi, DT)
    arrays._scalar = False
    q, d = np.zeros(7), np.zeros(7)
    for k in range(600):
        want = q + rng.normal(0.0, 0.03 if k % 3 else 0.002, 7)
        J = rng.normal(size=(3, 7)) if k % 2 else None
        q1, d1 = lim.limit(q, d, want, J)
        q2, d2 = arrays.limit(q, d, want, J)
        assert np.array_equal(q1, q2) and np.array_equal(d1, d2)
        q, d = q1, d1


def test_underflowed_acceleration_keeps_the_array_path():
    lim = CommandLimiter(np.ones(3), np.array([1.0, 1e-320, 1.0]), -np.ones(3), np.ones(3), DT)
    assert not lim._scalar
    with np.errstate(invalid="ignore", divide="ignore"):
        lo, hi = lim.box(np.zeros(3), np.zeros(3))
        step = lim.approach(np.full(3, 1e-3), np.full(3, 1e-2))
    assert lo.shape == hi.shape == (3,)
    assert np.array_equal(step, np.full(3, 1e-3))  # min(1, nan): the wanted step


def test_resync_decision_in_floats_is_the_arrays():
    """The session's resynchronisation test (|q_meas - q| > tolerance + vmax (age + lag), per
    joint) in plain floats against the same formula in arrays, near the threshold."""
    import solver_common as sc
    from loadopt_ros.online import FollowSession, FollowSettings
    from loadopt_ros.task import LoadTask

    model = sc.shipped("yumi_right")
    q0 = model.neutral()
    p, quat = model.tcp_pose(q0)
    session = FollowSession(
        model, LoadTask(position=p, orientation=quat, wrench=np.zeros(6)), FollowSettings()
    )
    session._state.q_ref = q0.tolist()
    rng = np.random.default_rng(3)
    vmax, tol, lag = session.follower.vmax, session.settings.resync_tolerance, session._lag_time
    resyncs = 0
    for _ in range(300):
        age = float(rng.choice([-0.01, 0.0, rng.uniform(0.0, 0.3)]))
        limit = tol + vmax * (max(age, 0.0) + lag)
        q_meas = q0 + rng.choice([-1.0, 1.0], q0.size) * limit * rng.uniform(0.9, 1.1, q0.size)
        off = np.abs(q_meas - q0)
        notes: list = []
        start = session._start_point(q_meas, q0, off.tolist(), age, notes)
        expect = bool((off > limit).any())
        assert (start is q_meas) == expect and bool(notes) == expect
        resyncs += expect
    assert 0 < resyncs < 300
