"""Task files: the offline form of one request (YAML; JSON is YAML too).

Keys (exactly these; unknown keys are an error, so that a typo is not silently ignored)::

    robot:
      urdf: path/to/robot.urdf        # relative to the task file, or absolute; or `model: <shipped
      name>` urdf_xml: "<robot ...>"         # extra: the URDF inline (what task_to_dict writes by
      default) tcp_frame: tool0
      base_frame: base_link           # optional, default the URDF root
      locked_joints: {finger_joint1: 0.0}   # optional
      group: arm                      # optional: an SRDF planning group (default: the chain
                                      # base_frame -> tcp_frame moves, loadopt_ros/groups.py)
      held_joints: {head_1_joint: 0.0}  # optional: values of joints off the chain / group
                                      # (default 0 clipped into the limits), rad | m
      gravity: true                   # optional, default true
      payload: {mass: 0.0, com: [0, 0, 0]}  # optional
    pose: {position: [x, y, z], orientation: [qx, qy, qz, qw]}
    fixed_axes: [1, 1, 1, 1, 1, 1]    # x y z rx ry rz
    axis_tolerance: [0, 0, 0, 0, 0, 0]  # optional
    wrench: [Fx, Fy, Fz, Mx, My, Mz]
    joint_weights: [1, 1, 1, 1, 1, 1, 1]  # optional
    objective: rms                    # rms | max | force
    q_init: [...]                     # optional
    zeta1: 0.05                       # optional
    zeta2: 0.0                        # optional
    time_budget: 1.0                  # optional, seconds
    collision: true                   # optional: self-collision and obstacles (default on)
    collision_margin: 0.01            # optional, m
    arm_angle_limits: [-1.0, 0.5]     # optional, rad (constraints/arm_angle.py)
    obstacles:                        # optional, the cell (loadopt_ros.collision.Obstacle)
      - id: table
        shape: plane                  # box | sphere | cylinder | plane
        dimensions: [0, 0, 1, 0.0]    # box [x y z]; sphere [r]; cylinder [r, h]; plane [n, d]
        pose: {position: [0, 0, 0], orientation: [0, 0, 0, 1]}
        frame: ""                     # a frame of the model ("" = base frame)
        touch_links: []               # links allowed to touch it

``robot.srdf`` (a path, relative to the task file) or ``robot.srdf_xml`` (inline) gives the
disabled collision pairs; with ``robot.model`` the shipped ``robots/<name>.srdf`` is the default.
    max_alternatives: 0               # optional, 0..16: distinct other local optima to report

Exactly one of ``robot.urdf``, ``robot.urdf_xml``, ``robot.model`` is given. With ``model`` the
shipped model's frames, locked joints and default weights are the defaults; keys given in the file
override them. Export choice: ``task_to_dict`` writes the URDF inline as ``robot.urdf_xml`` (one
self-contained file, what a log export needs); ``dump_task_file(..., urdf_path=...)`` instead
writes the URDF next to the task file and refers to it with a relative ``robot.urdf``.

Every bad value raises ``InvalidTask`` or a ``ModelError`` subclass whose message names it.
"""

import os
from typing import Tuple

import numpy as np
import yaml

from . import options, yamltext
from .exceptions import InvalidTask, LoadoptError, ModelError
from .model import RobotModel
from .options import file_list, finite_number  # noqa: F401  (re-exported: path files)
from .task import LoadTask

# the keys besides the options (options.file_keys(TASK): objective, zeta1, zeta2, time_budget,
# collision, collision_margin, obstacles, arm_angle_limits, joint_weights, max_alternatives)
TOP_KEYS = (
    "robot",
    "pose",
    "fixed_axes",
    "axis_tolerance",
    "wrench",
    "q_init",
    *options.file_keys(options.TASK),
)
ROBOT_KEYS = (
    "urdf",
    "urdf_xml",
    "model",
    "tcp_frame",
    "base_frame",
    "locked_joints",
    "gravity",
    "payload",
    "srdf",
    "srdf_xml",
    "group",
    "held_joints",
)


def unknown_keys(d, allowed, where):
    """InvalidTask naming the first key of ``d`` that is not ``allowed`` (in ``where``)."""
    extra = [k for k in d if k not in allowed]
    if extra:
        raise InvalidTask(f"unknown key {extra[0]!r} in {where}; allowed keys are {list(allowed)}")


def mapping(v, where):
    """``v`` if it is a mapping, else InvalidTask naming ``where``."""
    if not isinstance(v, dict):
        raise InvalidTask(f"{where} must be a mapping, got {v!r}")
    return v


def _robot(d, base_dir):
    """(RobotModel, the shipped model's default weights or None) from the ``robot`` mapping."""
    r = mapping(d, "robot")
    unknown_keys(r, ROBOT_KEYS, "robot")
    sources = [k for k in ("urdf", "urdf_xml", "model") if k in r]
    if len(sources) != 1:
        raise InvalidTask(
            f"robot needs exactly one of urdf, urdf_xml, model; got {sources or 'none'}"
        )
    urdf, defaults = _urdf_source(r, base_dir)
    tcp = r.get("tcp_frame", defaults["tcp_frame"])
    if tcp is None:
        raise InvalidTask("robot.tcp_frame is missing")
    locked = r.get("locked_joints", defaults["locked_joints"])
    locked = {} if locked is None else mapping(locked, "robot.locked_joints")
    for name, v in locked.items():
        finite_number(v, f"robot.locked_joints.{name}")
    gravity = r.get("gravity", True)
    if not isinstance(gravity, bool):
        raise InvalidTask(f"robot.gravity is {gravity!r}: must be true or false")
    mass, com = _payload(r)
    model = RobotModel.from_urdf(
        urdf,
        tcp,
        base_frame=r.get("base_frame", defaults["base_frame"]),
        locked_joints=locked,
        gravity=gravity,
        payload_mass=mass,
        payload_com=com,
        srdf=_srdf(r, base_dir, defaults.get("srdf")),
        group=_group(r),
        held_values=_held(r),
    )
    return model, defaults.get("weights")


def _urdf_source(r, base_dir):
    """(URDF path or XML text, defaults) from the one source key of the ``robot`` mapping
    (``model``, ``urdf`` or ``urdf_xml``). The defaults hold ``tcp_frame``, ``base_frame`` and
    ``locked_joints``, for a shipped model also its ``weights`` and, if it has one, ``srdf``."""
    defaults = {"tcp_frame": None, "base_frame": None, "locked_joints": {}}
    if "model" in r:
        from . import robots  # lazily: the registry is optional for user URDFs

        name = r["model"]
        try:
            info = robots.model_info(name)
        except LoadoptError:
            raise
        except Exception:
            raise ModelError(
                f"robot.model {name!r} is not a shipped model; shipped models are "
                f"{robots.model_names()}"
            ) from None
        urdf = str(info.urdf_path)
        defaults = {
            "tcp_frame": info.tcp_frame,
            "base_frame": info.base_frame,
            "locked_joints": dict(info.locked_joints or {}),
            "weights": info.default_joint_weights,
        }
        shipped_srdf = info.urdf_path.with_suffix(".srdf")
        if shipped_srdf.is_file():
            defaults["srdf"] = str(shipped_srdf)
    elif "urdf" in r:
        if not isinstance(r["urdf"], str):
            raise InvalidTask(f"robot.urdf must be a file path, got {r['urdf']!r}")
        urdf = r["urdf"] if os.path.isabs(r["urdf"]) else os.path.join(base_dir, r["urdf"])
        if not os.path.isfile(urdf):
            raise ModelError(f"robot.urdf {r['urdf']!r} does not exist (looked for {urdf})")
    else:
        urdf = r["urdf_xml"]
        if not isinstance(urdf, str) or not urdf.lstrip().startswith("<"):
            raise InvalidTask("robot.urdf_xml must be the URDF XML text")
    return urdf, defaults


def _payload(r):
    """(mass in kg, centre of mass [x, y, z] in m in the TCP frame) from ``robot.payload``."""
    payload = mapping(r.get("payload", {}) or {}, "robot.payload")
    unknown_keys(payload, ("mass", "com"), "robot.payload")
    mass = finite_number(payload.get("mass", 0.0), "robot.payload.mass")
    com = payload.get("com", [0.0, 0.0, 0.0])
    if not isinstance(com, (list, tuple)) or len(com) != 3:
        raise InvalidTask(f"robot.payload.com must have 3 values, got {com!r}")
    com = [finite_number(c, f"robot.payload.com[{i}]") for i, c in enumerate(com)]
    return mass, com


def _group(r):
    """``robot.group``: an SRDF planning group name, or None (the chain base -> tcp)."""
    g = r.get("group")
    if g is not None and (not isinstance(g, str) or not g.strip()):
        raise InvalidTask(f"robot.group is {g!r}: must be an SRDF group name")
    return g or None


def _held(r):
    """``robot.held_joints``: {joint: value} for joints off the chain / group (rad | m)."""
    held = mapping(r.get("held_joints", {}) or {}, "robot.held_joints")
    return {n: finite_number(v, f"robot.held_joints.{n}") for n, v in held.items()}


def _srdf(r, base_dir, default):
    """The SRDF (path or XML) of the robot mapping: ``srdf`` (path) or ``srdf_xml``."""
    if "srdf" in r and "srdf_xml" in r:
        raise InvalidTask("robot has both srdf and srdf_xml: give one")
    if "srdf_xml" in r:
        x = r["srdf_xml"]
        if not isinstance(x, str) or not x.lstrip().startswith("<"):
            raise InvalidTask("robot.srdf_xml must be the SRDF XML text")
        return x
    if "srdf" not in r:
        return default
    if not isinstance(r["srdf"], str):
        raise InvalidTask(f"robot.srdf must be a file path, got {r['srdf']!r}")
    path = r["srdf"] if os.path.isabs(r["srdf"]) else os.path.join(base_dir, r["srdf"])
    if not os.path.isfile(path):
        raise ModelError(f"robot.srdf {r['srdf']!r} does not exist (looked for {path})")
    return path


def _vector_key(d, key, length=None, required=False):
    """The list at ``d[key]`` (``options.file_list``: finite numbers, 0/1/true/false for
    fixed_axes); None when missing, InvalidTask when ``required``."""
    if key not in d or d[key] is None:
        if required:
            raise InvalidTask(f"{key} is missing")
        return None
    return file_list(d[key], key, length, key == "fixed_axes")


def task_from_dict(d, base_dir=".") -> Tuple[RobotModel, LoadTask]:
    """(RobotModel, LoadTask) from a parsed task file; relative paths resolve against base_dir."""
    d = mapping(d, "the task file")
    unknown_keys(d, TOP_KEYS, "the task file")
    if "robot" not in d:
        raise InvalidTask("robot is missing")
    model, default_weights = _robot(d["robot"], base_dir)
    pose = mapping(d.get("pose"), "pose") if "pose" in d else None
    if pose is None:
        raise InvalidTask("pose is missing")
    unknown_keys(pose, ("position", "orientation"), "pose")
    position = _vector_key({"pose.position": pose.get("position")}, "pose.position", 3, True)
    orientation = _vector_key(
        {"pose.orientation": pose.get("orientation")}, "pose.orientation", 4, True
    )
    wrench = _vector_key(d, "wrench", 6, True)
    fixed = _vector_key(d, "fixed_axes", 6) or [1] * 6
    tol = _vector_key(d, "axis_tolerance", 6) or [0.0] * 6
    kw = options.read_file(d, options.TASK)
    if "joint_weights" not in kw and default_weights is not None:
        kw["joint_weights"] = list(default_weights)
    task = LoadTask(
        position=position,
        orientation=orientation,
        wrench=wrench,
        fixed_axes=fixed,
        axis_tolerance=tol,
        q_init=_vector_key(d, "q_init"),
        **kw,
    )
    task.validate(model.joint_names)
    return model, task


def load_task_file(path) -> Tuple[RobotModel, LoadTask]:
    """Read a YAML/JSON task file."""
    d, base_dir = read_yaml(path, "task file")
    return task_from_dict(d, base_dir)


def read_yaml(path, what: str):
    """(parsed YAML/JSON, its folder) of the file ``path``; InvalidTask naming ``what`` and the
    path when it cannot be read or parsed. Relative paths inside resolve against the folder."""
    path = os.fspath(path)
    try:
        d = yamltext.load(yamltext.read_text(path))
    except OSError as exc:
        raise InvalidTask(f"cannot read {what} {path!r}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise InvalidTask(
            f"{what} {path!r} is not valid YAML: {yamltext.describe_error(exc)}"
        ) from None
    return d, os.path.dirname(os.path.abspath(path))


def task_to_dict(model: RobotModel, task: LoadTask, urdf: str = None) -> dict:
    """The task-file dict of (model, task). The robot goes inline as ``urdf_xml`` unless ``urdf``
    (a path to write into ``robot.urdf``) is given."""
    robot = {"urdf": urdf} if urdf is not None else {"urdf_xml": model.urdf_xml}
    if model.srdf is not None:
        robot["srdf_xml"] = _srdf_text(model.srdf)
    robot.update(
        {
            "tcp_frame": model.tcp_frame,
            "base_frame": model.base_frame,
            "locked_joints": {k: float(v) for k, v in model.locked_joints.items()},
            "gravity": bool(model.gravity),
            "payload": {
                "mass": float(model.payload_mass),
                "com": [float(c) for c in model.payload_com],
            },
        }
    )
    if model.group:
        robot["group"] = model.group
    if model.held_joints:  # the values the joints off the chain / group were held at
        robot["held_joints"] = {k: float(v) for k, v in model.held_joints.items()}
    fl = lambda a: [float(x) for x in np.asarray(a).ravel()]  # noqa: E731
    d = {
        "robot": robot,
        "pose": {"position": fl(task.position), "orientation": fl(task.orientation)},
        "fixed_axes": [int(x) for x in task.fixed_axes],
        "axis_tolerance": fl(task.axis_tolerance),
        "wrench": fl(task.wrench),
    }
    d.update(options.write_file(task, options.TASK))
    if task.q_init is not None:
        d["q_init"] = fl(task.q_init)
    return d


def _srdf_text(srdf: str) -> str:
    """The SRDF XML of a model's ``srdf`` (XML already, or a path)."""
    if srdf.lstrip().startswith("<"):
        return srdf
    from .urdf_bounds import MAX_URDF_BYTES, read_bounded

    return read_bounded(srdf, MAX_URDF_BYTES, f"SRDF file {srdf!r}").decode("utf-8", "replace")


def dump_task_file(path, model: RobotModel, task: LoadTask, urdf_path: str = None) -> None:
    """Write a task file. With ``urdf_path`` the URDF is written there (relative to the task file's
    folder if relative) and referenced; otherwise it goes inline (``robot.urdf_xml``)."""
    path = os.fspath(path)
    ref = None
    if urdf_path is not None:
        full = (
            urdf_path
            if os.path.isabs(urdf_path)
            else os.path.join(os.path.dirname(os.path.abspath(path)), urdf_path)
        )
        with open(full, "w", encoding="utf-8") as f:
            f.write(model.urdf_xml)
        ref = urdf_path
    with open(path, "w", encoding="utf-8") as f:
        yaml.safe_dump(task_to_dict(model, task, ref), f, sort_keys=False, default_flow_style=None)


def robot_from_dict(d, base_dir=".") -> Tuple[RobotModel, object]:
    """(RobotModel, the shipped model's default joint weights or None) from a ``robot`` mapping
    with the keys above (relative paths against base_dir); path files share it
    (``loadopt_ros.path.pathfile``)."""
    return _robot(d, base_dir)
