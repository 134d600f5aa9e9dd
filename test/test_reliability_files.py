"""Files and bounds (docs/reliability.md): N1, N5, N6, N8, N9, N11 (pair and request bounds), N12,
N13, N14, reproduced as a hostile DDS peer (parameters through the standard parameter services)
or a user of the CLI would, and shown fixed. Each failed on the main branch before this change.

Subprocesses that could expand a bomb run under an address-space limit (``_LIMITED``), so that a
regression fails the test instead of exhausting the machine."""

import os
import resource
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rclpy.parameter import Parameter

from conftest import REPO
from loadopt_interfaces.srv import ComputeBestConfiguration as Srv
from loadopt_ros.ros.requests import request_from_task, request_message
from test_reliability import YUMI, chain_urdf, request_for, rss_mb, yumi

S = Srv.Response
AS_LIMIT = 2 * 2**30  # bytes of address space for a CLI subprocess


def _limited():
    resource.setrlimit(resource.RLIMIT_AS, (AS_LIMIT, AS_LIMIT))


def run_cli(*args, timeout=120):
    """``loadopt ARGS`` in a subprocess under the address-space limit: (returncode, out, err)."""
    out = subprocess.run(
        [sys.executable, "-m", "loadopt_ros.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=_limited,
        cwd=str(REPO),
    )
    return out.returncode, out.stdout, out.stderr


def alias_bomb(levels=9, key="obstacles") -> str:
    """A few hundred bytes of YAML whose aliases expand to 9^levels strings."""
    lines = ['a0: &a0 ["xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx"' + ", x" * 8 + "]"]
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    lines.append(f"{key}: *a{levels - 1}")
    return "\n".join(lines) + "\n"


def same_text(reasons, paths):
    """The refusal texts with each one's own path replaced by PATH."""
    return {
        r.replace(repr(str(p)), "PATH").replace(str(p), "PATH") for r, p in zip(reasons, paths)
    }


# ---------------------------------------------------------------------------- N1 cell file
def test_N1_cell_file_refusal_echoes_nothing_and_is_one_text(start_node, tmp_path):
    node = start_node("--params-file", YUMI)
    secret = tmp_path / "secret.yaml"
    secret.write_text("root:$6$hash_of_root:20228:0:99999:7:::\nother: value\n")
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(bytes(range(256)) * 4)
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text(alias_bomb())
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    paths = [secret, "/etc/passwd", "/etc/shadow", tmp_path / "missing.yaml", fifo, tmp_path]
    paths += [binary, bomb, "/dev/zero", "/proc/self/environ"]
    reasons = []
    for p in paths:
        t0 = time.monotonic()
        res = node.set_parameters([Parameter("cell_obstacles_file", value=str(p))])[0]
        assert not res.successful and time.monotonic() - t0 < 5.0, (p, res.reason)
        reasons.append(res.reason)
    print(f"N1: {len(paths)} files refused, e.g. {reasons[0]!r}")
    texts = same_text(reasons, paths)
    assert len(texts) == 1, texts  # one text: missing, special, binary, secret alike
    for leak in ("hash_of_root", "other", "root:x", "x:0:0", "xxxx"):
        assert all(leak not in r.replace(str(p), "") for r, p in zip(reasons, paths)), leak
    out = node.proc.output()
    assert "hash_of_root" not in out and "root:x:0:0" not in out and "xxxxxxxx" not in out
    assert max(len(r) for r in reasons) < 1000
    assert node.call(request_for(yumi())).success


# ---------------------------------------------------------------------------- N8 N5 meshes
def mesh_urdf(filename: str) -> str:
    """A 2-joint chain whose second link's collision is the mesh ``filename``."""
    xml = chain_urdf(2)
    box = '<collision><geometry><box size="0.05 0.05 0.05"/></geometry></collision>'
    mesh = f'<collision><geometry><mesh filename="{filename}"/></geometry></collision>'
    first, second, rest = xml.split("</inertial></link>")
    return (
        first + "</inertial>" + box + "</link>" + second + "</inertial>" + mesh + "</link>" + rest
    )


def write_stl(path: Path, triangles: int, sparse: bool = False) -> None:
    """A binary STL with ``triangles`` facets (a tetrahedron's, repeated); ``sparse``: only the
    header is written and the file is extended to its size (reads as zeros)."""
    header = b"loadopt test mesh".ljust(80, b" ") + struct.pack("<I", triangles)
    with open(path, "wb") as f:
        f.write(header)
        if sparse:
            f.truncate(84 + 50 * triangles)
            return
        v = [(0, 0, 0), (0.05, 0, 0), (0, 0.05, 0), (0, 0, 0.05)]
        faces = [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)]
        for k in range(triangles):
            a, b, c = (v[i] for i in faces[k % 4])
            f.write(struct.pack("<12fH", 0, 0, 0, *a, *b, *c, 0))


@pytest.fixture(scope="module")
def mesh_node(start_node, tmp_path_factory):
    root = tmp_path_factory.mktemp("meshes")
    write_stl(root / "ok.stl", 4)
    params = root / "params.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n"
        f"    robot_description: '{mesh_urdf(str(root / 'ok.stl'))}'\n"
        "    tcp_frame: l2\n"
        f"    mesh_roots: ['{root}']\n"
    )
    node = start_node("--params-file", str(params))
    node.root = root
    return node


def test_N8_meshes_only_below_allowed_folders_one_text_no_install_paths(mesh_node, tmp_path):
    node, root = mesh_node, mesh_node.root
    fifo = root / "fifo.stl"
    os.mkfifo(fifo)
    (root / "link.stl").symlink_to("/etc/passwd")
    outside = tmp_path / "outside.stl"
    write_stl(outside, 4)  # a real mesh, outside every allowed folder
    names = [
        "/etc/shadow",
        "/proc/self/environ",
        "package://loadopt_ros/" + "../" * 12 + "etc/passwd",
        "package://example-robot-data/" + "../" * 12 + "etc/passwd",
        f"{root}/../{root.name}/../../../../etc/passwd",
        str(root / "link.stl"),
        str(fifo),
        str(root / "missing.stl"),
        str(outside),
        f"file://{outside}",
        "meshes/relative.stl",
    ]
    reasons = []
    for name in names:
        res = node.set_parameters([Parameter("robot_description", value=mesh_urdf(name))])[0]
        assert not res.successful, name
        reasons.append(res.reason)
    print(f"N8: {len(names)} mesh paths refused, e.g. {reasons[0]!r}")
    texts = {r.replace(repr(n), "NAME") for r, n in zip(reasons, names)}
    assert len(texts) == 1, texts  # existing, missing, special, escaping: one text
    for r in reasons:
        assert "site-packages" not in r and str(REPO) not in r and ".venv" not in r
        assert "root:" not in r
    # allowed: below mesh_roots, as a path and as a file:// URL
    for name in (str(root / "ok.stl"), f"file://{root / 'ok.stl'}"):
        res = node.set_parameters([Parameter("robot_description", value=mesh_urdf(name))])[0]
        assert res.successful, res.reason
    assert node.call(tcp_request()).status != S.STATUS_MODEL_ERROR


def tcp_request():
    from loadopt_ros.model import RobotModel

    model = RobotModel.from_urdf(chain_urdf(2), tcp_frame="l2")
    q0 = np.array([0.3, -0.4])
    pos, quat = model.tcp_pose(q0)
    mask = [True, False, True, False, False, False]
    return request_message(
        pos, quat, (1.0, 0, 0, 0, 0, 0), initial=(model.joint_names, q0), fixed_axes=mask
    )


def test_N5_large_meshes_refused_before_loading_and_bounds_read_only(mesh_node):
    node, root = mesh_node, mesh_node.root
    write_stl(root / "huge.stl", 4_000_000, sparse=True)  # 200 MB of zeros
    write_stl(root / "many.stl", 1_200_000, sparse=True)  # 60 MB: over the triangle bound too
    rss0 = rss_mb(node.proc.proc.pid)
    for name in ("huge.stl", "many.stl"):
        t0 = time.monotonic()
        res = node.set_parameters(
            [Parameter("robot_description", value=mesh_urdf(str(root / name)))]
        )
        took = time.monotonic() - t0
        assert not res[0].successful and "max_mesh_bytes" in res[0].reason, res[0].reason
        print(f"N5: {name} refused in {took:.2f} s")
        assert took < 5.0
    grown = rss_mb(node.proc.proc.pid) - rss0
    print(f"N5: RSS grew {grown:.1f} MB")
    assert grown < 50
    for name, value in (("max_mesh_bytes", 2**30), ("max_mesh_triangles", 10**8)):
        res = node.set_parameters([Parameter(name, value=value)])[0]
        assert not res.successful  # read-only: a peer cannot raise them
    res = node.set_parameters([Parameter("mesh_roots", value=["/"])])[0]
    assert not res.successful


def test_N5_mesh_bounds_in_the_library(tmp_path):
    """The triangle count of a binary STL is read from its header (checked against the size) and
    an ASCII STL's facets are counted, both before loading; totals are per model."""
    from loadopt_ros.collision.meshfiles import MeshLimits, MeshReader, stl_triangles
    from loadopt_ros.exceptions import ModelError

    write_stl(tmp_path / "a.stl", 10)
    data = (tmp_path / "a.stl").read_bytes()
    assert stl_triangles(data[:84], len(data), lambda: data) == 10
    ascii_stl = b"solid t\n" + b"facet normal 0 0 1\nouter loop\nendloop\nendfacet\n" * 3
    assert stl_triangles(ascii_stl[:84], len(ascii_stl), lambda: ascii_stl) == 3
    reader = MeshReader(MeshLimits(max_bytes=10**6, max_triangles=15))
    path = str(tmp_path / "a.stl")
    assert reader.check("a.stl", "l", [(path, [str(tmp_path)])]) == os.path.realpath(path)
    write_stl(tmp_path / "b.stl", 10)
    with pytest.raises(ModelError, match="max_mesh_triangles 15"):  # 10 + 10 > 15 in all
        reader.check("b.stl", "l", [(str(tmp_path / "b.stl"), [str(tmp_path)])])


# ---------------------------------------------------------------------------- N11 bounds
def box_chain(n=64, boxes=300) -> str:
    """A chain of ``n`` revolute joints carrying ``boxes`` small collision boxes in all."""
    per = [boxes // n + (1 if i < boxes % n else 0) for i in range(n)]
    links, joints = ['<link name="l0"/>'], []
    for i in range(1, n + 1):
        cols = "".join(
            f'<collision><origin xyz="{0.02 * k} 0 0.05"/><geometry><box size="0.02 0.02 0.02"/>'
            "</geometry></collision>"
            for k in range(per[i - 1])
        )
        links.append(
            f'<link name="l{i}"><inertial><mass value="1"/><origin xyz="0 0 0.05"/>'
            f'<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
            f"{cols}</link>"
        )
        axis = "0 1 0" if i % 2 else "1 0 0"
        joints.append(
            f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
            f'<origin xyz="0 0 0.1"/><axis xyz="{axis}"/>'
            '<limit lower="-2" upper="2" effort="100" velocity="1"/></joint>'
        )
    return '<robot name="boxes">' + "".join(links + joints) + "</robot>"


def test_N11_collision_pairs_bounded_and_request_bound_follows_max_joints(start_node, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n"
        f"    robot_description: '{chain_urdf(300)}'\n"
        "    tcp_frame: l300\n    max_joints: 300\n"
    )
    node = start_node("--params-file", str(params))
    t0 = time.monotonic()
    res = node.set_parameters(
        [Parameter("robot_description", value=box_chain()), Parameter("tcp_frame", value="l64")],
        atomically=True,
    )[0]
    took = time.monotonic() - t0
    print(f"N11: 64 joints, 300 boxes refused in {took:.2f} s: {res.reason[:160]}")
    assert not res.successful and "max_collision_pairs 20000" in res.reason and took < 10
    res = node.set_parameters([Parameter("max_collision_pairs", value=10**6)])[0]
    assert not res.successful  # read-only
    # 300 joints served (max_joints 300): a request naming all of them is not refused by length
    from loadopt_ros.model import RobotModel

    model = RobotModel.from_urdf(chain_urdf(300), tcp_frame="l300")
    q0 = np.full(300, 0.01)
    pos, quat = model.tcp_pose(q0)
    req = request_message(
        pos,
        quat,
        (1.0, 0, 0, 0, 0, 0),
        initial=(model.joint_names, q0),
        fixed_axes=[True, False, True, False, False, False],
    )
    req.time_budget = 0.5
    r = node.call(req)
    assert r.status != S.STATUS_INVALID_INPUT, r.message
    assert "at most 256" not in r.message


def test_N11_refinement_gives_slsqp_a_bounded_number_of_rows():
    """Where the time went with 43,000 pairs: one SLSQP iteration over every pair's row (0.8 s,
    not interruptible). The refinement now passes at most MAX_ROWS rows per constraint, the
    smallest at its start."""
    import importlib

    rows_module = importlib.import_module("loadopt_ros.search.slsqp_rows")

    class Many:
        def value(self, point):
            return np.arange(5000.0)[::-1]

    for keep in (None, np.arange(5000)):  # every row, or the rows a re-solve grew to
        rows = rows_module.capped(Many(), None, keep)
        assert len(rows) == rows_module.MAX_ROWS and rows.max() == 4999 and rows.min() == 4000
    few = np.arange(10)
    assert rows_module.capped(Many(), None, few) is few  # within the bound: as asked


# ---------------------------------------------------------------------------- N6 N9 N14 studies
STUDY_HEAD = """name: big
task:
  robot: {model: yumi_right, tcp_frame: yumi_tcp_r, base_frame: yumi_body}
  pose: {position: [0.3, -0.3, 0.3], orientation: [1, 0, 0, 0]}
  wrench: [0, 0, -20, 0, 0, 0]
"""


def test_N6_study_task_count_bounded_before_expanding(tmp_path):
    study = tmp_path / "big.yaml"
    study.write_text(
        STUDY_HEAD
        + "sweep:\n  positions: {plane: {origin: [0, 0, 0], u: [1, 0, 0], v: [0, 1, 0], "
        "nu: 10000, nv: 10000}}\n"
    )
    assert len(study.read_bytes()) < 400
    t0 = time.monotonic()
    code, out, err = run_cli(
        "study", str(study), "--output", str(tmp_path / "o.parquet"), "--dry-run"
    )
    print(f"N6: exit {code} in {time.monotonic() - t0:.1f} s: {err.strip()[:200]}")
    assert code == 2 and "100000000 elements: at most 1000000" in err, (code, err[-500:])
    study.write_text(
        STUDY_HEAD
        + "sweep:\n  positions: {box: {min: [0, 0, 0], max: [1, 1, 1], n: [100, 100, 10]}}\n"
        "  objectives: [rms, max, force, rms, max, force, rms, max, force, rms]\n"
        "  wrenches: {directions: [[0, 0, -1]], magnitudes: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]}\n"
    )
    code, out, err = run_cli(
        "study", str(study), "--output", str(tmp_path / "o.parquet"), "--dry-run"
    )
    assert code == 2 and "10000000 tasks: at most 1000000" in err, (code, err[-500:])


def test_N9_yaml_alias_bombs_refused_in_every_file(start_node, tmp_path):
    study = tmp_path / "bomb_study.yaml"
    study.write_text(alias_bomb(key="name") + "task: {}\n")
    code, out, err = run_cli(
        "study", str(study), "--output", str(tmp_path / "o.parquet"), "--dry-run"
    )
    assert code == 2 and "alias" in err and len(err) < 1000, (code, len(err), err[-300:])
    task = tmp_path / "bomb_task.yaml"
    task.write_text(alias_bomb(key="objective"))
    code, out, err = run_cli("solve", str(task))
    assert code == 2 and "alias" in err and len(err + out) < 1000, (code, err[-300:])
    cell = tmp_path / "bomb_cell.yaml"
    cell.write_text(alias_bomb())
    print(f"N9: cell file of {len(cell.read_bytes())} bytes")
    code, out, err = run_cli("cell", str(cell))
    assert code == 2 and "alias" in err and len(err) < 1000, (code, err[-300:])
    node = start_node("--params-file", YUMI)
    rss0 = rss_mb(node.proc.proc.pid)
    res = node.set_parameters([Parameter("cell_obstacles_file", value=str(cell))])[0]
    assert not res.successful and len(res.reason) < 1000, len(res.reason)
    assert rss_mb(node.proc.proc.pid) - rss0 < 50
    assert len(node.proc.output()) < 20000


def test_N14_dry_run_checks_every_task(tmp_path):
    study = tmp_path / "free.yaml"
    study.write_text(
        STUDY_HEAD + "sweep:\n  fixed_axes: [[1, 1, 1, 1, 1, 1], [0, 0, 0, 0, 0, 0]]\n"
    )
    code, out, err = run_cli(
        "study", str(study), "--output", str(tmp_path / "o.parquet"), "--dry-run"
    )
    assert code == 2 and "1 of 2 tasks are invalid" in err and "fixed_axes" in err, (code, err)
    study.write_text(
        STUDY_HEAD + "sweep:\n  fixed_axes: [[1, 1, 1, 1, 1, 1], [1, 1, 1, 0, 0, 0]]\n"
    )
    code, out, err = run_cli(
        "study", str(study), "--output", str(tmp_path / "o.parquet"), "--dry-run"
    )
    assert code == 0 and "all 2 tasks are valid" in out, (code, out, err)


# ---------------------------------------------------------------------------- N12 N13
def test_N12_values_that_would_fail_every_request_are_refused(start_node):
    node = start_node("--params-file", YUMI)
    cases = [
        ("robot_description_semantic", "<robot name='yumi_right'/>", ["yumi_body", "SRDF"]),
        ("collision_margin", 1.0, ["collision_margin 1 m", "closer than"]),
        ("arm_angle_limits", [0.0, 0.001], ["at least 0.2 rad"]),
    ]
    for name, value, words in cases:
        res = node.set_parameters([Parameter(name, value=value)])[0]
        print(f"N12: {name} {str(value)[:40]}: {res.reason[:200]}")
        assert not res.successful and all(w in res.reason for w in words), res.reason
    from loadopt_ros.taskfile import load_task_file

    model, task = load_task_file(REPO / "examples" / "yumi_push.yaml")
    req = request_from_task(task, model.joint_names)
    req.arm_angle_limits = [-0.3, -0.1]
    r = node.call(req)
    assert r.status == S.STATUS_UNREACHABLE and "the arm angle blocks" in r.message, r.message
    assert node.call(request_for(yumi())).success  # nothing changed


def test_N13_long_srdf_link_name_gives_a_bounded_reason(start_node):
    node = start_node("--params-file", YUMI)
    name = "l" * 100_000
    srdf = f"<robot name='y'><disable_collisions link1='{name}' link2='yumi_body'/></robot>"
    res = node.set_parameters([Parameter("robot_description_semantic", value=srdf)])[0]
    print(f"N13: reason of {len(res.reason)} characters")
    assert not res.successful and len(res.reason) < 1000 and "not in the URDF" in res.reason
    assert max(len(line) for line in node.proc.output().splitlines()) < 5000
