"""Where the robot model comes from: robot_description (parameter or topic), a shipped model or a
URDF file, the SRDF; the URDF limits checked before pinocchio sees it (``urdf_bounds``:
``check_urdf_text``, ``read_urdf_file``); ``build_serving_model``
(the model, its worker copies, the cell's obstacles and the log's content id).

The cell: ``cell_obstacles_file`` (a YAML file, ``collision.cellfile``) is read when the model
is built or the parameter changes; its obstacles' frames and touch_links are checked against the
model. The model record of the solve log holds them as the ``cell_obstacles`` entry of the
parameters (JSON text of the task-file form), next to ``cell_obstacles_file``.
"""

import hashlib
import json
import os
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Dict, List, NamedTuple, Optional, Tuple

import numpy as np

from ..collision.cellfile import read_cell_file
from ..echo import duplicates, plain, shown
from ..exceptions import LoadoptError, ModelError
from ..model import RobotModel
from ..model_checks import check_finite_loads, check_zeta1
from ..request_rules import check_obstacles, check_pair_count
from ..urdf_bounds import check_urdf_text, read_urdf_file
from .params import PARAMETERS

if TYPE_CHECKING:
    from ..collision.meshfiles import MeshLimits


@dataclass(frozen=True)
class ServingModel:
    """What one model version serves with; swapped as a whole. ``copies`` are further models
    built from the same inputs, one per extra solver worker (each has its own pinocchio Data)."""

    model: RobotModel
    default_weights: Optional[np.ndarray]
    model_id: str
    parameters: Dict[str, object]
    copies: Tuple[RobotModel, ...] = ()
    path_model: Optional[RobotModel] = None  # the path action's own copy (ros/path_action.py)
    source: str = ""  # where the URDF and the SRDF came from (ModelInputs.source, srdf_source)


# ---------------------------------------------------------------------------- model
class ModelInputs(NamedTuple):
    """Everything ``RobotModel.from_urdf`` gets, resolved from the parameter values."""

    xml: str
    source: str
    tcp: str
    base: Optional[str]
    locked: Dict[str, float]
    default_weights: List[float]
    srdf: Optional[str] = None  # SRDF XML (disabled collision pairs), None: derived pairs
    urdf_dir: Optional[str] = None  # the URDF file's folder (relative mesh paths), None for XML
    group: Optional[str] = None  # SRDF planning group of the free joints (None: the chain)
    srdf_source: str = ""  # where the SRDF came from (parameter, topic, shipped file, none)


def _locked_joints(values: Dict[str, Any]) -> Dict[str, float]:
    names = list(values.get("locked_joints.names") or [])
    pos = list(values.get("locked_joints.positions") or [])
    if len(names) != len(pos):
        raise LoadoptError(
            f"locked_joints.names has {len(names)} names but locked_joints.positions "
            f"has {len(pos)} values"
        )
    dup = duplicates(names)
    if dup:
        raise LoadoptError(f"locked_joints.names has duplicates: {shown(dup)}")
    return dict(zip(names, pos))


def model_inputs(
    values: Dict[str, Any], topic_description: str = "", topic_semantic: str = ""
) -> ModelInputs:
    """Resolve where the URDF comes from: the robot_description parameter, else the
    robot_description topic, else robot_model (shipped name or a file). Limits checked here."""
    from ..robots import model_names, resolve_model

    max_bytes = int(values.get("max_urdf_bytes", PARAMETERS["max_urdf_bytes"].default))
    max_joints = int(values.get("max_joints", PARAMETERS["max_joints"].default))
    base = str(values.get("base_frame") or "") or None
    tcp = str(values.get("tcp_frame") or "") or None
    locked = _locked_joints(values)
    weights = list(values.get("default_joint_weights") or [])
    desc = str(values.get("robot_description") or "")
    srdf, srdf_source = _semantic(values, topic_semantic, max_bytes)
    urdf_dir = None
    if desc.strip():
        xml, source = desc, "the robot_description parameter"
    elif topic_description.strip():
        xml, source = topic_description, "the robot_description topic"
    else:
        name = str(values.get("robot_model") or "")
        if not name:
            raise LoadoptError(
                "robot_description, the robot_description topic and robot_model are all empty"
            )
        if name in model_names():
            info = resolve_model(name)
            xml = read_urdf_file(str(info.urdf_path), max_bytes)
            base, tcp = base or info.base_frame, tcp or info.tcp_frame
            locked = locked or dict(info.locked_joints or {})
            weights = weights or list(info.default_joint_weights or [])
            shipped_srdf = info.urdf_path.with_suffix(".srdf")
            if srdf is None and shipped_srdf.is_file():
                srdf = read_urdf_file(str(shipped_srdf), max_bytes)
                srdf_source = f"the shipped robots/{shipped_srdf.name}"
            urdf_dir = str(info.urdf_path.parent)
        else:
            xml = read_urdf_file(name, max_bytes)
            urdf_dir = os.path.dirname(os.path.abspath(os.path.expanduser(name)))
        source = f"robot_model {plain(name)!r}"
    check_urdf_text(xml, max_bytes, max_joints, source)
    if not tcp:
        raise LoadoptError(
            f"tcp_frame is empty: a model from {source} needs the tcp_frame parameter"
        )
    group = str(values.get("group") or "").strip() or None
    inputs = ModelInputs(xml, source, tcp, base, locked, weights, srdf, urdf_dir, group)
    return inputs._replace(srdf_source=srdf_source)


TOPIC_SRDF = "the robot_description_semantic topic"


def _semantic(
    values: Dict[str, Any], topic_semantic: str, max_bytes: int
) -> Tuple[Optional[str], str]:
    """(the SRDF XML or None, where it came from): the robot_description_semantic parameter
    (XML or a file path), else the latest robot_description_semantic topic message (XML only:
    a peer's text never names a file), else None (the caller's shipped SRDF or the automatic
    pair rule)."""
    srdf = str(values.get("robot_description_semantic") or "").strip() or None
    source = "the robot_description_semantic parameter"
    if srdf is None and topic_semantic.strip():
        srdf, source = topic_semantic.strip(), TOPIC_SRDF
        if not srdf.startswith("<"):
            raise ModelError(
                f"the robot_description_semantic topic's message {plain(srdf, 64)!r} is not "
                "SRDF XML (it must start with '<')"
            )
    elif srdf is not None and not srdf.startswith("<"):  # a path to the SRDF file
        try:
            srdf = read_urdf_file(srdf, max_bytes).strip()
        except LoadoptError:  # the same one text for every reason, as for robot_model
            raise ModelError(
                f"robot_description_semantic {plain(srdf, 256)!r} is neither SRDF XML "
                f"(starting with '<') nor a readable regular XML file of at most max_urdf_bytes "
                f"{max_bytes}"
            ) from None
    if srdf is not None and len(srdf.encode()) > max_bytes:
        raise LoadoptError(f"{source[4:]} is larger than max_urdf_bytes {max_bytes}")
    return srdf, (source if srdf is not None else "none (the automatic pair rule)")


def _build(inputs: ModelInputs, values: Dict[str, Any]) -> RobotModel:
    com = list(values.get("payload_com") or [0.0, 0.0, 0.0])
    if len(com) != 3:
        raise LoadoptError(f"payload_com must have 3 values (m, TCP frame), got {shown(com)}")
    effort = list(values.get("effort_limits") or []) or None
    model = RobotModel.from_urdf(
        inputs.xml,
        tcp_frame=inputs.tcp,
        base_frame=inputs.base,
        locked_joints=inputs.locked,
        gravity=bool(values.get("gravity", True)),
        payload_mass=float(values.get("payload_mass", 0.0)),
        payload_com=com,
        effort_limits=effort,
        srdf=inputs.srdf,
        urdf_dir=inputs.urdf_dir,
        group=inputs.group,
    )
    # an optional attribute of the model that collision/geometry.py reads with getattr
    model.mesh_limits = mesh_limits(values)  # type: ignore[attr-defined]
    # with collision on, the collision model now, so that a missing mesh or a bad SRDF is a model
    # error when the parameter is set, not an error at the first solve; with collision off a
    # missing mesh is no error (a request asking for collision is then answered MODEL_ERROR);
    # its self pairs' PairSet too (0.7 s with 43,000 pairs: not in the first request's budget)
    if values.get("collision", True):
        cm = model.collision_model()
        if cm is not None and cm.self_pairs:
            cm.self_pair_set(float(values.get("collision_margin", 0.01)))
    return model


def mesh_limits(values: Dict[str, Any]) -> "MeshLimits":
    """The ``collision.meshfiles.MeshLimits`` of the read-only parameters ``max_mesh_bytes``,
    ``max_mesh_triangles``, ``mesh_roots`` and ``max_collision_pairs``."""
    from ..collision.meshfiles import MeshLimits

    def get(name: str) -> Any:
        return values.get(name, PARAMETERS[name].default)

    roots = tuple(os.path.abspath(os.path.expanduser(r)) for r in get("mesh_roots") or () if r)
    return MeshLimits(
        int(get("max_mesh_bytes")),
        int(get("max_mesh_triangles")),
        roots,
        int(get("max_collision_pairs")),
    )


def _weights(default_weights: List[float], model: RobotModel) -> Optional[np.ndarray]:
    if not default_weights:
        return None
    if len(default_weights) != model.nq:
        raise LoadoptError(
            f"default_joint_weights has {len(default_weights)} values, the model has "
            f"{model.nq} free joints {shown(model.joint_names)}"
        )
    weights = np.asarray(default_weights, dtype=float)
    if np.any(weights < 0) or not np.all(np.isfinite(weights)):
        raise LoadoptError(
            f"default_joint_weights {shown(default_weights)}: every weight must be finite and >= 0"
        )
    return weights


def build_serving_model(
    values: Dict[str, Any],
    topic_description: str = "",
    copies: int = 0,
    check_zeta: bool = True,
    cell: Optional[tuple] = None,
    path_copy: bool = False,
    topic_semantic: str = "",
) -> ServingModel:
    """Build the robot model (and ``copies`` more, for extra solver workers, and with
    ``path_copy`` one more for the path action) from parameter values, with the cell's obstacles
    ``cell`` (None: read ``cell_obstacles_file``). Raises LoadoptError with the reason."""
    inputs = model_inputs(values, topic_description, topic_semantic)
    model = _build(inputs, values)
    check_finite_loads(model)
    if check_zeta:
        check_zeta1(model, float(values.get("zeta1", PARAMETERS["zeta1"].default)))
    weights = _weights(inputs.default_weights, model)
    extra = tuple(_build(inputs, values) for _ in range(copies))
    path_model = _build(inputs, values) if path_copy else None
    params = dict(values)
    if inputs.srdf_source == TOPIC_SRDF:  # the record (and the id) carry the SRDF used
        params["robot_description_semantic"] = inputs.srdf
    model_id = model_content_id(model.urdf_xml, params)
    source = f"{inputs.source}; SRDF: {inputs.srdf_source}"
    serving = ServingModel(model, weights, model_id, params, extra, path_model, source)
    cell = read_cell(values) if cell is None else cell
    return with_cell(serving, cell, str(values.get("cell_obstacles_file") or ""))


def read_cell(values: Dict[str, Any], detail: bool = False) -> tuple:
    """The obstacles of the ``cell_obstacles_file`` parameter (() when empty), a file of at most
    ``max_urdf_bytes`` bytes; InvalidTask with the one refusal text of ``read_cell_file`` (a
    change from a DDS peer), or with ``detail`` the reason and the bad value (start-up: the
    operator's own command line or parameter file)."""
    path = str(values.get("cell_obstacles_file") or "")
    if not path.strip():
        return ()
    max_bytes = int(values.get("max_urdf_bytes", PARAMETERS["max_urdf_bytes"].default))
    return read_cell_file(path, max_bytes, detail=detail)


def with_cell(serving: ServingModel, cell: tuple, path: str) -> ServingModel:
    """``serving`` serving the cell's obstacles ``cell`` (read from ``path``): their frames and
    touch_links checked against the model (InvalidTask), the model record's parameters with
    ``cell_obstacles_file`` = ``path`` and ``cell_obstacles`` (the obstacles' task-file form as
    JSON text), and a model id that covers them."""
    check_obstacles(serving.model, cell, "cell obstacle")
    check_pair_count(serving.model, len(cell), "cell obstacles")
    parameters = dict(serving.parameters)
    parameters["cell_obstacles_file"] = str(path)
    parameters["cell_obstacles"] = json.dumps([ob.to_dict() for ob in cell])
    model_id = model_content_id(serving.model.urdf_xml, parameters)
    return replace(serving, model_id=model_id, parameters=parameters)


def model_content_id(urdf_xml: str, values: Dict[str, Any]) -> str:
    """The model's id in the solve log: a content hash (SHA-256, 16 hex digits) of the URDF and
    every parameter value, so the same model gets the same id in every process and run."""
    text = json.dumps(
        {"urdf": urdf_xml, "parameters": sorted((k, repr(v)) for k, v in values.items())}
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def model_from_parameters(parameters: Dict[str, object]) -> RobotModel:
    """The RobotModel the node builds from (flat, dotted) parameter values, e.g. a parameter file's
    (``robots.parameters_from_file``); parameters not given take the node's defaults."""
    values = {name: spec.default for name, spec in PARAMETERS.items()}
    values.update(parameters)
    return build_serving_model(values).model
