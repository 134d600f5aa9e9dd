"""Round 4 of the reliability attack (docs/reliability.md "Sizes before the work"): every size
counted before it is parsed or expanded, the CLI's exit code 2 for every bad file or flag, values
that would fail later requests refused where they are set. Each test failed on main (b3b5c21 /
548af6d) for the reason in its docstring.

Big inputs are generated in ``tmp_path``; the node runs in its own process and is attacked
through the standard parameter services, as a DDS peer would; CLI cases run in a subprocess under
the address-space limit of ``test_reliability_files``."""

import json
import time
from types import SimpleNamespace

import numpy as np
import pytest
from rclpy.parameter import Parameter

from loadopt_ros import urdf_bounds, yamltext
from loadopt_ros.collision import cellfile
from loadopt_ros.exceptions import InvalidTask, ModelError
from loadopt_ros.path.spec import ACCELERATION_RANGE
from loadopt_ros.request import check_path_max_acceleration, max_acceleration
from loadopt_ros.ros import conversions
from test_reliability import YUMI, chain_urdf, request_for, rss_mb, yumi
from test_reliability_files import box_chain, run_cli

OBSTACLE = "- {id: b%d, shape: sphere, dimensions: [0.1], pose: {position: [1, 0, 0.5]}}\n"


def many_obstacles(path, n=50_000):
    """A cell file of ``n`` obstacles (3.8 MB for 50,000: under max_urdf_bytes)."""
    path.write_text("obstacles:\n" + "".join(OBSTACLE % i for i in range(n)))
    return path


def deep_yaml(path, depth=100_000):
    path.write_text("obstacles: " + "[" * depth + "]" * depth + "\n")
    return path


def deep_json(path, depth=100_000):
    path.write_text('{"obstacles": ' + '{"a": ' * depth + "1" + "}" * depth + "}")
    return path


def visuals_urdf(n=60_000) -> str:
    """A 6-joint chain whose last link has ``n`` ``<visual><box/>`` elements (3.96 MB for
    60,000: under max_urdf_bytes)."""
    vis = '<visual><geometry><box size="0.01 0.01 0.01"/></geometry></visual>'
    return chain_urdf(6).replace('<link name="l6">', '<link name="l6">' + vis * n)


# ---------------------------------------------------------------------------- cell files
def test_cell_file_counted_before_parsing(tmp_path, monkeypatch):
    """main: 50,000 obstacles were parsed whole (62.9 s, 792 MB on the node) before "50000
    obstacles, at most 256"; a 100,000-deep nesting gave RecursionError."""
    composed = []
    real_load = yamltext.load
    monkeypatch.setattr(yamltext, "load", lambda text: composed.append(1) or real_load(text))
    big = many_obstacles(tmp_path / "big.yaml")
    assert big.stat().st_size < 4 * 2**20
    for path in (big, deep_yaml(tmp_path / "deep.yaml"), deep_json(tmp_path / "deep.json")):
        with pytest.raises(InvalidTask) as err:
            cellfile.read_cell_file(str(path), 4 * 2**20, detail=True)
        assert "counted before parsing" in str(err.value) or "nesting" in str(err.value), err
        with pytest.raises(InvalidTask) as err:  # a peer's text: the one refusal
            cellfile.read_cell_file(str(path), 4 * 2**20)
        assert str(err.value) == cellfile.cell_file_refusal(str(path), 4 * 2**20)
    assert composed == [], "a refused cell file was composed"
    ok = tmp_path / "ok.yaml"
    many_obstacles(ok, 256)
    assert len(cellfile.read_cell_file(str(ok), 4 * 2**20)) == 256  # the bound itself passes


def test_check_shape_bounds_each_kind():
    """Independent of cell files: each bound of ``yamltext.check_shape`` and where it stops."""
    yamltext.check_shape("a: [1, 2, 3]\nb: {c: 1}\n", 3, 3, 10)
    with pytest.raises(yamltext.ShapeRefused, match="more than 2 entries"):
        yamltext.check_shape("a: [1, 2, 3]\n", 3, 2, 100)
    with pytest.raises(yamltext.ShapeRefused, match="more than 2 entries"):
        yamltext.check_shape("{a: 1, b: 2, c: 3}", 3, 2, 100)  # a mapping's entries, not values
    with pytest.raises(yamltext.ShapeRefused, match="nested more than 2 deep"):
        yamltext.check_shape("a: [[1]]\n", 2, 10, 100)
    with pytest.raises(yamltext.ShapeRefused, match="more than 4 values"):
        yamltext.check_shape("a: [1, 2]\nb: [3]\n", 5, 10, 4)
    with pytest.raises(yamltext.AliasRefused):
        yamltext.check_shape("a: &x 1\nb: *x\n", 5, 10, 100)


def test_yaml_nesting_bounded_for_every_user_file():
    """main: ``yamltext.load`` of a 100,000-deep JSON raised RecursionError (every task, path,
    study and parameter file goes through it)."""
    with pytest.raises(yamltext.ShapeRefused, match=f"more than {yamltext.MAX_DEPTH} deep"):
        yamltext.load('{"a": ' * 100_000 + "1" + "}" * 100_000)
    value = yamltext.load("a: " + "[" * 60 + "]" * 60)  # 61 levels: within the bound
    depth = 0
    while isinstance(value, (dict, list)) and value:
        value = value["a"] if isinstance(value, dict) else value[0]
        depth += 1
    assert depth == 60


def test_cli_cell_exit_2_for_deep_and_huge_files_and_flags(tmp_path):
    """main: exit 3 ("internal error: RecursionError") on a deep file; no answer in 120 s on
    50,000 obstacles; exit 3 (MemoryError) on --max-bytes 1000000000000."""
    cases = [
        [str(deep_yaml(tmp_path / "deep.yaml"))],
        [str(deep_json(tmp_path / "deep.json"))],
        [str(many_obstacles(tmp_path / "big.yaml"))],
        ["--max-bytes", "1000000000000", str(tmp_path / "big.yaml")],
        ["--max-bytes", "1e12", str(tmp_path / "big.yaml")],
        ["--max-bytes", "0", str(tmp_path / "big.yaml")],
    ]
    for args in cases:
        rc, _out, err = run_cli("cell", *args, timeout=60)
        assert rc == 2, (args, rc, err)
        assert "internal error" not in err and len(err) < 2000, err


# ---------------------------------------------------------------------------- URDFs
XXE = (
    '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]>\n'
    '<robot name="r"><link name="a">&x;</link><link name="b"/><joint name="j" type="revolute">'
    '<parent link="a"/><child link="b"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
    "</joint></robot>"
)


def test_urdf_counts_stop_at_the_first_bound():
    counts = urdf_bounds.count_urdf(chain_urdf(6), "x")
    assert counts == urdf_bounds.UrdfCounts(6, 7, 0, 0)
    with pytest.raises(ModelError, match="MAX_VISUALS 1024 <visual>"):
        urdf_bounds.count_urdf(visuals_urdf(1025), "x")
    urdf_bounds.count_urdf(visuals_urdf(1024), "x")
    with pytest.raises(ModelError, match="max_joints 64"):
        urdf_bounds.count_urdf(chain_urdf(65), "x")
    with pytest.raises(ModelError, match="entities"):
        urdf_bounds.count_urdf(XXE, "x")


def test_cli_exit_2_on_xxe_big_and_long_urdfs(tmp_path):
    """main: ``loadopt srdf`` exited 3 on an XXE URDF ("internal error: ParseError"), read a 1 GB
    sparse file whole (46.9 s, 3.28 GB) before "could not be parsed", and took a 500-joint chain
    to 7.84 GB without output."""
    xxe = tmp_path / "xxe.urdf"
    xxe.write_text(XXE)
    sparse = tmp_path / "sparse.urdf"
    with open(sparse, "wb") as f:
        f.truncate(2**30)
    chain = tmp_path / "chain.urdf"
    chain.write_text(chain_urdf(500))
    task = tmp_path / "task.yaml"
    task.write_text(
        json.dumps(
            {
                "robot": {"urdf": str(xxe), "tcp_frame": "b"},
                "pose": {"position": [0, 0, 0], "orientation": [0, 0, 0, 1]},
                "wrench": [0, 0, 0, 0, 0, 0],
            }
        )
    )
    cases = [
        (["srdf", str(xxe)], "entities"),
        (["srdf", str(sparse)], f"{2**30} bytes"),
        (["srdf", str(chain)], "max_joints 64"),
        (["solve", str(task)], "entities"),
        (["srdf", "yumi_right", "--time-budget", "-1"], "--time-budget"),
    ]
    for args, text in cases:
        rc, _out, err = run_cli(*args, timeout=60)
        assert rc == 2 and text in err, (args, rc, err)


def test_srdf_time_budget_refuses_at_once_and_progress_lines(capsys, monkeypatch):
    """main: ``loadopt srdf yumi_right --samples 100000`` gave no output in 120 s and had no time
    budget. Now the rate over the first configurations refuses a sample that cannot finish in
    the budget, and a long sample prints progress lines (``PROGRESS_S`` set to 0 here)."""
    from loadopt_ros import cli
    from loadopt_ros.cli import srdf as verb

    rc = cli.main(["srdf", "yumi_right", "--samples", "100000", "--time-budget", "1"])
    err = capsys.readouterr().err
    assert rc == 2 and "more than --time-budget 1 s" in err and "needs about" in err, err
    monkeypatch.setattr(verb, "PROGRESS_S", 0.0)
    rc = cli.main(["srdf", "yumi_right", "--samples", "40", "--seed", "3"])
    out, err = capsys.readouterr()
    assert rc == 0 and "<robot" in out
    lines = [ln for ln in err.splitlines() if "configurations sampled" in ln]
    assert [ln.split()[2] for ln in lines] == ["10", "20", "30", "40"], err


# ---------------------------------------------------------------------------- the node
def test_node_refuses_big_inputs_before_the_work(start_node, tmp_path):
    """main: a 3.96 MB URDF of 60,000 visuals was accepted after 17.5 s (then one MarkerArray of
    60,001 markers held a 0.5 s answer 44.4 s); 64 joints with 199 collision boxes (19,488 pairs
    on different bodies, under max_collision_pairs) were accepted after 74 s at 921 MB; a cell
    file of 50,000 obstacles blocked the parameter set 62.9 s at 792 MB; a 100,000-deep cell file
    gave "internal error: RecursionError"."""
    node = start_node("--params-file", YUMI)
    assert node.set_parameters([Parameter("time_budget", value=0.5)])[0].successful  # warm-up
    before = rss_mb(node.proc.proc.pid)
    urdf = visuals_urdf()
    assert len(urdf) < 4 * 2**20
    t0 = time.monotonic()
    res = node.set_parameters([Parameter("robot_description", value=urdf)])[0]
    dt = time.monotonic() - t0
    print(f"60,000-visual URDF refused in {dt:.3f} s: {res.reason[:120]}")
    assert not res.successful and "MAX_VISUALS 1024" in res.reason and dt < 1.0, res.reason
    t0 = time.monotonic()
    res = node.set_parameters(
        [
            Parameter("robot_description", value=box_chain(64, 199)),
            Parameter("tcp_frame", value="l64"),
            Parameter("base_frame", value="l0"),
        ],
        atomically=True,
    )[0]
    dt = time.monotonic() - t0
    print(f"64 joints, 199 boxes refused in {dt:.3f} s: {res.reason[:160]}")
    assert not res.successful and "would sample 19488 geometry pairs" in res.reason, res.reason
    assert dt < 5.0
    files = [many_obstacles(tmp_path / "big.yaml")]
    files += [deep_yaml(tmp_path / "deep.yaml"), deep_json(tmp_path / "deep.json")]
    for path in files:
        t0 = time.monotonic()
        res = node.set_parameters([Parameter("cell_obstacles_file", value=str(path))])[0]
        dt = time.monotonic() - t0
        print(f"{path.name} refused in {dt:.3f} s")
        refusal = cellfile.cell_file_refusal(str(path), 4 * 2**20)
        assert not res.successful and refusal in res.reason and dt < 1.0, res.reason
    after = rss_mb(node.proc.proc.pid)
    print(f"RSS {before:.0f} -> {after:.0f} MB")
    assert after - before < 50.0
    assert node.call(request_for(yumi(), budget=0.5)).success  # the old model keeps serving


def test_path_max_acceleration_length_refused_when_set(start_node):
    """main: ``path_max_acceleration:=[1, 1, 1]`` on the 7-joint yumi_right was accepted, and
    every later path goal without its own limit failed (status 11)."""
    node = start_node("--params-file", YUMI)
    res = node.set_parameters([Parameter("path_max_acceleration", value=[1.0, 1.0, 1.0])])[0]
    assert not res.successful and "path_max_acceleration has 3 values" in res.reason, res.reason
    for ok in ([2.0], [1.0] * 7, []):
        value = Parameter("path_max_acceleration", Parameter.Type.DOUBLE_ARRAY, ok)
        assert node.set_parameters([value])[0].successful, ok


def test_goal_max_acceleration_within_the_parameter_range():
    """main: a goal's max_acceleration 1e-7 (the parameter refuses it) gave a 7,190 s
    trajectory, and 1e12 was accepted likewise."""
    model = SimpleNamespace(nq=7, joint_names=[f"j{i}" for i in range(7)])
    lo, hi = conversions.ACCELERATION_RANGE
    assert (lo, hi) == (1e-6, 1e6) == ACCELERATION_RANGE  # the parameter's, the path file's
    for bad in (1e-7, 1e12, 0.0, -1.0):
        with pytest.raises(InvalidTask, match=r"max_acceleration\[0\].*within \[1e-06, 1e\+06\]"):
            max_acceleration([bad], "max_acceleration", (lo, hi), model)
    for ok in ([lo], [hi], [2.0] * 7):
        acc = max_acceleration(ok, "max_acceleration", (lo, hi), model)
        assert np.allclose(acc, ok)
    with pytest.raises(InvalidTask, match="path_max_acceleration has 3 values"):
        check_path_max_acceleration(model, {"path_max_acceleration": [1.0] * 3})


# ---------------------------------------------------------------------------- path budgets
def test_path_budget_refused_at_once_and_a_prefix_says_so(start_node):
    """main: a budget below 2 ms per waypoint took 4.9-8.7 s to refuse (every waypoint was
    converted first), and 5000 waypoints with 10 s returned 10 of them with no word on what a
    complete path needs. The refusal now comes before any conversion; a result that is a prefix
    says "INCOMPLETE: k of n" and the budget a complete path needs, a complete one says neither.
    Whether 2000 waypoints in 4.1 s (just above the least budget) come back whole depends on the
    machine's speed (the IK follower takes ~0.7 ms a waypoint here, idle); the prefix itself is
    forced in ``test_a_prefix_result_is_a_prefix_and_its_note_says_so``."""
    from test_node import shipped_model
    from test_path_action import Client, line_goal
    from test_path_bounds import R, timed_goal

    node = start_node("--params-file", YUMI)
    client = Client(node)
    model = shipped_model("yumi_right")
    r, _ = timed_goal(client, line_goal(model, 20, budget=2.0)[0])  # warm-up
    assert r.status in (R.STATUS_SUCCESS, R.STATUS_TIME_BUDGET_REACHED), r.message
    goal = line_goal(model, 5000, budget=1.0)[0]
    r, seconds = timed_goal(client, goal)
    node_s = float(r.message.split("refused ")[1].split(" s after acceptance")[0])
    print(
        f"5000 waypoints, budget 1 s: refused {node_s:.4f} s after acceptance, "
        f"{seconds:.3f} s from send to result (the rest: rclpy's (de)serialisation and DDS)"
    )
    assert r.status == R.STATUS_INVALID_INPUT and "too short for 5000 waypoints" in r.message
    # the node's own account is the check; send to result adds rclpy's (de)serialisation of the
    # 5000 poses, 2.06 s once with five developers' work beside the suite (before: 4.9-8.7 s)
    assert node_s < 0.1 and seconds < 3.0, (node_s, seconds)
    r, seconds = timed_goal(client, line_goal(model, 2000, budget=4.1)[0])
    k = len(r.waypoint_points)
    print(f"2000 waypoints, budget 4.1 s: {k} waypoints after {seconds:.2f} s: {r.message[:300]}")
    assert r.status in (R.STATUS_SUCCESS, R.STATUS_TIME_BUDGET_REACHED), r.message
    assert 1 <= k <= 2000 and r.complete == (k == 2000), (k, r.complete)
    said = f"INCOMPLETE: {k} of 2000 waypoints" in r.message
    assert said == (not r.complete), r.message
    assert ("a complete path of 2000 waypoints needs about 17 s" in r.message) == said, r.message
    assert seconds < 2 * 4.1 + 1.5, seconds  # test_path_bounds' LOAD_FACTOR and OVERSHOOT_S


def test_a_prefix_result_is_a_prefix_and_its_note_says_so():
    """A budget the IK follower cannot cover (5000 waypoints in 0.05 s, 10 us a waypoint; in the
    library, below the node's least budget) ends with a prefix: TIME_BUDGET_REACHED, not
    complete, k < n waypoints, each within the path's joint step of the one before; the node's
    note of such a result names k of n and the budget a complete path needs."""
    from test_node import shipped_model
    from test_path_action import Q_START, WRENCH

    from loadopt_ros.path.report import PathStatus, largest_step
    from loadopt_ros.path.solver import solve_path
    from loadopt_ros.path.spec import PathTask, line_waypoints
    from loadopt_ros.ros.path_action import _prefix_note

    model = shipped_model("yumi_right")
    wps = line_waypoints((0.40, -0.10, 0.20), (0.40, -0.30, 0.20), 5000, [1, 0, 0, 0])
    pt = PathTask(waypoints=wps, wrench=WRENCH, q_start=Q_START)
    pt.template.time_budget = 0.05
    res = solve_path(model, pt)
    k = 0 if res.q is None else len(res.q)
    assert res.status == PathStatus.TIME_BUDGET_REACHED and not res.complete, res.message
    assert 1 <= k < 5000, k
    step = largest_step(res.q, model.continuous)
    assert step is None or step.size <= pt.max_joint_step[step.joint] + 1e-9, step
    note = _prefix_note(res, 5000, 10.0)
    assert f"INCOMPLETE: {k} of 5000 waypoints within time_budget 10 s" in note, note
    assert "a complete path of 5000 waypoints needs about 42.5 s" in note, note


# ---------------------------------------------------------------------------- budget under load
LOAD_TOLERANCE_S = 0.15  # s past the budget in the node's own account (round 4, item 3)


def test_budget_held_under_mixed_load_with_joint_states(ros, start_node):
    """The load of ``scripts/reliability_check.py mixed`` in short: 4 clients x 12 mixed
    requests (from initial, from joint_states, collision off, 3 alternatives), budget 0.5 s,
    joint_states at 100 Hz, 1 worker. Every solved answer's account (queue_wait + solve_time) is
    within the budget + ``LOAD_TOLERANCE_S``; the machine's slowdown over the run is printed
    beside it (``CpuProbe``, its own process). main: 87 of 200 answers over 0.6 s at the full
    4 x 50, the node's account up to 0.75 s."""
    import sys

    from conftest import REPO

    sys.path.insert(0, str(REPO / "scripts"))
    import reliability_check as rc

    node = start_node("--params-file", YUMI)
    model = yumi()
    js = rc.JointStates(ros, model, node.ns)
    time.sleep(1.0)
    probe = rc.CpuProbe()
    lat, resps, lost = rc.run_mixed(ros, node.srv_name, model, 4, 12, 0.5)
    slow = probe.close()
    js.close()
    solved = [r for r in resps if r.status != 13]
    account = np.array([r.queue_wait + r.solve_time for r in solved])
    print(
        f"{len(resps)} answered, {lost} lost, {len(resps) - len(solved)} BUSY; account max "
        f"{account.max():.3f} s; client max {lat.max():.3f} s; slowdown p50 "
        f"{np.percentile(slow, 50):.2f}x max {slow.max():.2f}x; joint_states {js.count}"
    )
    assert lost == 0 and len(resps) == 48 and js.count > 100
    assert all(r.success for r in solved), [r.message for r in solved if not r.success][:2]
    assert account.max() <= 0.5 + LOAD_TOLERANCE_S, sorted(account)[-5:]


def test_cli_user_files_sized_before_reading_and_nesting_bounded(tmp_path):
    """main: ``loadopt path`` on a 3000-deep JSON path file exited 3 (RecursionError); a 1 GB
    sparse task, path or study file was read whole before the YAML error; /proc files were read;
    ``replay --tol nan`` exited 1 (every solve a mismatch) and ``--tol -1`` 0."""
    deep = tmp_path / "deep.json"
    deep.write_text('{"a": ' + "[" * 3000 + "1" + "]" * 3000 + "}")
    sparse = tmp_path / "sparse.yaml"
    with open(sparse, "wb") as f:
        f.truncate(2**30)
    cases = [
        (["path", str(deep)], f"nested more than {yamltext.MAX_DEPTH} deep"),
        (["solve", str(sparse)], f"{2**30} bytes: at most {yamltext.MAX_FILE_BYTES}"),
        (["path", str(sparse)], f"{2**30} bytes: at most {yamltext.MAX_FILE_BYTES}"),
        (["study", str(sparse), "--output", str(tmp_path / "o.parquet"), "--dry-run"], "bytes"),
        (["path", "/proc/self/environ"], "an empty file (0 bytes)"),  # main: read it
        (["replay", "test/data/yumi.mcap", "--tol", "nan"], "finite"),  # main: exit 1
        (["replay", "test/data/yumi.mcap", "--tol", "-1"], "finite"),  # main: exit 0
    ]
    for args, text in cases:
        rc, _out, err = run_cli(*args, timeout=60)
        assert rc == 2 and text in err, (args, rc, err)


def test_path_file_max_acceleration_within_the_range(tmp_path):
    """main: ``loadopt path FILE --max-acceleration 1e-9`` printed a 72,700 s trajectory and
    exit 0; 1e12 likewise."""
    from conftest import REPO

    path = str(REPO / "examples" / "yumi_path_press_edge.yaml")
    for bad in ("1e-9", "1e12"):
        rc, _out, err = run_cli("path", path, "--max-acceleration", bad, "--quiet", timeout=120)
        assert rc == 2 and "must be within [1e-06, 1e+06]" in err, (bad, rc, err)
