"""The follow cycle against a recorded trace: test/data/follow_trace.json.gz holds every cycle of
three fixed scenarios (scripts/record_follow_trace.py: a pose line with a wrench ramp and a pose
jump, a run into the joint limits, a branch switch with a free rotation; yumi_right with
self-collision) as recorded by the code before the cycle was made cheaper. Each cycle is replayed
from its recorded state and inputs; its command must equal the recorded one within 1e-12 rad and
hold when the recorded one held. A change of the cycle that alters its results fails here until
the trace is re-recorded on purpose."""

import gzip
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from loadopt_ros.online import FollowSettings
from loadopt_ros.online.replay import replay

REPO = Path(__file__).resolve().parent.parent
TRACE = REPO / "test" / "data" / "follow_trace.json.gz"
TOLERANCE = 1e-12  # rad | m


def _recorder():
    spec = importlib.util.spec_from_file_location(
        "record_follow_trace", REPO / "scripts" / "record_follow_trace.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


REC = _recorder()


@pytest.fixture(scope="module")
def setup():
    model = REC.model()
    with gzip.open(TRACE, "rt") as fh:
        trace = json.load(fh)
    return model, {sc.name: sc for sc in REC.scenarios(model)}, trace


@pytest.mark.parametrize("name", ["rms_line_ramp", "max_joint_limit", "force_free_rz_switch"])
def test_cycles_reproduce_the_recorded_commands(setup, name):
    model, scenarios, trace = setup
    records = trace[name]
    sc = scenarios[name]
    assert len(records) == sc.cycles
    res = replay(model, sc.task(model), FollowSettings(), records, True, TOLERANCE)
    assert res.cycles == sc.cycles
    assert res.mismatches == [], f"differ by up to {res.max_difference:.3g} rad | m"
    assert res.max_difference <= TOLERANCE


def test_the_trace_exercises_the_limits(setup):
    """The fixture is not trivial: the commands move, the joint-limit scenario ends at the
    limits minus zeta1, the switch scenario switches."""
    model, scenarios, trace = setup
    for name, records in trace.items():
        Q = np.array([r["command"] for r in records])
        assert np.max(np.abs(Q[-1] - Q[0])) > 0.05, name
    Q = np.array([r["command"] for r in trace["max_joint_limit"]])
    room = np.minimum(model.upper - Q.max(0), Q.min(0) - model.lower)
    assert np.sum(room <= 0.05 + 1e-9) >= 2  # zeta1 = 0.05 rad, reached by two joints or more
    switching = [r["state"]["switch_target"] is not None for r in trace["force_free_rz_switch"]]
    assert sum(switching) >= 100


def test_singular_value_shortcuts_keep_the_decisions(setup):
    """The cycle skips an SVD where Weyl's inequality decides (correction.py ``_floor_sigma``,
    ``_damping_sigma2``): checked against numpy's own SVD on Jacobians near a reference, some
    near enough for the bound to decide, some not."""
    from loadopt_ros.online import FollowSession
    from loadopt_ros.online import correction as fm

    model, scenarios, _ = setup
    f = FollowSession(model, scenarios["rms_line_ramp"].task(model)).follower
    band = fm.FLOOR_BAND * f.floor_value
    rng = np.random.default_rng(7)
    J0 = model.kinematics(REC.Q0)[2]
    skipped = 0
    for scale in (1e-6, 1e-4, 1e-2, 0.1, 0.3):
        for _ in range(20):
            J = J0 + scale * rng.standard_normal(J0.shape)
            exact = float(np.linalg.svd(J, compute_uv=False)[-1])
            lower = f._floor_sigma(J)
            assert lower <= exact + 1e-12
            assert (lower < band) == (exact < band)  # the floor row and check: same decision
            skipped += lower != exact
            f.held_jacobian, f._held_sigma = J0, float(np.linalg.svd(J0, compute_uv=False)[-1])
            s2 = f._damping_sigma2(J)
            if s2 == fm.SIGMA_DAMP**2:
                assert exact >= fm.SIGMA_DAMP
            else:
                assert abs(s2 - exact**2) <= 1e-12
    assert skipped > 0
