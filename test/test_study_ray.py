"""A study through a local Ray with 2 workers equals the same tasks solved in-process one by one.

One local Ray for the module (2 CPUs, 200 MB object store, loopback only), always shut down.
"""

import math
import os
from dataclasses import replace

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from loadopt_ros.search import solve
from loadopt_ros.study import RunSettings, run_study, study_from_dict
from loadopt_ros.study.runner import LOOPBACK, ray_environment
from loadopt_ros.taskfile import task_from_dict
from test_study_common import REPO, base_task, small_study
from test_study_net import descendants, is_loopback, listening


@pytest.fixture(scope="module")
def local_ray():
    ray_environment(None)
    import ray

    ray.init(
        address="local",
        num_cpus=2,
        _node_ip_address=LOOPBACK,
        include_dashboard=False,
        object_store_memory=200 * 1024 * 1024,
        log_to_driver=False,
        configure_logging=False,
    )
    try:
        yield ray
    finally:
        ray.shutdown()


def _study():
    # 4 x 4 plate x 3 wrenches (one zero: objective force refuses it) x 2 objectives = 96 tasks
    d = small_study(wrenches={"list": [[0, 0, -10, 0, 0, 0], [5, 0, 0, 0, 0, 0], [0] * 6]})
    return study_from_dict(d, str(REPO))


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def _reference_rows(study):
    """Each task solved by search.solve in this process, one by one (single-threaded BLAS)."""
    model, base = task_from_dict(base_task(), str(REPO / "examples"))
    out = []
    with threadpool_limits(limits=1):
        for t in study.tasks:
            s = study.spec(t)
            try:
                task = replace(
                    base,
                    position=np.array(s.position),
                    wrench=np.array(s.wrench),
                    orientation=np.array(s.orientation),
                    fixed_axes=np.array(s.fixed_axes),
                    objective=s.objective,
                )
                out.append(("ok", solve(model, task)))
            except Exception as exc:  # noqa: BLE001
                out.append(("error", exc))
    return model, out


def _check_row(row, ref, joint_names):
    kind, res = ref
    if kind == "error":
        assert row["status"] == "INVALID_INPUT" and row["message"] == str(res)
        return
    assert row["status"] == res.status.name and row["message"] == res.message
    for key in ("cost", "initial_cost", "reduction", "force_scale"):
        assert _same(row[key], float(getattr(res, key))), (key, row[key], getattr(res, key))
    assert row["evaluations"] == res.evaluations
    if res.q is None:
        assert row["q"] == [] and math.isnan(row["max_utilization"])
    else:
        assert row["q"] == [float(x) for x in res.q]
        k = int(np.nanargmax(res.utilization))
        assert row["max_utilization"] == float(res.utilization[k])
        assert row["max_util_joint"] == joint_names[k]


def test_ray_two_workers_equals_in_process_loop(local_ray, tmp_path):
    import pyarrow.parquet as pq

    study = _study()
    assert study.n_tasks == 96
    report = run_study(study, tmp_path / "ray.parquet", RunSettings(workers=2, progress=False))
    assert report.workers == 2 and report.n_solved == 96
    table = pq.read_table(tmp_path / "ray.parquet")
    rows = table.to_pylist()
    assert [r["task"] for r in rows] == list(range(96))
    model, refs = _reference_rows(study)
    for row, ref in zip(rows, refs):
        _check_row(row, ref, model.joint_names)
    statuses = {r["status"] for r in rows}
    assert {"SUCCESS", "INVALID_INPUT"} <= statuses, statuses  # a task that errors is a row
    assert sum(r["status"] == "INVALID_INPUT" for r in rows) == 16
    # and the in-process runner writes the very same file
    run_study(study, tmp_path / "local.parquet", RunSettings(workers=0, progress=False))
    local = pq.read_table(tmp_path / "local.parquet")
    assert repr(local.to_pylist()) == repr(rows)  # NaN-aware: repr, not ==
    assert local.schema.metadata == table.schema.metadata
    assert (tmp_path / "ray.summary.json").exists()


def test_one_worker_and_other_chunks_give_the_same_file(local_ray, tmp_path):
    import pyarrow.parquet as pq

    study = study_from_dict(small_study(nu=3, nv=3), str(REPO))
    run_study(study, tmp_path / "a.parquet", RunSettings(workers=1, chunk=5, progress=False))
    run_study(study, tmp_path / "b.parquet", RunSettings(workers=2, chunk=1, progress=False))
    a, b = pq.read_table(tmp_path / "a.parquet"), pq.read_table(tmp_path / "b.parquet")
    assert repr(a.to_pylist()) == repr(b.to_pylist())


def test_ray_listens_on_loopback_only(local_ray):
    addrs = listening(descendants(os.getpid()))
    assert addrs, "found no listening socket of this process's Ray"
    assert all(is_loopback(a) for a in addrs), addrs


def test_existing_output_needs_resume_or_overwrite(local_ray, tmp_path):
    from loadopt_ros.study import StudyError

    study = study_from_dict(small_study(nu=2, nv=1), str(REPO))
    out = tmp_path / "o.parquet"
    run_study(study, out, RunSettings(workers=0, progress=False))
    with pytest.raises(StudyError, match="already exists: pass --resume"):
        run_study(study, out, RunSettings(workers=0, progress=False))
    rep = run_study(study, out, RunSettings(workers=0, progress=False), resume=True)
    assert rep.n_solved == 0 and rep.n_resumed == study.n_tasks
    other = study_from_dict(small_study(nu=3, nv=1), str(REPO))
    with pytest.raises(StudyError, match="output of another study"):
        run_study(other, out, RunSettings(workers=0, progress=False), resume=True)
