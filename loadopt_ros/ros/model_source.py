"""The model the node serves: ``build_serving_model`` (the model of the parameter values,
``loadopt_ros/model_parameters.py``, with its worker copies, the path action's copy, the cell's
obstacles and the log's content id); the latest robot_description and robot_description_semantic
topic messages are its inputs beside the parameters.

The cell: ``cell_obstacles_file`` (a YAML file, ``collision.cellfile``) is read when the model
is built or the parameter changes; its obstacles' frames and touch_links are checked against the
model. The model record of the solve log holds them as the ``cell_obstacles`` entry of the
parameters (JSON text of the task-file form), next to ``cell_obstacles_file``.
"""

import hashlib
import json
from dataclasses import dataclass, replace
from typing import Any, Dict, Optional, Tuple

import numpy as np

from ..model import RobotModel
from ..model_parameters import TOPIC_SRDF, build_model, check_cell, checked_model, read_cell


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
    inputs, model, weights = checked_model(values, topic_description, topic_semantic, check_zeta)
    extra = tuple(build_model(inputs, values) for _ in range(copies))
    path_model = build_model(inputs, values) if path_copy else None
    params = dict(values)
    if inputs.srdf_source == TOPIC_SRDF:  # the record (and the id) carry the SRDF used
        params["robot_description_semantic"] = inputs.srdf
    model_id = model_content_id(model.urdf_xml, params)
    source = f"{inputs.source}; SRDF: {inputs.srdf_source}"
    serving = ServingModel(model, weights, model_id, params, extra, path_model, source)
    cell = read_cell(values) if cell is None else cell
    return with_cell(serving, cell, str(values.get("cell_obstacles_file") or ""))


def with_cell(serving: ServingModel, cell: tuple, path: str) -> ServingModel:
    """``serving`` serving the cell's obstacles ``cell`` (read from ``path``): their frames and
    touch_links checked against the model (InvalidTask), the model record's parameters with
    ``cell_obstacles_file`` = ``path`` and ``cell_obstacles`` (the obstacles' task-file form as
    JSON text), and a model id that covers them."""
    check_cell(serving.model, cell)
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
