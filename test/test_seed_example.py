"""The worked example (scripts/seed_example.py, docs/seed-example.md) in quick mode: its key shape
claims.

Thresholds come from the full run (`make example`, docs/seed-example.md): gravity off, Psi = I
reduces 15.8 % from the elbow-out-and-down start (the start is near the best of its pose on this
model; the method's 73 % does not carry over, see the document), gravity on 79 %. We assert > 10 %
and > 40 % respectively, so a solver that stops finding the better branch fails.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from loadopt_ros.manifold import task_error

REPO = Path(__file__).resolve().parent.parent


def _load_script():
    spec = importlib.util.spec_from_file_location(
        "seed_example", REPO / "scripts" / "seed_example.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    mod = _load_script()
    out = tmp_path_factory.mktemp("seed_example")
    return mod, mod.run(out, quick=True)


def _results(example, gravity):
    _, out = example
    return {k: v[0] for k, v in out["runs"][gravity].items()}


@pytest.mark.parametrize("gravity", [False, True])
def test_best_below_initial_and_worst_above(example, gravity):
    for key, r in _results(example, gravity).items():
        assert r.success, (key, r.message)
        assert r.cost < r.initial_cost, key
        assert r.worst_cost >= r.initial_cost, key


def test_fixed_pose_reduction_is_large(example):
    assert _results(example, False)["fixed"].reduction > 10.0
    assert _results(example, True)["fixed"].reduction > 40.0


@pytest.mark.parametrize("gravity", [False, True])
def test_more_freedom_reduces_at_least_as_much(example, gravity):
    r = _results(example, gravity)
    assert r["rx_free"].cost <= r["fixed"].cost + 1e-6
    assert r["yz_free"].cost <= r["fixed"].cost + 1e-6


@pytest.mark.parametrize("gravity", [False, True])
def test_best_configurations_hold_the_pose(example, gravity):
    mod, out = example
    model = mod.build_model(gravity)
    for key, mask, *_ in mod.CASES:
        r = out["runs"][gravity][key][0]
        task = mod.make_task(model, out["init"]["q"], mask)
        e = task_error(model, task, r.q)
        held = np.asarray(mask, dtype=bool)
        assert np.max(np.abs(e[held])) < 1e-6, (key, e)
        assert np.all(r.q >= model.lower) and np.all(r.q <= model.upper), key


def test_initial_configuration_is_as_documented(example):
    mod, out = example
    init = out["init"]
    model = out["model"]
    p, R = model.fk(init["q"])
    assert np.allclose(p, mod.TCP_POSITION, atol=1e-6)
    assert np.allclose(R[:, 2], [1.0, 0.0, 0.0], atol=1e-6)  # tool pointing forward
    assert abs(init["swivel_deg"] - mod.SWIVEL_TARGET_DEG) < 10.0
    assert init["margin"] >= mod.MARGIN - 1e-9


def test_markdown_and_pictures_written(example):
    _, out = example
    md = out["markdown"].read_text()
    assert "make example" in md
    assert "0.2926" in md and "64.1 %" in md
    r = _results(example, False)["fixed"]
    assert f"{r.cost:.4f}" in md and f"{r.initial_cost:.4f}" in md
    assert len(out["images"]) == 6
    for img in out["images"]:
        assert img.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", img
        assert img.stat().st_size > 10_000, img
        assert img.relative_to(out["markdown"].parent).as_posix() in md


def test_collision_free_answers_beside_the_colliding_one(example):
    """With the collision constraints: the unconstrained best of Psi = I (gravity off) collides,
    the collision-aware answer (margin 0) does not, by coal called directly, and costs more."""
    from bench.collision_bench import check_distance

    mod, out = example
    model = out["model"]
    r_off = _results(example, False)["fixed"]
    d_off, pair_off = check_distance(model, r_off.q)
    assert d_off < 0 and set(pair_off) == {"yumi_link_2_r", "yumi_link_4_r"}
    assert out["off_check"]["fixed"][0] == pytest.approx(d_off)
    for gravity in (False, True):
        for key, *_ in mod.CASES:
            res, _, (d, pair), *_ = out["collision"][gravity][key]
            assert res.success, (gravity, key, res.message)
            model_g = mod.build_model(gravity)
            assert check_distance(model_g, res.q)[0] == pytest.approx(d)
            assert d >= mod.seed_collision.MARGIN - 1e-5, (gravity, key, pair, d)
    free = out["collision"][False]["fixed"][0]
    assert free.cost > r_off.cost
    # the default margin (0.01 m): no configuration of this pose keeps it, and the dense check
    # agrees (the largest clearance of its IK sample is below the margin)
    assert out["collision_default"][False]["fixed"][0].status.name == (
        "NO_ADMISSIBLE_CONFIGURATION"
    )
    n, best, _, free_frac = out["dense"]
    assert n > 500 and 0 < best < mod.seed_collision.DEFAULT_MARGIN and 0 < free_frac < 1
    md = out["markdown"].read_text()
    assert "## With the collision constraints" in md and "6_collision.png" in md
    assert f"{free.cost:.4f}" in md
