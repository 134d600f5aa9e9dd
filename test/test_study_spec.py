"""Study files without Ray: sweeps, task order, placements, errors naming the key, error rows."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from loadopt_ros.study import StudyError, load_study, study_from_dict
from loadopt_ros.study.cli import describe
from loadopt_ros.study.solving import ModelCache, build_task, solve_spec
from loadopt_ros.search import solve
from test_study_common import REPO, base_task, small_study, write_study


def test_product_count_order_and_grid():
    s = study_from_dict(small_study(nu=3, nv=2), str(REPO))
    assert s.n_tasks == 2 * 2 * 3 * 2
    # positions fastest, then wrenches, then objectives
    assert [t.position for t in s.tasks[:7]] == [0, 1, 2, 3, 4, 5, 0]
    assert s.tasks[6].wrench == 1 and s.tasks[12].objective == 1
    pts = s.positions.points
    assert np.allclose(pts[0], [0.15, -0.6, 0.5]) and np.allclose(pts[2], [0.45, -0.6, 0.5])
    assert np.allclose(pts[5], [0.45, -0.1, 0.5])
    assert s.positions.grid[4].tolist() == [1, 1]
    assert np.allclose(s.positions.uv[5], [0.3, 0.5])
    assert "24 tasks = 1 tools x 1 placements x 2 objectives" in describe(s)


def test_zip_takes_element_k_of_each_and_checks_lengths():
    d = small_study(
        nu=3,
        nv=1,
        combine="zip",
        objectives=["rms"],
        wrenches={"list": [[0, 0, -k, 0, 0, 0] for k in (1, 2, 3)]},
    )
    s = study_from_dict(d, str(REPO))
    assert s.n_tasks == 3
    assert [(t.wrench, t.position) for t in s.tasks] == [(0, 0), (1, 1), (2, 2)]
    d["sweep"]["objectives"] = ["rms", "max"]
    with pytest.raises(StudyError, match="sweep.objectives has 2 elements"):
        study_from_dict(d, str(REPO))


def test_box_list_and_files(tmp_path):
    box = {"min": [0.2, -0.4, 0.5], "max": [0.3, -0.2, 0.6], "n": [2, 3, 2]}
    s = study_from_dict(small_study(positions={"box": box}), str(REPO))
    assert len(s.positions.points) == 12
    assert np.allclose(s.positions.points[1], [0.3, -0.4, 0.5])  # x fastest
    assert s.positions.layer.tolist() == [0] * 6 + [1] * 6
    (tmp_path / "pts.csv").write_text("x,y,z\n0.3,-0.3,0.5\n0.35,-0.25,0.55\n")
    d = small_study(positions={"file": "pts.csv"})
    s = study_from_dict(d, str(tmp_path))
    assert np.allclose(s.positions.points, [[0.3, -0.3, 0.5], [0.35, -0.25, 0.55]])
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"x": [0.1], "y": [0.2], "z": [0.3]}), tmp_path / "pts.parquet")
    s = study_from_dict(small_study(positions={"file": "pts.parquet"}), str(tmp_path))
    assert np.allclose(s.positions.points, [[0.1, 0.2, 0.3]])
    s = study_from_dict(small_study(positions={"list": [[0.3, -0.3, 0.5]]}), str(REPO))
    assert s.positions.kind == "list" and s.n_tasks == 4


def test_placement_moves_pose_and_wrench_into_the_base_frame():
    yaw = 0.4
    d = small_study(
        nu=2, nv=1, placements=[{"name": "moved", "xyz": [0.05, -0.1, 0.02], "rpy": [0, 0, yaw]}]
    )
    s = study_from_dict(d, str(REPO))
    t = s.tasks[2]  # wrench [5, 0, 0] study frame
    spec = s.spec(t)
    rz = Rotation.from_euler("z", yaw).as_matrix()
    p_study = s.positions.points[t.position]
    assert np.allclose(spec.position, rz.T @ (p_study - [0.05, -0.1, 0.02]))
    assert np.allclose(spec.wrench[:3], rz.T @ [5, 0, 0]) and np.allclose(spec.wrench[3:], 0)
    # the solved TCP pose, moved back to the study frame, is the study's pose
    cache = ModelCache([tl.task_dict for tl in s.tools], s.base_dir)
    model, task = build_task(cache, spec)
    res = solve(model, task)
    assert res.success, res.message
    pos, quat = model.tcp_pose(res.q)  # base frame: position (m), x y z w
    assert np.allclose(rz @ pos + [0.05, -0.1, 0.02], p_study, atol=1e-6)
    q_study = Rotation.from_matrix(rz @ Rotation.from_quat(quat).as_matrix()).as_quat()
    assert abs(abs(np.dot(q_study, s.orientations[t.orientation])) - 1) < 1e-9


def test_identity_placement_is_the_base_task_bit_for_bit():
    s = study_from_dict({"task": base_task()}, str(REPO))
    assert s.n_tasks == 1
    spec = s.spec(s.tasks[0])
    b = base_task()
    assert list(spec.position) == b["pose"]["position"] and list(spec.wrench) == b["wrench"]


@pytest.mark.parametrize(
    "sweep, key",
    [
        (
            {
                "positions": {
                    "plane": {
                        "origin": [0, 0, 0],
                        "u": [1, 0, 0],
                        "v": [0, 1, 0],
                        "nu": 0,
                        "nv": 2,
                    }
                }
            },
            "sweep.positions.plane.nu",
        ),
        ({"positions": {"grid": {}}}, "unknown key 'grid' in sweep.positions"),
        ({"positionz": {}}, "unknown key 'positionz' in sweep"),
        (
            {"wrenches": {"directions": [[0, 0, 0]], "magnitudes": [1]}},
            r"sweep.wrenches.directions\[0\]",
        ),
        ({"objectives": ["least"]}, r"sweep.objectives\[0\] is 'least'"),
        ({"fixed_axes": [[1, 1, 1]]}, r"sweep.fixed_axes\[0\]"),
        ({"placements": [{"name": "tilted", "rpy": [0.2, 0, 0]}]}, r"sweep.placements\[0\] tilts"),
        ({"placements": [{"name": "a"}, {"name": "a"}]}, "placement name 'a' is used twice"),
        ({"tools": [{"name": "bad", "tcp_frame": "no_such_frame"}]}, r"sweep.tools\[0\] \(bad\)"),
        ({"orientations": [[0, 0, 0, 2]]}, r"sweep.orientations\[0\]"),
        ({"combine": "cross"}, "sweep.combine is 'cross'"),
    ],
)
def test_bad_study_names_the_key(sweep, key):
    with pytest.raises(StudyError, match=key):
        study_from_dict(small_study(**sweep), str(REPO))


def test_bad_top_level_and_base_task(tmp_path):
    with pytest.raises(StudyError, match="unknown key 'sweeps' in the study file"):
        study_from_dict({"task": base_task(), "sweeps": {}}, str(REPO))
    with pytest.raises(StudyError, match="task is missing"):
        study_from_dict({"sweep": {}}, str(REPO))
    bad = base_task()
    bad["wrench"] = [1, 2]
    with pytest.raises(StudyError, match="task: wrench must have 6 values"):
        study_from_dict({"task": bad}, str(REPO))
    with pytest.raises(StudyError, match="cannot read"):
        load_study(tmp_path / "missing.yaml")


def test_cli_bad_study_exit_2_names_key(tmp_path, capsys):
    from loadopt_ros.cli import main

    plane = {"origin": [0, 0, 0], "u": [1, 0, 0], "v": [0, 1, 0], "nu": 2}  # no nv
    path = write_study(tmp_path, small_study(positions={"plane": plane}))
    rc = main(["study", path, "--output", str(tmp_path / "o.parquet"), "--workers", "0"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "sweep.positions.plane.nv is missing" in err and "Traceback" not in err
    assert not (tmp_path / "o.parquet").exists()


def test_failing_task_is_a_row_with_its_status():
    # objective force with a zero wrench: the solver refuses it (InvalidTask) -> INVALID_INPUT row
    d = small_study(nu=2, nv=1, wrenches={"list": [[0, 0, 0, 0, 0, 0]]}, objectives=["force"])
    s = study_from_dict(d, str(REPO))
    cache = ModelCache([t.task_dict for t in s.tools], s.base_dir)
    rows = [solve_spec(cache, s.spec(t)) for t in s.tasks]
    assert [r.status for r in rows] == ["INVALID_INPUT", "INVALID_INPUT"]
    assert all("nonzero wrench" in r.message and not r.success for r in rows)


def test_a_registered_objective_is_accepted_in_a_study_file(monkeypatch):
    from loadopt_ros import objectives

    class Dummy(objectives.Rms):
        name = "dummy_objective"

    d = small_study(objectives=["rms", "dummy_objective"])
    with pytest.raises(StudyError, match="dummy_objective"):
        study_from_dict(d, str(REPO))
    monkeypatch.setitem(objectives.REGISTRY, Dummy.name, Dummy())  # removed again at the end
    s = study_from_dict(d, str(REPO))
    assert s.n_tasks == 2 * 2 * 4 * 4 and "dummy_objective" in s.objectives
    monkeypatch.undo()
    assert "dummy_objective" not in objectives.REGISTRY
