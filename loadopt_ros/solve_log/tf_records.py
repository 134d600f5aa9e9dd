"""What a viewer draws from the solve log: ``/robot_description``, ``/tf_static`` and the
proposals on ``/tf``.

Foxglove's 3D panel (and any tool that reads ``/tf`` and a URDF) shows the robot at every answer:

- ``/robot_description``: ``std_msgs/msg/String``, the model's URDF, once per model and file
  (next to its ModelRecord; QoS transient local, as robot_state_publisher offers it);
- ``/tf``: ``tf2_msgs/msg/TFMessage``, one per solve that returned a configuration (log time:
  the response), and one per waypoint of a path (header stamps spread evenly from the goal's
  acceptance to its result, waypoint 1 first; the log time of all of them is the write time,
  as for every record: ``SolveLog._log_time``). Each holds the transform of every link of the
  URDF tree whose joint moves, relative to its parent (``urdf_tree.UrdfTree``), frame ids
  prefixed with the log's
  TF prefix (default ``loadopt/``: ``loadopt/base_link`` -> ``loadopt/link_1``), so that they
  never clash with a real robot's TF in the same viewer. The root link is the tree's top frame
  (``loadopt/<root>``). Joints take the configuration's values by name, locked joints the
  model's locked values, any other joint 0;
- ``/tf_static``: the same for the URDF's fixed joints, once per model and file next to its
  ``/robot_description`` (transient local, as tf2's static broadcaster offers it), so that a viewer
  holds them without their being repeated in every proposal.

Schemas are ros2msg complete definitions as for the other records (``definitions``);
``tf2_msgs/msg/TFMessage`` is not in the PyPI ROS wheels and its file ships in
``solve_log/interfaces/``.
"""

import threading
from typing import Any, Dict, List, Mapping, Optional, Protocol, Sequence

from ..rotations import matrix_to_quat
from ..urdf_tree import UrdfTree
from .definitions import DESCRIPTION_TOPIC, STRING_TYPE, TF_TOPIC, TF_TYPE, Payload
from .encoding import Encoders, ros_time
from .log_target import RecordLog

_ENCODERS: List[Encoders] = []  # the path poses' encoders, made at first use (needs rosbags)
_ENCODE_LOCK = threading.Lock()


class ModelFrames:
    """The URDF tree of one logged model and its locked joint values (rad | m)."""

    def __init__(self, urdf_xml: str, locked: Optional[Mapping[str, float]] = None) -> None:
        self.tree = UrdfTree.from_urdf(urdf_xml)
        self.locked = {str(k): float(v) for k, v in (locked or {}).items()}

    def tf_message(
        self, positions: Mapping[str, float], prefix: str, stamp_ns: int, static: bool = False
    ) -> Dict[str, Any]:
        """The TFMessage (a dict) of the configuration ``positions`` (joint name -> value): the
        transforms of the joints that move (``static``: of the URDF's fixed joints, for
        ``/tf_static``; they do not depend on ``positions``)."""
        values = dict(self.locked)
        values.update({str(k): float(v) for k, v in positions.items()})
        stamp = ros_time(stamp_ns)
        transforms = []
        local = self.tree.local_transforms(values)
        for joint, (parent, child, T) in zip(self.tree.joints, local):
            if (joint.type == "fixed") != static:
                continue
            x, y, z, w = matrix_to_quat(T[:3, :3])
            transforms.append(
                {
                    "header": {"stamp": stamp, "frame_id": prefix + parent},
                    "child_frame_id": prefix + child,
                    "transform": {
                        "translation": dict(zip("xyz", (float(v) for v in T[:3, 3]))),
                        "rotation": {"x": x, "y": y, "z": z, "w": w},
                    },
                }
            )
        return {"transforms": transforms}


class FramesLog(RecordLog, Protocol):
    """A solve log that also holds its models' URDF trees (``SolveLog.model_frames``)."""

    def model_frames(self, model_id: str) -> Optional["ModelFrames"]:
        """The URDF tree of a logged model (None: not logged, or no tree)."""
        ...


def static_payload(encoders: Encoders, frames: "ModelFrames", prefix: str, now: int) -> bytes:
    """The CDR of the model's ``/tf_static`` message (its fixed joints, stamp ``now``)."""
    return encoders.encode(TF_TYPE, frames.tf_message({}, prefix, now, static=True))


def description_payload(encoders: Encoders, urdf_xml: str, now: int) -> Payload:
    """(topic, type, CDR, log time) of the model's ``/robot_description``."""
    return DESCRIPTION_TOPIC, STRING_TYPE, encoders.encode(STRING_TYPE, {"data": urdf_xml}), now


def solve_configuration(response: Any) -> Optional[Dict[str, float]]:
    """The response's configuration (name -> position), None when it has none."""
    conf = response.get("configuration") if isinstance(response, dict) else None
    if conf is None and not isinstance(response, dict):
        conf = getattr(response, "configuration", None)
    if conf is None:
        return None
    names = list(conf.get("name", []) if isinstance(conf, dict) else conf.name)
    positions = list(conf.get("position", []) if isinstance(conf, dict) else conf.position)
    if not names or len(names) != len(positions):
        return None
    return {str(n): float(v) for n, v in zip(names, positions)}


def path_configurations(result: Any) -> List[Dict[str, float]]:
    """Every waypoint's configuration (name -> position) of a path result's trajectory (the
    points ``waypoint_points`` names, when the result has them)."""
    traj = result.get("trajectory") if isinstance(result, dict) else result.trajectory
    if traj is None:
        return []
    names = list(traj["joint_names"] if isinstance(traj, dict) else traj.joint_names)
    points = list(traj["points"] if isinstance(traj, dict) else traj.points)
    # a timed trajectory has points between the waypoints: only the waypoints' own points
    at = (
        result.get("waypoint_points")
        if isinstance(result, dict)
        else getattr(result, "waypoint_points", None)
    )
    if at is not None and len(at):
        points = [points[int(i)] for i in at if 0 <= int(i) < len(points)]
    out = []
    for p in points:
        pos = list(p["positions"] if isinstance(p, dict) else p.positions)
        if len(pos) == len(names):
            out.append({str(n): float(v) for n, v in zip(names, pos)})
    return out


def tf_payloads(
    encoders: Encoders,
    frames: ModelFrames,
    configurations: Sequence[Mapping[str, float]],
    prefix: str,
    start_ns: int,
    end_ns: int,
) -> List[Payload]:
    """[(topic, type, CDR, publish time)]: one ``/tf`` message per configuration, publish times
    and header stamps spread evenly over [start_ns, end_ns] (a single one at ``end_ns``); the
    writer gives the group its write time as log time."""
    n = len(configurations)
    out = []
    for i, conf in enumerate(configurations):
        t = end_ns if n == 1 else start_ns + (end_ns - start_ns) * i // (n - 1)
        msg = frames.tf_message(conf, prefix, t)
        out.append((TF_TOPIC, TF_TYPE, encoders.encode(TF_TYPE, msg), t))
    return out


def _path_encoders() -> Encoders:
    """The path poses' Encoders (the writer's own are used under its lock); call under
    ``_ENCODE_LOCK``."""
    if not _ENCODERS:
        _ENCODERS.append(Encoders())
    return _ENCODERS[0]


def log_path_poses(
    log: Optional[FramesLog], model_id: str, result: Any, start_ns: int, end_ns: int
) -> bool:
    """The waypoints of a path ``result`` (its trajectory's positions, by joint name) on ``/tf``
    of the SolveLog ``log``, stamps spread over [start_ns, end_ns] (the goal's acceptance to
    its result), committed as one group (log time: the write time). True once on disk (False:
    nothing to log, the model has no tree, or the log is off); never raises."""
    if log is None or not log.ok:
        return False
    try:
        frames = log.model_frames(model_id)
        configurations = path_configurations(result)
        if frames is None or not configurations:
            return False
        with _ENCODE_LOCK:
            payloads = tf_payloads(
                _path_encoders(), frames, configurations, log.tf_prefix, start_ns, end_ns
            )
    except Exception as exc:  # noqa: BLE001 - a bad result loses its /tf only
        log.message = f"solve log: path /tf not logged: {type(exc).__name__}: {exc}"
        return False
    return log.log_records(payloads, str(model_id), log.next_sequence())
