"""The robot model from the node's parameter values (``node_parameters``): where the URDF comes
from (the robot_description parameter or topic, a shipped model or a URDF file), the SRDF, the
locked joints, payload, limits and mesh limits; the URDF's limits checked before pinocchio sees it
(``urdf_bounds``: ``check_urdf_text``, ``read_urdf_file``). The node builds its serving model
from these (``ros/model_source.py``); ``model_from_parameters`` is the same model for the CLI,
scripts and tests (e.g. a shipped model's parameter file, ``robots.load_parameters``), with the
same checks and refusals.

The cell: ``cell_obstacles_file`` (a YAML file, ``collision.cellfile``, ``read_cell``); its
obstacles' frames and touch_links are checked against the model (``check_cell``).
"""

import os
from typing import TYPE_CHECKING, Any, Dict, List, NamedTuple, Optional, Tuple

import numpy as np

from .collision.cellfile import read_cell_file
from .echo import duplicates, plain, shown
from .exceptions import LoadoptError, ModelError
from .model import RobotModel
from .model_checks import check_finite_loads, check_zeta1
from .node_parameters import PARAMETERS
from .request_rules import check_obstacles, check_pair_count
from .urdf_bounds import check_urdf_text, read_urdf_file

if TYPE_CHECKING:
    from .collision.meshfiles import MeshLimits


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
    from .robots import model_names, resolve_model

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


def build_model(inputs: ModelInputs, values: Dict[str, Any]) -> RobotModel:
    """The RobotModel of ``inputs`` with the payload, gravity, effort limits and mesh limits of
    the parameter values ``values``; with collision on, its collision model and self pairs built
    now."""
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
    from .collision.meshfiles import MeshLimits

    def get(name: str) -> Any:
        return values.get(name, PARAMETERS[name].default)

    roots = tuple(os.path.abspath(os.path.expanduser(r)) for r in get("mesh_roots") or () if r)
    return MeshLimits(
        int(get("max_mesh_bytes")),
        int(get("max_mesh_triangles")),
        roots,
        int(get("max_collision_pairs")),
    )


def default_weights(given: List[float], model: RobotModel) -> Optional[np.ndarray]:
    """The ``default_joint_weights`` ``given`` as a vector for ``model`` (None: empty);
    LoadoptError unless one finite weight >= 0 per free joint."""
    if not given:
        return None
    if len(given) != model.nq:
        raise LoadoptError(
            f"default_joint_weights has {len(given)} values, the model has "
            f"{model.nq} free joints {shown(model.joint_names)}"
        )
    weights = np.asarray(given, dtype=float)
    if np.any(weights < 0) or not np.all(np.isfinite(weights)):
        raise LoadoptError(
            f"default_joint_weights {shown(given)}: every weight must be finite and >= 0"
        )
    return weights


def checked_model(
    values: Dict[str, Any],
    topic_description: str = "",
    topic_semantic: str = "",
    check_zeta: bool = True,
) -> Tuple[ModelInputs, RobotModel, Optional[np.ndarray]]:
    """(inputs, model, default weights) of the parameter values ``values`` (and the latest
    robot_description / robot_description_semantic topic messages): the model built, its loads
    finite, with ``check_zeta`` a ``zeta1`` that leaves every joint a range, the default weights
    one per free joint. Raises LoadoptError with the reason."""
    inputs = model_inputs(values, topic_description, topic_semantic)
    model = build_model(inputs, values)
    check_finite_loads(model)
    if check_zeta:
        check_zeta1(model, float(values.get("zeta1", PARAMETERS["zeta1"].default)))
    return inputs, model, default_weights(inputs.default_weights, model)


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


def check_cell(model: RobotModel, cell: tuple) -> None:
    """The cell's obstacles ``cell`` against ``model``: their frames and touch_links, and the
    collision pairs they add (InvalidTask)."""
    check_obstacles(model, cell, "cell obstacle")
    check_pair_count(model, len(cell), "cell obstacles")


def model_from_parameters(parameters: Dict[str, object]) -> RobotModel:
    """The RobotModel the node builds from (flat, dotted) parameter values, e.g. a parameter file's
    (``robots.parameters_from_file``); parameters not given take the node's defaults. The node's
    checks apply (the cell file's obstacles against the model too)."""
    values = {name: spec.default for name, spec in PARAMETERS.items()}
    values.update(parameters)
    _, model, _ = checked_model(values)
    check_cell(model, read_cell(values))
    return model
