"""The self-motion trace with collision on (search/tracing.py ``fine``, SearchSettings
.colliding_step): free stretches keep the coarse step, every step next to an inadmissible point
(into a colliding stretch, inside it and out of it) is at most the fine step."""

import time

import numpy as np
import pytest

from loadopt_ros import search
from loadopt_ros.search.collision_hooks import TRACE_STEP
from loadopt_ros.search import DEFAULT
from loadopt_ros.search.tracing import trace_self_motion
from loadopt_ros.task import LoadTask
from solver_common import shipped

STEP = DEFAULT.trace_step  # 0.5 rad
SLACK = 1.25  # arc length of a corrected step over the predictor's h (curvature, correction)


def _traces():
    """(fine trace, coarse trace) through poses of random yumi_right configurations whose
    self-motion has admissible and inadmissible points (margin 0.02 m)."""
    model = shipped("yumi_right")
    rng = np.random.default_rng(21)
    for _ in range(40):
        q = rng.uniform(model.lower + 0.1, model.upper - 0.1)
        p, quat = model.tcp_pose(q)
        task = LoadTask(
            position=p, orientation=quat, wrench=[0, 0, -5, 0, 0, 0], collision_margin=0.02
        )
        out = []
        for fine in (TRACE_STEP, None):
            prob = search.Problem(model, task, deadline=time.perf_counter() + 60)
            out.append(trace_self_motion(prob, q, STEP, 300, fine=fine))
        if out[0].OK.any() and not out[0].OK.all():
            return out
    pytest.fail("no pose with a partly colliding self-motion in 40 tries")


@pytest.fixture(scope="module")
def traces():
    return _traces()


def _steps(tr):
    """(|arc length| of each step between neighbours, whether a neighbour is inadmissible)."""
    ds = np.abs(np.diff(tr.S))
    near = ~tr.OK[:-1] | ~tr.OK[1:]
    return ds, near


def test_steps_next_to_collisions_are_fine(traces):
    fine, coarse = traces
    ds, near = _steps(fine)
    assert near.any() and (~near).any()
    assert np.all(ds[near] <= SLACK * TRACE_STEP), ds[near].max()
    # free stretches keep the coarse step (the point of the change: fewer traced points there)
    assert ds[~near].max() > SLACK * TRACE_STEP


def test_without_fine_the_same_check_fails(traces):
    """The check above can fail: the coarse trace steps over transitions at 0.5 rad."""
    _, coarse = traces
    ds, near = _steps(coarse)
    assert near.any() and ds[near].max() > SLACK * TRACE_STEP


def test_collision_settings_set_the_fine_step():
    cfg = search.SearchSettings()
    from loadopt_ros.search import collision_hooks

    on = collision_hooks.search_settings(cfg)
    assert on.trace_step == cfg.trace_step and on.colliding_step == TRACE_STEP
    ref = collision_hooks.search_settings(search.REFERENCE)
    assert ref.colliding_step == search.REFERENCE.trace_step  # already finer
