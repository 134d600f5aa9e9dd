"""Path files: the offline form of one path request (YAML; JSON is YAML too), in the task-file
conventions (``loadopt_ros.taskfile``: the same ``robot`` mapping, units m, rad, N, N m, s;
unknown keys are an error). docs/path.md documents every key::

    robot: {model: yumi_right}         # exactly as in a task file
    wrench: [Fx, Fy, Fz, Mx, My, Mz]    # every waypoint without its own
    fixed_axes: [1, 1, 1, 1, 1, 1]      # optional default of every waypoint
    axis_tolerance: [0, 0, 0, 0, 0, 0]  # optional default of every waypoint
    orientation: [qx, qy, qz, qw]       # optional default of every waypoint (needed by line)
    waypoints:                          # either this list ...
      - {position: [x, y, z], orientation: [...], fixed_axes: [...], axis_tolerance: [...],
         wrench: [...]}                 # all but position optional
    line: {from: [x, y, z], to: [x, y, z], count: 40}   # ... or this generator
    joint_weights: [...]                # optional
    objective: rms                      # rms | max | force
    path_objective: sum                 # sum | max
    q_start: [...]                      # optional
    connect_start: false                # optional
    max_joint_step: 0.2                 # optional: one value or one per free joint (rad | m)
    zeta1: 0.05                         # optional
    zeta2: 0.0                          # optional
    time_budget: 30.0                   # optional, seconds for the whole path
    collision: true                     # optional, as in a task file (self-collision, obstacles)
    collision_margin: 0.01              # optional, m
    obstacles: [...]                    # optional, the cell, as in a task file
    arm_angle_limits: [min, max]        # optional, rad
    max_acceleration: 2.0               # optional: the trajectory's acceleration limits, one
                                        # value or one per free joint (rad/s^2 | m/s^2)
    free_joints_only: false             # optional: the trajectory lists the free joints only
    approach: true                      # optional: the trajectory begins at q_start
                                        # (the approach, path/approach.py)

Every bad value raises ``InvalidTask`` or a ``ModelError`` subclass whose message names its key.
"""

from typing import Any, Dict, List, Optional, Tuple, cast

import numpy as np

from .. import options
from ..exceptions import InvalidTask
from ..model import RobotModel
from ..options import file_list, finite_number
from ..taskfile import mapping, read_yaml, robot_from_dict, task_to_dict, unknown_keys
from ..task import LoadTask
from .spec import PathTask, Waypoint, line_waypoints

# the keys besides the options (options.file_keys(PATH): those of a task file but
# max_alternatives)
TOP_KEYS = (
    "robot",
    "wrench",
    "fixed_axes",
    "axis_tolerance",
    "orientation",
    "waypoints",
    "line",
    "path_objective",
    "q_start",
    "connect_start",
    "max_joint_step",
    "max_acceleration",
    "free_joints_only",
    "approach",
    *options.file_keys(options.PATH),
)
WAYPOINT_KEYS = ("position", "orientation", "fixed_axes", "axis_tolerance", "wrench")
LINE_KEYS = ("from", "to", "count")


def _vector(v: Any, where: str, length: Optional[int] = None, flags: bool = False) -> Any:
    """Returns a list of finite numbers (0/1/true/false with ``flags``) named ``where``; None
    stays (``options.file_list``)."""
    return file_list(v, where, length, flags)


def _waypoint(w: Any, i: int, defaults: Dict[str, Any]) -> Waypoint:
    where = f"waypoints[{i}]"
    w = mapping(w, where)
    unknown_keys(w, WAYPOINT_KEYS, where)
    if "position" not in w:
        raise InvalidTask(f"{where}.position is missing")
    kw = {"position": _vector(w["position"], f"{where}.position", 3)}
    for key, length in (("orientation", 4), ("fixed_axes", 6), ("axis_tolerance", 6)):
        v = _vector(w.get(key), f"{where}.{key}", length, key == "fixed_axes")
        v = defaults.get(key) if v is None else v
        if v is not None:
            kw[key] = v
    if "orientation" not in kw:
        raise InvalidTask(f"{where}.orientation is missing and the path has no orientation")
    kw["wrench"] = _vector(w.get("wrench"), f"{where}.wrench", 6)
    return Waypoint(**kw)


def _line(d: Any, defaults: Dict[str, Any]) -> List[Waypoint]:
    line = mapping(d, "line")
    unknown_keys(line, LINE_KEYS, "line")
    for key in LINE_KEYS:
        if key not in line:
            raise InvalidTask(f"line.{key} is missing")
    if defaults.get("orientation") is None:
        raise InvalidTask("line needs the path's orientation (top-level key orientation)")
    kw = {k: defaults[k] for k in ("fixed_axes", "axis_tolerance") if defaults.get(k) is not None}
    return line_waypoints(
        _vector(line["from"], "line.from", 3),
        _vector(line["to"], "line.to", 3),
        line["count"],
        defaults["orientation"],
        **kw,
    )


def _waypoints(d: Dict[str, Any]) -> List[Waypoint]:
    """Returns the Waypoint list of a path file (``waypoints`` or ``line``, exactly one)."""
    given = [k for k in ("waypoints", "line") if k in d]
    if len(given) != 1:
        raise InvalidTask(
            f"a path file needs exactly one of waypoints, line; got {given or 'none'}"
        )
    defaults = {
        "orientation": _vector(d.get("orientation"), "orientation", 4),
        "fixed_axes": _vector(d.get("fixed_axes"), "fixed_axes", 6, True),
        "axis_tolerance": _vector(d.get("axis_tolerance"), "axis_tolerance", 6),
    }
    if "line" in d:
        return _line(d["line"], defaults)
    wps = d["waypoints"]
    if not isinstance(wps, list) or not wps:
        raise InvalidTask(f"waypoints must be a non-empty list, got {wps!r}")
    return [_waypoint(w, i, defaults) for i, w in enumerate(wps)]


def _path_keys(d: Dict[str, Any]) -> Dict[str, Any]:
    """Returns the PathTask keyword arguments other than waypoints and the template."""
    kw: Dict[str, Any] = {}
    for key in ("path_objective", "connect_start", "free_joints_only", "approach"):
        if key in d:
            kw[key] = d[key]
    for key in ("max_joint_step", "max_acceleration"):
        if d.get(key) is not None:
            v = d[key]
            kw[key] = [finite_number(v, key)] if not isinstance(v, list) else _vector(v, key)
    kw["q_start"] = _vector(d.get("q_start"), "q_start")
    kw["wrench"] = _vector(d.get("wrench"), "wrench", 6)
    return kw


def path_from_dict(d: Any, base_dir: str = ".") -> Tuple[RobotModel, PathTask]:
    """Returns (RobotModel, PathTask) from a parsed path file; relative paths resolve against
    base_dir."""
    d = mapping(d, "the path file")
    unknown_keys(d, TOP_KEYS, "the path file")
    if "robot" not in d:
        raise InvalidTask("robot is missing")
    model, default_weights = robot_from_dict(d["robot"], base_dir)
    kw = options.read_file(d, options.PATH)
    if "joint_weights" not in kw and default_weights is not None:
        kw["joint_weights"] = list(cast(Any, default_weights))
    template = options.make(options.PATH, **kw)
    pt = PathTask(waypoints=_waypoints(d), template=template, **_path_keys(d))
    pt.validate(model)
    if pt.q_start is not None:
        model.check_q(pt.q_start, "q_start")
    return model, pt


def load_path_file(path: str) -> Tuple[RobotModel, PathTask]:
    """Returns (RobotModel, PathTask) of a YAML/JSON path file."""
    d, base_dir = read_yaml(path, "path file")
    return path_from_dict(d, base_dir)


def _floats(a: Any) -> List[float]:
    return [float(x) for x in np.asarray(a, dtype=float).ravel()]


def _waypoint_dict(wp: Waypoint, task: LoadTask) -> Dict[str, Any]:
    d: Dict[str, Any] = {
        "position": _floats(task.position),
        "orientation": _floats(task.orientation),
        "fixed_axes": [int(x) for x in task.fixed_axes],
        "axis_tolerance": _floats(task.axis_tolerance),
    }
    if wp.wrench is not None:
        d["wrench"] = _floats(task.wrench)
    return d


def path_to_dict(model: RobotModel, pt: PathTask) -> Dict[str, Any]:
    """Returns the path-file dict of (model, path task): the robot inline (``robot.urdf_xml``, as
    ``taskfile.task_to_dict``), every waypoint explicit; ``path_from_dict`` reads it back to the
    same task."""
    first = task_to_dict(model, pt.tasks[0])
    d: Dict[str, Any] = {"robot": first["robot"]}
    if pt.wrench is not None:
        d["wrench"] = _floats(pt.wrench)
    d["waypoints"] = [_waypoint_dict(w, t) for w, t in zip(pt.waypoints, pt.tasks)]
    d.update(path_objective=pt.path_objective, connect_start=bool(pt.connect_start))
    d.update(options.write_file(pt.template, options.PATH))
    if pt.q_start is not None:
        d["q_start"] = _floats(pt.q_start)
    if pt.max_joint_step is not None:
        d["max_joint_step"] = _floats(pt.max_joint_step)
    if pt.max_acceleration is not None:
        d["max_acceleration"] = _floats(pt.max_acceleration)
    if pt.free_joints_only:
        d["free_joints_only"] = True
    if not pt.approach:
        d["approach"] = False
    return d
