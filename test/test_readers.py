"""One reader per format: the package's source holds one URDF / SRDF XML reader (``robot_xml``),
one set of rotation helpers (``rotations``), one bounded file read (``boundedfile``) and one
parameter-file reader (``paramfile``); forward kinematics is pinocchio's (``urdf_tree``). The scan
below reads the source (ast: every import, wherever it stands) and fails when a module outside
the readers imports an XML parser or defines a rotation conversion of its own, or when any
module composes a kinematic chain by hand; the readers' callers keep their refusal texts. The
math is checked in test_rotations.py (against scipy) and test_urdf_tree.py (against a chain of
URDF origins composed there).
"""

import ast
import os
import re
from pathlib import Path

import pytest

from loadopt_ros import boundedfile, paramfile, robots, yamltext
from loadopt_ros.collision import read_srdf
from loadopt_ros.exceptions import InvalidTask, ModelError

PACKAGE = Path(__file__).resolve().parents[1] / "loadopt_ros"

# Modules that may import an XML parser, and why (paths relative to the package folder).
XML_READERS = {
    "robot_xml.py": "the URDF and SRDF element trees",
    "urdf_bounds.py": "the streaming size count (expat) every URDF passes before it is parsed",
    "collision/ros_packages.py": "package.xml (a ROS package's name), not a robot format",
}
XML_MODULES = ("xml.etree", "xml.dom", "xml.sax", "xml.parsers", "lxml", "defusedxml")
XML_WRITERS = ("xml.sax.saxutils",)  # escaping for the SRDF writer: no parsing
ROTATION_NAME = re.compile(r"quat|xyzw|wxyz|rpy|euler|axis_angle|rodrigues|rotvec", re.I)
ROTATION_CALLS = {
    "Quaternion",
    "toRotationMatrix",
    "rpyToMatrix",
    "matrixToRpy",
    "from_quat",
    "from_euler",
    "from_matrix",
    "from_rotvec",
    "as_quat",
    "as_euler",
    "as_matrix",
    "as_rotvec",
}
ROTATION_MODULE = "rotations.py"
ALLOWED_ROTATION_NAMES = {
    ("rules.py", "quaternion_norm"): "the unit-norm input rule, not a conversion",
}


def _modules(root: Path):
    for path in sorted(root.rglob("*.py")):
        yield path.relative_to(root).as_posix(), ast.parse(path.read_text(), str(path))


def _imported(tree: ast.AST):
    """Every module name an import statement or an import_module("...") call names."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            yield node.module
            yield from (f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Call) and node.args:
            arg = node.args[0]
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                name = getattr(node.func, "attr", getattr(node.func, "id", ""))
                if name in ("import_module", "__import__"):
                    yield arg.value


def xml_violations(root: Path = PACKAGE):
    """[(module, XML module it imports)] outside ``XML_READERS``."""
    out = []
    for rel, tree in _modules(root):
        if rel in XML_READERS:
            continue
        for name in _imported(tree):
            if name.startswith(XML_WRITERS):
                continue
            if any(name == m or name.startswith(m + ".") for m in XML_MODULES):
                out.append((rel, name))
    return sorted(set(out))


def _calls(fn: ast.AST):
    for node in ast.walk(fn):
        if isinstance(node, ast.Call):
            yield getattr(node.func, "attr", getattr(node.func, "id", ""))


def _matrix_literal(fn: ast.AST) -> bool:
    """A 3 x 3 nested list literal with computed entries (a rotation written out)."""
    for node in ast.walk(fn):
        if isinstance(node, (ast.List, ast.Tuple)) and len(node.elts) == 3:
            rows = node.elts
            if all(isinstance(r, (ast.List, ast.Tuple)) and len(r.elts) == 3 for r in rows):
                cells = [c for r in rows for c in r.elts]
                if any(isinstance(c, ast.BinOp) for c in cells):
                    return True
    return False


def _statements(fn: ast.FunctionDef) -> int:
    body = fn.body
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        body = body[1:]
    return len(body)


def _returns_a_conversion(fn: ast.FunctionDef) -> bool:
    """A ``return`` whose value calls a library rotation conversion."""
    returns = [n.value for n in ast.walk(fn) if isinstance(n, ast.Return) and n.value]
    return any(set(_calls(r)) & ROTATION_CALLS for r in returns)


def rotation_violations(root: Path = PACKAGE):
    """[(module, function, why)] of rotation conversions defined outside ``rotations``: a
    function named for one (quat, rpy, euler, ...) that does not delegate to ``rotations``, a
    wrapper (at most 2 statements, returning a pinocchio / scipy conversion), or a rotation
    matrix written out."""
    out = []
    for rel, tree in _modules(root):
        if rel == ROTATION_MODULE:
            continue
        ours = {
            a.asname or a.name
            for node in ast.walk(tree)
            if isinstance(node, ast.ImportFrom) and (node.module or "").endswith("rotations")
            for a in node.names
        }
        for fn in ast.walk(tree):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            calls = set(_calls(fn))
            if (rel, fn.name) in ALLOWED_ROTATION_NAMES:
                continue
            if ROTATION_NAME.search(fn.name) and not calls & ours:
                out.append((rel, fn.name, "named for a rotation conversion"))
            elif _statements(fn) <= 2 and _returns_a_conversion(fn):
                out.append((rel, fn.name, "a wrapper of a library rotation conversion"))
            elif _matrix_literal(fn):
                out.append((rel, fn.name, "a rotation matrix written out"))
    return sorted(set(out))


def test_only_the_reader_modules_import_an_xml_parser():
    assert xml_violations() == []


def _chained(node: ast.AST) -> bool:
    """``X[a] = X[b] @ ...``: a pose composed from another entry of the same table."""
    if not (isinstance(node, ast.Assign) and len(node.targets) == 1):
        return False
    target, value = node.targets[0], node.value
    while isinstance(value, ast.BinOp) and isinstance(value.op, ast.MatMult):
        value = value.left
    return (
        isinstance(target, ast.Subscript)
        and isinstance(value, ast.Subscript)
        and isinstance(target.value, ast.Name)
        and isinstance(value.value, ast.Name)
        and target.value.id == value.value.id
        and node.value is not value
    )


def fk_violations(root: Path = PACKAGE):
    """[(module, function)] that compose a kinematic chain by hand: in a loop, a table's entry
    set to another entry of the same table times a transform (pinocchio's FK is the only one)."""
    out = []
    for rel, tree in _modules(root):
        for fn in ast.walk(tree):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            loops = [n for n in ast.walk(fn) if isinstance(n, (ast.For, ast.While))]
            if any(_chained(n) for loop in loops for n in ast.walk(loop)):
                out.append((rel, fn.name))
    return sorted(set(out))


def test_only_the_rotation_module_defines_rotation_conversions():
    assert rotation_violations() == []


def test_forward_kinematics_only_through_pinocchio():
    assert fk_violations() == []


def test_the_scan_catches_a_sixth_reader(tmp_path):
    """A planted XML reader, planted quaternion helpers and a planted FK chain are found (the
    scan can fail)."""
    pkg = tmp_path / "pkg"
    (pkg / "collision").mkdir(parents=True)
    (pkg / "collision" / "sneaky.py").write_text(
        "def links(xml):\n"
        "    from xml.etree import ElementTree\n"
        "    return [e.get('name') for e in ElementTree.fromstring(xml).iter('link')]\n"
    )
    (pkg / "late.py").write_text(
        "import importlib\nET = importlib.import_module('xml.etree.ElementTree')\n"
    )
    (pkg / "helpers.py").write_text(
        "import numpy as np\nimport pinocchio as pin\n"
        "def to_xyzw(R):\n    return pin.Quaternion(R).coeffs()\n"
        "def _m(q):\n    return pin.Quaternion(q[3], q[0], q[1], q[2]).toRotationMatrix()\n"
        "def spin(c, s):\n    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1 + 0 * c]])\n"
        "def poses(joints):\n    out = {'root': np.eye(4)}\n"
        "    for parent, child, T in joints:\n        out[child] = out[parent] @ T @ np.eye(4)\n"
        "    return out\n"
    )
    assert xml_violations(pkg) == [
        ("collision/sneaky.py", "xml.etree"),
        ("collision/sneaky.py", "xml.etree.ElementTree"),
        ("late.py", "xml.etree.ElementTree"),
    ]
    assert [(m, f) for m, f, _ in rotation_violations(pkg)] == [
        ("helpers.py", "_m"),
        ("helpers.py", "spin"),
        ("helpers.py", "to_xyzw"),
    ]
    assert fk_violations(pkg) == [("helpers.py", "poses")]


# ------------------------------------------------------------------ one bounded read, its callers


@pytest.fixture()
def files(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    empty = tmp_path / "empty"
    empty.write_bytes(b"")
    big = tmp_path / "big"
    big.write_bytes(b"x" * 101)
    return {"fifo": str(fifo), "empty": str(empty), "big": str(big), "dir": str(tmp_path)}


def test_bounded_read_refuses_special_empty_and_large_files_without_reading(files):
    kinds = {}
    for key in ("fifo", "empty", "big", "dir"):
        with pytest.raises(boundedfile.FileRefused) as err:
            boundedfile.read_bounded(files[key], 100)
        kinds[key] = (err.value.kind, err.value.strerror)
    assert kinds["fifo"][0] == kinds["dir"][0] == "special"  # a FIFO never blocks
    assert kinds["empty"] == ("empty", "an empty file (0 bytes)")
    assert kinds["big"] == ("too_large", "101 bytes: at most 100")
    assert boundedfile.read_bounded(files["big"], 101) == b"x" * 101
    with pytest.raises(FileNotFoundError):
        boundedfile.read_bounded(files["dir"] + "/missing", 100)


def test_every_caller_words_the_one_read_as_before(files):
    from loadopt_ros.collision.cellfile import _read_bounded
    from loadopt_ros.urdf_bounds import read_bounded

    with pytest.raises(ModelError, match="^the URDF is not a regular file$"):
        read_bounded(files["fifo"], 100, "the URDF")
    with pytest.raises(ModelError, match="^the URDF has 0 bytes: 1 to 100 allowed$"):
        read_bounded(files["empty"], 100, "the URDF")
    with pytest.raises(ModelError, match="^the URDF has 101 bytes: 1 to 100 allowed$"):
        read_bounded(files["big"], 100, "the URDF")
    with pytest.raises(ModelError, match="^cannot read the URDF: No such file or directory$"):
        read_bounded(files["dir"] + "/missing", 100, "the URDF")
    with pytest.raises(InvalidTask, match="^cell is empty$"):
        _read_bounded(files["empty"], 100, "cell")
    with pytest.raises(InvalidTask, match="^cell has 101 bytes: at most 100$"):
        _read_bounded(files["big"], 100, "cell")
    with pytest.raises(InvalidTask, match="^cell is not a regular file$"):
        _read_bounded(files["fifo"], 100, "cell")
    with pytest.raises(OSError, match="an empty file"):
        yamltext.read_text(files["empty"])
    with pytest.raises(OSError, match="not a regular file"):
        yamltext.read_text(files["fifo"])


# ------------------------------------------------------------------ one SRDF reader


def test_group_selection_and_disabled_pairs_read_an_srdf_the_same_way(files, tmp_path):
    """groups and collision both read through robot_xml.parse_srdf: the same texts for every
    SRDF, and one byte bound (4 MiB: the group reader alone allowed 16 MiB, but every SRDF it
    read then went through the disabled-pair reader's 4 MiB as well)."""
    from loadopt_ros import groups

    for srdf, match in [
        (files["fifo"], "does not exist"),  # not a file: never opened
        (files["empty"], "has 0 bytes: 1 to"),
        ("/nonexistent/robot.srdf", "does not exist"),
        ('<!DOCTYPE r [<!ENTITY a "x">]><robot/>', "ENTITY"),
        ("<srdf/>", "root element is <srdf>"),
        ("<robot>", "could not be parsed"),
    ]:
        with pytest.raises(ModelError, match=match) as a:
            groups.group_names(srdf)
        with pytest.raises(ModelError, match=match) as b:
            read_srdf(srdf)
        assert str(a.value) == str(b.value)
    latin = tmp_path / "latin.srdf"  # the group reader raised UnicodeDecodeError, no ModelError
    latin.write_bytes("<robot name='é'/>".encode("latin-1"))
    for read in (groups.group_names, read_srdf):
        with pytest.raises(ModelError, match="is not UTF-8 text"):
            read(str(latin))
    big = tmp_path / "big.srdf"
    big.write_text("<robot>" + " " * (4 * 2**20) + "</robot>")  # one bound for both: 4 MiB
    for read in (groups.group_names, read_srdf):
        with pytest.raises(ModelError, match=f"1 to {4 * 2**20} allowed"):
            read(str(big))


# ------------------------------------------------------------------ one parameter-file reader


def test_parameter_files_are_read_by_one_reader(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("/arm/loadopt_node:\n  ros__parameters:\n    a: {b: 1}\n    c: x\n")
    assert paramfile.parameters_from_file(path) == {"a.b": 1, "c": "x"}
    assert robots.parameters_from_file is paramfile.parameters_from_file
    assert paramfile.namespaced_keys(paramfile.load_document(path)) == ["/arm/loadopt_node"]
    alias = tmp_path / "alias.yaml"
    alias.write_text("x: &a {ros__parameters: {}}\nloadopt_node: *a\n")
    with pytest.raises(ModelError, match="alias"):
        paramfile.parameters_from_file(alias)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(ModelError, match="not a regular file"):  # open() used to block here
        paramfile.parameters_from_file(fifo)
    shipped = robots.load_parameters("yumi_right")
    assert shipped["tcp_frame"] and not any(isinstance(v, dict) for v in shipped.values())


def test_a_logged_model_record_reads_its_parameters_through_the_reader():
    from loadopt_ros.solve_log.encoding import dump_yaml

    params = {"tcp_frame": "tool0", "locked_joints": {"names": ["a"], "positions": [0.5]}}
    text = dump_yaml({"/arm/loadopt_node": {"ros__parameters": params}})
    assert paramfile.first_entry_parameters(text) == params
    assert paramfile.first_entry_parameters("") == {}
    with pytest.raises(yamltext.AliasRefused):  # a crafted log: no expansion
        paramfile.first_entry_parameters("n: {ros__parameters: {a: &x [1], b: *x}}")


def test_the_nodes_robot_model_file_is_one_refusal_over_the_bounded_read(files, tmp_path):
    from loadopt_ros.urdf_bounds import read_urdf_file

    text = "<robot name='r'><link name='a'/></robot>"
    good = tmp_path / "r.urdf"
    good.write_text(text)
    assert read_urdf_file(str(good), 100) == text
    nul, notxml = str(good) + "\0", tmp_path / "x.urdf"
    notxml.write_text("robot")
    for path in (files["fifo"], files["empty"], files["big"], files["dir"], nul, str(notxml)):
        with pytest.raises(ModelError) as err:
            read_urdf_file(path, 100)
        assert "is neither a shipped robot model nor a readable regular URDF file of at most " in (
            str(err.value)
        )
